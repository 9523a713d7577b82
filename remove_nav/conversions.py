"""
ROS messages <-> numpy and plain Python. Imports ``*_msgs``, never ``rclpy.node``.

Frames follow REP-105 (``odom`` -> ``base_link``), axes and units REP-103, scans REP-117.
"""

import array
import math
from typing import Any, Mapping, Optional

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
from remove_nav.core import protocol
from remove_nav.core.transport import quaternion_to_yaw, seconds_to_stamp, yaw_to_quaternion
from remove_nav.core.view import View
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String


# --- time ----------------------------------------------------------------------------------
def to_stamp(seconds: float) -> Time:
    """Seconds (sim or wall) -> ``builtin_interfaces/Time``."""
    sec, nanosec = seconds_to_stamp(seconds)
    return Time(sec=sec, nanosec=nanosec)


def to_seconds(stamp) -> float:
    """``builtin_interfaces/Time`` (or an rclpy Time's ``to_msg()``) -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def clock_msg(seconds: float) -> Clock:
    return Clock(clock=to_stamp(seconds))


# --- LaserScan -----------------------------------------------------------------------------
def laser_scan_msg(ranges, angle_min, angle_increment, range_min, range_max, stamp_s,
                   frame_id='base_link', scan_time=0.0) -> LaserScan:
    """
    Build a ``sensor_msgs/LaserScan``.

    :param ranges: (N,) [m]; +inf no return, -inf too close (REP-117).
    """
    ranges = np.asarray(ranges, dtype=np.float32)
    msg = LaserScan()
    msg.header.stamp = to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.angle_min = float(angle_min)
    msg.angle_increment = float(angle_increment)
    msg.angle_max = float(angle_min + (len(ranges) - 1) * angle_increment)
    msg.range_min = float(range_min)
    msg.range_max = float(range_max)
    msg.scan_time = float(scan_time)
    msg.time_increment = 0.0
    msg.ranges = array.array('f', ranges.tobytes())
    return msg


def laser_scan_arrays(msg: LaserScan) -> dict:
    """
    ``sensor_msgs/LaserScan`` -> keyword arguments of ``CostmapBuilder.update``.

    :return: ``ranges`` (N,) float32 [m], ``angle_min``, ``angle_increment``, ``range_min``,
        ``range_max`` and ``intensities`` (M,) float32 (empty when not sent).
    """
    return {'ranges': np.asarray(msg.ranges, dtype=np.float32),
            'angle_min': float(msg.angle_min), 'angle_increment': float(msg.angle_increment),
            'range_min': float(msg.range_min), 'range_max': float(msg.range_max),
            'intensities': np.asarray(msg.intensities, dtype=np.float32)}


# --- odometry and poses --------------------------------------------------------------------
def odometry_msg(x, y, yaw, v, omega, stamp_s, frame_id='odom',
                 child_frame_id='base_link') -> Odometry:
    """Planar ``nav_msgs/Odometry``; the twist is in ``child_frame_id`` as REP-105 says."""
    msg = Odometry()
    msg.header.stamp = to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x = float(x)
    msg.pose.pose.position.y = float(y)
    q = yaw_to_quaternion(yaw)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    msg.twist.twist.linear.x = float(v)
    msg.twist.twist.angular.z = float(omega)
    return msg


def odometry_pose(msg: Odometry):
    """``nav_msgs/Odometry`` -> ``((x, y, yaw), (v, omega))`` [m, rad, m/s, rad/s]."""
    p = msg.pose.pose
    o = p.orientation
    pose = (p.position.x, p.position.y, quaternion_to_yaw(o.x, o.y, o.z, o.w))
    return pose, (msg.twist.twist.linear.x, msg.twist.twist.angular.z)


def stamped_pose(msg: Odometry):
    """``nav_msgs/Odometry`` -> ``((x, y, yaw), stamp)`` [m, rad, s]."""
    return odometry_pose(msg)[0], to_seconds(msg.header.stamp)


def pose_stamped_msg(x, y, yaw, stamp_s, frame_id='odom') -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = yaw_to_quaternion(yaw)
    return msg


def pose_stamped_xy(msg: PoseStamped):
    """``geometry_msgs/PoseStamped`` -> ``(x, y)`` [m] in its header's frame."""
    return msg.pose.position.x, msg.pose.position.y


