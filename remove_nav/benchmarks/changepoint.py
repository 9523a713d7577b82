"""
``remove-nav bench changepoint``: per-update cost and memory of the online detector.

A million updates by default, on a synthetic stream: obstacle-free log-normal uncertainty
(sigma 0.5 on the log scale) with a 10x "obstacle" regime of 40 samples every 5,000 samples.
The detector is reset after every help request, as the policy node does after feedback, so
every code path runs. Target: under 100 microseconds per update, 0.2 % of the 50 ms period of
a 20 Hz control loop, and memory that does not grow with the number of updates.
"""

import argparse
import sys
import time
import tracemalloc

import numpy as np
from remove_nav.benchmarks import write_json
from remove_nav.core.changepoint import ChangepointConfig
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.monitor import HelpDetector
from tqdm import tqdm

TARGET_US = 100.0
CONTROL_PERIOD_S = 1.0 / CONTROL_HZ
BATCH = 1000
EPISODE = 5000
OBSTACLE = 40
EARLY = 1000


def synthetic_stream(n, seed=0):
    """
    Obstacle-free log-normal uncertainty with a 10x regime of OBSTACLE samples every EPISODE.

    :return: ``(n,)`` float64 [nats] and the first index of every obstacle regime.
    """
    rng = np.random.default_rng(seed)
    x = 0.02 * np.exp(0.5 * rng.standard_normal(n))
    starts = np.arange(EPISODE // 2, n, EPISODE)
    for start in starts:
        x[start:start + OBSTACLE] *= 10.0
    return x, starts


def state_bytes(asking: HelpDetector) -> int:
    """
    Size of the detector's state [bytes].

    The buffers of its arrays plus its other attributes (shallow), leaving out the last result
    it keeps for rejected samples (at most cap floats); the rule to ask holds a few numbers.
    """
    detector = asking.detector
    total = sys.getsizeof(detector) + sys.getsizeof(vars(detector))
    for name, value in vars(detector).items():
        if isinstance(value, np.ndarray):
            total += value.nbytes + sys.getsizeof(value)
        elif name != '_last':
            total += sys.getsizeof(value)
    return total


def _feed(detector, values, helps, offset=0):
    for i, x in enumerate(values):
        if detector.update(x).help:
            helps.append(offset + i)
            detector.reset()


def _time_cap(cap, updates, seed):
    window = min(ChangepointConfig().window, cap - 1)
    detector = HelpDetector(cap=cap, window=window)
    stream, _ = synthetic_stream(updates, seed)
    times = []
    for start in range(0, updates, BATCH):
        chunk = stream[start:start + BATCH].tolist()
        begin = time.perf_counter()
        _feed(detector, chunk, [])
        times.append((time.perf_counter() - begin) / len(chunk))
    return 1e6 * float(np.median(times[1:] or times))


def build_parser() -> argparse.ArgumentParser:
    """Return the options of ``remove-nav bench changepoint``."""
    parser = argparse.ArgumentParser(
        prog='remove-nav bench changepoint',
        description='Per-update cost of the online changepoint detector and the rule to ask '
                    '(what the monitor runs per sample) with the default cap, as a fraction of '
                    'the 50 ms period of a 20 Hz control loop (target under '
                    f'{TARGET_US:g} us), and its memory after 1,000 and after all updates.')
    parser.add_argument('--updates', type=int, default=1_000_000,
                        help='updates in the main run (default 1,000,000)')
    parser.add_argument('--caps', default='100,1000',
                        help='other caps to time briefly, comma-separated (default 100,1000)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the synthetic stream')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    return parser


def run(argv=None) -> dict:
    """
    Time :meth:`HelpDetector.update` over many updates and check its memory.

    That is what the monitor runs per sample: the detector's posterior and the rule to ask.

    :param argv: command-line arguments (None: ``sys.argv[1:]``).
    :return: the figures printed, as a dict (also written with ``--json``).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.updates < 2 * BATCH:
        parser.error(f'--updates must be >= {2 * BATCH}, got {args.updates}')
    try:
        caps = [int(c) for c in args.caps.split(',') if c.strip()]
    except ValueError:
        parser.error(f'--caps must be comma-separated integers, got {args.caps!r}')
    config = ChangepointConfig()
    detector = HelpDetector(config)
    stream, starts = synthetic_stream(args.updates, args.seed)
    timed = _main_run(detector, stream, args.updates)
    growth = _traced_growth(detector, stream)
    other_caps = {cap: _time_cap(cap, 20 * BATCH, args.seed) for cap in caps
                  if cap != config.cap and cap >= 2}
    result = _result(args.updates, config.cap, timed, growth, starts, other_caps)
    _print(result, args.updates, config.cap, other_caps)
    write_json(args.json, result)
    return result


def _main_run(detector, stream, updates) -> dict:
    """Feed the whole stream in batches: per-update times, requests, memory early and late."""
    helps, batch_us, memory_early = [], [], None
    with tqdm(total=updates, unit='update', unit_scale=True, desc='changepoint',
              file=sys.stderr, mininterval=0.5) as progress:
        for start in range(0, updates, BATCH):
            chunk = stream[start:start + BATCH].tolist()
            begin = time.perf_counter()
            _feed(detector, chunk, helps, start)
            batch_us.append(1e6 * (time.perf_counter() - begin) / len(chunk))
            if memory_early is None and start + len(chunk) >= EARLY:
                memory_early = state_bytes(detector)
            progress.update(len(chunk))
    return {'helps': helps, 'batch_us': np.asarray(batch_us[1:]),
            'memory_early': memory_early, 'memory_final': state_bytes(detector)}


def _traced_growth(detector, stream) -> int:
    """Bytes of traced allocations that survive 20 batches more: any leak would show here."""
    tracemalloc.start()
    _feed(detector, stream[:BATCH].tolist(), [])
    traced_before = tracemalloc.get_traced_memory()[0]
    _feed(detector, stream[:20 * BATCH].tolist(), [])
    traced_after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    return traced_after - traced_before


def _result(updates, cap, timed, growth, starts, other_caps) -> dict:
    """Return the figures of the run, as the JSON holds them."""
    helps = np.asarray(timed['helps'], dtype=np.int64)
    nearest = starts[np.maximum(np.searchsorted(starts, helps, side='right') - 1, 0)]
    delay = helps - nearest
    in_obstacle = (delay >= 0) & (delay < OBSTACLE)
    batch_us = timed['batch_us']
    median_us = float(np.median(batch_us))
    return {
        'updates': updates,
        'cap': cap,
        'update_us_median': median_us,
        'update_us_p99': float(np.percentile(batch_us, 99)),
        'fraction_of_20hz_period': median_us / (1e6 * CONTROL_PERIOD_S),
        'target_us': TARGET_US,
        'target_met': median_us < TARGET_US,
        'state_bytes_after_1k': timed['memory_early'],
        'state_bytes_after_all': timed['memory_final'],
        'memory_constant': timed['memory_early'] == timed['memory_final'],
        'tracemalloc_growth_bytes_over_20k': growth,
        'help_requests': int(len(helps)),
        'obstacle_regimes': int(len(starts)),
        'obstacle_regimes_flagged_within_5': len(set(
            nearest[(delay >= 0) & (delay < 5)].tolist())),
        'false_requests': int((~in_obstacle).sum()),
        'median_delay_samples': (float(np.median(delay[in_obstacle])) if in_obstacle.any()
                                 else None),
        'update_us_median_by_cap': {str(k): v for k, v in other_caps.items()},
    }


def _print(result, updates, cap, other_caps):
    """Print the figures as a table."""
    verdict = 'met' if result['target_met'] else 'NOT met'
    median_us = result['update_us_median']
    print(f'online changepoint detector, cap {cap}, {updates:,} updates (batches of {BATCH})')
    percent = 100 * result['fraction_of_20hz_period']
    print(f'  update median      {median_us:8.2f} us  ({percent:.3f} % of a 20 Hz period; '
          f'target < {TARGET_US:g} us: {verdict})')
    print(f'  update p99         {result["update_us_p99"]:8.2f} us  (per-batch means)')
    for other, us in other_caps.items():
        print(f'  cap {other:<6d}         {us:8.2f} us  (median, {20 * BATCH:,} updates)')
    print(f'  state after 1k     {result["state_bytes_after_1k"]:8d} B')
    print(f'  state after {updates:,} {result["state_bytes_after_all"]:8d} B  '
          f'({"constant" if result["memory_constant"] else "GREW"})')
    print(f'  tracemalloc growth {result["tracemalloc_growth_bytes_over_20k"]:8d} B over 20k '
          f'more updates')
    print(f'  help requests      {result["help_requests"]:8d}    '
          f'{result["obstacle_regimes_flagged_within_5"]} of {result["obstacle_regimes"]} 10x '
          f'regimes flagged within 5 samples, {result["false_requests"]} false')


if __name__ == '__main__':
    run()
