"""
``costmap_builder``: LaserScan + odometry + goal -> the robot-centric cost map.

Subscribes ``scan`` (sensor-data QoS), ``odom`` and ``goal_pose`` (transient local, frame
``odom``); publishes ``remove/costmap`` (``nav_msgs/OccupancyGrid``, frame ``base_link``, costs
0..100, -1 for the cells of the laser's blind zone that hold nothing remembered). A scan that
cannot be used (REP-117 violations, stale, from the future, going backwards), or that arrives
before odometry and a goal, is logged once with the reason and produces no map, so the policy,
seeing no fresh map, stops the robot.

The blind zone, from the scan's ``range_min`` and the laser mount: when it reaches past the
Husky's front bumper the node says so at the first scan and on ``diagnostics`` (WARN); what
it saw there stays in the map until a scan can see the place again
(:mod:`remove_nav.core.costmap`).
"""

import dataclasses
import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_nav.core import husky
from remove_nav.core.costmap import (costmap_to_occupancy_values, CostmapBuilder, CostmapConfig,
                                     map_origin, ScanError, UNKNOWN)
from remove_nav.core.protocol import Topic
from remove_nav.core.settings import setting, Settings
from remove_nav.nodes import (age_check, Diagnostics, diagnostics_setting, navigators_check, OK,
                              Readers, Reasons, run_node, WARN)
from remove_nav.params import declare_settings
from sensor_msgs.msg import LaserScan


@dataclasses.dataclass(frozen=True)
class CostmapNodeConfig(Settings):
    """Parameters of the ``costmap_builder`` node."""

    odom_timeout_s: float = setting(0.5, 'Odometry older than this (relative to the scan) is '
                                    'stale and produces no map [s].', low=0.01, high=10.0)
    odom_frame: str = setting('odom', 'Frame the goal must be given in (REP-105).',
                              read_only=True)
    base_frame: str = setting('base_link', 'Frame of the published map (REP-105).',
                              read_only=True)
    laser_x: float = setting(0.0, 'Laser frame origin in base_link, forward [m] (the static '
                             'mount; no TF lookup).', low=-5.0, high=5.0)
    laser_y: float = setting(0.0, 'Laser frame origin in base_link, left [m].', low=-5.0,
                             high=5.0)
    laser_yaw: float = setting(0.0, 'Laser frame heading in base_link [rad].', low=-3.1416,
                               high=3.1416)
    laser_range_min: float = setting(
        0.0, 'How near the laser really sees [m], when its scans say less: '
             "velodyne_laserscan writes range_min 0 while Clearpath's Velodyne driver drops "
             "returns within 0.9 m. The larger of this and the scan's range_min is the blind "
             'zone.', low=0.0, high=10.0, read_only=True)
    costmap: CostmapConfig = setting(CostmapConfig(), 'The local cost map.')
    diagnostics_topic: str = diagnostics_setting()

    @property
    def laser_pose(self):
        if self.laser_x == self.laser_y == self.laser_yaw == 0.0:
            return None
        return self.laser_x, self.laser_y, self.laser_yaw


