"""
THE RE-MOVE loop: who drives, when the robot stops and asks, how it answers and moves on.

Every runner steps this one class: the ``policy`` node, the in-process episode of the
benchmarks, the offline replay and the grid world (DESIGN.md section 3). Those without DDS run
a control period through :class:`ControlPeriod` (the tick, then the monitor, then what its
request does), and every runner hands an operator's action sequence to
:meth:`RemoveLoop.take_sequence`.

Modes (:class:`~remove_nav.core.protocol.Mode`)::

    IDLE               no goal yet
    NAVIGATING         the policy acts on every control tick
    WAITING_FOR_HELP   zero velocity until an action sequence (or an explicit resume) arrives
    EXECUTING_FEEDBACK the step executor carries out the operator's steps, closed-loop on odometry
    GOAL_REACHED       zero velocity until a new goal

The loop never reads a clock or a topic: each call gets the time, and :meth:`RemoveLoop.step`
gets what the robot knows (pose and its stamp, the obstacle layer and its stamp). What a robot
*is* (its policy, its executor, its limits) comes from an embodiment:
:class:`HuskyEmbodiment` here, the grid world's in :mod:`remove_nav.runners.gridworld_episode`.

Order within a tick, the same for every runner: goal reached, stale input, no progress, the
policy's decision, the emergency stop. A help request of the monitor is an event
(:meth:`RemoveLoop.on_help_request`) that acts from the next tick on, as over DDS.
"""

import dataclasses
import math
from typing import Any, Callable, List, Mapping, Optional, Tuple

from remove_nav.core import husky
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig, ScanError
from remove_nav.core.executor import ExecutorConfig, StepError, StepExecutor
from remove_nav.core.helped import HelpedObstacles
from remove_nav.core.monitor import HelpMonitor, MonitorUpdate
from remove_nav.core.protocol import (EMERGENCY_STOP, Mode, NO_PROGRESS, ORIGIN_POLICY,
                                      policy_help, republished, through_indices,
                                      UNCERTAINTY_ROSE)
from remove_nav.core.safety import obstacle_in_path, ProgressWatch, velocity_limit
from remove_nav.core.settings import setting, Settings
from remove_nav.core.view import AHEAD, BEHIND, describe, goal_in_base


CONTROL_HZ = 20.0
"""The control rate every runner ticks at [Hz] (Nav2's controller default): the ``policy``
node's ``control_hz``, the lockstep's and the in-process episode's period."""


@dataclasses.dataclass(frozen=True)
class LoopConfig(Settings):
    """The loop's settings (the ``policy`` node's parameters)."""

    control_hz: float = setting(CONTROL_HZ, 'Control rate [Hz] (Nav2 controller default).',
                                low=1.0, high=200.0, read_only=True)
    max_linear_speed: float = setting(husky.MAX_LINEAR_SPEED, 'No command ever exceeds this '
                                      '|v| [m/s].', low=0.0, high=5.0)
    max_angular_speed: float = setting(husky.MAX_ANGULAR_SPEED, 'No command ever exceeds this '
                                       '|omega| [rad/s].', low=0.0, high=5.0)
    costmap_timeout_s: float = setting(0.5, 'A cost map older than this means zero velocity '
                                       '[s].', low=0.01, high=10.0)
    odom_timeout_s: float = setting(0.5, 'Odometry older than this means zero velocity [s].',
                                    low=0.01, high=10.0)
    goal_tolerance: float = setting(0.5, 'The goal is reached within this distance [m].',
                                    low=0.0, high=10.0)
    help_republish_s: float = setting(5.0, 'While waiting, re-publish the help request this '
                                      'often [s].', low=0.5, high=600.0)
    estop_distance: float = setting(0.3, 'Stop and latch when an obstacle cell is closer than '
                                    'this ahead of the chassis in the direction of travel, '
                                    'while the policy drives [m]; 0 disables.', low=0.0,
                                    high=5.0)
    progress_timeout_s: float = setting(15.0, 'Ask for help when the policy drives this long '
                                        'without getting progress_distance closer to the goal '
                                        '[s]; 0 disables.', low=0.0, high=3600.0)
    progress_distance: float = setting(0.5, 'Progress that counts [m].', low=0.01, high=100.0)
    stopped_zeros: int = setting(3, 'On stopping (waiting for help, goal reached, idle), send '
                                 'this many zero commands, then nothing, so a person can drive '
                                 "with a joystick or teleop on the same cmd_vel (as Nav2's "
                                 'controller does).', low=1, high=1_000_000)
    help_timeout_s: float = setting(0.0, 'When nobody answers a help request this long, move '
                                    'on with the policy [s]; 0: wait for ever (a real robot '
                                    'should).', low=0.0, high=3600.0)
    body_half_length: float = setting(husky.HALF_LENGTH, 'Chassis front/back from base_link '
                                      '[m] (Husky A200: 0.5).', low=0.0, high=5.0)
    body_half_width: float = setting(husky.HALF_WIDTH, 'Chassis side from base_link [m] '
                                     '(Husky A200: 0.34).', low=0.0, high=5.0)
    executor: ExecutorConfig = setting(ExecutorConfig(), 'Executing operator steps.')


