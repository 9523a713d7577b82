"""
``remove-nav collect``: expert demonstrations for behaviour cloning.

From the simulator (default): the scripted expert drives obstacle-free training worlds to
random goals up to 20 m away, its commands snapped to the discrete action set; in indoor sites
(``--scenario office``) along each layout's straight way, pushed off it now and then; with
``--learner`` a trained policy drives and the expert labels (DAgger). From a rosbag2
(``--bag``): a person drove; scans, odometry, the goal and the recorded velocity commands
become the same records, the velocities snapped to the action set.
"""

import argparse
import sys

from remove_nav.core.actions import load_action_set
from remove_nav.core.costmap import CostmapConfig
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.settings import ConfigError
from tqdm import tqdm


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='remove-nav collect',
        description='Record expert demonstrations (.npz: cost maps, goal distances, poses, '
                    'actions, episode ids and the config that made them).',
        epilog='Example: remove-nav collect --episodes 120 --seed 0 --out data/demos.npz')
    parser.add_argument('--out', required=True, metavar='PATH', help='the .npz to write')
    parser.add_argument('--scenario', default='train',
                        help='training world (default: train, obstacle-free, random goals); '
                             'office: indoor layouts, the expert along each straight way and '
                             'pushed off it now and then')
    parser.add_argument('--episodes', type=int, default=120, help='episodes (default 120)')
    parser.add_argument('--seed', type=int, default=0, help='seed (default 0)')
    parser.add_argument('--control-hz', type=float, default=CONTROL_HZ,
                        help='decision rate of the expert [Hz] (default 20)')
    parser.add_argument('--actions', default='husky', help='action set name or YAML path')
    parser.add_argument('--learner', metavar='PT',
                        help='a trained policy drives and the expert only labels the states it '
                             'meets (DAgger: where a cloned policy strays, what the expert would '
                             'do there); train again on these with the first demonstrations')
    parser.add_argument('--bag', metavar='PATH',
                        help='read a rosbag2 (.db3 or .mcap, file or folder) of a person '
                             'driving instead of simulating')
    parser.add_argument('--scan-topic', default='scan')
    parser.add_argument('--odom-topic', default='odom')
    parser.add_argument('--goal-topic', default='goal_pose')
    parser.add_argument('--cmd-topic', default='cmd_vel')
    parser.add_argument('--goal', nargs=2, type=float, metavar=('X', 'Y'),
                        help='goal in the odom frame when the bag has none (default: the last '
                             'odometry pose of the bag)')
    args = parser.parse_args(argv)
    try:
        action_set = load_action_set(args.actions)
        if args.bag:
            from remove_nav.bags.reading import BagError, demonstrations_from_bag
            try:
                demos = demonstrations_from_bag(
                    args.bag, action_set, CostmapConfig(), scan_topic=args.scan_topic,
                    odom_topic=args.odom_topic, goal_topic=args.goal_topic,
                    cmd_topic=args.cmd_topic, goal=args.goal)
            except BagError as exc:
                print(f'remove-nav collect: {exc}', file=sys.stderr)
                return 2
        else:
            from remove_sim import load_scenario
            from remove_sim.demonstrations import collect
            scenario = load_scenario(args.scenario)
            bar = tqdm(total=args.episodes, desc='episodes', unit='ep')
            tally = {'ok': 0, 'steps': 0}

            def progress(episode, ok, steps):
                tally['ok'] += ok
                tally['steps'] += steps
                bar.update(1)
                bar.set_postfix(success=f'{tally["ok"]}/{episode + 1}', steps=tally['steps'])

            learner = None
            if args.learner:
                from remove_nav.core.policy import EnsemblePolicy, PolicyFileError
                try:
                    learner = EnsemblePolicy.load(args.learner)
                except PolicyFileError as exc:
                    print(f'remove-nav collect: {exc}', file=sys.stderr)
                    return 2
            demos = collect(scenario, action_set, args.episodes, seed=args.seed,
                            control_hz=args.control_hz, progress=progress, learner=learner)
            bar.close()
    except ConfigError as exc:
        print(f'remove-nav collect: {exc}', file=sys.stderr)
        return 2
    demos.save(args.out)
    counts = {name: int((demos.actions == i).sum()) for i, name in enumerate(demos.action_names)}
    print(f'wrote {args.out}: {demos.episodes} episodes, {len(demos)} steps, '
          f'{demos.episodes_succeeded} reached the goal')
    print('actions: ' + ', '.join(f'{k} {v}' for k, v in counts.items()))
    return 0
