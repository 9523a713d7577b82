"""
Where a bag's laser is mounted: its static transforms, as ``ros2 bag record`` keeps them.

A robot's ``tf_static`` holds the chain from the base to each sensor (base_footprint ->
base_link -> base_laser_link, or longer). The cost map builder takes the laser's pose in the
base frame as ``(x, y, yaw)``; a bag that says its laser is mounted backwards (yaw = pi, as the
Neato bags in ``../shared/bags`` do) must be read that way, or the world behind the robot is
taken for the world ahead of it.
"""

import dataclasses
import math
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from remove_nav.bags.reading import BagError, read_messages, topic_counts

BASE_FRAMES = ('base_link', 'base_footprint')
"""The frames a mount is given in, in order of preference (REP-105's base frames)."""


@dataclasses.dataclass(frozen=True)
class Mount:
    """
    The laser's pose in the robot's base frame, projected to the ground plane.

    :param x: forward offset [m]; :param y: left offset [m]; :param yaw: heading [rad].
    :param frame: the scan's frame; :param base: the base frame it is given in.
    :param upside_down: the laser's z axis points down: its bearings run clockwise seen from
        above, which the cost map builder cannot take.
    """

    x: float
    y: float
    yaw: float
    frame: str
    base: str
    upside_down: bool = False

    @property
    def pose(self) -> Tuple[float, float, float]:
        """Return ``(x, y, yaw)``, as the cost map builder's ``laser_pose`` takes it."""
        return (self.x, self.y, self.yaw)

    def describe(self) -> str:
        """Say where the laser is, for a report's notes."""
        return (f'the laser ({self.frame}) at x {self.x:+.3f} m, y {self.y:+.3f} m, yaw '
                f"{math.degrees(self.yaw):+.1f} deg in {self.base} (from the bag's tf_static)")


def _matrix(translation, rotation) -> np.ndarray:
    """Return the 4 x 4 transform of a translation and a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in rotation)
    norm = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    matrix = np.eye(4)
    matrix[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    matrix[:3, 3] = [float(v) for v in translation]
    return matrix


def static_transforms(path) -> Dict[str, Tuple[str, np.ndarray]]:
    """
    Return ``{child frame: (parent frame, 4 x 4 transform)}`` of every ``tf_static`` in a bag.

    Frames are named without a leading ``/``; a namespaced ``<ns>/tf_static`` counts too. The
    last transform of a child wins, as in a tf buffer.
    """
    topics = [t for t in topic_counts(path) if t.lstrip('/').split('/')[-1] == 'tf_static']
    transforms = {}
    for _, _, msg in read_messages(path, topics):
        for stamped in msg.transforms:
            t, q = stamped.transform.translation, stamped.transform.rotation
            matrix = _matrix((t.x, t.y, t.z), (q.x, q.y, q.z, q.w))
            transforms[stamped.child_frame_id.lstrip('/')] = (
                stamped.header.frame_id.lstrip('/'), matrix)
    return transforms


def chain(transforms: Dict[str, Tuple[str, np.ndarray]], child: str, parent: str
          ) -> Optional[np.ndarray]:
    """Return the 4 x 4 pose of ``child`` in ``parent`` through the tree, or None."""
    pose, frame, seen = np.eye(4), child, set()
    while frame != parent:
        if frame in seen or frame not in transforms:
            return None
        seen.add(frame)
        frame, step = transforms[frame]
        pose = step @ pose
    return pose


def scan_frame(path, scan_topic: str) -> Optional[str]:
    """Return the ``header.frame_id`` of the bag's first scan, or None."""
    for _, _, msg in read_messages(path, [scan_topic]):
        return msg.header.frame_id.lstrip('/') or None
    return None


def laser_mount(path, scan_topic: str = 'scan', base_frames: Sequence[str] = BASE_FRAMES
                ) -> Optional[Mount]:
    """
    Return where the bag's laser is in its base frame, from its ``tf_static``; None if unknown.

    The scan's frame is the first scan's ``header.frame_id``; the base is the first of
    ``base_frames`` the static tree links it to (any chain of transforms).
    """
    frame = scan_frame(path, scan_topic)
    if frame is None:
        return None
    transforms = static_transforms(path)
    for base in base_frames:
        if frame == base:
            return Mount(0.0, 0.0, 0.0, frame, base)
        pose = chain(transforms, frame, base)
        if pose is not None:
            rotation = pose[:3, :3]
            return Mount(float(pose[0, 3]), float(pose[1, 3]),
                         math.atan2(rotation[1, 0], rotation[0, 0]), frame, base,
                         upside_down=bool(rotation[2, 2] < 0.0))
    return None


def bag_laser_pose(path, scan_topic: str = 'scan') -> Tuple[Tuple[float, float, float], str]:
    """
    Return the laser's ``(x, y, yaw)`` in base_link as the bag says, and a note saying so.

    Without a ``tf_static`` chain from the scan's frame the laser is taken at base_link, and
    the note says how to give its mount.

    :raises BagError: for a laser mounted upside down (mirrored bearings).
    """
    mount = laser_mount(path, scan_topic)
    if mount is None:
        return (0.0, 0.0, 0.0), (
            "laser taken at base_link: the bag has no tf_static from the scan's frame to "
            "base_link or base_footprint (set costmap_builder's laser_x, laser_y, laser_yaw "
            'in --params-file if it is elsewhere)')
    if mount.upside_down:
        raise BagError(f'{path}: the {mount.describe()} is upside down (its z axis points '
                       'down): its bearings run clockwise, which the cost map builder cannot '
                       'read; mirror the scans first')
    return mount.pose, mount.describe()
