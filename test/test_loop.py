"""
The RE-MOVE loop and the monitor's decisions in core, with no DDS.

Every transition, the latching stop, cancel and resume, the order of the triggers within a
tick, and the hold-off.

The embodiment is the real one: the shipped ensemble on robot-centric obstacle layers.
"""

import dataclasses
import math

import numpy as np
import pytest

from remove_nav.core.executor import StepError
from remove_nav.core.loop import ControlPeriod, HuskyEmbodiment, LoopConfig, RemoveLoop
from remove_nav.core.monitor import HelpMonitor
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.core.protocol import (action_sequence, EMERGENCY_STOP, Mode, NO_PROGRESS,
                                      ORIGIN_POLICY, UNCERTAINTY_ROSE)

GOAL = (10.0, 0.0)
START = (0.0, 0.0, 0.0)


@pytest.fixture(scope='module')
def policy():
    return EnsemblePolicy.load_default()


class Headstrong:
    """
    The shipped ensemble, except that it always picks ``forward``.

    That is the fault the emergency stop exists for (the real one turns away from what it sees
    this close).
    """

    def __init__(self, policy):
        self.policy = policy
        self.action_set, self.manifest = policy.action_set, policy.manifest

    def featurize(self, grid, distance):
        return self.policy.featurize(grid, distance)

    def act(self, features):
        return dataclasses.replace(self.policy.act(features), action='forward')


def make(policy, **settings):
    config = LoopConfig(**settings)
    loop = RemoveLoop(HuskyEmbodiment(policy, config), config)
    return loop, loop.body.costmap


def free(cfg):
    return np.zeros((cfg.size_cells, cfg.size_cells), np.float32)


def wall_ahead(cfg, x=0.65):
    """Return an obstacle layer with a wall ``x`` metres ahead of base_link, across the path."""
    layer = free(cfg)
    centres = (np.arange(cfg.size_cells) + 0.5 - 0.5 * cfg.size_cells) * cfg.resolution
    col = int(np.argmin(np.abs(centres - x)))
    layer[np.abs(centres) <= 0.6, col] = 1.0
    return layer


def still(tick):
    """Nothing moves: a zero command, or (a stopped robot gone quiet) none at all."""
    return tick.command in ((0.0, 0.0), None)


def navigating(policy, **settings):
    loop, cfg = make(policy, **settings)
    transition = loop.set_goal(GOAL, 0.0)
    assert (transition.mode, transition.reason) == (Mode.NAVIGATING, 'new goal')
    return loop, cfg


def drive(loop, pose, t, layer, dt=0.05):
    """One tick, then the base moves as commanded (unicycle, exactly)."""
    tick = loop.step(t, pose, t, layer, t)
    v, omega = tick.command
    x, y, yaw = pose
    return tick, (x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw + omega * dt)


def test_idle_until_a_goal_then_the_policy_drives_within_the_limits(policy):
    loop, cfg = make(policy, max_linear_speed=0.3, max_angular_speed=0.2)
    tick = loop.step(0.05, START, 0.05, free(cfg), 0.05)
    assert tick.mode == Mode.IDLE and still(tick) and tick.decision is None
    loop.set_goal(GOAL, 0.05)
    tick = loop.step(0.1, START, 0.1, free(cfg), 0.1)
    assert tick.mode == Mode.NAVIGATING and tick.policy_output is tick.decision
    v, omega = tick.command
    assert 0.0 < v <= 0.3 and abs(omega) <= 0.2
    assert tick.decision.command[0] > 0.3, 'the policy wanted more than the limit'


def test_the_goal_is_reached_first_even_without_a_cost_map_and_a_new_goal_drives_again(policy):
    loop, cfg = navigating(policy)
    tick = loop.step(1.0, (9.7, 0.1, 0.0), 1.0, None, None)
    assert tick.mode == Mode.GOAL_REACHED and tick.command == (0.0, 0.0)
    assert [t.mode for t in tick.transitions] == [Mode.GOAL_REACHED]
    assert still(loop.step(1.05, (9.7, 0.1, 0.0), 1.05, free(cfg), 1.05))
    assert loop.set_goal((20.0, 0.0), 1.1).mode == Mode.NAVIGATING


