"""The policy node's RE-MOVE loop over real rclpy and DDS, in-process."""

import itertools
import json
import math
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from remove_nav import conversions
from remove_nav.core.actions import load_action_set
from remove_nav.core.costmap import (costmap_to_occupancy_values, CostmapConfig, map_origin,
                                     point_to_cell)
from remove_nav.core.policy import PolicyConfig
from remove_nav.core.safety import obstacle_in_path, velocity_limit
from remove_nav.core.training import train_policy
from remove_nav.nodes.policy import PolicyNode
from remove_sim import load_scenario
from remove_sim.demonstrations import collect
from rosutil import executor_with, ros_context, spin_until
from std_msgs.msg import String

pytestmark = pytest.mark.ros
CFG = CostmapConfig()


@pytest.fixture(scope='module')
def small_policy():
    """Train a small ensemble for real on a few expert episodes: it drives toward goals."""
    husky = load_action_set('husky')
    demos = collect(load_scenario('train'), husky, episodes=6, seed=3)
    policy, _ = train_policy(
        demos.costmaps.astype(np.float32), demos.goal_distances, demos.actions, husky,
        PolicyConfig(members=3, components=6, hidden_width=32, epochs=8),
        episode_ids=demos.episode_ids, manifest={'costmap': CFG.to_mapping()})
    return policy


class Robot(Node):
    """Plays the robot and the other nodes: odometry, cost maps, goal; records commands."""

    def __init__(self, **kwargs):
        super().__init__('robot', **kwargs)
        self.cmds, self.uncertainty, self.states = [], [], []
        self.pose = [0.0, 0.0, 0.0]
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.odom_pub = self.create_publisher(Odometry, 'odom', 10)
        self.map_pub = self.create_publisher(OccupancyGrid, 'remove/costmap', 10)
        self.goal_pub = self.create_publisher(PoseStamped, 'goal_pose', latched)
        self.help_pub = self.create_publisher(String, 'remove/help_request', 10)
        self.seq_pub = self.create_publisher(String, 'remove/action_sequence', 10)
        self.create_subscription(TwistStamped, 'cmd_vel', self.cmds.append, 10)
        self.create_subscription(Vector3Stamped, 'remove/uncertainty', self.uncertainty.append,
                                 10)
        self.create_subscription(String, 'remove/state',
                                 lambda m: self.states.append(json.loads(m.data)), latched)
        self._last = None

    def now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def tick(self, obstacles=(), send_map=True):
        """Integrate the last command like a base would, then publish odom and a map."""
        t = self.now()
        if self._last is not None and self.cmds:
            v, omega = conversions.twist_values(self.cmds[-1])
            dt = t - self._last
            self.pose[0] += v * math.cos(self.pose[2]) * dt
            self.pose[1] += v * math.sin(self.pose[2]) * dt
            self.pose[2] += omega * dt
        self._last = t
        self.odom_pub.publish(conversions.odometry_msg(*self.pose, 0.0, 0.0, t))
        if send_map:
            self.send_map(t, obstacles)

    def send_map(self, t, obstacles=()):
        grid = np.zeros((CFG.size_cells, CFG.size_cells), np.float32)
        for x, y in obstacles:
            grid[point_to_cell(x, y, CFG)] = CFG.obstacle_weight
        self.map_pub.publish(conversions.occupancy_grid_msg(
            costmap_to_occupancy_values(grid, CFG), CFG.size_cells, CFG.size_cells,
            CFG.resolution, map_origin(CFG), t))

    @property
    def mode(self):
        return self.states[-1]['mode'] if self.states else None


@pytest.fixture
def loop(small_policy):
    with ros_context() as context:
        node = PolicyNode(policy=small_policy, context=context)
        robot = Robot(context=context)
        with executor_with(context, node, robot) as executor:
            yield node, robot, executor


