"""
The local cost map core: hand-computed geometry, REP-117 input handling, rejected inputs.

Geometry of the hand computations (``GEOMETRY``, the defaults but for 0.125 m cells, which
keeps the arithmetic exact): L = 65 cells of 0.125 m, the robot at the centre of cell (32, 32);
a point (x, y) [m] in base_link lands in col = floor(x / 0.125 + 32.5), row = floor(y / 0.125
+ 32.5); cell (row, col) has its centre at ((col - 32) * 0.125, (row - 32) * 0.125).
"""

import math

import numpy as np
import pytest

from remove_nav.core.costmap import (
    blind_depth_ahead, cell_centres, costmap_to_occupancy_values, CostmapBuilder, CostmapConfig,
    map_origin, occupancy_full_scale, occupancy_values_to_costmap, point_to_cell, ScanError,
    UNKNOWN)
from remove_nav.core.settings import ConfigError

pytestmark = pytest.mark.filterwarnings('error')

BEAMS = 720
ANGLE_MIN = -math.pi
INCREMENT = 2 * math.pi / BEAMS
AHEAD, LEFT, RIGHT = 360, 540, 180  # beam indices at 0, +90 and -90 degrees
RANGE_MIN, RANGE_MAX = 0.1, 30.0
GEOMETRY = CostmapConfig(resolution=0.125)
NO_INFLATION = CostmapConfig(resolution=0.125, inflation_radius=0.0)


def scan(**returns):
    """Build a 720-beam scan with no return (+inf) except ``{beam_index: range}``."""
    ranges = np.full(BEAMS, np.inf, dtype=np.float32)
    for index, value in returns.items():
        ranges[int(index.lstrip('b'))] = value
    return ranges


def update(builder, ranges, pose=(0.0, 0.0, 0.0), goal=(10.0, 0.0), **kwargs):
    return builder.update(ranges, ANGLE_MIN, INCREMENT, RANGE_MIN, RANGE_MAX,
                          robot_pose=pose, goal=goal, **kwargs)


def marked(builder):
    return [tuple(cell) for cell in np.argwhere(builder.obstacle_layer == 1.0)]


def test_defaults_and_layout():
    config = CostmapConfig()
    # 65 cells of 6.25 cm: 2.03 m around the robot, so obstacles show about 2 m ahead.
    assert (config.size_cells, config.resolution) == (65, 0.0625)
    assert (config.obstacle_weight, config.distance_weight) == (10.0, 0.05)
    assert map_origin(config) == (-2.03125, -2.03125)
    assert point_to_cell(0.0, 0.0, config) == (32, 32)
    assert point_to_cell(2.04, 0.0, config) is None
    grid = update(CostmapBuilder(CostmapConfig()), scan())
    assert grid.shape == (65, 65) and grid.dtype == np.float32


def test_even_size_is_refused_with_a_fix():
    with pytest.raises(ConfigError, match='size_cells must be odd.*use 63 or 65'):
        CostmapConfig(size_cells=64)
    with pytest.raises(ConfigError, match='both 0'):
        CostmapConfig(obstacle_weight=0.0, distance_weight=0.0)


def test_obstacle_two_metres_ahead_lands_in_row_32_col_48():
    builder = CostmapBuilder(NO_INFLATION)
    update(builder, scan(b360=2.0))
    # col = floor(2.0 / 0.125 + 32.5) = 48, row = floor(0 + 32.5) = 32
    assert marked(builder) == [(32, 48)]


def test_obstacle_to_the_left_is_in_a_higher_row_and_to_the_right_lower():
    builder = CostmapBuilder(NO_INFLATION)
    update(builder, scan(b540=1.0, b180=1.5))
    # left: row = floor(1.0 / 0.125 + 32.5) = 40; right: row = floor(-12 + 32.5) = 20
    assert sorted(marked(builder)) == [(20, 32), (40, 32)]


def test_robot_pose_does_not_move_a_robot_frame_obstacle():
    builder = CostmapBuilder(NO_INFLATION)
    ranges = scan(b360=2.0, b540=1.0, b100=3.3)
    update(builder, ranges)
    reference = builder.obstacle_layer.copy()
    assert reference.sum() == 3
    for pose in [(0.0, 0.0, 1.0), (5.0, -3.0, -2.5), (-7.0, 2.0, math.pi)]:
        update(builder, ranges, pose=pose)
        np.testing.assert_array_equal(builder.obstacle_layer, reference)


