"""Safety checks that do not depend on the network: velocity limits and an obstacle in the path."""

import math

import numpy as np

from remove_nav.core.costmap import CostmapConfig


def velocity_limit(v, omega, max_v, max_omega):
    """Clamp a command to the limits; non-finite values become zero."""
    if not (math.isfinite(v) and math.isfinite(omega)):
        return 0.0, 0.0
    return max(-max_v, min(max_v, v)), max(-max_omega, min(max_omega, omega))


def obstacle_in_path(obstacle, costmap: CostmapConfig, v: float, distance: float,
                     half_length: float, half_width: float) -> bool:
    """
    Check whether an obstacle cell lies within ``distance`` of the chassis in the travel direction.

    :param obstacle: ``(L, L)`` obstacle layer (robot-centric, ``[row, col]`` = ``[+y, +x]``).
    :param v: the commanded linear velocity [m/s]; its sign gives the direction.
    """
    if distance <= 0 or v == 0 or obstacle is None:
        return False
    builder_xs = (np.arange(costmap.size_cells) + 0.5 - 0.5 * costmap.size_cells) \
        * costmap.resolution
    ahead = builder_xs * math.copysign(1.0, v)
    cols = (ahead > half_length - costmap.resolution) & (ahead <= half_length + distance)
    rows = np.abs(builder_xs) <= half_width
    return bool(obstacle[np.ix_(rows, cols)].any())


class ProgressWatch:
    """
    The no-progress check of the policy.

    Stalled when the goal has not come ``distance`` closer within ``timeout_s`` of the policy
    driving.

    Out of distribution the members can pick near-random actions and wander without a new rise
    of uncertainty to detect; this asks for help then. :meth:`restart` whenever someone else
    takes over (waiting for help, executing the operator's steps, a new goal).

    :param timeout_s: how long without progress [s]; 0 disables the check.
    :param distance: the progress that counts [m].
    """

    def __init__(self, timeout_s: float, distance: float):
        self.timeout_s, self.distance = float(timeout_s), float(distance)
        self._best = None            # (best goal distance, when it was reached)

    def restart(self):
        self._best = None

    def stalled(self, goal_distance: float, t: float) -> bool:
        """Take the distance to the goal at time ``t`` [m, s]; True when progress stalled."""
        if self.timeout_s <= 0:
            return False
        if self._best is None or goal_distance < self._best[0] - self.distance:
            self._best = (goal_distance, t)
            return False
        return t - self._best[1] >= self.timeout_s
