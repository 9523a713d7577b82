"""
What the robot sees when it asks for help, in numbers and in words, from its own cost map.

A help request carries it (``view`` and ``description`` of ``remove/help_request/v2``), so a
person who sees only the request knows what is in front of the robot. Everything comes from
the robot-centric obstacle layer of :mod:`remove_nav.core.costmap` at the time of asking
(REP-103 ``base_link``: x forward, y left), never from a simulator's ground truth.

The layer's cells are grown by the inflation radius; eroding them by the same disc gives
back the cells of what the laser saw (a morphological closing of its returns), whose edges
are reported. The groups are the layer's connected groups
(:func:`~remove_nav.core.costmap.obstacle_groups`, as grounding uses them), so two things
count as one when the chassis could not pass between them anyway.

- **obstacles**: each group with cells ahead of ``base_link``: how far its near side is from
  the front bumper, how far it reaches to the left and right of the centre line (left
  positive), and on which sides it runs out of view;
- **gaps**: the narrowest passage between two groups, where no third one lies across it,
  when it is at least the chassis's width plus a margin on each side: its bearing from
  ``base_link``, its width, and how far its middle is from the bumper;
- **ends**: where the view ends, ahead (from the bumper) and to either side;
- **blocked** (an emergency stop, no progress): which way is blocked and how close, from the
  chassis;
- **goal**: where the robot was going, from ``base_link`` (distance and bearing), when it has
  a goal: a person who cannot see the place needs it to say which way round.

:func:`draw` draws the same view as text for a terminal (the operator console's ``view``);
:class:`View` is the obstacle layer and its layout, as grounding and the consoles take it.
"""

import dataclasses
import math
from typing import List, Optional, Tuple

import cv2
import numpy as np
from remove_nav.core import husky
from remove_nav.core.costmap import cell_centres, CostmapConfig, inflation_kernel, \
    obstacle_groups, obstacle_layer_from_occupancy

GAP_MARGIN = 0.1
"""Clearance a gap leaves on each side of the chassis to be given [m]."""

AHEAD, BEHIND, LEFT, RIGHT = 'ahead', 'behind', 'left', 'right'

_MAX_SAID = 4     # obstacles and gaps the description names (the view holds all)

DRAWING_SIDE = 33
"""Characters on a side of :func:`draw`'s square (odd: the robot is the middle one)."""

ROBOT, OBSTACLE, NEAR, FREE, GOAL = '^', '#', ':', '.', 'G'
"""What :func:`draw` marks: the robot (heading up), what the laser saw, where the chassis's
centre cannot go (within the inflation radius), free space, the goal or its direction; the
gaps are numbered 1, 2, ... nearest first, as the description gives them."""


@dataclasses.dataclass(frozen=True)
class View:
    """
    What the robot sees: its obstacle layer, robot-centric, and the layout of the map.

    :param obstacle: ``(L, L)``, non-zero where an (inflated) obstacle cell is; ``[row, col]``
        = ``[+y, +x]`` as in :mod:`remove_nav.core.costmap`.
    :param config: the cost map's layout (size, resolution, inflation).
    """

    obstacle: np.ndarray
    config: CostmapConfig

    def __post_init__(self):
        size = self.config.size_cells
        if np.shape(self.obstacle) != (size, size):
            raise ValueError(f'a view needs a ({size}, {size}) obstacle layer, got '
                             f'{np.shape(self.obstacle)}')

    @classmethod
    def from_occupancy(cls, values, width: int, height: int, resolution: float,
                       config: Optional[CostmapConfig] = None) -> 'View':
        """
        Make the view of a published ``remove/costmap`` (``OccupancyGrid`` data, 0..100).

        :param config: the cost map's weights and inflation; size and resolution come from
            the message.
        :raises ValueError: for a map that is not square, odd and complete.
        """
        config = config or CostmapConfig()
        if width != height or width % 2 == 0 or len(values) != width * height:
            raise ValueError(f'remove/costmap must be square and odd with width * height '
                             f'values, got {width} x {height} with {len(values)} values')
        config = dataclasses.replace(config, size_cells=int(width),
                                     resolution=float(resolution))
        return cls(obstacle_layer_from_occupancy(values, config), config)

    @property
    def half_side(self) -> float:
        """How far the view reaches from the robot, along x or y [m]."""
        return 0.5 * self.config.size_cells * self.config.resolution


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """
    A group of obstacle cells ahead.

    :param distance: from the front bumper to its near side [m]; 0 beside the chassis.
    :param left: its leftmost edge [m], left of the centre line positive.
    :param right: its rightmost edge [m] (negative: right of the centre line).
    :param out_of_view: the sides on which it goes on beyond the view (``left``, ``right``,
        ``ahead``); there its edge is the view's.
    """

    distance: float
    left: float
    right: float
    out_of_view: Tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class Gap:
    """
    A passage between two obstacles that the chassis fits through.

    :param bearing: of its middle from ``base_link`` [deg], left positive.
    :param width: edge to edge at its narrowest [m]: between the centres of the cells on
        either side (what the laser saw lies within half a cell's diagonal of each).
    :param distance: from the front bumper to its middle, along the heading [m].
    """

    bearing: float
    width: float
    distance: float