def test_inf_and_nan_beams_leave_cells_free():
    builder = CostmapBuilder(GEOMETRY)
    ranges = np.full(BEAMS, np.nan, dtype=np.float32)
    ranges[::2] = np.inf
    update(builder, ranges)
    assert builder.obstacle_layer.sum() == 0.0
    ranges[AHEAD] = 2.0
    update(builder, ranges)
    assert builder.obstacle_layer[32, 48] == 1.0
    assert builder.obstacle_layer.sum() == 21  # one disc: the other 719 beams marked nothing


def test_negative_inf_is_an_obstacle_at_range_min():
    builder = CostmapBuilder(NO_INFLATION)
    builder.update(scan(b360=-np.inf), ANGLE_MIN, INCREMENT, 0.5, RANGE_MAX,
                   robot_pose=(0.0, 0.0, 0.0), goal=(10.0, 0.0))
    # col = floor(0.5 / 0.125 + 32.5) = 36
    assert marked(builder) == [(32, 36)]


def test_values_outside_the_valid_range_are_not_obstacles():
    builder = CostmapBuilder(NO_INFLATION)
    builder.update(scan(b360=0.2, b540=3.5, b180=3.0), ANGLE_MIN, INCREMENT, 0.25, 3.0,
                   robot_pose=(0.0, 0.0, 0.0), goal=(10.0, 0.0))
    # 0.2 < range_min and 3.5 > range_max are dropped; 3.0 == range_max is a return
    assert marked(builder) == [(8, 32)]


def test_distance_layer_is_lowest_toward_the_goal():
    builder = CostmapBuilder(GEOMETRY)
    update(builder, scan(), goal=(10.0, 0.0))
    layer = builder.distance_layer
    assert np.unravel_index(layer.argmin(), layer.shape) == (32, 64)
    # cell (32, 64) is centred at x = (64 - 32) * 0.125 = 4 m, 6 m short of the goal
    assert layer[32, 64] == pytest.approx(6.0)
    assert layer[32, 32] == pytest.approx(10.0)
    assert layer[32, 0] == pytest.approx(14.0)
    update(builder, scan(), goal=(0.0, 10.0))
    assert np.unravel_index(builder.distance_layer.argmin(), layer.shape) == (64, 32)


def test_distance_layer_follows_the_robot_heading():
    builder = CostmapBuilder(GEOMETRY)
    # facing +y in odom: a goal further along +y is ahead, one along -x is to the left
    update(builder, scan(), pose=(1.0, 2.0, math.pi / 2), goal=(1.0, 12.0))
    assert np.unravel_index(builder.distance_layer.argmin(), (65, 65)) == (32, 64)
    update(builder, scan(), pose=(1.0, 2.0, math.pi / 2), goal=(-9.0, 2.0))
    assert np.unravel_index(builder.distance_layer.argmin(), (65, 65)) == (64, 32)
    assert builder.distance_layer[64, 32] == pytest.approx(6.0)


def test_grid_is_the_weighted_sum_of_the_layers():
    config = CostmapConfig(resolution=0.125, obstacle_weight=7.0, distance_weight=0.2,
                           inflation_radius=0.0)
    builder = CostmapBuilder(config)
    grid = update(builder, scan(b360=2.0), goal=(10.0, 0.0))
    assert grid is builder.grid
    # the obstacle cell (32, 48) is centred 2 m ahead, 8 m from the goal
    assert grid[32, 48] == pytest.approx(7.0 + 0.2 * 8.0)
    assert grid[32, 40] == pytest.approx(0.2 * 9.0)
    np.testing.assert_allclose(grid, 7.0 * builder.obstacle_layer
                               + 0.2 * builder.distance_layer, rtol=1e-6)


def test_inflation_grows_a_point_by_the_radius():
    builder = CostmapBuilder(CostmapConfig(resolution=0.125, inflation_radius=0.35))
    update(builder, scan(b360=2.0))
    layer = builder.obstacle_layer
    # 0.35 m = 2.8 cells: offsets with di^2 + dj^2 <= 7.84, i.e. 1 + 4 + 4 + 4 + 8 = 21 cells
    assert layer.sum() == 21
    assert layer[32, 50] == layer[32, 46] == layer[34, 48] == layer[30, 48] == 1.0
    assert layer[33, 50] == 1.0    # sqrt(5) cells = 0.28 m
    assert layer[34, 50] == 0.0    # sqrt(8) cells = 0.354 m
    assert layer[32, 51] == 0.0    # 3 cells = 0.375 m
    builder = CostmapBuilder(CostmapConfig(resolution=0.125, inflation_radius=0.5))
    update(builder, scan(b360=2.0))
    assert builder.obstacle_layer.sum() == 49  # lattice points within 4 cells (Gauss circle)


