"""
Grounding references in the robot's view: "through it", "around it on the left" to steps.

The references become metric steps computed from the robot's own cost map at the time it asked.

The view is the robot-centric obstacle layer of :mod:`remove_nav.core.costmap` (REP-103
``base_link`` at the time of asking: x forward, y left; cells already grown by the inflation
radius). What lies ahead is the connected group of obstacle cells that reaches into the strip
the chassis sweeps driving straight on. A LiDAR sees only the near face of it, so the far side
is the farthest face seen or the near face plus ``hidden_depth`` (a table, a crate, a tree
trunk), whichever is farther.

- **through**: drive straight on until the whole chassis is past the far side, plus
  ``end_margin``; a step that drives through something (the robot's stop does not hold it
  back; it runs at reduced speed, :mod:`remove_nav.core.executor`). Refused when something
  else lies in the way behind it.
- **around / past on a side**: turn towards the side, drive a diagonal, turn back to the
  original heading and drive on until the chassis is past the far side. Every pose of the
  plan keeps the chassis (grown by ``side_margin``, and ahead of it by the emergency-stop
  distance, so the guarded steps are not stopped) off every obstacle cell in view, and turns
  in place keep the chassis's swept circle off them. Of the clear plans, the shortest; with no
  side said, the shorter side's. Beyond the view's edge nothing is known: the plan may end
  there, the guarded steps stop for what comes into view.
- **beyond** ("until you are past the table"): straight on until the chassis is past the
  nearest thing ahead, if the way is clear; else the person is asked to say through or around.
"""

import dataclasses
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from remove_nav.core import husky
from remove_nav.core.actions import ActionSet
from remove_nav.core.costmap import cell_centres, obstacle_groups
from remove_nav.core.language.references import AROUND, BEYOND, Reference, THROUGH, TOWARDS
from remove_nav.core.language.settings import GroundingSettings
from remove_nav.core.view import View


class GroundingError(ValueError):
    """A reference that cannot be grounded in this view, with what to say instead."""


@dataclasses.dataclass(frozen=True)
class Grounded:
    """
    A reference grounded in a view.

    :param steps: ``[{'action', 'amount'}]`` in the action set's units (m, degrees).
    :param through: whether the steps drive through what lies ahead.
    :param summary: what was computed, for the answer ("to pass it on the left, 1.3 m ahead").
    :param path: ``(N, 3)`` poses ``(x, y, yaw)`` of the plan in the view's frame.
    """

    steps: List[dict]
    through: bool
    summary: str
    path: np.ndarray


@dataclasses.dataclass(frozen=True)
class _Thing:
    """The group of obstacle cells ahead: its extent in the view's frame [m]."""

    near: float          # near face (the grown cells' edge plus the inflation radius)
    far: float           # far side, with the shadow the LiDAR cannot see behind it
    left: float          # leftmost grown cell edge (+y), hidden part included
    right: float         # rightmost grown cell edge (-y)
    cut_left: bool       # the group reaches the view's edge on that side
    cut_right: bool
    group: int           # its label among the points


def _round_up(value: float, step: float) -> float:
    return round(math.ceil(value / step - 1e-9) * step, 6)


