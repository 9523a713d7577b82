"""
The Dynamic Window Approach (Fox, Burgard, Thrun 1997): the classical baseline of the table.

Velocities ``(v, omega)`` are sampled within the dynamic window (what the base can reach within
one control period from its current velocity, inside its limits), each is forward-simulated for
``sim_time`` as a circular arc, trajectories whose footprint would touch an obstacle are
dropped, and the rest are scored as Nav2's DWB scores them: progress along a navigation
function to the goal (GoalDist), the same at a point ahead of the nose (GoalAlign), clearance
(BaseObstacle) and speed. The navigation function over an obstacle grid built from the scans
(:mod:`remove_nav.core.navfn`) is what keeps DWA out of the local minima of a purely local
objective; where there is no path at all it falls back to the straight-line distance to the
goal, the objective of the original paper.

Every LiDAR return is an obstacle: a cloth-covered table is a wall to DWA, which is why it
cannot pass one.
"""

import dataclasses
import math
from typing import Optional, Tuple

import numpy as np

from remove_nav.core import husky
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.navfn import navigation_function, ObstacleGrid
from remove_nav.core.settings import setting, Settings


@dataclasses.dataclass(frozen=True)
class DWAConfig(Settings):
    """DWA parameters, named as in Nav2's DWB and costmap (PythonRobotics where DWB has none)."""

    max_vel_x: float = setting(husky.MAX_LINEAR_SPEED, 'Largest forward speed [m/s] (Husky '
                               'A200).', low=0.0, high=5.0)
    min_vel_x: float = setting(0.0, 'Smallest forward speed [m/s]; 0: no reversing.',
                               low=-5.0, high=5.0)
    max_vel_theta: float = setting(husky.MAX_ANGULAR_SPEED, 'Largest |omega| [rad/s].',
                                   low=0.0, high=5.0)
    acc_lim_x: float = setting(husky.MAX_LINEAR_ACCEL, 'Linear acceleration limit [m/s^2] '
                               '(Husky A200, Jazzy).', low=0.01, high=50.0)
    acc_lim_theta: float = setting(husky.MAX_ANGULAR_ACCEL, 'Angular acceleration limit '
                                   '[rad/s^2].', low=0.01, high=100.0)
    control_period: float = setting(1.0 / CONTROL_HZ, 'Time the window spans: one control '
                                    'period [s].', low=0.001, high=1.0)
    sim_time: float = setting(1.5, 'Forward simulation horizon of each sample [s].', low=0.1,
                              high=10.0)
    sim_granularity: float = setting(0.1, 'Time between trajectory points [s].', low=0.01,
                                     high=1.0)
    vx_samples: int = setting(11, 'Linear velocity samples.', low=1, high=200)
    vtheta_samples: int = setting(21, 'Angular velocity samples.', low=1, high=400)
    footprint_length: float = setting(husky.LENGTH, 'Length of the rectangular footprint [m] '
                                      '(Husky A200: 0.99 m).', low=0.05, high=10.0)
    footprint_width: float = setting(husky.WIDTH, 'Width of the rectangular footprint [m] (Husky '
                                     'A200: 0.67 m).', low=0.05, high=10.0)
    footprint_padding: float = setting(0.05, 'Added around the footprint for collision checks '
                                       '[m].', low=0.0, high=1.0)
    footprint_circles: int = setting(3, 'Circles along the length that cover the footprint '
                                     'in collision checks.', low=1, high=20)
    resolution: float = setting(0.1, 'Cell side of the obstacle grid [m].', low=0.02,
                                high=1.0)
    map_margin: float = setting(8.0, 'The grid covers start and goal plus this much [m].',
                                low=1.0, high=100.0)
    raytrace_range: float = setting(4.0, 'Cells are cleared along rays up to this far [m].',
                                    low=0.0, high=100.0)
    obstacle_range: float = setting(30.0, 'Returns farther than this are not marked [m].',
                                    low=0.5, high=100.0)
    inflation_radius: float = setting(0.9, 'Paths are made dearer within this distance of an '
                                      'obstacle [m] (Nav2 inflation layer).', low=0.0,
                                      high=10.0)
    cost_scaling_factor: float = setting(3.0, 'Exponential decay of the inflation cost [1/m] '
                                         '(Nav2 inflation layer).', low=0.0, high=100.0)
    inflation_weight: float = setting(3.0, 'How much the inflation cost lengthens a path '
                                      'step (NavFn).', low=0.0, high=1000.0)
    replan_period: float = setting(0.5, 'The navigation function is recomputed at most this '
                                   'often [s].', low=0.0, high=60.0)
    forward_point_distance: float = setting(0.325, 'Distance ahead of the base at which '
                                            'GoalAlign scores the plan [m] (DWB).', low=0.0,
                                            high=5.0)
    goal_dist_scale: float = setting(1.0, 'Weight of progress along the navigation function '
                                     '(GoalDist).', low=0.0, high=100.0)
    goal_align_scale: float = setting(1.0, 'Weight of progress of the point ahead of the nose '
                                      '(GoalAlign).', low=0.0, high=100.0)
    obstacle_scale: float = setting(0.2, 'Weight of clearance to the nearest obstacle '
                                    '(BaseObstacle).', low=0.0, high=100.0)
    speed_scale: float = setting(0.2, 'Weight of forward speed.', low=0.0, high=100.0)
    clearance_clip: float = setting(0.5, 'Clearance beyond this scores the same [m] (so a slow '
                                    'arc does not win by ending far from what is ahead).',
                                    low=0.01, high=50.0)


