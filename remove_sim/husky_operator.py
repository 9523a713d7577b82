"""
The scripted operator: stands in for the person in the loop, answering help requests in words.

It looks at the scenario's ground truth around the robot, the way a person standing there
would, and answers about the obstacle the robot asked about, briefly, as a person does: one or
two clauses and at most 2 m of driving (``MAX_TOLD``), varied and seeded. Through a pliable
obstacle: "drive through the table cloth, 2 m"; past a solid one: a turn and a short drive to
where the way on to the goal is clear ("turn right 40 degrees, then go forward 1.5 m"), the
policy drives the rest; on when the way is clear. It never sends action codes: its words go
through the same translator as a person's.
"""

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from remove_sim.scenario import Obstacle

ROBOT_CLEARANCE = 0.55     # [m] robot centre to an obstacle's outline: half-width + 0.2
# [m] the same for the way on, which the policy drives: what the emergency stop keeps
# (inflation 0.35 + 0.14 m), and a margin; up to ROOMY_CLEARANCE, more room is better.
PASS_CLEARANCE = 0.6
ROOMY_CLEARANCE = 1.25
MAX_TOLD = 2.0             # [m] the most driving one answer asks for
HORIZON = 5.0              # [m] how far ahead the operator deals with what is in the way
REPLY_DELAY_S = 1.0        # [s] the time it takes to answer


def _wrap_deg(angle):
    return (angle + 180.0) % 360.0 - 180.0


def _round(value, step):
    return step * round(value / step)


def goal_seeker(start, heading: float, goal, dt: float = 0.1, steps: int = 300):
    """
    Yield ``(x, y, travelled, done)`` along the way a goal seeker drives from ``start``.

    Driven as the policy drives: from rest facing ``heading`` [rad], it turns toward ``goal`` at
    the rates of the Husky's actions, under its accelerations, for ``steps`` periods of ``dt``
    [s] at most; ``done`` (the last point) when it has driven ``HORIZON`` or is at the goal.
    """
    gx, gy = goal
    (x, y), h = start, heading
    v = omega = travelled = 0.0
    for _ in range(steps):
        if travelled >= HORIZON or math.hypot(gx - x, gy - y) < 0.5:
            yield x, y, travelled, True
            return
        yield x, y, travelled, False
        bearing = math.atan2(gy - y, gx - x)
        error = math.atan2(math.sin(bearing - h), math.cos(bearing - h))
        target_omega = max(-0.5, min(0.5, error))
        target_v = 0.8 if abs(error) < 0.2 else 0.6 if abs(error) < 1.0 else 0.0
        v += max(-dt, min(dt, target_v - v))
        omega += max(-dt, min(dt, target_omega - omega))
        x, y, h = x + v * dt * math.cos(h), y + v * dt * math.sin(h), h + omega * dt
        travelled += v * dt


class ReplySchedule:
    """
    When the simulated person answers: ``delay_s`` after hearing a request, each request once.

    The policy re-publishes a request while it waits, with the original stamp: each stamp is
    answered once (and a copy of one never heard, when the person started late, too). The
    scripted operator node and the in-process runner both keep time with this.

    :param delay_s: the time it takes to answer [s].
    """

    def __init__(self, delay_s: float):
        self.delay_s = float(delay_s)
        self._heard = set()
        self._due: Optional[float] = None

    def hear(self, request: dict, t: float) -> bool:
        """Hear a help request at ``t`` [s]; False when it was heard before."""
        key = request.get('stamp')
        if key in self._heard:
            return False
        self._heard.add(key)
        self._due = t + self.delay_s
        return True

    def due(self, t: float) -> bool:
        """Tell whether the answer is due: True once, at the first ``t`` [s] when it is."""
        # Times come from stamps of whole nanoseconds: compare with a margin.
        if self._due is None or t + 1e-6 < self._due:
            return False
        self._due = None
        return True


class Phrases:
    """
    How the simulated person puts things: varied wording, seeded, rounded as people round.

    :param seed: for the choice of wording.
    """

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def say(self, *options) -> str:
        """Return one of ``options``."""
        return options[int(self.rng.integers(len(options)))]

    def turn(self, degrees: float) -> str:
        """Return a turn by ``degrees`` (+ = left) in words, rounded; '' for under 2 degrees."""
        degrees = _round(degrees, 5 if abs(degrees) > 20 else 1)
        if abs(degrees) < 2:
            return ''
        side = 'left' if degrees > 0 else 'right'
        return self.say(f'turn {side} {abs(degrees):.0f} degrees',
                        f'rotate {abs(degrees):.0f} degrees to the {side}',
                        f'turn {abs(degrees):.0f} degrees {side}')

    @staticmethod
    def metres(d: float) -> float:
        """Return a drive of ``d`` metres as said: to half a metre, 0.5 to ``MAX_TOLD``."""
        return max(0.5, min(MAX_TOLD, _round(d, 0.5)))

    @staticmethod
    def then(turn: str, go: str) -> str:
        """Return a turn (maybe none) and then a drive, in one instruction."""
        return f'{turn}, then {go}' if turn else go


