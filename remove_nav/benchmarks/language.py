"""
``remove-nav bench language``: accuracy and latency of the translator, per backend.

On the labelled instruction sets of ``test/data`` (husky, grid, the instructions that must be
rejected, and the sets about the scene: descriptions, hedges and negations at an obstacle,
grid sequences, and references grounded in the robot's view at a scenario pose, checked
geometrically): the deterministic parser on every instruction, and the local LLM (the bundled
SmolLM2-135M through llama-cpp-python in its worker process, with grammar, validation and time
limit) on up to ``--llm-limit`` of them, asked directly so that its own accuracy is measured.
Targets on a 2-core machine: parser under 1 ms median, grounding under 20 ms median, LLM path
under 2 s median.
"""

import argparse
import pathlib
import statistics
import time

from remove_nav.benchmarks import write_json
from remove_nav.core.actions import load_action_set
from remove_nav.core.language import Translator, TranslatorSettings
from remove_nav.core.language.llm import LlmBackend
import yaml

TARGET_PARSER_MEDIAN_MS = 1.0
TARGET_GROUNDING_MEDIAN_MS = 20.0
# Sets whose cases may be refusals (reject: true), each naming its action set.
SCENE_SETS = ('scene', 'scene_hedges', 'grid_sequences')
TARGET_LLM_MEDIAN_S = 2.0
DEFAULT_DATA = pathlib.Path(__file__).resolve().parents[2] / 'test' / 'data'


def _cases(data_dir: pathlib.Path, name: str):
    path = data_dir / f'instructions_{name}.yaml'
    if not path.is_file():
        raise SystemExit(f'no labelled set {path}: pass --data DIR (a source checkout has '
                         'test/data)')
    data = yaml.safe_load(path.read_text())
    return [(c['text'], [{'action': a, 'amount': n} for a, n in c['steps']], c.get('command'))
            for c in data['cases']]


def _rejections(data_dir: pathlib.Path):
    data = yaml.safe_load((data_dir / 'instructions_rejected.yaml').read_text())
    out = [(name, c['text']) for c in data['cases'] for name in c['actions']]
    long_text = ('go forward 1 m then turn left ' * 200)[:5000]
    return out + [('husky', long_text), ('grid', long_text)]


def _stats(latencies, scale):
    ordered = sorted(latencies)
    if not ordered:
        return {'median': None, 'p95': None}
    p95 = ordered[min(len(ordered) - 1, int(round(0.95 * (len(ordered) - 1))))]
    return {'median': statistics.median(ordered) * scale, 'p95': p95 * scale}


def _evenly(items, n):
    if n >= len(items):
        return list(items)
    step = len(items) / n
    return [items[int(i * step)] for i in range(n)]


def _bench_parser(data_dir, repeat):
    results = {}
    for name in ('husky', 'grid'):
        translator = Translator(load_action_set(name))
        cases = _cases(data_dir, name)
        latencies, exact = [], 0
        for text, steps, command in cases:
            for _ in range(repeat):
                start = time.perf_counter()
                got = translator.translate(text)
                latencies.append(time.perf_counter() - start)
            exact += got.status == 'ok' and got.steps == steps and got.command == command
        results[name] = {'n': len(cases), 'exact': exact, 'accuracy': exact / len(cases),
                         **{f'{k}_ms': v for k, v in _stats(latencies, 1e3).items()}}
    translators = {name: Translator(load_action_set(name)) for name in ('husky', 'grid')}
    rejections = _rejections(data_dir)
    latencies, rejected = [], 0
    for name, text in rejections:
        start = time.perf_counter()
        got = translators[name].translate(text)
        latencies.append(time.perf_counter() - start)
        rejected += got.status == 'rejected'
    results['rejected'] = {'n': len(rejections), 'exact': rejected,
                           'accuracy': rejected / len(rejections),
                           **{f'{k}_ms': v for k, v in _stats(latencies, 1e3).items()}}
    for name in SCENE_SETS:
        path = data_dir / f'instructions_{name}.yaml'
        if path.is_file():
            results[name] = _bench_scene_set(yaml.safe_load(path.read_text()), repeat)
    return results


