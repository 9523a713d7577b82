"""
The dwa_baseline node over real rclpy and DDS.

It drives to a goal, and holds still on bad or missing input.
"""

import json
import math

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_nav.nodes.dwa_baseline import DWABaselineNode
from rosutil import executor_with, ros_context, spin_until
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

pytestmark = pytest.mark.ros
BEAMS = 360


class Robot(Node):
    """A unicycle base in an empty room with a wall: publishes odom and scans, records cmd_vel."""

    def __init__(self, wall_x=None, **kwargs):
        super().__init__('robot', **kwargs)
        self.cmds, self.states = [], []
        self.pose = [0.0, 0.0, 0.0]
        self.wall_x = wall_x
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.odom_pub = self.create_publisher(Odometry, 'odom', 10)
        self.scan_pub = self.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
        self.goal_pub = self.create_publisher(PoseStamped, 'goal_pose', latched)
        self.create_subscription(TwistStamped, 'cmd_vel', self.cmds.append, 10)
        self.create_subscription(String, 'remove/state',
                                 lambda m: self.states.append(json.loads(m.data)), latched)
        self._last = None

    def now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def ranges(self):
        angles = -math.pi + np.arange(BEAMS) * (2 * math.pi / BEAMS)
        r = np.full(BEAMS, np.inf)
        if self.wall_x is not None:
            # A wall across the way at x = wall_x (odom), seen from the current pose.
            world = angles + self.pose[2]
            ahead = np.cos(world) > 1e-3
            r[ahead] = (self.wall_x - self.pose[0]) / np.cos(world[ahead])
            r[r > 30.0] = np.inf
        return r

    def tick(self, ranges=None, send_scan=True):
        t = self.now()
        if self._last is not None and self.cmds:
            v, omega = conversions.twist_values(self.cmds[-1])
            dt = min(t - self._last, 0.1)
            self.pose[0] += v * math.cos(self.pose[2]) * dt
            self.pose[1] += v * math.sin(self.pose[2]) * dt
            self.pose[2] += omega * dt
        self._last = t
        v, omega = conversions.twist_values(self.cmds[-1]) if self.cmds else (0.0, 0.0)
        self.odom_pub.publish(conversions.odometry_msg(*self.pose, v, omega, t))
        if send_scan:
            self.scan_pub.publish(conversions.laser_scan_msg(
                self.ranges() if ranges is None else ranges, -math.pi, 2 * math.pi / BEAMS,
                0.1, 30.0, t))


def _speeds(cmds):
    return [conversions.twist_values(c) for c in cmds]


def test_it_drives_to_the_goal_and_stops_there():
    with ros_context() as context:
        robot = Robot(context=context)
        node = DWABaselineNode(context=context)
        with executor_with(context, robot, node) as executor:
            robot.goal_pub.publish(conversions.pose_stamped_msg(3.0, 0.0, 0.0, robot.now()))
            reached = spin_until(executor, lambda: any(s['mode'] == 'GOAL_REACHED'
                                                       for s in robot.states),
                                 timeout_s=30.0, every=robot.tick)
        assert reached, robot.states
        assert robot.pose[0] > 2.4 and abs(robot.pose[1]) < 0.3
        speeds = _speeds(robot.cmds)
        assert max(v for v, _ in speeds) > 0.3
        assert all(abs(v) <= 1.0 and abs(w) <= 1.0 for v, w in speeds)
        assert speeds[-1] == (0.0, 0.0)


def test_a_wall_across_the_way_stops_it_short_of_the_wall():
    with ros_context() as context:
        robot = Robot(wall_x=2.5, context=context)
        node = DWABaselineNode(context=context)
        with executor_with(context, robot, node) as executor:
            robot.goal_pub.publish(conversions.pose_stamped_msg(5.0, 0.0, 0.0, robot.now()))
            spin_until(executor, lambda: len(robot.cmds) > 150, timeout_s=30.0,
                       every=robot.tick)
        # The front bumper (0.495 m ahead) stays off the wall.
        assert 1.0 < robot.pose[0] < 2.5 - 0.495
        assert node.mode in ('NAVIGATING', 'BLOCKED')


def test_bad_scans_are_refused_with_a_reason_and_it_holds_still():
    with ros_context() as context:
        robot = Robot(context=context)
        node = DWABaselineNode(context=context)
        with executor_with(context, robot, node) as executor:
            robot.goal_pub.publish(conversions.pose_stamped_msg(3.0, 0.0, 0.0, robot.now()))
            spin_until(executor, lambda: len(robot.cmds) > 20, timeout_s=10.0,
                       every=lambda: robot.tick(send_scan=False))
            assert all(c == (0.0, 0.0) for c in _speeds(robot.cmds)), 'no scan: no motion'
            bad = conversions.laser_scan_msg(np.zeros(BEAMS), -math.pi, 2 * math.pi / BEAMS,
                                             0.1, 30.0, robot.now())
            bad.angle_increment = float('nan')
            robot.cmds.clear()
            spin_until(executor, lambda: len(robot.cmds) > 20, timeout_s=10.0,
                       every=lambda: (robot.tick(send_scan=False), robot.scan_pub.publish(bad)))
            assert 'scan' in node.reasons._active, 'the bad scan was logged with its reason'
            assert all(c == (0.0, 0.0) for c in _speeds(robot.cmds)), 'bad scans: no motion'
            # Good scans again: it moves.
            robot.cmds.clear()
            spin_until(executor, lambda: any(v > 0.1 for v, _ in _speeds(robot.cmds)),
                       timeout_s=10.0, every=robot.tick)
            assert any(v > 0.1 for v, _ in _speeds(robot.cmds))
