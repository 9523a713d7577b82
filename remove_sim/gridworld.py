"""
The paper's discrete grid world (PAPER.md section 5): maps, moves and the Dijkstra expert.

A map is ``(L + 4) x (L + 4)`` cells: the inner ``L x L`` is free, the two rings around it are
wall, so an ``L' x L'`` window (``L' <= 5``) around any inner cell stays on the map. Cell values
are the paper's: 0 free, 10 agent, 20 goal, 30 obstacle or wall. Cells are ``(row, col)`` with
row 0 at the top; the grid action set (``config/actions/grid.yaml``) moves ``dx`` columns right
and ``dy`` rows *up*, so ``up`` is ``row - 1``.

Training maps have no obstacles; test maps put one unseen obstacle, a wall segment, across the
way between start and goal, so that every shortest obstacle-free path runs into it.
"""

import dataclasses
import heapq
from typing import List, Optional, Sequence, Tuple

import numpy as np

FREE, AGENT, GOAL, OBSTACLE = 0, 10, 20, 30
WALL = OBSTACLE
BORDER = 2                   # wall rings around the inner L x L
MIN_SIZE = 5                 # smallest inner side that leaves room for start, obstacle, goal

# (name, d_row, d_col) in the order of config/actions/grid.yaml.
MOVES = (('up', -1, 0), ('right', 0, 1), ('down', 1, 0), ('left', 0, -1))
ACTIONS = tuple(name for name, _, _ in MOVES)
_DELTA = {name: (dr, dc) for name, dr, dc in MOVES}

Cell = Tuple[int, int]


def move(cell: Cell, action: str) -> Cell:
    """Return the cell one ``action`` away (walls not considered)."""
    dr, dc = _DELTA[action]
    return cell[0] + dr, cell[1] + dc


@dataclasses.dataclass(frozen=True)
class GridMap:
    """
    One world: its size, its unseen obstacles, a start and a goal.

    :param size: inner side ``L`` [cells].
    :param obstacles: ``(L + 4, L + 4)`` bool, True on obstacle cells (walls not included).
    :param start: ``(row, col)`` of the agent at the start.
    :param goal: ``(row, col)`` of the goal.
    """

    size: int
    obstacles: np.ndarray
    start: Cell
    goal: Cell

    def __post_init__(self):
        side = self.size + 2 * BORDER
        if self.size < MIN_SIZE:
            raise ValueError(f'the inner side L must be at least {MIN_SIZE}, got {self.size}')
        if self.obstacles.shape != (side, side):
            raise ValueError(f'obstacles must be ({side}, {side}) for L = {self.size}, got '
                             f'{self.obstacles.shape}')
        for name, cell in (('start', self.start), ('goal', self.goal)):
            if not self.inner(cell) or self.obstacles[cell]:
                raise ValueError(f'{name} {cell} must be a free inner cell')

    @property
    def side(self) -> int:
        """``L + 4`` [cells]."""
        return self.size + 2 * BORDER

    def inner(self, cell: Cell) -> bool:
        return BORDER <= cell[0] < BORDER + self.size and BORDER <= cell[1] < BORDER + self.size

    def walls(self) -> np.ndarray:
        """``(L + 4, L + 4)`` bool, True on the wall rings."""
        walls = np.ones((self.side, self.side), dtype=bool)
        walls[BORDER:-BORDER, BORDER:-BORDER] = False
        return walls

    def blocked(self, with_obstacles: bool = True) -> np.ndarray:
        """``(L + 4, L + 4)`` bool: the walls, and the obstacles unless ``with_obstacles``."""
        walls = self.walls()
        return walls | self.obstacles if with_obstacles else walls

    def free_cells(self) -> List[Cell]:
        """Every inner cell that is not an obstacle, row by row."""
        free = ~self.blocked()
        return [(int(r), int(c)) for r, c in zip(*np.nonzero(free))]

    def grid(self, agent: Cell, with_obstacles: bool = True) -> np.ndarray:
        """
        Return the map as the paper's cell values, with the agent and the goal on it.

        :param with_obstacles: False draws the map as it was in training (unseen obstacles
            left out): the global part of the partial-global observation.
        :return: ``(L + 4, L + 4)`` int8 of 0 free, 10 agent, 20 goal, 30 obstacle or wall.
        """
        grid = np.where(self.blocked(with_obstacles), OBSTACLE, FREE).astype(np.int8)
        grid[self.goal] = GOAL
        grid[agent] = AGENT
        return grid

    def without_obstacles(self) -> 'GridMap':
        return dataclasses.replace(self, obstacles=np.zeros_like(self.obstacles))

    def obstacle_distance(self) -> np.ndarray:
        """
        ``(L + 4, L + 4)`` Chebyshev distance [cells] from each cell to the nearest obstacle.

        ``inf`` everywhere on a map without obstacles. A distance of at most 2 means the
        obstacle is inside the agent's 5 x 5 local window.
        """
        rows, cols = np.nonzero(self.obstacles)
        if rows.size == 0:
            return np.full((self.side, self.side), np.inf)
        r, c = np.indices((self.side, self.side))
        d = np.maximum(np.abs(r[..., None] - rows), np.abs(c[..., None] - cols))
        return d.min(axis=-1).astype(np.float64)


