"""
The scripted operator: stands in for the person in the loop, answering help requests in words.

It looks at the scenario's ground truth around the robot, the way a person watching would, and
says what to do in plain language, varied and seeded: straight through a pliable obstacle
("go straight through the table cloth, about 3 meters"), around a solid one ("turn left 45
degrees, go forward 2.5 m, then turn right 90 degrees and go forward 2 m"), or on when the way
is clear. It never sends action codes: its words go through the same translator as a
person's.
"""

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from remove_sim.scenario import Obstacle

ROBOT_CLEARANCE = 0.55     # [m] robot centre to an obstacle's outline: half-width + 0.2
DETOUR_CLEARANCE = 0.7     # [m] the same for the legs of a detour, which end in turns
PAST = 3.0                 # [m] how far past an obstacle to go: out of the 2 m local map
MAX_DRIVE = 5.0            # [m] the translator's limit for one drive
HORIZON = 5.0              # [m] how far ahead the operator deals with what is in the way


def _wrap_deg(angle):
    return (angle + 180.0) % 360.0 - 180.0


def _round(value, step):
    return step * round(value / step)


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
        """A help request heard at ``t`` [s]; False when it was heard before."""
        key = request.get('stamp')
        if key in self._heard:
            return False
        self._heard.add(key)
        self._due = t + self.delay_s
        return True

    def due(self, t: float) -> bool:
        """True once, at the first ``t`` [s] when the answer is due."""
        # Times come from stamps of whole nanoseconds: compare with a margin.
        if self._due is None or t + 1e-6 < self._due:
            return False
        self._due = None
        return True


@dataclasses.dataclass
class Answer:
    """What the operator says and why (for reports and tests)."""

    text: str
    case: str                  # 'through', 'around', 'clear', 'turn'
    obstacle: str = ''