def test_scan_whose_angle_max_does_not_reconcile_is_placed_by_index():
    # 1000 beams of 0.5 degrees from -180 degrees: 499.5 degrees of increments, as a driver
    # whose angle_max (here 180) disagrees with len(ranges) might publish
    builder = CostmapBuilder(NO_INFLATION)
    ranges = np.full(1000, np.inf)
    ranges[0], ranges[999] = 1.0, 2.0
    builder.update(ranges, -math.pi, math.radians(0.5), RANGE_MIN, RANGE_MAX,
                   robot_pose=(0.0, 0.0, 0.0), goal=(5.0, 0.0))
    # beam 0 at -180: (-1, 0) -> col 24, row 32; beam 999 at -180 + 499.5 = -40.5 degrees:
    # (1.5208, -1.2989) -> col floor(12.166 + 32.5) = 44, row floor(-10.391 + 32.5) = 22
    assert sorted(marked(builder)) == [(22, 44), (32, 24)]


def test_laser_pose_offsets_and_turns_the_beams():
    builder = CostmapBuilder(NO_INFLATION)
    # laser 0.5 m ahead of base_link looking backwards: its 1 m return is at x = -0.5
    update(builder, scan(b360=1.0), laser_pose=(0.5, 0.0, math.pi))
    assert marked(builder) == [(32, 28)]


def test_intensities_empty_or_one_per_beam_are_accepted():
    builder = CostmapBuilder(GEOMETRY)
    update(builder, scan(b360=2.0), intensities=[])
    update(builder, scan(b360=2.0), intensities=np.ones(BEAMS))
    assert builder.obstacle_layer[32, 48] == 1.0


GOOD = {'ranges': scan(b360=2.0), 'angle_min': ANGLE_MIN, 'angle_increment': INCREMENT,
        'range_min': RANGE_MIN, 'range_max': RANGE_MAX, 'robot_pose': (0.0, 0.0, 0.0),
        'goal': (10.0, 0.0), 'stamp': 10.0, 'now': 10.02}

REJECTED = [
    ({'ranges': np.array([], dtype=np.float32)}, 'ranges is empty'),
    ({'ranges': np.ones((2, 360))}, 'one-dimensional'),
    ({'ranges': ['a', 'b']}, 'sequence of numbers'),
    ({'angle_increment': 0.0}, r'angle_increment must be a finite number > 0 \[rad\], got 0.0'),
    ({'angle_increment': -0.01}, r'angle_increment must be .*got -0.01'),
    ({'angle_increment': math.nan}, 'angle_increment must be'),
    ({'angle_increment': math.inf}, 'angle_increment must be'),
    ({'angle_min': math.nan}, 'angle_min'),
    ({'range_min': 5.0, 'range_max': 1.0}, r'range_min \(5.0 m\) is greater than range_max'),
    ({'range_min': -1.0}, 'range_min must be >= 0'),
    ({'range_max': math.inf}, 'range_max'),
    ({'intensities': np.ones(10)}, 'intensities has 10 values but ranges has 720'),
    ({'stamp': 9.0, 'now': 10.0}, 'stale, stamped 1.000 s before now'),
    ({'stamp': 11.0, 'now': 10.0}, 'stamped 1.000 s in the future'),
    ({'stamp': 9.5, 'now': None}, 'goes backwards'),
    ({'stamp': math.nan}, 'stamp'),
    ({'robot_pose': (math.nan, 0.0, 0.0)}, 'robot_pose must be'),
    ({'robot_pose': (0.0, 0.0, math.inf)}, 'robot_pose must be'),
    ({'robot_pose': (0.0, 0.0)}, 'robot_pose must be'),
    ({'goal': (math.inf, 0.0)}, 'goal must be'),
    ({'goal': None}, 'goal must be'),
    ({'goal': (1e300, 0.0)}, 'same frame'),
    ({'laser_pose': (100.0, 0.0, 0.0)}, 'outside the'),
]


