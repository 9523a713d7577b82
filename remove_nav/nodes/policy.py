"""
``policy``: the ensemble drives, and the RE-MOVE loop decides who is in charge.

Subscribes ``remove/costmap``, ``odom``, ``goal_pose``, ``remove/help_request``,
``remove/action_sequence``, ``platform/emergency_stop`` and ``platform/safety_stop``;
publishes ``cmd_vel`` (the only velocity output of the stack),
``remove/uncertainty``, ``remove/help_request`` (its own: emergency stop, no progress, and
re-publications while it waits) and ``remove/state`` (transient local).

The modes and every decision are :class:`~remove_nav.core.loop.RemoveLoop`'s; this node turns
messages into its arguments and its ticks into messages. Safety does not depend on the
network: every command is clamped to the configured limits; stale or missing cost map or
odometry means zero velocity; shutdown sends zero; an obstacle in the direction of travel
closer than ``estop_distance`` stops the robot and latches until a new action sequence or an
explicit resume. A tick that falls on a scan waits for that scan's cost map, so the command
follows the newest view within the control period.
"""

import dataclasses
import math
from typing import Optional

from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_nav.core.costmap import blind_depth_ahead, obstacle_layer_from_occupancy
from remove_nav.core.executor import StepError
from remove_nav.core.loop import HOLD_KEYS, HuskyEmbodiment, LoopConfig, RemoveLoop
from remove_nav.core.policy import EnsemblePolicy, PolicyFileError
from remove_nav.core.protocol import ACTION_SEQUENCE_SCHEMA, Mode, state_payload, Topic
from remove_nav.core.settings import setting
from remove_nav.nodes import (age_check, Diagnostics, diagnostics_setting, navigators_check, OK,
                              Readers, Reasons, run_node, stop_before_exit, WARN)
