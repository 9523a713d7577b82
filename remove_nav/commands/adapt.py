"""
``remove-nav adapt``: a policy and a calibrated monitor from bags of ordinary driving.

See :mod:`remove_nav.runners.adaptation` for how goals, labels, the held-out part and the
calibration are made.
"""

import argparse
import shlex
import sys
import time

from remove_nav.runners.adaptation import AdaptSettings

DEFAULTS = AdaptSettings()


def build_parser() -> argparse.ArgumentParser:
    """Return the options of ``remove-nav adapt``."""
    parser = argparse.ArgumentParser(
        prog='remove-nav adapt',
        description='From rosbag2 recordings of ordinary driving of a robot in its place, make '
                    'a policy (DIR/policy.pt), a params file the nodes take as it is '
                    '(DIR/remove_nav.yaml: the policy, the calibrated monitor, the laser mount '
                    "from the bag's tf_static, the robot's size), DIR/adapt.json and "
                    'DIR/report.md with the help requests per 100 m on held-out driving.')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folders or files')
    parser.add_argument('--out', required=True, metavar='DIR', help='folder to write')
    parser.add_argument('--robot-length', type=float, metavar='M',
                        help="the robot's length [m] (default: the Husky's, 0.99)")
    parser.add_argument('--robot-width', type=float, metavar='M',
                        help="the robot's width [m] (default: the Husky's, 0.67)")
    parser.add_argument('--scan-topic', default=DEFAULTS.scan_topic)
    parser.add_argument('--odom-topic', default=DEFAULTS.odom_topic)
    parser.add_argument('--cmd-topic', default=DEFAULTS.cmd_topic,
                        help='velocity commands, Twist or TwistStamped (default %(default)s)')
    parser.add_argument('--held-out', type=float, default=DEFAULTS.held_out, metavar='F',
                        help='fraction of each bag, at its end, never trained on (default '
                             '%(default)s)')
    parser.add_argument('--horizons', type=float, nargs='+', default=list(DEFAULTS.horizons),
                        metavar='M', help='hindsight goals this far ahead along the driven '
                                          'path [m] (default 2 4 6)')
    parser.add_argument('--target-rate', type=float, default=DEFAULTS.target_rate,
                        help='false requests per 20 Hz tick the calibration allows (upper 90 %% '
                             'bound; default %(default)g: one per 25 s, which about 10 minutes '
                             'of driving can show; 1e-5 needs 3.2 hours)')
    parser.add_argument('--epochs', type=int, metavar='N',
                        help="training passes per member (default: the shipped policy's)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    settings = AdaptSettings(
        scan_topic=args.scan_topic, odom_topic=args.odom_topic, cmd_topic=args.cmd_topic,
        horizons=tuple(args.horizons), held_out=args.held_out, target_rate=args.target_rate,
        robot_length=args.robot_length, robot_width=args.robot_width, epochs=args.epochs)
    from remove_nav.runners.adaptation import adapt
    start = time.monotonic()
    command = 'remove-nav adapt ' + ' '.join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    summary = adapt(args.bags, args.out, settings, command=command)
    per = summary['asks_per_100m']
    print(f"trained on {summary['train_m']:.1f} m, held out {summary['held_out_m']:.1f} m; "
          f"help requests per 100 m held out: shipped {per['shipped']}, adapted "
          f"{per['adapted']}")
    for why in filter(None, [summary['calibration'].get('why')] + summary['notes']):
        print(f'  note: {why}')
    print(f'wrote {args.out}/policy.pt, remove_nav.yaml, adapt.json, report.md in '
          f'{time.monotonic() - start:.0f} s')
    return 0