class Grounder:
    """
    Ground references in a view for one action set.

    :param action_set: must have forward, turn_left and turn_right actions (by role).
    :param settings: margins and depths.
    :param half_length: the chassis's front / back from ``base_link`` [m].
    :param half_width: its side from ``base_link`` [m].
    """

    def __init__(self, action_set: ActionSet, settings: Optional[GroundingSettings] = None,
                 half_length: float = husky.HALF_LENGTH, half_width: float = husky.HALF_WIDTH):
        self.action_set = action_set
        self.settings = settings or GroundingSettings()
        self.half_length, self.half_width = float(half_length), float(half_width)
        self.roles = _motion_roles(action_set)

    @property
    def can_ground(self) -> bool:
        """Whether this action set drives and turns (a grid robot does not)."""
        return all(r in self.roles for r in ('forward', 'turn_left', 'turn_right'))

    def ground(self, reference: Reference, view: Optional[View],
               start: Sequence[float] = (0.0, 0.0, 0.0)) -> Grounded:
        """
        Work out the steps for ``reference`` seen in ``view``, from ``start``.

        ``start`` is (x, y, yaw) in the view's frame: the pose after the steps said before it.

        :raises GroundingError: with what to say instead.
        """
        if not self.can_ground:
            raise GroundingError(f'I cannot work out "{reference.clause}" for these actions; '
                                 'say the moves one by one.')
        if reference.kind == TOWARDS:
            raise GroundingError(f'I cannot tell from my cost map where {reference.obj} is; '
                                 'how far should I go? Say for example "go forward 2 m".')
        if view is None:
            raise GroundingError(f'How far should I go for "{reference.clause}"? I have no '
                                 'view to work it out from; say the distance.')
        points = self._points(view, start)
        thing = self._thing_ahead(view, points, reference.kind != BEYOND)
        if thing is None:
            raise GroundingError(f'I see nothing ahead of me for "{reference.clause}"; how '
                                 'far should I go? Say for example "go forward 2 m".')
        if reference.kind == THROUGH:
            plan = self._through(points, thing, reference)
        elif reference.kind == BEYOND:
            plan = self._beyond(points, thing, reference)
        else:
            plan = self._around(points, thing, reference, view)
        # Back to the view's frame.
        path = _to_frame(plan.path, start)
        return dataclasses.replace(plan, path=path)

    # ------------------------------------------------------------------ what is in view

    def _points(self, view: View, start) -> np.ndarray:
        """
        Return the obstacle cells in the frame of ``start``, with the part the LiDAR cannot see.

        That part is behind them: each cell ahead pushed back along the view's heading, up to
        ``hidden_depth`` (the depth of what faces the robot). Rows are ``(x, y, group, at the
        view's side edge, seen)``.
        """
        labels, _ = obstacle_groups(view.obstacle)
        rows, cols = np.nonzero(labels)
        xs, ys = cell_centres(view.config)
        px, py = np.asarray(xs).reshape(-1)[cols], np.asarray(ys).reshape(-1)[rows]
        edge = view.half_side - view.config.resolution
        group = labels[rows, cols].astype(float)
        at_edge = (np.abs(py) >= edge).astype(float)   # the group may go on sideways
        depth = self.settings.hidden_depth
        shifts = [0.0] + ([0.5 * depth, depth] if depth > 0 else [])
        sx, sy, syaw = (float(v) for v in start)
        c, s = math.cos(syaw), math.sin(syaw)
        blocks = []
        for shift in shifts:
            # Only what lies ahead has a hidden far side facing away from the robot.
            keep = slice(None) if shift == 0.0 else px > 0.0
            qx, qy = px[keep] + shift, py[keep]
            blocks.append(np.stack([c * (qx - sx) + s * (qy - sy),
                                    -s * (qx - sx) + c * (qy - sy), group[keep],
                                    at_edge[keep], np.full(qx.shape, float(shift == 0.0))],
                                   axis=1))
        return np.concatenate(blocks) if blocks else np.zeros((0, 5))

    def _thing_ahead(self, view: View, points: np.ndarray, corridor: bool) -> Optional[_Thing]:
        """
        Find the nearest group ahead.

        :param corridor: in the chassis's strip only; False: anywhere in front.
        """
        if not len(points):
            return None
        x, y, label, seen = points[:, 0], points[:, 1], points[:, 2], points[:, 4] > 0
        strip = self.half_width + self.settings.side_margin
        ahead = seen & (x > 0.0) & ((np.abs(y) <= strip) if corridor else True)
        if not ahead.any():
            return None
        nearest = label[ahead][np.argmin(x[ahead])]
        mine = label == nearest
        half_cell = 0.5 * view.config.resolution
        inflation = view.config.inflation_radius
        # Near and far along the way ahead: in the strip (a wall across the way is as near as
        # the part of it in front of the chassis), or anywhere in front of the robot; far
        # counts the shadow behind what is seen.
        in_way = mine & (x > 0.0) & ((np.abs(y) <= strip) if corridor else True)
        near = float(x[in_way & seen].min()) - half_cell + inflation
        far = max(near, float(x[in_way].max()) + half_cell - inflation)
        gy = y[mine & seen]
        at_edge = points[mine & seen, 3] > 0
        # Sideways, what is hidden counts too: seen from a turned pose it sticks out.
        return _Thing(near=near, far=far, left=float(y[mine].max()) + half_cell,
                      right=float(y[mine].min()) - half_cell,
                      cut_left=bool((at_edge & (gy > 0)).any()),
                      cut_right=bool((at_edge & (gy < 0)).any()), group=int(nearest))

    # ------------------------------------------------------------------ plans

    def _end(self, thing: _Thing) -> float:
        return thing.far + self.half_length + self.settings.end_margin

    def _through(self, points, thing: _Thing, ref: Reference) -> Grounded:
        distance = _round_up(self._end(thing), self.settings.round_m)
        x, y = points[:, 0], points[:, 1]
        behind = (points[:, 2] != thing.group) & (points[:, 4] > 0) & (x > thing.near) & \
            (x < distance + self.half_length) & (np.abs(y) <= self.half_width)
        if behind.any():
            raise GroundingError(
                f'There is something else {float(x[behind].min()):.1f} m ahead, behind '
                f'{ref.name}; how far should I drive through? Say for example "drive '
                'through it for 1.5 m".')
        path = np.array([[0.0, 0.0, 0.0], [distance, 0.0, 0.0]])
        return Grounded([self._step('forward', distance)], True,
                        f'through {ref.name}, whose near side is {thing.near:.1f} m ahead',
                        path)

    def _beyond(self, points, thing: _Thing, ref: Reference) -> Grounded:
        distance = _round_up(self._end(thing), self.settings.round_m)
        path = np.array([[0.0, 0.0, 0.0], [distance, 0.0, 0.0]])
        if not self._clear(points, path):
            raise GroundingError(f'{ref.name.capitalize()} is in my way; should I go through '
                                 'it, or around it on the left or the right?')
        return Grounded([self._step('forward', distance)], False,
                        f'until I am past {ref.name}', path)

    def _around(self, points, thing: _Thing, ref: Reference, view: View) -> Grounded:
        sides = (ref.side,) if ref.side else ('left', 'right')
        plans, why = [], {}
        for side in sides:
            if (thing.cut_left if side == 'left' else thing.cut_right):
                why[side] = f'{ref.name} goes on beyond what I can see on the {side}'
                continue
            plan = self._detour(points, thing, side)
            if plan is None:
                why[side] = f'I see no clear way round {ref.name} on the {side}'
            else:
                plans.append((plan[0], side, plan[1], plan[2]))
        if not plans:
            reasons = '; '.join(why.values())
            raise GroundingError(f'{reasons[0].upper()}{reasons[1:]}. Tell me the turns and '
                                 'distances, for example "turn left 40 degrees, go forward '
                                 '1.5 m".')
        length, side, steps, path = min(plans, key=lambda p: p[0])
        chosen = '' if ref.side else ', the shorter way'
        return Grounded(steps, False, f'to pass {ref.name} on the {side}{chosen}; it is '
                                      f'{thing.near:.1f} m ahead', path)

    def _detour(self, points, thing: _Thing, side: str):
        """``(length, steps, path)`` of the shortest clear detour on ``side``, or None."""
        cfg = self.settings
        sign = 1.0 if side == 'left' else -1.0
        edge = thing.left if side == 'left' else -thing.right
        offset = edge + self.half_width + cfg.side_margin
        end = self._end(thing)
        best = None
        for angle in np.arange(cfg.min_angle_deg, cfg.max_angle_deg + 1e-6,
                               cfg.angle_step_deg):
            angle = float(angle)
            a = math.radians(angle)
            diagonal = _round_up(offset / math.sin(a), cfg.round_m)
            x1 = diagonal * math.cos(a)
            y1 = sign * diagonal * math.sin(a)
            on = _round_up(max(0.0, end - x1), cfg.round_m)
            length = diagonal + on + self.half_width * 2 * a   # a turn costs some distance
            if best is not None and length >= best[0]:
                continue
            path = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, sign * a], [x1, y1, sign * a],
                             [x1, y1, 0.0], [x1 + on, y1, 0.0]])
            if not self._clear(points, path):
                continue
            turn, back = ('turn_left', 'turn_right') if side == 'left' else \
                ('turn_right', 'turn_left')
            steps = [self._step(turn, angle), self._step('forward', diagonal),
                     self._step(back, angle)]
            if on > 0:
                steps.append(self._step('forward', on))
            best = (length, steps, path)
        return best

    def _step(self, role: str, amount: float) -> dict:
        return {'action': self.roles[role], 'amount': round(float(amount), 3)}

    # ------------------------------------------------------------------ clearance

    def _clear(self, points: np.ndarray, path: np.ndarray) -> bool:
        """
        Tell whether the chassis keeps off every obstacle cell along ``path``.

        Pose to pose: a turn in place when the position stays, else a straight drive.
        """
        if not len(points):
            return True
        xy = points[:, :2]
        margin = self.settings.side_margin
        radius = math.hypot(self.half_length, self.half_width)
        for a, b in zip(path[:-1], path[1:]):
            if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-9:
                # A turn in place sweeps the circle through the chassis's corners.
                if (np.hypot(xy[:, 0] - a[0], xy[:, 1] - a[1]) <= radius).any():
                    return False
                continue
            length = math.hypot(b[0] - a[0], b[1] - a[1])
            n = max(2, int(math.ceil(length / 0.05)) + 1)
            c, s = math.cos(b[2]), math.sin(b[2])
            for t in np.linspace(0.0, length, n):
                dx, dy = xy[:, 0] - (a[0] + c * t), xy[:, 1] - (a[1] + s * t)
                along, across = c * dx + s * dy, -s * dx + c * dy
                hit = (along >= -self.half_length - margin) \
                    & (along <= self.half_length + self.settings.stop_distance) \
                    & (np.abs(across) <= self.half_width + margin)
                if hit.any():
                    return False
        return True