from remove_nav.params import declare_settings
from std_msgs.msg import Bool, String
from visualization_msgs.msg import MarkerArray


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
    accepted_blind_distance: float = setting(
        0.0, 'How much of the stop zone ahead of the bumper (estop_distance deep) the sensor '
             'may leave unseen without a warning [m]: the cells remove/costmap marks unknown, '
             'closer to the laser than its range_min.', low=0.0, high=5.0)
    diagnostics_topic: str = diagnostics_setting()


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
        self._graph_reasons = Reasons(self.get_logger())     # what else is in the graph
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
        # Each map as it comes: the tick of a scan's own instant waits for its map.
        self._map = (None, None)            # (obstacle layer, stamp)
        self._scan_period = None            # between maps [s], learnt from their stamps
        self._deferred = False              # a tick waits for the map due now
        self.blind_ahead = 0.0              # [m] of the stop zone the sensor cannot see
        # Unguarded: decoding says why a map is unusable itself, and the tick it may run must
        # fail as the timer's would.
        self.create_subscription(OccupancyGrid, Topic.COSTMAP, self._on_costmap, 10)
        # A latched goal (the simulator, a late start) and a plain one (RViz, `ros2 topic
        # pub`): a transient-local reader never matches a volatile writer, so take both.
        on_goal = self.reasons.guard('goal-failed', 'goal', self._on_goal)
        self.create_subscription(PoseStamped, Topic.GOAL, on_goal, latched)
        self.create_subscription(PoseStamped, Topic.GOAL, on_goal, 10)
        self.create_subscription(String, Topic.HELP_REQUEST, self.reasons.guard(
            'help-failed', 'help request', self._on_help), 10)
        self.create_subscription(String, Topic.ACTION_SEQUENCE, self.reasons.guard(
            'sequence-failed', 'action sequence', self._on_sequence), 10)
        # Both of the platform's stops (Clearpath's twist_mux locks both): either pressed
        # stops the robot. Best effort matches the platform's sensor-data publisher and a
        # reliable one alike.
        self._stops = {Topic.EMERGENCY_STOP: False, Topic.SAFETY_STOP: False}
        for topic in self._stops:
            self.create_subscription(Bool, topic, self.reasons.guard(
                f'{topic}-failed', topic, lambda msg, topic=topic: self._on_stop(topic, msg)),
                qos_profile_sensor_data)
        self.create_timer(1.0 / cfg.control_hz, self._on_timer)
        # How long a tick waits for its scan's map: half a period of wall time, then it acts
        # on the map it has (a map that is lost must not cost the period its command).
        self._map_wait = self.create_timer(0.5 / cfg.control_hz, self._on_map_wait,
                                           clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._map_wait.cancel()
        self._publish_state()
        self.diagnostics = Diagnostics(self, self._diagnose, topic=cfg.diagnostics_topic)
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
                ('costmap',) + age_check('cost map', self._map[1], now,
                                         cfg.costmap_timeout_s),
                self._blind_check(),
                navigators_check(self, self._graph_reasons)]

    def _blind_check(self):
        cfg = self.config
        values = {'blind_ahead_of_bumper': f'{self.blind_ahead:.3f}',
                  'accepted_blind_distance': cfg.accepted_blind_distance}
        if self.blind_ahead <= cfg.accepted_blind_distance:
            return 'blind zone', OK, 'the sensor sees the stop zone ahead', values
        return 'blind zone', WARN, (
            f'the sensor cannot see {self.blind_ahead:.2f} m of the {cfg.estop_distance:g} m '
            'stop zone ahead of the bumper (cells remove/costmap marks unknown): what it saw '
            'there is kept until seen again, but something that enters it unseen is not '
            'stopped for'), values

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def state(self) -> dict:
        """Return the ``remove/state/v1`` payload."""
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
        Decode a ``remove/costmap`` into ``(obstacle layer, stamp)``; None if it cannot be used.

        A map that cannot be used is said once: the last good map guards until it is stale.
        """
        cfg = self.costmap_config
        info = msg.info
        if (info.width, info.height) != (cfg.size_cells, cfg.size_cells) or \
                abs(info.resolution - cfg.resolution) > 1e-6:
            self.reasons.warn('costmap-shape', (
                f'cost map ignored: it is {info.width} x {info.height} cells of '
                f'{info.resolution:.4g} m, but the policy was trained on {cfg.size_cells} x '
                f"{cfg.size_cells} of {cfg.resolution:.4g} m; set costmap_builder's costmap.* "
                f"parameters to the policy's (its manifest lists them)"))
            return None
        self.reasons.clear('costmap-shape')
        layer = self.reasons.accept('costmap-data', 'cost map', obstacle_layer_from_occupancy,
                                    msg.data, cfg)
        if layer is None:
            return None
        loop = self.config
        # The largest seen: a remembered obstacle in the zone hides its blindness, the
        # sensor's blind zone stays.
        self.blind_ahead = max(self.blind_ahead, blind_depth_ahead(
            msg.data, cfg, loop.body_half_length, loop.body_half_width, loop.estop_distance))
        if self.blind_ahead > loop.accepted_blind_distance:
            self.reasons.warn('blind', f'{self._blind_check()[2]} (docs/husky.md, "3D LiDAR")')
        return layer, conversions.to_seconds(msg.header.stamp)

    def _on_costmap(self, msg):
        decoded = self._decode_costmap(msg)
        if decoded is None:
            return
        last = self._map[1]
        self._map = decoded
        if last is not None and 0.0 < decoded[1] - last < 1.0:
            gap = decoded[1] - last
            self._scan_period = gap if self._scan_period is None else \
                0.8 * self._scan_period + 0.2 * gap
        if self._end_wait():
            self._on_tick()

    def _on_map_wait(self):
        if self._end_wait():
            self._on_tick()

    def _end_wait(self) -> bool:
        """Stop waiting for a map; whether a tick was waiting (and so is due now)."""
        self._map_wait.cancel()
        waiting, self._deferred = self._deferred, False
        return waiting

    def _map_due(self, now) -> bool:
        """Decide whether a scan was due by now and its map is on its way (it takes a few ms)."""
        period, last = self._scan_period, self._map[1]
        if period is None or last is None:
            return False
        # The latest scan instant by now, a lost map or two after the last one included; a
        # map more than half a scan period late is not coming: the stale map holds.
        due = last + period * max(1, math.floor((now - last) / period + 1e-3 / period))
        return due - 1e-3 <= now < due + 0.5 * period

    def _on_goal(self, msg):
        goal = self.reasons.accept('goal', 'goal', conversions.goal_from_msg, msg,
                                   self.config.odom_frame)
        if goal is None:
            return
        self.get_logger().info(f'new goal ({goal[0]:.2f}, {goal[1]:.2f})')
        self._changed(self.loop.set_goal(goal, self.now()))

    def _on_stop(self, topic, msg):
        self._stops[topic] = bool(msg.data)
        what = 'emergency stop' if topic == Topic.EMERGENCY_STOP else 'safety stop'
        transition = self.loop.on_estop(any(self._stops.values()), self.now(), what)
        if transition is not None:
            if msg.data:
                self._send(self.loop.body.zero)          # at once, not at the next tick
                self.get_logger().warn(f'{what} pressed ({topic}): holding zero velocity')
            self._changed(transition)

    def _on_help(self, msg):
        request = self.reasons.accept('help-bad', 'help request',
                                      conversions.help_request_from_msg, msg)
        if request is None:
            return
        # It acts on the next tick (at most a control period away), in every runner alike.
        self._changed(self.loop.on_help_request(request, self.now()))

    def _on_sequence(self, msg):
        payload = self.reasons.accept('sequence-bad', 'action sequence',
                                      conversions.parse_json_msg, msg, ACTION_SEQUENCE_SCHEMA)
        if payload is None:
            return
        try:
            taken = self.loop.take_sequence(payload, self.now())
        except StepError as exc:
            self.get_logger().warn(f'action sequence refused: {exc}')
            return
        if taken.stop_now:
            self._send(self.loop.body.zero)
        self._changed(taken.transition)

    # --- control -------------------------------------------------------------------------
    def _on_timer(self):
        """
        Run one tick per control period, after the map of a scan that falls on this instant.

        When a scan falls on this instant, the tick waits for its map (``bench graph``: the
        command then follows the scan in a few ms, not a period later), at most half a period
        of wall time.
        """
        # A tick still waiting (the wait did not end it) acts now, in this period's place.
        if not self._end_wait() and self._map_due(self.now()):
            self._deferred = True
            self._map_wait.reset()
            return
        self._on_tick()

    def _on_tick(self):
        now = self.now()
        odom = self._odom.get()
        pose, pose_stamp = odom if odom is not None else (None, None)
        obstacle, obstacle_stamp = self._map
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
