"""
Indoor sites: seeded layouts of corridors, rooms and doorways, as people drive a Husky in them.

A site family (``office``) gives one layout per seed. The seed picks the kind in turn
(``kinds[seed % len(kinds)]``, so consecutive seeds cover every kind) and draws the rest:

- ``corridor``: 14 to 22 m long, 1.8 to 3 m wide between the walls, closed at both ends;
  shelves, cabinets, bins and pillars along the walls leave at least 1.4 m clear; start at one
  end, goal at the other.
- ``room``: 7 to 12 by 5 to 9 m; desks, sofas, shelves, cabinets and pillars along the walls, up
  to two free-standing pillars; start near one wall, goal across the room.
- ``doorway``: two rooms side by side and a doorway 1.2 to 2.6 m wide in the wall between them;
  start in one room with the doorway in view, goal in the other, the straight way through it.

The start pose's footprint keeps ``START_CLEARANCE`` (0.5 m) from everything, the goal
``GOAL_CLEARANCE`` (the robot's half-width and 0.5 m); nothing but the walls comes within
``WAY_CLEARANCE`` of the robot's band along the straight way, and the walls keep out of it.

A blocked layout (``blocked=True``) is the layout of the same seed, the same draws, with
something new across the straight way (drawn from a random stream of its own): crates in a
corridor or a room, a curtain (pliable) across a corridor too narrow to pass crates, a cloth
(pliable) hung across a doorway or a box in a doorway wide enough to pass it. A way past always
remains: planned on the grid with the robot kept ``PASS_RADIUS`` from anything solid.

Obstacles are mappings in the scenario schema (:mod:`remove_sim.scenario` parses them), so a
layout can be written to a scenario file as it is. For planning in a site (an expert that knows
the map, goals to drive to): :meth:`Layout.grid` is its occupancy grid (0.1 m),
:meth:`Layout.plan` a shortest path on it, :meth:`Layout.random_goals` draws goals reachable from
a pose for a seed, :meth:`Layout.wall_segments` gives the walls as segments.
"""

import dataclasses
import math
from typing import Optional, Sequence, Tuple

import numpy as np
from remove_nav.core import husky
from remove_nav.core.navfn import navigation_function, ObstacleGrid

FAMILIES = ('office',)
KINDS = ('corridor', 'room', 'doorway')
CORRIDOR_WIDTH_M = (1.8, 3.0)
"""Corridor width between the walls' faces [m]."""
CORRIDOR_LENGTH_M = (14.0, 22.0)
CORRIDOR_CLEAR_M = 1.4
"""Least width [m] furniture leaves clear across a corridor."""
ROOM_SIZE_M = ((7.0, 12.0), (5.0, 9.0))
DOOR_WIDTH_M = (1.2, 2.6)
WALL_THICKNESS = 0.15
WALL_HEIGHT = 2.5
START_CLEARANCE = 0.5
"""Least distance [m] from anything to the start pose's footprint."""
GOAL_CLEARANCE = husky.HALF_WIDTH + 0.5
"""Least distance [m] from anything to the goal point: 0.5 m around the robot standing there."""
WAY_CLEARANCE = 0.25
"""Furniture keeps this far [m] beyond the robot's half-width from the straight way."""
PASS_RADIUS = 0.6
"""A blocked layout leaves a way past on which the robot's centre keeps this far [m] from
anything solid (the scripted operator's pass clearance)."""
NEW_APART = (1.0, 0.8)
"""What is new keeps 1 m from furniture within 0.8 m of the straight way: it stands in the way
on its own."""
PLAN_RADIUS = husky.HALF_WIDTH + 0.1
"""Default clearance [m] of the robot's centre on planned paths and reachable goals."""
EXPERT_CLEARANCE = 0.5
"""How far the path of an expert that knows the map keeps the robot's centre from anything
solid [m]. The chassis' corners sweep beyond its half-width when it turns in place: 0.43 m
(Nav2's inscribed radius and a margin) let 2 of 4 recorded layouts end against a wall in 10
minutes."""
GRID_RESOLUTION = 0.1

