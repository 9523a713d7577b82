"""
The RE-MOVE loop in the grid world, for many maps at once.

The Husky's loop and monitor (:class:`~remove_nav.core.loop.RemoveLoop`,
:class:`~remove_nav.core.monitor.HelpMonitor`) with a grid embodiment.

Each tick: observation -> policy (action and epistemic uncertainty) -> the loop -> the
monitor; a request acts from the next tick on, as in the graph. The scripted operator answers
at once, in words, through the translator; the loop carries the steps out one cell a tick and
moves on (the monitor starts afresh with its hold-off). The episodes run in lockstep so the
policy sees one batch per tick (a forest of 500 trees costs the same for one observation as for
forty).

Without a translator nobody answers: the request is recorded and the agent carries on with its
own policy (the paper's "without feedback": it gets stuck behind the obstacle).
"""

import dataclasses
from typing import List, Optional, Sequence, Tuple

import numpy as np

from remove_nav.core.changepoint import ChangepointConfig
from remove_nav.core.executor import FINISHED, normalise_steps, RUNNING, Step
from remove_nav.core.loop import (ControlPeriod, Decision, LoopConfig, NO_POSE, NoMemory,
                                  RemoveLoop)
from remove_nav.core.monitor import HelpMonitor, MonitorConfig
from remove_nav.core.protocol import action_sequence, Mode
from remove_sim.gridworld import ACTIONS, Cell, GridMap, step
from remove_sim.gridworld_operator import GridOperator

GRID_LOOP = LoopConfig(control_hz=1.0, goal_tolerance=0.0, estop_distance=0.0,
                       progress_timeout_s=0.0)
"""The loop in the grid: one tick a second of grid time, the goal cell itself, no stop or
progress watch (a move into a wall stays put)."""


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


@dataclasses.dataclass(frozen=True)
class GridCommand:
    """The step executor's move for this tick (None: stay) and where the sequence stands."""

    move: Optional[str]
    status: str
    reason: str = ''
    step_index: int = 0

    @property
    def done(self) -> bool:
        return self.status != RUNNING

    @property
    def finished(self) -> bool:
        return self.status == FINISHED


class GridStepExecutor:
    """The operator's steps in the grid: each step's cells one move a tick."""

    def __init__(self, action_set):
        self.action_set = action_set
        self.steps: Tuple[Step, ...] = ()
        self.through = frozenset()
        self._queue: List[Tuple[int, str]] = []

    def start(self, steps, through=()) -> Tuple[Step, ...]:
        self.steps = normalise_steps(self.action_set, steps)
        self.through = frozenset(through)
        self._queue = [(i, s.action) for i, s in enumerate(self.steps)
                       for _ in range(int(round(s.amount)))]
        return self.steps

    def cancel(self, reason: str = 'cancelled'):
        self._queue = []

    def update(self, cell, t) -> GridCommand:
        if not self._queue:
            return GridCommand(None, FINISHED)
        index, move = self._queue.pop(0)
        return GridCommand(move, RUNNING if self._queue else FINISHED, '', index)


class GridEmbodiment:
    """
    The grid agent for :class:`~remove_nav.core.loop.RemoveLoop`.

    Cells for poses, moves for commands; the batch runner hands it each tick's decision of the
    policy.
    """

    zero = None

    def __init__(self, action_set):
        self.executor = GridStepExecutor(action_set)
        self.memory = NoMemory()
        self.decision: Optional[Decision] = None

    @staticmethod
    def goal_distance(cell, goal) -> float:
        return float(abs(cell[0] - goal[0]) + abs(cell[1] - goal[1]))

    def decide(self, cell, grid_map, goal, distance) -> Decision:
        return self.decision

    @staticmethod
    def blocked(grid_map, move) -> str:
        return ''

    @staticmethod
    def describe(grid_map, way=None, pose=None, goal=None):
        """Describe nothing: a grid world's cells are not a cost map of a view."""
        return None

    @staticmethod
    def clamp(move):
        return move

    @staticmethod
    def executed(result: GridCommand):
        return result.move


class _Run:
    """One episode while the batch runs."""

    def __init__(self, grid_map, monitor, operator, action_set):
        self.map = grid_map
        self.cell = grid_map.start
        self.body = GridEmbodiment(action_set)
        self.loop = RemoveLoop(self.body, GRID_LOOP)
        self.period = ControlPeriod(self.loop,
                                    HelpMonitor(monitor) if monitor is not None else None)
        self.operator = operator
        self.distance = grid_map.obstacle_distance()
        self.cells, self.epistemic, self.modes, self.helps = [self.cell], [], [], []
        self.period.set_goal(grid_map.goal, 0.0)

    @property
    def done(self) -> bool:
        return self.cell == self.map.goal

    def tick(self, t, action, epistemic, translator, max_helps):
        self.epistemic.append(float(epistemic))
        move = ACTIONS[int(action)]
        self.body.decision = Decision(move, move, float(epistemic))
        executing = self.loop.mode == Mode.EXECUTING_FEEDBACK
        ran = self.period.run(t, self.cell, t, self.map, t, request_pose=NO_POSE,
                              may_ask=len(self.helps) < max_helps)
        tick = ran.tick
        mode = 'feedback' if executing else 'policy'
        if ran.asked:
            mode = 'asked'
            self.ask(int(t), translator)
        self.modes.append(mode)
        if tick.command is not None:
            self.cell = step(self.map, self.cell, tick.command)
        self.cells.append(self.cell)

    def ask(self, t, translator):
        """Have the operator answer at once; nobody answers without a translator."""
        request = GridHelp(t, self.cell, float(self.distance[self.cell]))
        self.helps.append(request)
        if translator is None:
            self.period.resume(t, 'nobody answered: the agent carries on')
            return
        answer = self.operator.answer(self.cell)
        translation = translator.translate(answer.text)
        request.instruction, request.status = answer.text, translation.status
        request.steps = translation.steps
        if translation.status == 'ok' and translation.steps:
            self.period.take(action_sequence(t, 'execute', translation.steps,
                                             instruction=answer.text), t)
        else:
            self.period.resume(t, 'no steps in the answer: the agent carries on')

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
    :param max_steps: ticks before an episode counts as failed (every cell of feedback takes
        one tick).
    :param max_helps: requests per episode at most; later ones are not made.
    :param seed: seeds the operator's phrasing (map i uses ``seed + i``).
    :return: one :class:`GridEpisode` per map, in order.
    """
    from remove_nav.core.actions import load_action_set
    action_set = translator.action_set if translator is not None else load_action_set('grid')
    monitor = MonitorConfig(changepoint=changepoint) if changepoint is not None else None
    runs = [_Run(m, monitor, GridOperator(m, observer.window, seed=seed + i), action_set)
            for i, m in enumerate(maps)]
    for tick in range(max_steps):
        active = [r for r in runs if not r.done]
        if not active:
            break
        decision = policy.act(observer.batch([r.map for r in active], [r.cell for r in active]))
        for r, action, epistemic in zip(active, decision.actions, decision.epistemic):
            r.tick(float(tick), action, epistemic, translator, max_helps)
    return [r.finish() for r in runs]
