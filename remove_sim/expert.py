"""
The scripted expert: a smooth goal-seeking controller for obstacle-free driving.

It turns toward the goal while slowing for large heading errors and near the goal, the way a
careful driver would. Gains are perturbed per episode (seeded) so demonstrations cover turning
both ways, tight and wide, and approaches from many headings.
"""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class GoalSeeker:
    """
    ``(v, omega)`` from pose and goal.

    :param heading_gain: omega per radian of heading error [1/s].
    :param max_v: cruise speed [m/s]; :param max_omega: turn-rate limit [rad/s].
    :param slow_radius: start slowing this far from the goal [m].
    """

    heading_gain: float = 1.5
    max_v: float = 0.8
    max_omega: float = 1.0
    slow_radius: float = 1.5
    turn_in_place_error: float = math.radians(60.0)

    @classmethod
    def varied(cls, rng: np.random.Generator) -> 'GoalSeeker':
        """Make an expert with gains drawn around the defaults, for varied demonstrations."""
        return cls(heading_gain=float(rng.uniform(1.0, 2.5)), max_v=float(rng.uniform(0.6, 0.9)),
                   slow_radius=float(rng.uniform(1.0, 2.0)),
                   turn_in_place_error=math.radians(float(rng.uniform(45.0, 80.0))))

    def command(self, pose, goal):
        """
        Steer from ``pose`` towards ``goal``: turn in place when far off the heading, else drive.

        :param pose: ``(x, y, yaw)`` [m, m, rad]; :param goal: ``(x, y)`` [m].
        :return: ``(v, omega)`` [m/s, rad/s].
        """
        x, y, yaw = pose
        dx, dy = goal[0] - x, goal[1] - y
        distance = math.hypot(dx, dy)
        bearing = math.atan2(dy, dx) - yaw
        error = math.atan2(math.sin(bearing), math.cos(bearing))
        omega = float(np.clip(self.heading_gain * error, -self.max_omega, self.max_omega))
        if abs(error) > self.turn_in_place_error:
            return 0.0, omega
        v = self.max_v * math.cos(error) * min(1.0, distance / self.slow_radius)
        return max(0.0, v), omega
