"""
``policy``: the ensemble drives, and the RE-MOVE loop decides who is in charge.

Subscribes ``remove/costmap``, ``odom``, ``goal_pose``, ``remove/help_request`` and
``remove/action_sequence``; publishes ``cmd_vel`` (the only velocity output of the stack),
``remove/uncertainty``, ``remove/help_request`` (its own: emergency stop, no progress, and
re-publications while it waits) and ``remove/state`` (transient local).

The modes and every decision are :class:`~remove_nav.core.loop.RemoveLoop`'s; this node turns
messages into its arguments and its ticks into messages. Safety does not depend on the
network: every command is clamped to the configured limits; stale or missing cost map or
odometry means zero velocity; shutdown sends zero; an obstacle in the direction of travel
closer than ``estop_distance`` stops the robot and latches until a new action sequence or an
explicit resume.
"""

import dataclasses
import math
from typing import Optional

from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from std_msgs.msg import Bool, String
from visualization_msgs.msg import MarkerArray

from remove_nav import conversions
from remove_nav.core.costmap import obstacle_layer_from_occupancy
from remove_nav.core.executor import StepError
from remove_nav.core.loop import HOLD_KEYS, HuskyEmbodiment, LoopConfig, RemoveLoop
from remove_nav.core.policy import EnsemblePolicy, PolicyFileError
from remove_nav.core.protocol import (ACTION_SEQUENCE_SCHEMA, HELP_REQUEST_SCHEMA, Mode,
                                      state_payload, through_indices, Topic)
from remove_nav.core.settings import setting
from remove_nav.nodes import (age_check, Diagnostics, Latest, OK, Readers, Reasons, run_node,
                              stop_before_exit, WARN)
from remove_nav.params import declare_settings


@dataclasses.dataclass(frozen=True)
class PolicyNodeConfig(LoopConfig):
    """Parameters of the ``policy`` node: the loop's, and how it meets ROS."""

    model_path: str = setting('', 'Policy file (.pt); empty: the shipped default model.',
                              read_only=True)
    cmd_vel_stamped: bool = setting(True, 'Publish cmd_vel as TwistStamped (Clearpath Jazzy '
                                    'Husky, diff_drive_controller) or Twist (Nav2 default).',
                                    read_only=True)
    odom_frame: str = setting('odom', 'Frame of odometry and goal (REP-105).', read_only=True)
    base_frame: str = setting('base_link', 'Robot body frame (REP-105).', read_only=True)