@pytest.mark.parametrize('bad, message', REJECTED,
                         ids=[m for _, m in REJECTED])
def test_bad_input_is_rejected_and_the_previous_map_kept(bad, message):
    builder = CostmapBuilder(GEOMETRY)
    first = dict(GOOD, ranges=scan(b540=1.0), stamp=9.8, now=9.81)
    builder.update(**first)
    grid, obstacle, distance = builder.grid, builder.obstacle_layer, builder.distance_layer
    saved = grid.copy(), obstacle.copy(), distance.copy()
    with pytest.raises(ScanError, match=f'^scan rejected: .*{message}'):
        builder.update(**dict(GOOD, **bad))
    assert builder.grid is grid and builder.obstacle_layer is obstacle
    assert builder.distance_layer is distance and builder.stamp == 9.8
    for now, before in zip((grid, obstacle, distance), saved):
        np.testing.assert_array_equal(now, before)
    assert obstacle[40, 32] == 1.0 and obstacle[32, 48] == 0.0
    builder.update(**GOOD)  # and the builder still works
    assert builder.obstacle_layer[32, 48] == 1.0


def test_a_rejected_stamp_is_not_remembered():
    builder = CostmapBuilder(GEOMETRY)
    update(builder, scan(), stamp=10.0, now=10.01)
    with pytest.raises(ScanError, match='future'):
        update(builder, scan(), stamp=100.0, now=10.05)
    update(builder, scan(), stamp=10.1, now=10.12)  # would go backwards from 100.0
    update(builder, scan(), stamp=10.1, now=10.15)  # a repeated stamp is not going back
    assert builder.stamp == 10.1
    with pytest.raises(ScanError, match='call reset'):
        update(builder, scan(), stamp=2.0)
    builder.reset()
    assert builder.grid is None and builder.stamp is None
    update(builder, scan(), stamp=2.0, now=2.0)
    assert builder.stamp == 2.0


def test_garbage_gives_a_map_or_a_scan_error():
    rng = np.random.default_rng(7)
    pool = [0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, 3.0,
            0.01, 7]

    def maybe(good):
        return float(rng.choice(pool)) if rng.random() < 0.25 else good

    builder = CostmapBuilder(GEOMETRY)
    outcomes = {'map': 0, 'rejected': 0}
    for _ in range(300):
        n = int(rng.choice([0, 1, 5, 720]))
        ranges = rng.choice(pool + [2.0] * 10, size=n) * rng.choice([1.0, -1.0])
        args = [ranges, maybe(ANGLE_MIN), maybe(INCREMENT), maybe(RANGE_MIN), maybe(RANGE_MAX)]
        pose = (maybe(1.0), maybe(2.0), maybe(0.5))
        goal = (maybe(8.0), maybe(-3.0))
        stamp = None if rng.random() < 0.5 else maybe(float(builder.stamp or 0.0) + 0.1)
        try:
            grid = builder.update(*args, robot_pose=pose, goal=goal, stamp=stamp,
                                  now=None if stamp is None else maybe(stamp))
        except ScanError:
            outcomes['rejected'] += 1
            continue
        outcomes['map'] += 1
        assert grid.shape == (65, 65) and np.isfinite(grid).all()
        assert set(np.unique(builder.obstacle_layer)) <= {0.0, 1.0}
    assert min(outcomes.values()) > 30, outcomes


def test_occupancy_values_scale_and_round_trip():
    config = GEOMETRY
    builder = CostmapBuilder(config)
    grid = update(builder, scan(b360=2.0), goal=(10.0, 0.0))
    values = costmap_to_occupancy_values(grid, config)
    assert values.shape == (65 * 65,) and values.dtype == np.int8
    assert occupancy_full_scale(config) == pytest.approx(11.5)
    # obstacle 8 m from the goal: 100 * (10 + 0.4) / 11.5 = 90.4; the robot's cell 10 m away:
    # 100 * 0.5 / 11.5 = 4.35; data is row-major, row 32 starting at 32 * 65
    assert values[32 * 65 + 48] == 90 and values[32 * 65 + 32] == 4
    back = occupancy_values_to_costmap(values, config)
    assert np.abs(back - grid).max() <= 11.5 / 200 + 1e-6
    assert costmap_to_occupancy_values(np.full((65, 65), 1e6), config).max() == 100
    with pytest.raises(ValueError, match=r'shape \(65, 65\)'):
        costmap_to_occupancy_values(np.zeros((64, 64)), config)


