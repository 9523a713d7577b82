"""
``remove-nav replay BAG``: when, and why, RE-MOVE would have asked for help on a recorded drive.

Offline (the default, no ROS needed) the stack runs over the bag in
:mod:`remove_nav.runners.replay` and the result is the run report of
:mod:`remove_nav.bags.report`; ``--publish`` instead plays the bag's inputs on live topics
(:func:`remove_nav.bags.player.play_bag`) to drive running nodes.
"""

import argparse
import pathlib
import sys

from remove_nav.bags.player import play_bag
from remove_nav.bags.reading import BagError
from remove_nav.core.settings import ConfigError
from remove_nav.runners.replay import replay_bag, ReplaySettings


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='remove-nav replay',
        description='Run the RE-MOVE cost map, policy and uncertainty monitor offline over a '
                    'rosbag2 (.db3 or .mcap, folder or file) and write a report of when and '
                    'why the robot would have asked for help. With --publish, play the bag '
                    'on live topics instead, to drive running nodes.')
    parser.add_argument('bag', help='the bag folder, or its .db3 / .mcap file')
    parser.add_argument('--out', metavar='DIR',
                        help='where to write report.md and the plots (default: '
                             'replay_<bag name> in the current folder)')
    parser.add_argument('--goal', nargs=2, type=float, metavar=('X', 'Y'),
                        help="goal in the odometry frame [m] (default: the bag's goal topic, "
                             'else its last odometry pose)')
    parser.add_argument('--scan-topic', default='scan', help='LaserScan topic (default scan)')
    parser.add_argument('--odom-topic', default='odom', help='Odometry topic (default odom)')
    parser.add_argument('--goal-topic', default='goal_pose',
                        help='PoseStamped goal topic (default goal_pose)')
    parser.add_argument('--state-topic', default='remove/state',
                        help='RE-MOVE state topic of a recorded run (default remove/state)')
    parser.add_argument('--model', metavar='PATH',
                        help="policy file (.pt); default: the parameter file's policy.model_path, "
                             'else the shipped Husky policy')
    parser.add_argument('--params-file', metavar='YAML',
                        help="node parameters to reproduce (default: the package's "
                             'config/remove_nav.yaml, with the calibrated monitor)')
    parser.add_argument('--robot-length', type=float, metavar='M',
                        help='length of the robot that drove the bag [m] (default: the '
                             "Husky's 0.99 m, or the parameter file's); the emergency stop "
                             "and blind zone are the chassis's")
    parser.add_argument('--robot-width', type=float, metavar='M',
                        help="its width [m] (default: the Husky's 0.67 m, or the parameter "
                             "file's)")
    parser.add_argument('--scenario', metavar='NAME',
                        help='scenario name or YAML whose obstacles the map shows (default: '
                             'the one a simulated run names)')
    parser.add_argument('--publish', action='store_true',
                        help='play the bag on live topics through rclpy instead')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='with --publish: pace relative to the recording (default 1; 0: '
                             'as fast as possible)')
    parser.add_argument('--clock-hz', type=float, default=40.0, metavar='HZ',
                        help="with --publish, for a bag without /clock (a real robot's): "
                             'publish /clock from its receive times at this rate, as ros2 bag '
                             'play --clock does; run the nodes with use_sim_time:=true '
                             '(default 40; 0: no clock)')
    parser.add_argument('--all-topics', action='store_true',
                        help='with --publish: play every topic, not only scan, odom, goal, '
                             '/clock and tf')
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    topics = {'scan': args.scan_topic, 'odom': args.odom_topic, 'goal': args.goal_topic,
              'state': args.state_topic}
    try:
        if args.publish:
            sent = play_bag(args.bag, rate=args.rate, topics=topics,
                            all_topics=args.all_topics, goal=args.goal,
                            clock_hz=args.clock_hz)
            print('published ' + ', '.join(f'{n} {t}' for t, n in sorted(sent.items())))
            return 0
        return _replay(args, topics)
    except KeyboardInterrupt:
        print('\nstopped', file=sys.stderr)
        return 130
    except (BagError, ConfigError, OSError, ValueError) as exc:
        print(f'remove-nav replay: {exc}', file=sys.stderr)
        return 2


def _replay(args, topics) -> int:
    from remove_nav.core.policy import EnsemblePolicy
    settings = ReplaySettings.from_params(args.params_file)
    settings = settings.with_robot(args.robot_length, args.robot_width)
    # --model wins; else the parameter file's policy.model_path (remove-nav adapt writes one).
    model = args.model or settings.model_path
    policy = EnsemblePolicy.load(model) if model else EnsemblePolicy.load_default()
    bag = pathlib.Path(args.bag)
    print(f'replaying {bag}')
    log, times = replay_bag(bag, goal=args.goal, topics=topics, policy=policy, progress=True,
                            settings=settings)
    for note in log.notes:
        print(f'  {note}')
    out = pathlib.Path(args.out) if args.out else pathlib.Path(
        f'replay_{(bag.stem if bag.is_file() else bag.name) or "bag"}')
    from remove_nav.bags.report import write_report
    paths = write_report(log, out, args.scenario, settings.changepoint.threshold,
                         settings.changepoint.baseline)
    if times:
        print(f'it would have asked for help {len(times)} time(s):')
        for n, request in enumerate(log.help_requests, 1):
            x, y, _ = request.pose
            print(f'  {n}. t={request.t:.2f} s at ({x:.2f}, {y:.2f}): {request.message}')
    else:
        print('it would not have asked for help')
    if log.recorded_help_requests:
        print('the recorded run asked at ' + ', '.join(
            f't={r.t:.2f} s' for r in log.recorded_help_requests))
    print(f'report: {paths["report"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