class PolicyNode(Node):
    """The RE-MOVE loop on ROS: see the module docstring."""

    def __init__(self, policy: Optional[EnsemblePolicy] = None, **kwargs):
        super().__init__('policy', **kwargs)
        self.config = declare_settings(self, PolicyNodeConfig)
        cfg = self.config
        if policy is None:
            policy = (EnsemblePolicy.load(cfg.model_path) if cfg.model_path
                      else EnsemblePolicy.load_default())
        self.policy = policy
        # The node's settings are the loop's, and a few of its own.
        self.loop = RemoveLoop(HuskyEmbodiment(policy, cfg), cfg)
        self.costmap_config = self.loop.body.costmap
        self.reasons = Reasons(self.get_logger())
        self.last_command = (0.0, 0.0)
        self._logged_mode = self.loop.mode

        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.cmd_pub = self.create_publisher(conversions.velocity_type(cfg.cmd_vel_stamped),
                                             Topic.CMD_VEL, 10)
        self.uncertainty_pub = self.create_publisher(Vector3Stamped, Topic.UNCERTAINTY, 10)
        self.state_pub = self.create_publisher(String, Topic.STATE, latched)
        self.help_pub = self.create_publisher(String, Topic.HELP_REQUEST, 10)
        self.readers = Readers(self)
        self._odom = self.readers.latest(Odometry, Topic.ODOM, 10, conversions.stamped_pose)
        # The newest map, decoded at the tick that first uses it.
        self._costmap = self.readers.latest(OccupancyGrid, Topic.COSTMAP, 10,
                                            self._decode_costmap, before=(None, None))
        # A latched goal (the simulator, a late start) and a plain one (RViz, `ros2 topic
        # pub`): a transient-local reader never matches a volatile writer, so take both.
        self.create_subscription(PoseStamped, Topic.GOAL, self._on_goal, latched)
        self.create_subscription(PoseStamped, Topic.GOAL, self._on_goal, 10)
        self.create_subscription(String, Topic.HELP_REQUEST, self._on_help, 10)
        self.create_subscription(String, Topic.ACTION_SEQUENCE, self._on_sequence, 10)
        # Best effort matches the platform's sensor-data publisher and a reliable one alike.
        self.create_subscription(Bool, Topic.EMERGENCY_STOP, self._on_estop,
                                 qos_profile_sensor_data)
        self.create_timer(1.0 / cfg.control_hz, self._on_tick)
        self._publish_state()
        self.diagnostics = Diagnostics(self, self._diagnose)
        # RViz: footprint, goal, the path driven and the help requests, twice a second, and
        # only while someone looks.
        self.marker_pub = self.create_publisher(MarkerArray, Topic.MARKERS, 10)
        self._path, self._helps, self._epistemic = [], [], None
        self.create_timer(0.5, self._publish_markers)
        self.get_logger().info(
            f'policy: {policy.members} members over {len(policy.action_set)} actions, '
            f'{cfg.control_hz:g} Hz, limits {cfg.max_linear_speed} m/s, '
            f'{cfg.max_angular_speed} rad/s')

    @property
    def mode(self):
        return self.loop.mode

    def _publish_markers(self):
        if not self.marker_pub.get_subscription_count():
            return
        cfg, loop = self.config, self.loop
        label = f'{loop.mode}' + (f', epistemic {self._epistemic:.3g} nats'
                                  if self._epistemic is not None else '')
        self.marker_pub.publish(conversions.markers_msg(
            self.now(), cfg.odom_frame, cfg.base_frame, cfg.body_half_length,
            cfg.body_half_width, loop.goal, self._path, self._helps, label))

    def _remember_path(self, pose):
        if pose is None:
            return
        if not self._path or math.hypot(pose[0] - self._path[-1][0],
                                        pose[1] - self._path[-1][1]) >= 0.1:
            self._path.append((pose[0], pose[1]))
            del self._path[:-5000]

    def _diagnose(self):
        cfg, loop, now = self.config, self.loop, self.now()
        mode = (WARN if loop.estop else OK, f'{loop.mode}: {loop.mode_reason}',
                {'mode': loop.mode, 'estop': loop.estop, 'goal': loop.goal})
        odom = self._odom.get()
        odom_stamp = odom[1] if odom is not None else None
        return [('mode',) + mode,
                ('model', OK, f'{self.policy.members} members loaded',
                 {'path': cfg.model_path or 'shipped default', 'actions':
                  len(self.policy.action_set)}),
                ('odom',) + age_check('odometry', odom_stamp, now, cfg.odom_timeout_s),
                ('costmap',) + age_check('cost map', self._costmap.get()[1], now,
                                         cfg.costmap_timeout_s)]

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def state(self) -> dict:
        """The ``remove/state/v1`` payload."""
        loop = self.loop
        return state_payload(loop.mode, loop.mode_since, loop.mode_reason, loop.goal,
                             loop.steps, loop.instruction, loop.estop)

    def _publish_state(self):
        self.state_pub.publish(conversions.json_msg(self.state()))

    def _changed(self, *transitions):
        for transition in transitions:
            if transition is None:
                continue
            if transition.mode == Mode.WAITING_FOR_HELP and self.loop.help is not None and \
                    'pose' in self.loop.help:
                pose = self.loop.help['pose']
                self._helps = (self._helps + [(pose['x'], pose['y'], transition.reason)])[-50:]
            self.get_logger().info(f'{self._logged_mode} -> {transition.mode}' + (
                f': {transition.reason}' if transition.reason else ''))
            self._logged_mode = transition.mode
            self._publish_state()

    def _send(self, command):
        v, omega = command
        self.last_command = (v, omega)
        self.cmd_pub.publish(conversions.velocity_msg(v, omega, self.config.cmd_vel_stamped,
                                                      self.now(), self.config.base_frame))

    # --- inputs --------------------------------------------------------------------------
    def _decode_costmap(self, msg):
        """
        ``(obstacle layer, stamp)`` of a ``remove/costmap``; ``Latest.KEEP`` for one that
        cannot be used (said once): the last good map guards until it is stale.
        """
        cfg = self.costmap_config
        info = msg.info
        if (info.width, info.height) != (cfg.size_cells, cfg.size_cells) or \
                abs(info.resolution - cfg.resolution) > 1e-6:
            self.reasons.warn('costmap-shape', (
                f'cost map ignored: it is {info.width} x {info.height} cells of '
                f'{info.resolution:.4g} m, but the policy was trained on {cfg.size_cells} x '
                f'{cfg.size_cells} of {cfg.resolution:.4g} m; set costmap_builder\'s costmap.* '
                f'parameters to the policy\'s (its manifest lists them)'))
            return Latest.KEEP
        self.reasons.clear('costmap-shape')
        layer = self.reasons.accept('costmap-data', 'cost map', obstacle_layer_from_occupancy,
                                    msg.data, cfg)
        if layer is None:
            return Latest.KEEP
        return layer, conversions.to_seconds(msg.header.stamp)

    def _on_goal(self, msg):
        goal = self.reasons.accept('goal', 'goal', conversions.goal_from_msg, msg,
                                   self.config.odom_frame)
        if goal is None:
            return
        self.get_logger().info(f'new goal ({goal[0]:.2f}, {goal[1]:.2f})')
        self._changed(self.loop.set_goal(goal, self.now()))

    def _on_estop(self, msg):
        transition = self.loop.on_estop(msg.data, self.now())
        if transition is not None:
            if msg.data:
                self._send(self.loop.body.zero)          # at once, not at the next tick
                self.get_logger().warn('emergency stop pressed: holding zero velocity')
            self._changed(transition)

    def _on_help(self, msg):
        request = self.reasons.accept('help-bad', 'help request', conversions.parse_json_msg,
                                      msg, HELP_REQUEST_SCHEMA)
        if request is None:
            return
        # It acts on the next tick (at most a control period away), in every runner alike.
        self._changed(self.loop.on_help_request(request, self.now()))

    def _on_sequence(self, msg):
        payload = self.reasons.accept('sequence-bad', 'action sequence',
                                      conversions.parse_json_msg, msg, ACTION_SEQUENCE_SCHEMA)
        if payload is None:
            return
        command, now = payload.get('command', 'execute'), self.now()
        if command in ('cancel', 'stop'):
            transition = self.loop.cancel(now)
            self._send(self.loop.body.zero)
            self._changed(transition)
        elif command == 'resume':
            self._changed(self.loop.resume(now))
        elif command != 'execute':
            self.get_logger().warn(f'action sequence ignored: unknown command {command!r}')
        else:
            try:
                transition = self.loop.on_sequence(payload.get('steps', []), now,
                                                   payload.get('instruction', ''),
                                                   through_indices(payload))
            except StepError as exc:
                self.get_logger().warn(f'action sequence refused: {exc}')
                return
            self._changed(transition)

    # --- control -------------------------------------------------------------------------
    def _on_tick(self):
        now = self.now()
        odom = self._odom.get()
        pose, pose_stamp = odom if odom is not None else (None, None)
        obstacle, obstacle_stamp = self._costmap.get()
        tick = self.loop.step(now, pose, pose_stamp, obstacle, obstacle_stamp)
        if tick.hold is not None:
            self.reasons.warn(*tick.hold)
        else:
            self.reasons.clear(*HOLD_KEYS)
        self._remember_path(pose)
        out = tick.policy_output
        if out is not None:
            self._epistemic = out.epistemic
            self.uncertainty_pub.publish(conversions.uncertainty_msg(
                out.epistemic, out.aleatoric, out.total, now, self.config.base_frame))
        if tick.command is not None:      # a stopped robot falls silent after a few zeros
            self._send(tick.command)
        for request in (tick.help, tick.repeat_help):
            if request is not None:
                self.help_pub.publish(conversions.json_msg(request))
        self._changed(*tick.transitions)

    def destroy_node(self):
        stop_before_exit(self, self.cmd_pub, lambda: self._send(self.loop.body.zero))
        self.readers.destroy()
        super().destroy_node()


def main(args=None):
    # Five small MLPs a tick: one thread is faster than torch's pool of spinning threads.
    import torch
    torch.set_num_threads(1)
    run_node(PolicyNode, 'policy', args, startup_errors=(PolicyFileError, FileNotFoundError))


if __name__ == '__main__':
    main()