def step(grid_map: GridMap, cell: Cell, action: str) -> Cell:
    """Where ``action`` takes an agent at ``cell``: a move into a wall or obstacle stays put."""
    target = move(cell, action)
    return cell if grid_map.blocked()[target] else target


def dijkstra(blocked: np.ndarray, goal: Cell) -> np.ndarray:
    """
    Shortest-path distance [cells] from every cell to ``goal`` over 4-connected free cells.

    Dijkstra with unit move costs, as the paper's expert (with unit costs it visits cells in
    the order a breadth-first search would).

    :param blocked: ``(H, W)`` bool, True where the agent cannot go.
    :return: ``(H, W)`` float64, ``inf`` where the goal cannot be reached.
    """
    distance = np.full(blocked.shape, np.inf)
    distance[goal] = 0.0
    queue = [(0.0, goal)]
    while queue:
        d, cell = heapq.heappop(queue)
        if d > distance[cell]:
            continue
        for _, dr, dc in MOVES:
            nxt = (cell[0] + dr, cell[1] + dc)
            if not (0 <= nxt[0] < blocked.shape[0] and 0 <= nxt[1] < blocked.shape[1]):
                continue
            if blocked[nxt] or d + 1.0 >= distance[nxt]:
                continue
            distance[nxt] = d + 1.0
            heapq.heappush(queue, (d + 1.0, nxt))
    return distance


def optimal_actions(distance: np.ndarray, cell: Cell) -> List[str]:
    """Return the actions that go one cell closer to the goal (several where paths tie)."""
    here = distance[cell]
    return [name for name, dr, dc in MOVES
            if distance[cell[0] + dr, cell[1] + dc] == here - 1.0]


def shortest_path(grid_map: GridMap, start: Optional[Cell] = None, with_obstacles: bool = True,
                  rng: Optional[np.random.Generator] = None) -> Tuple[List[Cell], List[str]]:
    """
    Find a Dijkstra shortest path from ``start`` (default: the map's) to the goal.

    :param rng: breaks ties between equally short moves at random; None takes the first in
        action order, so the path is reproducible.
    :return: ``(cells, actions)``: ``len(cells) == len(actions) + 1``, from start to goal.
    :raises ValueError: when the goal cannot be reached.
    """
    cell = grid_map.start if start is None else start
    distance = dijkstra(grid_map.blocked(with_obstacles), grid_map.goal)
    if not np.isfinite(distance[cell]):
        raise ValueError(f'the goal {grid_map.goal} cannot be reached from {cell}')
    cells, actions = [cell], []
    while cell != grid_map.goal:
        options = optimal_actions(distance, cell)
        action = options[int(rng.integers(len(options)))] if rng is not None else options[0]
        cell = move(cell, action)
        cells.append(cell)
        actions.append(action)
    return cells, actions


def _random_inner_cell(size: int, rng: np.random.Generator) -> Cell:
    r, c = rng.integers(0, size, 2)
    return int(r) + BORDER, int(c) + BORDER


def training_map(size: int, rng: np.random.Generator, min_distance: int = 2) -> GridMap:
    """Make an obstacle-free map with a random start and a random goal ``min_distance`` apart."""
    while True:
        start, goal = _random_inner_cell(size, rng), _random_inner_cell(size, rng)
        if abs(start[0] - goal[0]) + abs(start[1] - goal[1]) >= min_distance:
            side = size + 2 * BORDER
            return GridMap(size, np.zeros((side, side), dtype=bool), start, goal)


