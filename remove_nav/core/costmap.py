"""
The robot-centric local cost map of RE-MOVE: ``C = a1 * l_scan + a2 * l_dist`` (PAPER.md 2).

Layout, shared by every layer and by the published ``nav_msgs/OccupancyGrid``:

- The map is ``L x L`` cells of ``resolution`` metres, robot-centric and heading-aligned
  (REP-103, frame ``base_link``): it moves and turns with the robot.
- ``grid[row, col]`` is indexed like ``OccupancyGrid.data`` reshaped to ``(height, width)``:
  ``col`` increases along the robot's +x (forward), ``row`` along +y (left).
- ``L`` is odd, so the robot (the ``base_link`` origin) sits at the centre of cell
  ``(L // 2, L // 2)``; a point straight ahead lands in row ``L // 2``.
- The corner of cell ``(0, 0)`` (the OccupancyGrid origin) is at
  ``(-L / 2 * resolution, -L / 2 * resolution)`` in ``base_link``; a point ``(x, y)`` [m]
  falls in ``col = floor(x / resolution + L / 2)``, ``row = floor(y / resolution + L / 2)``,
  and cell ``(row, col)`` has its centre at ``((col + 0.5 - L / 2) * res, (row + 0.5 - L / 2) *
  res)``.

Laser input follows REP-117: ``NaN`` is ignored, ``+inf`` is "no return" (free), ``-inf`` is
"too close" (an obstacle at ``range_min``), finite values outside ``[range_min, range_max]``
are not obstacles. Beam ``i`` points at ``angle_min + i * angle_increment``; the beam count
is ``len(ranges)``, never derived from ``angle_max``, whose published value does not always
reconcile (velodyne_laserscan). Inputs that cannot be used raise :class:`ScanError` and leave
the builder exactly as it was, so the previous map stays valid.

The blind zone: a laser sees nothing closer than its ``range_min`` (a Velodyne's driver drops
returns within 0.9 m). What a scan cannot see, it cannot clear: an obstacle seen before stays
in the map, carried along by odometry, for as long as it lies in the blind zone, and goes
only when a scan can see its place again (as Nav2's obstacle layer clears by ray tracing
only). So an obstacle the robot drives up to stays in front of its emergency stop.
"""

import dataclasses
import math
from typing import Optional, Tuple

import cv2
import numpy as np
from remove_nav.core.settings import ConfigError, setting, Settings
from scipy import ndimage

# Goals farther than this from the robot are rejected: the float32 cost map would overflow
# long before, and no real goal is a thousand kilometres away.
MAX_GOAL_OFFSET_M = 1e6


class ScanError(ValueError):
    """A scan (or the pose or goal given with it) that cannot be turned into a map."""


@dataclasses.dataclass(frozen=True)
class CostmapConfig(Settings):
    """Settings of the local cost map and of the scans it accepts."""

    size_cells: int = setting(
        65, 'Side L of the square robot-centric map [cells]; odd, so the robot sits at the '
            'centre of cell (L // 2, L // 2).', low=3, high=1001, read_only=True)
    resolution: float = setting(
        0.0625, 'Side of one cell [m/cell]; 65 cells of 0.0625 m see 2.03 m around the robot, '
                'so an obstacle shows (and the robot asks) about 2 m ahead of it.',
        low=0.01, high=1.0, read_only=True)
    obstacle_weight: float = setting(
        10.0, 'a1: cost of a cell holding a scan obstacle [cost units]; it must dominate the '
              'distance layer for novel obstacles to stand out after PCA.', low=0.0, high=1000.0)
    distance_weight: float = setting(
        0.05, 'a2: cost per metre of distance from a cell to the goal [cost units/m].',
        low=0.0, high=100.0)
    inflation_radius: float = setting(
        0.35, 'Radius by which scan obstacles are grown [m]; 0.35 m is the Husky half-width '
              '(0.335 m) rounded up; 0 marks scan endpoints only.', low=0.0, high=2.0)
    max_scan_age_s: float = setting(
        0.5, 'A scan older than this relative to now is stale and rejected [s] (5 periods of '
             'a 10 Hz LiDAR).', low=0.01, high=60.0)
    max_future_s: float = setting(
        0.1, 'Clock skew tolerated for a scan stamped after now [s]; later stamps are '
             'rejected.', low=0.0, high=10.0)
    occupancy_max_distance: float = setting(
        30.0, 'Goal distance [m] that, with an obstacle, reaches 100 in the published '
              'OccupancyGrid: 100 <-> a1 + a2 * this; larger costs are clipped to 100.',
        low=0.1, high=1000.0)

    def check(self):
        if self.size_cells % 2 == 0:
            raise ConfigError(
                f'CostmapConfig.size_cells must be odd so the robot sits at the centre of a '
                f'cell, got {self.size_cells}; use {self.size_cells - 1} or '
                f'{self.size_cells + 1}')
        if self.obstacle_weight == 0.0 and self.distance_weight == 0.0:
            raise ConfigError('CostmapConfig: obstacle_weight and distance_weight are both 0, '
                              'the cost map would be empty; make at least one > 0')


