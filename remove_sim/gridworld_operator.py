"""
The grid world's scripted operator: the person who answers a help request, in plain words.

It sees the true map (obstacles included), as a person looking at the grid would, and tells the
agent the way along a true shortest path until the agent is past the obstacle, in the grid
action set's words: "go right 2 cells, then down 6, then left 1". Past means the obstacle is out
of the agent's local view and not in the rectangle between the agent and the goal, so every
shortest obstacle-free path the policy may take from there is clear. When the agent is past
already, it says the next two moves. The phrasing varies (seeded); it never hands over action
codes: its words go through the same translator as a person's.
"""

import dataclasses
from typing import List, Tuple

import numpy as np

from remove_sim.gridworld import Cell, GridMap, runs_of, shortest_path

CLEAR_MOVES = 2              # what to say when the way is clear already [cells]

_COMPASS = {'up': 'north', 'right': 'east', 'down': 'south', 'left': 'west'}


@dataclasses.dataclass(frozen=True)
class Answer:
    """
    What the operator said and what it meant (for reports and tests).

    :param text: the instruction in words.
    :param case: ``around`` (the way past the obstacle) or ``clear`` (nothing in the way).
    :param runs: the moves meant, ``[(action, cells)]``, consecutive equal moves joined.
    """

    text: str
    case: str
    runs: Tuple[Tuple[str, int], ...]


def _cells(n: int, unit: str) -> str:
    return f'{n} {unit}' if n == 1 else f'{n} {unit}s'


def _plain(runs) -> str:
    first, *rest = runs
    words = [f'go {first[0]} {_cells(first[1], "cell")}'] + [f'{a} {n}' for a, n in rest]
    return ', then '.join(words)


def _squares(runs) -> str:
    words = [f'{_cells(n, "square")} {"to the " + a if a in ("left", "right") else a}'
             for a, n in runs]
    return 'move ' + ' and then '.join(words)


def _compass(runs) -> str:
    first, *rest = runs
    words = [f'head {_COMPASS[first[0]]} {first[1]}'] + [f'{_COMPASS[a]} {n}' for a, n in rest]
    return ', then '.join(words)


def _terse(runs) -> str:
    return ', '.join(f'{a} {n}' for a, n in runs)


PHRASINGS = (_plain, _squares, _compass, _terse)


class GridOperator:
    """
    Answers the agent's help requests on one map from ground truth.

    :param grid_map: the true map, with its obstacles.
    :param window: the agent's local view ``L'`` [cells]: the operator guides it until the
        obstacle is out of it.
    :param max_runs: most moves of one instruction (the action set's ``max_steps``).
    :param seed: for the choice of phrasing.
    """

    def __init__(self, grid_map: GridMap, window: int = 5, max_runs: int = 20, seed: int = 0):
        self.map = grid_map
        self.view = window // 2
        self.max_runs = max_runs
        self.rng = np.random.default_rng(seed)
        self._obstacle_distance = grid_map.obstacle_distance()

    def past(self, cell: Cell) -> bool:
        """Out of view of every obstacle, and none between ``cell`` and the goal."""
        (r0, c0), (r1, c1) = cell, self.map.goal
        box = self.map.obstacles[min(r0, r1):max(r0, r1) + 1, min(c0, c1):max(c0, c1) + 1]
        return not box.any() and self._obstacle_distance[cell] > self.view

    def answer(self, cell: Cell) -> Answer:
        """Give the instruction for an agent at ``cell`` that asked for help."""
        path, actions = shortest_path(self.map, start=cell)
        if self.past(cell):
            case, actions = 'clear', actions[:CLEAR_MOVES]
        else:
            case = 'around'
            until = next((i for i in range(1, len(path)) if self.past(path[i])), len(path) - 1)
            actions = actions[:until]
        runs: List[Tuple[str, int]] = runs_of(actions)[:self.max_runs]
        if not runs:
            return Answer('', case, ())
        say = PHRASINGS[int(self.rng.integers(len(PHRASINGS)))]
        return Answer(say(runs), case, tuple(runs))
