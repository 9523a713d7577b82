"""
The whole graph, every node its own process over real DDS: the RE-MOVE loop end to end, and
what happens when parts of it die or are fed garbage.
"""

import contextlib
import json
import os
import pathlib
import signal
import subprocess
import sys

import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String

from conftest import REPO
from rosutil import executor_with, ros_context, spin_until

pytestmark = [pytest.mark.slow, pytest.mark.ros]
BIN = pathlib.Path(sys.executable).parent
PARAMS = REPO / 'config' / 'remove_nav.yaml'


def start(name, *params, log_dir):
    args = [str(BIN / name), '--ros-args', '--params-file', str(PARAMS)]
    if name != 'husky_sim':
        args += ['-p', 'use_sim_time:=true']
    for p in params:
        args += ['-p', p]
    log = open(log_dir / f'{name}.log', 'w')
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))


@contextlib.contextmanager
def graph(tmp_path, scenario='tree', operator=True, seed=0):
    sim = ['scenario:=' + scenario, f'seed:={seed}', 'lockstep_hz:=20.0',
           'real_time_factor:=0.0']
    procs = {'husky_sim': start('husky_sim', *sim, log_dir=tmp_path)}
    for name in ('costmap_builder', 'policy', 'uncertainty_monitor'):
        procs[name] = start(name, log_dir=tmp_path)
    procs['language_feedback'] = start('language_feedback', 'translator.llm.enabled:=false',
                                       log_dir=tmp_path)
    if operator:
        procs['scripted_operator'] = start('scripted_operator', 'scenario:=' + scenario,
                                           log_dir=tmp_path)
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


def _json(text):
    try:
        payload = json.loads(text)
    except ValueError:
        return None
    return payload if isinstance(payload, dict) else None


def _keep(sink):
    # The test's own garbage comes back on these topics: keep only what parses.
    return lambda m: sink.append(_json(m.data)) if _json(m.data) is not None else None


class Watcher(Node):
    def __init__(self, **kwargs):
        super().__init__('watcher', **kwargs)
        self.status, self.states, self.helps, self.sequences, self.feedback = None, [], [], [], []
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, 'remove/sim/status',
                                 lambda m: setattr(self, 'status', json.loads(m.data)), 10)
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
            'remove/feedback')}
        self.pubs['remove/state'] = self.create_publisher(String, 'remove/state', latched)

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
            assert all(h.get('schema') == 'remove/help_request/v1' for h in heard)
            assert all(q.get('command') == 'execute' for q in watcher.sequences)
            assert all(alive(procs).values()), alive(procs)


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
        with executor_with(context, watcher) as executor:
            # Wait until the robot asks for help and holds still.
            assert spin_until(executor, lambda: watcher.mode == 'WAITING_FOR_HELP',
                              timeout_s=90)
            spin_until(executor, lambda: False, timeout_s=1.0)
            held = dict(watcher.status['pose'])
            garbage = ['{not json', '[1, 2]', '', '{"schema": "remove/action_sequence/v1", '
                       '"steps": [{"action": "teleport", "amount": 1e9}]}', 'null',
                       '{"schema": "remove/state/v1", "mode": "NAVIGATING"}', '\u0000' * 10]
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
            # (It moved once in many runs, not reproduced since: say what the robot did.)
            assert (pose['x'], pose['y']) == pytest.approx((held['x'], held['y']), abs=0.02), (
                f'held {held}, now {pose}; modes {[s.get("mode") for s in watcher.states]}; '
                f'policy log: {logs[-3000:]}')
            assert 'ignored' in logs      # every bad message gets a logged reason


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
