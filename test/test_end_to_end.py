"""
The whole graph, every node its own process over real DDS.

The RE-MOVE loop end to end, and what happens when parts of it die or are fed garbage.
"""

import contextlib
import json
import os
import pathlib
import signal
import subprocess
import sys

from conftest import REPO
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from remove_nav import conversions
from rosutil import executor_with, ros_context, spin_until
from std_msgs.msg import String

pytestmark = [pytest.mark.slow, pytest.mark.ros]
BIN = pathlib.Path(sys.executable).parent
PARAMS = REPO / 'config' / 'remove_nav.yaml'


def start(name, *params, log_dir, namespace=''):
    args = [str(BIN / name), '--ros-args', '--params-file', str(PARAMS)]
    if namespace:
        args += ['-r', f'__ns:=/{namespace}']
    if name != 'husky_sim':
        args += ['-p', 'use_sim_time:=true']
    for p in params:
        args += ['-p', p]
    log = open(log_dir / f'{name}.log', 'w')
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))


@contextlib.contextmanager
def graph(tmp_path, scenario='tree', operator=True, seed=0, namespace='', monitor=True):
    sim = ['scenario:=' + scenario, f'seed:={seed}', 'lockstep_hz:=20.0',
           'real_time_factor:=0.0']
    run = {'log_dir': tmp_path, 'namespace': namespace}
    procs = {'husky_sim': start('husky_sim', *sim, **run)}
    for name in ('costmap_builder', 'policy') + (('uncertainty_monitor',) if monitor else ()):
        procs[name] = start(name, **run)
    procs['language_feedback'] = start('language_feedback', 'translator.llm.enabled:=false',
                                       **run)
    if operator:
        procs['scripted_operator'] = start('scripted_operator', 'scenario:=' + scenario, **run)
    try:
        yield procs
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


# What one stranger on the robot's DDS domain could send: nested too deep for Python's parser
# (it raises RecursionError), too long, and of the protocol's schemas with the wrong types.
OVERSIZED = ['[' * 10000 + ']' * 10000, '{"a":' * 5000 + '1' + '}' * 5000,
             '{"schema": "' + 'x' * 20000 + '"}']
MISTYPED = ['{"schema": "remove/help_request/v2", "pose": {"x": "a", "y": []}, '
            '"message": {"a": 1}, "stamp": "now", "reason": 5}',
            '{"schema": "remove/action_sequence/v1", "command": ["execute"], "steps": {"a": 1}}',
            '{"schema": "remove/action_sequence/v1", "steps": [1, "a", null, {"action": {}}], '
            '"through": "all", "instruction": 7}',
            '{"schema": "remove/state/v1", "mode": ["NAVIGATING"], "estop": "yes"}',
            '{"schema": "remove/feedback/v1", "status": [], "message": null}',
            '{"schema": "remove/sim/status/v1", "pose": 1, "goal_reached": "no"}',
            # No steps at all (last: nothing after it undoes it): it would finish at once and
            # hand the waiting robot back to the policy.
            '{"schema": "remove/action_sequence/v1"}',
            '{"schema": "remove/action_sequence/v1", "command": "execute", "steps": []}']
JSON_TOPICS = ('remove/help_request', 'remove/action_sequence', 'remove/feedback',
               'remove/state', 'remove/sim/status')


def consoles(tmp_path, namespace=''):
    """Start the one-robot and the fleet console, as a person starts them in a terminal."""
    args = ['--ros-args', '-r', f'__ns:=/{namespace}'] if namespace else []
    out = {}
    for name, extra in (('operator_console', []), ('fleet_console', ['--fleet'])):
        log = open(tmp_path / f'{name}.log', 'w')
        out[name] = subprocess.Popen([str(BIN / 'operator_console')] + extra + args,
                                     stdin=subprocess.PIPE, stdout=log,
                                     stderr=subprocess.STDOUT, env=dict(os.environ))
    return out


def _json(text):
    try:
        payload = json.loads(text)
    except (ValueError, RecursionError):
        return None
    return payload if isinstance(payload, dict) else None


def _keep(sink):
    # The test's own garbage comes back on these topics: keep only what parses (and is not
    # the oversized one).
    def keep(msg):
        payload = _json(msg.data) if len(msg.data) <= 10000 else None
        if payload is not None:
            sink.append(payload)
    return keep


