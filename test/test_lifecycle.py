"""
Stopping as a Husky owner expects, every node its own process.

Zero velocity goes out before the policy exits on SIGINT or SIGTERM, and whole graphs exit
within 2 s whatever the order.
"""

import signal
import subprocess
import time

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile

from remove_nav import conversions
from remove_nav.core.costmap import (costmap_to_occupancy_values, CostmapBuilder, CostmapConfig,
                                     map_origin)
from rosutil import executor_with, ros_context, spin_until
from test_end_to_end import graph, start

pytestmark = [pytest.mark.slow, pytest.mark.ros]
CFG = CostmapConfig()
GOAL = (10.0, 0.0)


class Base(Node):
    """Plays the robot for a lone policy process: odometry, an empty cost map, a goal."""

    def __init__(self, **kwargs):
        super().__init__('base', **kwargs)
        self.cmds = []
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.odom_pub = self.create_publisher(Odometry, 'odom', 10)
        self.map_pub = self.create_publisher(OccupancyGrid, 'remove/costmap', 10)
        self.goal_pub = self.create_publisher(PoseStamped, 'goal_pose', latched)
        self.create_subscription(TwistStamped, 'cmd_vel', self.cmds.append, 50)
        grid = CostmapBuilder(CFG).compose(np.zeros((CFG.size_cells,) * 2, np.float32),
                                           (0.0, 0.0, 0.0), GOAL)
        self._values = costmap_to_occupancy_values(grid, CFG)

    def tick(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        self.odom_pub.publish(conversions.odometry_msg(0.0, 0.0, 0.0, 0.0, 0.0, now))
        self.map_pub.publish(conversions.occupancy_grid_msg(
            self._values, CFG.size_cells, CFG.size_cells, CFG.resolution, map_origin(CFG), now,
            'base_link'))
        self.goal_pub.publish(conversions.pose_stamped_msg(*GOAL, 0.0, now))


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_the_policy_sends_zero_before_it_exits(tmp_path, sig):
    proc = start('policy', 'use_sim_time:=false', log_dir=tmp_path)
    try:
        with ros_context() as context:
            base = Base(context=context)
            with executor_with(context, base) as executor:
                driving = spin_until(executor, lambda: base.cmds and
                                     base.cmds[-1].twist.linear.x > 0.3,
                                     timeout_s=60, every=base.tick)
                assert driving, (tmp_path / 'policy.log').read_text()[-2000:]
                proc.send_signal(sig)
                sent = time.monotonic()
                # Its inputs stay fresh: only the exit can bring the zero.
                spin_until(executor, lambda: proc.poll() is not None, timeout_s=5,
                           every=base.tick)
                exited = time.monotonic() - sent
                spin_until(executor, lambda: False, timeout_s=0.3)
        assert proc.poll() == 0, (tmp_path / 'policy.log').read_text()[-2000:]
        assert exited < 2.0
        last = base.cmds[-1].twist
        assert (last.linear.x, last.angular.z) == (0.0, 0.0), 'the last command is a stop'
    finally:
        if proc.poll() is None:
            proc.kill()


ORDERS = {
    'all at once': None,
    'simulator first': ['husky_sim', 'policy', 'costmap_builder', 'uncertainty_monitor',
                        'language_feedback', 'scripted_operator'],
    'simulator last': ['policy', 'scripted_operator', 'language_feedback',
                       'uncertainty_monitor', 'costmap_builder', 'husky_sim'],
    'shuffled': ['uncertainty_monitor', 'husky_sim', 'language_feedback', 'policy',
                 'scripted_operator', 'costmap_builder'],
}


@pytest.mark.parametrize('order', list(ORDERS), ids=list(ORDERS))
def test_whole_graphs_exit_within_2_s_in_any_order(tmp_path, order):
    with graph(tmp_path, scenario='tree') as procs, ros_context() as context:
        # Every node up (a signal during Python's imports is the interpreter's, not ours).
        probe = Node('probe', context=context)
        with executor_with(context, probe) as executor:
            assert spin_until(executor, lambda: set(procs) <= set(probe.get_node_names()),
                              timeout_s=60)
            spin_until(executor, lambda: False, timeout_s=2.0)   # the policy drives
        assert all(p.poll() is None for p in procs.values())
        names = ORDERS[order] or list(procs)
        took = {}
        for k, name in enumerate(names):
            # Ctrl-C for some, SIGTERM (what systemd and ros2 launch send) for others.
            procs[name].send_signal(signal.SIGTERM if k % 2 else signal.SIGINT)
            if ORDERS[order] is not None:
                began = time.monotonic()
                _wait(procs[name], 5.0)
                took[name] = time.monotonic() - began
        if ORDERS[order] is None:
            began = time.monotonic()
            for proc in procs.values():
                _wait(proc, 5.0)
            took = {'all': time.monotonic() - began}
        codes = {name: p.poll() for name, p in procs.items()}
    assert all(code == 0 for code in codes.values()), codes
    assert max(took.values()) < 2.0, took


def _wait(proc, timeout):
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        pass


@pytest.mark.parametrize('stop, other', [('platform/emergency_stop', 'platform/safety_stop'),
                                         ('platform/safety_stop', 'platform/emergency_stop')],
                         ids=['emergency_stop', 'safety_stop'])
def test_either_stop_holds_until_both_are_released_and_the_operator_says_resume(
        tmp_path, stop, other):
    import json

    from std_msgs.msg import Bool, String

    procs = [start('policy', 'use_sim_time:=false', log_dir=tmp_path),
             start('language_feedback', 'use_sim_time:=false', 'translator.llm.enabled:=false',
                   log_dir=tmp_path)]
    try:
        with ros_context() as context:
            base = Base(context=context)
            states = []
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            base.create_subscription(String, 'remove/state',
                                     lambda m: states.append(json.loads(m.data)), latched)
            estop = base.create_publisher(Bool, stop, 10)
            second = base.create_publisher(Bool, other, 10)
            words = base.create_publisher(String, 'remove/instruction', 10)
            with executor_with(context, base) as executor:
                def moving():
                    return base.cmds and base.cmds[-1].twist.linear.x > 0.3
                assert spin_until(executor, lambda: moving() and estop.get_subscription_count()
                                  and second.get_subscription_count(), timeout_s=60,
                                  every=base.tick)
                estop.publish(Bool(data=True))
                pressed, sent = time.monotonic(), len(base.cmds)
                assert spin_until(executor, lambda: base.cmds[-1].twist.linear.x == 0.0,
                                  timeout_s=5, every=base.tick)
                stopped_in = time.monotonic() - pressed
                # Within a tick: at most the one command already on its way before the zero.
                assert sum(c.twist.linear.x > 0.0 for c in base.cmds[sent:]) <= 1
                assert spin_until(executor, lambda: states and states[-1]['estop'],
                                  timeout_s=5, every=base.tick)
                assert states[-1]['mode'] == 'WAITING_FOR_HELP'
                assert stop.split('/')[-1].replace('_', ' ') in states[-1]['reason']
                # The other stop pressed too, and this one released: still pressed.
                second.publish(Bool(data=True))
                spin_until(executor, lambda: False, timeout_s=0.5, every=base.tick)
                estop.publish(Bool(data=False))
                spin_until(executor, lambda: False, timeout_s=1.0, every=base.tick)
                assert states[-1]['estop'] and not moving()
                second.publish(Bool(data=False))
                spin_until(executor, lambda: False, timeout_s=1.5, every=base.tick)
                assert not states[-1]['estop'] and 'resume' in states[-1]['reason']
                assert not moving(), 'released, it stays still by itself'
                assert spin_until(executor, lambda: words.get_subscription_count() > 0,
                                  timeout_s=10, every=base.tick)
                words.publish(String(data='resume'))
                assert spin_until(executor, moving, timeout_s=10, every=base.tick)
        # Within a control period (50 ms) and the time the messages take between processes.
        assert stopped_in < 0.5
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                _wait(proc, 5.0)


def test_waiting_it_falls_silent_on_cmd_vel_so_a_joystick_can_drive(tmp_path):
    import json

    from std_msgs.msg import String

    proc = start('policy', 'use_sim_time:=false', log_dir=tmp_path)
    try:
        with ros_context() as context:
            base = Base(context=context)
            asks = base.create_publisher(String, 'remove/help_request', 10)
            with executor_with(context, base) as executor:
                assert spin_until(executor, lambda: base.cmds and
                                  base.cmds[-1].twist.linear.x > 0.3, timeout_s=60,
                                  every=base.tick)
                asks.publish(String(data=json.dumps({
                    'schema': 'remove/help_request/v2', 'stamp': 0.0, 'origin': 'monitor',
                    'reason': 'uncertainty rose', 'message': 'test'})))
                assert spin_until(executor, lambda: base.cmds[-1].twist.linear.x == 0.0,
                                  timeout_s=5, every=base.tick)
                spin_until(executor, lambda: False, timeout_s=0.5, every=base.tick)
                heard = len(base.cmds)
                # Inputs stay fresh for 2 s: a stopped policy says nothing more.
                spin_until(executor, lambda: False, timeout_s=2.0, every=base.tick)
                last_drive = max(k for k, c in enumerate(base.cmds) if c.twist.linear.x > 0.0)
                zeros = base.cmds[last_drive + 1:]
        assert len(base.cmds) == heard, 'silent while waiting'
        assert 1 <= len(zeros) <= 3 and all(c.twist.linear.x == 0.0 for c in zeros)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            _wait(proc, 5.0)


def test_every_node_reports_on_diagnostics_in_the_robots_namespace(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray

    # Where Clearpath's aggregator listens on a Husky: <namespace>/diagnostics.
    with graph(tmp_path, scenario='tree', namespace='a200_0000') as procs, \
            ros_context() as context:
        probe = Node('probe', context=context)
        seen, global_ = {}, []

        def heard(msg):
            for status in msg.status:
                seen[status.name] = (status.level[0], status.message,
                                     {v.key: v.value for v in status.values})
        probe.create_subscription(DiagnosticArray, '/a200_0000/diagnostics', heard, 50)
        probe.create_subscription(DiagnosticArray, '/diagnostics', global_.append, 50)
        wanted = {'policy: mode', 'policy: model', 'policy: odom', 'policy: costmap',
                  'costmap_builder: scan', 'uncertainty_monitor: detector',
                  'language_feedback: language model', 'husky_sim: simulation',
                  'scripted_operator: operator'}
        with executor_with(context, probe) as executor:
            assert spin_until(executor, lambda: wanted <= set(seen), timeout_s=60), \
                sorted(seen)
            assert global_ == [], 'nothing on the global /diagnostics'
            # Running: the inputs are fresh, the model loaded, the language model off here.
            assert spin_until(executor, lambda: seen['policy: odom'][0] == 0, timeout_s=20)
        assert all(p.poll() is None for p in procs.values())
    assert 'members loaded' in seen['policy: model'][1]
    assert seen['language_feedback: language model'][2]['state'] == 'off'


class Platform(Node):
    """A robot's own odometry publisher (Clearpath's ekf_node), in the namespace a200_0000."""

    def __init__(self, **kwargs):
        super().__init__('ekf_node', namespace='a200_0000', **kwargs)
        self.odom_pub = self.create_publisher(Odometry, 'odom', 10)

    def tick(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        self.odom_pub.publish(conversions.odometry_msg(0.0, 0.0, 0.0, 0.0, 0.0, now))

    def until_it_exits(self, proc, executor, log, timeout_s):
        """Publish odometry until ``proc`` exits (killed after ``timeout_s``); its log."""
        try:
            spin_until(executor, lambda: proc.poll() is not None, timeout_s=timeout_s,
                       every=self.tick)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=5)
        return log.read_text()


@pytest.mark.parametrize('name', ['husky_sim', 'scripted_operator'])
def test_a_simulator_refuses_to_start_beside_a_robot(tmp_path, name):
    with ros_context() as context:
        platform = Platform(context=context)
        with executor_with(context, platform) as executor:
            spin_until(executor, lambda: False, timeout_s=0.5, every=platform.tick)
            proc = start(name, log_dir=tmp_path, namespace='a200_0000')
            log = platform.until_it_exits(proc, executor, tmp_path / f'{name}.log', 30)
    assert proc.returncode == 2, log
    assert 'refuses to run: /a200_0000/ekf_node publishes /a200_0000/odom' in log, log
    assert 'Traceback' not in log


@pytest.mark.parametrize('name', ['husky_sim', 'scripted_operator'])
def test_a_simulator_stops_when_a_robot_appears_beside_it(tmp_path, name):
    from diagnostic_msgs.msg import DiagnosticArray
    proc = start(name, log_dir=tmp_path, namespace='a200_0000')
    try:
        with ros_context() as context:
            probe = Node('probe', context=context)
            heard = []
            probe.create_subscription(DiagnosticArray, '/a200_0000/diagnostics', heard.append,
                                      10)
            with executor_with(context, probe) as executor:
                assert spin_until(executor, lambda: heard, timeout_s=30), 'it never ran'
            platform = Platform(context=context)
            with executor_with(context, platform) as executor:
                log = platform.until_it_exits(proc, executor, tmp_path / f'{name}.log', 10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 2 and 'refuses to run' in log, log


def test_the_stack_warns_about_another_navigator_in_its_namespace(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, TwistStamped

    procs = {name: start(name, 'use_sim_time:=false', log_dir=tmp_path, namespace='a200_0000')
             for name in ('policy', 'costmap_builder')}
    try:
        with ros_context() as context:
            # Nav2 in the same namespace: bt_navigator takes goal_pose, the velocity smoother
            # drives cmd_vel.
            nav2 = Node('bt_navigator', namespace='a200_0000', context=context)
            nav2.create_subscription(PoseStamped, 'goal_pose', lambda _: None, 10)
            smoother = Node('velocity_smoother', namespace='a200_0000', context=context)
            smoother.create_publisher(TwistStamped, 'cmd_vel', 10)
            seen = {}

            def heard(msg):
                for status in msg.status:
                    seen[status.name] = (status.level[0], status.message)
            nav2.create_subscription(DiagnosticArray, 'diagnostics', heard, 50)
            with executor_with(context, nav2, smoother) as executor:
                def warned(name):
                    return seen.get(f'{name}: navigators', (0,))[0] == 1
                assert spin_until(executor, lambda: warned('policy') and
                                  warned('costmap_builder'), timeout_s=60), seen
    finally:
        for proc in procs.values():
            proc.send_signal(signal.SIGINT)
            _wait(proc, 5.0)
    for name in ('policy', 'costmap_builder'):
        message = seen[f'{name}: navigators'][1]
        assert '/a200_0000/bt_navigator subscribes to /a200_0000/goal_pose' in message
        assert '/a200_0000/velocity_smoother publishes /a200_0000/cmd_vel' in message
        log = (tmp_path / f'{name}.log').read_text()
        assert log.count('another navigator shares this namespace') == 1, log
