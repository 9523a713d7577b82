"""
What the ROS messages do to values on their way between nodes, for runners without DDS.

The in-process runner feeds the loop what the policy node would have received: a LaserScan
carries float32 fields, odometry carries the heading as a quaternion, the cost map is an
``OccupancyGrid`` of 0..100, stamps are whole nanoseconds. Applying the same roundings keeps
the in-process figures those of the graph (DESIGN.md section 2: one loop).
"""

import math

import numpy as np

from remove_nav.core.costmap import (costmap_to_occupancy_values, CostmapConfig,
                                     obstacle_layer_from_occupancy)


def yaw_to_quaternion(yaw: float):
    """Planar heading [rad] -> ``(x, y, z, w)``."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Heading [rad] of a rotation about z given as a quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def seconds_to_stamp(seconds: float):
    """Seconds -> ``(sec, nanosec)`` as in ``builtin_interfaces/Time`` (negative -> 0)."""
    seconds = max(0.0, float(seconds))
    sec = int(math.floor(seconds))
    nanosec = int(round((seconds - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return sec, nanosec


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    return sec + nanosec * 1e-9


def time_as_sent(seconds: float) -> float:
    """Return a time [s] as a receiver reads it back from a stamp."""
    return stamp_to_seconds(*seconds_to_stamp(seconds))


def pose_as_sent(pose):
    """``(x, y, yaw)`` as the receiver of an ``Odometry`` reads it back."""
    x, y, yaw = (float(v) for v in pose)
    return x, y, quaternion_to_yaw(*yaw_to_quaternion(yaw))


def scan_as_sent(ranges, angle_min, angle_increment, range_min, range_max) -> dict:
    """Return a scan's fields as a ``LaserScan`` carries them (float32), as keyword arguments."""
    def f32(value):
        return float(np.float32(value))
    return {'ranges': np.asarray(ranges, dtype=np.float32), 'angle_min': f32(angle_min),
            'angle_increment': f32(angle_increment), 'range_min': f32(range_min),
            'range_max': f32(range_max)}


def obstacle_layer_as_sent(grid: np.ndarray, config: CostmapConfig) -> np.ndarray:
    """Return the obstacle layer the policy node reads back from the published cost map."""
    return obstacle_layer_from_occupancy(costmap_to_occupancy_values(grid, config), config)