def goal_from_msg(msg: PoseStamped, odom_frame: str):
    """``(x, y)`` of a goal, or a ValueError naming what is wrong with it (frame, NaN)."""
    frame = msg.header.frame_id.lstrip('/')
    if frame not in ('', odom_frame):
        raise ValueError(f'goal_pose is in frame {frame!r} but must be in {odom_frame!r} '
                         '(no TF lookup here): publish the goal in the odometry frame')
    goal = pose_stamped_xy(msg)
    if not all(math.isfinite(g) for g in goal):
        raise ValueError(f'goal_pose is not finite: {goal}')
    return goal


# --- velocity commands ---------------------------------------------------------------------
def twist_values(msg):
    """``(v, omega)`` of a ``Twist`` or ``TwistStamped`` [m/s, rad/s]."""
    twist = msg.twist if isinstance(msg, TwistStamped) else msg
    return twist.linear.x, twist.angular.z


def velocity_msg(v, omega, stamped: bool, stamp_s=0.0, frame_id='base_link'):
    """Build a ``TwistStamped`` (Clearpath's Jazzy Husky, diff_drive_controller) or a ``Twist``."""
    twist = Twist()
    twist.linear.x = float(v)
    twist.angular.z = float(omega)
    if not stamped:
        return twist
    msg = TwistStamped()
    msg.header.stamp = to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.twist = twist
    return msg


def velocity_type(stamped: bool):
    return TwistStamped if stamped else Twist


# --- uncertainty ---------------------------------------------------------------------------
def uncertainty_msg(epistemic, aleatoric, total, stamp_s, frame_id='base_link'):
    """``Vector3Stamped``: x epistemic (mutual information), y aleatoric, z total [nats]."""
    msg = Vector3Stamped()
    msg.header.stamp = to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.vector.x, msg.vector.y, msg.vector.z = float(epistemic), float(aleatoric), float(total)
    return msg


# --- cost map ------------------------------------------------------------------------------
def occupancy_grid_msg(values, width, height, resolution, origin_xy, stamp_s,
                       frame_id='base_link') -> OccupancyGrid:
    """
    ``nav_msgs/OccupancyGrid`` of a robot-centric cost map.

    :param values: (height * width,) int8 costs 0..100, row-major, row 0 at ``origin_xy``.
    :param origin_xy: the map corner (cell (0, 0)'s outer corner) in ``frame_id`` [m].
    """
    msg = OccupancyGrid()
    msg.header.stamp = to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = float(resolution)
    msg.info.width = int(width)
    msg.info.height = int(height)
    msg.info.origin.position.x = float(origin_xy[0])
    msg.info.origin.position.y = float(origin_xy[1])
    msg.info.origin.orientation.w = 1.0
    # An array.array is taken as it is; a list would be checked and copied value by value.
    msg.data = array.array('b', np.ascontiguousarray(values, dtype=np.int8).tobytes())
    return msg


def occupancy_grid_array(msg: OccupancyGrid) -> np.ndarray:
    """``OccupancyGrid`` -> (height, width) float32 of its 0..100 values (-1 unknown kept)."""
    data = np.asarray(msg.data, dtype=np.int8).astype(np.float32)
    if data.size != msg.info.width * msg.info.height:
        raise ValueError(f'OccupancyGrid has {data.size} cells but info says '
                         f'{msg.info.width} x {msg.info.height}')
    return data.reshape(msg.info.height, msg.info.width)


