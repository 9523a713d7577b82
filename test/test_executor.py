"""The step executor against a simulated unicycle: amounts reached, limits kept, failures named."""

import math

import pytest

from remove_nav.core.actions import load_action_set
from remove_nav.core.executor import (CANCELLED, ExecutorConfig, FAILED, FINISHED, RUNNING,
                                      StepError, StepExecutor)
from remove_nav.core.settings import ConfigError

DT = 0.05  # the 20 Hz control period


@pytest.fixture(scope='module')
def husky():
    return load_action_set('husky')


class Unicycle:
    """
    Integrates (v, omega) commands into an odometry pose, with an optional first-order lag.

    The lag stands in for a real base that does not reach the commanded speed at once.
    """

    def __init__(self, x=0.0, y=0.0, yaw=0.0, lag_s=0.0, accel=None):
        self.x, self.y, self.yaw = x, y, yaw
        self.v = self.omega = 0.0
        self.lag_s = lag_s
        self.accel = accel          # (linear [m/s^2], angular [rad/s^2]) limits, or None
        self.travelled = 0.0

    def step(self, v_cmd, omega_cmd, dt=DT):
        alpha = 1.0 if self.lag_s == 0 else min(1.0, dt / self.lag_s)
        dv, dw = alpha * (v_cmd - self.v), alpha * (omega_cmd - self.omega)
        if self.accel is not None:
            dv = max(-self.accel[0] * dt, min(self.accel[0] * dt, dv))
            dw = max(-self.accel[1] * dt, min(self.accel[1] * dt, dw))
        self.v += dv
        self.omega += dw
        self.x += self.v * math.cos(self.yaw) * dt
        self.y += self.v * math.sin(self.yaw) * dt
        self.travelled += abs(self.v) * dt
        self.yaw = math.atan2(math.sin(self.yaw + self.omega * dt),
                              math.cos(self.yaw + self.omega * dt))

    @property
    def pose(self):
        return (self.x, self.y, self.yaw)


def run(executor, robot, t0=0.0, max_ticks=2000):
    """Drive until the executor is done; return the final command and every command sent."""
    sent = []
    t = t0
    for _ in range(max_ticks):
        cmd = executor.update(robot.pose, t)
        sent.append(cmd)
        if cmd.done:
            return cmd, sent
        robot.step(cmd.v, cmd.omega)
        t += DT
    raise AssertionError('executor did not finish')


def test_forward_2_m_reaches_2_m_and_finishes(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'forward', 'amount': 2.0}])
    robot = Unicycle(x=1.0, y=-3.0, yaw=0.7)
    final, sent = run(executor, robot)
    assert final.status == FINISHED and final.finished and not final.failed
    assert math.hypot(robot.x - 1.0, robot.y + 3.0) == pytest.approx(2.0, abs=0.03)
    # At 0.8 m/s, 2 m take 2.5 s; the taper adds a little, far below the time limit.
    assert 2.5 <= len(sent) * DT <= 4.0
    assert max(c.v for c in sent) == pytest.approx(0.8)


def test_forward_with_a_lagging_base_does_not_overshoot(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'forward', 'amount': 2.0}])
    robot = Unicycle(lag_s=0.2)
    run(executor, robot)
    for _ in range(20):                      # the base coasts to a stop after the last command
        robot.step(0.0, 0.0)
    assert robot.x == pytest.approx(2.0, abs=0.05)


@pytest.mark.parametrize('steps, check', [
    ([{'action': 'forward', 'amount': 2.0}], lambda r: abs(r.x - 2.0)),
    ([{'action': 'forward', 'amount': 0.5}], lambda r: abs(r.x - 0.5)),
    ([{'action': 'turn_left', 'amount': 90.0}], lambda r: abs(math.degrees(r.yaw) - 90.0) / 50),
])
def test_it_brakes_in_time_for_clearpath_s_jazzy_accelerations(husky, steps, check):
    # Clearpath's Jazzy A200 controller: 1 m/s^2 and 1 rad/s^2.
    executor = StepExecutor(husky)
    executor.start(steps)
    robot = Unicycle(accel=(1.0, 1.0))
    final, _ = run(executor, robot)
    assert final.finished
    for _ in range(40):                      # whatever it still carries once it is done
        robot.step(0.0, 0.0)
    assert check(robot) < 0.03               # 3 cm, or 1.5 degrees (4 cm without braking)


def test_backward_drives_backwards(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'backward', 'amount': None}])    # default 0.5 m
    robot = Unicycle()
    final, sent = run(executor, robot)
    assert final.finished
    assert robot.x == pytest.approx(-0.5, abs=0.03)
    assert all(c.v <= 0 for c in sent)


