"""
``uncertainty_monitor``: watches the epistemic-uncertainty stream and asks for help when it
jumps.

Subscribes ``remove/uncertainty`` (x = epistemic, nats), ``remove/state`` (transient local) and
``odom`` (for the pose in the request); publishes ``remove/help_request`` (JSON, schema
``remove/help_request/v1``) and ``remove/changepoint`` (``Vector3Stamped``: x the posterior
probability of a recent changepoint, y and z the regime means before and after it [nats]), for
plots. The detector is fed only while the policy is NAVIGATING; it starts afresh, with a
hold-off, when the robot returns to NAVIGATING after carrying out feedback, so the obstacle it
was just helped past does not trigger again at once.
"""

import dataclasses
import math

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String

from remove_nav import conversions
from remove_nav.core.changepoint import ChangepointConfig, OnlineChangepointDetector
from remove_nav.core.settings import setting, Settings
from remove_nav.nodes.costmap_builder import Reasons
from remove_nav.nodes import run_node
from remove_nav.params import declare_settings

HELP_SCHEMA = 'remove/help_request/v1'
STATE_SCHEMA = 'remove/state/v1'


@dataclasses.dataclass(frozen=True)
class MonitorNodeConfig(Settings):
    """Parameters of the ``uncertainty_monitor`` node."""

    base_frame: str = setting('base_link', 'Frame of remove/changepoint (REP-105).',
                              read_only=True)
    # Calibrated for the shipped policy by `remove-nav calibrate` (90 obstacle-free episodes,
    # seeds 5000-5089): its obstacle-free level and noise, and a floor of 0.2 nats below
    # which rises do not count (0.05 and 0.1 let 2 false requests through on the fitting
    # half). Run it again for another policy.
    changepoint: ChangepointConfig = setting(
        ChangepointConfig(baseline=0.008388, baseline_scale=0.002243, eps_min=0.2,
                          threshold=0.8),
        'The changepoint detector.')


def _finite(value):
    return float(value) if value is not None and math.isfinite(value) else None


def help_request(result, epistemic, stamp, pose=None) -> dict:
    """The ``remove/help_request/v1`` payload for a detector result that asked for help."""
    before, after, ratio = (_finite(result.mean_before), _finite(result.mean_after),
                            _finite(result.ratio))
    rise = (f'my uncertainty jumped {after / before:.0f}-fold (from {before:.3g} to '
            f'{after:.3g} nats)' if before and after is not None else 'my uncertainty jumped')
    payload = {
        'schema': HELP_SCHEMA, 'stamp': stamp, 'reason': 'uncertainty rose',
        'epistemic': _finite(epistemic),
        'changepoint_probability': _finite(result.changepoint_probability),
        'mean_before': before, 'mean_after': after, 'ratio': ratio,
        'changepoint_index': result.changepoint_index,
        'message': (f'I am not sure how to go on: {rise}, so I stopped. What should I do? For '
                    'example "go forward 2 m" or "turn left 45 degrees, then forward 1 m".'),
    }
    if pose is not None:
        payload['pose'] = {'x': pose[0], 'y': pose[1], 'yaw': pose[2]}
    return payload


class UncertaintyMonitorNode(Node):
    """Bayesian online changepoint detection on ``remove/uncertainty``."""

    def __init__(self, **kwargs):
        super().__init__('uncertainty_monitor', **kwargs)
        self.config = declare_settings(self, MonitorNodeConfig)
        self.detector = OnlineChangepointDetector(self.config.changepoint)
        self.reasons = Reasons(self.get_logger())
        self.mode = None
        self.requests = 0
        self._pose = None
        self._asked = False
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.help_pub = self.create_publisher(String, 'remove/help_request', 10)
        self.cp_pub = self.create_publisher(Vector3Stamped, 'remove/changepoint', 10)
        self.create_subscription(Vector3Stamped, 'remove/uncertainty', self._on_uncertainty, 10)
        self.create_subscription(String, 'remove/state', self._on_state, latched)
        self.create_subscription(Odometry, 'odom', self._on_odom, 10)

    def _on_odom(self, msg):
        self._pose, _ = conversions.odometry_pose(msg)

    def _on_state(self, msg):
        try:
            state = conversions.parse_json_msg(msg, STATE_SCHEMA)
        except ValueError as exc:
            self.reasons.warn('state', f'state ignored: {exc}')
            return
        mode, previous = state.get('mode'), self.mode
        self.mode = mode
        if mode != 'NAVIGATING' or previous == 'NAVIGATING':
            return
        self._asked = False
        if previous == 'EXECUTING_FEEDBACK' or previous == 'WAITING_FOR_HELP':
            self.detector.reset(hold_off=True)
            self.get_logger().info('feedback done: detector reset, hold-off '
                                   f'{self.config.changepoint.hold_off} samples')
        else:
            self.detector.reset(hold_off=False)

    def _on_uncertainty(self, msg):
        if self.mode not in (None, 'NAVIGATING') or self._asked:
            return
        epistemic = msg.vector.x
        result = self.detector.update(epistemic)
        if result.rejected:
            self.reasons.warn('sample', f'uncertainty sample ignored: not finite ({epistemic})')
            return
        self.reasons.clear('sample')
        cp = Vector3Stamped()
        cp.header = msg.header
        cp.header.frame_id = self.config.base_frame
        cp.vector.x = float(result.changepoint_probability)
        cp.vector.y = _finite(result.mean_before) or 0.0
        cp.vector.z = _finite(result.mean_after) or 0.0
        self.cp_pub.publish(cp)
        if result.help:
            self._asked = True
            self.requests += 1
            payload = help_request(result, epistemic, conversions.to_seconds(msg.header.stamp),
                                   self._pose)
            self.get_logger().info(f'help requested: {payload["message"]}')
            self.help_pub.publish(conversions.json_msg(payload))


def main(args=None):
    run_node(UncertaintyMonitorNode, 'uncertainty_monitor', args)


if __name__ == '__main__':
    main()
