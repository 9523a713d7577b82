"""
What the person helped with, remembered in the odometry frame.

The memory lets the robot move on with the obstacle still in view.

The policy learned obstacle-free driving: an obstacle in its local map is what raises its
uncertainty, and it stays in the map for metres after the person's steps. So, while the robot
waits for help and carries the steps out, every obstacle cell in view is remembered (in
``odom``, where it stays put); once help has come, an obstacle group of the local map (8-
connected cells) that touches a remembered cell is the helped obstacle. It is left out of the
policy's input: it is known now, not a rise to ask about again. A new obstacle is not, so the
robot still asks about it. The emergency stop still sees the helped obstacle, unless the
person had the robot drive into it (the steps' path crossed it: a cloth to go through), so a
cloth the person said to drive through does not keep stopping the robot, and a crate the
person said to go round still does.
"""

import math
from typing import Optional, Tuple

import numpy as np

from remove_nav.core.costmap import CostmapConfig, obstacle_groups


class HelpedObstacles:
    """
    The memory of helped obstacles (see the module docstring).

    :param costmap: the robot-centric grid the obstacle layers are on.
    :param centre_radius: the robot centre counts as driven through every cell within this
        distance of the path of the steps [m] (well inside the inflation, so passing beside
        an obstacle is not driving into it).
    :param way_half_width: an obstacle group is in the way when one of its cells lies
        within this distance of the straight way to the goal, ahead of base_link [m] (of the
        inflated cells: a real obstacle within 0.95 m of the way, 0.6 m beside the chassis).
    :param max_keys: memory bound; the oldest help is forgotten beyond it.
    """

    def __init__(self, costmap: CostmapConfig, centre_radius: float = 0.1,
                 way_half_width: float = 0.6, max_keys: int = 200_000):
        self.config = costmap
        self.way_half_width = float(way_half_width)
        self.quantum = costmap.resolution
        self.max_keys = int(max_keys)
        self._centres = (np.arange(costmap.size_cells) + 0.5 - 0.5 * costmap.size_cells) \
            * costmap.resolution
        self._reach = max(0, int(math.ceil(centre_radius / self.quantum)))
        self.forget()

    def forget(self):
        """Forget everything for a new goal: nothing has been helped with yet."""
        self._seen = np.zeros(0, dtype=np.int64)       # helped obstacle cells
        self._driven = np.zeros(0, dtype=np.int64)     # where the steps took the robot
        self._pending = np.zeros(0, dtype=np.int64)    # in view while waiting for an answer

    @property
    def empty(self) -> bool:
        return not self._seen.size

    # --- building the memory -------------------------------------------------------------
    def _keys(self, xs, ys):
        """Odom-frame points -> one int64 key per ``quantum`` square."""
        kx = np.floor(np.asarray(xs) / self.quantum).astype(np.int64)
        ky = np.floor(np.asarray(ys) / self.quantum).astype(np.int64)
        return (kx << 32) + (ky & 0xFFFFFFFF)

    def _obstacle_keys(self, pose, obstacles, dilate: bool = True):
        rows, cols = np.nonzero(np.asarray(obstacles) > 0.5)
        if not rows.size:
            return np.zeros(0, dtype=np.int64), rows, cols
        x, y = self._centres[cols], self._centres[rows]
        px, py, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        ox, oy = px + c * x - s * y, py + s * x + c * y
        keys = self._keys(ox, oy)
        if dilate:
            # Neighbouring squares too: the same cell seen from another pose may fall into
            # the next square.
            q = self.quantum
            keys = np.unique(np.concatenate([self._keys(ox + dx * q, oy + dy * q)
                                             for dx in (-1, 0, 1) for dy in (-1, 0, 1)]))
        return keys, rows, cols

    def _bounded(self, keys):
        return keys[-self.max_keys:] if keys.size > self.max_keys else keys

    def waiting(self, pose, obstacles):
        """Note what is in view while the robot waits for help: it is what it asked about."""
        if pose is None or obstacles is None:
            return
        keys, _, _ = self._obstacle_keys(pose, obstacles)
        self._pending = np.union1d(self._pending, keys)

    def helped(self):
        """Help came (steps, or "carry on"): what the robot asked about is known now."""
        self._seen = self._bounded(np.union1d(self._seen, self._pending))
        self._pending = np.zeros(0, dtype=np.int64)

    def unanswered(self):
        """Nobody answered: nothing is known that was not before."""
        self._pending = np.zeros(0, dtype=np.int64)

    def executing(self, pose, obstacles):
        """Record a tick of the person's steps: what is in view, and where the robot is driven."""
        if pose is None:
            return
        if obstacles is not None:
            keys, _, _ = self._obstacle_keys(pose, obstacles)
            self._seen = self._bounded(np.union1d(self._seen, keys))
        r = self._reach
        q = self.quantum
        around = [self._keys(pose[0] + dx * q, pose[1] + dy * q)
                  for dx in range(-r, r + 1) for dy in range(-r, r + 1)
                  if (dx * dx + dy * dy) * q * q <= (r * q) ** 2 + 1e-12]
        self._driven = self._bounded(np.union1d(self._driven, np.array(around).ravel()))

    # --- using it --------------------------------------------------------------------------
    def views(self, pose, obstacles, goal=None
              ) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
        """
        Return the obstacle layer ``(for the policy, for the emergency stop)``.

        For the policy, without the helped obstacles and those out of the way to ``goal``; for
        the emergency stop, without the ones the person had the robot drive into.
        """
        if obstacles is None or pose is None:
            return obstacles, obstacles
        layer = np.asarray(obstacles)
        rows, cols = np.nonzero(layer > 0.5)
        if not rows.size:
            return obstacles, obstacles
        labels, count = obstacle_groups(layer)
        cell_labels = labels[rows, cols]
        hidden = np.zeros(count + 1, dtype=bool)
        if goal is not None:
            hidden[1:] = True
            hidden[np.unique(cell_labels[self._in_the_way(pose, goal, rows, cols)])] = False
        driven = np.zeros(count + 1, dtype=bool)
        if not self.empty:
            keys, _, _ = self._obstacle_keys(pose, layer, dilate=False)
            helped = np.zeros(count + 1, dtype=bool)
            helped[np.unique(cell_labels[np.isin(keys, self._seen)])] = True
            driven[np.unique(cell_labels[np.isin(keys, self._driven)])] = True
            driven &= helped
            hidden |= helped
        hidden[0] = driven[0] = False
        for_policy = np.where(hidden[labels], 0.0, layer).astype(layer.dtype)
        for_stop = np.where(driven[labels], 0.0, layer).astype(layer.dtype) if driven.any() \
            else layer
        return for_policy, for_stop

    def _in_the_way(self, pose, goal, rows, cols) -> np.ndarray:
        """Which of the cells lie on the straight way ahead to the goal (robot frame)."""
        px, py, yaw = pose
        dx, dy = goal[0] - px, goal[1] - py
        c, s = math.cos(yaw), math.sin(yaw)
        gx, gy = c * dx + s * dy, -s * dx + c * dy
        length = math.hypot(gx, gy)
        if length < 1e-6:
            return np.zeros(rows.shape, dtype=bool)
        ux, uy = gx / length, gy / length
        x, y = self._centres[cols], self._centres[rows]
        along = x * ux + y * uy
        lateral = np.abs(-x * uy + y * ux)
        # Ahead of base_link: what is beside the chassis is passing, not in the way.
        return (along >= 0.3) & (along <= length + 0.5) & (lateral <= self.way_half_width)