@pytest.mark.parametrize('start_yaw', [0.0, math.radians(150.0), math.radians(-170.0)])
def test_turn_left_90_deg_turns_90_deg_across_the_wrap(husky, start_yaw):
    executor = StepExecutor(husky)
    executor.start([{'action': 'turn_left', 'amount': 90.0}])
    robot = Unicycle(yaw=start_yaw)
    final, sent = run(executor, robot)
    assert final.finished
    turned = math.degrees(math.atan2(math.sin(robot.yaw - start_yaw),
                                     math.cos(robot.yaw - start_yaw)))
    assert turned == pytest.approx(90.0, abs=3.0)
    assert all(c.omega >= 0 for c in sent)


def test_turn_right_270_deg_counts_unwrapped_yaw(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'turn_right', 'amount': 270.0}])
    robot = Unicycle(yaw=0.1)
    total = 0.0
    t = 0.0
    while True:
        cmd = executor.update(robot.pose, t)
        if cmd.done:
            break
        before = robot.yaw
        robot.step(cmd.v, cmd.omega)
        total += math.atan2(math.sin(robot.yaw - before), math.cos(robot.yaw - before))
        t += DT
    assert cmd.finished
    assert math.degrees(total) == pytest.approx(-270.0, abs=3.0)


def test_turn_slows_down_near_the_end(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'turn_left', 'amount': 90.0}])
    _, sent = run(executor, Unicycle())
    running = [c.omega for c in sent if c.status == RUNNING]
    assert running[0] == pytest.approx(0.8)
    assert running[-1] < 0.3 * running[0]


def test_forward_left_arc_measures_metres_driven(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'forward_left', 'amount': 4.0}])   # more than half a circle
    robot = Unicycle()
    final, _ = run(executor, robot)
    assert final.finished
    assert robot.travelled == pytest.approx(4.0, abs=0.05)
    # Curvature kept while tapering: the arc's radius is v / omega = 1.2 m throughout.
    assert math.hypot(robot.x, robot.y - 1.2) == pytest.approx(1.2, abs=0.02)


def test_a_sequence_runs_step_by_step_then_stops(husky):
    executor = StepExecutor(husky)
    steps = executor.start([{'action': 'forward', 'amount': 1.0},
                            {'action': 'stop', 'amount': 0.5},
                            {'action': 'turn_left', 'amount': None},
                            {'action': 'forward', 'amount': 0.5}])
    assert steps[2].amount == 90.0
    robot = Unicycle()
    final, sent = run(executor, robot)
    assert final.finished and final.step_index == 4
    assert [c.step_index for c in sent] == sorted(c.step_index for c in sent)
    stop_ticks = [c for c in sent if c.step_index == 1]
    assert len(stop_ticks) * DT == pytest.approx(0.5, abs=DT + 1e-9)
    assert all(c.v == 0 and c.omega == 0 for c in stop_ticks)
    assert (robot.x, robot.y) == pytest.approx((1.0, 0.5), abs=0.05)
    assert executor.update(robot.pose, 100.0).v == 0.0


def test_time_limit_fails_when_the_pose_never_changes(husky):
    executor = StepExecutor(husky, ExecutorConfig(time_limit_factor=2.0, time_limit_margin_s=1.0))
    executor.start([{'action': 'forward', 'amount': 1.0}])
    limit = executor.time_limit_s(executor.steps[0])
    assert limit == pytest.approx(2.0 * 1.0 / 0.8 + 1.0)
    t, cmd = 0.0, None
    while t < 10.0:
        cmd = executor.update((0.0, 0.0, 0.0), t)
        if cmd.done:
            break
        assert cmd.v > 0
        t += DT
    assert cmd.status == FAILED and cmd.failed
    assert t == pytest.approx(limit, abs=DT + 1e-9)
    assert 'time limit' in cmd.reason and 'forward' in cmd.reason
    assert (cmd.v, cmd.omega) == (0.0, 0.0)
    assert executor.update((0.0, 0.0, 0.0), t + 1).status == FAILED