_SALT = 2026
_ROOM_MAX_DEPTH = 0.9
_CORNER = 0.95

# name, weight, length range [m], depth range [m], height [m]; ``pillar`` is square and half
# in the wall (the depth is its protrusion), ``bin`` a cylinder (the length is its diameter).
_CORRIDOR_ITEMS = (('shelf', 0.35, (0.8, 2.0), (0.3, 0.45), 1.8),
                   ('cabinet', 0.25, (0.5, 1.0), (0.4, 0.5), 1.0),
                   ('pillar', 0.25, (0.3, 0.5), None, WALL_HEIGHT),
                   ('bin', 0.15, (0.3, 0.45), None, 0.7))
_ROOM_ITEMS = (('desk', 0.3, (1.2, 1.6), (0.7, 0.8), 0.75),
               ('sofa', 0.1, (1.6, 2.2), (0.8, 0.9), 0.8),
               ('shelf', 0.25, (0.8, 2.0), (0.3, 0.45), 1.8),
               ('cabinet', 0.2, (0.5, 1.0), (0.4, 0.5), 1.0),
               ('pillar', 0.15, (0.3, 0.5), None, WALL_HEIGHT))


@dataclasses.dataclass(frozen=True)
class Door:
    """A doorway: the centre of its opening [m], its width [m] and the wall's direction [rad]."""

    x: float
    y: float
    width: float
    yaw: float