class CostmapBuilderNode(Node):
    """Scans in, cost maps out; the work is :class:`~remove_nav.core.costmap.CostmapBuilder`."""

    def __init__(self, **kwargs):
        super().__init__('costmap_builder', **kwargs)
        self.config = declare_settings(self, CostmapNodeConfig)
        self.builder = CostmapBuilder(self.config.costmap)
        self.reasons = Reasons(self.get_logger())
        self._graph_reasons = Reasons(self.get_logger())     # what else is in the graph
        self._goal = None
        self.maps_published = 0
        self._scan_stamp = None
        self._blind = None          # (range_min [m], reach ahead of base_link [m]) last seen
        self.diagnostics = Diagnostics(self, self._diagnose,
                                       topic=self.config.diagnostics_topic)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.publisher = self.create_publisher(OccupancyGrid, Topic.COSTMAP, 10)
        self.create_subscription(LaserScan, Topic.SCAN, self.reasons.guard(
            'scan-failed', 'scan', self._on_scan), qos_profile_sensor_data)
        self.readers = Readers(self)
        self._odom = self.readers.latest(Odometry, Topic.ODOM, 10, conversions.stamped_pose)
        # A latched goal (the simulator, a late start) and a plain one (RViz, `ros2 topic
        # pub`): a transient-local reader never matches a volatile writer, so take both.
        on_goal = self.reasons.guard('goal-failed', 'goal', self._on_goal)
        self.create_subscription(PoseStamped, Topic.GOAL, on_goal, latched)
        self.create_subscription(PoseStamped, Topic.GOAL, on_goal, 10)

    def _on_goal(self, msg):
        goal = self.reasons.accept('goal', 'goal', conversions.goal_from_msg, msg,
                                   self.config.odom_frame)
        self._goal = goal if goal is not None else self._goal

    def _diagnose(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        timeout = self.config.costmap.max_scan_age_s
        odom = self._odom.get()
        odom = odom[1] if odom is not None else None
        return [('scan',) + age_check('scan', self._scan_stamp, now, timeout),
                self._blind_check(),
                ('odom',) + age_check('odometry', odom, now, timeout),
                ('costmap', OK, f'{self.maps_published} cost maps published',
                 {'goal': self._goal}),
                navigators_check(self, self._graph_reasons)]

    def _blind_check(self):
        if self._blind is None:
            return 'blind zone', OK, 'no scan yet', {}
        range_min, reach = self._blind
        beyond = reach - husky.HALF_LENGTH
        values = {'range_min': f'{range_min:.3f}',
                  'blind_ahead_of_bumper': f'{max(beyond, 0.0):.3f}'}
        if beyond <= 0.0:
            return 'blind zone', OK, f'the laser sees from {range_min:.2f} m: all around ' \
                                     'the chassis', values
        return 'blind zone', WARN, (
            f'the laser sees nothing closer than {range_min:.2f} m (range_min): '
            f'{beyond:.2f} m ahead of the front bumper is blind; what was seen there stays in '
            'the map until a scan sees the place again, but something that enters it unseen '
            'is not in the map'), values

    def _note_blind_zone(self, range_min):
        """Say once (and again if it changes) when the blind zone reaches past the bumper."""
        if self._blind is not None and self._blind[0] == range_min:
            return                          # every scan: the same as the last one
        lx, ly, _ = self.config.laser_pose or (0.0, 0.0, 0.0)
        reach = lx + math.sqrt(range_min ** 2 - ly ** 2) if range_min > abs(ly) else -math.inf
        self._blind = (range_min, reach)
        _, level, message, _ = self._blind_check()
        if level != OK:
            self.get_logger().warn(f'{message} (docs/husky.md, "3D LiDAR")')

    def _on_scan(self, msg):
        self._scan_stamp = conversions.to_seconds(msg.header.stamp)
        blind_range = self.config.laser_range_min
        if math.isfinite(msg.range_min):
            blind_range = max(blind_range, float(msg.range_min))
        odom = self._odom.get()
        if odom is None or self._goal is None:
            missing = ' and '.join(n for n, v in (('odometry', odom), ('a goal', self._goal))
                                   if v is None)
            self.reasons.warn('waiting', f'no cost map yet: waiting for {missing} '
                                         '(odom, goal_pose)')
            return
        stamp = conversions.to_seconds(msg.header.stamp)
        pose, odom_stamp = odom
        if abs(stamp - odom_stamp) > self.config.odom_timeout_s:
            self.reasons.warn('odom-stale', f'no cost map: odometry is {stamp - odom_stamp:.2f} s '
                                            f'older than the scan (limit '
                                            f'{self.config.odom_timeout_s} s)')
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        try:
            grid = self.builder.update(**conversions.laser_scan_arrays(msg), robot_pose=pose,
                                       goal=self._goal, stamp=stamp, now=now,
                                       laser_pose=self.config.laser_pose,
                                       blind_range=blind_range)
        except ScanError as exc:
            self.reasons.warn('scan', str(exc))
            return
        self.reasons.clear()
        self._note_blind_zone(blind_range)
        cfg = self.config.costmap
        values = costmap_to_occupancy_values(grid, cfg)
        # What the laser cannot see is unknown, unless something seen before is kept there.
        unseen = self.builder.blind_cells(blind_range, self.config.laser_pose) & (
            self.builder.obstacle_layer == 0.0)
        values[unseen.reshape(-1)] = UNKNOWN
        self.publisher.publish(conversions.occupancy_grid_msg(
            values, cfg.size_cells, cfg.size_cells, cfg.resolution, map_origin(cfg), stamp,
            self.config.base_frame))
        self.maps_published += 1

    def destroy_node(self):
        self.readers.destroy()
        super().destroy_node()


def main(args=None):
    run_node(CostmapBuilderNode, 'costmap_builder', args)


if __name__ == '__main__':
    main()