@dataclasses.dataclass(frozen=True)
class Blocked:
    """
    Which way is blocked and how close.

    :param way: ``ahead``, ``behind``, ``left`` or ``right``.
    :param distance: from the chassis (the bumper or the side) to the obstacle [m].
    """

    way: str
    distance: float


@dataclasses.dataclass(frozen=True)
class ViewDescription:
    """
    The view ahead as a help request gives it.

    :param obstacles: nearest first.
    :param gaps: nearest first.
    :param ends: ``(ahead, left, right)`` where the view ends [m]: ahead from the front
        bumper, to each side from the centre line.
    :param min_gap: the narrowest gap given [m] (the chassis's width and the margins).
    :param blocked: for a stop, which way is blocked; else None.
    :param goal: ``(distance [m], bearing [deg, left positive])`` of the goal from
        ``base_link``, or None without one.
    """

    obstacles: Tuple[Obstacle, ...]
    gaps: Tuple[Gap, ...]
    ends: Tuple[float, float, float]
    min_gap: float
    blocked: Optional[Blocked] = None
    goal: Optional[Tuple[float, float]] = None

    def payload(self) -> dict:
        """Return the ``view`` object of a help request (plain values, metres and degrees)."""
        return {
            'frame': 'base_link',
            'obstacles': [{'distance': _cm(o.distance), 'left': _cm(o.left),
                           'right': _cm(o.right), 'out_of_view': list(o.out_of_view)}
                          for o in self.obstacles],
            'gaps': [{'bearing': round(g.bearing, 1), 'width': _cm(g.width),
                      'distance': _cm(g.distance)} for g in self.gaps],
            'ends': {'ahead': _cm(self.ends[0]), 'left': _cm(self.ends[1]),
                     'right': _cm(self.ends[2])},
            'min_gap': _cm(self.min_gap),
            'blocked': None if self.blocked is None else
            {'way': self.blocked.way, 'distance': _cm(self.blocked.distance)},
            'goal': None if self.goal is None else
            {'distance': _cm(self.goal[0]), 'bearing': round(self.goal[1], 1)},
        }

    @property
    def description(self) -> str:
        """Return the view in one or two sentences (three with a stop), for a person."""
        sentences = []
        if self.blocked is not None:
            sentences.append(_blocked_words(self.blocked))
        if not self.obstacles:
            sentences.append(f'Nothing in view ahead: clear for {self.ends[0]:.1f} m ahead '
                             f'and {min(self.ends[1:]):.1f} m to each side.')
            return ' '.join(sentences + _goal_words(self.goal))
        things = [_obstacle_words(o) for o in self.obstacles[:_MAX_SAID]]
        things[1:] = [f'something else {t[len("Something "):]}' for t in things[1:]]
        more = len(self.obstacles) - _MAX_SAID
        sentences.append('; '.join(things) + (f'; and {more} more' if more > 0 else '') + '.')
        if self.gaps:
            gaps = [_gap_words(g) for g in self.gaps[:_MAX_SAID]]
            gaps[1:] = [f'another {t[len("A gap "):]}' for t in gaps[1:]]
            sentences.append('; '.join(gaps) + '.')
        elif len(self.obstacles) > 1:
            sentences.append(f'No gap between them is {self.min_gap:.1f} m wide, as I need.')
        return ' '.join(sentences + _goal_words(self.goal))