def map_origin(config: CostmapConfig) -> Tuple[float, float]:
    """
    Return the corner of cell ``(0, 0)`` in ``base_link``: ``OccupancyGrid.info.origin.position``.

    :return: ``(x, y)`` [m], both ``-L / 2 * resolution``; the origin's orientation is the
        identity, the map being heading-aligned.
    """
    half = -0.5 * config.size_cells * config.resolution
    return half, half


def cell_centres(config: CostmapConfig) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return the coordinates of the cell centres in ``base_link``.

    :return: ``(xs, ys)``, each ``(L,)`` float64 [m]: ``xs[col]`` forward, ``ys[row]`` left.
    """
    centres = (np.arange(config.size_cells) + 0.5 - 0.5 * config.size_cells) * config.resolution
    return centres, centres.copy()


def point_to_cell(x: float, y: float, config: CostmapConfig) -> Optional[Tuple[int, int]]:
    """
    Return the cell holding a point given in ``base_link``.

    :param x: forward [m].
    :param y: left [m].
    :return: ``(row, col)``, or None when the point is outside the map.
    """
    half = 0.5 * config.size_cells
    col = math.floor(x / config.resolution + half)
    row = math.floor(y / config.resolution + half)
    if 0 <= row < config.size_cells and 0 <= col < config.size_cells:
        return row, col
    return None


def occupancy_full_scale(config: CostmapConfig) -> float:
    """Return the cost mapped to 100 in an OccupancyGrid: ``a1 + a2 * occupancy_max_distance``."""
    return config.obstacle_weight + config.distance_weight * config.occupancy_max_distance


def costmap_to_occupancy_values(grid: np.ndarray, config: CostmapConfig) -> np.ndarray:
    """
    Scale a cost map to ``OccupancyGrid.data``.

    ``value = clip(round(100 * cost / occupancy_full_scale(config)), 0, 100)``. With the
    defaults one step is 0.115 cost units, i.e. 2.3 m of goal distance: the published map is
    for display and coarse consumers; the float map is what the policy was trained on (see
    :func:`occupancy_values_to_costmap` for the way back and its error).

    :param grid: ``(L, L)`` cost map from :meth:`CostmapBuilder.update`.
    :return: ``(L * L,)`` int8 in 0..100, row-major (row = +y, col = +x), ready for ``data``.
    :raises ValueError: when ``grid`` is not ``(L, L)``.
    """
    grid = np.asarray(grid)
    size = config.size_cells
    if grid.shape != (size, size):
        raise ValueError(f'cost map must have shape ({size}, {size}) for this CostmapConfig, '
                         f'got {grid.shape}')
    scaled = np.rint(np.nan_to_num(grid, nan=0.0, posinf=np.inf, neginf=0.0)
                     * (100.0 / occupancy_full_scale(config)))
    return np.clip(scaled, 0, 100).astype(np.int8).reshape(-1)


def occupancy_values_to_costmap(values, config: CostmapConfig) -> np.ndarray:
    """
    Invert :func:`costmap_to_occupancy_values`.

    Costs within ``[0, occupancy_full_scale]`` come back within half a step
    (``occupancy_full_scale / 200``) of the original; larger ones come back clipped.

    :param values: ``(L * L,)`` OccupancyGrid data, 0..100 (-1 "unknown" reads as 0).
    :return: ``(L, L)`` float32 cost map.
    :raises ValueError: when the number of values is not ``L * L``.
    """
    values = np.asarray(values, dtype=np.float32).reshape(-1)
    size = config.size_cells
    if values.size != size * size:
        raise ValueError(f'OccupancyGrid data must have {size * size} values for a '
                         f'{size} x {size} map, got {values.size}')
    return (np.clip(values, 0.0, 100.0) * (occupancy_full_scale(config) / 100.0)).reshape(
        size, size)


UNKNOWN = -1
"""``OccupancyGrid`` value of a cell no scan can see: it lies in the laser's blind zone."""


