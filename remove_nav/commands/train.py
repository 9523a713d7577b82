"""
``remove-nav train``: behaviour cloning of the ensemble on demonstrations, and a calibration.

The calibration measures the ensemble's epistemic uncertainty against novel obstacles.
"""

import argparse
import pathlib
import shlex
import sys

import numpy as np

from remove_nav.core.actions import ActionSet
from remove_nav.core.costmap import CostmapConfig
from remove_nav.core.demonstrations import concatenate, DemonstrationError, Demonstrations
from remove_nav.core.paths import write_json
from remove_nav.core.settings import ConfigError

NEAR_M = 2.0


def calibrate(policy, costmap: CostmapConfig, seeds=(0, 1), free_episodes=10):
    """
    Compare the epistemic uncertainty on obstacle-free views with that near a novel obstacle.

    Held-out obstacle-free views vs views with a novel solid obstacle within ``NEAR_M`` of the
    robot (from the obstacle scenarios).
    """
    from remove_nav.core.training import calibration_summary
    from remove_sim.evaluation import free_views, obstacle_views
    free = free_views(free_episodes, costmap=costmap, action_set=policy.action_set)
    views = obstacle_views(seeds=seeds, costmap=costmap)
    near = views.nearest_solid < NEAR_M
    free_obs = policy.featurize_batch(*free.select(slice(None)))
    novel_obs = policy.featurize_batch(*views.select(near))
    summary = calibration_summary(policy, free_obs, novel_obs)
    summary['near_m'] = NEAR_M
    return summary


def evaluate(policy, episodes: int) -> dict:
    """Drive the policy alone in seeded obstacle-free worlds, random goals up to 20 m away."""
    from tqdm import tqdm
    from remove_nav.runners.episode import drive_policy
    from remove_sim import HuskyWorld, load_scenario
    spec = load_scenario('train')
    results = []
    for seed in tqdm(range(1000, 1000 + episodes), desc='evaluating', unit='ep'):
        with HuskyWorld(spec, seed=seed) as world:
            results.append(drive_policy(world, policy))
    reached = sum(e.reached for e in results)
    lengths = [e.path_length / e.straight_line for e in results if e.reached]
    summary = {'episodes': episodes, 'reached': reached, 'success_rate': reached / episodes,
               'seeds': [1000, 1000 + episodes - 1],
               'median_path_over_straight_line': float(np.median(lengths)) if lengths else None,
               'free_driving_epistemic_median': float(np.median(np.concatenate(
                   [e.epistemic for e in results])))}
    print(f'  obstacle-free driving: {reached}/{episodes} reached the goal '
          f'(path / straight line median {summary["median_path_over_straight_line"]})')
    return summary


def main(argv=None) -> int:
    from remove_nav.core.policy import PolicyConfig
    defaults = PolicyConfig()
    parser = argparse.ArgumentParser(
        prog='remove-nav train',
        description='Train the ensemble policy by behaviour cloning on demonstrations '
                    '(remove-nav collect) and write one policy file with its manifest.',
        epilog='Reproduce the shipped model: remove-nav collect --episodes 120 --seed 0 '
               '--out data/demos.npz && remove-nav train --demos data/demos.npz '
               '--out remove_nav/models/husky_policy.pt')
    parser.add_argument('--demos', required=True, nargs='+', metavar='NPZ',
                        help='demonstrations files (remove-nav collect), trained on together; '
                             'they must share the action set and cost map')
    parser.add_argument('--out', required=True, metavar='PT', help='policy file to write')
    parser.add_argument('--members', type=int, default=defaults.members,
                        help=f'ensemble size K (default {defaults.members})')
    parser.add_argument('--components', type=int, default=defaults.components,
                        help=f'PCA components k (default {defaults.components})')
    parser.add_argument('--epochs', type=int, default=defaults.epochs,
                        help=f'epochs per member (default {defaults.epochs})')
    parser.add_argument('--seed', type=int, default=defaults.seed,
                        help=f'training seed (default {defaults.seed})')
    parser.add_argument('--no-calibration', action='store_true',
                        help='skip the novelty calibration (faster; the manifest says so)')
    parser.add_argument('--evaluate-episodes', type=int, default=20, metavar='N',
                        help='let the trained policy drive N seeded obstacle-free episodes and '
                             'report how many reach the goal (default 20; 0 skips)')
    args = parser.parse_args(argv)

    try:
        demos = concatenate([Demonstrations.load(path) for path in args.demos], args.demos)
        name = ' + '.join(args.demos)
        action_set = ActionSet.from_mapping(demos.config['action_set'], name)
        costmap = CostmapConfig.from_mapping(demos.config['costmap'], f'{name}: costmap')
        config = PolicyConfig(members=args.members, components=args.components,
                              epochs=args.epochs, seed=args.seed)
    except (DemonstrationError, ConfigError, KeyError) as exc:
        print(f'remove-nav train: {exc}', file=sys.stderr)
        return 2
    from remove_nav.core.training import train_policy
    import torch
    # One thread: the same seed gives the same weights on any machine (the order of float
    # reductions depends on the thread count), and small matrices gain nothing from more.
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    for part in demos.config['sources']:
        print(f'{part["name"]}: {part["steps"]} steps in {part["episodes"]} episodes '
              f'({part["source"] or "?"})')
    print(f'training {config.members} members on {len(demos)} steps, k = {config.components}')
    manifest = {
        'dataset': {'path': name, 'steps': len(demos), 'episodes': demos.episodes,
                    'source': ' + '.join(str(p['source']) for p in demos.config['sources']),
                    'seed': demos.config.get('seed')},
        'costmap': costmap.to_mapping(),
        'command': 'remove-nav train ' + ' '.join(shlex.quote(a) for a in (argv or sys.argv[1:])),
    }
    if len(args.demos) > 1:
        manifest['dataset']['parts'] = demos.config['sources']
    policy, report = train_policy(
        demos.costmaps.astype(np.float32), demos.goal_distances, demos.actions, action_set,
        config, episode_ids=demos.episode_ids, progress=True, manifest=manifest)
    summary = report.to_mapping()
    for m, acc in enumerate(summary['member_val_accuracy']):
        print(f'  member {m}: validation accuracy {acc:.3f}')
    print(f'  ensemble: validation accuracy {summary["ensemble_val_accuracy"]:.3f}')
    if not args.no_calibration:
        print('calibrating on held-out obstacle-free views and the obstacle scenarios ...')
        calibration = calibrate(policy, costmap)
        print(f'  epistemic median free {calibration["free_median_epistemic"]:.4g} nats, '
              f'near a novel obstacle {calibration["novel_median_epistemic"]:.4g} nats: '
              f'ratio {calibration["ratio_of_medians"]:.1f}x, AUROC {calibration["auroc"]:.3f} '
              f'(total entropy AUROC {calibration["auroc_total"]:.3f})')
    else:
        calibration = {'skipped': True}
    policy.manifest['calibration'] = calibration
    if args.evaluate_episodes > 0:
        policy.manifest['evaluation'] = evaluate(policy, args.evaluate_episodes)
    out = pathlib.Path(args.out)
    policy.save(out)
    write_json(out.with_suffix('.json'), policy.manifest, default=float)
    print(f'wrote {out} ({out.stat().st_size / 1e3:.0f} kB) and {out.with_suffix(".json")}')
    return 0