def _to_frame(path: np.ndarray, start) -> np.ndarray:
    sx, sy, syaw = (float(v) for v in start)
    c, s = math.cos(syaw), math.sin(syaw)
    out = np.array(path, dtype=float)
    out[:, 0] = sx + c * path[:, 0] - s * path[:, 1]
    out[:, 1] = sy + s * path[:, 0] + c * path[:, 1]
    out[:, 2] = path[:, 2] + syaw
    return out


def _motion_roles(action_set: ActionSet) -> dict:
    """Name the actions by what they do: forward (straight), turn_left / turn_right (in place)."""
    roles = {}
    for action in action_set.actions:
        v, omega = action.v, action.omega
        if v > 0 and omega == 0 and action.unit == 'm':
            roles.setdefault('forward', action.name)
        elif v == 0 and omega > 0 and action.unit == 'deg':
            roles.setdefault('turn_left', action.name)
        elif v == 0 and omega < 0 and action.unit == 'deg':
            roles.setdefault('turn_right', action.name)
    return roles


def integrate(action_set: ActionSet, steps: Sequence[dict],
              start: Sequence[float] = (0.0, 0.0, 0.0)) -> Tuple[float, float, float]:
    """
    Return where steps take a robot that starts at ``start`` (x, y, yaw).

    By the actions' velocities: the pose a later reference is grounded from.
    """
    x, y, yaw = (float(v) for v in start)
    for step in steps:
        action = action_set[step['action']]
        v, omega = float(action.v), float(action.omega)
        amount = action.default_amount if step.get('amount') is None else float(step['amount'])
        if action.unit == 'm' and v:
            duration = amount / abs(v)
        elif action.unit == 'deg' and omega:
            duration = math.radians(amount) / abs(omega)
        elif action.unit == 's':
            duration = amount
        else:
            continue
        if abs(omega) < 1e-9:
            x += v * duration * math.cos(yaw)
            y += v * duration * math.sin(yaw)
        else:
            turned = yaw + omega * duration
            x += v / omega * (math.sin(turned) - math.sin(yaw))
            y -= v / omega * (math.cos(turned) - math.cos(yaw))
            yaw = turned
    return x, y, yaw


__all__ = ['Grounded', 'Grounder', 'GroundingError', 'GroundingSettings', 'View', 'integrate',
           'AROUND', 'BEYOND', 'THROUGH', 'TOWARDS']
