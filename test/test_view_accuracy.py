"""
How right the help requests' views are, against the simulated world's ground truth.

Real episodes run in-process (:func:`~remove_nav.runners.episode.run_episode`) in six
scenarios, outdoors and in office sites; every help request the loop publishes carries a
``view`` built from the robot's own cost map. For each one the test computes, from the world's
obstacles (their footprints, those taller than the laser's plane) at the pose of the scan the
view was built from, what is within the view:

- what the laser sees: where its beams (the simulator's bearings, cast from ``base_link`` as
  the simulator casts them) first meet a footprint, inside the cost map's square and ahead
  of the robot's own row of cells, grouped as the view groups them (what the chassis could
  not pass between is one). A face seen edge on is not seen; a face just beyond the view's
  edge, within three standard deviations of the laser's range noise, may be (its returns
  may fall inside), so there it may reach the edge;
- the solids it sees: the footprints of those obstacles, clipped to the view. An edge of
  the view lies in the solid, between what the laser saw of it and the solid's own edge (a
  wall's filled inside corner is wall), so an edge is right within 0.15 m of that range.

It measures, per described obstacle, its near distance from the front bumper and its left
and right edges (an edge out of view ahead must reach the view's edge), and per described
gap its bearing, width (between what the laser sees and between the solids) and distance from
the bumper, and whether the chassis passes between the solids. The issue's acceptance: over
at least 200 requests, every edge and gap within 0.15 m and 10 degrees, and no gap given that
the chassis cannot pass.
"""

import dataclasses
import math
import time
from typing import List, Optional, Tuple

import cv2
import numpy as np
import pytest

from remove_nav.core import husky
from remove_nav.core.costmap import CostmapConfig, inflation_kernel, obstacle_groups, \
    point_to_cell

EDGE_M = 0.15
BEARING_DEG = 10.0
MIN_REQUESTS = 200

# Seeds per scenario: just enough for MIN_REQUESTS with a few to spare.
SCENARIO_SEEDS = {'scenario1': range(6), 'scenario2': range(6), 'scenario3': range(6),
                  'tree': range(6), 'boat': range(6), 'office_blocked': range(6)}

# Nobody answers (the benchmark's RE-MOVE without feedback) and the robot moves on after a
# short wait: it asks again and again on its way, each request at a new view, far more
# requests per simulated second than answered episodes give.
HELP_TIMEOUT_S = 1.0
GIVE_UP_S = 4.0

OUTLINE_STEP_M = 0.01      # spacing of the sampled solid outlines (gap widths)
CROSSING_M = 0.03          # a third group this close to a gap's narrowest line lies across it
# Between parallel faces every line across is the narrowest: the described middle may be on
# any line within this of the narrowest width.
NARROWEST_SLACK_M = 0.03

CONFIG = CostmapConfig()
HALF_SIDE = 0.5 * CONFIG.size_cells * CONFIG.resolution
# The view's obstacles are of its cells ahead of base_link, whose centres are ahead: what
# lies in the robot's own row of cells (within half a cell ahead) is beside it.
AHEAD_M = 0.5 * CONFIG.resolution
# A face this many standard deviations of the laser's range noise beyond the view's edge
# may give returns inside it.
NOISE_SIGMAS = 3.0


@dataclasses.dataclass
class Request:
    """One published help request and what the world held when its view was scanned."""

    scenario: str
    seed: int
    index: int
    view: dict
    scan_pose: Tuple[float, float, float]
    outlines: List[np.ndarray]       # world-frame footprints the laser's plane cuts
    beams: np.ndarray                # the laser's beam bearings in base_link [rad]
    noise: float                     # the standard deviation of its ranges [m]