def describe(layer, config: CostmapConfig, blocked: Optional[str] = None,
             half_length: float = husky.HALF_LENGTH, half_width: float = husky.HALF_WIDTH,
             margin: float = GAP_MARGIN, goal=None) -> ViewDescription:
    """
    Describe the view of an obstacle layer.

    :param layer: ``(L, L)`` obstacle layer, non-zero where an inflated obstacle cell is
        (``[row, col]`` = ``[+y, +x]``).
    :param config: the cost map's layout and inflation radius.
    :param blocked: for a stop, the way the robot was going (``ahead`` or ``behind``): the
        nearest obstacle in the chassis's strip that way, else the nearest one around it, is
        given as blocking; None for no such sentence.
    :param half_length: ``base_link`` to the bumpers [m].
    :param half_width: ``base_link`` to the sides [m].
    :param margin: clearance a gap leaves on each side of the chassis [m].
    :param goal: ``(x, y)`` [m] of the goal in ``base_link`` (:func:`in_base_link`), or None.
    :raises ValueError: for a layer that is not ``(L, L)`` or an unknown ``blocked``.
    """
    size = config.size_cells
    layer = np.asarray(layer)
    if layer.shape != (size, size):
        raise ValueError(f'a view needs a ({size}, {size}) obstacle layer, got {layer.shape}')
    if blocked not in (None, AHEAD, BEHIND):
        raise ValueError(f"blocked must be None, 'ahead' or 'behind', got {blocked!r}")
    labels, _ = obstacle_groups(layer)
    real = _seen_cells(labels > 0, config)
    rows, cols = np.nonzero(real)
    xs, ys = cell_centres(config)
    x, y, group = xs[cols], ys[rows], labels[rows, cols]
    res, half_side = config.resolution, 0.5 * size * config.resolution
    ends = (half_side - half_length, half_side, half_side)
    min_gap = 2.0 * (half_width + margin)
    ahead = x > 0.0
    obstacles, members = [], []
    for g in np.unique(group[ahead]):
        mine = ahead & (group == g)
        gx, gy, grow, gcol = x[mine], y[mine], rows[mine], cols[mine]
        out = tuple(side for side, cut in ((LEFT, grow.max() >= size - 1),
                                           (RIGHT, grow.min() <= 0),
                                           (AHEAD, gcol.max() >= size - 1)) if cut)
        obstacles.append(Obstacle(max(0.0, float(gx.min()) - 0.5 * res - half_length),
                                  float(gy.max()) + 0.5 * res, float(gy.min()) - 0.5 * res,
                                  out))
        members.append(np.stack([gx, gy], axis=1))
    order = sorted(range(len(obstacles)),
                   key=lambda i: (obstacles[i].distance, obstacles[i].right))
    obstacles = [obstacles[i] for i in order]
    members = [members[i] for i in order]
    gaps = _gaps(members, res, min_gap, half_length)
    stop = None
    if blocked is not None and len(x):
        stop = _blocking(x, y, res, blocked, half_length, half_width + margin, half_width)
    where = None
    if goal is not None and all(math.isfinite(float(v)) for v in goal):
        where = (math.hypot(goal[0], goal[1]), math.degrees(math.atan2(goal[1], goal[0])))
    return ViewDescription(tuple(obstacles), tuple(gaps), ends, min_gap, stop, where)


def goal_in_base(goal, pose) -> Optional[Tuple[float, float]]:
    """
    Return the goal ``(x, y)`` [m] in ``base_link``, or None when either is unknown.

    :param goal: ``(x, y)`` in ``odom``, or None.
    :param pose: ``(x, y, yaw)`` [m, m, rad] of the robot in ``odom``, or None.
    """
    if goal is None or pose is None:
        return None
    x, y = in_base_link(goal, pose)
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


def in_base_link(point, pose) -> Tuple[float, float]:
    """
    Return ``point`` ``(x, y)`` [m] of the odometry frame in ``base_link``.

    :param pose: ``(x, y, yaw)`` [m, m, rad] of the robot in the same frame as ``point``.
    """
    dx, dy = float(point[0]) - float(pose[0]), float(point[1]) - float(pose[1])
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return c * dx + s * dy, -s * dx + c * dy


