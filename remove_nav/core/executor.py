"""
The step executor: a validated action sequence in, velocity commands out, closed-loop on odometry.

Each step ``{'action': name, 'amount': number or None}`` (DESIGN.md section 4) is carried out with
the action's own ``(v, omega)`` until odometry says the amount is done: metres driven for ``m``
actions, degrees turned for ``deg`` actions, seconds for ``s`` actions. Speed tapers near the end
of a step so it does not overshoot, every command is clamped to the configured limits, and a step
that takes far longer than it should (the robot is blocked, odometry is frozen) fails with a
reason so the caller can stop the robot and ask again.

Shared by the ``policy`` node (EXECUTING_FEEDBACK) and the benchmarks. Time comes in as an
argument; nothing here reads a clock.
"""

import dataclasses
import math
from typing import Iterable, Mapping, Optional, Tuple

from remove_nav.core import husky
from remove_nav.core.actions import Action, ActionSet
from remove_nav.core.settings import setting, Settings

IDLE = 'idle'
RUNNING = 'running'
FINISHED = 'finished'
FAILED = 'failed'
CANCELLED = 'cancelled'

EXECUTABLE_UNITS = ('m', 'deg', 's')
_TIME_EPSILON_S = 1e-9


class StepError(ValueError):
    """An action step that cannot be executed, with a message naming the step and the problem."""


@dataclasses.dataclass(frozen=True)
class ExecutorConfig(Settings):
    """Limits, tolerances and timeouts of the step executor."""

    max_linear_speed: float = setting(
        husky.MAX_LINEAR_SPEED, 'Largest |v| the executor ever commands [m/s].', low=0.01,
        high=5.0)
    max_angular_speed: float = setting(
        husky.MAX_ANGULAR_SPEED, 'Largest |omega| the executor ever commands [rad/s].',
        low=0.01, high=5.0)
    max_linear_accel: float = setting(
        husky.MAX_LINEAR_ACCEL, 'Deceleration the base manages [m/s^2] (Husky A200, Jazzy): '
        'a step brakes in time to stop at its end.', low=0.05, high=20.0)
    max_angular_accel: float = setting(
        husky.MAX_ANGULAR_ACCEL, 'Angular deceleration the base manages [rad/s^2].', low=0.05,
        high=40.0)
    distance_tolerance_m: float = setting(
        0.02, 'A metres step is complete when less than this remains [m].', low=0.001, high=0.5)
    angle_tolerance_deg: float = setting(
        1.0, 'A degrees step is complete when less than this remains [deg].',
        low=0.05, high=10.0)
    slowdown_distance_m: float = setting(
        0.3, 'Speed tapers in proportion to the distance left over the last this many metres '
        'of a step [m]; 0 disables the taper.', low=0.0, high=5.0)
    slowdown_angle_deg: float = setting(
        20.0, 'Turn rate tapers in proportion to the angle left over the last this many degrees '
        'of a step [deg]; 0 disables the taper.', low=0.0, high=180.0)
    min_speed_fraction: float = setting(
        0.15, 'The taper never goes below this fraction of the action speed, so a step always '
        'completes [1].', low=0.01, high=1.0)
    through_speed_fraction: float = setting(
        0.5, 'A step the person said drives through something (a cloth) runs at this fraction '
        'of its speed [1].', low=0.05, high=1.0)
    heading_gain: float = setting(
        1.0, 'Straight steps steer back to their start heading with omega = gain x heading '
        'error [1/s]; 0 disables.', low=0.0, high=10.0)
    time_limit_factor: float = setting(
        2.0, 'A step fails when it runs longer than this times its nominal duration plus '
        'time_limit_margin_s [1].', low=1.0, high=20.0)
    time_limit_margin_s: float = setting(
        2.0, 'Added to every step time limit, covering start-up and the taper [s].',
        low=0.0, high=60.0)


@dataclasses.dataclass(frozen=True)
class Step:
    """One validated step: an action of the set and its amount in the action's unit."""

    action: str
    amount: float

    def to_mapping(self) -> dict:
        return {'action': self.action, 'amount': self.amount}