def test_velocities_never_exceed_the_limits(husky):
    config = ExecutorConfig(max_linear_speed=0.5, max_angular_speed=0.3, heading_gain=10.0)
    executor = StepExecutor(husky, config)
    executor.start([{'action': a, 'amount': None} for a in husky.names])
    robot = Unicycle()
    final, sent = run(executor, robot)
    assert final.finished
    assert max(abs(c.v) for c in sent) <= 0.5
    assert max(abs(c.omega) for c in sent) <= 0.3
    # forward_left is scaled, not clipped, so it keeps its radius: 0.6/0.5 -> 0.36/0.3.
    arc = [c for c in sent if c.step_index == 1 and c.v > 0]
    assert all(c.v / c.omega == pytest.approx(1.2) for c in arc)


def test_heading_is_held_on_straight_steps(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'forward', 'amount': 2.0}])
    robot = Unicycle()
    t = 0.0
    while True:
        cmd = executor.update(robot.pose, t)
        if cmd.done:
            break
        robot.step(cmd.v, cmd.omega + 0.1)   # the base drifts left
        t += DT
    assert abs(robot.yaw) < math.radians(10)


def test_cancel_stops(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'forward', 'amount': 5.0}])
    robot = Unicycle()
    for i in range(10):
        cmd = executor.update(robot.pose, i * DT)
        robot.step(cmd.v, cmd.omega)
    assert cmd.v > 0
    stopped = executor.cancel('operator said stop')
    assert (stopped.v, stopped.omega, stopped.status) == (0.0, 0.0, CANCELLED)
    after = executor.update(robot.pose, 1.0)
    assert (after.v, after.omega) == (0.0, 0.0) and after.done
    assert after.reason == 'operator said stop'
    executor.start([{'action': 'forward', 'amount': 0.1}])
    assert executor.update(robot.pose, 2.0).v > 0


def test_odometry_problems_fail_the_sequence(husky):
    executor = StepExecutor(husky)
    executor.start([{'action': 'forward', 'amount': 1.0}])
    executor.update((0.0, 0.0, 0.0), 5.0)
    cmd = executor.update((0.0, 0.0, 0.0), 4.0)
    assert cmd.failed and 'backwards' in cmd.reason
    executor.start([{'action': 'forward', 'amount': 1.0}])
    cmd = executor.update((float('nan'), 0.0, 0.0), 0.0)
    assert cmd.failed and 'not finite' in cmd.reason


def test_idle_and_empty_sequences_command_zero(husky):
    executor = StepExecutor(husky)
    assert executor.update((0, 0, 0), 0.0).v == 0.0
    executor.start([])
    assert executor.update((0, 0, 0), 0.0).finished


@pytest.mark.parametrize('steps, match', [
    ([{'action': 'fly', 'amount': 1.0}], "'fly' is not in the husky action set"),
    ([{'action': 'forward', 'amount': 9.0}], r'amount must be in \[0, 5.0\] m, got 9.0'),
    ([{'action': 'forward', 'amount': -1}], 'amount must be in'),
    ([{'action': 'forward', 'amount': 'far'}], 'finite number or null'),
    ([{'action': 'forward', 'amount': True}], 'finite number or null'),
    ([{'action': 'forward', 'speed': 1}], 'unknown key'),
    (['forward'], 'expected'),
    ([{'action': 'forward', 'amount': 0.1}] * 21, 'more than the husky action set allows'),
    ([{'action': 'stop', 'amount': 30.0}] * 3, 'would take 90.0 s'),
])
def test_invalid_steps_are_refused_with_the_step_named(husky, steps, match):
    executor = StepExecutor(husky)
    with pytest.raises(StepError, match=match):
        executor.start(steps)
    assert executor.update((0, 0, 0), 0.0).v == 0.0


def test_grid_action_sets_are_refused():
    with pytest.raises(StepError, match='cells'):
        StepExecutor(load_action_set('grid'))


def test_config_is_validated():
    with pytest.raises(ConfigError, match='max_linear_speed must be in'):
        ExecutorConfig(max_linear_speed=0.0)


def test_the_progress_watch_asks_only_when_the_goal_stops_coming_closer():
    from remove_nav.core.safety import ProgressWatch
    watch = ProgressWatch(timeout_s=15.0, distance=0.5)
    # Closing in at 0.5 m/s: never stalled.
    assert not any(watch.stalled(20.0 - 0.5 * t, t) for t in range(0, 30))
    # Then wandering about 5 m from the goal (the last real progress at t = 30): stalled
    # 15 s later, and from then on.
    assert [t for t in range(30, 60) if watch.stalled(5.2 + 0.1 * (t % 2), t)] == \
        list(range(45, 60))
    watch.restart()
    assert not watch.stalled(5.2, 60.0), 'someone else drove: start over'
    assert not ProgressWatch(0.0, 0.5).stalled(5.0, 1e9), '0 disables it'