class ScriptedOperator:
    """
    Answers help requests from ground truth.

    :param obstacles: the concrete scenario's obstacles.
    :param goal: ``(x, y)`` [m].
    :param seed: for the choice of phrasing.
    """

    def __init__(self, obstacles: Sequence[Obstacle], goal, seed: int = 0):
        self.obstacles = tuple(obstacles)
        self.goal = (float(goal[0]), float(goal[1]))
        self.rng = np.random.default_rng(seed)

    def _say(self, *options):
        return options[int(self.rng.integers(len(options)))]

    def _blocked(self, a, b, solid_only=False, ignore=None) -> Optional[Obstacle]:
        """The first obstacle within clearance of segment a->b (None: clear)."""
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(2, int(length / 0.1) + 1)
        for s in np.linspace(0.0, 1.0, n):
            x, y = a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])
            for ob in self.obstacles:
                if ob is ignore or (solid_only and not ob.solid):
                    continue
                if ob.distance_to(x, y) < DETOUR_CLEARANCE:
                    return ob
        return None

    def _first_in_way(self, pose):
        """The first obstacle on the straight way to the goal, and the distance to it."""
        x, y, _ = pose
        gx, gy = self.goal
        length = math.hypot(gx - x, gy - y)
        for s in np.arange(0.0, length, 0.1):
            px, py = x + s * (gx - x) / length, y + s * (gy - y) / length
            for ob in self.obstacles:
                if ob.distance_to(px, py) < ROBOT_CLEARANCE and ob.distance_to(x, y) > 0.05:
                    return ob, s
        return None, length

    def _turn_words(self, degrees):
        degrees = _round(degrees, 5 if abs(degrees) > 20 else 1)
        if abs(degrees) < 2:
            return ''
        side = 'left' if degrees > 0 else 'right'
        return self._say(f'turn {side} {abs(degrees):.0f} degrees',
                         f'rotate {abs(degrees):.0f} degrees to the {side}',
                         f'turn {abs(degrees):.0f} degrees {side}')

    @staticmethod
    def _metres(d):
        d = max(0.5, min(MAX_DRIVE, _round(d, 0.5)))
        return f'{d:g}'

    def answer(self, pose) -> Answer:
        """
        The instruction for a robot at ``pose`` = ``(x, y, yaw)`` [m, m, rad] that asked.
        """
        x, y, yaw = pose
        gx, gy = self.goal
        to_goal = math.degrees(math.atan2(gy - y, gx - x) - yaw)
        face_goal = self._turn_words(_wrap_deg(to_goal))
        obstacle, distance = self._first_in_way(pose)
        name = (obstacle.name or obstacle.shape).replace('_', ' ') if obstacle else ''
        if obstacle is None or distance > HORIZON:
            ahead = min(distance - 1.5, MAX_DRIVE) if obstacle is not None else \
                min(distance, MAX_DRIVE)
            go = self._say(f'go straight ahead {self._metres(ahead)} meters',
                           f'carry on straight ahead, {self._metres(ahead)} m',
                           f'keep going forward about {self._metres(ahead)} meters')
            text = f'{face_goal}, then {go}' if face_goal else go
            return Answer(text, 'clear', name)
        if not obstacle.solid:
            return self._through(pose, obstacle, distance, name, face_goal)
        return self._around(pose, obstacle, distance, name)

    def _go_through(self, name, metres):
        return self._say(f'go straight through the {name}, about {metres} meters',
                         f'drive through the {name}, {metres} m',
                         f'push through the {name} for {metres} meters')

    def _through(self, pose, obstacle, distance, name, face_goal) -> Answer:
        """
        Straight through a pliable obstacle along the way to the goal; where that way grazes
        something solid (the end of a wall beside a curtain), first line up in front of the
        obstacle's middle and go through square to it.
        """
        x, y, yaw = pose
        gx, gy = self.goal
        length = math.hypot(gx - x, gy - y)
        s = distance
        while s < length and obstacle.distance_to(
                x + s * (gx - x) / length, y + s * (gy - y) / length) < ROBOT_CLEARANCE:
            s += 0.1
        end = min(s + PAST, length, MAX_DRIVE)
        exit_point = (x + end * (gx - x) / length, y + end * (gy - y) / length)
        if self._blocked((x, y), exit_point, solid_only=True) is None or obstacle.shape != 'box':
            go = self._go_through(name, self._metres(end))
            return Answer(f'{face_goal}, then {go}' if face_goal else go, 'through', name)
        # The obstacle's thin axis, pointing to the robot's side.
        thin = 0 if obstacle.size[0] <= obstacle.size[1] else 1
        c, s_ = math.cos(obstacle.yaw), math.sin(obstacle.yaw)
        nx, ny = (c, s_) if thin == 0 else (-s_, c)
        if (x - obstacle.x) * nx + (y - obstacle.y) * ny < 0:
            nx, ny = -nx, -ny
        half = obstacle.size[thin] / 2.0
        stage = (obstacle.x + nx * (half + 1.5), obstacle.y + ny * (half + 1.5))
        route = [stage]
        if self._blocked((x, y), stage, solid_only=True) is not None:
            leg = math.hypot(stage[0] - x, stage[1] - y)
            way = self._waypoint((x, y), stage, ((stage[0] - x) / leg, (stage[1] - y) / leg),
                                 (leg / 2, leg / 3, 2 * leg / 3))
            route = None if way is None else [way[0], stage]
        if route is None or any(math.hypot(b[0] - a[0], b[1] - a[1]) > MAX_DRIVE
                                for a, b in zip([(x, y)] + route, route)):
            go = self._go_through(name, self._metres(end))
            return Answer(f'{face_goal}, then {go}' if face_goal else go, 'through', name)
        parts, heading, here = [], yaw, (x, y)
        for point in route:
            dx, dy = point[0] - here[0], point[1] - here[1]
            bearing = math.atan2(dy, dx)
            parts += [self._turn_words(_wrap_deg(math.degrees(bearing - heading))),
                      f'go forward {self._metres(math.hypot(dx, dy))} m']
            heading, here = bearing, point
        parts.append(self._turn_words(_wrap_deg(math.degrees(math.atan2(-ny, -nx) - heading))))
        return Answer(', '.join(p for p in parts if p) + ', then ' + self._go_through(
            name, self._metres(1.5 + 2 * half + PAST)), 'through', name)

    def _waypoint(self, start, beyond, direction, alongs):
        """A point beside the way from which ``beyond`` is clear, or None."""
        (x, y), (ux, uy) = start, direction
        for along in alongs:
            for offset in np.arange(1.0, 5.01, 0.25):
                for side in (1.0, -1.0):
                    w = (x + along * ux - side * offset * uy, y + along * uy + side * offset * ux)
                    if math.hypot(w[0] - x, w[1] - y) > MAX_DRIVE:
                        continue
                    if self._blocked((x, y), w, solid_only=True) is None and \
                            self._blocked(w, beyond, solid_only=True) is None:
                        return w, side, beyond
        return None

    def _two_waypoints(self, start, beyond, direction, near, far):
        """
        Two points beside the way (out, along the obstacle, back) for obstacles too long for
        one: each leg one drive, every leg clear of solid obstacles; None if there are none.
        """
        (x, y), (ux, uy) = start, direction
        offsets = np.arange(1.0, 5.01, 0.5)
        for side in (1.0, -1.0):
            for along1 in (near / 2, 0.0):
                for off1 in offsets:
                    w1 = (x + along1 * ux - side * off1 * uy, y + along1 * uy + side * off1 * ux)
                    if math.hypot(w1[0] - x, w1[1] - y) > MAX_DRIVE or \
                            self._blocked((x, y), w1, solid_only=True) is not None:
                        continue
                    for along2 in (far, far + 1.0, (near + far) / 2):
                        for off2 in offsets:
                            w2 = (x + along2 * ux - side * off2 * uy,
                                  y + along2 * uy + side * off2 * ux)
                            if math.hypot(w2[0] - w1[0], w2[1] - w1[1]) > MAX_DRIVE:
                                continue
                            if self._blocked(w1, w2, solid_only=True) is None and \
                                    self._blocked(w2, beyond, solid_only=True) is None:
                                return [w1, w2, beyond]
        return None

    def _route_text(self, pose, points) -> str:
        """Turn-and-drive words along ``points`` from ``pose``."""
        parts, heading, here = [], pose[2], pose[:2]
        for point in points:
            dx, dy = point[0] - here[0], point[1] - here[1]
            bearing = math.atan2(dy, dx)
            parts += [self._turn_words(_wrap_deg(math.degrees(bearing - heading))),
                      f'go forward {self._metres(math.hypot(dx, dy))} m']
            heading, here = bearing, point
        parts = [p for p in parts if p]
        if len(parts) <= 2:
            return ', '.join(parts)
        joiner = self._say(', then ', ' and then ', ', ')
        return ', '.join(parts[:-2]) + joiner + ' and '.join(parts[-2:])

    def _around(self, pose, obstacle, distance, name) -> Answer:
        x, y, yaw = pose
        gx, gy = self.goal
        length = math.hypot(gx - x, gy - y)
        ux, uy = (gx - x) / length, (gy - y) / length
        # Where the way leaves the obstacle behind.
        s = distance
        while s < length and obstacle.distance_to(x + s * ux, y + s * uy) < ROBOT_CLEARANCE:
            s += 0.1
        route = None
        # Back on the way past the obstacle, out of the local map if nothing else is there,
        # closer if something is; beside the obstacle, from its near edge to its middle; each
        # leg must be one drive (the translator joins consecutive drives and bounds the sum).
        for past in (PAST, 2.0, 1.0):
            beyond = (x + min(s + past, length) * ux, y + min(s + past, length) * uy)
            one = self._waypoint((x, y), beyond, (ux, uy),
                                 (distance, (distance + s) / 2, max(distance - 1.0, 0.5)))
            route = [one[0], beyond] if one is not None else None
            if route is not None:
                break
        if route is None:
            beyond = (x + min(s + PAST, length) * ux, y + min(s + PAST, length) * uy)
            route = self._two_waypoints((x, y), beyond, (ux, uy), distance, s)
        if route is None:
            return Answer(self._say('back up 1 m', 'reverse 1 meter'), 'turn', name)
        return Answer(self._route_text(pose, route), 'around', name)
