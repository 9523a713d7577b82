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


class PathFollower:
    """
    Follow a planned path toward a point ``lookahead`` ahead on it, as a person steers.

    The expert of the site recordings: the path comes from a planner that knows the map
    (:meth:`remove_sim.sites.Layout.plan`), so the robot keeps off the walls; between its
    points it steers like :class:`GoalSeeker` and slows only for the path's end.

    :param path: ``(N, 2)`` points [m], start to goal.
    :param seeker: the steering; its ``slow_radius`` applies to the end of the path.
    :param lookahead: how far ahead on the path it aims [m].
    """

    def __init__(self, path, seeker: GoalSeeker = GoalSeeker(), lookahead: float = 0.8):
        self.path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        self.seeker, self.lookahead = seeker, lookahead
        self._index = 0
        steps = np.hypot(*np.diff(self.path, axis=0).T) if len(self.path) > 1 else np.zeros(0)
        self._to_end = np.concatenate([np.cumsum(steps[::-1])[::-1], [0.0]])

    def remaining(self, pose) -> float:
        """Return the distance left along the path from the point nearest ``pose`` [m]."""
        self._advance(pose)
        return float(self._to_end[self._index]) + float(
            np.hypot(*(self.path[self._index] - np.asarray(pose[:2]))))

    def _advance(self, pose):
        ahead = self.path[self._index:self._index + 40]
        self._index += int(np.argmin(np.hypot(*(ahead - np.asarray(pose[:2])).T)))

    def command(self, pose, goal=None):
        """
        Return ``(v, omega)`` [m/s, rad/s] toward the point ``lookahead`` ahead.

        :param goal: not used: the path's end is the goal (so it drives wherever a
            :class:`GoalSeeker` does, ``command(pose, goal)``).
        """
        self._advance(pose)
        xy = np.asarray(pose[:2])
        far = np.nonzero(np.hypot(*(self.path[self._index:] - xy).T) >= self.lookahead)[0]
        carrot = self.path[self._index + far[0]] if len(far) else self.path[-1]
        v, omega = self.seeker.command(pose, carrot)
        if len(far):
            # Aiming mid-path: slow for the turn only, not for the carrot's distance.
            x, y, yaw = pose
            error = math.atan2(carrot[1] - y, carrot[0] - x) - yaw
            error = math.atan2(math.sin(error), math.cos(error))
            end = min(1.0, self.remaining(pose) / self.seeker.slow_radius)
            v = 0.0 if v == 0.0 else max(0.0, self.seeker.max_v * math.cos(error) * end)
        return v, omega
