"""The husky_sim node over real rclpy and DDS, in-process."""

import json

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_sim.sim_node import HuskySimNode
from rosgraph_msgs.msg import Clock
from rosutil import executor_with, ros_context, spin_until
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

pytestmark = pytest.mark.ros


class Probe(Node):
    """Records what the simulator publishes and sends it velocity commands."""

    def __init__(self, **kwargs):
        super().__init__('probe', **kwargs)
        self.scans, self.odoms, self.clocks, self.goals, self.status = [], [], [], [], []
        self.create_subscription(LaserScan, 'scan', self.scans.append, qos_profile_sensor_data)
        self.create_subscription(Odometry, 'odom', self.odoms.append, 10)
        self.create_subscription(Clock, '/clock', self.clocks.append, 10)
        self.create_subscription(String, 'remove/sim/status',
                                 lambda m: self.status.append(json.loads(m.data)), 10)
        self.cmd_pub = self.create_publisher(TwistStamped, 'cmd_vel', 10)

    def subscribe_goal(self):
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(PoseStamped, 'goal_pose', self.goals.append, latched)

    def send(self, v, omega):
        self.cmd_pub.publish(conversions.velocity_msg(v, omega, stamped=True))

    @property
    def sim_time(self):
        return conversions.to_seconds(self.clocks[-1].clock) if self.clocks else 0.0


@pytest.fixture
def sim_graph(request):
    # As fast as possible by default; a test of timing in sim time runs nearer real time so
    # the probe's view of /clock does not lag far behind the simulator's.
    rtf = getattr(request, 'param', 0.0)
    with ros_context() as context:
        sim = HuskySimNode(context=context, parameter_overrides=[
            Parameter('scenario', value='tree'), Parameter('real_time_factor', value=rtf)])
        probe = Probe(context=context)
        with executor_with(context, sim, probe) as executor:
            yield sim, probe, executor


def test_publishes_scan_odom_clock_and_latched_goal(sim_graph):
    sim, probe, executor = sim_graph
    assert spin_until(executor, lambda: len(probe.scans) >= 3 and probe.odoms and probe.clocks)
    scan = probe.scans[-1]
    assert len(scan.ranges) == 720 and scan.header.frame_id == 'base_link'
    assert scan.range_max == pytest.approx(30.0)
    assert probe.odoms[-1].header.frame_id == 'odom'
    assert probe.odoms[-1].child_frame_id == 'base_link'
    # A late subscriber still gets the goal: transient local.
    probe.subscribe_goal()
    assert spin_until(executor, lambda: probe.goals)
    gx, gy = conversions.pose_stamped_xy(probe.goals[0])
    assert (gx, gy) == pytest.approx(sim.world.goal)
    # Scans arrive at the LiDAR's 10 Hz in sim time.
    stamps = [conversions.to_seconds(s.header.stamp) for s in probe.scans[-3:]]
    assert stamps[2] - stamps[1] == pytest.approx(0.1, abs=0.026)
    # Odometry every 40 Hz tick; /clock at the 20 Hz control rate (each sim-time node handles
    # every /clock message), on the ticks of the control instants.
    odom = [conversions.to_seconds(o.header.stamp) for o in probe.odoms[-10:]]
    clock = [conversions.to_seconds(c.clock) for c in probe.clocks[-10:]]
    assert np.diff(odom) == pytest.approx(0.025, abs=1e-6)
    assert np.diff(clock) == pytest.approx(0.05, abs=1e-6)
    periods = np.array(clock) / 0.05
    assert periods == pytest.approx(np.round(periods), abs=1e-6)


@pytest.mark.parametrize('rates, wrong', [({'tick_hz': 40.0, 'clock_hz': 15.0}, 'divide tick_hz'),
                                          ({'clock_hz': 20.0, 'lockstep_hz': 15.0},
                                           'divide clock_hz')])
