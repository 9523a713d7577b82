"""
The described operator: a simulated person who knows only what the robot says.

The ground-truth operator (:class:`~remove_sim.husky_operator.ScriptedOperator`) looks at the
scenario as a person standing beside the robot would. This one reads a help request as a
person at a remote terminal does: the ``view`` of ``remove/help_request/v2``, no more than its
``description`` says in words (each obstacle group's distance from the front bumper, its left
and right edges, where it runs out of view; the gaps; where the goal is), at the sentence's
precision (0.1 m, at most four of each), the request's reason, and its own earlier answers.
Never the world or the pose.

What it makes of that, as a careful person would, in this order:

- each obstacle is a block from its near side to the end of the view (nobody said how deep it
  is) between the edges given, ``BEYOND`` further where the robot says it goes on;
- the straight way to the goal clear by ``WAY_ON_ROOM``: face the goal and go on;
- a gap it was told of within ``GAP_WITHIN_DEG`` of the heading: through it;
- else the least turn and drive (0.5 to ``MAX_TOLD`` m) that keep the chassis
  ``DRIVE_CLEARANCE`` from every block and after which the way on, driven as the policy drives
  (:func:`~remove_sim.husky_operator.goal_seeker`), keeps ``WAY_ON_ROOM``; after sending the
  robot round one side it keeps to that side while the robot asks about the same thing;
- the way closed across the whole view (something goes on beyond it on both sides, no gap,
  no clear move): it sees no way round and takes the wall for what the robot's laser cannot
  tell from one, a cloth or a curtain on the way it sent the robot: "drive through it", facing
  the goal, when the monitor stopped the robot at a distance or once it has looked along it;
  at an emergency stop it first has the robot look along it (90 degrees, 2 m). That is its
  one guess (``case`` ``through``); the robot drives through at its slow speed;
- else the move whose way on stays clear longest, then round an end it was told of, then
  back up.

Its words are turns and metres through the translator, as the ground-truth operator's.
"""

import dataclasses
import math
from typing import List, Optional, Sequence, Tuple

from remove_nav.core import husky
from remove_nav.core.protocol import UNCERTAINTY_ROSE
from remove_nav.core.view import GAP_MARGIN
from remove_sim.husky_operator import Answer, goal_seeker, HORIZON, MAX_TOLD, \
    PASS_CLEARANCE, Phrases

SAID = 4
"""Obstacles and gaps a description names (``remove_nav.core.view``): the rest is unsaid."""
PRECISION = 0.1
"""What the description's sentences round distances to [m]."""
SAME_THING_S = 30.0
"""Requests closer together than this are about the same thing [s]: keep to the side."""
BEYOND = 1.0
"""How far it takes something to go on beyond the view where the robot says it does [m]."""
WAY_ON_ROOM = PASS_CLEARANCE + PRECISION
"""Room the way on must leave: the pass clearance and the description's rounding [m]."""
DRIVE_CLEARANCE = husky.HALF_WIDTH + GAP_MARGIN
"""The chassis's centre to a block on a drive it says [m]: what a gap it was told of leaves."""
THROUGH_WITHIN_DEG = 60.0
"""It faces the goal before pushing through when the goal is this near the heading [deg]."""
GAP_WITHIN_DEG = 45.0
"""A gap this near the heading is the way it sends the robot, before going round [deg]."""
_STEP = 0.05     # [m] between the points a drive is checked at


@dataclasses.dataclass(frozen=True)
class Block:
    """What the operator takes an obstacle for, in the robot's frame when it asked [m]."""

    near: float
    far: float
    right: float
    left: float

    def distance(self, x: float, y: float) -> float:
        """Return the distance from ``(x, y)`` to the block (0 inside)."""
        dx = max(self.near - x, 0.0, x - self.far)
        dy = max(self.right - y, 0.0, y - self.left)
        return math.hypot(dx, dy)


def _said(value) -> float:
    return PRECISION * round(float(value) / PRECISION)


def blocks_of(view: dict, half_length: float = husky.HALF_LENGTH) -> Tuple[List[Block], float]:
    """
    Return the blocks a description's obstacles stand for, and where the view ends ahead.

    :param view: a help request's ``view`` object.
    :param half_length: ``base_link`` to the front bumper [m] (distances are from it).
    :return: ``(blocks, far)``: ``far`` is the end of the view ahead, from ``base_link`` [m].
    """
    far = _said(view['ends']['ahead']) + half_length
    blocks = []
    for ob in view['obstacles'][:SAID]:
        distance = _said(ob['distance'])
        # "Beside me": from the chassis's middle on (the description counts only cells ahead).
        near = distance + half_length if distance >= PRECISION / 2 else 0.0
        out = ob.get('out_of_view', ())
        # What goes on beyond the view, it takes to go on for a while.
        blocks.append(Block(near, far + BEYOND if 'ahead' in out else far,
                            _said(ob['right']) - (BEYOND if 'right' in out else 0.0),
                            _said(ob['left']) + (BEYOND if 'left' in out else 0.0)))
    return blocks, far


