"""
``dwa_baseline``: the Dynamic Window Approach driving the base, the classical baseline.

Subscribes ``scan`` (sensor-data QoS), ``odom`` and ``goal_pose`` (transient local and
volatile, frame ``odom``); publishes ``cmd_vel`` and ``remove/state`` (transient local), in
place of the ``policy`` node: run one or the other. Every return is an obstacle (a cloth is a
wall to it) and nobody is asked for anything.

Safety as in the policy node: every command is clamped to the configured limits; no odometry,
or a scan or odometry older than its timeout, means zero velocity; shutdown sends zero. A scan
that cannot be used is logged once with the reason and ignored.
"""

import dataclasses
import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_nav.core.costmap import check_scan, ScanError
from remove_nav.core.dwa import DWAConfig, DWAPlanner, scan_points
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.protocol import Mode, state_payload, Topic
from remove_nav.core.safety import velocity_limit
from remove_nav.core.settings import setting, Settings
from remove_nav.nodes import (age_check, Diagnostics, diagnostics_setting, OK, Reasons, run_node,
                              stop_before_exit, WARN)
from remove_nav.params import declare_settings
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

BLOCKED = 'BLOCKED'
"""DWA's own mode: no admissible arc."""
IDLE, NAVIGATING, GOAL_REACHED = Mode.IDLE, Mode.NAVIGATING, Mode.GOAL_REACHED


@dataclasses.dataclass(frozen=True)
class DWANodeConfig(Settings):
    """Parameters of the ``dwa_baseline`` node."""

    control_hz: float = setting(CONTROL_HZ, "Control rate [Hz] (the policy node's); keep "
                                'dwa.control_period at its inverse.', low=1.0, high=200.0,
                                read_only=True)
    cmd_vel_stamped: bool = setting(True, 'Publish cmd_vel as TwistStamped (Clearpath Jazzy '
                                    'Husky, diff_drive_controller) or Twist (Nav2 default).',
                                    read_only=True)
    scan_timeout_s: float = setting(0.5, 'A scan older than this means zero velocity [s].',
                                    low=0.01, high=10.0)
    odom_timeout_s: float = setting(0.5, 'Odometry older than this means zero velocity [s].',
                                    low=0.01, high=10.0)
    goal_tolerance: float = setting(0.5, 'The goal is reached within this distance [m].',
                                    low=0.05, high=10.0)
    odom_frame: str = setting('odom', 'Frame of odometry and goal (REP-105).', read_only=True)
    base_frame: str = setting('base_link', "Robot body frame, the scan's frame (REP-105).",
                              read_only=True)
    dwa: DWAConfig = setting(DWAConfig(), 'The planner.')
    diagnostics_topic: str = diagnostics_setting()


