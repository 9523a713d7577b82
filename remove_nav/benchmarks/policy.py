"""
``remove-nav bench policy``: what one control step of the policy costs.

Per step: the PCA features of a cost map, the K members' forward pass and the uncertainty
decomposition, as the ``policy`` node runs them; measured on cost maps built from synthetic
720-beam scans, reported as median and p95 and as a fraction of a 50 ms control period
(Nav2's 20 Hz controller). Target: under 1 % (0.5 ms).
"""

import argparse
import math
import time

import numpy as np
from remove_nav.benchmarks import write_json
from remove_nav.core.actions import load_action_set
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.features import PCAFeaturizer
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.policy import EnsemblePolicy, PolicyConfig
from remove_nav.core.uncertainty import decompose
import torch

CONTROL_PERIOD_S = 1.0 / CONTROL_HZ
TARGET_FRACTION = 0.01
BEAMS = 720
_MAPS = 64


def _scan_maps(builder, rng, n):
    """``n`` cost maps and goal distances from random scans: free space and some obstacles."""
    increment = 2 * math.pi / BEAMS
    maps, distances = [], []
    for i in range(n):
        ranges = np.full(BEAMS, np.inf)
        if i % 2:
            start = rng.integers(0, BEAMS)
            width = rng.integers(10, 120)
            ranges[(start + np.arange(width)) % BEAMS] = rng.uniform(0.8, 3.5)
        distance = rng.uniform(1.0, 20.0)
        bearing = rng.uniform(-math.pi, math.pi)
        maps.append(builder.update(ranges, -math.pi, increment, 0.1, 30.0, (0.0, 0.0, 0.0),
                                   (distance * math.cos(bearing), distance * math.sin(bearing))))
        distances.append(distance)
    return np.stack(maps), np.array(distances, dtype=np.float32)


def _fresh_policy(rng):
    """Make a default-size policy, untrained, its PCA fitted on random scan maps."""
    builder = CostmapBuilder(CostmapConfig())
    config = PolicyConfig()
    maps, distances = _scan_maps(builder, rng, max(200, config.components))
    featurizer = PCAFeaturizer(k=config.components).fit(maps, distances)
    return EnsemblePolicy(featurizer, load_action_set('husky'), config)


def _timed(fn, inputs, steps, warmup):
    """Per-call wall time of ``fn(*inputs[i % len])`` [s], after ``warmup`` untimed calls."""
    clock = time.perf_counter
    for i in range(warmup):
        fn(*inputs[i % len(inputs)])
    out = np.empty(steps)
    for i in range(steps):
        args = inputs[i % len(inputs)]
        t0 = clock()
        fn(*args)
        out[i] = clock() - t0
    return out


def _stats(seconds):
    return 1e3 * float(np.median(seconds)), 1e3 * float(np.percentile(seconds, 95))


def run(argv=None) -> dict:
    args = _parse_args(argv)
    # One intra-op thread, as in the node: a second one only spins against the other processes
    # on a small robot computer (and only the torch comparison row uses torch at all).
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    policy, source = _load_policy(args.model, rng)
    times = _time_stages(policy, rng, args.steps, args.warmup)
    result = _result(policy, source, times, args.steps)
    _print_result(policy, source, result)
    write_json(args.json, result)
    return result


def _parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='remove-nav bench policy',
        description='Per-step cost of the policy (PCA features + K ensemble members + '
                    'uncertainty decomposition) as a fraction of a 50 ms control period.')
    parser.add_argument('--model', metavar='PATH',
                        help='policy file; default: the shipped model, or an untrained '
                             'default-size policy if none is installed')
    parser.add_argument('--steps', type=int, default=5000,
                        help='timed steps per measurement (default 5000)')
    parser.add_argument('--warmup', type=int, default=200, help='untimed steps first')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    args = parser.parse_args(argv)
    if args.steps < 1 or args.warmup < 0:
        parser.error('--steps must be >= 1 and --warmup >= 0')
    return args


