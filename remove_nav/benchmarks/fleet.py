"""
``remove-nav bench fleet``: how long robots wait for one person as the fleet grows.

For each fleet size it runs ``remove-nav demo --robots N --no-llm`` (N robots in scenario2,
seeds SEED..SEED+N-1, one scripted person answering one request at a time with the reply delay
of the benchmarks, everything in one deterministic lockstep) in its own process, and reads its
``fleet.json``: per robot the time each help request waited for its answer, whether every goal
was reached, answers that reached the wrong robot, and the person's busy fraction. The waits
are sim time, so they do not depend on how fast this machine runs the fleet; the real-time
factor says how fast it did.
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

from remove_nav.benchmarks import write_json


def _sizes(text):
    try:
        sizes = [int(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'fleet sizes must be integers like 1,2,4, got {text!r}')
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f'fleet sizes must be at least 1, got {text!r}')
    return sizes


def run_size(robots: int, seed: int, scenario: str, out: pathlib.Path) -> dict:
    """One fleet run in its own process; its ``fleet.json`` with the wall time."""
    folder = out / f'robots{robots}'
    cmd = [sys.executable, '-m', 'remove_nav', 'demo', '--robots', str(robots), '--no-llm',
           '--scenario', scenario, '--seed', str(seed), '--out', str(folder)]
    started = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True)
    path = folder / 'fleet.json'
    if not path.is_file():
        tail = (done.stderr or done.stdout)[-800:]
        raise SystemExit(f'bench fleet: the {robots}-robot run wrote no fleet.json '
                         f'(exit {done.returncode}):\n{tail}')
    fleet = json.loads(path.read_text())
    fleet['bench_wall_s'] = round(time.monotonic() - started, 1)
    return fleet


def summarise(fleet: dict) -> dict:
    robots = fleet['robots'].values()
    waits = np.array([w for r in robots for w in r['waited_s']], dtype=float)
    asks = [r['help_requests'] for r in robots]
    return {
        'robots': len(fleet['robots']),
        'reached': sum('reached' in r['outcome'] for r in robots),
        'help_requests_per_robot': float(np.mean(asks)) if asks else 0.0,
        'wait_mean_s': float(waits.mean()) if waits.size else None,
        'wait_p90_s': float(np.percentile(waits, 90)) if waits.size else None,
        'wait_max_s': float(waits.max()) if waits.size else None,
        'answers_to_other_robots': sum(r['answers_to_other_robots'] for r in robots),
        'operator_busy_fraction': fleet['operator']['busy_fraction'],
        'real_time_factor': fleet['real_time_factor'],
        'wall_time_s': fleet['bench_wall_s'],
    }


def run(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        prog='remove-nav bench fleet',
        description='Waiting times for one person answering N robots (remove-nav demo --robots '
                    'N --no-llm per size, each in its own process).')
    parser.add_argument('--robots', type=_sizes, default=[1, 2, 4], metavar='N,N,...',
                        help='fleet sizes (default 1,2,4; 8 takes minutes on 2 cores)')
    parser.add_argument('--seed', type=int, default=0, help='seed of robot1 (default 0)')
    parser.add_argument('--scenario', default='scenario2', help='scenario (default scenario2)')
    parser.add_argument('--out', metavar='DIR', help='keep the runs here (default: a temp dir)')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix='bench-fleet-') as tmp:
        out = pathlib.Path(args.out or tmp)
        rows = []
        for n in args.robots:
            print(f'bench fleet: {n} robot(s) ...', file=sys.stderr, flush=True)
            rows.append(summarise(run_size(n, args.seed, args.scenario, out)))
    lines = [f'{"robots":>6} {"reached":>8} {"asks/robot":>10} {"wait mean":>10} '
             f'{"p90":>6} {"max":>6} {"busy":>6} {"wrong robot":>11} {"x real time":>11}']
    for r in rows:
        lines.append(f'{r["robots"]:>6} {r["reached"]:>4}/{r["robots"]:<3} '
                     f'{r["help_requests_per_robot"]:>10.2f} {r["wait_mean_s"] or 0:>9.2f}s '
                     f'{r["wait_p90_s"] or 0:>5.2f}s {r["wait_max_s"] or 0:>5.2f}s '
                     f'{r["operator_busy_fraction"]:>6.1%} {r["answers_to_other_robots"]:>11} '
                     f'{r["real_time_factor"]:>10.2f}x')
    print('\n'.join(lines))
    results = {'sizes': rows, 'scenario': args.scenario, 'seed': args.seed}
    write_json(args.json, results)
    return results


if __name__ == '__main__':
    run()