def blind_depth_ahead(values, config: CostmapConfig, half_length: float, half_width: float,
                      depth: float) -> float:
    """
    Measure how far into the zone ahead of the chassis the published map is blind.

    The zone is ``depth`` beyond the front bumper, as wide as the chassis; the result is the
    farthest :data:`UNKNOWN` cell of the zone, measured from the bumper [m]; 0 when the sensor
    sees all of it.
    """
    values = np.asarray(values).reshape(config.size_cells, config.size_cells)
    xs, ys = cell_centres(config)
    half = 0.5 * config.resolution
    cols = (xs + half > half_length) & (xs - half < half_length + depth)
    rows = np.abs(ys) - half < half_width
    zone = values[np.ix_(rows, cols)] == UNKNOWN
    if not zone.any():
        return 0.0
    far = xs[cols][zone.any(axis=0)].max() + half
    return float(min(far - half_length, depth))


def obstacle_layer_from_occupancy(values, config: CostmapConfig) -> np.ndarray:
    """
    Recover the obstacle layer from ``OccupancyGrid.data``.

    The data are as made by :func:`costmap_to_occupancy_values`. A cell is an obstacle when its
    cost reaches ``obstacle_weight``: exact while the distance part of a free cell stays below
    it (goals closer than ``a1 / a2`` = 200 m by default).

    A cell is an obstacle when its cost reaches ``obstacle_weight``: exact while the distance
    part of a free cell stays below it (goals closer than ``a1 / a2`` = 200 m by default).

    :return: ``(L, L)`` float32, 1.0 where an obstacle is.
    """
    cost = occupancy_values_to_costmap(values, config)
    half_step = occupancy_full_scale(config) / 200.0
    return (cost >= config.obstacle_weight - half_step).astype(np.float32)


_EIGHT = np.ones((3, 3), dtype=bool)


def obstacle_groups(layer) -> Tuple[np.ndarray, int]:
    """
    Label the obstacle layer's groups of 8-connected cells.

    :return: ``(labels, count)``, ``labels`` the ``(L, L)`` group of each cell (1..count; 0
        where no obstacle is).
    """
    labels, count = ndimage.label(np.asarray(layer) > 0.5, structure=_EIGHT)
    return labels, int(count)


def inflation_kernel(config: CostmapConfig) -> Optional[np.ndarray]:
    """
    Return the disc the obstacle layer's cells are grown by (``inflation_radius``).

    :return: ``(K, K)`` uint8, 1 inside the disc; None when the radius is under one cell.
    """
    return _disc_kernel(config.inflation_radius / config.resolution)


def _disc_kernel(radius_cells: float) -> Optional[np.ndarray]:
    """Cells whose centres lie within ``radius_cells`` of the centre cell's, or None if 1x1."""
    reach = int(math.floor(radius_cells + 1e-9))
    if reach < 1:
        return None
    offsets = np.arange(-reach, reach + 1)
    inside = offsets[:, None] ** 2 + offsets[None, :] ** 2 <= radius_cells ** 2 + 1e-9
    return inside.astype(np.uint8)


def _finite_tuple(value, length, what, units, error=ScanError, prefix='scan rejected: '):
    try:
        numbers = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        numbers = ()
    if len(numbers) != length or not all(math.isfinite(v) for v in numbers):
        raise error(f'{prefix}{what} must be {units} with finite values, got {value!r}')
    return numbers


def _finite_number(value, what):
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ScanError(f'scan rejected: {what} must be a number, got {value!r}') from None
    if not math.isfinite(number):
        raise ScanError(f'scan rejected: {what} must be finite, got {number!r}')
    return number


