"""The uncertainty_monitor node over real rclpy and DDS, in-process."""

import json

from geometry_msgs.msg import Vector3Stamped
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from remove_nav import conversions
from remove_nav.nodes.uncertainty_monitor import UncertaintyMonitorNode
from rosutil import executor_with, ros_context, spin_until
from std_msgs.msg import String

pytestmark = pytest.mark.ros


class Policy(Node):
    """Plays the policy node: publishes uncertainty and state, records help requests."""

    def __init__(self, **kwargs):
        super().__init__('fake_policy', **kwargs)
        self.requests, self.changepoints = [], []
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.u_pub = self.create_publisher(Vector3Stamped, 'remove/uncertainty', 10)
        self.state_pub = self.create_publisher(String, 'remove/state', latched)
        self.create_subscription(String, 'remove/help_request',
                                 lambda m: self.requests.append(json.loads(m.data)), 10)
        self.create_subscription(Vector3Stamped, 'remove/changepoint', self.changepoints.append,
                                 10)
        self.t = 0.0

    def state(self, mode):
        self.state_pub.publish(conversions.json_msg({'schema': 'remove/state/v1', 'mode': mode,
                                                     'since': self.t}))

    def sample(self, value):
        self.t += 0.05
        self.u_pub.publish(conversions.uncertainty_msg(value, 0.1, value + 0.1, self.t))


@pytest.fixture
def graph():
    with ros_context() as context:
        monitor = UncertaintyMonitorNode(context=context)
        policy = Policy(context=context)
        with executor_with(context, monitor, policy) as executor:
            yield monitor, policy, executor


def feed(executor, policy, values):
    for v in values:
        policy.sample(float(v))
        for _ in range(3):
            executor.spin_once(timeout_sec=0.005)


def free_stream(n, seed=0):
    """Obstacle-free epistemic uncertainty of the shipped policy: ~0.01 nats, heavy tailed."""
    return np.random.default_rng(seed).lognormal(np.log(0.01), 0.6, n)


def test_a_jump_raises_one_help_request_with_the_schema(graph):
    monitor, policy, executor = graph
    policy.state('NAVIGATING')
    spin_until(executor, lambda: monitor.mode == 'NAVIGATING')
    feed(executor, policy, free_stream(100))
    assert spin_until(executor, lambda: len(policy.changepoints) >= 100)
    assert policy.requests == []
    first_high = policy.t + 0.05
    feed(executor, policy, np.full(10, 1.3))            # a novel obstacle comes into view
    assert spin_until(executor, lambda: policy.requests, timeout_s=3.0)
    request = policy.requests[0]
    assert request['schema'] == 'remove/help_request/v2'
    assert request['epistemic'] == pytest.approx(1.3)
    assert request['changepoint_probability'] >= 0.8
    assert request['mean_after'] > 10 * request['mean_before']
    assert 'What should I do?' in request['message']
    # Within 5 samples of the jump, and only once.
    assert first_high <= request['stamp'] <= first_high + 4 * 0.05 + 1e-6
    feed(executor, policy, np.full(20, 1.3))
    spin_until(executor, lambda: False, timeout_s=0.2)
    assert len(policy.requests) == 1


def ask_and_move_on(monitor, policy, executor):
    """Make it ask with an obstacle, carry out the operator's steps, and let the policy move on."""
    policy.state('NAVIGATING')
    spin_until(executor, lambda: monitor.mode == 'NAVIGATING')
    feed(executor, policy, np.concatenate([free_stream(60), np.full(6, 1.3)]))
    assert spin_until(executor, lambda: policy.requests, timeout_s=3.0)
    for mode in ('WAITING_FOR_HELP', 'EXECUTING_FEEDBACK', 'NAVIGATING'):
        policy.state(mode)
        assert spin_until(executor, lambda: monitor.mode == mode)


def test_after_feedback_the_detector_resets_with_a_hold_off(graph):
    monitor, policy, executor = graph
    ask_and_move_on(monitor, policy, executor)
    # Moving on with the obstacle out of view: nothing to ask, in the hold-off or after.
    hold_off = monitor.config.changepoint.hold_off
    feed(executor, policy, free_stream(3 * hold_off, seed=3))
    spin_until(executor, lambda: False, timeout_s=0.2)
    assert len(policy.requests) == 1
    # The next obstacle is a rise again.
    feed(executor, policy, np.full(10, 1.3))
    assert spin_until(executor, lambda: len(policy.requests) == 2, timeout_s=3.0)


