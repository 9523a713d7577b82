"""
``remove-nav bench costmap``: the cost map update time for a 720-beam scan, and the features.

The scan is synthetic but realistic: a 360-degree, 720-beam LiDAR in a 10 m x 8 m room with a
doorway (its beams see nothing: +inf), a pillar, range noise and a few dropouts (NaN). Target:
one update under 0.3 ms, 0.3 % of the 100 ms period of a 10 Hz LiDAR.
"""

import argparse
import math
import time

import numpy as np

from remove_nav.benchmarks import write_json
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.features import PCAFeaturizer

BEAMS = 720
TARGET_MS = 0.3
SCAN_PERIOD_S = 0.1
RANGE_MIN, RANGE_MAX = 0.1, 30.0
ROOM = (0.0, 10.0, 0.0, 8.0)          # x_min, x_max, y_min, y_max [m]
DOORWAY = (6.0, 7.2)                  # x range of the gap in the top wall [m]
PILLAR = (6.5, 3.0, 0.3)              # centre x, y and radius [m]
POSE = (3.0, 2.5, 0.3)                # robot x, y [m], yaw [rad]
GOAL = (9.0, 7.0)


def room_scan(pose=POSE, seed=0):
    """
    Return the ranges a LiDAR at ``pose`` sees in the benchmark room.

    :return: ``(BEAMS,)`` float32 ranges [m], +inf through the doorway, a few NaN.
    """
    rng = np.random.default_rng(seed)
    x, y, yaw = pose
    angles = yaw - math.pi + np.arange(BEAMS) * (2 * math.pi / BEAMS)
    dx, dy = np.cos(angles), np.sin(angles)
    ranges = np.full(BEAMS, np.inf)
    x_min, x_max, y_min, y_max = ROOM
    with np.errstate(divide='ignore', invalid='ignore'):
        for wall, origin, direction, along, other, extent in (
                (x_min, x, dx, y, dy, (y_min, y_max)), (x_max, x, dx, y, dy, (y_min, y_max)),
                (y_min, y, dy, x, dx, (x_min, x_max)), (y_max, y, dy, x, dx, (x_min, x_max))):
            t = (wall - origin) / direction
            hit_along = along + t * other
            ok = (t > 0) & np.isfinite(t) & (hit_along >= extent[0]) & (hit_along <= extent[1])
            if wall == y_max:
                ok &= ~((hit_along > DOORWAY[0]) & (hit_along < DOORWAY[1]))
            ranges = np.where(ok & (t < ranges), t, ranges)
    px, py, radius = PILLAR
    # ray-circle: |o + t d - c|^2 = r^2
    ox, oy = x - px, y - py
    b = ox * dx + oy * dy
    disc = b * b - (ox * ox + oy * oy - radius * radius)
    t_pillar = -b - np.sqrt(np.maximum(disc, 0.0))
    ranges = np.where((disc >= 0) & (t_pillar > 0) & (t_pillar < ranges), t_pillar, ranges)
    ranges = ranges + rng.normal(0.0, 0.01, BEAMS)
    ranges[rng.random(BEAMS) < 0.01] = np.nan
    return ranges.astype(np.float32)


def _time(fn, repeats, warmup):
    for _ in range(warmup):
        fn()
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - start
    return 1e3 * float(np.median(times)), 1e3 * float(np.percentile(times, 95))


def run(argv=None) -> dict:
    """
    Time :meth:`CostmapBuilder.update` and :meth:`PCAFeaturizer.transform_one`.

    :param argv: command-line arguments (None: ``sys.argv[1:]``).
    :return: the figures printed, as a dict (also written with ``--json``).
    """
    parser = argparse.ArgumentParser(
        prog='remove-nav bench costmap',
        description=f'Cost map update time for a {BEAMS}-beam scan with the default map size, '
                    f'as a fraction of the 100 ms period of a 10 Hz LiDAR (target under '
                    f'{TARGET_MS} ms), and the per-step PCA feature cost (k = 16).')
    parser.add_argument('--repeats', type=int, default=3000,
                        help='timed updates after the warm-up (default 3000)')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f'--repeats must be >= 1, got {args.repeats}')

    config = CostmapConfig()
    builder = CostmapBuilder(config)
    ranges = room_scan()
    increment = 2 * math.pi / BEAMS
    stamp = [100.0]

    def update():
        stamp[0] += SCAN_PERIOD_S
        return builder.update(ranges, -math.pi, increment, RANGE_MIN, RANGE_MAX,
                              robot_pose=POSE, goal=GOAL, intensities=(), stamp=stamp[0],
                              now=stamp[0] + 0.01)

    warmup = min(200, args.repeats)
    update_median, update_p95 = _time(update, args.repeats, warmup)
    obstacle_cells = int(builder.obstacle_layer.sum())

    # Obstacle-free maps at random headings and goals, like the demonstrations.
    rng = np.random.default_rng(0)
    free = np.full(BEAMS, np.inf, dtype=np.float32)
    maps, distances = [], []
    for _ in range(400):
        goal = rng.uniform(-20.0, 20.0, 2)
        maps.append(builder.update(free, -math.pi, increment, RANGE_MIN, RANGE_MAX,
                                   robot_pose=(0.0, 0.0, rng.uniform(-math.pi, math.pi)),
                                   goal=goal).copy())
        distances.append(float(np.hypot(*goal)))
    featurizer = PCAFeaturizer(k=16).fit(np.stack(maps), np.array(distances))
    grid = maps[0]
    features_median, features_p95 = _time(
        lambda: featurizer.transform_one(grid, distances[0]), args.repeats, warmup)

    result = {
        'update_ms_median': update_median,
        'update_ms_p95': update_p95,
        'fraction_of_10hz_period': update_median / (1e3 * SCAN_PERIOD_S),
        'beams': BEAMS,
        'size_cells': config.size_cells,
        'resolution_m': config.resolution,
        'inflation_radius_m': config.inflation_radius,
        'obstacle_cells': obstacle_cells,
        'target_ms': TARGET_MS,
        'target_met': update_median < TARGET_MS,
        'features_k': featurizer.k,
        'features_ms_median': features_median,
        'features_ms_p95': features_p95,
        'repeats': args.repeats,
    }
    size = config.size_cells
    verdict = 'met' if result['target_met'] else 'NOT met'
    print(f'cost map, {BEAMS}-beam scan, {size} x {size} cells of {config.resolution:g} m, '
          f'inflation {config.inflation_radius:g} m, {args.repeats} repeats')
    print(f'  update median        {update_median:8.4f} ms  '
          f'({100 * update_median / (1e3 * SCAN_PERIOD_S):.3f} % of a 10 Hz period; target < '
          f'{TARGET_MS} ms: {verdict})')
    print(f'  update p95           {update_p95:8.4f} ms')
    print(f'  features median      {features_median:8.4f} ms  (k = {featurizer.k}, '
          f'p95 {features_p95:.4f} ms)')
    write_json(args.json, result)
    return result