def check_scan(ranges, angle_min, angle_increment, range_min, range_max, intensities=None):
    """
    Validate one LaserScan's fields (REP-117 ranges: NaN, +inf and -inf allowed).

    :return: ``(ranges, angle_min, angle_increment, range_min, range_max)``: ranges as a
        float64 array, the rest as floats.
    :raises ScanError: naming what is wrong and how to fix it.
    """
    try:
        r = np.array(ranges, dtype=np.float64)
    except (TypeError, ValueError):
        raise ScanError(f'scan rejected: ranges must be a sequence of numbers [m], got '
                        f'{type(ranges).__name__}') from None
    if r.ndim != 1:
        raise ScanError(f'scan rejected: ranges must be one-dimensional, got shape '
                        f'{r.shape}')
    n = r.size
    if n == 0:
        raise ScanError('scan rejected: ranges is empty; a scan needs at least one beam')
    angle_min = _finite_number(angle_min, 'angle_min [rad]')
    try:
        increment = float(angle_increment)
    except (TypeError, ValueError):
        increment = math.nan
    if not (math.isfinite(increment) and increment > 0.0):
        raise ScanError(f'scan rejected: angle_increment must be a finite number > 0 '
                        f'[rad], got {angle_increment!r}; beam i points at '
                        f'angle_min + i * angle_increment')
    range_min = _finite_number(range_min, 'range_min [m]')
    range_max = _finite_number(range_max, 'range_max [m]')
    if range_min < 0.0:
        raise ScanError(f'scan rejected: range_min must be >= 0 m, got {range_min}')
    if range_min > range_max:
        raise ScanError(f'scan rejected: range_min ({range_min} m) is greater than '
                        f'range_max ({range_max} m); check the range settings of the driver')
    if intensities is not None:
        try:
            n_intensities = len(intensities)
        except TypeError:
            raise ScanError(f'scan rejected: intensities must be a sequence, got '
                            f'{type(intensities).__name__}') from None
        if n_intensities not in (0, n):
            raise ScanError(f'scan rejected: intensities has {n_intensities} values but '
                            f'ranges has {n}; send none or one per beam')
    return r, angle_min, increment, range_min, range_max