def _bench_scene_set(data, repeat):
    """Score a set whose cases are steps or refusals: exact = the steps, or refused with none."""
    translator = Translator(load_action_set(data['action_set']))
    latencies, exact, refusals, refused = [], 0, 0, 0
    for case in data['cases']:
        for _ in range(repeat):
            start = time.perf_counter()
            got = translator.translate(case['text'])
            latencies.append(time.perf_counter() - start)
        if case.get('reject'):
            refusals += 1
            ok = got.status == 'rejected' and not got.steps
            refused += ok
        else:
            ok = got.status == 'ok' and got.steps == [
                {'action': a, 'amount': n} for a, n in case['steps']]
        exact += ok
    n = len(data['cases'])
    return {'n': n, 'exact': exact, 'accuracy': exact / n, 'refusals': refusals,
            'refused': refused, **{f'{k}_ms': v for k, v in _stats(latencies, 1e3).items()}}


def _bench_grounding(data_dir):
    """Score the grounding cases: the plan checked against the scenario's ground truth."""
    from remove_nav.benchmarks.grounding import check_case, grounding_cases

    path = data_dir / 'instructions_grounding.yaml'
    if not path.is_file():
        return None
    translator = Translator(load_action_set('husky'))
    cases = grounding_cases(data_dir)
    latencies, exact, misses = [], 0, []
    for case in cases:
        why, seconds = check_case(case, translator)
        latencies.append(seconds)
        exact += not why
        if why:
            misses.append(f"{case['scene']} seed {case['seed']} {case['text']!r}: {why}")
    return {'n': len(cases), 'exact': exact, 'accuracy': exact / len(cases), 'misses': misses,
            **{f'{k}_ms': v for k, v in _stats(latencies, 1e3).items()}}