@dataclasses.dataclass(frozen=True)
class Decision:
    """
    The policy's output at one tick.

    :param command: what it would send: ``(v, omega)`` [m/s, rad/s] for the Husky, a move
        name in the grid world.
    :param action: name of the chosen action.
    :param epistemic: mutual information of the ensemble [nats] (what the monitor watches).
    :param aleatoric: mean member entropy [nats].
    :param total: entropy of the mean [nats].
    """

    command: Any
    action: str
    epistemic: float
    aleatoric: float = math.nan
    total: float = math.nan


@dataclasses.dataclass(frozen=True)
class Transition:
    """A change of mode: when, to what, why."""

    t: float
    mode: Mode
    reason: str


@dataclasses.dataclass(frozen=True)
class Tick:
    """
    What one control tick decided.

    :param command: what to send to the base, within the limits; the embodiment's zero unless
        something may drive; None once a stopped robot has said stop ``stopped_zeros`` times
        (send nothing).
    :param mode: the mode after the tick.
    :param transitions: the changes of mode during the tick, in order.
    :param help: the loop's own new help request (emergency stop, no progress), or None.
    :param repeat_help: the request to re-publish while waiting, when it is due, or None.
    :param decision: what the policy output, when it acted.
    :param policy_output: the decision for the monitor: only when the robot is still
        navigating after the tick (a sample of a tick that stopped is not a rise to detect).
    :param hold: ``(key, why)`` when stale or unusable input held the robot, else None.
    """

    t: float
    command: Any
    mode: Mode
    transitions: Tuple[Transition, ...] = ()
    help: Optional[dict] = None  # noqa: A003 - the tick's public field, read as ``tick.help``
    repeat_help: Optional[dict] = None
    decision: Optional[Decision] = None
    policy_output: Optional[Decision] = None
    hold: Optional[Tuple[str, str]] = None


ARC_MARGIN = 0.15
"""[m] beyond the straight strip ahead, what the emergency stop watches for an arc's corners."""

HOLD_KEYS = ('no-odom', 'odom-stale', 'costmap-stale', 'unusable-input')
"""The keys of :attr:`Tick.hold`, one per kind of input problem."""


def _age(t, stamp) -> str:
    """How old an input is, or how far in the future it is stamped (a clock or a stranger)."""
    return f'{t - stamp:.2f} s old' if stamp <= t else \
        f'stamped {stamp - t:.2f} s in the future'


class InputError(ValueError):
    """The policy cannot act on this input (say why); the loop holds still for the tick."""


class NoMemory:
    """An embodiment that remembers nothing of what it was helped with (the grid world)."""

    def forget(self):
        pass

    def waiting(self, pose, obstacles):
        pass

    def helped(self):
        pass

    def unanswered(self):
        pass

    def executing(self, pose, obstacles):
        pass

    @staticmethod
    def views(pose, obstacles, goal=None):
        return obstacles, obstacles