@dataclasses.dataclass(frozen=True)
class Layout:
    """
    One concrete site: walls, furniture, what is new (blocked only), start and goal.

    ``start`` is ``(x, y, yaw)`` [m, m, rad], ``goal`` ``(x, y)`` [m]; ``bounds`` is
    ``(x_min, y_min, x_max, y_max)`` of the building, walls included [m]. Obstacles are
    mappings in the scenario schema.
    """

    family: str
    kind: str
    seed: int
    blocked: bool
    start: Tuple[float, float, float]
    goal: Tuple[float, float]
    walls: Tuple[dict, ...]
    furniture: Tuple[dict, ...]
    new: Tuple[dict, ...]
    bounds: Tuple[float, float, float, float]
    description: str
    corridor_width: Optional[float] = None
    doors: Tuple[Door, ...] = ()

    @property
    def obstacles(self) -> Tuple[dict, ...]:
        """Return the walls, then the furniture, then what is new: the scenario's obstacles."""
        return self.walls + self.furniture + self.new

    def wall_segments(self) -> np.ndarray:
        """Return the walls' centre lines, ``(K, 2, 2)`` [m]; each is ``WALL_THICKNESS`` thick."""
        return np.array([[w['from'], w['to']] for w in self.walls], dtype=np.float64)

    def grid(self, resolution: float = GRID_RESOLUTION, new: bool = True,
             pliable: bool = True) -> ObstacleGrid:
        """
        Rasterise the layout: a cell is occupied when it touches an obstacle.

        :param new: include what the blocked layout added.
        :param pliable: include pliable obstacles (the robot can pass through them).
        :return: an :class:`~remove_nav.core.navfn.ObstacleGrid` over the building.
        """
        return self._field(resolution, self._pieces(new, pliable))[0]

    def plan(self, a, b, radius: float = PLAN_RADIUS, new: bool = True,
             resolution: float = GRID_RESOLUTION) -> Optional[np.ndarray]:
        """
        Plan a shortest path from ``a`` to ``b`` (``(x, y)`` [m]) on the grid, through pliables.

        The robot's centre keeps ``radius`` [m] from the centres of solid cells (Nav2's
        inscribed radius).

        :return: ``(N, 2)`` cell centres from ``a`` to ``b`` [m], or None when there is no way.
        """
        grid = self.grid(resolution, new=new, pliable=False)
        cost = navigation_function(grid, b, radius, radius, 1.0, 0.0)
        row, col, inside = grid.cells(np.asarray(a, dtype=np.float64))
        if not inside or not np.isfinite(cost[row, col]):
            return None
        path = [grid.centre(row, col)]
        rows, cols = grid.shape
        for _ in range(rows * cols):
            if cost[row, col] <= 0.0:
                break
            r0, c0 = max(row - 1, 0), max(col - 1, 0)
            window = cost[r0:min(row + 2, rows), c0:min(col + 2, cols)]
            k = int(np.argmin(window))
            row, col = r0 + k // window.shape[1], c0 + k % window.shape[1]
            path.append(grid.centre(row, col))
        path.append((float(b[0]), float(b[1])))
        return np.array(path)

    def random_goals(self, seed: int, count: int = 1, start=None, min_distance: float = 2.0,
                     max_distance: float = 20.0, clearance: float = GOAL_CLEARANCE,
                     radius: float = PLAN_RADIUS, in_view: bool = False) -> np.ndarray:
        """
        Draw goals a robot at ``start`` can reach in this layout, for a seed.

        A goal lies ``min_distance`` to ``max_distance`` [m] from ``start`` in a straight line,
        keeps ``clearance`` [m] from every obstacle, and can be reached on the grid with the
        robot's centre ``radius`` [m] from anything solid; ``in_view``: the straight way to it is
        clear of the robot's half-width too (a local controller drives it). The same seed gives
        the same goals.

        :param start: ``(x, y)`` [m]; the layout's start by default.
        :return: ``(count, 2)`` goals [m].
        :raises ValueError: when the layout has fewer such goals than ``count``.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
        if count < 1:
            raise ValueError(f'count must be at least 1, got {count}')
        start = np.asarray(self.start[:2] if start is None else start, dtype=np.float64)
        pieces = self._pieces(True, True)
        grid, near = self._field(GRID_RESOLUTION, pieces)
        solid = self._field(GRID_RESOLUTION, self._pieces(True, False))[0]
        reach = navigation_function(solid, start, radius, radius, 1.0, 0.0)
        rows, cols = np.nonzero(np.isfinite(reach) & (near >= clearance))
        centres = np.stack(grid.centre(rows, cols), axis=1)
        far = np.hypot(*(centres - start).T)
        centres = centres[(far >= min_distance) & (far <= max_distance)]
        rng = np.random.default_rng([int(seed), _SALT, 2])
        goals = []
        for goal in centres[rng.permutation(len(centres))]:
            if in_view and _clearance(self._pieces(True, False),
                                      _segment_points(start, goal)) < husky.HALF_WIDTH:
                continue
            goals.append(goal)
            if len(goals) == count:
                return np.array(goals)
        raise ValueError(f'{self.description}: only {len(goals)} of {count} goals '
                         f'{min_distance:g} to {max_distance:g} m from {tuple(start)} with '
                         f'{clearance:g} m clearance')

    def _pieces(self, new, pliable):
        pieces = self.walls + self.furniture + (self.new if new else ())
        return tuple(p for p in pieces if pliable or p['kind'] == 'solid')

    def _field(self, resolution, pieces):
        """Return the grid of ``pieces`` and each cell centre's distance to them [m]."""
        x0, y0, x1, y1 = self.bounds
        margin = 0.5
        cols = int(math.ceil((x1 - x0 + 2 * margin) / resolution))
        rows = int(math.ceil((y1 - y0 + 2 * margin) / resolution))
        grid = ObstacleGrid((x0 - margin, y0 - margin), (rows, cols), resolution)
        xs, ys = grid.centre(np.arange(rows)[:, None], np.arange(cols)[None, :])
        centres = np.stack(np.broadcast_arrays(xs, ys), axis=-1)
        near = np.full((rows, cols), np.inf)
        for piece in pieces:
            near = np.minimum(near, distance_to(piece, centres))
        grid.occupied[:] = near <= resolution * math.sqrt(0.5)
        return grid, near


