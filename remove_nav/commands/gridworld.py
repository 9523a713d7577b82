"""
``remove-nav gridworld``: the paper's grid-world study of why the observation space matters.

The study itself (PAPER.md sections 2 and 5) is :mod:`remove_nav.runners.gridworld_study`;
this parses its settings, runs it and writes the JSON, the markdown table and the figures.
"""

import argparse
import os
import pathlib
import sys

from remove_nav.core.paths import write_json
from remove_nav.runners.gridworld_study import (markdown_table, MODELS, run_study, SPACES,
                                                StudySettings)


def _positive(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be at least 1, got {value}')
    return value


def _rate(text):
    value = float(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f'must be in (0, 1), got {value}')
    return value


def _names(choices):
    def parse(text):
        names = tuple(n.strip() for n in text.split(',') if n.strip())
        bad = [n for n in names if n not in choices]
        if bad or not names:
            raise argparse.ArgumentTypeError(f'choose from {", ".join(choices)} (comma '
                                             f'separated), got {text!r}')
        return names
    return parse


def build_parser():
    d = StudySettings()
    parser = argparse.ArgumentParser(
        prog='remove-nav gridworld',
        description="The paper's grid-world study (PAPER.md sections 2 and 5): train a random "
                    'forest and an MC-dropout CNN on Dijkstra demonstrations in obstacle-free '
                    'grids, in the global, goal-conditioned and partial-global observation '
                    'spaces; calibrate the changepoint detector on held-out obstacle-free maps; '
                    'run every policy on maps with an unseen obstacle with the RE-MOVE loop '
                    '(scripted operator, language translator) and without feedback. Writes a '
                    'JSON of the results, a markdown table and figures.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('--maps', type=_positive, default=d.maps,
                        help='evaluation maps with an unseen obstacle')
    parser.add_argument('--seed', type=int, default=d.seed, help='seed of every map and model')
    parser.add_argument('--json', metavar='PATH', help='write the results here as JSON '
                        '(default: OUT/results.json)')
    parser.add_argument('--out', metavar='DIR', default='results/gridworld',
                        help='folder for the figures, the table and the JSON')
    parser.add_argument('--no-figures', action='store_true', help='skip the figures')
    parser.add_argument('--spaces', type=_names(SPACES), default=d.spaces,
                        help='observation spaces, comma separated')
    parser.add_argument('--models', type=_names(MODELS), default=d.models,
                        help='models, comma separated')
    parser.add_argument('--train-episodes', type=_positive, default=d.train_episodes,
                        help='obstacle-free expert episodes the forests learn from')
    parser.add_argument('--cnn-train-episodes', type=_positive, default=d.cnn_train_episodes,
                        help='the first this many of them for the CNNs (images cost memory '
                             'and time)')
    parser.add_argument('--calibration-episodes', type=_positive, default=d.calibration_episodes,
                        help='held-out obstacle-free episodes that calibrate each detector')
    parser.add_argument('--trees', type=_positive, default=d.trees,
                        help='trees per forest (paper: 500)')
    parser.add_argument('--max-depth', type=_positive, default=d.max_depth,
                        help='deepest tree (paper: 50)')
    parser.add_argument('--epochs', type=_positive, default=d.epochs, help='CNN training epochs')
    parser.add_argument('--mc-samples', type=_positive, default=d.mc_samples,
                        help='MC-dropout masks, the CNN ensemble members')
    parser.add_argument('--members', type=_positive, default=d.members,
                        help='CNNs of the cnn_ensemble (randomized prior functions)')
    parser.add_argument('--ensemble-epochs', type=_positive, default=d.ensemble_epochs,
                        help='training epochs of each cnn_ensemble member')
    parser.add_argument('--prior-scale', type=float, default=d.prior_scale,
                        help="beta: weight of each cnn_ensemble member's fixed random prior")
    parser.add_argument('--density-scale', type=float, default=d.density_scale,
                        help='cnn_ensemble: the priors act as far as the local view is unlike '
                             'every demonstration view (distance / this, up to 1); 0: always, '
                             'and the members learn to cancel them')
    parser.add_argument('--cnn-width', type=_positive, default=d.cnn_width,
                        help='channels of the first convolution')
    parser.add_argument('--target-rate', type=_rate, default=d.target_rate,
                        help='false help requests per step allowed in calibration (upper 90 %% '
                             'bound)')
    parser.add_argument('--threads', type=_positive, default=min(2, os.cpu_count() or 1),
                        help='CPU threads for the CNNs (default: up to 2; results depend on it '
                             'in the last digits, as floating-point sums do)')
    parser.add_argument('--max-steps', type=_positive, default=d.max_steps,
                        help='ticks before an episode counts as failed')
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.cnn_train_episodes > args.train_episodes:
        parser.error(f'--cnn-train-episodes ({args.cnn_train_episodes}) cannot exceed '
                     f'--train-episodes ({args.train_episodes})')
    settings = StudySettings(
        maps=args.maps, seed=args.seed, train_episodes=args.train_episodes,
        cnn_train_episodes=args.cnn_train_episodes,
        calibration_episodes=args.calibration_episodes, trees=args.trees,
        max_depth=args.max_depth, epochs=args.epochs, mc_samples=args.mc_samples,
        members=args.members, ensemble_epochs=args.ensemble_epochs,
        prior_scale=args.prior_scale, density_scale=args.density_scale,
        cnn_width=args.cnn_width, target_rate=args.target_rate, max_steps=args.max_steps,
        spaces=args.spaces, models=args.models)
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    import torch
    torch.set_num_threads(args.threads)
    from remove_nav.core.settings import ConfigError
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        study = run_study(settings)
    except ConfigError as exc:
        print(f'remove-nav gridworld: {exc}', file=sys.stderr)
        return 1
    json_path = pathlib.Path(args.json) if args.json else out / 'results.json'
    write_json(json_path, study.to_json())
    text = markdown_table(study.results)
    (out / 'table.md').write_text(text)
    print(text)
    if not args.no_figures:
        from remove_sim import gridworld_figures
        for path in gridworld_figures.draw_all(study, out):
            print(f'wrote {path}')
    print(f'wrote {json_path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