class HuskyEmbodiment:
    """
    The Husky with the ensemble policy: cost map in, ``(v, omega)`` out.

    :param policy: an :class:`~remove_nav.core.policy.EnsemblePolicy` (``featurize``, ``act``,
        ``action_set``, ``manifest``).
    :param config: the loop's settings (limits, estop distance, chassis, executor).
    """

    zero = (0.0, 0.0)

    def __init__(self, policy, config: LoopConfig):
        self.policy = policy
        self.config = config
        self.costmap = CostmapConfig.from_mapping(policy.manifest.get('costmap', {}),
                                                  'policy manifest costmap')
        self._builder = CostmapBuilder(self.costmap)
        self.executor = StepExecutor(policy.action_set, config.executor)
        self.memory = HelpedObstacles(self.costmap)

    @staticmethod
    def goal_distance(pose, goal) -> float:
        return math.hypot(goal[0] - pose[0], goal[1] - pose[1])

    def decide(self, pose, obstacles, goal, distance) -> Decision:
        try:
            grid = self._builder.compose(obstacles, pose, goal)
        except ScanError as exc:
            raise InputError(str(exc)) from None
        out = self.policy.act(self.policy.featurize(grid, distance))
        action = self.policy.action_set[out.action]
        return Decision((action.v, action.omega), action.name, out.epistemic, out.aleatoric,
                        out.total)

    def blocked(self, obstacles, command) -> str:
        """Why the command must not be sent (an obstacle in the path), or ''."""
        cfg = self.config
        v = command[0]
        # The layer's obstacles are grown by the inflation radius already: across the path,
        # only the part of the chassis' half-width beyond it is left to check, and a margin
        # for the corners an arc swings out.
        half_width = max(self.costmap.resolution, cfg.body_half_width
                         - self.costmap.inflation_radius + ARC_MARGIN)
        if obstacle_in_path(obstacles, self.costmap, v, cfg.estop_distance,
                            cfg.body_half_length, half_width):
            return (f'I stopped: something is within {cfg.estop_distance:g} m '
                    f'{"ahead" if v > 0 else "behind"}. Tell me how to get past it.')
        return ''

    def describe(self, obstacles, way: Optional[str] = None, pose=None, goal=None):
        """
        Describe the view of an obstacle layer for a help request (None: no layer).

        :param way: for a stop, the way the robot was going (``ahead``, ``behind``).
        :param pose: ``(x, y, yaw)`` of the robot in ``odom``, with ``goal`` ``(x, y)`` there:
            the description says where the goal is; None for either: it does not.
        """
        if obstacles is None:
            return None
        cfg = self.config
        return describe(obstacles, self.costmap, way, cfg.body_half_length,
                        cfg.body_half_width, goal=goal_in_base(goal, pose))

    def clamp(self, command):
        return velocity_limit(command[0], command[1], self.config.max_linear_speed,
                              self.config.max_angular_speed)

    @staticmethod
    def executed(result):
        """Return the command of a step executor's result (an ``ExecutorCommand``)."""
        return result.v, result.omega