def costmap_view(msg: OccupancyGrid):
    """
    Return the robot's view in a ``remove/costmap`` message: its obstacle layer and layout.

    :return: a :class:`~remove_nav.core.view.View`.
    :raises ValueError: for a grid that is not such a cost map (its shape, its values).
    """
    info = msg.info
    return View.from_occupancy(msg.data, info.width, info.height, info.resolution)


# --- JSON on String topics -----------------------------------------------------------------
def markers_msg(stamp_s: float, odom_frame: str, base_frame: str, half_length: float,
                half_width: float, goal=None, path=(), helps=(), label: str = ''):
    """
    Build the ``visualization_msgs/MarkerArray`` for RViz.

    The chassis footprint, the goal, the path driven, each help request (a red sphere and its
    reason) and a line of text over the robot.

    :param path: ``[(x, y)]`` in ``odom_frame`` [m]; :param helps: ``[(x, y, reason)]``.
    """
    from visualization_msgs.msg import Marker, MarkerArray
    from geometry_msgs.msg import Point

    stamp = to_stamp(stamp_s)

    def marker(mid, kind, frame, rgb, scale, ns='remove_nav'):
        m = Marker()
        m.header.stamp, m.header.frame_id = stamp, frame
        m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = float(scale)
        m.color.r, m.color.g, m.color.b = rgb
        m.color.a = 1.0
        return m

    out = MarkerArray()
    foot = marker(0, Marker.LINE_STRIP, base_frame, (0.0, 0.6, 1.0), 0.04)
    corners = ((half_length, half_width), (half_length, -half_width),
               (-half_length, -half_width), (-half_length, half_width),
               (half_length, half_width))
    foot.points = [Point(x=float(x), y=float(y), z=0.05) for x, y in corners]
    out.markers.append(foot)
    if goal is not None:
        g = marker(1, Marker.SPHERE, odom_frame, (0.1, 0.8, 0.1), 0.35)
        g.pose.position.x, g.pose.position.y = float(goal[0]), float(goal[1])
        out.markers.append(g)
    if len(path) >= 2:
        line = marker(2, Marker.LINE_STRIP, odom_frame, (1.0, 0.55, 0.1), 0.05)
        line.points = [Point(x=float(x), y=float(y), z=0.02) for x, y in path]
        out.markers.append(line)
    text = marker(3, Marker.TEXT_VIEW_FACING, base_frame, (1.0, 1.0, 1.0), 0.25)
    text.pose.position.z = 1.2
    text.text = label
    out.markers.append(text)
    for i, (x, y, reason) in enumerate(helps):
        ball = marker(10 + 2 * i, Marker.SPHERE, odom_frame, (0.9, 0.1, 0.1), 0.3, 'help')
        ball.pose.position.x, ball.pose.position.y = float(x), float(y)
        words = marker(11 + 2 * i, Marker.TEXT_VIEW_FACING, odom_frame, (0.9, 0.1, 0.1), 0.2,
                       'help')
        words.pose.position.x, words.pose.position.y, words.pose.position.z = \
            float(x), float(y), 0.6
        words.text = f'{i + 1}. {reason}'
        out.markers += [ball, words]
    return out


def json_msg(payload: Mapping[str, Any]) -> String:
    """Wrap ``payload`` as JSON in a ``std_msgs/String`` (DESIGN.md section 4)."""
    return String(data=protocol.encode(payload))


def parse_json_msg(msg: String, schema: Optional[str] = None) -> dict:
    """
    Decode a JSON ``std_msgs/String`` (see :func:`remove_nav.core.protocol.decode`).

    :raises ValueError: with a reason a person can act on.
    """
    return protocol.decode(msg.data, schema)


def help_request_from_msg(msg: String) -> dict:
    """
    Decode a ``remove/help_request`` from its ``std_msgs/String``, its fields' types checked.

    :raises ValueError: with a reason a person can act on.
    """
    return protocol.checked_help_request(protocol.decode(msg.data, protocol.HELP_REQUEST_SCHEMA))