class Watcher(Node):
    def __init__(self, **kwargs):
        super().__init__('watcher', **kwargs)
        self.status, self.states, self.helps, self.sequences, self.feedback = None, [], [], [], []
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, 'remove/sim/status', self._status, 10)
        self.create_subscription(String, 'remove/state',
                                 _keep(self.states), latched)
        self.create_subscription(String, 'remove/help_request',
                                 _keep(self.helps), 10)
        self.create_subscription(String, 'remove/action_sequence',
                                 _keep(self.sequences), 10)
        self.create_subscription(String, 'remove/feedback',
                                 _keep(self.feedback), 200)
        self.pubs = {t: self.create_publisher(String, t, 10) for t in (
            'remove/instruction', 'remove/help_request', 'remove/action_sequence',
            'remove/feedback', 'remove/sim/status')}
        self.pubs['remove/state'] = self.create_publisher(String, 'remove/state', latched)

    def _status(self, msg):
        payload = _json(msg.data)
        if payload is not None and payload.get('schema') == 'remove/sim/status/v1' and \
                'pose' in payload and isinstance(payload['pose'], dict):
            self.status = payload

    def matched(self):
        return all(self.pubs[t].get_subscription_count() > 0 for t in (
            'remove/instruction', 'remove/help_request', 'remove/action_sequence',
            'remove/state'))

    @property
    def mode(self):
        return self.states[-1]['mode'] if self.states else None


def alive(procs):
    return {name: proc.poll() is None for name, proc in procs.items()}


def test_help_request_instruction_steps_goal(tmp_path):
    with ros_context() as context:
        # The watcher exists before the graph, so it matches every publisher as it appears.
        watcher = Watcher(context=context)
        with graph(tmp_path) as procs, executor_with(context, watcher) as executor:
            people = consoles(tmp_path)
            procs.update(people)
            # One stranger's messages first, on every JSON topic: nothing may die of them, and
            # the run goes on as before.
            assert spin_until(executor, watcher.matched, timeout_s=60)
            for topic in JSON_TOPICS:
                for text in OVERSIZED:
                    watcher.pubs[topic].publish(String(data=text))
            reached = spin_until(executor, lambda: watcher.status is not None and (
                watcher.status['goal_reached'] or watcher.status['collided']), timeout_s=240)
            logs = {p.stem: p.read_text() for p in tmp_path.glob('*.log')}
            assert reached, f'status {watcher.status}; logs {logs}'
            assert watcher.status['goal_reached'] and not watcher.status['collided']
            # Each node's own account: the monitor asked, the operator answered in words, the
            # policy carried the steps out and moved on. (A run can be over in a few seconds
            # of wall clock once the simulator runs free, before a late subscriber has heard a
            # one-off message; the logs do not race.)
            assert 'help requested' in logs['uncertainty_monitor'], logs
            assert 'operator says' in logs['scripted_operator'], logs
            policy = logs['policy']
            assert 'WAITING_FOR_HELP -> EXECUTING_FEEDBACK' in policy, policy
            assert 'EXECUTING_FEEDBACK -> NAVIGATING' in policy, policy
            # The operator's last steps may carry it into the goal; then the policy says so.
            assert spin_until(executor, lambda: watcher.mode == 'GOAL_REACHED', timeout_s=60)
            heard = [h for h in watcher.helps if not h.get('republished')]
            assert all(h.get('schema') == 'remove/help_request/v2' for h in heard)
            assert all(q.get('command') == 'execute' for q in watcher.sequences)
            assert all(alive(procs).values()), alive(procs)
            for proc in people.values():
                proc.stdin.close()