class CostmapBuilder:
    """
    Build the local cost map from laser scans, the robot pose and the goal.

    Layers of the last accepted update, all ``(L, L)`` float32 indexed ``[row, col]`` as the
    module docstring says (None before the first update):

    - :attr:`obstacle_layer`: 1.0 where a scan endpoint, grown by ``inflation_radius``, is;
    - :attr:`distance_layer`: Euclidean distance [m] from each cell centre to the goal, so the
      map points the way even with nothing in view;
    - :attr:`grid`: ``obstacle_weight * obstacle_layer + distance_weight * distance_layer``.

    A rejected update raises :class:`ScanError` and changes nothing. The arrays are replaced,
    never modified, by later updates: a caller may keep references to them.

    :param config: the settings; None for the dataclass defaults.
    """

    def __init__(self, config: Optional[CostmapConfig] = None):
        self.config = CostmapConfig() if config is None else config
        size = self.config.size_cells
        xs, ys = cell_centres(self.config)
        self._xc = xs.astype(np.float32).reshape(1, size)
        self._yc = ys.astype(np.float32).reshape(size, 1)
        self._half = 0.5 * size
        self._inv_res = 1.0 / self.config.resolution
        self._half_diagonal = math.sqrt(2.0) * (self._half + 1.0) * self.config.resolution
        self._kernel = inflation_kernel(self.config)
        self._beams_key = None
        self._beams = None
        self._blind_key = None
        self._blind = None
        self.reset()

    def reset(self):
        """
        Forget the last map and stamp.

        Call it when time legitimately jumps back (a simulation restart, a looping bag), which
        would otherwise be rejected as a stamp going backwards.
        """
        self._grid = None
        self._obstacle = None
        self._distance = None
        self._stamp = None
        self._seen = np.zeros((0, 2))       # the last map's obstacle points, odom frame [m]
        self.remembered = 0                 # how many of them the blind zone kept

    @property
    def grid(self) -> Optional[np.ndarray]:
        """``(L, L)`` float32 cost map of the last accepted update."""
        return self._grid

    @property
    def obstacle_layer(self) -> Optional[np.ndarray]:
        """``(L, L)`` float32, 1.0 where an (inflated) obstacle is, else 0.0."""
        return self._obstacle

    @property
    def distance_layer(self) -> Optional[np.ndarray]:
        """``(L, L)`` float32 distance [m] from each cell centre to the goal."""
        return self._distance

    @property
    def stamp(self) -> Optional[float]:
        """Stamp [s] of the last accepted scan that carried one."""
        return self._stamp

    def update(self, ranges, angle_min, angle_increment, range_min, range_max,
               robot_pose, goal, *, intensities=None, stamp=None, now=None,
               laser_pose=None, blind_range=None) -> np.ndarray:
        """
        Build the cost map from one scan.

        :param ranges: ``(N,)`` ranges [m], REP-117 (NaN, +inf, -inf allowed); N >= 1.
        :param angle_min: angle of beam 0 [rad], counter-clockwise from the laser's +x.
        :param angle_increment: angle between beams [rad], > 0.
        :param range_min: shortest valid range [m], >= 0.
        :param range_max: longest valid range [m], >= range_min.
        :param robot_pose: ``(x [m], y [m], yaw [rad])`` of ``base_link`` in the goal's frame
            (``odom``).
        :param goal: ``(x [m], y [m])`` in the same frame.
        :param intensities: None, empty (the driver sends none), or ``(N,)``; only checked.
        :param stamp: the scan's stamp [s], or None to skip the time checks.
        :param now: the current time [s] on the same clock, or None to skip the age checks;
            a stamp going backwards is rejected even without ``now``.
        :param laser_pose: ``(x [m], y [m], yaw [rad])`` of the laser frame in ``base_link``,
            inside the map; None when the laser frame is ``base_link``.
        :param blind_range: how near the laser really sees [m], when the scan's
            ``range_min`` says less (velodyne_laserscan writes 0 whatever its driver drops);
            None: ``range_min``.
        :return: ``(L, L)`` float32 cost map, also kept as :attr:`grid`.
        :raises ScanError: with what is wrong and how to fix it; the builder is unchanged.
        """
        cfg = self.config
        r, angle_min, increment, range_min, range_max = check_scan(
            ranges, angle_min, angle_increment, range_min, range_max, intensities)
        blind = range_min if blind_range is None else max(
            range_min, _finite_number(blind_range, 'blind_range [m]'))
        n = r.size
        if stamp is not None:
            stamp = self._check_stamp(stamp, now)
        goal_x, goal_y = self._goal_in_base(robot_pose, goal)
        if laser_pose is None:
            lx, ly, lyaw = 0.0, 0.0, 0.0
        else:
            lx, ly, lyaw = _finite_tuple(laser_pose, 3, 'laser_pose',
                                         '(x [m], y [m], yaw [rad]) in base_link')
            half_side = self._half * cfg.resolution
            if abs(lx) > half_side or abs(ly) > half_side:
                raise ScanError(f'scan rejected: laser_pose {laser_pose!r} is outside the '
                                f'{2 * half_side:g} m map; is it in base_link?')
        cos_beam, sin_beam = self._beam_directions(n, angle_min, increment, lyaw)

        # REP-117: -inf is a detection closer than range_min; NaN and +inf fail both tests.
        r[r == -np.inf] = range_min
        # Returns beyond the map corners cannot mark a cell; dropping them also keeps huge
        # (finite) ranges from overflowing the cell arithmetic.
        reach = min(range_max, self._half_diagonal + math.hypot(lx, ly))
        hit = (r >= range_min) & (r <= reach)
        r_hit = r[hit]
        x, y = r_hit * cos_beam[hit] + lx, r_hit * sin_beam[hit] + ly
        x, y = self._remember(x, y, robot_pose, (lx, ly), blind)
        obstacle = self._mark(x, y)
        distance = self._distance_to(goal_x, goal_y)
        grid = np.float32(cfg.obstacle_weight) * obstacle
        grid += np.float32(cfg.distance_weight) * distance

        self._obstacle, self._distance, self._grid = obstacle, distance, grid
        if stamp is not None:
            self._stamp = stamp
        return grid

    def _remember(self, x, y, robot_pose, laser_xy, range_min):
        """
        Return the scan's obstacle points plus the remembered ones in the blind zone.

        These are the scan's obstacle points ``(x, y)`` in ``base_link`` and those of the last
        map that now lie in the blind zone (closer than ``range_min`` to the laser), which this
        scan cannot have cleared; keeps them all, in the odom frame, for the next scan.
        """
        px, py, yaw = _finite_tuple(robot_pose, 3, 'robot_pose', '(x [m], y [m], yaw [rad])')
        c, s = math.cos(yaw), math.sin(yaw)
        if range_min > 0.0 and len(self._seen):
            dx, dy = self._seen[:, 0] - px, self._seen[:, 1] - py
            bx, by = c * dx + s * dy, -s * dx + c * dy
            blind = np.hypot(bx - laser_xy[0], by - laser_xy[1]) < range_min
            self.remembered = int(blind.sum())
            x, y = np.concatenate([x, bx[blind]]), np.concatenate([y, by[blind]])
        else:
            self.remembered = 0
        near = (np.abs(x) <= self._half_diagonal) & (np.abs(y) <= self._half_diagonal)
        x, y = x[near], y[near]
        seen = np.stack([px + c * x - s * y, py + s * x + c * y], axis=1)
        # One point per quarter cell: a return seen again and again (the laser's own mast
        # inside laser_range_min) is kept once, so the memory is bounded by the map's area.
        quarter = 0.25 * self.config.resolution
        _, first = np.unique(np.floor(seen / quarter).astype(np.int64), axis=0,
                             return_index=True)
        self._seen = seen[np.sort(first)]
        return x, y

    def blind_cells(self, range_min, laser_pose=None) -> np.ndarray:
        """
        Return the ``(L, L)`` bool mask of the cells no scan can see.

        They are the cells whose centres lie closer than ``range_min`` to the laser (REP-117's
        ``range_min``; ``laser_pose`` as in :meth:`update`).
        """
        lx, ly = (0.0, 0.0) if laser_pose is None else laser_pose[:2]
        key = (float(range_min), float(lx), float(ly))
        if key != self._blind_key:
            self._blind = np.hypot(self._xc - np.float32(lx),
                                   self._yc - np.float32(ly)) < np.float32(range_min)
            self._blind_key = key
        return self._blind

    def compose(self, obstacle_layer, robot_pose, goal) -> np.ndarray:
        """
        Build the cost map of a given obstacle layer, with the distance layer for pose and goal.

        This is how a consumer of the published OccupancyGrid gets back the float map the
        policy was trained on (see :func:`obstacle_layer_from_occupancy`): the obstacle layer
        survives the 0..100 scaling exactly, the distance layer is recomputed. Does not change
        the builder's state.

        :param obstacle_layer: ``(L, L)``, 1.0 where an obstacle is.
        :param robot_pose: ``(x [m], y [m], yaw [rad])`` in the goal's frame.
        :param goal: ``(x [m], y [m])``.
        :return: ``(L, L)`` float32 cost map, equal to :meth:`update`'s for the same scan.
        :raises ScanError: on non-finite pose or goal, or a layer of the wrong shape.
        """
        obstacle = np.asarray(obstacle_layer, dtype=np.float32)
        size = self.config.size_cells
        if obstacle.shape != (size, size):
            raise ScanError(f'obstacle layer must have shape ({size}, {size}), got '
                            f'{obstacle.shape}')
        distance = self._distance_to(*self._goal_in_base(robot_pose, goal))
        grid = np.float32(self.config.obstacle_weight) * obstacle
        grid += np.float32(self.config.distance_weight) * distance
        return grid

    def _goal_in_base(self, robot_pose, goal):
        px, py, yaw = _finite_tuple(robot_pose, 3, 'robot_pose', '(x [m], y [m], yaw [rad])')
        gx, gy = _finite_tuple(goal, 2, 'goal', '(x [m], y [m])')
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        # The goal in base_link: one transform instead of one per cell.
        goal_x = cos_yaw * (gx - px) + sin_yaw * (gy - py)
        goal_y = -sin_yaw * (gx - px) + cos_yaw * (gy - py)
        if not (abs(goal_x) <= MAX_GOAL_OFFSET_M and abs(goal_y) <= MAX_GOAL_OFFSET_M):
            raise ScanError(f'scan rejected: goal {goal!r} is more than {MAX_GOAL_OFFSET_M:g} '
                            f'm from robot_pose {robot_pose!r}; are they in the same frame?')
        return goal_x, goal_y

    def _distance_to(self, goal_x, goal_y):
        # Squares broadcast from (1, L) and (L, 1): cheaper than np.hypot on every cell, and
        # safe since the goal offset is bounded by MAX_GOAL_OFFSET_M.
        distance = np.square(self._xc - np.float32(goal_x)) + np.square(
            self._yc - np.float32(goal_y))
        np.sqrt(distance, out=distance)
        return distance

    def obstacle_layer_from_points(self, points, robot_pose=None) -> np.ndarray:
        """
        Build an obstacle layer, marked and inflated like a scan's, from known obstacle points.

        For views built from a map instead of the laser (the partial-global observation, a
        prior map in the simulator). Does not change the builder's state.

        :param points: ``(M, 2)`` obstacle points [m]: in ``base_link`` when ``robot_pose``
            is None, else in the frame of ``robot_pose``.
        :param robot_pose: ``(x [m], y [m], yaw [rad])`` of ``base_link``, or None.
        :return: ``(L, L)`` float32, 1.0 where an obstacle is.
        :raises ValueError: when ``points`` is not ``(M, 2)`` or ``robot_pose`` not finite.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.size == 0:
            pts = pts.reshape(0, 2)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f'points must have shape (M, 2) [m], got {pts.shape}')
        x, y = pts[:, 0], pts[:, 1]
        if robot_pose is not None:
            px, py, yaw = _finite_tuple(robot_pose, 3, 'robot_pose',
                                        '(x [m], y [m], yaw [rad])', ValueError, '')
            c, s = math.cos(yaw), math.sin(yaw)
            with np.errstate(over='ignore', invalid='ignore'):
                x, y = c * (x - px) + s * (y - py), -s * (x - px) + c * (y - py)
        # Also drops NaN and inf: comparisons with them are False.
        near = (np.abs(x) <= self._half_diagonal) & (np.abs(y) <= self._half_diagonal)
        return self._mark(x[near], y[near])

    def _check_stamp(self, stamp, now):
        stamp = _finite_number(stamp, 'stamp [s]')
        cfg = self.config
        if now is not None:
            now = _finite_number(now, 'now [s]')
            if now - stamp > cfg.max_scan_age_s:
                raise ScanError(
                    f'scan rejected: stale, stamped {now - stamp:.3f} s before now '
                    f'(stamp {stamp:.3f} s, now {now:.3f} s, max_scan_age_s '
                    f'{cfg.max_scan_age_s}); is the LiDAR driver lagging or the clock wrong?')
            if stamp - now > cfg.max_future_s:
                raise ScanError(
                    f'scan rejected: stamped {stamp - now:.3f} s in the future (stamp '
                    f'{stamp:.3f} s, now {now:.3f} s, max_future_s {cfg.max_future_s}); '
                    f'synchronise the clocks or check use_sim_time')
        if self._stamp is not None and stamp < self._stamp:
            raise ScanError(
                f'scan rejected: stamp {stamp:.3f} s goes backwards from the last accepted '
                f'scan at {self._stamp:.3f} s; if time was reset (simulation restart, looping '
                f'bag), call reset()')
        return stamp

    def _beam_directions(self, n, angle_min, increment, laser_yaw):
        key = (n, angle_min, increment, laser_yaw)
        if key != self._beams_key:
            with np.errstate(over='ignore', invalid='ignore'):
                angles = (angle_min + laser_yaw) + np.arange(n) * increment
            if not np.isfinite(angles).all():
                raise ScanError(f'scan rejected: beam angles overflow: {n} beams of '
                                f'{increment!r} rad from {angle_min!r} rad')
            self._beams = (np.cos(angles), np.sin(angles))
            self._beams_key = key
        return self._beams

    def _mark(self, x, y):
        size = self.config.size_cells
        col = x * self._inv_res + self._half
        row = y * self._inv_res + self._half
        inside = (col >= 0.0) & (col < size) & (row >= 0.0) & (row < size)
        # Truncation is floor on the non-negative coordinates that are inside.
        cells = row[inside].astype(np.intp) * size + col[inside].astype(np.intp)
        obstacle = np.zeros((size, size), dtype=np.float32)
        obstacle.reshape(-1)[cells] = 1.0
        if self._kernel is not None:
            obstacle = cv2.dilate(obstacle, self._kernel, borderType=cv2.BORDER_CONSTANT,
                                  borderValue=0)
        return obstacle