@dataclasses.dataclass
class Check:
    """
    One described value against the truth.

    Right within ``tolerance`` of any value between ``true`` (what the laser sees of it) and
    ``solid`` (the same of the solids' footprints clipped to the view; None: ``true`` only);
    or, with ``at_least``, a true value of at least that.
    """

    request: Request
    field: str
    described: float
    true: float
    tolerance: float = 0.0
    at_least: Optional[float] = None
    solid: Optional[float] = None

    @property
    def error(self) -> float:
        """Return how far [m or deg] the described value is from the true range."""
        low, high = sorted((self.true, self.true if self.solid is None else self.solid))
        return max(0.0, low - self.described, self.described - high)

    @property
    def ok(self) -> bool:
        if self.at_least is not None:
            return self.true >= self.at_least
        return self.error <= self.tolerance


def collect_requests() -> List[Request]:
    """Drive the scenarios' episodes and return every help request they published."""
    import torch
    from remove_nav.core.loop import LoopConfig
    from remove_nav.core.policy import EnsemblePolicy
    from remove_nav.runners.episode import run_episode
    from remove_sim import HuskyWorld, load_scenario

    torch.set_num_threads(1)
    policy = EnsemblePolicy.load_default()
    config = dataclasses.replace(LoopConfig(), help_timeout_s=HELP_TIMEOUT_S)
    requests = []
    for name, seeds in SCENARIO_SEEDS.items():
        for seed in seeds:
            with HuskyWorld(load_scenario(name), seed=seed) as world:
                result = run_episode(world, policy, None, None, seed=seed, config=config,
                                     give_up_s=GIVE_UP_S)
                scenario = world.scenario
            scan_every = max(1, int(round(config.control_hz / scenario.lidar.rate_hz)))
            outlines = [o.footprint() for o in scenario.obstacles
                        if o.height > scenario.lidar.height]
            beams, noise = beam_bearings(scenario.lidar), scenario.lidar.noise_std
            for index, help_event in enumerate(result.helps):
                requests.append(Request(name, seed, index, help_event.request['view'],
                                        scan_pose(result.poses, help_event.time,
                                                  config.control_hz, scan_every), outlines,
                                        beams, noise))
    return requests


def scan_pose(poses: np.ndarray, t: float, control_hz: float, scan_every: int):
    """
    Return the pose of the last scan before a request at ``t``.

    The view is of the last cost map, up to one scan period older than the request's pose; a
    robot still moving (or turning) would shift the truth by up to 0.1 s of its motion.
    """
    tick = int(round(t * control_hz))
    return tuple(poses[tick - tick % scan_every])


def to_base_link(points: np.ndarray, pose) -> np.ndarray:
    """Return world-frame ``points`` in ``base_link`` at ``pose``."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = points - np.array([x, y])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def beam_bearings(lidar) -> np.ndarray:
    """Return the bearings [rad] of the laser's beams (the simulator scans from base_link)."""
    return lidar.angle_min + np.arange(lidar.beams) * lidar.angle_increment


def clip(polygon: np.ndarray, x_min: float = -HALF_SIDE) -> np.ndarray:
    """Return a convex polygon clipped to the view's square (and to ``x >= x_min``)."""
    for axis, sign, bound in ((0, 1.0, HALF_SIDE), (0, -1.0, -x_min), (1, 1.0, HALF_SIDE),
                              (1, -1.0, HALF_SIDE)):
        kept = []
        for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
            a_in, b_in = sign * a[axis] <= bound, sign * b[axis] <= bound
            if a_in:
                kept.append(a)
            if a_in != b_in:
                kept.append(a + (sign * bound - a[axis]) / (b[axis] - a[axis]) * (b - a))
        polygon = np.array(kept).reshape(-1, 2)
        if not len(polygon):
            break
    return polygon


def sampled_outline(polygon: np.ndarray) -> np.ndarray:
    """Return points ``OUTLINE_STEP_M`` apart along a closed polygon's edges."""
    pieces = [np.zeros((0, 2))]
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / OUTLINE_STEP_M)))
        pieces.append(a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a))
    return np.concatenate(pieces)