def test_a_clock_rate_that_does_not_fit_is_refused_with_the_reason(rates, wrong):
    from remove_nav.core.settings import ConfigError
    from remove_sim.sim_node import SimNodeConfig
    with pytest.raises(ConfigError, match=wrong):
        SimNodeConfig(**rates).check()


@pytest.mark.parametrize('sim_graph', [2.0], indirect=True)
def test_answers_cmd_vel_and_stops_on_timeout(sim_graph):
    sim, probe, executor = sim_graph
    assert spin_until(executor, lambda: probe.odoms)
    x0 = probe.odoms[-1].pose.pose.position.x
    moving = spin_until(executor, lambda: probe.odoms[-1].twist.twist.linear.x > 0.49,
                        every=lambda: probe.send(0.5, 0.0))
    assert moving, 'the simulated base never reached the commanded 0.5 m/s'
    assert probe.odoms[-1].pose.pose.position.x > x0
    # Stop sending: within the 0.5 s command timeout (sim time) the base holds zero velocity.
    assert spin_until(executor, lambda: probe.odoms[-1].twist.twist.linear.x == 0.0)
    stopped_at = conversions.to_seconds(probe.odoms[-1].header.stamp)
    # From the sim time the last command arrived at: the probe's own clock lags it on a busy
    # machine (from the probe's, 1.18 s against this 1.1 s bound with two test runs on 2 cores).
    t_last = sim._cmd_time
    assert stopped_at - t_last < 0.5 + 0.5 / 1.0 + 0.1   # timeout + deceleration at 1 m/s^2
    x_stop = probe.odoms[-1].pose.pose.position.x
    spin_until(executor, lambda: probe.sim_time > stopped_at + 1.0)
    assert probe.odoms[-1].pose.pose.position.x == pytest.approx(x_stop, abs=1e-6)


def test_status_reports_pose_and_flags(sim_graph):
    sim, probe, executor = sim_graph
    assert spin_until(executor, lambda: probe.status)
    status = probe.status[-1]
    assert status['schema'] == 'remove/sim/status/v1' and status['scenario'] == 'tree'
    assert status['collided'] is False and status['goal_reached'] is False
    assert status['distance_to_goal'] > 10.0


def test_the_operator_answers_each_request_once_even_one_it_heard_only_as_a_copy():
    from remove_sim.sim_node import ScriptedOperatorNode
    with ros_context() as context:
        operator = ScriptedOperatorNode(context=context, parameter_overrides=[
            Parameter('scenario', value='tree'), Parameter('reply_delay_s', value=0.0)])
        # The simulator's odometry (by name): beside anything else publishing odom the
        # operator refuses to run, and its once-a-second check would end this test.
        robot = Node('husky_sim', context=context)
        said = []
        robot.create_subscription(String, 'remove/instruction', lambda m: said.append(m.data),
                                  10)
        help_pub = robot.create_publisher(String, 'remove/help_request', 10)
        odom_pub = robot.create_publisher(Odometry, 'odom', 10)
        with executor_with(context, operator, robot) as executor:
            def request(stamp, republished):
                payload = {'schema': 'remove/help_request/v2', 'stamp': stamp,
                           'reason': 'uncertainty rose', 'republished': republished}
                odom_pub.publish(conversions.odometry_msg(4.5, 0.0, 0.0, 0.0, 0.0, stamp))
                help_pub.publish(conversions.json_msg(payload))

            # A copy of a request it never heard (it started late): answered.
            assert spin_until(executor, lambda: len(said) == 1,
                              every=lambda: request(3.0, True), timeout_s=10.0)
            # More copies of it, and the original: not again.
            for _ in range(5):
                request(3.0, True)
                spin_until(executor, lambda: False, timeout_s=0.1)
            request(3.0, False)
            spin_until(executor, lambda: False, timeout_s=0.3)
            assert len(said) == 1
            # A new request: answered.
            assert spin_until(executor, lambda: len(said) == 2,
                              every=lambda: request(9.0, False), timeout_s=10.0)
