"""
``policy``: the ensemble drives, and the RE-MOVE state machine decides who is in charge.

Subscribes ``remove/costmap``, ``odom``, ``goal_pose``, ``remove/help_request`` and
``remove/action_sequence``; publishes ``cmd_vel`` (the only velocity output of the stack),
``remove/uncertainty`` and ``remove/state`` (transient local).

States (DESIGN.md section 3)::

    NAVIGATING         the policy acts on every control tick
    WAITING_FOR_HELP   zero velocity until an action sequence (or an explicit resume) arrives;
                       the help request is re-published periodically
    EXECUTING_FEEDBACK the step executor carries out the operator's steps, closed-loop on odom
    GOAL_REACHED       zero velocity until a new goal
    IDLE               no goal yet

Safety does not depend on the network: every command is clamped to the configured limits;
stale or missing cost map or odometry means zero velocity; shutdown sends zero; an obstacle in
the direction of travel closer than ``estop_distance`` stops the robot and latches: it moves
again only on a new action sequence or an explicit resume, never by itself.
"""

import dataclasses
import math
from typing import Optional

from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String

from remove_nav import conversions
from remove_nav.core.costmap import (CostmapBuilder, CostmapConfig, obstacle_layer_from_occupancy,
                                     ScanError)
from remove_nav.core.executor import ExecutorConfig, StepError, StepExecutor
from remove_nav.core.policy import EnsemblePolicy, PolicyFileError
from remove_nav.core.safety import obstacle_in_path, ProgressWatch, velocity_limit
from remove_nav.core.settings import setting, Settings
from remove_nav.nodes.costmap_builder import goal_from_msg, Reasons
from remove_nav.nodes import run_node
from remove_nav.params import declare_settings

NAVIGATING = 'NAVIGATING'
WAITING_FOR_HELP = 'WAITING_FOR_HELP'
EXECUTING_FEEDBACK = 'EXECUTING_FEEDBACK'
GOAL_REACHED = 'GOAL_REACHED'
IDLE = 'IDLE'

STATE_SCHEMA = 'remove/state/v1'
HELP_SCHEMA = 'remove/help_request/v1'
SEQUENCE_SCHEMA = 'remove/action_sequence/v1'