def closed_across(view: dict) -> bool:
    """Tell whether something in view goes on beyond it on the left and something on the right."""
    sides = {side for ob in view['obstacles'][:SAID] for side in ob.get('out_of_view', ())}
    return {'left', 'right'} <= sides


class DescribedOperator:
    """
    Answers help requests from what the robot says it sees (see the module docstring).

    :param seed: for the choice of wording.
    """

    def __init__(self, seed: int = 0):
        self.phrases = Phrases(seed)
        self._side = 0                    # +1 left, -1 right: where it sent the robot last
        self._last: Optional[Answer] = None
        self._last_t: Optional[float] = None

    def reply(self, request: dict, pose=None) -> Answer:
        """
        Answer a help request from its ``view`` alone.

        :param request: the help request's payload (``view``, ``reason``, ``stamp``).
        :param pose: not used (a remote person does not know it); for the common signature.
        """
        t = _stamp_s(request.get('stamp'))
        if self._last_t is None or t is None or t - self._last_t > SAME_THING_S:
            self._side, self._last = 0, None
        self._last_t = t
        answer = self._answer(request)
        if answer.turn_deg:
            self._side = 1 if answer.turn_deg > 0 else -1
        self._last = answer
        return answer

    def _answer(self, request: dict) -> Answer:
        view = request.get('view')
        if not isinstance(view, dict):
            # A robot that says nothing of what it sees: on, carefully (its stop guards it).
            return self._go(0.0, 1.0, 'clear')
        blocks, far = blocks_of(view)
        goal = goal_of(view)
        bearing = math.degrees(math.atan2(goal[1], goal[0]))
        if _segment_room((0.0, 0.0), goal, blocks) >= WAY_ON_ROOM:
            return self._go(bearing, min(MAX_TOLD, Phrases.metres(math.hypot(*goal))), 'clear')
        tried = self._last.case if self._last is not None else ''
        partial = None
        move = self._gap(view, blocks, within_deg=GAP_WITHIN_DEG)
        if move is None:
            move, partial = self._move(blocks, goal)
        if move is not None:
            return self._go(*move)
        if closed_across(view):
            if request.get('reason') == UNCERTAINTY_ROSE or tried == 'look':
                # Seen across the whole way from where it stopped, or still so once it looked
                # along it: no way round it can see; it takes it for a cloth.
                # Toward the goal: where a way through is, if any.
                turn = bearing if abs(bearing) <= THROUGH_WITHIN_DEG else 0.0
                go = self.phrases.say(f'drive through it for {MAX_TOLD:g} m',
                                      f'push through it, {MAX_TOLD:g} m',
                                      f'go straight through it, about {MAX_TOLD:g} meters')
                return Answer(self.phrases.then(self.phrases.turn(turn), go), 'through', '',
                              MAX_TOLD, turn)
            # Stopped at it: first look along it, to the side it went before (else left).
            return self._go(90.0 * (self._side or 1), MAX_TOLD, 'look')
        if partial is not None and tried != 'turn':
            return self._go(*partial)
        end = self._round_end(view, blocks)
        if end is not None:
            return self._go(*end)
        return Answer(self.phrases.say('back up 1 m', 'reverse 1 meter'), 'back', '', 1.0)

    def _go(self, degrees: float, metres: float, case: str) -> Answer:
        """Return a turn of ``degrees`` and a drive of ``metres`` in words."""
        if degrees:
            go = self.phrases.say(f'go forward {metres:g} m', f'drive {metres:g} meters forward',
                                  f'go ahead {metres:g} m')
        else:
            go = self.phrases.say(f'go straight ahead {metres:g} meters',
                                  f'carry on straight ahead, {metres:g} m',
                                  f'keep going forward about {metres:g} meters')
        return Answer(self.phrases.then(self.phrases.turn(float(degrees)), go), case, '',
                      metres, float(degrees))

    def _move(self, blocks: Sequence[Block], goal):
        """
        Return the least said clear move and, failing one, the best move that is not.

        Each as ``(degrees, metres, case)``, or None. Clear: the drive keeps
        ``DRIVE_CLEARANCE`` from every block, and the way on after it, driven as the policy
        drives (toward ``goal``), ``WAY_ON_ROOM`` for ``HORIZON`` metres (case ``around``).
        Not: the move whose way on stays clear longest (case ``turn``). A move to the other
        side than the last one costs as much as 45 degrees more.
        """
        best = partial = None
        for degrees in range(-90, 91, 5):
            heading = math.radians(degrees)
            side = (degrees > 0) - (degrees < 0)
            switched = bool(self._side and side and side != self._side)
            for metres in (0.5, 1.0, 1.5, MAX_TOLD):
                end = (metres * math.cos(heading), metres * math.sin(heading))
                if not _drive_clear(end, blocks):
                    break
                cost = abs(degrees) / 45.0 + metres / MAX_TOLD + float(switched)
                clear = _way_on_clear(end, heading, goal, blocks)
                if clear < HORIZON:
                    if partial is None or (-clear, cost) < partial[0]:
                        partial = ((-clear, cost), degrees, metres)
                    continue
                if best is None or cost < best[0]:
                    best = (cost, degrees, metres)
                break
        return (None if best is None else (best[1], best[2], 'around'),
                None if partial is None or partial[0][0] >= 0 else
                (partial[1], partial[2], 'turn'))

    def _round_end(self, view: dict, blocks: Sequence[Block]):
        """
        Return ``(degrees, metres, 'end')`` toward the nearer end in view of what is ahead.

        Aimed beside the end with ``WAY_ON_ROOM`` to spare, at the near side's distance (the
        side it went before when the two are alike); None when neither end is in view.
        """
        said = view['obstacles'][:SAID]
        if not said or not blocks:
            return None
        near = max(min(block.near for block in blocks), 0.5)
        ends = []
        if not any('left' in ob.get('out_of_view', ()) for ob in said):
            ends.append(max(block.left for block in blocks) + WAY_ON_ROOM)
        if not any('right' in ob.get('out_of_view', ()) for ob in said):
            ends.append(min(block.right for block in blocks) - WAY_ON_ROOM)
        if not ends:
            return None
        y = min(ends, key=lambda e: abs(e) - (0.5 if self._side * e > 0 else 0.0))
        degrees = max(-90.0, min(90.0, 5.0 * round(math.degrees(math.atan2(y, near)) / 5.0)))
        return degrees, Phrases.metres(math.hypot(near, y)), 'end'

    @staticmethod
    def _gap(view: dict, blocks: Sequence[Block], within_deg: float = 90.0):
        """
        Return ``(degrees, metres, 'gap')`` through the gap nearest the heading, or None.

        The drive goes half a chassis beyond the gap's middle, at most ``MAX_TOLD``, and only
        gaps within ``within_deg`` of the heading whose drive is clear count.
        """
        gaps = [g for g in (view.get('gaps') or [])[:SAID] if abs(g['bearing']) <= within_deg]
        for gap in sorted(gaps, key=lambda g: abs(g['bearing'])):
            bearing = math.radians(round(gap['bearing']))
            reach = (_said(gap['distance']) + husky.HALF_LENGTH) / max(math.cos(bearing), 0.2)
            metres = Phrases.metres(reach + husky.HALF_LENGTH)
            if _drive_clear((metres * math.cos(bearing), metres * math.sin(bearing)), blocks):
                return float(round(gap['bearing'])), metres, 'gap'
        return None