class DWABaselineNode(Node):
    """DWA on ROS: see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('dwa_baseline', **kwargs)
        self.config = declare_settings(self, DWANodeConfig)
        cfg = self.config
        self.planner = DWAPlanner(cfg.dwa)
        self.reasons = Reasons(self.get_logger())
        self.mode, self.mode_reason, self.mode_since = '', '', 0.0
        self._odom = None
        self._goal = None
        self._scan_stamp = None
        self.last_command = (0.0, 0.0)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.cmd_pub = self.create_publisher(conversions.velocity_type(cfg.cmd_vel_stamped),
                                             Topic.CMD_VEL, 10)
        self.state_pub = self.create_publisher(String, Topic.STATE, latched)
        guard = self.reasons.guard
        self.create_subscription(LaserScan, Topic.SCAN, guard('scan-failed', 'scan',
                                                              self._on_scan),
                                 qos_profile_sensor_data)
        self.create_subscription(Odometry, Topic.ODOM, guard('odom-failed', 'odometry',
                                                             self._on_odom), 10)
        on_goal = guard('goal-failed', 'goal', self._on_goal)
        self.create_subscription(PoseStamped, Topic.GOAL, on_goal, latched)
        self.create_subscription(PoseStamped, Topic.GOAL, on_goal, 10)
        self.create_timer(1.0 / cfg.control_hz, self._on_tick)
        self._set_mode(IDLE, 'no goal yet')
        self.diagnostics = Diagnostics(self, self._diagnose, topic=cfg.diagnostics_topic)
        d = cfg.dwa
        self.get_logger().info(
            f'dwa_baseline: {d.vx_samples} x {d.vtheta_samples} samples over {d.sim_time:g} s, '
            f'{cfg.control_hz:g} Hz, limits {d.max_vel_x} m/s, {d.max_vel_theta} rad/s')

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _set_mode(self, mode, reason=''):
        if mode == self.mode and reason in ('', self.mode_reason):
            return
        self.get_logger().info(f'{self.mode or "start"} -> {mode}'
                               + (f': {reason}' if reason else ''))
        self.mode, self.mode_reason, self.mode_since = mode, reason, self.now()
        payload = dict(state_payload(mode, self.mode_since, reason, self._goal),
                       planner='dwa')
        self.state_pub.publish(conversions.json_msg(payload))

    def _diagnose(self):
        cfg, now = self.config, self.now()
        odom = self._odom[2] if self._odom is not None else None
        return [('mode', WARN if self.mode == BLOCKED else OK,
                 f'{self.mode}: {self.mode_reason}', {'mode': self.mode, 'goal': self._goal}),
                ('odom',) + age_check('odometry', odom, now, cfg.odom_timeout_s),
                ('scan',) + age_check('scan', self._scan_stamp, now, cfg.scan_timeout_s)]

    def _send(self, v, omega):
        d = self.config.dwa
        v, omega = velocity_limit(v, omega, max(d.max_vel_x, -d.min_vel_x), d.max_vel_theta)
        self.last_command = (v, omega)
        self.cmd_pub.publish(conversions.velocity_msg(
            v, omega, self.config.cmd_vel_stamped, self.now(), self.config.base_frame))

    # --- inputs --------------------------------------------------------------------------
    def _on_odom(self, msg):
        pose, velocity = conversions.odometry_pose(msg)
        self._odom = (pose, velocity, conversions.to_seconds(msg.header.stamp))
        if self._goal is not None and self.planner.goal != self._goal:
            self.planner.reset(pose, self._goal)

    def _on_goal(self, msg):
        goal = self.reasons.accept('goal', 'goal', conversions.goal_from_msg, msg,
                                   self.config.odom_frame)
        if goal is None or goal == self._goal:
            return          # unusable, or the same goal heard on both subscriptions
        self._goal = goal
        self.get_logger().info(f'new goal ({goal[0]:.2f}, {goal[1]:.2f})')
        if self._odom is not None:
            self.planner.reset(self._odom[0], goal)
        self._set_mode(NAVIGATING, 'new goal')

    def _on_scan(self, msg):
        if self._odom is None or self.planner.goal is None:
            return
        try:
            r, angle_min, increment, range_min, range_max = check_scan(
                **conversions.laser_scan_arrays(msg))
        except ScanError as exc:
            self.reasons.warn('scan', str(exc))
            return
        self.reasons.clear('scan')
        stamp = conversions.to_seconds(msg.header.stamp)
        self.planner.observe(self._odom[0], scan_points(r, angle_min, increment, range_min,
                                                        range_max), stamp)
        self._scan_stamp = stamp

    # --- control -------------------------------------------------------------------------
    def _on_tick(self):
        cfg = self.config
        now = self.now()
        if self._goal is None or self.mode == GOAL_REACHED:
            self._send(0.0, 0.0)
            return
        stale = ('no odometry yet (odom)' if self._odom is None else
                 f'odometry is {now - self._odom[2]:.2f} s old'
                 if now - self._odom[2] > cfg.odom_timeout_s else
                 'no scan yet (scan)' if self._scan_stamp is None else
                 f'the last scan is {now - self._scan_stamp:.2f} s old'
                 if now - self._scan_stamp > cfg.scan_timeout_s else '')
        if stale:
            self.reasons.warn('stale', f'holding zero velocity: {stale}')
            self._send(0.0, 0.0)
            return
        self.reasons.clear('stale')
        pose, velocity, _ = self._odom
        distance = math.hypot(self._goal[0] - pose[0], self._goal[1] - pose[1])
        if distance <= cfg.goal_tolerance:
            self._send(0.0, 0.0)
            self._set_mode(GOAL_REACHED, f'within {distance:.2f} m of the goal')
            return
        result = self.planner.plan(pose, velocity)
        self._send(result.v, result.omega)
        if result.blocked:
            self._set_mode(BLOCKED, result.reason)
        else:
            self._set_mode(NAVIGATING, '' if result.has_path else
                           'no path through what the scans show: heading straight for the goal')

    def destroy_node(self):
        stop_before_exit(self, self.cmd_pub, lambda: self._send(0.0, 0.0))
        super().destroy_node()


def main(args=None):
    run_node(DWABaselineNode, 'dwa_baseline', args)


if __name__ == '__main__':
    main()