@dataclasses.dataclass(frozen=True)
class SiteSpec:
    """
    A scenario file's ``site:`` section: which family, blocked or not, which kinds.

    :param family: one of ``FAMILIES``.
    :param blocked: add something new across the straight way.
    :param kinds: the kinds the seed picks from, in turn.
    """

    family: str = 'office'
    blocked: bool = False
    kinds: Tuple[str, ...] = KINDS

    def layout(self, seed: int) -> Layout:
        """Return the layout of ``seed`` (see :func:`layout`)."""
        return layout(self.family, seed, self.blocked, self.kinds)


def layout(family: str, seed: int, blocked: bool = False, kinds: Sequence[str] = KINDS) -> Layout:
    """
    Draw the layout of a site family for a seed.

    The same ``(family, seed, kinds)`` give the same layout, blocked or not; the blocked one
    only adds obstacles.

    :raises ValueError: for an unknown family or kind, or a seed that is not an integer >= 0.
    """
    if family not in FAMILIES:
        raise ValueError(f'family must be one of {list(FAMILIES)}, got {family!r}')
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise ValueError(f'kinds must be some of {list(KINDS)}, got {list(kinds)}')
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
    seed = int(seed)
    kind = kinds[seed % len(kinds)]
    family_id = FAMILIES.index(family)
    rng = np.random.default_rng([seed, _SALT, family_id])
    site = _BUILDERS[kind](rng)
    site = dataclasses.replace(site, family=family, seed=seed,
                               description=f'{family} seed {seed}: {site.description}')
    if not blocked:
        return site
    new, words = _BLOCKERS[kind](np.random.default_rng([seed, _SALT, family_id, 1]), site)
    return dataclasses.replace(site, blocked=True, new=tuple(new),
                               description=f'{site.description}; new in the way: {words}')