def _drive_clear(end, blocks: Sequence[Block]) -> bool:
    """
    Tell whether the chassis's centre stays ``DRIVE_CLEARANCE`` from every block on the drive.

    A robot that stopped closer than that to a block may move off on a drive that never takes
    it closer.
    """
    length = math.hypot(*end)
    n = max(2, int(length / _STEP) + 1)
    for block in blocks:
        allowed = min(DRIVE_CLEARANCE, block.distance(0.0, 0.0) - 1e-6)
        for i in range(n):
            s = i / (n - 1)
            if block.distance(s * end[0], s * end[1]) < allowed:
                return False
    return True


def _segment_room(start, end, blocks: Sequence[Block]) -> float:
    """Return the least room from the straight way ``start`` -> ``end`` (``HORIZON`` of it)."""
    length = math.hypot(end[0] - start[0], end[1] - start[1])
    room = math.inf
    for i in range(max(2, int(min(length, HORIZON) / _STEP) + 1)):
        s = min(1.0, i * _STEP / max(length, 1e-9))
        x, y = start[0] + s * (end[0] - start[0]), start[1] + s * (end[1] - start[1])
        room = min([room] + [block.distance(x, y) for block in blocks])
    return room


def _way_on_clear(start, heading: float, goal, blocks: Sequence[Block]) -> float:
    """
    Return how far the way on from ``start`` keeps ``WAY_ON_ROOM``, driven as the policy would.

    A goal seeker from ``start`` (facing ``heading``, at rest) that turns toward ``goal`` at
    the rates of the Husky's actions, under its accelerations (as the ground-truth operator
    drives the way on); ``HORIZON`` [m] when it stays clear that far or to the goal.
    """
    travelled = 0.0
    for x, y, travelled, done in goal_seeker(start, heading, goal):
        if done:
            return HORIZON
        if min((block.distance(x, y) for block in blocks), default=math.inf) < WAY_ON_ROOM:
            return travelled
    return travelled


def goal_of(view: dict, unknown_m: float = 10.0) -> Tuple[float, float]:
    """
    Return where the robot said its goal is, ``(x, y)`` in its frame [m], as said.

    Without one, ``unknown_m`` straight ahead: the policy was driving toward it.
    """
    goal = view.get('goal')
    if not isinstance(goal, dict):
        return unknown_m, 0.0
    distance, bearing = _said(goal['distance']), math.radians(round(goal['bearing']))
    return distance * math.cos(bearing), distance * math.sin(bearing)


def _stamp_s(stamp) -> Optional[float]:
    """Return a request's stamp [s], or None when it has none."""
    return float(stamp) if isinstance(stamp, (int, float)) else None