@dataclasses.dataclass(frozen=True)
class DWAResult:
    """The chosen command, or (0, 0) with ``blocked`` when no sample is admissible."""

    v: float
    omega: float
    blocked: bool
    admissible: int
    score: float
    has_path: bool = True
    reason: str = ''


def footprint_circles(config: DWAConfig) -> Tuple[np.ndarray, float]:
    """Centres along x [m] and the radius of circles that cover the padded rectangle."""
    half_l = 0.5 * config.footprint_length + config.footprint_padding
    half_w = 0.5 * config.footprint_width + config.footprint_padding
    n = config.footprint_circles
    step = half_l / n
    centres = -half_l + step * (2 * np.arange(n) + 1)
    return centres, math.hypot(step, half_w)


class DWAPlanner:
    """
    One DWA decision per control period, with its grid and navigation function.

    ::

        planner = DWAPlanner(DWAConfig())
        planner.reset(start_pose, goal)
        planner.observe(pose, scan_points(...), t)      # at the scan rate
        result = planner.plan(pose, velocity)           # at the control rate
    """

    def __init__(self, config: Optional[DWAConfig] = None):
        self.config = config or DWAConfig()
        c = self.config
        self._times = np.arange(c.sim_granularity, c.sim_time + 1e-9, c.sim_granularity)
        self._circle_x, self._circle_r = footprint_circles(c)
        self.grid: Optional[ObstacleGrid] = None
        self.goal: Optional[Tuple[float, float]] = None
        self.navfn: Optional[np.ndarray] = None
        self._planned_at = -math.inf

    # --- map and plan ----------------------------------------------------------------------
    def reset(self, pose, goal):
        """Set a new goal: a new grid over ``pose``, ``goal`` and the margin, nothing seen yet."""
        c = self.config
        self.goal = (float(goal[0]), float(goal[1]))
        self.grid = ObstacleGrid.covering([pose[:2], self.goal], c.map_margin, c.resolution)
        self.navfn = None
        self._planned_at = -math.inf

    def observe(self, pose, points, t: float):
        """Add a scan's returns (``(N, 2)`` in base_link) taken at ``pose``, time ``t`` [s]."""
        if self.grid is None:
            raise RuntimeError('observe() before reset(): the planner has no goal')
        c = self.config
        if not self.grid.cells(np.asarray(pose[:2], dtype=np.float64))[2]:
            self.reset(pose, self.goal)      # driven off the map: start a new one here
        self.grid.mark(pose, points, c.obstacle_range, c.raytrace_range)
        if self.navfn is None or t - self._planned_at >= c.replan_period:
            self._replan(t)

    def _replan(self, t):
        c = self.config
        inscribed = 0.5 * min(c.footprint_length, c.footprint_width)
        self.navfn = navigation_function(self.grid, self.goal, inscribed, c.inflation_radius,
                                         c.cost_scaling_factor, c.inflation_weight)
        self._planned_at = t

    def has_path(self, pose) -> bool:
        """Whether the navigation function reaches the goal from ``pose``."""
        if self.navfn is None:
            return False
        value = self.grid.lookup(self.navfn, np.asarray(pose[:2], dtype=np.float64))
        return bool(np.isfinite(value))

    # --- sampling --------------------------------------------------------------------------
    def window(self, velocity) -> Tuple[np.ndarray, np.ndarray]:
        """Sample the ``v`` and ``omega`` values of the dynamic window around ``velocity``."""
        c = self.config
        v0, w0 = velocity
        v_lo = max(c.min_vel_x, v0 - c.acc_lim_x * c.control_period)
        v_hi = min(c.max_vel_x, v0 + c.acc_lim_x * c.control_period)
        w_lo = max(-c.max_vel_theta, w0 - c.acc_lim_theta * c.control_period)
        w_hi = min(c.max_vel_theta, w0 + c.acc_lim_theta * c.control_period)
        if v_lo > v_hi:        # outside the limits already: brake toward them
            v_lo = v_hi = min(max(v0, c.min_vel_x), c.max_vel_x)
        if w_lo > w_hi:
            w_lo = w_hi = min(max(w0, -c.max_vel_theta), c.max_vel_theta)
        return (np.linspace(v_lo, v_hi, c.vx_samples), np.linspace(w_lo, w_hi, c.vtheta_samples))

    def trajectories(self, vs, ws):
        """
        Arc points and headings for every sample, robot-centric (x forward, y left).

        :return: ``(V, W, T, 2)`` points at ``sim_granularity`` spacing and ``(V, W, T)``
            headings.
        """
        t = self._times
        v = vs[:, None, None]
        w = ws[None, :, None]
        theta = w * t
        straight = np.abs(w) < 1e-6
        safe_w = np.where(straight, 1.0, w)
        x = np.where(straight, v * t, v / safe_w * np.sin(theta))
        y = np.where(straight, 0.0, v / safe_w * (1.0 - np.cos(theta)))
        points = np.stack(np.broadcast_arrays(x, y), axis=-1)
        return points, np.broadcast_to(theta, points.shape[:-1])

    def _to_odom(self, pose, points, heading):
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        px, py = points[..., 0], points[..., 1]
        return np.stack([x + c * px - s * py, y + s * px + c * py], axis=-1), heading + yaw

    def _clearance(self, xy, yaw):
        """Footprint clearance of odom poses ``(..., 2)``, ``(...)`` [m]; < 0 is a collision."""
        clearance = self.grid.clearance()
        offsets = self._circle_x
        centres = xy[..., None, :] + offsets[:, None] * np.stack(
            [np.cos(yaw), np.sin(yaw)], axis=-1)[..., None, :]
        d = self.grid.lookup(clearance, centres, outside=np.inf)
        return d.min(axis=-1) - self._circle_r

    # --- the decision ----------------------------------------------------------------------
    def plan(self, pose, velocity) -> DWAResult:
        """
        Choose the best admissible ``(v, omega)`` for this control period, or a stop and why.

        :param pose: ``(x, y, yaw)`` of base_link in odom.
        :param velocity: the current ``(v, omega)`` [m/s, rad/s].
        """
        if self.grid is None:
            raise RuntimeError('plan() before reset(): the planner has no goal')
        c = self.config
        vs, ws = self.window(velocity)
        local, local_heading = self.trajectories(vs, ws)
        xy, heading = self._to_odom(pose, local, local_heading)
        clearance = self._clearance(xy, heading).min(axis=-1)
        admissible = clearance > 0.0
        if not admissible.any():
            return DWAResult(0.0, 0.0, True, 0, -math.inf, self.has_path(pose),
                             'no collision-free trajectory')
        end, end_heading = xy[..., -1, :], heading[..., -1]
        nose = end + c.forward_point_distance * np.stack(
            [np.cos(end_heading), np.sin(end_heading)], axis=-1)
        has_path = self.has_path(pose)
        if has_path:
            to_goal, nose_to_goal = (self.grid.lookup(self.navfn, p) for p in (end, nose))
        else:
            # No way through what the scans show: the original DWA's objective.
            to_goal, nose_to_goal = (np.hypot(p[..., 0] - self.goal[0], p[..., 1] - self.goal[1])
                                     for p in (end, nose))
        admissible &= np.isfinite(to_goal)
        if not admissible.any():
            return DWAResult(0.0, 0.0, True, 0, -math.inf, has_path,
                             'no trajectory toward the goal')
        reach = max(c.max_vel_x * c.sim_time, 1e-9)
        v_grid = np.broadcast_to(vs[:, None], clearance.shape)
        finite = np.where(np.isfinite(to_goal), to_goal, 0.0)
        nose_finite = np.where(np.isfinite(nose_to_goal), nose_to_goal, finite + reach)
        score = (-c.goal_dist_scale * finite / reach
                 - c.goal_align_scale * nose_finite / reach
                 + c.obstacle_scale * np.minimum(clearance, c.clearance_clip) / c.clearance_clip
                 + c.speed_scale * v_grid / max(c.max_vel_x, 1e-9))
        score = np.where(admissible, score, -np.inf)
        i, j = np.unravel_index(int(np.argmax(score)), score.shape)
        best = float(score[i, j])
        count = int(admissible.sum())
        if vs[i] <= 1e-6 and abs(ws[j]) <= 1e-6:
            return DWAResult(0.0, 0.0, True, count, best, has_path,
                             'standing still scores best')
        return DWAResult(float(vs[i]), float(ws[j]), False, count, best, has_path)


def scan_points(ranges, angle_min, angle_increment, range_min, range_max) -> np.ndarray:
    """
    Convert a scan's returns to points in the laser frame, ``(N, 2)`` [m].

    REP-117: a range in ``[range_min, range_max]`` is a return, -inf one closer than range_min,
    NaN and +inf none.
    """
    r = np.asarray(ranges, dtype=np.float64)
    angles = angle_min + np.arange(r.size) * angle_increment
    r = np.where(r == -np.inf, range_min, r)
    ok = (r >= range_min) & (r <= range_max)
    return np.stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])], axis=1)
