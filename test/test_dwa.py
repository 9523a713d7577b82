"""The DWA baseline: its window, arcs, footprint, grid, navigation function and decisions."""

import math

import numpy as np
import pytest

from remove_nav.core.dwa import DWAConfig, DWAPlanner, footprint_circles, scan_points
from remove_nav.core.navfn import navigation_function, ObstacleGrid
from remove_nav.runners.episode import run_dwa_episode
from remove_sim import HuskyWorld, load_scenario


def ring(radius, n=720, centre=(0.0, 0.0)):
    angles = np.linspace(-math.pi, math.pi, n, endpoint=False)
    return np.stack([centre[0] + radius * np.cos(angles),
                     centre[1] + radius * np.sin(angles)], axis=1)


def wall(x, y0, y1, step=0.02):
    ys = np.arange(y0, y1 + 1e-9, step)
    return np.stack([np.full_like(ys, x), ys], axis=1)


def planner_seeing(points, goal=(5.0, 0.0), pose=(0.0, 0.0, 0.0), config=None):
    planner = DWAPlanner(config)
    planner.reset(pose, goal)
    planner.observe(pose, points, 0.0)
    return planner


def test_the_window_is_what_the_base_can_reach_in_one_period():
    planner = DWAPlanner(DWAConfig())
    vs, ws = planner.window((0.5, 0.0))
    # Clearpath's Jazzy A200 limits: 1 m/s^2 and 1 rad/s^2.
    assert vs.min() == pytest.approx(0.5 - 1.0 * 0.05) and vs.max() == pytest.approx(0.55)
    assert ws.min() == pytest.approx(-0.05) and ws.max() == pytest.approx(0.05)
    vs, ws = planner.window((1.0, 1.0))
    assert vs.max() == pytest.approx(1.0) and ws.max() == pytest.approx(1.0)


def test_arcs_are_circles_and_lines():
    planner = DWAPlanner(DWAConfig(sim_time=1.0, sim_granularity=0.1))
    points, heading = planner.trajectories(np.array([0.5]), np.array([0.0, 0.5]))
    assert points[0, 0, -1] == pytest.approx([0.5, 0.0])
    # v / omega = 1 m radius, 0.5 rad turned: the end point lies on the circle about (0, 1).
    x, y = points[0, 1, -1]
    assert math.hypot(x, y - 1.0) == pytest.approx(1.0) and heading[0, 1, -1] == pytest.approx(0.5)


def test_the_circles_cover_the_whole_padded_footprint_and_little_more():
    config = DWAConfig()
    xs, radius = footprint_circles(config)
    half_l = config.footprint_length / 2 + config.footprint_padding
    half_w = config.footprint_width / 2 + config.footprint_padding
    gx, gy = np.meshgrid(np.linspace(-half_l, half_l, 41), np.linspace(-half_w, half_w, 21))
    d = np.hypot(gx[..., None] - xs, gy[..., None]).min(axis=-1)
    assert d.max() <= radius + 1e-9
    assert radius - half_w < 0.05, 'the circles bulge past the sides by under 5 cm'


def test_nothing_in_the_way_means_speeding_up_toward_the_goal():
    result = planner_seeing(np.zeros((0, 2))).plan((0.0, 0.0, 0.0), (0.3, 0.0))
    assert not result.blocked and result.has_path
    assert result.v == pytest.approx(0.35) and abs(result.omega) < 0.05


def test_a_wall_all_round_blocks_it():
    planner = planner_seeing(ring(0.45))
    result = planner.plan((0.0, 0.0, 0.0), (0.0, 0.0))
    assert result.blocked and (result.v, result.omega) == (0.0, 0.0)


def test_it_turns_toward_the_gap_the_plan_goes_through():
    # A wall 2 m ahead with its only gap to the left: the plan leads there, so it steers left.
    points = np.concatenate([wall(2.0, -6.0, 0.5), wall(2.0, 2.5, 6.0)])
    planner = planner_seeing(points)
    assert planner.has_path((0.0, 0.0, 0.0))
    result = planner.plan((0.0, 0.0, 0.0), (0.5, 0.0))
    # As far left as 1 rad/s^2 allows in one period.
    assert not result.blocked and result.omega == pytest.approx(0.05)