def test_obstacle_layer_from_points_matches_the_scan():
    builder = CostmapBuilder(GEOMETRY)
    update(builder, scan(b360=2.0), pose=(3.0, 4.0, math.pi / 2))
    from_scan = builder.obstacle_layer
    # 2 m ahead of a robot at (3, 4) facing +y is (3, 6) in odom
    layer = builder.obstacle_layer_from_points([(3.0, 6.0), (500.0, 1e300), (math.nan, 0.0)],
                                               robot_pose=(3.0, 4.0, math.pi / 2))
    np.testing.assert_array_equal(layer, from_scan)
    assert builder.obstacle_layer is from_scan
    assert builder.obstacle_layer_from_points(np.zeros((0, 2))).sum() == 0.0
    with pytest.raises(ValueError, match=r'\(M, 2\)'):
        builder.obstacle_layer_from_points(np.zeros((3, 3)))
    with pytest.raises(ValueError, match='^robot_pose must be'):
        builder.obstacle_layer_from_points([(1.0, 1.0)], robot_pose=(0.0, math.nan, 0.0))


def test_beam_angles_that_overflow_are_rejected():
    builder = CostmapBuilder(GEOMETRY)
    with pytest.raises(ScanError, match='beam angles overflow'):
        builder.update(np.ones(720), 0.0, 1e307, RANGE_MIN, RANGE_MAX,
                       robot_pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0))
    assert builder.grid is None


def test_the_published_grid_gives_back_the_float_map_exactly():
    # The policy node receives the OccupancyGrid; obstacle layer + recomputed distance layer
    # must equal what the builder made (the int8 scaling alone loses 2.3 m of goal distance).
    from remove_nav.core.costmap import (costmap_to_occupancy_values,
                                         obstacle_layer_from_occupancy)
    cfg = GEOMETRY
    builder = CostmapBuilder(cfg)
    ranges = np.full(720, np.inf)
    ranges[300:420] = 1.5
    ranges[10:20] = 3.0
    pose, goal = (2.0, -1.0, 0.7), (15.0, 6.0)
    grid = builder.update(ranges, -np.pi, 2 * np.pi / 720, 0.1, 30.0, robot_pose=pose, goal=goal)
    obstacle = obstacle_layer_from_occupancy(costmap_to_occupancy_values(grid, cfg), cfg)
    assert np.array_equal(obstacle, builder.obstacle_layer)
    assert np.allclose(builder.compose(obstacle, pose, goal), grid, atol=1e-6)


# --- the blind zone: what a scan cannot see, it cannot clear ---------------------------------

def _scan_of_wall(builder, wall_x, robot_x, range_min, drop=True):
    """Build a 720-beam scan of a wall across x = ``wall_x`` (odom), robot at (robot_x, 0, 0)."""
    angles = -math.pi + np.arange(720) * (2 * math.pi / 720)
    with np.errstate(divide='ignore'):
        ranges = np.where(np.cos(angles) > 0.3, (wall_x - robot_x) / np.cos(angles), np.inf)
    close = ranges < range_min
    ranges[close] = np.inf if drop else -np.inf     # a driver that drops close returns
    ranges[ranges > 30.0] = np.inf
    return builder.update(ranges, -math.pi, 2 * math.pi / 720, range_min, 30.0,
                          (robot_x, 0.0, 0.0), (10.0, 0.0))


def _obstacle_ahead(builder, x):
    row, col = point_to_cell(x, 0.0, builder.config)
    return builder.obstacle_layer[row, col] > 0


def test_an_obstacle_driven_into_the_blind_zone_stays_in_the_map():
    builder = CostmapBuilder(CostmapConfig())
    _scan_of_wall(builder, wall_x=1.5, robot_x=0.0, range_min=0.9)
    assert _obstacle_ahead(builder, 1.5) and builder.remembered == 0
    # 0.8 m closer: the wall is 0.7 m away, inside the 0.9 m the laser cannot see.
    _scan_of_wall(builder, wall_x=1.5, robot_x=0.8, range_min=0.9)
    assert _obstacle_ahead(builder, 0.7), 'the wall the robot drove up to is still there'
    assert builder.remembered > 0
    # A builder that never saw it from afar has nothing straight ahead (only the wall's far
    # ends, beyond 0.9 m): the laser alone cannot see it.
    fresh = CostmapBuilder(CostmapConfig())
    _scan_of_wall(fresh, wall_x=1.5, robot_x=0.8, range_min=0.9)
    assert not _obstacle_ahead(fresh, 0.7)


