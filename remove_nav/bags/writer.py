"""
Writing rosbag2 files without ROS, with ``rosbags``: what a recording of a robot holds.

The simulated drives that stand in for a person's recordings are written here (scan, odometry,
commands, ``tf_static``), as ``ros2 bag record`` would have stored them: Jazzy's message
definitions, CDR, the bag's own stamps on the clock the caller gives.
"""

import math
from typing import Dict, Sequence, Tuple

import numpy as np
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types

_FOREVER = QosTime(2147483647, 4294967295)
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              _FOREVER, _FOREVER, QosLiveliness.AUTOMATIC, _FOREVER, False)
"""The offered QoS of a latched topic (``tf_static``), as ``ros2 bag record`` stores it."""


def stamp(seconds: float):
    """Return a ``builtin_interfaces/Time`` of ``seconds``."""
    sec = int(math.floor(seconds))
    return T['builtin_interfaces/msg/Time'](sec=sec, nanosec=int((seconds - sec) * 1e9))


def header(seconds: float, frame: str):
    """Return a ``std_msgs/Header``."""
    return T['std_msgs/msg/Header'](stamp=stamp(seconds), frame_id=frame)


def quaternion(yaw: float):
    """Return the ``geometry_msgs/Quaternion`` of a rotation by ``yaw`` about z."""
    return T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                             w=math.cos(yaw / 2))


def scan_msg(scan, seconds: float, frame: str = 'base_link'):
    """Return a ``sensor_msgs/LaserScan`` of a simulated :class:`~remove_sim.world.Scan`."""
    return T['sensor_msgs/msg/LaserScan'](
        header=header(seconds, frame), angle_min=scan.angle_min, angle_max=scan.angle_max,
        angle_increment=scan.angle_increment, time_increment=0.0, scan_time=0.1,
        range_min=scan.range_min, range_max=scan.range_max,
        ranges=np.asarray(scan.ranges, dtype=np.float32), intensities=np.array([], np.float32))


def odom_msg(pose, velocity, seconds: float, child_frame: str = 'base_link'):
    """Return a ``nav_msgs/Odometry`` of ``pose`` (x, y, yaw) and ``velocity`` (v, omega)."""
    x, y, yaw = pose
    v3 = T['geometry_msgs/msg/Vector3']
    point = T['geometry_msgs/msg/Point'](x=x, y=y, z=0.0)
    pose_msg = T['geometry_msgs/msg/Pose'](position=point, orientation=quaternion(yaw))
    twist = T['geometry_msgs/msg/Twist'](linear=v3(x=velocity[0], y=0.0, z=0.0),
                                         angular=v3(x=0.0, y=0.0, z=velocity[1]))
    return T['nav_msgs/msg/Odometry'](
        header=header(seconds, 'odom'), child_frame_id=child_frame,
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose_msg, covariance=np.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))


def twist(v: float, omega: float):
    """Return a ``geometry_msgs/Twist`` of ``v`` [m/s] and ``omega`` [rad/s]."""
    v3 = T['geometry_msgs/msg/Vector3']
    return T['geometry_msgs/msg/Twist'](linear=v3(x=v, y=0.0, z=0.0),
                                        angular=v3(x=0.0, y=0.0, z=omega))


def twist_stamped(v: float, omega: float, seconds: float, frame: str = 'base_link'):
    """Return a ``geometry_msgs/TwistStamped``, as Jazzy's controllers take it."""
    return T['geometry_msgs/msg/TwistStamped'](header=header(seconds, frame),
                                               twist=twist(v, omega))


def tf_static_msg(transforms: Sequence[Tuple[str, str, Tuple[float, float, float]]],
                  seconds: float = 0.0):
    """Return a ``tf2_msgs/TFMessage`` of ``(parent, child, (x, y, yaw))`` mounts."""
    v3 = T['geometry_msgs/msg/Vector3']
    stamped = []
    for parent, child, (x, y, yaw) in transforms:
        transform = T['geometry_msgs/msg/Transform'](translation=v3(x=x, y=y, z=0.0),
                                                     rotation=quaternion(yaw))
        stamped.append(T['geometry_msgs/msg/TransformStamped'](
            header=header(seconds, parent), child_frame_id=child, transform=transform))
    return T['tf2_msgs/msg/TFMessage'](transforms=stamped)


class BagWriter:
    """
    A rosbag2 being written: topics are added on first use, each message at its own time.

    :param path: the bag folder to create (it must not exist).
    :param storage: ``sqlite3`` or ``mcap``.
    """

    def __init__(self, path, storage: str = 'mcap'):
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = Writer(path, version=8, storage_plugin=plugin)
        self._connections: Dict[str, object] = {}
        self.counts: Dict[str, int] = {}

    def __enter__(self):
        self._writer.open()
        return self

    def __exit__(self, *exc):
        self._writer.close()

    def write(self, topic: str, msg, receive_ns: int, latched: bool = False):
        """Write ``msg`` on ``topic`` received at ``receive_ns`` [ns on the bag's clock]."""
        connection = self._connections.get(topic)
        if connection is None:
            extra = {'offered_qos_profiles': [LATCHED]} if latched else {}
            connection = self._writer.add_connection(topic, msg.__msgtype__,
                                                     typestore=TYPESTORE, **extra)
            self._connections[topic] = connection
        self._writer.write(connection, int(receive_ns),
                           TYPESTORE.serialize_cdr(msg, connection.msgtype))
        self.counts[topic] = self.counts.get(topic, 0) + 1