class RemoveLoop:
    """
    The RE-MOVE mode machine, stepped once per control tick (see the module docstring).

    Every method that can change the mode returns the :class:`Transition` it made, or None.

    :param embodiment: the robot (:class:`HuskyEmbodiment` or the grid world's).
    :param config: the loop's settings.
    """

    def __init__(self, embodiment, config: Optional[LoopConfig] = None):
        self.body = embodiment
        self.config = config or LoopConfig()
        self.mode = Mode.IDLE
        self.mode_since = 0.0
        self.mode_reason = 'no goal yet'
        self.goal: Optional[Tuple[float, float]] = None
        self.help: Optional[dict] = None
        self.instruction = ''
        self.progress = ProgressWatch(self.config.progress_timeout_s,
                                      self.config.progress_distance)
        self._help_sent = -math.inf
        self._transitions: List[Transition] = []
        self._zeros = 0               # zero commands sent since the robot stopped
        self.estop = False            # the platform's emergency stop is pressed
        self._estop_latched = False   # pressed since the last resume: only "resume" releases

    # --- events ----------------------------------------------------------------------------
    def set_goal(self, goal, t: float) -> Optional[Transition]:
        """Set a new goal ``(x, y)`` [m] (odometry frame): drive to it unless someone else is."""
        goal = (float(goal[0]), float(goal[1]))
        if goal != self.goal:
            self.body.memory.forget()
        self.goal = goal
        if self.mode in (Mode.IDLE, Mode.GOAL_REACHED):
            return self._set(Mode.NAVIGATING, 'new goal', t)
        return None

    def on_estop(self, pressed: bool, t: float,
                 what: str = 'emergency stop') -> Optional[Transition]:
        """
        Take a change of the platform's stops (pressed when either is).

        The stops are ``platform/emergency_stop`` and ``platform/safety_stop``: while pressed,
        zero and nothing else; after release the robot stays still until the operator says
        "resume".

        :param what: the stop that changed, for the reason ("safety stop pressed").
        """
        pressed = bool(pressed)
        if pressed == self.estop:
            return None
        self.estop = pressed
        if pressed:
            self._estop_latched = True
            self.body.executor.cancel(f'{what} pressed')
            return self._set(Mode.WAITING_FOR_HELP, f'{what} pressed', t)
        return self._set(Mode.WAITING_FOR_HELP,
                         f'{what} released: say "resume" to go on', t)

    def on_help_request(self, request: dict, t: float) -> Optional[Transition]:
        """Stop and wait, as the monitor asked for help (ignored unless the policy drives)."""
        if request.get('origin') == ORIGIN_POLICY or self.mode != Mode.NAVIGATING:
            return None
        self.help = dict(request)
        self._help_sent = t
        return self._set(Mode.WAITING_FOR_HELP, request.get('reason') or UNCERTAINTY_ROSE, t)

    def on_sequence(self, steps, t: float, instruction: str = '',
                    through=()) -> Transition:
        """
        Carry out the operator's steps from the next tick on, replacing any running ones.

        The emergency stop guards them, but for the steps the person said go through something.

        :param steps: ``[{'action': name, 'amount': number or None}, ...]``.
        :param through: indices of the steps that drive through something (they run slower).
        :raises StepError: for steps the executor cannot carry out, for none at all (an empty
            sequence would hand a waiting robot back to the policy: that is "resume"), or
            while the emergency stop holds the robot (nothing changes).
        """
        if self._estop_latched:
            raise StepError('the emergency stop holds the robot: release it and say "resume" '
                            'first')
        if not isinstance(steps, (list, tuple)) or not steps:
            raise StepError('no steps: say which way to go and how far, or "resume" to hand '
                            'back to the policy')
        steps = self.body.executor.start(steps, through)
        self.body.memory.helped()
        self.instruction = str(instruction)
        return self._set(Mode.EXECUTING_FEEDBACK, f'{len(steps)} operator step(s)', t)

    def take_sequence(self, payload: Mapping, t: float) -> 'Taken':
        """
        Take an operator's action sequence (``remove/action_sequence/v1``).

        ``cancel`` or ``stop`` stops what is going on and waits, ``resume`` hands back to the
        policy, ``execute`` (the default) carries out the steps: the policy node, the replay,
        the episode and the grid world all take an answer here.

        :raises StepError: for an unknown command or steps that cannot be carried out
            (nothing changes).
        """
        command = payload.get('command', 'execute')
        if command in ('cancel', 'stop'):
            return Taken(self.cancel(t), stop_now=True)
        if command == 'resume':
            return Taken(self.resume(t))
        if command != 'execute':
            raise StepError(f'unknown command {command!r}: execute, cancel, stop or resume')
        return Taken(self.on_sequence(payload.get('steps', []), t,
                                      payload.get('instruction', ''), through_indices(payload)))

    def cancel(self, t: float) -> Optional[Transition]:
        """Stop what is going on and wait for help (the operator said stop or cancel)."""
        self.body.executor.cancel('cancelled by the operator')
        if self.mode in (Mode.EXECUTING_FEEDBACK, Mode.NAVIGATING):
            return self._set(Mode.WAITING_FOR_HELP, 'cancelled by the operator', t)
        return None

    def resume(self, t: float, reason: str = 'resumed by the operator',
               answered: bool = True) -> Optional[Transition]:
        """
        Hand control back to the policy (also after a latched stop).

        :param answered: False when nobody answered (the help timeout): what the robot asked
            about is not taken as known.
        """
        if self.estop:
            return None               # still pressed: nothing moves
        if self.mode in (Mode.WAITING_FOR_HELP, Mode.EXECUTING_FEEDBACK) and \
                self.goal is not None:
            self._estop_latched = False
            self.body.executor.cancel('resumed')
            if answered:
                self.body.memory.helped()
            else:
                self.body.memory.unanswered()
            self.help = None
            return self._set(Mode.NAVIGATING, reason, t)
        return None

    # --- the tick --------------------------------------------------------------------------
    def step(self, t: float, pose, pose_stamp: Optional[float], obstacles=None,
             obstacles_stamp: Optional[float] = None) -> Tick:
        """
        One control tick.

        :param t: now [s].
        :param pose: the latest ``(x, y, yaw)`` in the odometry frame, or None for none yet.
        :param pose_stamp: when that pose was measured [s].
        :param obstacles: the latest obstacle layer (the Husky's ``(L, L)`` robot-centric
            grid; anything the embodiment reads), or None for none yet.
        :param obstacles_stamp: when it was measured [s].
        """
        self._transitions = []
        body, mode = self.body, self.mode
        if mode == Mode.WAITING_FOR_HELP:
            timeout = self.config.help_timeout_s
            if timeout > 0 and t - self.mode_since >= timeout and not self._estop_latched:
                self.resume(t, f'nobody answered in {timeout:g} s: moving on', answered=False)
                return self._tick(t, body.zero)
            if not self._stale_pose(t, pose, pose_stamp):
                body.memory.waiting(pose, obstacles)
            repeat = None
            if self.help is not None and t - self._help_sent >= self.config.help_republish_s:
                self._help_sent = t
                repeat = republished(self.help)
            return self._tick(t, self._stopped(), repeat_help=repeat)
        if mode in (Mode.IDLE, Mode.GOAL_REACHED):
            return self._tick(t, self._stopped())
        hold = self._stale_pose(t, pose, pose_stamp)
        if hold:
            return self._tick(t, body.zero, hold=hold)
        if mode == Mode.EXECUTING_FEEDBACK:
            fresh = obstacles is not None and \
                abs(t - obstacles_stamp) <= self.config.costmap_timeout_s
            return self._follow(t, pose, obstacles if fresh else None)
        return self._navigate(t, pose, obstacles, obstacles_stamp)

    def _stopped(self):
        """Return a stopped robot's command: zero a few times, then nothing."""
        self._zeros += 1
        return self.body.zero if self._zeros <= self.config.stopped_zeros else None

    def _stale_pose(self, t, pose, stamp) -> Optional[Tuple[str, str]]:
        if pose is None:
            return 'no-odom', 'holding zero velocity: no odometry yet (odom)'
        if abs(t - stamp) > self.config.odom_timeout_s:
            return 'odom-stale', f'holding zero velocity: odometry is {_age(t, stamp)}'
        return None

    def _follow(self, t, pose, obstacles) -> Tick:
        body = self.body
        body.memory.executing(pose, obstacles)
        result = body.executor.update(pose, t)
        command = body.executed(result)
        if not result.done and result.step_index not in body.executor.through:
            # The person's steps are guarded too, by the same stop as the policy.
            _, for_stop = body.memory.views(pose, obstacles, self.goal)
            why = body.blocked(for_stop, command) if obstacles is not None else ''
            if why:
                body.executor.cancel('emergency stop')
                return self._ask(t, pose, EMERGENCY_STOP,
                                 why.replace('I stopped:', 'I stopped carrying out your steps:'),
                                 'emergency stop: obstacle in the way of the steps',
                                 seen=body.describe(obstacles, _way(command), pose,
                                                    self.goal))
        if result.finished:
            self.help = None
            self._set(Mode.NAVIGATING if self.goal is not None else Mode.IDLE,
                      'operator steps done, moving on', t)
        elif result.done:
            self._set(Mode.WAITING_FOR_HELP, f'operator steps stopped: {result.reason}', t)
        return self._tick(t, body.clamp(command))

    def _navigate(self, t, pose, obstacles, obstacles_stamp) -> Tick:
        cfg, body = self.config, self.body
        distance = body.goal_distance(pose, self.goal)
        if distance <= cfg.goal_tolerance:
            self._set(Mode.GOAL_REACHED, f'within {distance:.2f} m of the goal', t)
            return self._tick(t, body.zero)
        if obstacles is None or abs(t - obstacles_stamp) > cfg.costmap_timeout_s:
            age = 'no cost map yet' if obstacles is None else \
                f'cost map is {_age(t, obstacles_stamp)}'
            return self._tick(t, body.zero, hold=(
                'costmap-stale', f'holding zero velocity: {age} (remove/costmap)'))
        if self.progress.stalled(distance, t):
            return self._ask(t, pose, NO_PROGRESS, (
                f'I have not got closer to the goal in {cfg.progress_timeout_s:g} s. Tell me '
                'which way to go.'), 'no progress toward the goal',
                seen=body.describe(obstacles, AHEAD, pose, self.goal))
        # What the person helped with is known, and what is out of the way does not matter:
        # neither is the policy's to see. The stop sees all but what the person had the robot
        # drive through.
        for_policy, for_stop = body.memory.views(pose, obstacles, self.goal)
        try:
            decision = body.decide(pose, for_policy, self.goal, distance)
        except InputError as exc:
            return self._tick(t, body.zero, hold=('unusable-input',
                                                  f'holding zero velocity: {exc}'))
        why = body.blocked(for_stop, decision.command)
        if why:
            return self._ask(t, pose, EMERGENCY_STOP, why, 'emergency stop: obstacle in the '
                             'path', decision, body.describe(obstacles, _way(decision.command),
                                                             pose, self.goal))
        return self._tick(t, body.clamp(decision.command), decision=decision,
                          policy_output=decision)

    def _ask(self, t, pose, reason, message, mode_reason, decision=None, seen=None) -> Tick:
        self.help = policy_help(t, pose, reason, message,
                                decision.epistemic if decision is not None else None, seen)
        self._help_sent = t
        self._set(Mode.WAITING_FOR_HELP, mode_reason, t)
        return self._tick(t, self.body.zero, help=self.help, decision=decision)

    # --- bookkeeping -----------------------------------------------------------------------
    def _set(self, mode: Mode, reason: str, t: float) -> Transition:
        self.mode, self.mode_reason, self.mode_since = mode, reason, float(t)
        self._zeros = 0
        # Whoever takes over, the no-progress watch starts again.
        self.progress.restart()
        transition = Transition(float(t), mode, reason)
        self._transitions.append(transition)
        return transition

    def _tick(self, t, command, **fields) -> Tick:
        return Tick(float(t), command, self.mode, tuple(self._transitions), **fields)

    @property
    def steps(self) -> Tuple:
        """Return the operator's steps being executed (``[{'action', 'amount'}]``)."""
        return tuple(s.to_mapping() for s in self.body.executor.steps)