def _bench_llm(data_dir, limit, timeout_s, threads):
    results = {}
    per_set = {'husky': (limit + 1) // 2, 'grid': limit // 2}
    for name in ('husky', 'grid'):
        if per_set[name] <= 0:
            continue
        action_set = load_action_set(name)
        settings = TranslatorSettings()
        settings = TranslatorSettings.from_mapping(
            {**settings.to_mapping(), 'llm': {**settings.llm.to_mapping(),
                                              'timeout_s': timeout_s,
                                              'n_threads': threads}})
        start = time.perf_counter()
        backend = LlmBackend(action_set, settings.llm, examples=Translator._examples(action_set))
        try:
            ready = backend.wait_ready(settings.llm.load_timeout_s)
            load_s = time.perf_counter() - start
            if not ready:
                results[name] = {'error': backend.error or 'not ready', 'load_s': load_s}
                continue
            translator = Translator(action_set, llm=backend, settings=settings)
            latencies, exact, confirmed, samples = [], 0, 0, []
            cases = _evenly(_cases(data_dir, name), per_set[name])
            for text, steps, _ in cases:
                # After a timeout the worker restarts; measure the model, not the reload.
                backend.wait_ready(settings.llm.load_timeout_s)
                begin = time.perf_counter()
                got = translator.translate_with_llm(text)
                latencies.append(time.perf_counter() - begin)
                confirmed += got.status == 'confirm'
                exact += got.status == 'confirm' and got.steps == steps
                samples.append({'text': text, 'expected': steps, 'status': got.status,
                                'steps': got.steps, 'error': got.error,
                                'latency_s': latencies[-1]})
            results[name] = {'n': len(cases), 'exact': exact, 'accuracy': exact / len(cases),
                             'valid_plans': confirmed, 'load_s': load_s,
                             **{f'{k}_s': v for k, v in _stats(latencies, 1.0).items()},
                             'samples': samples}
        finally:
            backend.close()
    return results


def _row(backend, name, r, unit):
    if 'error' in r:
        return f'{backend:<7} {name:<14} {"-":>4} {"failed: " + r["error"]}'
    scale = '_ms' if unit == 'ms' else '_s'
    median, p95 = r[f'median{scale}'], r[f'p95{scale}']
    fmt = '.3f' if unit == 'ms' else '.2f'
    return (f'{backend:<7} {name:<14} {r["n"]:>4} {r["accuracy"]:>8.1%} '
            f'{format(median, fmt):>10} {format(p95, fmt):>10} {unit}')


def run(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        prog='remove-nav bench language',
        description='Accuracy and median / p95 latency of the instruction translator per '
                    'backend (deterministic parser; local LLM) on the labelled sets.')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    parser.add_argument('--llm-limit', type=int, default=16, metavar='N',
                        help='most LLM calls, split over the two sets (default 16; 0: no LLM)')
    parser.add_argument('--llm-timeout', type=float, default=10.0, metavar='S',
                        help='generation time limit per LLM call [s] (default 10)')
    parser.add_argument('--llm-threads', type=int, default=TranslatorSettings().llm.n_threads,
                        metavar='N', help='CPU threads for the model (default: the setting)')
    parser.add_argument('--repeat', type=int, default=5,
                        help='parser timing repetitions per instruction (default 5)')
    parser.add_argument('--data', type=pathlib.Path, default=DEFAULT_DATA,
                        help=f'folder of the labelled sets (default {DEFAULT_DATA})')
    args = parser.parse_args(argv)
    if args.llm_limit < 0 or args.repeat < 1:
        parser.error('--llm-limit must be >= 0 and --repeat >= 1')

    parsed = _bench_parser(args.data, args.repeat)
    grounding = _bench_grounding(args.data)
    llm = _bench_llm(args.data, args.llm_limit, args.llm_timeout, args.llm_threads) \
        if args.llm_limit else {}

    lines = [f'{"backend":<7} {"set":<14} {"n":>4} {"accuracy":>8} {"median":>10} '
             f'{"p95":>10}']
    for name, r in parsed.items():
        lines.append(_row('parser', name, r, 'ms'))
    if grounding is not None:
        lines.append(_row('ground', 'grounding', grounding, 'ms'))
    for name, r in llm.items():
        lines.append(_row('llm', name, r, 's'))
    parser_median = max(r['median_ms'] for r in parsed.values())
    llm_medians = [r['median_s'] for r in llm.values() if 'median_s' in r]
    targets = {
        'parser_median_ms': {'target': TARGET_PARSER_MEDIAN_MS, 'measured': parser_median,
                             'met': parser_median < TARGET_PARSER_MEDIAN_MS},
    }
    if grounding is not None:
        median = grounding['median_ms']
        targets['grounding_median_ms'] = {'target': TARGET_GROUNDING_MEDIAN_MS,
                                          'measured': median,
                                          'met': median < TARGET_GROUNDING_MEDIAN_MS}
    if llm_medians:
        worst = max(llm_medians)
        targets['llm_median_s'] = {'target': TARGET_LLM_MEDIAN_S, 'measured': worst,
                                   'met': worst < TARGET_LLM_MEDIAN_S}
    lines.append('')
    for miss in (grounding or {}).get('misses', ()):
        lines.append(f'grounding miss: {miss}')
    for key, t in targets.items():
        lines.append(f'{key}: {t["measured"]:.3f} (target < {t["target"]:g}) '
                     f'{"met" if t["met"] else "NOT met"}')
    for name, r in llm.items():
        if 'load_s' in r:
            extra = f', {r["valid_plans"]}/{r["n"]} schema-valid plans' if 'n' in r else ''
            lines.append(f'llm {name}: model loaded in {r["load_s"]:.1f} s{extra}')
    print('\n'.join(lines))

    results = {'parser': parsed, 'grounding': grounding, 'llm': llm, 'targets': targets}
    write_json(args.json, results)
    return results


if __name__ == '__main__':
    run()