def test_velocity_limits_and_path_check():
    assert velocity_limit(3.0, -2.0, 1.0, 1.0) == (1.0, -1.0)
    assert velocity_limit(float('nan'), 0.5, 1.0, 1.0) == (0.0, 0.0)
    layer = np.zeros((CFG.size_cells, CFG.size_cells), np.float32)
    layer[point_to_cell(0.7, 0.0, CFG)] = 1.0
    assert obstacle_in_path(layer, CFG, 0.5, 0.3, 0.5, 0.34)
    assert not obstacle_in_path(layer, CFG, -0.4, 0.3, 0.5, 0.34)   # behind us: fine
    assert not obstacle_in_path(layer, CFG, 0.5, 0.1, 0.5, 0.34)    # beyond the distance


def test_cost_maps_in_velocity_and_uncertainty_out(loop):
    node, robot, executor = loop
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: len(robot.uncertainty) >= 5 and robot.cmds,
                      every=robot.tick)
    assert robot.mode == 'NAVIGATING'
    moving = [conversions.twist_values(c) for c in robot.cmds[-5:]]
    assert all(v > 0.3 for v, _ in moving), f'goal straight ahead, but commands were {moving}'
    u = robot.uncertainty[-1].vector
    assert u.x >= 0 and u.z >= u.y >= 0 and u.z == pytest.approx(u.x + u.y, abs=1e-6)


def test_help_request_stops_within_one_control_period_then_steps_then_moves_on(loop):
    node, robot, executor = loop
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: robot.cmds and robot.cmds[-1].twist.linear.x > 0.3,
                      every=robot.tick)
    robot.help_pub.publish(conversions.json_msg({
        'schema': 'remove/help_request/v2', 'reason': 'uncertainty rose', 'epistemic': 0.8}))
    sent = time.monotonic()
    n = len(robot.cmds)
    assert spin_until(executor, lambda: len(robot.cmds) > n and
                      robot.cmds[-1].twist.linear.x == 0.0, every=robot.tick)
    assert time.monotonic() - sent < 1.0 / node.config.control_hz + 0.05
    assert spin_until(executor, lambda: robot.mode == 'WAITING_FOR_HELP', every=robot.tick)
    # Held at zero while waiting.
    spin_until(executor, lambda: False, timeout_s=0.3, every=robot.tick)
    assert all(c.twist.linear.x == 0.0 and c.twist.angular.z == 0.0 for c in robot.cmds[n + 1:])
    # The operator's answer: turn left 30 degrees, forward 0.4 m.
    x0 = robot.pose[0]
    robot.seq_pub.publish(conversions.json_msg({
        'schema': 'remove/action_sequence/v1', 'command': 'execute',
        'steps': [{'action': 'turn_left', 'amount': 30}, {'action': 'forward', 'amount': 0.4}],
        'instruction': 'turn left 30 degrees then go forward 40 cm'}))
    assert spin_until(executor, lambda: robot.mode == 'EXECUTING_FEEDBACK', every=robot.tick)
    assert spin_until(executor, lambda: robot.mode == 'NAVIGATING', every=robot.tick,
                      timeout_s=15.0)
    assert robot.states[-1]['reason'] == 'operator steps done, moving on'
    assert math.hypot(robot.pose[0] - x0, robot.pose[1]) == pytest.approx(0.4, abs=0.08)
    # Moving on: the policy drives again.
    assert spin_until(executor, lambda: robot.cmds[-1].twist.linear.x > 0.0, every=robot.tick)


def test_stale_cost_map_means_zero_velocity(loop):
    node, robot, executor = loop
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: robot.cmds and robot.cmds[-1].twist.linear.x > 0.3,
                      every=robot.tick)
    # The cost map stops (a dead LiDAR or costmap_builder); odometry goes on.
    assert spin_until(executor, lambda: robot.cmds[-1].twist.linear.x == 0.0,
                      every=lambda: robot.tick(send_map=False),
                      timeout_s=node.config.costmap_timeout_s + 1.0)