@dataclasses.dataclass(frozen=True)
class ExecutorCommand:
    """
    What to send to the base this tick, and where the sequence stands.

    :param v: linear velocity [m/s], within the configured limit.
    :param omega: angular velocity [rad/s], positive = left, within the configured limit.
    :param step_index: index of the step being executed; ``len(steps)`` once all are done.
    :param status: ``idle``, ``running``, ``finished``, ``failed`` or ``cancelled``.
    :param reason: why the sequence failed or was cancelled, else ``''``.
    :param step_progress: fraction of the current step done, in [0, 1].
    """

    v: float
    omega: float
    step_index: int
    status: str
    reason: str = ''
    step_progress: float = 0.0

    @property
    def done(self) -> bool:
        """Return True when the executor will only command zero velocity from now on."""
        return self.status in (FINISHED, FAILED, CANCELLED)

    @property
    def finished(self) -> bool:
        return self.status == FINISHED

    @property
    def failed(self) -> bool:
        return self.status == FAILED


def _wrap(angle):
    """Angle wrapped to [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _clamp(value, limit):
    return max(-limit, min(limit, value))


def normalise_steps(action_set: ActionSet, steps: Iterable) -> Tuple[Step, ...]:
    """
    Check an action sequence against an action set and fill in default amounts.

    :param steps: mappings ``{'action': name, 'amount': number or None}`` (or :class:`Step`).
    :return: the steps with every amount a float in the action's unit.
    :raises StepError: naming the step and what is wrong: unknown action, amount out of
        ``[0, max_amount]``, too many steps, or a sequence longer than the set's time budget.
    """
    out = []
    for i, raw in enumerate(steps):
        where = f'step {i}'
        if isinstance(raw, Step):
            raw = raw.to_mapping()
        if not isinstance(raw, Mapping) or 'action' not in raw:
            raise StepError(f'{where}: expected {{"action": name, "amount": number or null}}, '
                            f'got {raw!r}')
        unknown = sorted(set(raw) - {'action', 'amount'})
        if unknown:
            raise StepError(f'{where}: unknown key(s) {unknown}')
        name = raw['action']
        if name not in action_set:
            raise StepError(f'{where}: action {name!r} is not in the {action_set.name} action '
                            f'set {list(action_set.names)}')
        action = action_set[name]
        amount = raw.get('amount')
        if amount is None:
            amount = action.default_amount
        if isinstance(amount, bool) or not isinstance(amount, (int, float)) \
                or not math.isfinite(amount):
            raise StepError(f'{where} ({name}): amount must be a finite number or null, '
                            f'got {amount!r}')
        if not 0.0 <= amount <= action.max_amount:
            raise StepError(f'{where} ({name}): amount must be in [0, {action.max_amount}] '
                            f'{action.unit}, got {amount}')
        out.append(Step(str(name), float(amount)))
    if len(out) > action_set.max_steps:
        raise StepError(f'{len(out)} steps is more than the {action_set.name} action set allows '
                        f'({action_set.max_steps})')
    total_s = sum(action_set[s.action].duration_s(s.amount) for s in out)
    if total_s > action_set.max_duration_s:
        raise StepError(f'the sequence would take {total_s:.1f} s, more than the '
                        f'{action_set.name} action set allows ({action_set.max_duration_s} s)')
    return tuple(out)


def told_distance(action_set: ActionSet, steps: Iterable) -> float:
    """
    Return the metres of driving a sequence asks for [m].

    Every step measured in metres counts, default amounts filled in.

    :raises StepError: for an invalid sequence.
    """
    return float(sum(s.amount for s in normalise_steps(action_set, steps)
                     if action_set[s.action].unit == 'm'))


@dataclasses.dataclass
class _StepState:
    start_pose: Tuple[float, float, float]
    start_t: float
    last_pose: Tuple[float, float, float]
    odometer_m: float = 0.0
    turned_rad: float = 0.0


class StepExecutor:
    """
    Carry out an action sequence closed-loop on odometry, one control tick at a time.

    Call :meth:`start` with the steps, then :meth:`update` every control tick with the latest
    odometry pose and time; send the returned ``(v, omega)`` to the base. Once the returned
    command is ``done`` it stays zero until the next :meth:`start`. A failed step (its time limit
    passed) ends the sequence; the caller stops the robot and reports ``reason``.

    :param action_set: a continuous action set (units ``m``, ``deg``, ``s``); grid sets, in
        cells, are executed by the grid world instead.
    :param config: limits and tolerances; the defaults when None.
    :raises StepError: for an action set with a ``cells`` action.
    """

    def __init__(self, action_set: ActionSet, config: Optional[ExecutorConfig] = None):
        grid = [a.name for a in action_set.actions if a.unit not in EXECUTABLE_UNITS]
        if grid:
            raise StepError(f'the {action_set.name} action set has actions measured in cells '
                            f'({grid}); grid moves are executed by the grid world, the step '
                            f'executor drives units {list(EXECUTABLE_UNITS)}')
        self.action_set = action_set
        self.config = config or ExecutorConfig()
        self._steps: Tuple[Step, ...] = ()
        self.through = frozenset()
        self._index = 0
        self._state: Optional[_StepState] = None
        self._status = IDLE
        self._reason = ''
        self._last_t: Optional[float] = None

    @property
    def steps(self) -> Tuple[Step, ...]:
        return self._steps

    @property
    def status(self) -> str:
        return self._status

    def start(self, steps: Iterable, through: Iterable[int] = ()) -> Tuple[Step, ...]:
        """
        Begin a new sequence, replacing any running one; the first step starts on the next update.

        :param steps: ``[{'action': name, 'amount': number or None}, ...]``.
        :param through: indices of the steps that drive through something: they run at
            ``through_speed_fraction`` of their speed.
        :return: the validated steps, default amounts filled in.
        :raises StepError: for an invalid sequence (the running one, if any, goes on).
        """
        steps = normalise_steps(self.action_set, steps)
        for i, step in enumerate(steps):
            action = self.action_set[step.action]
            if step.amount > 0 and not math.isfinite(action.duration_s(step.amount)):
                raise StepError(f'step {i} ({step.action}): the action has no '
                                f'{"speed" if action.unit == "m" else "turn rate"} to cover '
                                f'{step.amount} {action.unit}')
        self._steps = steps
        self.through = frozenset(int(i) for i in through if 0 <= int(i) < len(steps))
        self._index = 0
        self._state = None
        self._last_t = None
        self._reason = ''
        self._status = RUNNING if steps else FINISHED
        return steps

    def cancel(self, reason: str = 'cancelled') -> ExecutorCommand:
        """Abandon the sequence: from now on every update commands zero velocity."""
        if self._status in (RUNNING, IDLE):
            self._status, self._reason = CANCELLED, reason
        return self._stopped()

    def time_limit_s(self, step: Step) -> float:
        """Return the time after which ``step`` fails [s]: factor x nominal duration + margin."""
        action = self.action_set[step.action]
        if action.unit == 's':
            return step.amount + self.config.time_limit_margin_s
        nominal = action.duration_s(step.amount) / self._speed_scale(action)
        return self.config.time_limit_factor * nominal + self.config.time_limit_margin_s

    def update(self, pose, t: float) -> ExecutorCommand:
        """
        One control tick.

        :param pose: odometry pose ``(x [m], y [m], yaw [rad])`` in a fixed frame (``odom``).
        :param t: time [s], from the same clock every tick (sim or ROS time).
        :return: the command for this tick and the sequence status.
        """
        if self._status != RUNNING:
            return self._stopped()
        x, y, yaw = (float(c) for c in pose)
        t = float(t)
        if not all(math.isfinite(c) for c in (x, y, yaw, t)):
            return self._fail(f'odometry or time not finite: pose {(x, y, yaw)}, t {t}')
        if self._last_t is not None and t < self._last_t:
            return self._fail(f'time went backwards from {self._last_t} s to {t} s')
        self._last_t = t
        pose = (x, y, yaw)
        while self._index < len(self._steps):
            step = self._steps[self._index]
            action = self.action_set[step.action]
            if self._state is None:
                self._state = _StepState(start_pose=pose, start_t=t, last_pose=pose)
            else:
                self._integrate(pose)
            done, remaining = self._remaining(step, action, t)
            if done:
                self._index += 1
                self._state = None
                continue
            elapsed = t - self._state.start_t
            limit = self.time_limit_s(step)
            if elapsed > limit:
                return self._fail(
                    f'step {self._index} ({step.action} {step.amount:g} {action.unit}) did not '
                    f'complete within its {limit:.1f} s time limit '
                    f'({step.amount - remaining:.3g} of {step.amount:g} {action.unit} done)')
            v, omega = self._command(action, remaining)
            progress = 1.0 - remaining / step.amount if step.amount > 0 else 1.0
            return ExecutorCommand(v, omega, self._index, RUNNING, '',
                                   min(max(progress, 0.0), 1.0))
        self._status = FINISHED
        return self._stopped()

    def _speed_scale(self, action: Action) -> float:
        # Scale v and omega together so an arc keeps its curvature under the limits.
        scale = 1.0
        if action.v:
            scale = min(scale, self.config.max_linear_speed / abs(action.v))
        if action.omega:
            scale = min(scale, self.config.max_angular_speed / abs(action.omega))
        return scale

    def _integrate(self, pose):
        state = self._state
        lx, ly, lyaw = state.last_pose
        state.odometer_m += math.hypot(pose[0] - lx, pose[1] - ly)
        state.turned_rad += _wrap(pose[2] - lyaw)
        state.last_pose = pose

    def _remaining(self, step: Step, action: Action, t: float):
        """``(done, remaining)`` of the current step, remaining in the action's unit."""
        state = self._state
        if action.unit == 's':
            remaining = step.amount - (t - state.start_t)
            return remaining <= _TIME_EPSILON_S, max(remaining, 0.0)
        if action.unit == 'm':
            if action.omega == 0.0:
                # Straight: displacement from the start, immune to odometry jitter in place.
                sx, sy, _ = state.start_pose
                lx, ly, _ = state.last_pose
                driven = math.hypot(lx - sx, ly - sy)
            else:
                # Arc: the chord stops growing after half a circle; the odometer does not.
                driven = state.odometer_m
            remaining = step.amount - driven
            return remaining <= self.config.distance_tolerance_m, max(remaining, 0.0)
        direction = math.copysign(1.0, action.omega)
        remaining = step.amount - math.degrees(direction * state.turned_rad)
        return remaining <= self.config.angle_tolerance_deg, max(remaining, 0.0)

    def _command(self, action: Action, remaining: float):
        cfg = self.config
        if action.unit == 's':
            return 0.0, 0.0
        taper = cfg.slowdown_distance_m if action.unit == 'm' else cfg.slowdown_angle_deg
        fraction = 1.0 if taper <= 0.0 else min(1.0, max(cfg.min_speed_fraction,
                                                         remaining / taper))
        scale = self._speed_scale(action) * fraction
        if self._index in self.through:
            scale *= cfg.through_speed_fraction
        v, omega = action.v * scale, action.omega * scale
        # Never faster than the base can still stop from before the step's end.
        if action.unit == 'm' and v:
            brake = math.sqrt(2.0 * cfg.max_linear_accel * remaining)
            floor = cfg.min_speed_fraction * abs(action.v)
            v = math.copysign(min(abs(v), max(brake, floor)), v)
            omega = action.omega * abs(v / action.v)
        elif action.unit == 'deg' and omega:
            brake = math.sqrt(2.0 * cfg.max_angular_accel * math.radians(remaining))
            floor = cfg.min_speed_fraction * abs(action.omega)
            omega = math.copysign(min(abs(omega), max(brake, floor)), omega)
            v = action.v * abs(omega / action.omega)
        if action.unit == 'm' and action.omega == 0.0 and cfg.heading_gain > 0.0:
            error = _wrap(self._state.start_pose[2] - self._state.last_pose[2])
            omega = cfg.heading_gain * error
        return _clamp(v, cfg.max_linear_speed), _clamp(omega, cfg.max_angular_speed)

    def _fail(self, reason: str) -> ExecutorCommand:
        self._status, self._reason = FAILED, reason
        return self._stopped()

    def _stopped(self) -> ExecutorCommand:
        index = min(self._index, len(self._steps))
        progress = 1.0 if self._status == FINISHED else 0.0
        return ExecutorCommand(0.0, 0.0, index, self._status, self._reason, progress)