@pytest.mark.parametrize('pose, pose_stamp, layer_stamp, key', [
    (None, None, 1.0, 'no-odom'),
    (START, 0.4, 1.0, 'odom-stale'),
    (START, 1.0, 0.4, 'costmap-stale'),
])
def test_stale_or_missing_input_holds_zero_and_feeds_nobody(policy, pose, pose_stamp,
                                                            layer_stamp, key):
    loop, cfg = navigating(policy)
    tick = loop.step(1.0, pose, pose_stamp, free(cfg), layer_stamp)
    assert tick.command == (0.0, 0.0) and tick.hold[0] == key and tick.policy_output is None
    assert tick.mode == Mode.NAVIGATING and not tick.transitions


def test_the_emergency_stop_asks_latches_and_only_an_answer_releases_it(policy):
    loop, cfg = navigating(Headstrong(policy), help_republish_s=1.0)
    tick = loop.step(1.0, START, 1.0, wall_ahead(cfg), 1.0)
    assert tick.command == (0.0, 0.0) and tick.mode == Mode.WAITING_FOR_HELP
    assert tick.help['reason'] == EMERGENCY_STOP and tick.help['origin'] == ORIGIN_POLICY
    assert 'within 0.3 m ahead' in tick.help['message']
    # The policy's sample of that tick is not a rise for the monitor to detect.
    assert tick.decision is not None and tick.policy_output is None
    # Latched: the way clears, the robot stays; the monitor's request changes nothing.
    for k in range(1, 25):
        tick = loop.step(1.0 + 0.05 * k, START, 1.0 + 0.05 * k, free(cfg), 1.0 + 0.05 * k)
        assert still(tick) and tick.mode == Mode.WAITING_FOR_HELP
    assert loop.on_help_request({'reason': UNCERTAINTY_ROSE, 'origin': 'monitor'}, 2.3) is None
    repeats = [loop.step(2.3 + 0.05 * k, START, 2.3, free(cfg), 2.3).repeat_help
               for k in range(30)]
    assert sum(r is not None for r in repeats) == 1
    assert all(r['republished'] for r in repeats if r is not None)
    assert loop.resume(4.0).mode == Mode.NAVIGATING
    tick = loop.step(4.05, START, 4.05, free(cfg), 4.05)
    assert tick.command[0] > 0.0


def test_the_monitor_s_request_acts_on_the_next_tick_and_only_while_navigating(policy):
    loop, cfg = navigating(policy)
    tick = loop.step(1.0, START, 1.0, free(cfg), 1.0)
    assert tick.command[0] > 0.0
    transition = loop.on_help_request({'reason': UNCERTAINTY_ROSE, 'stamp': 1.0,
                                       'origin': 'monitor'}, 1.0)
    assert (transition.mode, transition.reason) == (Mode.WAITING_FOR_HELP, UNCERTAINTY_ROSE)
    tick = loop.step(1.05, START, 1.05, free(cfg), 1.05)
    assert still(tick) and tick.help is None
    # Our own re-publication, heard back on the topic, is no new request.
    assert loop.on_help_request({'reason': EMERGENCY_STOP, 'origin': ORIGIN_POLICY}, 1.1) is None


def test_the_operator_s_steps_are_carried_out_then_the_policy_moves_on(policy):
    loop, cfg = navigating(policy)
    loop.on_help_request({'reason': UNCERTAINTY_ROSE, 'origin': 'monitor'}, 1.0)
    transition = loop.on_sequence([{'action': 'forward', 'amount': 1.0}], 1.0, 'go 1 m')
    assert (transition.mode, transition.reason) == (Mode.EXECUTING_FEEDBACK,
                                                    '1 operator step(s)')
    assert loop.steps == ({'action': 'forward', 'amount': 1.0},) and loop.instruction == 'go 1 m'
    pose, t, reasons = START, 1.0, []
    for _ in range(200):
        t += 0.05
        tick, pose = drive(loop, pose, t, free(cfg))
        assert tick.policy_output is None or tick.mode == Mode.NAVIGATING
        reasons += [tr.reason for tr in tick.transitions]
        if tick.mode == Mode.NAVIGATING:
            break
    assert reasons == ['operator steps done, moving on'] and loop.help is None
    assert pose[0] == pytest.approx(1.0, abs=0.05)