@dataclasses.dataclass
class Answer:
    """What the operator says and why (for reports and tests)."""

    text: str
    case: str                  # 'through', 'around', 'clear', 'turn'
    obstacle: str = ''
    told_m: float = 0.0        # metres of driving the words ask for
    turn_deg: float = 0.0      # the turn said first [degrees, + = left]
    # What the person says when the robot cannot work out grounded words ("I see no clear
    # way round it"): the same answer in turns and metres. Empty for metric answers.
    fallback: str = ''


class ScriptedOperator:
    """
    Answers help requests from ground truth.

    :param obstacles: the concrete scenario's obstacles.
    :param goal: ``(x, y)`` [m].
    :param seed: for the choice of phrasing.
    :param phrasing: ``metric`` (turns and metres, always) or ``grounded``: at an obstacle the
        person names it and a side and leaves the distances to the robot ("go around the crate
        on the left", "it's just a cloth, drive through it"), as people do; the metric words
        only when the robot says it cannot work them out.
    """

    PHRASINGS = ('metric', 'grounded')

    def __init__(self, obstacles: Sequence[Obstacle], goal, seed: int = 0,
                 phrasing: str = 'metric'):
        if phrasing not in self.PHRASINGS:
            raise ValueError(f'phrasing must be one of {self.PHRASINGS}, got {phrasing!r}')
        self.obstacles = tuple(obstacles)
        self.goal = (float(goal[0]), float(goal[1]))
        self.phrases = Phrases(seed)
        self.phrasing = phrasing

    def _blocked(self, a, b, clearance=ROBOT_CLEARANCE, solid_only=True) -> Optional[Obstacle]:
        """
        Return the first obstacle within ``clearance`` of segment a->b (None: clear).

        A robot that stopped closer than that to something may still move off along a segment
        that never takes it closer.
        """
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(2, int(length / 0.1) + 1)
        obstacles = [ob for ob in self.obstacles if ob.solid or not solid_only]
        allowed = [min(clearance, ob.distance_to(*a) - 1e-6) for ob in obstacles]
        for s in np.linspace(0.0, 1.0, n):
            x, y = a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])
            for ob, limit in zip(obstacles, allowed):
                if ob.distance_to(x, y) < limit:
                    return ob
        return None

    def _first_in_way(self, pose):
        """Find the first obstacle on the straight way to the goal, and the distance to it."""
        x, y, _ = pose
        gx, gy = self.goal
        length = math.hypot(gx - x, gy - y)
        for s in np.arange(0.0, length, 0.1):
            px, py = x + s * (gx - x) / length, y + s * (gy - y) / length
            for ob in self.obstacles:
                if ob.distance_to(px, py) < ROBOT_CLEARANCE and ob.distance_to(x, y) > 0.05:
                    return ob, s
        return None, length

    def reply(self, request: dict, pose) -> Answer:
        """Answer a help request from a robot at ``pose``: from ground truth, the pose only."""
        return self.answer(pose)

    def answer(self, pose) -> Answer:
        """Give the instruction for a robot at ``pose`` ``(x, y, yaw)`` [m, m, rad] that asked."""
        x, y, yaw = pose
        gx, gy = self.goal
        to_goal = math.degrees(math.atan2(gy - y, gx - x) - yaw)
        face_goal = self.phrases.turn(_wrap_deg(to_goal))
        obstacle, distance = self._first_in_way(pose)
        name = (obstacle.name or obstacle.shape).replace('_', ' ') if obstacle else ''
        if obstacle is None or distance > HORIZON:
            metres = self.phrases.metres(min(distance - 1.5, MAX_TOLD) if obstacle is not None
                                         else distance)
            go = self.phrases.say(f'go straight ahead {metres:g} meters',
                                  f'carry on straight ahead, {metres:g} m',
                                  f'keep going forward about {metres:g} meters')
            return Answer(self.phrases.then(face_goal, go), 'clear', name, metres)
        answer = self._through(pose, name) if not obstacle.solid else \
            self._around(pose, obstacle, name)
        return self._grounded(answer, pose, obstacle) if self.phrasing == 'grounded' else answer

    def _grounded(self, answer: Answer, pose, obstacle) -> Answer:
        """Put the answer in words about the obstacle, the metric one kept as the fallback."""
        name = answer.obstacle
        if answer.case == 'through':
            # Facing a way through first when the metric answer turns.
            turn, _, _ = answer.text.rpartition(', then ')
            go = self.phrases.say('drive through it', f"it's just a {name}, drive through it",
                                  f'push through the {name}', f'go through the {name}, it is soft')
            return dataclasses.replace(answer, text=self.phrases.then(turn, go), told_m=0.0,
                                       fallback=answer.text)
        if answer.case != 'around':
            return answer
        # The side the metric answer turns to; straight on, the side the obstacle leaves.
        x, y, yaw = pose
        bearing = math.atan2(obstacle.y - y, obstacle.x - x) - yaw
        side = 'left' if answer.turn_deg > 0 else 'right' if answer.turn_deg < 0 else \
            'left' if math.sin(bearing) < 0 else 'right'
        other = 'right' if side == 'left' else 'left'
        text = self.phrases.say(f'go around the {name} on the {side}', f'pass it on the {side}',
                                f'keep the {name} on your {other}',
                                f'go past the {name} on the {side}')
        return dataclasses.replace(answer, text=text, told_m=0.0, fallback=answer.text)

    def _through(self, pose, name) -> Answer:
        """Through a pliable obstacle: face a way through it clear of anything solid, drive."""
        x, y, yaw = pose
        heading = math.atan2(self.goal[1] - y, self.goal[0] - x)
        reach = 2.0 * HORIZON
        for offset in sorted(np.radians(np.arange(-60, 61, 5)), key=abs):
            end = (x + reach * math.cos(heading + offset), y + reach * math.sin(heading + offset))
            if self._blocked((x, y), end) is None:
                heading += offset
                break
        turn = self.phrases.turn(_wrap_deg(math.degrees(heading - yaw)))
        go = self.phrases.say(f'go straight through the {name}, about {MAX_TOLD:g} meters',
                              f'drive through the {name}, {MAX_TOLD:g} m',
                              f'push through the {name} for {MAX_TOLD:g} meters')
        return Answer(self.phrases.then(turn, go), 'through', name, MAX_TOLD)

    def _around(self, pose, obstacle, name) -> Answer:
        """
        Past a solid obstacle: the smallest turn and shortest drive that clear the way on.

        The drive is at most ``MAX_TOLD``; after it the way on to the goal is clear of the
        obstacle, and the policy drives that way. When no short move clears it, the move that
        leaves the longest clear way on.
        """
        x, y, yaw = pose
        best = None
        for degrees in np.arange(-90, 91, 5):
            heading = yaw + math.radians(degrees)
            for d in np.arange(0.5, MAX_TOLD + 1e-9, 0.5):
                end = (x + d * math.cos(heading), y + d * math.sin(heading))
                if self._blocked((x, y), end) is not None:
                    break
                clear, room = self._clear_way(end, heading)
                # Clear all the way on first, then with the most room (to a point), then the
                # least said.
                key = (-min(clear, HORIZON), -round(min(room, ROOMY_CLEARANCE), 1),
                       abs(degrees) / 45.0 + d / MAX_TOLD)
                if best is None or key < best[0]:
                    best = (key, degrees, d)
        if best is None:
            return Answer(self.phrases.say('back up 1 m', 'reverse 1 meter'), 'turn', name, 1.0)
        (clear, _, _), degrees, d = best
        go = self.phrases.say(f'go forward {d:g} m', f'drive {d:g} meters forward',
                              f'go ahead {d:g} m')
        case = 'around' if -clear >= HORIZON else 'turn'
        return Answer(self.phrases.then(self.phrases.turn(float(degrees)), go), case, name, d,
                      float(degrees))

    def _clear_way(self, start, heading):
        """
        Return how far and with how much room the way on from ``start`` stays clear.

        ``(how far [m, to HORIZON], least room [m])`` the way on from ``start`` (facing
        ``heading``, at rest) stays clear by ``PASS_CLEARANCE``, driven as the policy drives:
        a goal seeker that turns toward the goal at the rates of its actions, under the
        Husky's accelerations.
        """
        room, travelled = math.inf, 0.0
        for x, y, travelled, done in goal_seeker(start, heading, self.goal):
            if done:
                return HORIZON, room
            here = min((ob.distance_to(x, y) for ob in self.obstacles if ob.solid),
                       default=math.inf)
            if here < PASS_CLEARANCE:
                return travelled, here
            room = min(room, here)
        return travelled, room