def test_obstacle_in_the_path_stops_and_latches(loop):
    node, robot, executor = loop
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: robot.cmds and robot.cmds[-1].twist.linear.x > 0.3,
                      every=robot.tick)
    assert spin_until(executor, lambda: robot.mode == 'WAITING_FOR_HELP',
                      every=lambda: robot.tick(obstacles=[(0.7, 0.0)]))
    assert robot.states[-1]['reason'].startswith('emergency stop')
    # The obstacle goes away: the robot still does not move by itself.
    n = len(robot.cmds)
    spin_until(executor, lambda: False, timeout_s=0.4, every=robot.tick)
    assert len(robot.cmds) > n and all(c.twist.linear.x == 0.0 for c in robot.cmds[n:])
    # An explicit resume lets the policy drive again.
    robot.seq_pub.publish(conversions.json_msg({'schema': 'remove/action_sequence/v1',
                                                'command': 'resume'}))
    assert spin_until(executor, lambda: robot.cmds[-1].twist.linear.x > 0.0, every=robot.tick)


def test_a_cost_map_that_cannot_be_used_is_ignored_and_the_last_good_one_guards(loop):
    node, robot, executor = loop
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: robot.cmds and robot.cmds[-1].twist.linear.x > 0.3,
                      every=robot.tick)
    size = CFG.size_cells
    wrong_size = conversions.occupancy_grid_msg(np.zeros(100, np.int8), 10, 10, CFG.resolution,
                                                map_origin(CFG), robot.now())
    too_short = conversions.occupancy_grid_msg(np.zeros(size * size - 7, np.int8), size, size,
                                               CFG.resolution, map_origin(CFG), robot.now())
    bad = itertools.cycle([wrong_size, too_short])

    def bad_maps_only():
        robot.tick(send_map=False)
        robot.map_pub.publish(next(bad))
    # Well within the cost map timeout: the last good map still counts, the robot drives on.
    n = len(robot.cmds)
    spin_until(executor, lambda: False, timeout_s=0.2, every=bad_maps_only)
    assert len(robot.cmds) > n and robot.cmds[-1].twist.linear.x > 0.3
    # Nothing good for longer than the timeout: stale, zero velocity; the node is still there.
    assert spin_until(executor, lambda: robot.cmds[-1].twist.linear.x == 0.0,
                      every=bad_maps_only, timeout_s=node.config.costmap_timeout_s + 1.0)
    assert spin_until(executor, lambda: robot.cmds[-1].twist.linear.x > 0.3, every=robot.tick)


def test_malformed_messages_are_ignored_and_nothing_moves(loop):
    node, robot, executor = loop
    for text in ('{not json', '[]', '{"schema": "other"}',
                 '{"schema": "remove/action_sequence/v1", "steps": [{"action": "fly"}]}'):
        robot.seq_pub.publish(String(data=text))
        robot.help_pub.publish(String(data=text))
    spin_until(executor, lambda: False, timeout_s=0.4, every=robot.tick)
    assert robot.mode == 'IDLE'
    assert all(c.twist.linear.x == 0.0 and c.twist.angular.z == 0.0 for c in robot.cmds)


def test_rviz_gets_the_footprint_goal_path_and_help_requests(loop):
    from visualization_msgs.msg import Marker, MarkerArray
    node, robot, executor = loop
    shown = []
    robot.create_subscription(MarkerArray, 'remove/markers', shown.append, 10)
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: robot.pose[0] > 0.3, timeout_s=20, every=robot.tick)
    robot.help_pub.publish(String(data=json.dumps({
        'schema': 'remove/help_request/v2', 'stamp': robot.now(), 'origin': 'monitor',
        'reason': 'uncertainty rose', 'pose': {'x': 0.4, 'y': 0.0, 'yaw': 0.0}})))
    assert spin_until(executor, lambda: any(m.ns == 'help' for a in shown for m in a.markers),
                      timeout_s=10, every=robot.tick)
    markers = {(m.ns, m.id): m for m in shown[-1].markers}
    assert markers[('remove_nav', 0)].header.frame_id == 'base_link'      # footprint
    assert markers[('remove_nav', 1)].pose.position.x == 10.0              # goal, in odom
    assert markers[('remove_nav', 2)].type == Marker.LINE_STRIP            # path driven
    assert len(markers[('remove_nav', 2)].points) >= 2
    assert markers[('help', 11)].text == '1. uncertainty rose'