def test_a_step_that_cannot_finish_stops_and_waits(policy):
    loop, cfg = navigating(policy)
    loop.on_sequence([{'action': 'forward', 'amount': 1.0}], 1.0)
    t = 1.0
    for _ in range(400):          # the base never moves: the step's time limit runs out
        t += 0.05
        tick = loop.step(t, START, t, free(cfg), t)
        if tick.transitions:
            break
    assert tick.mode == Mode.WAITING_FOR_HELP
    assert tick.transitions[0].reason.startswith('operator steps stopped: step 0 (forward')


def test_cancel_and_resume(policy):
    loop, cfg = make(policy)
    loop.on_sequence([{'action': 'turn_left', 'amount': 90}], 0.5)
    assert loop.resume(0.6) is None, 'no goal to resume to'
    assert loop.cancel(0.7).mode == Mode.WAITING_FOR_HELP
    assert still(loop.step(0.75, START, 0.75, free(cfg), 0.75))
    loop.set_goal(GOAL, 0.8)
    assert loop.mode == Mode.WAITING_FOR_HELP, 'a goal does not override a wait'
    assert loop.resume(0.9).reason == 'resumed by the operator'
    assert loop.cancel(1.0).reason == 'cancelled by the operator'


def test_no_progress_asks_and_comes_before_the_emergency_stop(policy):
    loop, cfg = navigating(Headstrong(policy), progress_timeout_s=1.0)
    for k in range(1, 20):       # the base does not move: the policy is not getting anywhere
        tick = loop.step(0.05 * k, START, 0.05 * k, free(cfg), 0.05 * k)
        assert tick.help is None
    # The same tick also has a wall ahead: the watchdog is checked first.
    tick = loop.step(1.05, START, 1.05, wall_ahead(cfg), 1.05)
    assert tick.help['reason'] == NO_PROGRESS and tick.decision is None
    assert 'not got closer to the goal in 1 s' in tick.help['message']
    assert tick.transitions[0].reason == 'no progress toward the goal'


def rising(monitor, start_t, n=200, low=0.008, high=1.0, jump_at=100):
    """Feed a stream that jumps from ``low`` to ``high``; return the request times."""
    rng = np.random.default_rng(0)
    asked = []
    for k in range(n):
        x = (low if k < jump_at else high) * float(np.exp(rng.normal(0, 0.1)))
        update = monitor.update(x, start_t + 0.05 * k)
        if update is not None and update.request is not None:
            asked.append(start_t + 0.05 * k)
    return asked


def test_the_monitor_feeds_only_while_navigating_and_asks_once():
    monitor = HelpMonitor()
    monitor.observe_mode(Mode.NAVIGATING)
    asked = rising(monitor, 0.0)
    assert len(asked) == 1 and 5.0 <= asked[0] <= 5.5, asked
    assert not monitor.listening, 'silent until the robot navigates again'
    monitor.observe_mode(Mode.WAITING_FOR_HELP)
    assert monitor.update(1.0, 10.0) is None


def test_after_help_the_monitor_restarts_with_its_hold_off():
    monitor = HelpMonitor()
    hold_off = monitor.config.changepoint.hold_off
    monitor.observe_mode(Mode.NAVIGATING)
    rising(monitor, 0.0)
    monitor.observe_mode(Mode.EXECUTING_FEEDBACK)
    note = monitor.observe_mode(Mode.NAVIGATING)
    assert note == f'feedback done: detector reset, hold-off {hold_off} samples'
    # Still high after the steps: no request within the hold-off, one after it.
    asked = rising(monitor, 20.0, n=hold_off + 60, jump_at=0)
    assert asked and asked[0] >= 20.0 + 0.05 * hold_off
    # A new goal (from GOAL_REACHED) restarts it without a hold-off.
    monitor.observe_mode(Mode.GOAL_REACHED)
    assert monitor.observe_mode(Mode.NAVIGATING) == ''