def draw(layer, config: CostmapConfig, view: Optional[ViewDescription] = None,
         goal: Optional[Tuple[float, float]] = None, side: int = DRAWING_SIDE,
         half_length: float = husky.HALF_LENGTH,
         unknown_goal: str = 'goal direction unknown') -> List[str]:
    """
    Draw an obstacle layer as text, the robot at the centre heading up.

    Up is ``base_link`` +x (forward), left is +y; the square covers the whole map, each
    character the cells whose centres fall in it. A character is :data:`OBSTACLE` where the
    laser saw something (the layer eroded as :func:`describe` does), :data:`NEAR` where only
    the inflation reaches, else :data:`FREE`; the middle one is :data:`ROBOT`. The gaps are
    digits at their middles, the goal is :data:`GOAL` at its place or, beyond the map, on the
    edge in its direction.

    :param layer: ``(L, L)`` obstacle layer, as for :func:`describe`.
    :param config: the cost map's layout and inflation radius.
    :param view: the layer's description (its gaps are drawn); None: described here.
    :param goal: ``(x, y)`` [m] of the goal in ``base_link``, or None when it is not known
        (the legend says so).
    :param side: characters on a side, odd.
    :param half_length: ``base_link`` to the front bumper [m] (gap distances are from it).
    :param unknown_goal: what the legend says without a goal (why it is not known).
    :return: ``side`` rows of ``side`` characters, top (ahead) first, then a one-line legend.
    :raises ValueError: for an even or too small ``side``, or a layer as :func:`describe`.
    """
    if side < 3 or side % 2 == 0:
        raise ValueError(f'a drawing needs an odd side of at least 3 characters, got {side}')
    if view is None:
        view = describe(layer, config, half_length=half_length)
    grown = np.asarray(layer) > 0
    seen = _seen_cells(grown, config)
    half_side = 0.5 * config.size_cells * config.resolution
    step = 2.0 * half_side / side
    xs, ys = cell_centres(config)

    def char(x, y):
        """Return the drawing's (row, col) of ``base_link`` ``(x, y)`` [m], clipped to it."""
        row = int(np.clip(math.floor((half_side - x) / step), 0, side - 1))
        col = int(np.clip(math.floor((half_side - y) / step), 0, side - 1))
        return row, col

    rows = np.clip(np.floor((half_side - xs) / step).astype(int), 0, side - 1)   # per col
    cols = np.clip(np.floor((half_side - ys) / step).astype(int), 0, side - 1)   # per row
    canvas = np.full((side, side), FREE, dtype='<U1')
    for cells, mark in ((grown, NEAR), (seen, OBSTACLE)):
        r, c = np.nonzero(cells)              # layer [row, col] = [+y, +x]
        canvas[rows[c], cols[r]] = mark
    for number, gap in enumerate(view.gaps[:9], start=1):
        x = gap.distance + half_length
        canvas[char(x, x * math.tan(math.radians(gap.bearing)))] = str(number)
    if goal is None:
        where = unknown_goal
    else:
        gx, gy = float(goal[0]), float(goal[1])
        distance = math.hypot(gx, gy)
        reach = max(abs(gx), abs(gy))
        if reach > half_side:                 # onto the edge, in the goal's direction
            gx, gy = gx * (half_side - 0.5 * step) / reach, gy * (half_side - 0.5 * step) / reach
        canvas[char(gx, gy)] = GOAL
        bearing = math.degrees(math.atan2(goal[1], goal[0]))
        towards = 'ahead' if abs(bearing) < 3.0 else \
            f'{abs(bearing):.0f} deg {"left" if bearing > 0 else "right"}'
        where = f'{GOAL} goal {distance:.1f} m, {towards}'
    canvas[side // 2, side // 2] = ROBOT
    legend = (f'{ROBOT} me (heading up)  {OBSTACLE} seen  {NEAR} too close  {FREE} free  '
              f'1.. gaps  {where}; {2 * half_side:.1f} m across')
    return [''.join(row) for row in canvas] + [legend]


def _seen_cells(grown, config: CostmapConfig) -> np.ndarray:
    """Return the cells of what was seen: the grown ones eroded by the inflation disc."""
    kernel = inflation_kernel(config)
    if kernel is None:
        return grown
    # Beyond the map's edge, the map mirrored: what runs out of view goes on and keeps its
    # cells up to the edge, and what ends near the edge (its returns' discs cut by it) ends
    # where it ends, as mirrored returns add nothing inside the map.
    return cv2.erode(grown.astype(np.uint8), kernel,
                     borderType=cv2.BORDER_REFLECT).astype(bool)


def _gaps(members: List[np.ndarray], res: float, min_gap: float,
          half_length: float) -> List[Gap]:
    """Return the narrowest passage between each two groups where the chassis fits."""
    gaps = []
    for i in range(len(members)):
        for j in range(i + 1, len(members)):
            a, b = members[i], members[j]
            d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
            k = int(np.argmin(d))
            pa, pb = a[k // len(b)], b[k % len(b)]
            # Between the cells' centres: their edges would make every gap a cell narrower
            # than it is (and up to 0.15 m narrower across a diagonal).
            width = float(d.flat[k])
            middle = 0.5 * (pa + pb)
            if width < min_gap or middle[0] <= 0.0:
                continue
            others = [m for n, m in enumerate(members) if n not in (i, j)]
            if others and _crosses(pa, pb, np.concatenate(others), res):
                continue
            gaps.append(Gap(math.degrees(math.atan2(middle[1], middle[0])), width,
                            max(0.0, float(middle[0]) - half_length)))
    return sorted(gaps, key=lambda g: (g.distance, g.bearing))


def _crosses(pa, pb, cells: np.ndarray, res: float) -> bool:
    """Return whether any cell lies on the segment from ``pa`` to ``pb``."""
    steps = max(2, int(math.ceil(float(np.hypot(*(pb - pa))) / (0.5 * res))) + 1)
    line = pa[None, :] + np.linspace(0.0, 1.0, steps)[:, None] * (pb - pa)[None, :]
    near = np.abs(line[:, None, :] - cells[None, :, :]).max(axis=2) <= 0.5 * res
    return bool(near.any())


def _blocking(x, y, res, way, half_length, strip, half_width) -> Blocked:
    """Return the nearest obstacle in the strip ``way``, else the nearest around the chassis."""
    sign = 1.0 if way == AHEAD else -1.0
    front = sign * x - 0.5 * res - half_length
    in_strip = (np.abs(y) - 0.5 * res <= strip) & (sign * x > 0.0)
    if in_strip.any():
        return Blocked(way, max(0.0, float(front[in_strip].min())))
    dx = np.maximum(np.abs(x) - 0.5 * res - half_length, 0.0)
    dy = np.maximum(np.abs(y) - 0.5 * res - half_width, 0.0)
    k = int(np.argmin(np.hypot(dx, dy)))
    if dx[k] >= dy[k]:
        side = AHEAD if x[k] > 0 else BEHIND
    else:
        side = LEFT if y[k] > 0 else RIGHT
    return Blocked(side, float(np.hypot(dx[k], dy[k])))


def _cm(value: float) -> float:
    return round(float(value), 2)


def _side(y: float) -> str:
    if abs(y) < 0.05:
        return 'my centre line'
    return f'{abs(y):.1f} m {"left" if y > 0 else "right"}'


def _obstacle_words(o: Obstacle) -> str:
    where = f'{o.distance:.1f} m ahead' if o.distance >= 0.05 else 'beside me'
    right, left = _side(o.right), _side(o.left)
    words = f'Something {where}, ' + (f'at {left}' if right == left else
                                      f'from {right} to {left}')
    if o.out_of_view:
        words += ', going on beyond my view ' + ' and '.join(
            'ahead' if side == AHEAD else f'to the {side}' for side in o.out_of_view)
    return words


def _gap_words(g: Gap) -> str:
    towards = 'straight ahead' if abs(g.bearing) < 3.0 else \
        f'{abs(g.bearing):.0f} degrees to the {"left" if g.bearing > 0 else "right"}'
    return f'A gap {g.width:.1f} m wide opens {towards}, {g.distance:.1f} m ahead'


def _goal_words(goal) -> List[str]:
    if goal is None:
        return []
    distance, bearing = goal
    towards = 'straight ahead' if abs(bearing) < 3.0 else \
        f'{abs(bearing):.0f} degrees to the {"left" if bearing > 0 else "right"}'
    return [f'My goal is {distance:.1f} m away, {towards}.']


def _blocked_words(b: Blocked) -> str:
    part = {AHEAD: 'front bumper', BEHIND: 'rear bumper'}.get(b.way, f'{b.way} side')
    way = b.way if b.way in (AHEAD, BEHIND) else f'on the {b.way}'
    return f'Blocked {way}: something {b.distance:.1f} m from my {part}.'