def test_with_no_way_through_it_falls_back_to_the_straight_line_and_stops_at_the_wall():
    planner = planner_seeing(ring(3.0))
    assert not planner.has_path((0.0, 0.0, 0.0))
    result = planner.plan((0.0, 0.0, 0.0), (0.5, 0.0))
    assert not result.has_path and not result.blocked and abs(result.omega) < 0.05
    # Driven by its own commands (unicycle, 20 Hz, 20 s) it comes up to the ring and stays
    # out of it: the bumper (0.495 m ahead of base_link) never passes 3 m from the centre.
    x, y, yaw, v, w = 0.0, 0.0, 0.0, 0.0, 0.0
    farthest = 0.0
    for _ in range(400):
        result = planner.plan((x, y, yaw), (v, w))
        v, w = result.v, result.omega
        x, y, yaw = x + v * math.cos(yaw) * 0.05, y + v * math.sin(yaw) * 0.05, yaw + w * 0.05
        farthest = max(farthest, math.hypot(x, y) + 0.495)
    assert 2.5 < farthest < 3.0


def test_every_return_is_an_obstacle_as_rep117_reads_them():
    ranges = np.array([1.0, np.inf, np.nan, -np.inf, 2.0, 0.05, 40.0])
    pts = scan_points(ranges, 0.0, math.pi / 2, 0.1, 30.0)
    # 1 m, -inf (closer than range_min: at range_min) and 2 m; under range_min or over
    # range_max is no return.
    assert len(pts) == 3 and pts[0] == pytest.approx([1.0, 0.0])
    assert pts[1] == pytest.approx([0.0, -0.1]) and pts[2] == pytest.approx([2.0, 0.0])


def test_the_grid_marks_returns_and_clears_what_rays_pass_through():
    grid = ObstacleGrid.covering([(0.0, 0.0), (10.0, 0.0)], 3.0, 0.1)
    grid.mark((0.0, 0.0, 0.0), np.array([[2.0, 0.0]]))
    row, col, _ = grid.cells(np.array([2.0, 0.0]))
    assert grid.occupied[row, col] and grid.occupied.sum() == 1
    # Whatever was at 2 m has gone: a ray now reaches 4 m through its cell.
    grid.mark((0.0, 0.0, 0.0), np.array([[4.0, 0.0]]))
    assert not grid.occupied[row, col] and grid.occupied.sum() == 1
    # Seen from a turned pose, the return lands where it is in odom.
    grid.mark((5.0, 0.0, math.pi / 2), np.array([[1.0, 0.0]]))
    row, col, _ = grid.cells(np.array([5.0, 1.0]))
    assert grid.occupied[row, col]


def test_the_navigation_function_goes_around_walls_and_keeps_off_them():
    grid = ObstacleGrid.covering([(0.0, 0.0), (6.0, 0.0)], 4.0, 0.1)
    rows, cols, inside = grid.cells(wall(3.0, -2.0, 2.0))
    grid.occupied[rows[inside], cols[inside]] = True
    nf = navigation_function(grid, (6.0, 0.0), 0.335, 0.9, 3.0, 3.0)
    around = float(grid.lookup(nf, np.array([0.0, 0.0])))
    assert math.isfinite(around) and around > 2 * math.hypot(3.0, 2.4)
    assert grid.lookup(nf, np.array([3.0, 0.0])) == np.inf, 'no way through the wall'
    free = navigation_function(grid, (6.0, 0.0), 0.335, 0.9, 3.0, 0.0)
    assert float(grid.lookup(free, np.array([0.0, 0.0]))) < around


def test_a_goal_outside_the_grid_is_an_error():
    grid = ObstacleGrid.covering([(0.0, 0.0)], 1.0, 0.1)
    with pytest.raises(ValueError, match='outside the grid'):
        navigation_function(grid, (50.0, 0.0), 0.3, 0.5, 3.0, 1.0)


def test_plan_before_a_goal_says_so():
    with pytest.raises(RuntimeError, match='no goal'):
        DWAPlanner().plan((0.0, 0.0, 0.0), (0.0, 0.0))


def test_in_the_simulator_it_threads_the_gaps_of_scenario1():
    with HuskyWorld(load_scenario('scenario1'), seed=0) as world:
        result = run_dwa_episode(world, seed=0, give_up_s=20.0)
    assert result.reached and not result.collided


def test_in_the_simulator_the_cloth_is_a_wall_to_it():
    with HuskyWorld(load_scenario('scenario3'), seed=0) as world:
        result = run_dwa_episode(world, seed=0, give_up_s=20.0)
    assert not result.reached and not result.collided and result.stuck
    # It drove up to the cloth (x = 7.6) and froze in front of it.
    assert 5.5 < result.poses[-1, 0] < 7.6