def test_the_request_carries_the_schema_the_rise_and_the_pose():
    monitor = HelpMonitor()
    rng = np.random.default_rng(1)
    request = None
    for k in range(200):
        x = (0.008 if k < 100 else 1.0) * float(np.exp(rng.normal(0, 0.1)))
        update = monitor.update(x, 0.05 * k, (1.0, 2.0, 0.5))
        request = request or (update.request if update else None)
    assert request['schema'] == 'remove/help_request/v2'
    assert request['reason'] == UNCERTAINTY_ROSE and request['origin'] == 'monitor'
    assert request['pose'] == {'x': 1.0, 'y': 2.0, 'yaw': 0.5}
    assert request['mean_after'] > 50 * request['mean_before']
    assert 'fold' in request['message']


def test_the_emergency_stop_holds_until_resume_after_release(policy):
    loop, cfg = navigating(policy)
    loop.on_sequence([{'action': 'forward', 'amount': 1.0}], 0.5)
    assert loop.on_estop(True, 1.0).reason == 'emergency stop pressed'
    assert loop.estop and still(loop.step(1.05, START, 1.05, free(cfg), 1.05))
    assert loop.resume(1.1) is None, 'not while it is pressed'
    with pytest.raises(StepError, match='emergency stop'):
        loop.on_sequence([{'action': 'forward', 'amount': 1.0}], 1.1)
    assert 'say "resume"' in loop.on_estop(False, 2.0).reason
    for k in range(40):               # released: still nothing moves
        assert still(loop.step(2.0 + 0.05 * k, START, 2.0 + 0.05 * k, free(cfg),
                               2.0 + 0.05 * k))
    assert loop.resume(4.0).mode == Mode.NAVIGATING
    assert loop.step(4.05, START, 4.05, free(cfg), 4.05).command[0] > 0.0


def test_stopped_it_says_zero_a_few_times_then_nothing(policy):
    loop, cfg = navigating(policy, stopped_zeros=3)
    assert loop.step(1.0, START, 1.0, free(cfg), 1.0).command[0] > 0.0
    loop.on_help_request({'reason': 'uncertainty rose', 'origin': 'monitor'}, 1.0)
    commands = [loop.step(1.0 + 0.05 * k, START, 1.0 + 0.05 * k, free(cfg),
                          1.0 + 0.05 * k).command for k in range(1, 41)]
    assert commands[:3] == [(0.0, 0.0)] * 3 and set(commands[3:]) == {None}
    loop.resume(3.1)
    assert loop.step(3.15, START, 3.15, free(cfg), 3.15).command[0] > 0.0
    # Stale input while driving is zero every tick, never silence.
    stale = [loop.step(3.2 + 0.05 * k, START, 3.2 + 0.05 * k, free(cfg), 2.0).command
             for k in range(10)]
    assert stale == [(0.0, 0.0)] * 10


def wall_at(cfg, pose, x_world=1.3):
    """Return a wall across the way at ``x_world`` in odom, as seen from ``pose`` (heading 0)."""
    return wall_ahead(cfg, x=x_world - pose[0])


def test_the_operator_s_steps_stop_for_what_is_in_the_way(policy):
    loop, cfg = navigating(policy)
    loop.on_sequence([{'action': 'forward', 'amount': 2.0}], 1.0, 'go forward 2 m')
    pose, t = START, 1.0
    for _ in range(200):
        t += 0.05
        tick, pose = drive(loop, pose, t, wall_at(cfg, pose))
        if tick.help is not None:
            break
    assert tick.help['reason'] == EMERGENCY_STOP and tick.mode == Mode.WAITING_FOR_HELP
    assert tick.help['message'].startswith('I stopped carrying out your steps')
    assert pose[0] < 1.3 - 0.5, 'the bumper stays clear of the wall'