def test_the_rviz_config_shows_the_stack_s_topics():
    import yaml
    from remove_nav.core.protocol import Topic
    from conftest import REPO
    config = yaml.safe_load((REPO / 'config' / 'remove_nav.rviz').read_text())
    manager = config['Visualization Manager']
    topics = {d['Topic']['Value'] for d in manager['Displays'] if 'Topic' in d}
    assert topics == {Topic.COSTMAP, Topic.SCAN, Topic.MARKERS, Topic.ODOM}
    assert manager['Global Options']['Fixed Frame'] == 'odom'
    goal_tool = next(t for t in manager['Tools'] if t['Class'].endswith('SetGoal'))
    assert goal_tool['Topic']['Value'] == Topic.GOAL


def test_the_tick_of_a_scan_s_instant_acts_on_that_scan_s_map(small_policy):
    """
    Check that the command of a scan's instant already answers that scan's cost map.

    As on a Husky in sim time: /clock, then (a few ms later) the cost map of the scan taken at
    that instant. The command of that instant must already answer the new map: an obstacle
    that appears in it stops the robot at its own stamp, not a control period later.
    """
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    with ros_context() as context:
        node = PolicyNode(policy=small_policy, context=context,
                          parameter_overrides=[Parameter('use_sim_time', value=True)])
        robot = Robot(context=context)
        clock = robot.create_publisher(Clock, '/clock', 10)
        with executor_with(context, node, robot) as executor:
            state = {'t': 1.0}

            def at(t, obstacles=None):
                """/clock at t, then odometry and (on a 10 Hz scan) the map of t."""
                clock.publish(conversions.clock_msg(t))
                spin_until(executor, lambda: False, timeout_s=0.005)
                robot.odom_pub.publish(conversions.odometry_msg(*robot.pose, 0.0, 0.0, t))
                if obstacles is not None:
                    robot.send_map(t, obstacles)
                spin_until(executor, lambda: False, timeout_s=0.03)

            def period(obstacles=()):
                t = state['t'] = round(state['t'] + 0.05, 3)
                at(t, list(obstacles) if round(t * 20) % 2 == 0 else None)
                return t
            robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, 1.0))
            assert spin_until(executor, lambda: robot.cmds and robot.cmds[-1].twist.linear.x
                              > 0.3, every=period, timeout_s=20)
            for _ in range(6):            # a few scans: it learns their period
                period()
            while round(state['t'] * 20) % 2 != 1:        # the next period has a scan
                period()
            t = period(obstacles=[(0.7, 0.0)])
            stamps = {conversions.to_seconds(c.header.stamp): c.twist.linear.x
                      for c in robot.cmds}
            assert stamps.get(t) == 0.0, (t, sorted(stamps.items())[-4:])
            assert robot.mode == 'WAITING_FOR_HELP'


@pytest.mark.parametrize('text', [
    '{"schema": "remove/help_request/v2", "reason": "x", "pose": {"x": "a", "y": []}}',
    '{"schema": "remove/help_request/v2", "reason": "x", "pose": 1}',
    '{"schema": "remove/help_request/v2", "reason": 5}',
    '{"schema": "remove/help_request/v2", "reason": "x", "stamp": NaN}',
    '{"schema": "remove/help_request/v2", "reason": "x", "epistemic": Infinity}'])
def test_a_mistyped_help_request_while_driving_is_ignored_and_the_robot_drives_on(loop, text):
    from visualization_msgs.msg import MarkerArray
    node, robot, executor = loop
    robot.create_subscription(MarkerArray, 'remove/markers', lambda _: None, 10)
    robot.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, robot.now()))
    assert spin_until(executor, lambda: robot.cmds and robot.cmds[-1].twist.linear.x > 0.3,
                      every=robot.tick)
    robot.help_pub.publish(String(data=text))
    # Long enough for the markers (twice a second) to have drawn it, had it been taken.
    spin_until(executor, lambda: False, timeout_s=1.5, every=robot.tick)
    assert robot.mode == 'NAVIGATING' and robot.cmds[-1].twist.linear.x > 0.3