def test_still_unsure_once_the_hold_off_is_over_it_asks_again(graph):
    monitor, policy, executor = graph
    ask_and_move_on(monitor, policy, executor)
    # The steps did not get it past: the level is as high as when it asked. Not during the
    # hold-off, but right after it, it asks again.
    hold_off = monitor.config.changepoint.hold_off
    feed(executor, policy, np.full(hold_off, 1.3))
    spin_until(executor, lambda: False, timeout_s=0.2)
    assert len(policy.requests) == 1
    feed(executor, policy, np.full(10, 1.3))
    assert spin_until(executor, lambda: len(policy.requests) == 2, timeout_s=3.0)


def test_a_decrease_and_bad_samples_never_ask(graph):
    monitor, policy, executor = graph
    policy.state('NAVIGATING')
    spin_until(executor, lambda: monitor.mode == 'NAVIGATING')
    feed(executor, policy, np.concatenate([free_stream(50), np.full(50, 0.0005)]))
    feed(executor, policy, [float('nan'), float('inf')] * 5)
    policy.state_pub.publish(String(data='{broken'))
    spin_until(executor, lambda: False, timeout_s=0.3)
    assert policy.requests == []
    # Still working: a real jump is still caught.
    feed(executor, policy, np.full(10, 1.3))
    assert spin_until(executor, lambda: policy.requests, timeout_s=3.0)


def test_no_requests_while_the_robot_is_not_navigating(graph):
    monitor, policy, executor = graph
    policy.state('WAITING_FOR_HELP')
    spin_until(executor, lambda: monitor.mode == 'WAITING_FOR_HELP')
    feed(executor, policy, np.concatenate([free_stream(40), np.full(20, 1.3)]))
    spin_until(executor, lambda: False, timeout_s=0.2)
    assert policy.requests == []


def test_the_request_says_what_the_robot_sees_from_its_own_bumper_and_where_its_goal_is():
    """A crate 2 m ahead of base_link, the goal 5 m to the left, a chassis 0.4 m long."""
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import OccupancyGrid
    from rclpy.parameter import Parameter
    from remove_nav.core.costmap import CostmapBuilder, CostmapConfig, \
        costmap_to_occupancy_values, map_origin

    config = CostmapConfig()
    beams = 720
    angles = -np.pi + np.arange(beams) * (2 * np.pi / beams)
    ranges = np.where(np.abs(angles) < 0.15, 1.7 / np.cos(angles), np.inf)    # x = 1.7 m
    builder = CostmapBuilder(config)
    grid = builder.update(ranges, -np.pi, 2 * np.pi / beams, 0.1, 30.0, (0.0, 0.0, 0.0),
                          (0.0, 5.0))
    costmap = conversions.occupancy_grid_msg(
        costmap_to_occupancy_values(grid, config), config.size_cells, config.size_cells,
        config.resolution, map_origin(config), 0.0)
    with ros_context() as context:
        monitor = UncertaintyMonitorNode(context=context, parameter_overrides=[
            Parameter('body_half_length', value=0.2)])
        policy = Policy(context=context)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        map_pub = policy.create_publisher(OccupancyGrid, 'remove/costmap', latched)
        odom_pub = policy.create_publisher(Odometry, 'odom', latched)
        with executor_with(context, monitor, policy) as executor:
            map_pub.publish(costmap)
            odom_pub.publish(conversions.odometry_msg(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
            policy.state_pub.publish(conversions.json_msg({
                'schema': 'remove/state/v1', 'mode': 'NAVIGATING', 'since': 0.0,
                'goal': {'x': 0.0, 'y': 5.0}}))
            spin_until(executor, lambda: monitor.mode == 'NAVIGATING')
            feed(executor, policy, np.concatenate([free_stream(60), np.full(6, 1.3)]))
            assert spin_until(executor, lambda: policy.requests, timeout_s=3.0)
    view = policy.requests[0]['view']
    assert view['goal'] == {'distance': pytest.approx(5.0), 'bearing': pytest.approx(90.0)}
    assert view['obstacles'][0]['distance'] == pytest.approx(1.7 - 0.2, abs=0.15)
    assert 'My goal is 5.0 m away, 90 degrees to the left.' in \
        policy.requests[0]['description']