def test_killing_the_policy_stops_the_base(tmp_path):
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    # Obstacle-free, a goal 19.8 m away: the policy drives on for long enough to be seen
    # driving, however late this process discovers the others.
    with ros_context() as context, \
            graph(tmp_path, scenario='train', seed=8, operator=False) as procs:
        watcher = Watcher(context=context)
        odom, cmds = [], []
        watcher.create_subscription(Odometry, 'odom', odom.append, 50)
        watcher.create_subscription(TwistStamped, 'cmd_vel', cmds.append, 50)
        with executor_with(context, watcher) as executor:
            assert spin_until(executor, lambda: cmds and odom and
                              odom[-1].twist.twist.linear.x > 0.3,
                              timeout_s=60), 'the robot never drove'
            procs['policy'].kill()
            # In lockstep the simulator waits 1 s (wall) for the next command, then runs free;
            # its 0.5 s (sim) command timeout then holds zero velocity.
            assert spin_until(executor, lambda: odom[-1].twist.twist.linear.x == 0.0,
                              timeout_s=30)
            t_stop = odom[-1].header.stamp.sec + odom[-1].header.stamp.nanosec * 1e-9
            # From the policy's last command (this process may read odometry late, so the
            # odometry in hand at the kill can be a second behind the simulator).
            t_kill = cmds[-1].header.stamp.sec + cmds[-1].header.stamp.nanosec * 1e-9
            # Timeout, then braking from at most the top speed, 1 m/s, at 1 m/s^2.
            assert t_stop - t_kill <= 0.5 + 1.0 / 1.0 + 0.1
            x = odom[-1].pose.pose.position.x
            spin_until(executor, lambda: False, timeout_s=2.0)
            assert odom[-1].pose.pose.position.x == pytest.approx(x, abs=1e-3)


def test_garbage_on_every_topic_crashes_nothing_and_moves_nothing(tmp_path):
    with ros_context() as context, graph(tmp_path, operator=False) as procs:
        watcher = Watcher(context=context)
        people = consoles(tmp_path)
        procs.update(people)
        from geometry_msgs.msg import TwistStamped
        cmds = []
        watcher.create_subscription(TwistStamped, 'cmd_vel', cmds.append, 100)
        with executor_with(context, watcher) as executor:
            # Wait until the robot asks for help and stands still: the same pose over a
            # second of sim time.
            assert spin_until(executor, lambda: watcher.mode == 'WAITING_FOR_HELP',
                              timeout_s=90)
            held, since = None, None

            def at_rest():
                nonlocal held, since
                pose, t = dict(watcher.status['pose']), watcher.status['time']
                if held is None or abs(pose['x'] - held['x']) + abs(pose['y'] - held['y']) > 1e-4:
                    held, since = pose, t
                return t - since >= 1.0
            assert spin_until(executor, at_rest, timeout_s=30)
            n = len(cmds)
            garbage = ['{not json', '[1, 2]', '', '{"schema": "remove/action_sequence/v1", '
                       '"steps": [{"action": "teleport", "amount": 1e9}]}', 'null',
                       '{"schema": "remove/state/v1", "mode": "NAVIGATING"}', '\u0000' * 10
                       ] + OVERSIZED + MISTYPED
            for topic, pub in watcher.pubs.items():
                if topic != 'remove/instruction':
                    for text in garbage:
                        pub.publish(String(data=text))
            for i in range(100):
                watcher.pubs['remove/instruction'].publish(String(
                    data=['fly to the moon', 'rm -rf /', 'forward 99 m', 'x' * 5000,
                          'go forward at 5 m/s'][i % 5]))
            spin_until(executor, lambda: False, timeout_s=5.0)
            assert all(alive(procs).values()), alive(procs)
            translated = [q for q in watcher.sequences if 'source' in q]   # not our garbage
            assert translated == [], 'no bad instruction may become an action sequence'
            rejected = [f for f in watcher.feedback if f.get('status') == 'rejected']
            assert len(rejected) >= 50 and all(f['message'] for f in rejected)
            pose = watcher.status['pose']
            logs = (tmp_path / 'policy.log').read_text()
            # Nothing may drive it: if it ever moves, say what drove it and what it did.
            driven = [(conversions.to_seconds(c.header.stamp), c.twist.linear.x,
                       c.twist.angular.z) for c in cmds[n:] if c.twist.linear.x or
                      c.twist.angular.z]
            assert driven == [] and (pose['x'], pose['y']) == pytest.approx(
                (held['x'], held['y']), abs=0.02), (
                f'held {held}, now {pose}; commands {driven[:10]}; publishers of cmd_vel '
                f'{[i.node_name for i in watcher.get_publishers_info_by_topic("/cmd_vel")]}; '
                f'modes {[s.get("mode") for s in watcher.states]}; policy log: {logs[-3000:]}')
            assert 'ignored' in logs      # every bad message gets a logged reason
            assert 'Traceback' not in ''.join(p.read_text() for p in tmp_path.glob('*.log'))
            for proc in people.values():
                proc.stdin.close()


