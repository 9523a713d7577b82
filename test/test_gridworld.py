"""The paper's grid worlds: maps, the Dijkstra expert, observations, images, the operator."""

import collections

import numpy as np
import pytest

from remove_nav.core.actions import load_action_set
from remove_nav.core.language import Translator
from remove_sim import gridworld as gw
from remove_sim.gridworld_observations import local_image, Observer, render, SPACES
from remove_sim.gridworld_operator import GridOperator, PHRASINGS

L = 10


def _bfs_length(blocked, start, goal):
    """Return the shortest-path length by an independent breadth-first search."""
    seen = {start: 0}
    queue = collections.deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            return seen[cell]
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            nxt = (cell[0] + dr, cell[1] + dc)
            if not blocked[nxt] and nxt not in seen:
                seen[nxt] = seen[cell] + 1
                queue.append(nxt)
    return None


def _maps(n, seed=0):
    rng = np.random.default_rng(seed)
    return [gw.obstacle_map(L, rng) for _ in range(n)]


def test_the_map_is_the_papers_layout():
    grid_map = gw.training_map(L, np.random.default_rng(0))
    grid = grid_map.grid(grid_map.start)
    assert grid.shape == (L + 4, L + 4)
    assert (grid[:2] == 30).all() and (grid[-2:] == 30).all()
    assert (grid[:, :2] == 30).all() and (grid[:, -2:] == 30).all()
    inner = grid[2:-2, 2:-2]
    assert sorted(np.unique(inner).tolist()) == [0, 10, 20]
    assert (inner == 10).sum() == 1 and (inner == 20).sum() == 1


def test_training_maps_have_no_obstacles_and_test_maps_one_across_the_way():
    rng = np.random.default_rng(1)
    assert not any(gw.training_map(L, rng).obstacles.any() for _ in range(50))
    for grid_map in _maps(40):
        assert grid_map.obstacles.any()
        # the obstacle is unseen: it is not wall, and the start is out of its view
        assert not (grid_map.obstacles & grid_map.walls()).any()
        assert grid_map.obstacle_distance()[grid_map.start] >= 3
        # every obstacle-free shortest path runs into it: going round is longer
        free_length = _bfs_length(grid_map.walls(), grid_map.start, grid_map.goal)
        true_length = _bfs_length(grid_map.blocked(), grid_map.start, grid_map.goal)
        assert true_length is not None and true_length > free_length


def test_moves_follow_the_grid_action_set_and_walls_stop_them():
    actions = load_action_set('grid')
    assert gw.ACTIONS == actions.names
    for name in gw.ACTIONS:
        dr, dc = np.subtract(gw.move((5, 5), name), (5, 5))
        assert (dc, -dr) == (actions[name].dx, actions[name].dy)    # dy up = row - 1
    grid_map = gw.training_map(L, np.random.default_rng(0))
    corner = (2, 2)
    assert gw.step(grid_map, corner, 'up') == corner
    assert gw.step(grid_map, corner, 'left') == corner
    assert gw.step(grid_map, corner, 'down') == (3, 2)


def test_the_dijkstra_expert_takes_shortest_paths_around_the_obstacle():
    for grid_map in _maps(30, seed=3):
        cells, actions = gw.shortest_path(grid_map)
        assert cells[0] == grid_map.start and cells[-1] == grid_map.goal
        assert len(actions) == _bfs_length(grid_map.blocked(), grid_map.start, grid_map.goal)
        blocked = grid_map.blocked()
        for a, b, action in zip(cells, cells[1:], actions):
            assert gw.move(a, action) == b and not blocked[b]
    obstacle_free = gw.training_map(L, np.random.default_rng(4))
    _, actions = gw.shortest_path(obstacle_free)
    (r0, c0), (r1, c1) = obstacle_free.start, obstacle_free.goal
    assert len(actions) == abs(r1 - r0) + abs(c1 - c0)


def test_an_unreachable_goal_is_a_clear_error():
    grid_map = gw.training_map(L, np.random.default_rng(0))
    walled = grid_map.obstacles.copy()
    r, c = grid_map.goal
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        if grid_map.inner((r + dr, c + dc)) and (r + dr, c + dc) != grid_map.start:
            walled[r + dr, c + dc] = True
    boxed = gw.GridMap(L, walled, grid_map.start, grid_map.goal)
    if _bfs_length(boxed.blocked(), boxed.start, boxed.goal) is None:
        with pytest.raises(ValueError, match='cannot be reached'):
            gw.shortest_path(boxed)
    with pytest.raises(ValueError, match='at least'):
        gw.training_map(3, np.random.default_rng(0))