def beam_hits(polygons: List[np.ndarray], bearings: np.ndarray,
              beyond: float = 0.0) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return where the laser's beams first meet a footprint, and whose it is, within the view.

    The laser is at ``base_link``'s origin, as the simulator casts it: a face seen edge on
    (along a beam) is not seen, as no beam meets it but at its near corner.

    :param beyond: how far [m] beyond the view's square a hit may be.
    """
    direction = np.stack([np.cos(bearings), np.sin(bearings)], axis=1)
    reach = np.full(len(bearings), np.inf)
    owner = np.full(len(bearings), -1)
    for n, polygon in enumerate(polygons):
        edge = np.roll(polygon, -1, axis=0) - polygon
        den = direction[:, None, 0] * edge[None, :, 1] - direction[:, None, 1] * edge[None, :, 0]
        with np.errstate(divide='ignore', invalid='ignore'):
            s = (polygon[None, :, 0] * edge[None, :, 1]
                 - polygon[None, :, 1] * edge[None, :, 0]) / den
            u = (polygon[None, :, 0] * direction[:, None, 1]
                 - polygon[None, :, 1] * direction[:, None, 0]) / den
        hit = (np.abs(den) > 1e-12) & (s > 0.0) & (u >= 0.0) & (u <= 1.0)
        first = np.where(hit, s, np.inf).min(axis=1)
        closer = first < reach
        reach[closer], owner[closer] = first[closer], n
    found = np.isfinite(reach)
    points = direction[found] * reach[found, None]
    inside = (np.abs(points) < HALF_SIDE + beyond).all(axis=1)
    return points[inside], owner[found][inside]


@dataclasses.dataclass
class Part:
    """
    A true group: the points the laser sees of it ahead, and its solids' footprints.

    ``noisy``: what it sees of it just beyond the view's edge, within the ranges' noise (on
    the edge): a return from there may lie in the view, so the view may hold it.
    """

    points: np.ndarray
    noisy: np.ndarray
    solids: List[np.ndarray]      # footprints clipped to the view
    owners: frozenset

    def solid_ahead(self) -> np.ndarray:
        """Return the corners of the solids' footprints clipped to the view ahead."""
        return np.concatenate([clip(s, AHEAD_M) for s in self.solids] + [np.zeros((0, 2))])


def true_parts(request: Request) -> List[Part]:
    """
    Return what is within the view, grouped as the view groups it, ahead.

    The groups are of the beams' returns inside the view, by their cells grown by the
    inflation disc: two things are one when the chassis could not pass between them (as
    the description's definition is); the edges measured on each stay the continuous truth.
    """
    polygons = [to_base_link(p, request.scan_pose) for p in request.outlines]
    points, owner = beam_hits(polygons, request.beams, NOISE_SIGMAS * request.noise)
    noisy = (np.abs(points) >= HALF_SIDE).any(axis=1)
    points = np.clip(points, -HALF_SIDE + 1e-6, HALF_SIDE - 1e-6)
    if not len(points):
        return []
    size = CONFIG.size_cells
    cells = np.array([point_to_cell(x, y, CONFIG) for x, y in points]).reshape(-1, 2)
    occupied = np.zeros((size, size), np.uint8)
    occupied[cells[:, 0], cells[:, 1]] = 1
    labels, count = obstacle_groups(cv2.dilate(occupied, inflation_kernel(CONFIG)))
    label = labels[cells[:, 0], cells[:, 1]]
    parts = []
    for g in range(1, count + 1):
        mine = (label == g) & (points[:, 0] >= AHEAD_M)
        if (mine & ~noisy).any():
            owners = frozenset(int(n) for n in owner[label == g])
            parts.append(Part(points[mine & ~noisy], points[mine & noisy],
                              [clip(polygons[n]) for n in sorted(owners)], owners))
    return parts