def test_losing_the_scan_means_zero_velocity(tmp_path):
    from geometry_msgs.msg import TwistStamped
    with ros_context() as context, \
            graph(tmp_path, scenario='train', seed=8, operator=False) as procs:
        watcher = Watcher(context=context)
        cmds = []
        watcher.create_subscription(TwistStamped, 'cmd_vel', cmds.append, 50)
        with executor_with(context, watcher) as executor:
            # Driving, and the simulator's 5 Hz status heard (the kill time is read from it).
            assert spin_until(executor, lambda: any(c.twist.linear.x > 0 for c in cmds) and
                              watcher.status is not None, timeout_s=60), 'the policy never drove'
            # No more cost maps (the scan's only consumer dies): the policy's input is stale.
            procs['costmap_builder'].kill()
            t_kill = watcher.status['time']
            assert spin_until(executor, lambda: cmds[-1].twist.linear.x == 0.0 and
                              cmds[-1].twist.angular.z == 0.0, timeout_s=30)
            stopped = cmds[-1].header.stamp.sec + cmds[-1].header.stamp.nanosec * 1e-9
            # costmap_timeout_s + a scan period + a control tick, plus the age of the 5 Hz
            # status the kill time was read from (it can only make the kill look earlier).
            assert stopped - t_kill <= 0.5 + 0.1 + 0.05 + 0.2 + 0.1
            n = len(cmds)
            spin_until(executor, lambda: False, timeout_s=2.0)
            assert all(c.twist.linear.x == 0.0 for c in cmds[n:])


BLIND_TREE = """\
name: tree_velodyne
description: The tree scenario seen by a laser blind within 0.9 m (a Velodyne's min_range).
time_limit_s: 90
goal_tolerance: 0.5
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 14.0, y: 0.0}
lidar: {beams: 720, fov_deg: 360, range_min: 0.9, range_max: 30.0, height: 0.5, rate_hz: 10,
        noise_std: 0.01, drop_close: true}
obstacles:
  - {name: tree, shape: cylinder, x: 7.0, y: 0.0, radius: 0.5, height: 4.0, kind: solid}
"""


def test_a_laser_blind_within_0_9_m_is_said_and_the_steps_still_stop_before_the_tree(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    scenario = tmp_path / 'tree_velodyne.yaml'
    scenario.write_text(BLIND_TREE)
    with ros_context() as context, graph(tmp_path, scenario=str(scenario),
                                         operator=False) as procs:
        watcher = Watcher(context=context)
        blind = {}

        def heard(msg):
            for status in msg.status:
                if status.name.endswith('blind zone'):
                    blind[status.name] = (status.level[0], status.message)
        watcher.create_subscription(DiagnosticArray, 'diagnostics', heard, 50)
        with executor_with(context, watcher) as executor:
            def waiting_after(n):
                return lambda: watcher.mode == 'WAITING_FOR_HELP' and len(
                    [s for s in watcher.states if s.get('mode') == 'WAITING_FOR_HELP']) > n
            assert spin_until(executor, waiting_after(0), timeout_s=120)
            # Asked for help before the tree; told to drive into it, twice.
            for n, words in ((1, 'go forward 4 meters'), (2, 'go forward 1 meter')):
                spin_until(executor, lambda: False, timeout_s=1.0)
                watcher.pubs['remove/instruction'].publish(String(data=words))
                assert spin_until(executor, waiting_after(n), timeout_s=60), watcher.states[-3:]
            spin_until(executor, lambda: not watcher.status['collided'] and len(blind) == 2,
                       timeout_s=10)
            status = watcher.status
            assert all(alive(procs).values()), alive(procs)
        policy = (tmp_path / 'policy.log').read_text()
        costmap = (tmp_path / 'costmap_builder.log').read_text()
    assert not status['collided'], f'{status}; {policy[-3000:]}'
    assert policy.count('emergency stop: obstacle in the way of the steps') == 2, policy[-3000:]
    assert status['distance_to_goal'] > 6.5 - 0.5     # still before the tree
    assert blind['costmap_builder: blind zone'][0] == 1, blind
    assert blind['policy: blind zone'][0] == 1, blind
    assert 'ahead of the front bumper is blind' in costmap
    assert 'cannot see' in policy