def _way(command) -> str:
    """Return the way a command drives: ``behind`` when backwards, else ``ahead``."""
    return BEHIND if command[0] < 0 else AHEAD


NO_POSE = object()
"""For :meth:`ControlPeriod.run`: the help request reports no pose (the grid world's cells)."""


@dataclasses.dataclass(frozen=True)
class Taken:
    """
    What an action sequence did.

    :param transition: the change of mode, or None when nothing changed.
    :param stop_now: True for a stop or cancel: the base gets zero at once, not at the tick.
    """

    transition: Optional[Transition]
    stop_now: bool = False


@dataclasses.dataclass(frozen=True)
class Period:
    """
    What one control period did.

    :param tick: the loop's tick.
    :param update: the monitor's update on the tick's epistemic uncertainty, or None.
    :param request: the help request of the period: the monitor's, when the loop took it,
        else the loop's own (``tick.help``), else None.
    :param asked: True when the monitor asked and the loop stopped to wait.
    """

    tick: Tick
    update: Optional[MonitorUpdate] = None
    request: Optional[dict] = None
    asked: bool = False


class ControlPeriod:
    """
    One control period of RE-MOVE as a runner without DDS steps it: tick, monitor, request.

    The loop ticks; the monitor hears every change of mode and then the tick's epistemic
    uncertainty; a request it makes stops the loop, from the next tick on (this tick's command
    is decided, as one hop over DDS leaves it in the graph). The graph splits the same period
    across processes: the ``policy`` node ticks, the ``uncertainty_monitor`` node listens, and
    the request travels back on ``remove/help_request``.

    :param loop: the loop.
    :param monitor: the monitor, or None for the policy alone (nobody listens).
    :param on_change: called with each change of mode, after the monitor heard it.
    """

    def __init__(self, loop: RemoveLoop, monitor: Optional[HelpMonitor] = None,
                 on_change: Optional[Callable[[Transition], None]] = None):
        self.loop, self.monitor, self.on_change = loop, monitor, on_change

    def changed(self, *transitions: Optional[Transition]):
        """Tell the monitor and the runner of each change of mode (None: nothing changed)."""
        for transition in transitions:
            if transition is None:
                continue
            if self.monitor is not None:
                self.monitor.observe_mode(transition.mode)
            if self.on_change is not None:
                self.on_change(transition)

    def set_goal(self, goal, t: float):
        """Give the loop a goal ``(x, y)`` [m]."""
        self.changed(self.loop.set_goal(goal, t))

    def take(self, payload: Mapping, t: float) -> Taken:
        """Hand an action sequence to the loop (:meth:`RemoveLoop.take_sequence`)."""
        taken = self.loop.take_sequence(payload, t)
        self.changed(taken.transition)
        return taken

    def resume(self, t: float, reason: str, answered: bool = True):
        """Hand control back to the policy (:meth:`RemoveLoop.resume`)."""
        self.changed(self.loop.resume(t, reason, answered))

    def run(self, t: float, pose, pose_stamp: Optional[float], obstacles=None,
            obstacles_stamp: Optional[float] = None, request_pose=None,
            may_ask: bool = True) -> Period:
        """
        Run one control period at ``t``.

        :param pose: ``pose``, ``pose_stamp``, ``obstacles``, ``obstacles_stamp``: as
            :meth:`RemoveLoop.step` takes them.
        :param request_pose: the pose a help request reports (``pose`` when None; none for
            :data:`NO_POSE`).
        :param may_ask: False: the monitor still hears the sample (and falls silent after a
            request, as always), but its request does not reach the loop.
        """
        tick = self.loop.step(t, pose, pose_stamp, obstacles, obstacles_stamp)
        self.changed(*tick.transitions)
        out = tick.policy_output
        if out is None or self.monitor is None:
            return Period(tick, request=tick.help)
        if request_pose is None:
            request_pose = pose
        update = self.monitor.update(out.epistemic, t,
                                     None if request_pose is NO_POSE else request_pose,
                                     lambda: self.loop.body.describe(obstacles, None, pose,
                                                                     self.loop.goal))
        if update is None or update.request is None or not may_ask:
            return Period(tick, update, tick.help)
        transition = self.loop.on_help_request(update.request, t)
        self.changed(transition)
        if transition is None:
            return Period(tick, update, tick.help)
        return Period(tick, update, update.request, asked=True)