def containment_miss(obstacle: dict, part: np.ndarray) -> float:
    """Return how far [m] a true part sticks out of a described obstacle's extent."""
    return max(0.0, part[:, 1].max() - obstacle['left']) + \
        max(0.0, obstacle['right'] - part[:, 1].min()) + \
        max(0.0, obstacle['distance'] - bumper_distance(part))


def bumper_distance(part: np.ndarray) -> float:
    """Return the distance [m] from the front bumper to a part's near side (0 beside it)."""
    return max(0.0, float(part[:, 0].min()) - husky.HALF_LENGTH)


def match_obstacles(described: List[dict], parts: List[Part]) -> List[List[Part]]:
    """
    Give each true part to the described obstacle it lies in (a group may merge several).

    A part goes to the obstacle it sticks out of least; of those it fits, the one whose near
    side is nearest its own (a crate before a wall fits in the wall's width too).
    """
    matched = [[] for _ in described]
    for part in parts:
        if not described:
            break
        best = min(range(len(described)), key=lambda i: (
            round(containment_miss(described[i], part.points), 3),
            abs(described[i]['distance'] - bumper_distance(part.points))))
        matched[best].append(part)
    return matched


def obstacle_checks(request: Request, obstacle: dict, parts: List[Part]) -> List[Check]:
    """Return the checks of one described obstacle against the true parts it groups."""
    if not parts:
        return [Check(request, 'obstacle (none true)', 1.0, 0.0)]
    seen = np.concatenate([p.points for p in parts])
    solid = np.concatenate([seen] + [p.noisy for p in parts] + [p.solid_ahead() for p in parts])
    checks = [Check(request, 'obstacle distance', obstacle['distance'], bumper_distance(seen),
                    EDGE_M, solid=bumper_distance(solid)),
              Check(request, 'obstacle left', obstacle['left'], float(seen[:, 1].max()),
                    EDGE_M, solid=float(solid[:, 1].max())),
              Check(request, 'obstacle right', obstacle['right'], float(seen[:, 1].min()),
                    EDGE_M, solid=float(solid[:, 1].min()))]
    if 'ahead' in obstacle['out_of_view']:
        checks.append(Check(request, 'obstacle beyond view ahead', HALF_SIDE,
                            float(seen[:, 0].max()), EDGE_M, solid=float(solid[:, 0].max())))
    return checks


@dataclasses.dataclass
class Passage:
    """
    The narrowest passage between two true parts.

    Its width between what the laser sees and between the solids (what the chassis must
    pass), and the middles of its lines.
    """

    width: float
    solid_width: float
    middles: np.ndarray

    def bearings(self) -> np.ndarray:
        return np.degrees(np.arctan2(self.middles[:, 1], self.middles[:, 0]))

    def distances(self) -> np.ndarray:
        return np.maximum(0.0, self.middles[:, 0] - husky.HALF_LENGTH)