def test_demonstrations_pair_each_state_with_the_experts_move():
    demos = gw.demonstrations(L, 20, np.random.default_rng(0))
    assert len(demos) == len(demos.actions) == len(demos.episodes)
    for grid_map, cell, action in zip(demos.maps, demos.cells, demos.actions):
        assert not grid_map.obstacles.any()
        distance = gw.dijkstra(grid_map.blocked(), grid_map.goal)
        assert gw.ACTIONS[action] in gw.optimal_actions(distance, cell)


def test_observations_have_the_stated_shapes_and_values():
    grid_map = _maps(1)[0]
    cell = grid_map.start
    shapes = {'global': ((L + 4) ** 2,), 'goal_conditioned': (25 + 3,),
              'partial_global': ((L + 4) ** 2 + 25,)}
    for space in SPACES:
        obs = Observer(space)(grid_map, cell)
        assert obs.shape == shapes[space] and obs.dtype == np.float32
        assert set(np.unique(obs[:-3] if space == 'goal_conditioned' else obs)) <= \
            {0.0, 10.0, 20.0, 30.0}
    goal = Observer('goal_conditioned')(grid_map, cell)[-3:]
    d_row, d_col = np.subtract(grid_map.goal, cell)
    assert goal.tolist() == [d_row, d_col, abs(d_row) + abs(d_col)]


def test_only_global_observations_see_an_obstacle_that_is_out_of_view():
    grid_map = _maps(1)[0]
    clear = grid_map.without_obstacles()
    far = grid_map.start                     # at least 3 cells from the obstacle
    cells, _ = gw.shortest_path(grid_map)
    near = next(c for c in cells if grid_map.obstacle_distance()[c] <= 1)
    same = {space: [np.array_equal(Observer(space)(grid_map, c), Observer(space)(clear, c))
                    for c in (far, near)] for space in SPACES}
    assert same['global'] == [False, False]
    assert same['goal_conditioned'] == [True, False]
    assert same['partial_global'] == [True, False]


def test_the_visual_world_is_100_by_100_images_and_a_local_crop():
    grid_map = _maps(1)[0]
    image = render(grid_map.grid(grid_map.start))
    assert image.shape == (100, 100) and image.dtype == np.uint8
    # walls and obstacles black, the rest of the inner map mostly white
    assert image[1:8, 1:8].max() == 0 and np.median(image[20:80, 20:80]) == 255
    obs = Observer('global', visual=True)(grid_map, grid_map.start)
    assert obs['global'].shape == (1, 100, 100) and obs['local'].shape == (1, 35, 35)
    crop = local_image(image, grid_map.side, grid_map.start, 5)
    assert np.array_equal(obs['local'][0], crop)
    assert (crop[14:21, 14:21] < 255).any(), 'the agent is in the middle of its view'
    goal_obs = Observer('goal_conditioned', visual=True)(grid_map, grid_map.start)
    assert set(goal_obs) == {'local', 'goal'}
    partial = Observer('partial_global', visual=True)(grid_map, grid_map.start)
    clear = render(grid_map.without_obstacles().grid(grid_map.start))
    assert np.array_equal(partial['global'][0], clear) and not np.array_equal(clear, image)


def test_bad_observation_settings_are_refused_by_name():
    with pytest.raises(ValueError, match='goal_conditioned'):
        Observer('egocentric')
    with pytest.raises(ValueError, match='window'):
        Observer('global', window=7)


def test_the_operator_speaks_words_the_translator_turns_into_its_moves():
    translator = Translator(load_action_set('grid'))
    for i, grid_map in enumerate(_maps(12, seed=5)):
        operator = GridOperator(grid_map, seed=i)
        for cell in grid_map.free_cells()[::9]:
            answer = operator.answer(cell)
            if not answer.runs:
                continue
            for say in PHRASINGS:
                text = say(answer.runs)
                assert '_' not in text and '[' not in text     # words, never codes
                got = translator.translate(text)
                assert got.status == 'ok', (text, got.error)
                assert [(s['action'], s['amount']) for s in got.steps] == \
                    [(a, float(n)) for a, n in answer.runs], text


def test_following_the_operator_gets_the_agent_past_the_obstacle():
    for i, grid_map in enumerate(_maps(20, seed=6)):
        operator = GridOperator(grid_map, seed=i)
        cells, _ = gw.shortest_path(grid_map.without_obstacles())
        # ask where the obstacle-free expert would bump into the obstacle
        blocked = grid_map.blocked()
        cell = next(a for a, b in zip(cells, cells[1:]) if blocked[b])
        answer = operator.answer(cell)
        assert answer.case == 'around'
        for action, n in answer.runs:
            for _ in range(n):
                nxt = gw.step(grid_map, cell, action)
                assert nxt != cell, 'the operator never says to walk into the obstacle'
                cell = nxt
        assert operator.past(cell) or cell == grid_map.goal
