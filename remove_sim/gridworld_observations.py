"""
What the grid-world policies see: the paper's three observation spaces, discrete and visual.

- ``global``: the whole map (PAPER.md section 5: the flattened grid). Visual: the 100 x 100
  image of the map plus the local image, the two CNN branches of the paper.
- ``goal_conditioned``: the ``L' x L'`` window around the agent plus the goal's offset and
  distance. Visual: the local image plus the same goal vector.
- ``partial_global``: the map as known from training (unseen obstacles left out) plus the local
  window, which does show them. Visual: the image of that map plus the local image.

Discrete observations are flat float32 vectors of the paper's cell values (0, 10, 20, 30).
Visual observations are dicts of uint8 grey images (``global`` ``(1, 100, 100)``, ``local``
``(1, 7 L', 7 L')``) and the float32 ``goal`` vector, batched by :func:`stack`.
"""

from typing import Dict, Sequence, Union

import numpy as np

from remove_sim.gridworld import AGENT, BORDER, Cell, GOAL, GridMap, OBSTACLE

SPACES = ('global', 'goal_conditioned', 'partial_global')
IMAGE_PX = 100
CELL_PX = 7                  # 14 cells (L = 10) x 7 px = 98 px, centred in 100 px

# Grey levels of the rendering: what a camera looking down on the grid would show.
_WHITE, _BLACK, _AGENT_GREY, _GOAL_GREY = 255, 0, 70, 140

Observation = Union[np.ndarray, Dict[str, np.ndarray]]


def _check_space(space: str):
    if space not in SPACES:
        raise ValueError(f'observation space must be one of {SPACES}, got {space!r}')


def local_window(grid: np.ndarray, cell: Cell, window: int) -> np.ndarray:
    """Return the ``window x window`` cells centred on ``cell`` (``window`` odd, at most 5)."""
    half = window // 2
    return grid[cell[0] - half:cell[0] + half + 1, cell[1] - half:cell[1] + half + 1]


def goal_vector(grid_map: GridMap, cell: Cell) -> np.ndarray:
    """
    Return the goal's offset and distance from ``cell``.

    :return: ``(3,)`` float32: rows and columns to the goal (down and right positive) and the
        Manhattan distance [cells].
    """
    d_row, d_col = grid_map.goal[0] - cell[0], grid_map.goal[1] - cell[1]
    return np.array([d_row, d_col, abs(d_row) + abs(d_col)], dtype=np.float32)


def _agent_mask() -> np.ndarray:
    r, c = np.indices((CELL_PX, CELL_PX)) - (CELL_PX - 1) / 2.0
    return r * r + c * c <= (CELL_PX / 2.0 - 0.5) ** 2


def _goal_mask() -> np.ndarray:
    mask = np.zeros((CELL_PX, CELL_PX), dtype=bool)
    mask[[0, -1], :] = mask[:, [0, -1]] = True        # a hollow square
    mask[CELL_PX // 2, :] = mask[:, CELL_PX // 2] = True
    return mask


_AGENT_MASK, _GOAL_MASK = _agent_mask(), _goal_mask()


def render(grid: np.ndarray) -> np.ndarray:
    """
    Draw the grid as a 100 x 100 grey image, 7 px per cell (the 14 x 14 map of L = 10).

    Free cells are white, walls and obstacles black, the agent a dark disc, the goal a grey
    crossed square.

    :param grid: ``(S, S)`` cell values, ``7 S <= 100``.
    :return: ``(100, 100)`` uint8.
    """
    side = grid.shape[0]
    if side * CELL_PX > IMAGE_PX:
        raise ValueError(f'a {side} x {side} grid does not fit {IMAGE_PX} px at {CELL_PX} px '
                         f'per cell (largest L is {IMAGE_PX // CELL_PX - 2 * BORDER})')
    cells = np.where(grid == OBSTACLE, _BLACK, _WHITE).astype(np.uint8)
    big = np.kron(cells, np.ones((CELL_PX, CELL_PX), dtype=np.uint8))
    for value, mask, grey in ((AGENT, _AGENT_MASK, _AGENT_GREY), (GOAL, _GOAL_MASK, _GOAL_GREY)):
        for r, c in zip(*np.nonzero(grid == value)):
            block = big[r * CELL_PX:(r + 1) * CELL_PX, c * CELL_PX:(c + 1) * CELL_PX]
            block[mask] = grey
    image = np.full((IMAGE_PX, IMAGE_PX), _WHITE, dtype=np.uint8)
    offset = (IMAGE_PX - side * CELL_PX) // 2
    image[offset:offset + big.shape[0], offset:offset + big.shape[1]] = big
    return image


def local_image(image: np.ndarray, side: int, cell: Cell, window: int) -> np.ndarray:
    """
    Cut the ``window x window`` cells around ``cell`` out of a :func:`render`.

    :param side: the rendered grid's side [cells].
    :return: ``(7 window, 7 window)`` uint8.
    """
    offset = (IMAGE_PX - side * CELL_PX) // 2
    half = window // 2
    top = offset + (cell[0] - half) * CELL_PX
    left = offset + (cell[1] - half) * CELL_PX
    return image[top:top + window * CELL_PX, left:left + window * CELL_PX]


class Observer:
    """
    Builds one observation space's observations of a world.

    :param space: one of :data:`SPACES`.
    :param visual: images for the CNN policies instead of cell vectors for the forests.
    :param window: ``L'``, the side of the local window [cells], odd, 1 to 5 (the walls are
        two cells thick, so a window of 5 stays on the map).
    """

    def __init__(self, space: str, visual: bool = False, window: int = 5):
        _check_space(space)
        if window not in (1, 3, 5):
            raise ValueError(f"window L' must be 1, 3 or 5 cells, got {window!r}")
        self.space, self.visual, self.window = space, visual, window

    def __call__(self, grid_map: GridMap, cell: Cell) -> Observation:
        grid = grid_map.grid(cell)
        if self.visual:
            return self._visual(grid_map, grid, cell)
        local = local_window(grid, cell, self.window).ravel()
        if self.space == 'global':
            features = [grid.ravel()]
        elif self.space == 'goal_conditioned':
            features = [local, goal_vector(grid_map, cell)]
        else:
            features = [grid_map.grid(cell, with_obstacles=False).ravel(), local]
        return np.concatenate(features).astype(np.float32)

    def _visual(self, grid_map: GridMap, grid: np.ndarray, cell: Cell) -> Observation:
        image = render(grid)
        local = local_image(image, grid.shape[0], cell, self.window)[None]
        if self.space == 'goal_conditioned':
            return {'local': local, 'goal': goal_vector(grid_map, cell)}
        if self.space == 'partial_global':
            image = render(grid_map.grid(cell, with_obstacles=False))
        return {'global': image[None], 'local': local}

    def batch(self, grid_maps: Sequence[GridMap], cells: Sequence[Cell]) -> Observation:
        """Observe many states, stacked along a first axis."""
        return stack([self(m, c) for m, c in zip(grid_maps, cells)])


def stack(observations: Sequence[Observation]) -> Observation:
    """Stack vectors into ``(N, F)``, or dicts of arrays key by key into ``(N, ...)``."""
    if not observations:
        raise ValueError('nothing to stack')
    if isinstance(observations[0], dict):
        return {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    return np.stack(observations)


def select(observations: Observation, index) -> Observation:
    """Take rows ``index`` of a stacked batch (vector or dict)."""
    if isinstance(observations, dict):
        return {k: v[index] for k, v in observations.items()}
    return observations[index]