def _load_policy(model, rng):
    """Return ``(policy, where it is from)``: ``model``, else the shipped one, else a fresh one."""
    if model:
        return EnsemblePolicy.load(model), f'policy file {model}'
    try:
        return EnsemblePolicy.load_default(), 'shipped default policy'
    except FileNotFoundError:
        return _fresh_policy(rng), ('none installed, so an untrained default-size policy with '
                                    'PCA fitted on random scan maps (same cost per step as a '
                                    'trained one)')


def _time_stages(policy, rng, steps, warmup) -> dict:
    """Time each stage of a step on random scan maps: ``{stage: (steps,) seconds}``."""
    size = policy.featurizer.map_shape[0]
    builder = CostmapBuilder(CostmapConfig(size_cells=size))
    maps, distances = _scan_maps(builder, rng, _MAPS)
    grids = [(maps[i], float(distances[i])) for i in range(_MAPS)]
    observations = [(policy.featurize(g, d),) for g, d in grids]
    probs = [(policy.act(o).probs,) for (o,) in observations]

    def step(grid, distance):
        return policy.act(policy.featurize(grid, distance))

    def torch_act(obs):
        return decompose(policy.member_probabilities(obs[None])[0], check=False)

    return {
        'step': _timed(step, grids, steps, warmup),
        'features': _timed(policy.featurize, grids, steps, warmup),
        'act': _timed(policy.act, observations, steps, warmup),
        'decomposition': _timed(lambda p: decompose(p, check=False), probs, steps, warmup),
        'torch_act': _timed(torch_act, observations, max(1, steps // 5), warmup),
    }


def _result(policy, source, times, steps) -> dict:
    """Return the JSON of the benchmark: the policy's shape, each stage's median and p95."""
    step_median, step_p95 = _stats(times['step'])
    result = {
        'model': source,
        'members': policy.members,
        'hidden': list(policy.network.dims[1:-1]),
        'components': policy.featurizer.k,
        'map_shape': list(policy.featurizer.map_shape),
        'actions': len(policy.action_set),
        'steps': steps,
        'control_period_ms': 1e3 * CONTROL_PERIOD_S,
        'target_fraction': TARGET_FRACTION,
    }
    for name, seconds in times.items():
        median, p95 = _stats(seconds)
        result[f'{name}_ms_median'] = median
        result[f'{name}_ms_p95'] = p95
    result['step_fraction_median'] = step_median / (1e3 * CONTROL_PERIOD_S)
    result['step_fraction_p95'] = step_p95 / (1e3 * CONTROL_PERIOD_S)
    result['target_met'] = result['step_fraction_median'] < TARGET_FRACTION
    return result


def _print_result(policy, source, result):
    size = policy.featurizer.map_shape[0]
    rows = [('features (PCA of the cost map)', 'features'),
            (f'{policy.members} members + decomposition', 'act'),
            ('  of which decomposition', 'decomposition'),
            ('per step (features + act)', 'step'),
            ('act via torch (for comparison)', 'torch_act')]
    print(f'policy per-step cost: {policy.members} members of '
          f'{"x".join(map(str, result["hidden"]))}, k = {policy.featurizer.k} PCA components '
          f'of a {size}x{size} map, {len(policy.action_set)} actions')
    print(f'  model: {source}')
    print(f'  {"stage":34s} {"median":>9s} {"p95":>9s}')
    for label, key in rows:
        print(f'  {label:34s} {result[key + "_ms_median"]:6.3f} ms '
              f'{result[key + "_ms_p95"]:6.3f} ms')
    print(f'  per step = {100 * result["step_fraction_median"]:.2f} % (median), '
          f'{100 * result["step_fraction_p95"]:.2f} % (p95) of a '
          f'{1e3 * CONTROL_PERIOD_S:.0f} ms control period; target < '
          f'{100 * TARGET_FRACTION:.0f} %: {"met" if result["target_met"] else "NOT met"}')


if __name__ == '__main__':
    run()
