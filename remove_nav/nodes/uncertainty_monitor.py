"""
``uncertainty_monitor``: watches the epistemic-uncertainty stream and asks for help when it jumps.

Subscribes ``remove/uncertainty`` (x = epistemic, nats), ``remove/state`` (transient local),
``odom`` (for the pose in the request) and ``remove/costmap`` (for what the request says the
robot sees: :mod:`remove_nav.core.view`); publishes ``remove/help_request`` (JSON, schema
``remove/help_request/v2``) and ``remove/changepoint`` (``Vector3Stamped``: x the posterior
probability of a recent changepoint, y and z the regime means before and after it [nats]), for
plots. When to feed, reset and hold off the detector is
:class:`~remove_nav.core.monitor.HelpMonitor`'s.
"""

import dataclasses
import math

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from remove_nav import conversions
from remove_nav.core import husky
from remove_nav.core.monitor import HelpMonitor, MonitorConfig
from remove_nav.core.protocol import Mode, state_goal, STATE_SCHEMA, Topic
from remove_nav.core.settings import setting
from remove_nav.core.view import describe, goal_in_base
from remove_nav.nodes import Diagnostics, diagnostics_setting, OK, Readers, Reasons, run_node
from remove_nav.params import declare_settings
from std_msgs.msg import String


@dataclasses.dataclass(frozen=True)
class MonitorNodeConfig(MonitorConfig):
    """Parameters of the ``uncertainty_monitor`` node."""

    base_frame: str = setting('base_link', 'Frame of remove/changepoint (REP-105).',
                              read_only=True)
    body_half_length: float = setting(husky.HALF_LENGTH, 'Chassis front/back from base_link '
                                      '[m], for what a request says the robot sees: distances '
                                      'from its bumper (the same as the policy node).',
                                      low=0.0, high=5.0)
    body_half_width: float = setting(husky.HALF_WIDTH, 'Chassis side from base_link [m]: the '
                                     'gaps a request gives are this and 0.1 m each side wide '
                                     '(the same as the policy node).', low=0.0, high=5.0)
    diagnostics_topic: str = diagnostics_setting()


def _finite_or_zero(value) -> float:
    return float(value) if value is not None and math.isfinite(value) else 0.0


class UncertaintyMonitorNode(Node):
    """Bayesian online changepoint detection on ``remove/uncertainty``."""

    def __init__(self, **kwargs):
        super().__init__('uncertainty_monitor', **kwargs)
        self.config = declare_settings(self, MonitorNodeConfig)
        self.monitor = HelpMonitor(self.config)
        self.reasons = Reasons(self.get_logger())
        self._goal = None              # remove/state's goal (x, y) in odom
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.help_pub = self.create_publisher(String, Topic.HELP_REQUEST, 10)
        self.cp_pub = self.create_publisher(Vector3Stamped, Topic.CHANGEPOINT, 10)
        self.create_subscription(Vector3Stamped, Topic.UNCERTAINTY, self.reasons.guard(
            'uncertainty-failed', 'uncertainty sample', self._on_uncertainty), 10)
        self.create_subscription(String, Topic.STATE, self.reasons.guard(
            'state-failed', 'state', self._on_state), latched)
        self.readers = Readers(self)
        self._odom = self.readers.latest(Odometry, Topic.ODOM, 10, conversions.stamped_pose)
        self._costmap = self.readers.latest(OccupancyGrid, Topic.COSTMAP, 1)
        self.diagnostics = Diagnostics(self, self._diagnose,
                                       topic=self.config.diagnostics_topic)

    def _diagnose(self):
        monitor = self.monitor
        return [('detector', OK, 'listening' if monitor.listening else
                 'silent until the robot navigates again',
                 {'mode': monitor.mode, 'help_requests': monitor.requests})]

    @property
    def mode(self):
        """Return the robot's mode as last heard on ``remove/state`` (None before)."""
        return self.monitor.mode

    @property
    def requests(self) -> int:
        return self.monitor.requests

    @property
    def detector(self):
        return self.monitor.detector

    def _pose(self):
        odom = self._odom.get()
        return odom[0] if odom is not None else None

    def _view(self):
        """Describe the latest ``remove/costmap`` (None: none yet, or one that cannot be)."""
        msg = self._costmap.get()
        if msg is None:
            return None
        try:
            view = conversions.costmap_view(msg)
        except ValueError as exc:
            self.reasons.warn('costmap', f'remove/costmap not described: {exc}')
            return None
        self.reasons.clear('costmap')
        cfg = self.config
        return describe(view.obstacle, view.config, half_length=cfg.body_half_length,
                        half_width=cfg.body_half_width,
                        goal=goal_in_base(self._goal, self._pose()))

    def _on_state(self, msg):
        try:
            state = conversions.parse_json_msg(msg, STATE_SCHEMA)
            mode = Mode(state.get('mode'))
        except ValueError as exc:
            self.reasons.warn('state', f'state ignored: {exc}')
            return
        self._goal = state_goal(state)
        note = self.monitor.observe_mode(mode)
        if note:
            self.get_logger().info(note)

    def _on_uncertainty(self, msg):
        epistemic = msg.vector.x
        update = self.monitor.update(epistemic, conversions.to_seconds(msg.header.stamp),
                                     self._pose, self._view)
        if update is None:
            return
        result = update.result
        if result.rejected:
            self.reasons.warn('sample', f'uncertainty sample ignored: not finite ({epistemic})')
            return
        self.reasons.clear('sample')
        if self.cp_pub.get_subscription_count():      # plots and bags; nobody else needs it
            cp = Vector3Stamped()
            cp.header = msg.header
            cp.header.frame_id = self.config.base_frame
            cp.vector.x = float(result.changepoint_probability)
            cp.vector.y = _finite_or_zero(result.mean_before)
            cp.vector.z = _finite_or_zero(result.mean_after)
            self.cp_pub.publish(cp)
        if update.request is not None:
            self.get_logger().info(f'help requested: {update.request["message"]}')
            self.help_pub.publish(conversions.json_msg(update.request))

    def destroy_node(self):
        self.readers.destroy()
        super().destroy_node()


def main(args=None):
    run_node(UncertaintyMonitorNode, 'uncertainty_monitor', args)


if __name__ == '__main__':
    main()
