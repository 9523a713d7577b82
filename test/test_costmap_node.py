"""The costmap_builder node over real rclpy and DDS, in-process."""

import math
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_nav.core.costmap import (CostmapBuilder, CostmapConfig, occupancy_full_scale,
                                     occupancy_values_to_costmap, point_to_cell)
from remove_nav.nodes.costmap_builder import CostmapBuilderNode
from rosutil import executor_with, ros_context, spin_until
from sensor_msgs.msg import LaserScan

pytestmark = pytest.mark.ros
N = 720


class Driver(Node):
    """Publishes scans, odometry and a goal like a robot would; records the maps."""

    def __init__(self, **kwargs):
        super().__init__('driver', **kwargs)
        self.maps = []
        self.scan_pub = self.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
        self.odom_pub = self.create_publisher(Odometry, 'odom', 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.goal_pub = self.create_publisher(PoseStamped, 'goal_pose', latched)
        self.create_subscription(OccupancyGrid, 'remove/costmap', self.maps.append, 10)

    def now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def send_scan(self, ranges=None, angle_increment=2 * math.pi / N, age=0.0):
        if ranges is None:
            ranges = np.full(N, np.inf, dtype=np.float32)
            ranges[N // 2] = 2.0                       # one return 2 m straight ahead
        self.scan_pub.publish(conversions.laser_scan_msg(
            ranges, -math.pi, angle_increment, 0.1, 30.0, self.now() - age))

    def send_odom(self):
        self.odom_pub.publish(conversions.odometry_msg(0.0, 0.0, 0.0, 0.0, 0.0, self.now()))


@pytest.fixture
def graph():
    with ros_context() as context:
        node = CostmapBuilderNode(context=context)
        driver = Driver(context=context)
        with executor_with(context, node, driver) as executor:
            yield node, driver, executor


def settle(executor, seconds=0.3):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def test_no_map_until_odometry_and_goal(graph):
    node, driver, executor = graph
    settle(executor)
    for _ in range(5):
        driver.send_scan()
        settle(executor, 0.05)
    assert driver.maps == [] and node.maps_published == 0


def first_map(driver, executor):
    """Send a goal, then odometry and a scan until the first cost map comes; return that map."""
    driver.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, 0.0))
    settle(executor)
    assert spin_until(executor, lambda: driver.maps, timeout_s=5.0,
                      every=lambda: (driver.send_odom(), driver.send_scan()))
    return driver.maps[-1]


def test_scan_becomes_an_occupancy_grid_with_the_obstacle_ahead(graph):
    node, driver, executor = graph
    msg = first_map(driver, executor)
    cfg = CostmapConfig()
    assert msg.header.frame_id == 'base_link'
    assert (msg.info.width, msg.info.height) == (cfg.size_cells, cfg.size_cells)
    assert msg.info.origin.position.x == pytest.approx(-cfg.size_cells * cfg.resolution / 2)
    grid = conversions.occupancy_grid_array(msg)
    row, col = point_to_cell(2.0, 0.0, cfg)
    cost = occupancy_values_to_costmap(msg.data, cfg)
    # Costs 0..100, and unknown (-1) only where the laser cannot see: within its 0.1 m
    # range_min, under the robot.
    blind = CostmapBuilder(cfg).blind_cells(0.1)
    assert (grid[~blind] >= 0).all() and grid.max() <= 100
    assert (grid[blind] == -1).all() and 0 < blind.sum() <= 9
    # The obstacle costs a1 on top of its distance to the goal (8 m): 10 + 0.05 * 8.
    assert cost[row, col] == pytest.approx(10.4, abs=occupancy_full_scale(cfg) / 200)
    free = np.ones_like(grid, dtype=bool)
    reach = int(np.ceil(cfg.inflation_radius / cfg.resolution)) + 1
    free[:, col - reach:col + reach + 1] = False
    assert cost[free].max() < 1.0, 'only the obstacle (and its inflation) is costly'


@pytest.mark.parametrize('bad', [
    {'angle_increment': -0.01},
    {'ranges': np.array([], dtype=np.float32)},
    {'age': 5.0},
])
def test_bad_scans_produce_no_map_and_the_node_keeps_running(graph, bad):
    node, driver, executor = graph
    driver.goal_pub.publish(conversions.pose_stamped_msg(10.0, 0.0, 0.0, 0.0))
    settle(executor)
    for _ in range(5):
        driver.send_odom()
        driver.send_scan(**bad)
        settle(executor, 0.05)
    assert driver.maps == []
    # A good scan afterwards is used again: nothing was lost.
    assert spin_until(executor, lambda: driver.maps,
                      every=lambda: (driver.send_odom(), driver.send_scan()), timeout_s=5.0)


@pytest.mark.parametrize('goal', [
    conversions.pose_stamped_msg(10.0, 0.0, 0.0, 0.0, frame_id='map'),
    conversions.pose_stamped_msg(float('nan'), 0.0, 0.0, 0.0),
], ids=['other frame', 'nan'])
def test_a_goal_it_cannot_use_is_refused(graph, goal):
    node, driver, executor = graph
    driver.goal_pub.publish(goal)
    settle(executor)
    for _ in range(5):
        driver.send_odom()
        driver.send_scan()
        settle(executor, 0.05)
    assert driver.maps == [] and 'goal' in node.reasons._active


def test_a_velodyne_s_blind_zone_is_said_and_marked_unknown():
    # velodyne_laserscan writes range_min 0 whatever the driver dropped: the owner says 0.9.
    from rclpy.parameter import Parameter
    with ros_context() as context:
        node = CostmapBuilderNode(context=context, parameter_overrides=[
            Parameter('laser_range_min', value=0.9)])
        driver = Driver(context=context)
        with executor_with(context, node, driver) as executor:
            first_map(driver, executor)
            level, message, values = node._blind_check()[1:]
    assert level == 1 and '0.40 m ahead of the front bumper is blind' in message
    assert values['blind_ahead_of_bumper'] == '0.400'
    grid = conversions.occupancy_grid_array(driver.maps[-1])
    cfg = CostmapConfig()
    row, col = point_to_cell(0.8, 0.0, cfg)
    assert grid[row, col] == -1                  # in the stop zone, unseen
    row, col = point_to_cell(1.0, 0.0, cfg)
    assert grid[row, col] >= 0


def test_a_3d_lidar_s_namespaced_scan_is_what_the_remapping_reads():
    # What the launch file's scan_topic:=sensors/lidar3d_0/scan and namespace:=a200_0000 give
    # the node: Clearpath's velodyne_laserscan output in the robot's namespace.
    from rclpy.context import Context
    import rclpy
    context = Context()
    rclpy.init(context=context, args=['--ros-args', '-r', '__ns:=/a200_0000',
                                      '-r', 'scan:=sensors/lidar3d_0/scan'])
    try:
        node = CostmapBuilderNode(context=context)
        try:
            topics = dict(node.get_subscriber_names_and_types_by_node(
                'costmap_builder', '/a200_0000'))
            scan = topics.get('/a200_0000/sensors/lidar3d_0/scan')
            assert scan == ['sensor_msgs/msg/LaserScan'], topics
            assert '/a200_0000/scan' not in topics
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