@dataclasses.dataclass(frozen=True)
class PolicyNodeConfig(Settings):
    """Parameters of the ``policy`` node."""

    model_path: str = setting('', 'Policy file (.pt); empty: the shipped default model.',
                              read_only=True)
    control_hz: float = setting(20.0, 'Control rate [Hz] (Nav2 controller default).',
                                low=1.0, high=200.0, read_only=True)
    cmd_vel_stamped: bool = setting(True, 'Publish cmd_vel as TwistStamped (Clearpath Jazzy '
                                    'Husky, diff_drive_controller) or Twist (Nav2 default).',
                                    read_only=True)
    max_linear_speed: float = setting(1.0, 'No command ever exceeds this |v| [m/s].', low=0.0,
                                      high=5.0)
    max_angular_speed: float = setting(1.0, 'No command ever exceeds this |omega| [rad/s].',
                                       low=0.0, high=5.0)
    costmap_timeout_s: float = setting(0.5, 'A cost map older than this means zero velocity '
                                       '[s].', low=0.01, high=10.0)
    odom_timeout_s: float = setting(0.5, 'Odometry older than this means zero velocity [s].',
                                    low=0.01, high=10.0)
    goal_tolerance: float = setting(0.5, 'The goal is reached within this distance [m].',
                                    low=0.05, high=10.0)
    help_republish_s: float = setting(5.0, 'While waiting, re-publish the help request this '
                                      'often [s].', low=0.5, high=600.0)
    estop_distance: float = setting(0.3, 'Stop and latch when an obstacle cell is closer than '
                                    'this ahead of the chassis in the direction of travel, '
                                    'while the policy drives [m]; 0 disables.', low=0.0,
                                    high=5.0)
    progress_timeout_s: float = setting(15.0, 'Ask for help when the policy drives this long '
                                        'without getting progress_distance closer to the goal '
                                        '[s]; 0 disables.', low=0.0, high=3600.0)
    progress_distance: float = setting(0.5, 'Progress that counts [m].', low=0.01, high=100.0)
    body_half_length: float = setting(0.5, 'Chassis front/back from base_link [m] (Husky '
                                      'A200: 0.5).', low=0.0, high=5.0)
    body_half_width: float = setting(0.34, 'Chassis side from base_link [m] (Husky A200: '
                                     '0.34).', low=0.0, high=5.0)
    odom_frame: str = setting('odom', 'Frame of odometry and goal (REP-105).', read_only=True)
    base_frame: str = setting('base_link', 'Robot body frame (REP-105).', read_only=True)
    executor: ExecutorConfig = setting(ExecutorConfig(), 'Executing operator steps.')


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
        self.costmap_config = CostmapConfig.from_mapping(
            policy.manifest.get('costmap', {}), 'policy manifest costmap')
        self.builder = CostmapBuilder(self.costmap_config)
        self.steps_executor = StepExecutor(policy.action_set, cfg.executor)
        self.reasons = Reasons(self.get_logger())
        self.mode = IDLE
        self.mode_since = 0.0
        self.mode_reason = ''
        self._obstacle = None
        self._costmap_stamp = None
        self._odom = None
        self._goal = None
        self._help = None
        self._help_published = -math.inf
        self._instruction = ''
        self.last_command = (0.0, 0.0)
        self.progress = ProgressWatch(cfg.progress_timeout_s, cfg.progress_distance)

        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.cmd_pub = self.create_publisher(conversions.velocity_type(cfg.cmd_vel_stamped),
                                             'cmd_vel', 10)
        self.uncertainty_pub = self.create_publisher(Vector3Stamped, 'remove/uncertainty', 10)
        self.state_pub = self.create_publisher(String, 'remove/state', latched)
        self.help_pub = self.create_publisher(String, 'remove/help_request', 10)
        self.create_subscription(OccupancyGrid, 'remove/costmap', self._on_costmap, 10)
        self.create_subscription(Odometry, 'odom', self._on_odom, 10)
        # A latched goal (the simulator, a late start) and a plain one (RViz, `ros2 topic
        # pub`): a transient-local reader never matches a volatile writer, so take both.
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, latched)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, 10)
        self.create_subscription(String, 'remove/help_request', self._on_help, 10)
        self.create_subscription(String, 'remove/action_sequence', self._on_sequence, 10)
        self.create_timer(1.0 / cfg.control_hz, self._on_tick)
        self._set_mode(IDLE, 'no goal yet')
        self.get_logger().info(
            f'policy: {policy.members} members over {len(policy.action_set)} actions, '
            f'{cfg.control_hz:g} Hz, limits {cfg.max_linear_speed} m/s, '
            f'{cfg.max_angular_speed} rad/s')

    # --- time and state ----------------------------------------------------------------
    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _set_mode(self, mode, reason=''):
        if mode != self.mode or reason != self.mode_reason:
            self.get_logger().info(f'{self.mode} -> {mode}' + (f': {reason}' if reason else ''))
        self.mode, self.mode_reason, self.mode_since = mode, reason, self.now()
        self.progress.restart()
        self.state_pub.publish(conversions.json_msg(self.state()))

    def state(self) -> dict:
        """The ``remove/state/v1`` payload."""
        payload = {'schema': STATE_SCHEMA, 'mode': self.mode, 'since': self.mode_since,
                   'reason': self.mode_reason}
        if self._goal is not None:
            payload['goal'] = {'x': self._goal[0], 'y': self._goal[1]}
        if self.mode == EXECUTING_FEEDBACK:
            payload['steps'] = [s.to_mapping() for s in self.steps_executor.steps]
            payload['instruction'] = self._instruction
        return payload

    def _send(self, v, omega):
        cfg = self.config
        v, omega = velocity_limit(v, omega, cfg.max_linear_speed, cfg.max_angular_speed)
        self.last_command = (v, omega)
        self.cmd_pub.publish(conversions.velocity_msg(v, omega, cfg.cmd_vel_stamped, self.now(),
                                                      cfg.base_frame))

    def _stop(self):
        self._send(0.0, 0.0)

    # --- inputs --------------------------------------------------------------------------
    def _on_costmap(self, msg):
        cfg = self.costmap_config
        info = msg.info
        if (info.width, info.height) != (cfg.size_cells, cfg.size_cells) or \
                abs(info.resolution - cfg.resolution) > 1e-6:
            self.reasons.warn('costmap-shape', (
                f'cost map ignored: it is {info.width} x {info.height} cells of '
                f'{info.resolution:.4g} m, but the policy was trained on {cfg.size_cells} x '
                f'{cfg.size_cells} of {cfg.resolution:.4g} m; set costmap_builder\'s costmap.* '
                f'parameters to the policy\'s (its manifest lists them)'))
            return
        self.reasons.clear('costmap-shape')
        self._obstacle = obstacle_layer_from_occupancy(msg.data, cfg)
        self._costmap_stamp = conversions.to_seconds(msg.header.stamp)

    def _on_odom(self, msg):
        pose, _ = conversions.odometry_pose(msg)
        self._odom = (pose, conversions.to_seconds(msg.header.stamp))

    def _on_goal(self, msg):
        try:
            goal = goal_from_msg(msg, self.config.odom_frame)
        except ValueError as exc:
            self.reasons.warn('goal', f'goal ignored: {exc}')
            return
        self.reasons.clear('goal')
        self._goal = goal
        self.get_logger().info(f'new goal ({goal[0]:.2f}, {goal[1]:.2f})')
        if self.mode in (IDLE, GOAL_REACHED):
            self._set_mode(NAVIGATING, 'new goal')

    def _on_help(self, msg):
        try:
            request = conversions.parse_json_msg(msg, HELP_SCHEMA)
        except ValueError as exc:
            self.reasons.warn('help-bad', f'help request ignored: {exc}')
            return
        if request.get('origin') == 'policy':
            return  # our own re-publication
        if self.mode != NAVIGATING:
            return
        self._stop()
        self._help = request
        self._help_published = self.now()
        self._set_mode(WAITING_FOR_HELP, request.get('reason', 'uncertainty rose'))

    def _on_sequence(self, msg):
        try:
            payload = conversions.parse_json_msg(msg, SEQUENCE_SCHEMA)
        except ValueError as exc:
            self.reasons.warn('sequence-bad', f'action sequence ignored: {exc}')
            return
        command = payload.get('command', 'execute')
        if command in ('cancel', 'stop'):
            self.steps_executor.cancel('cancelled by the operator')
            self._stop()
            if self.mode in (EXECUTING_FEEDBACK, NAVIGATING):
                self._set_mode(WAITING_FOR_HELP, 'cancelled by the operator')
            return
        if command == 'resume':
            if self.mode in (WAITING_FOR_HELP, EXECUTING_FEEDBACK) and self._goal is not None:
                self.steps_executor.cancel('resumed')
                self._set_mode(NAVIGATING, 'resumed by the operator')
            return
        if command != 'execute':
            self.get_logger().warn(f'action sequence ignored: unknown command {command!r}')
            return
        try:
            steps = self.steps_executor.start(payload.get('steps', []))
        except StepError as exc:
            self.get_logger().warn(f'action sequence refused: {exc}')
            return
        self._instruction = str(payload.get('instruction', ''))
        self._set_mode(EXECUTING_FEEDBACK, f'{len(steps)} operator step(s)')

    # --- control -------------------------------------------------------------------------
    def _fresh_pose(self, now):
        if self._odom is None:
            self.reasons.warn('no-odom', 'holding zero velocity: no odometry yet (odom)')
            return None
        pose, stamp = self._odom
        if now - stamp > self.config.odom_timeout_s:
            self.reasons.warn('odom-stale', f'holding zero velocity: odometry is '
                                            f'{now - stamp:.2f} s old')
            return None
        self.reasons.clear('no-odom', 'odom-stale')
        return pose

    def _on_tick(self):
        now = self.now()
        if self.mode in (IDLE, GOAL_REACHED):
            self._stop()
            return
        if self.mode == WAITING_FOR_HELP:
            self._stop()
            if self._help is not None and now - self._help_published >= \
                    self.config.help_republish_s:
                self._help_published = now
                self.help_pub.publish(conversions.json_msg(dict(
                    self._help, origin='policy', republished=True)))
            return
        pose = self._fresh_pose(now)
        if pose is None:
            self._stop()
            return
        if self.mode == EXECUTING_FEEDBACK:
            command = self.steps_executor.update(pose, now)
            self._send(command.v, command.omega)
            if command.finished:
                self._help = None
                self._set_mode(NAVIGATING, 'operator steps done, moving on')
            elif command.done:
                self._set_mode(WAITING_FOR_HELP, f'operator steps stopped: {command.reason}')
            return
        self._navigate(pose, now)

    def _navigate(self, pose, now):
        cfg = self.config
        goal = self._goal
        distance = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if distance <= cfg.goal_tolerance:
            self._stop()
            self._set_mode(GOAL_REACHED, f'within {distance:.2f} m of the goal')
            return
        if self._obstacle is None or now - self._costmap_stamp > cfg.costmap_timeout_s:
            age = 'no cost map yet' if self._obstacle is None else \
                f'cost map is {now - self._costmap_stamp:.2f} s old'
            self.reasons.warn('costmap-stale', f'holding zero velocity: {age} (remove/costmap)')
            self._stop()
            return
        self.reasons.clear('costmap-stale')
        try:
            grid = self.builder.compose(self._obstacle, pose, goal)
        except ScanError as exc:
            self.reasons.warn('compose', f'holding zero velocity: {exc}')
            self._stop()
            return
        if self._stalled(distance, now, pose):
            return
        out = self.policy.act(self.policy.featurize(grid, distance))
        self.uncertainty_pub.publish(conversions.uncertainty_msg(
            out.epistemic, out.aleatoric, out.total, now, cfg.base_frame))
        action = self.policy.action_set[out.action]
        if obstacle_in_path(self._obstacle, self.costmap_config, action.v, cfg.estop_distance,
                            cfg.body_half_length, cfg.body_half_width):
            self._stop()
            self._ask(now, pose, 'emergency stop',
                      f'I stopped: something is within {cfg.estop_distance} m '
                      f'{"ahead" if action.v > 0 else "behind"}. Tell me how to get past it.',
                      out.epistemic)
            self._set_mode(WAITING_FOR_HELP, 'emergency stop: obstacle in the path')
            return
        self._send(action.v, action.omega)

    def _stalled(self, distance, now, pose) -> bool:
        """Ask for help when the policy makes no progress (wandering where it is unsure)."""
        if not self.progress.stalled(distance, now):
            return False
        self._stop()
        self._ask(now, pose, 'no progress',
                  f'I have not got closer to the goal in {self.config.progress_timeout_s:g} s. '
                  'Tell me which way to go.')
        self._set_mode(WAITING_FOR_HELP, 'no progress toward the goal')
        return True

    def _ask(self, now, pose, reason, message, epistemic=None):
        self._help = {'schema': HELP_SCHEMA, 'stamp': now, 'reason': reason, 'origin': 'policy',
                      'epistemic': epistemic,
                      'pose': {'x': pose[0], 'y': pose[1], 'yaw': pose[2]}, 'message': message}
        self.help_pub.publish(conversions.json_msg(self._help))
        self._help_published = now

    def destroy_node(self):
        try:
            self._stop()
        except Exception:  # noqa: B902 the context may already be shut down
            pass
        super().destroy_node()


def main(args=None):
    run_node(PolicyNode, 'policy', args, startup_errors=(PolicyFileError, FileNotFoundError))


if __name__ == '__main__':
    main()