def passages(parts: List[Part]) -> List[Passage]:
    """Return the narrowest passage of each two parts, ahead, where no third lies across it."""
    found = []
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            a, b = parts[i].points, parts[j].points
            d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
            k = int(np.argmin(d))
            pa, pb = a[k // len(b)], b[k % len(b)]
            middle = 0.5 * (pa + pb)
            others = [p.points for n, p in enumerate(parts) if n not in (i, j)]
            if middle[0] <= 0.0 or (others and crosses(pa, pb, np.concatenate(others))):
                continue
            ia, ib = np.nonzero(d <= d.flat[k] + NARROWEST_SLACK_M)
            found.append(Passage(float(d.flat[k]), solid_width(parts[i], parts[j]),
                                 0.5 * (a[ia] + b[ib])))
    return found


def solid_width(a: Part, b: Part) -> float:
    """Return the narrowest distance [m] between two parts' solids within the view (0: one)."""
    if a.owners & b.owners:
        return 0.0
    sa, sb = (np.concatenate([sampled_outline(s) for s in p.solids if len(s)])
              for p in (a, b))
    return float(np.hypot(sa[:, None, 0] - sb[None, :, 0], sa[:, None, 1] - sb[None, :, 1]).min())


def crosses(pa: np.ndarray, pb: np.ndarray, points: np.ndarray) -> bool:
    """Return whether any point lies within ``CROSSING_M`` of the segment ``pa``-``pb``."""
    along = pb - pa
    u = np.clip((points - pa) @ along / max(float(along @ along), 1e-12), 0.0, 1.0)
    return bool((np.hypot(*(points - (pa + u[:, None] * along)).T) < CROSSING_M).any())


def gap_checks(request: Request, gap: dict, true_passages: List[Passage]) -> List[Check]:
    """Return the checks of one described gap against the true passage nearest it."""
    if not true_passages:
        return [Check(request, 'gap (none true)', 1.0, 0.0)]

    def mismatch(passage):
        return np.abs(passage.bearings() - gap['bearing']) / BEARING_DEG + \
            np.abs(passage.distances() - gap['distance']) / EDGE_M

    passage = min(true_passages, key=lambda p: mismatch(p).min())
    line = int(np.argmin(mismatch(passage)))
    return [Check(request, 'gap bearing', gap['bearing'], passage.bearings()[line], BEARING_DEG),
            Check(request, 'gap width', gap['width'], passage.width, EDGE_M,
                  solid=passage.solid_width),
            Check(request, 'gap distance', gap['distance'], passage.distances()[line], EDGE_M),
            Check(request, 'gap passable (solid width)', 2.0 * husky.HALF_WIDTH,
                  passage.solid_width, at_least=2.0 * husky.HALF_WIDTH)]


def request_checks(request: Request) -> List[Check]:
    """Return every check of one request's view."""
    parts = true_parts(request)
    obstacles = request.view['obstacles']
    checks = []
    for obstacle, matched in zip(obstacles, match_obstacles(obstacles, parts)):
        checks += obstacle_checks(request, obstacle, matched)
    true_passages = passages(parts)
    for gap in request.view['gaps']:
        checks += gap_checks(request, gap, true_passages)
    return checks


def failure_lines(checks: List[Check]) -> List[str]:
    """Return one readable line per failed check, worst first."""
    failed = sorted((c for c in checks if not c.ok), key=lambda c: -c.error)
    return [f'{c.request.scenario} seed {c.request.seed} request {c.request.index}: '
            f'{c.field} described {c.described:.3f}, true {c.true:.3f}' for c in failed]


def summary_lines(checks: List[Check]) -> List[str]:
    """
    Return, per field, how many were checked, the fraction right and the worst.

    The worst error beyond the true range, and from what the laser sees alone; for a lower
    bound, the least true value.
    """
    lines = []
    for field in sorted({c.field for c in checks}):
        mine = [c for c in checks if c.field == field]
        right = sum(c.ok for c in mine) / len(mine)
        if mine[0].at_least is not None:
            worst = f'least {min(c.true for c in mine):.3f} (at least {mine[0].at_least:.3f})'
        else:
            worst = f'worst error {max(c.error for c in mine):.3f}, from what is seen ' \
                f'{max(abs(c.described - c.true) for c in mine):.3f}'
        lines.append(f'{field}: {len(mine)} checked, {right:.3f} right, {worst}')
    return lines


@pytest.mark.slow
def test_views_match_the_world():
    started = time.monotonic()
    requests = collect_requests()
    checks = [c for request in requests for c in request_checks(request)]
    fraction = sum(c.ok for c in checks) / len(checks)
    print(f'\n{len(requests)} requests, {len(checks)} checks, {fraction:.4f} right, '
          f'{time.monotonic() - started:.1f} s')
    print('\n'.join(summary_lines(checks) + failure_lines(checks)))
    assert len(requests) >= MIN_REQUESTS
    assert fraction == 1.0, '\n'.join(failure_lines(checks))