def test_a_drive_the_person_said_goes_through_is_not_held_back(policy):
    loop, cfg = navigating(policy)
    loop.on_sequence([{'action': 'forward', 'amount': 2.0}], 1.0,
                     'drive through the cloth, 2 m', through=[0])
    pose, t, speeds = START, 1.0, []
    for _ in range(400):
        t += 0.05
        tick, pose = drive(loop, pose, t, wall_at(cfg, pose))
        speeds.append(tick.command[0] if tick.command else 0.0)
        assert tick.help is None
        if tick.mode == Mode.NAVIGATING:
            break
    assert pose[0] == pytest.approx(2.0, abs=0.05), 'as far as the person said'
    assert max(speeds) == pytest.approx(0.4), 'at half speed'


def test_an_empty_sequence_is_refused_and_a_waiting_robot_keeps_waiting(policy):
    # Anyone on the domain may publish {"schema": "remove/action_sequence/v1"}: with no
    # steps it would have finished at once and handed the robot back to the policy.
    loop = RemoveLoop(HuskyEmbodiment(policy, LoopConfig()), LoopConfig())
    loop.set_goal((10.0, 0.0), 0.0)
    loop.on_help_request({'reason': 'uncertainty rose', 'origin': 'monitor'}, 0.5)
    with pytest.raises(StepError, match='no steps'):
        loop.on_sequence([], 1.0)
    assert loop.mode == Mode.WAITING_FOR_HELP


def test_an_action_sequence_is_taken_the_same_way_by_every_runner(policy):
    loop, cfg = navigating(policy)
    loop.on_help_request({'reason': UNCERTAINTY_ROSE, 'origin': 'monitor'}, 1.0)
    taken = loop.take_sequence(action_sequence(1.0, 'execute', [
        {'action': 'forward', 'amount': 1.0}], instruction='go 1 m'), 1.0)
    assert taken.transition.mode == Mode.EXECUTING_FEEDBACK and not taken.stop_now
    stop = loop.take_sequence(action_sequence(1.1, 'stop'), 1.1)
    assert stop.stop_now and stop.transition.mode == Mode.WAITING_FOR_HELP
    assert loop.take_sequence(action_sequence(1.2, 'resume'), 1.2).transition.mode == \
        Mode.NAVIGATING
    with pytest.raises(StepError, match='unknown command'):
        loop.take_sequence({'command': 'jump'}, 1.3)
    assert loop.mode == Mode.NAVIGATING


class Unsure:
    """The shipped ensemble, with its epistemic uncertainty jumping after ``calm`` decisions."""

    def __init__(self, policy, calm=100):
        self.policy, self.calm, self.count = policy, calm, 0
        self.action_set, self.manifest = policy.action_set, policy.manifest
        self.rng = np.random.default_rng(0)

    def featurize(self, grid, distance):
        return self.policy.featurize(grid, distance)

    def act(self, features):
        self.count += 1
        level = 0.008 if self.count <= self.calm else 1.0
        return dataclasses.replace(self.policy.act(features),
                                   epistemic=level * float(np.exp(self.rng.normal(0, 0.1))))


def test_a_control_period_ticks_then_the_monitor_asks_and_the_loop_waits(policy):
    loop, cfg = navigating(Unsure(policy))
    changes = []
    period = ControlPeriod(loop, HelpMonitor(), changes.append)
    asked, t = None, 1.0
    for _ in range(200):
        t += 0.05
        ran = period.run(t, START, t, free(cfg), t)
        if ran.asked:
            asked = ran
            break
    assert asked is not None and asked.request['origin'] == 'monitor'
    assert asked.request['pose'] == {'x': 0.0, 'y': 0.0, 'yaw': 0.0}
    # This tick's command was decided before the request: it acts from the next tick on.
    assert asked.tick.mode == Mode.NAVIGATING and loop.mode == Mode.WAITING_FOR_HELP
    assert changes[-1].mode == Mode.WAITING_FOR_HELP and not period.monitor.listening
    held = period.run(t + 0.05, START, t + 0.05, free(cfg), t + 0.05)
    assert still(held.tick) and held.update is None and not held.asked
