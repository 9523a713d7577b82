"""
The RE-MOVE loop in the grid world, for many maps at once.

Each tick: observation -> policy (action and epistemic uncertainty) -> the changepoint detector
-> on a request, the scripted operator's words -> the translator -> the steps, executed one
cell a tick -> the detector reset (with its hold-off) and the policy again: move on. The
episodes run in lockstep so the policy sees one batch per tick (a forest of 500 trees costs
the same for one observation as for forty).

Without a translator nobody answers: the requests are still recorded, and the agent carries
on with its own policy (the paper's "without feedback": it gets stuck behind the obstacle).
"""

import dataclasses
from typing import List, Optional, Sequence

import numpy as np

from remove_nav.core.changepoint import ChangepointConfig, OnlineChangepointDetector
from remove_sim.gridworld import ACTIONS, Cell, GridMap, step
from remove_sim.gridworld_operator import GridOperator


@dataclasses.dataclass
class GridHelp:
    """
    One help request and what came of it.

    :param tick: when it was asked [ticks since the start].
    :param cell: where the agent was.
    :param obstacle_distance: Chebyshev distance to the nearest obstacle [cells] (inf: none).
    :param instruction: the operator's words ('' when nobody answered).
    :param status: the translator's status ('' when nobody answered).
    :param steps: the translated steps.
    """

    tick: int
    cell: Cell
    obstacle_distance: float
    instruction: str = ''
    status: str = ''
    steps: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class GridEpisode:
    """
    One episode of the loop.

    :param cells: the agent's cell at each tick, from the start (``ticks + 1`` entries).
    :param epistemic: ``(ticks,)`` the policy's epistemic uncertainty at each tick [nats]
        (computed during feedback too, for the plots; the detector only sees it when the
        policy drives).
    :param modes: per tick ``policy``, ``asked`` or ``feedback``.
    :param obstacle_distance: ``(ticks,)`` Chebyshev distance to the nearest obstacle at each
        tick [cells].
    """

    grid_map: GridMap
    reached: bool
    cells: List[Cell]
    epistemic: np.ndarray
    modes: List[str]
    obstacle_distance: np.ndarray
    helps: List[GridHelp]

    @property
    def ticks(self) -> int:
        return len(self.modes)


class _Run:
    """The state of one episode while the batch runs."""

    def __init__(self, grid_map, changepoint, operator):
        self.map = grid_map
        self.cell = grid_map.start
        self.detector = OnlineChangepointDetector(changepoint) if changepoint else None
        self.operator = operator
        self.distance = grid_map.obstacle_distance()
        self.queue: List[str] = []
        self.cells, self.epistemic, self.modes, self.helps = [self.cell], [], [], []

    @property
    def done(self) -> bool:
        return self.cell == self.map.goal

    def ask(self, tick, translator, max_helps) -> bool:
        """Record a request; True when an answer came that the agent is now carrying out."""
        if len(self.helps) >= max_helps:
            return False
        request = GridHelp(tick, self.cell, float(self.distance[self.cell]))
        self.helps.append(request)
        if translator is None:
            return False
        answer = self.operator.answer(self.cell)
        translation = translator.translate(answer.text)
        request.instruction, request.status = answer.text, translation.status
        request.steps = translation.steps
        if translation.status != 'ok':
            return False
        for s in translation.steps:
            amount = s['amount'] if s['amount'] is not None else \
                translator.action_set[s['action']].default_amount
            self.queue += [s['action']] * int(round(amount))
        return bool(self.queue)

    def finish(self) -> GridEpisode:
        ticks = len(self.modes)
        distance = np.array([self.distance[c] for c in self.cells[:ticks]])
        return GridEpisode(self.map, self.done, self.cells, np.asarray(self.epistemic),
                           self.modes, distance, self.helps)


def run_episodes(maps: Sequence[GridMap], policy, observer,
                 changepoint: Optional[ChangepointConfig] = None, translator=None,
                 max_steps: int = 50, max_helps: int = 5, seed: int = 0) -> List[GridEpisode]:
    """
    Run one episode per map with the RE-MOVE loop, all maps in lockstep.

    :param policy: anything with ``act(observations)`` returning actions and epistemic
        uncertainty per observation (:mod:`remove_nav.core.grid_policies`).
    :param observer: a :class:`~remove_sim.gridworld_observations.Observer`.
    :param changepoint: the detector's settings; None: the policy alone, nobody asks.
    :param translator: a :class:`~remove_nav.core.language.Translator` of the grid action set
        for the operator's words; None: nobody answers (without feedback).
    :param max_steps: ticks before an episode counts as failed (asking and every cell of
        feedback take one tick each).
    :param max_helps: requests per episode at most; later ones are not made.
    :param seed: seeds the operator's phrasing (map i uses ``seed + i``).
    :return: one :class:`GridEpisode` per map, in order.
    """
    runs = [_Run(m, changepoint, GridOperator(m, observer.window, seed=seed + i))
            for i, m in enumerate(maps)]
    for tick in range(max_steps):
        active = [r for r in runs if not r.done]
        if not active:
            break
        decision = policy.act(observer.batch([r.map for r in active], [r.cell for r in active]))
        for r, action, epistemic in zip(active, decision.actions, decision.epistemic):
            r.epistemic.append(float(epistemic))
            if r.queue:
                r.modes.append('feedback')
                r.cell = step(r.map, r.cell, r.queue.pop(0))
                if not r.queue:
                    r.detector.reset(hold_off=True)       # move on
            elif r.detector is not None and r.detector.update(epistemic).help and \
                    r.ask(tick, translator, max_helps):
                r.modes.append('asked')
            else:
                r.modes.append('policy')
                r.cell = step(r.map, r.cell, ACTIONS[int(action)])
            r.cells.append(r.cell)
    return [r.finish() for r in runs]
