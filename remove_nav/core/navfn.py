"""
The DWA baseline's map and global plan.

An obstacle grid built from LiDAR returns and a navigation function over it (NavFn in ROS, the
NF1 of Brock and Khatib's global dynamic window).

The grid lives in the odom frame and covers the start, the goal and a margin. Every return
marks its cell occupied and clears the cells its ray passed through (a costmap's obstacle layer
with ray-trace clearing); unknown space counts as free, as in Nav2 with ``allow_unknown``.
The navigation function is the cost of the cheapest 8-connected path from each free cell to the
goal, with cells near obstacles made dearer (Nav2's inflation layer); cells where the robot's
inscribed circle would touch an obstacle are not traversable.
"""

import math
from typing import Tuple

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

# The 8 neighbours and the length of the step to each [cells].
_NEIGHBOURS = ((0, 1), (1, 0), (1, 1), (1, -1))


class ObstacleGrid:
    """
    Occupied / not-occupied cells in the odom frame, fed with scans.

    :param origin: odom ``(x, y)`` of the lower-left corner of cell ``[0, 0]`` [m].
    :param shape: ``(rows, cols)``; rows run along +y, columns along +x.
    :param resolution: cell side [m].
    """

    def __init__(self, origin: Tuple[float, float], shape: Tuple[int, int], resolution: float):
        if resolution <= 0:
            raise ValueError(f'resolution must be > 0, got {resolution}')
        if min(shape) < 2:
            raise ValueError(f'the grid needs at least 2 x 2 cells, got {shape}')
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        self.occupied = np.zeros(shape, dtype=bool)
        self._clearance = None

    @classmethod
    def covering(cls, points, margin: float, resolution: float) -> 'ObstacleGrid':
        """
        Build a grid over the bounding box of ``points`` (odom ``(x, y)``) plus ``margin`` [m].

        It is aligned so the last point lies at a cell's centre (the goal: paths then end
        exactly there, and the plan is symmetric about the line to it).
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        lo = pts.min(axis=0) - margin
        hi = pts.max(axis=0) + margin
        lo -= resolution - np.mod(pts[-1] - lo - 0.5 * resolution, resolution)
        cols, rows = np.ceil((hi - lo) / resolution).astype(int) + 1
        return cls((lo[0], lo[1]), (int(rows), int(cols)), resolution)

    @property
    def shape(self) -> Tuple[int, int]:
        return self.occupied.shape

    def cells(self, xy) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, inside)`` of odom points ``(..., 2)``; outside ones are clipped."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        rows, cols = self.shape
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        return np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1), inside

    def centre(self, row, col) -> Tuple[float, float]:
        """Odom ``(x, y)`` of a cell's centre [m]."""
        return (self.origin[0] + (col + 0.5) * self.resolution,
                self.origin[1] + (row + 0.5) * self.resolution)

    def mark(self, pose, points, ranges_max: float = math.inf, raytrace_range: float = 10.0):
        """
        Add one scan.

        :param pose: ``(x, y, yaw)`` of the laser (base_link) in odom when it was taken.
        :param points: ``(N, 2)`` returns in base_link [m]; every one is an obstacle.
        :param ranges_max: returns beyond this are not marked [m].
        :param raytrace_range: cells are cleared along rays up to this far [m].
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        r = np.hypot(pts[:, 0], pts[:, 1])
        pts = pts[r <= ranges_max]
        r = r[r <= ranges_max]
        world = np.stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]],
                         axis=1)
        # Clear what each ray passed through, up to the cell before its return.
        reach = np.minimum(r - 1.5 * self.resolution, raytrace_range)
        steps = np.arange(0.0, max(float(reach.max(initial=0.0)), 0.0), 0.5 * self.resolution)
        if len(steps) and len(pts):
            unit = (world - (x, y)) / np.maximum(r, 1e-9)[:, None]
            along = (x, y) + steps[None, :, None] * unit[:, None, :]
            row, col, inside = self.cells(along)
            keep = inside & (steps[None, :] <= reach[:, None])
            self.occupied[row[keep], col[keep]] = False
        row, col, inside = self.cells(world)
        self.occupied[row[inside], col[inside]] = True
        self._clearance = None

    def clearance(self) -> np.ndarray:
        """Distance from each cell's centre to the nearest occupied cell's centre [m]."""
        if self._clearance is None:
            if self.occupied.any():
                self._clearance = ndimage.distance_transform_edt(~self.occupied) \
                    * self.resolution
            else:
                self._clearance = np.full(self.shape, np.inf)
        return self._clearance

    def lookup(self, values: np.ndarray, xy, outside=np.inf) -> np.ndarray:
        """Bilinear interpolation of a per-cell array at odom points ``(..., 2)``."""
        xy = np.asarray(xy, dtype=np.float64)
        fx = (xy[..., 0] - self.origin[0]) / self.resolution - 0.5
        fy = (xy[..., 1] - self.origin[1]) / self.resolution - 0.5
        rows, cols = self.shape
        inside = (fx >= 0) & (fx <= cols - 1) & (fy >= 0) & (fy <= rows - 1)
        fx = np.clip(fx, 0, cols - 1 - 1e-9)
        fy = np.clip(fy, 0, rows - 1 - 1e-9)
        c0, r0 = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
        ax, ay = fx - c0, fy - r0
        v00, v01 = values[r0, c0], values[r0, c0 + 1]
        v10, v11 = values[r0 + 1, c0], values[r0 + 1, c0 + 1]
        # An unreachable corner makes the point unreachable (inf * 0 would be nan).
        corners = np.stack([v00, v01, v10, v11])
        blocked = ~np.isfinite(corners).all(axis=0)
        finite = np.where(np.isfinite(corners), corners, 0.0)
        out = ((1 - ay) * ((1 - ax) * finite[0] + ax * finite[1])
               + ay * ((1 - ax) * finite[2] + ax * finite[3]))
        return np.where(inside & ~blocked, out, np.where(inside, np.inf, outside))


def inflation_cost(clearance: np.ndarray, inscribed_radius: float, inflation_radius: float,
                   cost_scaling_factor: float) -> np.ndarray:
    """
    Compute Nav2's inflation layer on a 0..1 scale.

    1 where the inscribed circle touches an obstacle, ``exp(-k (d - inscribed))`` out to
    ``inflation_radius``, 0 beyond.
    """
    cost = np.exp(-cost_scaling_factor * (clearance - inscribed_radius))
    cost = np.where(clearance <= inscribed_radius, 1.0, cost)
    return np.where(clearance > inflation_radius, 0.0, cost)


def navigation_function(grid: ObstacleGrid, goal, inscribed_radius: float,
                        inflation_radius: float, cost_scaling_factor: float,
                        inflation_weight: float) -> np.ndarray:
    """
    Cost-to-goal of every cell [m, weighted], ``inf`` where the goal cannot be reached.

    A step between neighbours costs its length times ``1 + inflation_weight * cost`` (the mean
    inflation cost of the two cells), so paths keep off obstacles where there is room.
    """
    clearance = grid.clearance()
    cost = inflation_cost(clearance, inscribed_radius, inflation_radius, cost_scaling_factor)
    free = clearance > inscribed_radius
    rows, cols = grid.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    goal_row, goal_col, inside = grid.cells(np.asarray(goal, dtype=np.float64))
    if not inside:
        raise ValueError(f'the goal {tuple(goal)} lies outside the grid')
    free[goal_row, goal_col] = True
    heads, tails, weights = [], [], []
    for dr, dc in _NEIGHBOURS:
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        both = free[a] & free[b]
        length = math.hypot(dr, dc) * grid.resolution
        w = length * (1.0 + inflation_weight * 0.5 * (cost[a] + cost[b]))
        heads.append(index[a][both])
        tails.append(index[b][both])
        weights.append(w[both])
    heads, tails, weights = (np.concatenate(x) for x in (heads, tails, weights))
    graph = sparse.csr_matrix((weights, (heads, tails)), shape=(rows * cols, rows * cols))
    dist = csgraph.dijkstra(graph, directed=False, indices=int(index[goal_row, goal_col]))
    return dist.reshape(rows, cols)