def test_a_remembered_obstacle_goes_once_a_scan_sees_its_place_empty():
    builder = CostmapBuilder(CostmapConfig())
    _scan_of_wall(builder, wall_x=1.5, robot_x=0.0, range_min=0.9)
    _scan_of_wall(builder, wall_x=1.5, robot_x=0.8, range_min=0.9)
    assert _obstacle_ahead(builder, 0.7)
    # Back off to 1.3 m from where the wall was: in view again, and (moved away) not there.
    empty = np.full(720, np.inf)
    builder.update(empty, -math.pi, 2 * math.pi / 720, 0.9, 30.0, (0.2, 0.0, 0.0), (10.0, 0.0))
    assert not builder.obstacle_layer.any() and builder.remembered == 0


def test_with_a_short_range_min_the_map_is_the_scan_s_alone():
    # The simulator's 0.1 m (under the chassis): nothing is ever kept.
    kept, alone = CostmapBuilder(CostmapConfig()), CostmapBuilder(CostmapConfig())
    for x in np.arange(0.0, 1.0, 0.1):
        _scan_of_wall(kept, wall_x=1.5, robot_x=x, range_min=0.1, drop=False)
    _scan_of_wall(alone, wall_x=1.5, robot_x=0.9, range_min=0.1, drop=False)
    assert kept.remembered == 0
    np.testing.assert_array_equal(kept.obstacle_layer, alone.obstacle_layer)


def test_blind_cells_are_those_closer_than_range_min_to_the_laser():
    cfg = CostmapConfig()
    builder = CostmapBuilder(cfg)
    blind = builder.blind_cells(0.9, (0.3, 0.0, math.pi))
    xs, ys = cell_centres(cfg)
    for x, y, expected in ((1.1, 0.0, True), (1.3, 0.0, False), (-0.5, 0.0, True),
                           (-0.7, 0.0, False), (0.3, 0.8, True)):
        row, col = point_to_cell(x, y, cfg)
        assert blind[row, col] == expected, (x, y)


def test_the_blind_depth_of_the_stop_zone_is_read_from_unknown_cells():
    cfg = CostmapConfig()
    builder = CostmapBuilder(cfg)
    values = np.zeros(cfg.size_cells ** 2, np.int8)
    assert blind_depth_ahead(values, cfg, 0.5, 0.34, 0.3) == 0.0
    values[builder.blind_cells(0.9).reshape(-1)] = UNKNOWN
    # 0.9 m from base_link is 0.4 m past the 0.5 m bumper: the whole 0.3 m zone is blind.
    assert blind_depth_ahead(values, cfg, 0.5, 0.34, 0.3) == pytest.approx(0.3)
    values[:] = 0
    values[builder.blind_cells(0.65).reshape(-1)] = UNKNOWN
    assert blind_depth_ahead(values, cfg, 0.5, 0.34, 0.3) == pytest.approx(0.15, abs=0.07)


def test_a_return_inside_laser_range_min_is_kept_once_however_long_the_robot_stands():
    # The laser's own mast 0.5 m away, inside a 0.9 m blind range the owner gave: seen in
    # every scan and remembered, but never piling up.
    builder = CostmapBuilder(CostmapConfig())
    ranges = np.full(720, np.inf)
    ranges[360] = 0.5
    counts = []
    for _ in range(50):
        builder.update(ranges, -math.pi, 2 * math.pi / 720, 0.1, 30.0, (0.0, 0.0, 0.0),
                       (10.0, 0.0), blind_range=0.9)
        counts.append(builder.remembered)
    assert counts[-1] == counts[5] <= 2


def test_a_blind_range_that_is_not_a_number_is_refused_and_changes_nothing():
    builder = CostmapBuilder(CostmapConfig())
    with pytest.raises(ScanError, match='blind_range'):
        builder.update(np.full(720, np.inf), -math.pi, 2 * math.pi / 720, 0.1, 30.0,
                       (0.0, 0.0, 0.0), (10.0, 0.0), blind_range=float('inf'))
    assert builder.grid is None