# --- geometry ---------------------------------------------------------------------------------
def distance_to(piece: dict, xy) -> np.ndarray:
    """
    Return the distance [m] from ground points to an obstacle's outline (0 inside).

    :param piece: an obstacle mapping in the scenario schema.
    :param xy: ``(..., 2)`` points [m].
    :return: ``(...)`` distances [m].
    """
    xy = np.asarray(xy, dtype=np.float64)
    if piece['shape'] == 'cylinder':
        return np.maximum(np.hypot(xy[..., 0] - piece['x'], xy[..., 1] - piece['y'])
                          - piece['radius'], 0.0)
    if piece['shape'] == 'wall':
        (ax, ay), (bx, by) = piece['from'], piece['to']
        cx, cy, yaw = (ax + bx) / 2, (ay + by) / 2, math.atan2(by - ay, bx - ax)
        hx, hy = math.hypot(bx - ax, by - ay) / 2, piece['thickness'] / 2
    else:
        cx, cy, yaw = piece['x'], piece['y'], piece['yaw']
        hx, hy = piece['size'][0] / 2, piece['size'][1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = xy[..., 0] - cx, xy[..., 1] - cy
    qx = np.maximum(np.abs(c * dx + s * dy) - hx, 0.0)
    qy = np.maximum(np.abs(-s * dx + c * dy) - hy, 0.0)
    return np.hypot(qx, qy)


def footprint_points(pose, step: float = 0.05) -> np.ndarray:
    """Return ``(M, 2)`` points [m] covering the Husky's footprint at ``(x, y, yaw)``."""
    return _box_points(pose[0], pose[1], pose[2], husky.LENGTH, husky.WIDTH, step)


def _box_points(cx, cy, yaw, length, width, step=0.05):
    u = np.linspace(-length / 2, length / 2, max(2, int(math.ceil(length / step)) + 1))
    v = np.linspace(-width / 2, width / 2, max(2, int(math.ceil(width / step)) + 1))
    uu, vv = np.meshgrid(u, v)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([cx + c * uu - s * vv, cy + s * uu + c * vv], axis=-1).reshape(-1, 2)


def _segment_points(a, b, step=0.02):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n = max(2, int(math.ceil(np.hypot(*(b - a)) / step)) + 1)
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def _clearance(pieces, points) -> float:
    return min((float(distance_to(p, points).min()) for p in pieces), default=math.inf)


def _wrap(angle) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def _r(value, digits=3) -> float:
    return float(round(float(value), digits))


def _wall(a, b) -> dict:
    return {'shape': 'wall', 'from': [_r(a[0]), _r(a[1])], 'to': [_r(b[0]), _r(b[1])],
            'thickness': WALL_THICKNESS, 'height': WALL_HEIGHT, 'kind': 'solid', 'name': 'wall'}


def _box(x, y, length, width, height, name, yaw=0.0, kind='solid') -> dict:
    return {'shape': 'box', 'x': _r(x), 'y': _r(y), 'yaw': _r(yaw, 4),
            'size': [_r(length), _r(width), _r(height)], 'kind': kind, 'name': name}


def _cylinder(x, y, radius, height, name) -> dict:
    return {'shape': 'cylinder', 'x': _r(x), 'y': _r(y), 'radius': _r(radius),
            'height': _r(height), 'kind': 'solid', 'name': name}


def _rectangle_walls(x0, y0, x1, y1):
    """Four walls around the inside ``[x0, x1] x [y0, y1]``, overlapping at the corners."""
    t = WALL_THICKNESS
    return [_wall((x0 - t, y0 - t / 2), (x1 + t, y0 - t / 2)),
            _wall((x0 - t, y1 + t / 2), (x1 + t, y1 + t / 2)),
            _wall((x0 - t / 2, y0 - t), (x0 - t / 2, y1 + t)),
            _wall((x1 + t / 2, y0 - t), (x1 + t / 2, y1 + t))]


# --- drawing a layout -------------------------------------------------------------------------
def _along(rng, a, b, items, max_depth, keep_out=()):
    """
    Place furniture against the wall face from ``a`` to ``b``, the room on the left of a -> b.

    :return: ``[(piece, s0, s1, depth)]``: each piece, where it runs along the face [m from
        ``a``] and how far it stands out.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    length = float(np.hypot(*(b - a)))
    t = (b - a) / length
    n = np.array([-t[1], t[0]])
    yaw = math.atan2(t[1], t[0])
    weights = np.array([item[1] for item in items])
    placed = []
    s = rng.uniform(0.2, 1.5)
    while True:
        name, _, lengths, depths, height = items[rng.choice(len(items), p=weights / weights.sum())]
        run = rng.uniform(*lengths)
        if s + run > length - 0.2:
            break
        centre = a + (s + run / 2) * t
        if name == 'pillar':
            depth = run / 2
            piece = _box(*centre, run, run, height, name, yaw=yaw)
        elif name == 'bin':
            depth = run + 0.02
            piece = _cylinder(*(centre + (run / 2 + 0.02) * n), run / 2, height, name)
        else:
            depth = rng.uniform(*depths)
            piece = _box(*(centre + (depth / 2 + 0.02) * n), run, depth, height, name, yaw=yaw)
            depth += 0.02
        blocked = any(s < k1 and s + run > k0 for k0, k1 in keep_out)
        if depth <= max_depth and not blocked:
            placed.append((piece, s, s + run, depth))
        s += run + rng.uniform(0.3, 3.0)
    return placed


def _keep(pieces, start, goal):
    """Drop pieces too near the start's footprint, the goal or the straight way."""
    foot = footprint_points(start)
    way = _segment_points(start[:2], goal, step=0.05)
    return [p for p in pieces
            if distance_to(p, foot).min() >= START_CLEARANCE
            and float(distance_to(p, goal)) >= GOAL_CLEARANCE
            and distance_to(p, way).min() >= husky.HALF_WIDTH + WAY_CLEARANCE]


def _clear_pose(walls, start, goal) -> bool:
    return (_clearance(walls, footprint_points(start)) >= START_CLEARANCE
            and _clearance(walls, np.array([goal])) >= GOAL_CLEARANCE
            and _clearance(walls, _segment_points(start[:2], goal))
            >= husky.HALF_WIDTH + WAY_CLEARANCE)


def _corridor(rng) -> Layout:
    width = rng.uniform(*CORRIDOR_WIDTH_M)
    length = rng.uniform(*CORRIDOR_LENGTH_M)
    h = width / 2
    walls = _rectangle_walls(0.0, -h, length, h)
    start, goal = (1.3, 0.0, 0.0), (length - 1.5, 0.0)
    for _ in range(20):
        pose = (1.3, rng.uniform(-0.1, 0.1), math.radians(rng.uniform(-10.0, 10.0)))
        end = (length - rng.uniform(1.3, 2.0), rng.uniform(-0.1, 0.1))
        if _clear_pose(walls, pose, end):
            start, goal = pose, end
            break
    room = width - CORRIDOR_CLEAR_M
    left = _along(rng, (length, h), (0.0, h), _CORRIDOR_ITEMS, room)
    right = _along(rng, (0.0, -h), (length, -h), _CORRIDOR_ITEMS, room)
    # Both walls share one station along the corridor: s on the left runs from the far end.
    right = [(p, s0, s1, d) for p, s0, s1, d in right
             if not any(s0 < length - l0 and s1 > length - l1 and d + dl > room
                        for _, l0, l1, dl in left)]
    furniture = _keep([p for p, *_ in left + right], start, goal)
    t = WALL_THICKNESS
    return Layout('', 'corridor', 0, False, tuple(_r(v, 4) for v in start),
                  tuple(_r(v) for v in goal), tuple(walls), tuple(furniture), (),
                  (-t, -h - t, length + t, h + t),
                  f'corridor {width:.2f} m wide, {length:.1f} m long',
                  corridor_width=_r(width))


def _room(rng) -> Layout:
    (lo_x, hi_x), (lo_y, hi_y) = ROOM_SIZE_M
    size_x, size_y = rng.uniform(lo_x, hi_x), rng.uniform(lo_y, hi_y)
    walls = _rectangle_walls(0.0, 0.0, size_x, size_y)
    start = goal = None
    for _ in range(50):
        a = np.array([rng.uniform(1.3, 2.0), rng.uniform(1.3, size_y - 1.3)])
        b = np.array([size_x - rng.uniform(1.3, 2.0), rng.uniform(1.3, size_y - 1.3)])
        if rng.random() < 0.5:
            a, b = b, a
        yaw = _wrap(math.atan2(*(b - a)[::-1]) + math.radians(rng.uniform(-20.0, 20.0)))
        if _clear_pose(walls, (*a, yaw), b):
            start, goal = (*a, yaw), tuple(b)
            break
    if start is None:
        start, goal = (2.0, size_y / 2, 0.0), (size_x - 2.0, size_y / 2)
    c = _CORNER
    placed = []
    for a, b in (((c, 0.0), (size_x - c, 0.0)), ((size_x, 0.0), (size_x, size_y)),
                 ((size_x - c, size_y), (c, size_y)), ((0.0, size_y), (0.0, 0.0))):
        placed += [p for p, *_ in _along(rng, a, b, _ROOM_ITEMS, _ROOM_MAX_DEPTH)]
    for _ in range(rng.integers(0, 3)):
        x, y = rng.uniform(1.5, size_x - 1.5), rng.uniform(1.5, size_y - 1.5)
        if rng.random() < 0.5:
            pillar = _cylinder(x, y, rng.uniform(0.15, 0.3), WALL_HEIGHT, 'pillar')
        else:
            side = rng.uniform(0.3, 0.5)
            pillar = _box(x, y, side, side, WALL_HEIGHT, 'pillar')
        if _clearance(placed, _box_points(x, y, 0.0, 1.0, 1.0)) >= 0.3:
            placed.append(pillar)
    t = WALL_THICKNESS
    return Layout('', 'room', 0, False, tuple(_r(v, 4) for v in start),
                  tuple(_r(v) for v in goal), tuple(walls), tuple(_keep(placed, start, goal)),
                  (), (-t, -t, size_x + t, size_y + t),
                  f'room {size_x:.1f} x {size_y:.1f} m')


def _doorway(rng) -> Layout:
    first, second = rng.uniform(4.0, 7.0), rng.uniform(4.0, 7.0)
    size_y = rng.uniform(*ROOM_SIZE_M[1])
    door_w = rng.uniform(*DOOR_WIDTH_M)
    t = WALL_THICKNESS
    xd, b0 = first + t / 2, first + t
    size_x = b0 + second
    yd = rng.uniform(door_w / 2 + 0.4, size_y - door_w / 2 - 0.4)
    walls = _rectangle_walls(0.0, 0.0, size_x, size_y)
    walls += [_wall((xd, -t / 2), (xd, yd - door_w / 2)),
              _wall((xd, yd + door_w / 2), (xd, size_y + t / 2))]
    start, goal = (first - 2.0, yd, 0.0), (b0 + 1.8, yd)
    room = max(0.0, door_w / 2 - husky.HALF_WIDTH - 0.2)
    for _ in range(50):
        yc = yd + rng.uniform(-room, room)
        sx = first - rng.uniform(2.0, min(3.5, first - 1.3))
        sy = yc + rng.uniform(-1.0, 1.0) * (xd - sx) * math.tan(math.radians(20.0))
        gx = b0 + rng.uniform(1.8, second - 1.3)
        gy = yc + (yc - sy) * (gx - xd) / (xd - sx)
        yaw = math.atan2(gy - sy, gx - sx) + math.radians(rng.uniform(-10.0, 10.0))
        if 1.2 <= min(sy, gy) and max(sy, gy) <= size_y - 1.2 \
                and _clear_pose(walls, (sx, sy, yaw), (gx, gy)):
            start, goal = (sx, sy, yaw), (gx, gy)
            break
    c, keep = _CORNER, 0.8
    door = (yd - door_w / 2 - keep, yd + door_w / 2 + keep)
    sides = (((c, 0.0), (first - c, 0.0), ()), ((first - c, size_y), (c, size_y), ()),
             ((0.0, size_y), (0.0, 0.0), ()), ((first, 0.0), (first, size_y), (door,)),
             ((b0 + c, 0.0), (size_x - c, 0.0), ()), ((size_x, 0.0), (size_x, size_y), ()),
             ((size_x - c, size_y), (b0 + c, size_y), ()),
             ((b0, size_y), (b0, 0.0), ((size_y - door[1], size_y - door[0]),)))
    placed = []
    for a, b, out in sides:
        placed += [p for p, *_ in _along(rng, a, b, _ROOM_ITEMS, _ROOM_MAX_DEPTH, out)]
    return Layout('', 'doorway', 0, False, tuple(_r(v, 4) for v in start),
                  tuple(_r(v) for v in goal), tuple(walls), tuple(_keep(placed, start, goal)),
                  (), (-t, -t, size_x + t, size_y + t),
                  f'two rooms {first:.1f} and {second:.1f} x {size_y:.1f} m, a doorway '
                  f'{door_w:.2f} m wide',
                  doors=(Door(_r(xd), _r(yd), _r(door_w), _r(math.pi / 2, 4)),))


_BUILDERS = {'corridor': _corridor, 'room': _room, 'doorway': _doorway}


# --- something new in the way -----------------------------------------------------------------
def _way(site):
    s, g = np.array(site.start[:2]), np.array(site.goal)
    length = float(np.hypot(*(g - s)))
    u = (g - s) / length
    return s, u, np.array([-u[1], u[0]]), length


def _passable(site, new) -> bool:
    trial = dataclasses.replace(site, new=tuple(new))
    # Occupied cells reach up to half a diagonal beyond an outline: measure from the outline.
    radius = PASS_RADIUS - GRID_RESOLUTION * math.sqrt(0.5)
    return trial.plan(site.start[:2], site.goal, radius=radius) is not None


def _fits(site, new, overlap=True) -> bool:
    """Tell whether ``new`` overlaps nothing, stands apart and keeps clear of start and goal."""
    apart, near = NEW_APART
    way = _segment_points(site.start[:2], site.goal, step=0.05)
    close = [p for p in site.furniture if distance_to(p, way).min() < near]
    for piece in new:
        pts = _box_points(piece['x'], piece['y'], piece['yaw'], *piece['size'][:2])
        if overlap and _clearance(site.obstacles, pts) < 0.05 \
                or _clearance(close, pts) < apart:
            return False
    foot = footprint_points(site.start)
    return (_clearance(new, foot) >= 2.0 * START_CLEARANCE
            and _clearance(new, np.array([site.goal])) >= GOAL_CLEARANCE)


def _crates(rng, site, near, far):
    """Crates across the straight way ``near`` to ``far`` metres on; None without a way past."""
    s, u, n, length = _way(site)
    yaw = math.atan2(u[1], u[0])
    for _ in range(20):
        d = rng.uniform(near, max(near, min(far, length - 2.5)))
        side = rng.choice([-1.0, 1.0])
        size, height = rng.uniform(0.5, 0.8), rng.uniform(0.6, 1.0)
        # How much of the robot's band (its width along the way) the first crate covers.
        cover = rng.uniform(0.25, 0.6)
        lateral = side * (husky.HALF_WIDTH - cover + size / 2)
        crates = [_box(*(s + d * u + lateral * n), size, size, height, 'crate', yaw=yaw)]
        if rng.random() < 0.6:
            behind = d + size + rng.uniform(0.05, 0.3)
            shift = lateral + side * rng.uniform(0.0, cover - 0.1)   # still in the band
            crates.append(_box(*(s + behind * u + shift * n), size, size, height, 'crate',
                               yaw=yaw))
        if _fits(site, crates) and _passable(site, crates):
            return crates
    return None


def _curtain(site, d, span, name) -> dict:
    s, u, _, _ = _way(site)
    return _box(*(s + d * u), 0.04, span, 1.8, name, yaw=math.atan2(u[1], u[0]),
                kind='pliable')


def _block_corridor(rng, site):
    _, _, _, length = _way(site)
    crates = _crates(rng, site, 3.0, length - 3.0)
    if crates is not None:
        return crates, f'{len(crates)} crate{"s" * (len(crates) > 1)}'
    for _ in range(20):
        # Hung across the corridor from wall to wall (the corridor runs along x).
        piece = _box(site.start[0] + rng.uniform(3.0, length - 3.0), 0.0, 0.04,
                     site.corridor_width, 1.8, 'curtain', kind='pliable')
        if _fits(site, [piece], overlap=False):
            break
    return [piece], 'a curtain across the corridor'


def _block_room(rng, site):
    _, _, _, length = _way(site)
    crates = _crates(rng, site, max(2.5, 0.35 * length), 0.65 * length)
    if crates is not None:
        return crates, f'{len(crates)} crate{"s" * (len(crates) > 1)}'
    return [_curtain(site, 0.5 * length, 2.0, 'curtain')], 'a curtain across the way'


def _block_doorway(rng, site):
    door = site.doors[0]
    s, u, n, _ = _way(site)
    d = (door.x - s[0]) / u[0]
    crossing = s + d * u
    if rng.random() < 0.75:
        for _ in range(12):
            size, height = rng.uniform(0.4, 0.55), rng.uniform(0.6, 0.9)
            side = rng.choice([-1.0, 1.0])
            y = crossing[1] + side * (husky.HALF_WIDTH - rng.uniform(0.25, 0.5) + size / 2)
            box = [_box(door.x, y, size, size, height, 'box')]
            if _fits(site, box) and _passable(site, box):
                return box, 'a box in the doorway'
    cloth = _box(door.x, door.y, 0.04, door.width + 0.1, 1.8, 'cloth', kind='pliable')
    return [cloth], 'a cloth hung across the doorway'


_BLOCKERS = {'corridor': _block_corridor, 'room': _block_room, 'doorway': _block_doorway}