def _rotate(cell: Tuple[int, int], size: int, quarter_turns: int) -> Tuple[int, int]:
    r, c = cell
    for _ in range(quarter_turns % 4):
        r, c = c, size - 1 - r
    return r, c


def obstacle_map(size: int, rng: np.random.Generator) -> GridMap:
    """
    Make a map with one unseen obstacle, a wall segment across the way from start to goal.

    Built for a goal below the start, then turned by a random multiple of 90 degrees: start in
    the top rows, goal in the bottom rows at most 2 columns to the side, and a horizontal
    segment half way that covers every column between them plus at least one either side, so
    every obstacle-free shortest path runs into it and the agent must go around. The start is
    at least 3 cells from the segment, so the first steps are far from it.

    :param size: inner side ``L`` [cells], at least 7 so there is room for all of it.
    """
    if size < 7:
        raise ValueError(f'obstacle maps need an inner side L of at least 7, got {size}')
    side = size + 2 * BORDER
    while True:
        start_row = int(rng.integers(0, max(1, size // 5)))
        goal_row = int(rng.integers(size - max(1, size // 5), size))
        bar_row = (start_row + goal_row) // 2 + int(rng.integers(0, 2))
        start_col = int(rng.integers(1, size - 1))
        goal_col = int(np.clip(start_col + rng.integers(-2, 3), 0, size - 1))
        low = max(0, min(start_col, goal_col) - 1 - int(rng.integers(0, 2)))
        high = min(size - 1, max(start_col, goal_col) + 1 + int(rng.integers(0, 2)))
        if high - low + 1 >= size or bar_row - start_row < 3 or goal_row - bar_row < 2:
            continue                   # a segment wall to wall leaves no way round
        turns = int(rng.integers(0, 4))
        inner = np.zeros((size, size), dtype=bool)
        for col in range(low, high + 1):
            inner[_rotate((bar_row, col), size, turns)] = True
        obstacles = np.zeros((side, side), dtype=bool)
        obstacles[BORDER:-BORDER, BORDER:-BORDER] = inner
        start = tuple(v + BORDER for v in _rotate((start_row, start_col), size, turns))
        goal = tuple(v + BORDER for v in _rotate((goal_row, goal_col), size, turns))
        grid_map = GridMap(size, obstacles, start, goal)
        if np.isfinite(dijkstra(grid_map.blocked(), goal)[start]):
            return grid_map


@dataclasses.dataclass(frozen=True)
class Demonstrations:
    """
    Expert state-action pairs from obstacle-free maps.

    :param maps: the map of each state (start = where the episode began).
    :param cells: the agent's cell in each state.
    :param actions: ``(N,)`` int64, index into :data:`ACTIONS` of the expert's move.
    :param episodes: ``(N,)`` int64 episode of each pair.
    """

    maps: Tuple[GridMap, ...]
    cells: Tuple[Cell, ...]
    actions: np.ndarray
    episodes: np.ndarray

    def __len__(self) -> int:
        return len(self.cells)


def demonstrations(size: int, episodes: int, rng: np.random.Generator,
                   random_ties: bool = False) -> Demonstrations:
    """
    Drive ``episodes`` obstacle-free maps with the Dijkstra expert, random start to goal.

    :param random_ties: break ties between equally short moves at random (the data then says
        that two moves are right where the goal is diagonal); False takes the first in action
        order (up, right, down, left), so the expert is a function of the state.
    """
    maps, cells, actions, ids = [], [], [], []
    for episode in range(episodes):
        grid_map = training_map(size, rng)
        path, moves = shortest_path(grid_map, rng=rng if random_ties else None)
        for cell, action in zip(path[:-1], moves):
            maps.append(grid_map)
            cells.append(cell)
            actions.append(ACTIONS.index(action))
            ids.append(episode)
    return Demonstrations(tuple(maps), tuple(cells), np.asarray(actions, dtype=np.int64),
                          np.asarray(ids, dtype=np.int64))


def runs_of(actions: Sequence[str]) -> List[Tuple[str, int]]:
    """Consecutive equal moves joined: ``[up, up, right]`` -> ``[(up, 2), (right, 1)]``."""
    runs: List[Tuple[str, int]] = []
    for action in actions:
        if runs and runs[-1][0] == action:
            runs[-1] = (action, runs[-1][1] + 1)
        else:
            runs.append((action, 1))
    return runs
