"""
``remove-nav record-drive``: a simulated person's recording of ordinary driving in a site.

The bag holds what a teleop recording of a robot holds (scan from a mounted laser, odom,
cmd_vel, tf_static; no goal, no /clock), so everything downstream reads it as it would the
owner's own: :mod:`remove_nav.runners.recording` drives and writes it.
"""

import argparse
import math
import pathlib
import sys

from remove_nav.core.settings import ConfigError
from remove_nav.runners.recording import record_site_drive, RecordingSettings


def build_parser() -> argparse.ArgumentParser:
    """Return the options of ``remove-nav record-drive``."""
    d = RecordingSettings()
    parser = argparse.ArgumentParser(
        prog='remove-nav record-drive',
        description='Drive the simulated Husky to random goals around an indoor site, as a '
                    'person would (a path planned on the map, so it never touches a wall), and '
                    'write a rosbag2 like a teleop recording: scan from a laser mounted off '
                    'the base (the mount in tf_static), odom, cmd_vel; no goal topic, no '
                    '/clock, wall-clock stamps.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='the bag folder to create (must not exist)')
    parser.add_argument('--scenario', default=d.scenario,
                        help='a site scenario (office, or a YAML with a site: section)')
    parser.add_argument('--seed', type=int, default=d.seed,
                        help='the first layout; layout k is seed + k')
    parser.add_argument('--minutes', type=float, default=d.minutes,
                        help='driving time in all (sim time)')
    parser.add_argument('--layouts', type=int, default=d.layouts,
                        help='layouts the time is spread over')
    parser.add_argument('--laser', nargs=3, type=float, default=list(d.laser),
                        metavar=('X', 'Y', 'YAW_DEG'),
                        help='the laser in base_link [m, m, degrees]')
    parser.add_argument('--twist', action='store_true',
                        help="record cmd_vel as Twist (default TwistStamped, as Jazzy's "
                             'controllers take it)')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default=d.storage)
    return parser


def main(argv=None) -> int:
    """Record the drive; print what the bag holds."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not 0.0 < args.minutes <= 600.0:
        parser.error(f'--minutes must be in (0, 600], got {args.minutes:g}')
    if args.layouts < 1:
        parser.error(f'--layouts must be at least 1, got {args.layouts}')
    if pathlib.Path(args.out).exists():
        parser.error(f'{args.out} exists: give a new folder for the bag')
    x, y, yaw_deg = args.laser
    settings = RecordingSettings(args.scenario, args.seed, args.minutes, args.layouts,
                                 (x, y, math.radians(yaw_deg)), not args.twist, args.storage)
    from tqdm import tqdm
    with tqdm(total=round(60 * args.minutes), unit='s', desc='driving', file=sys.stderr,
              mininterval=0.5) as bar:
        def progress(seconds):
            bar.update(round(seconds) - bar.n)
        try:
            summary = record_site_drive(args.out, settings, progress)
        except ConfigError as exc:
            print(f'remove-nav record-drive: {exc}', file=sys.stderr)
            return 2
        bar.update(bar.total - bar.n)
    print(f'wrote {args.out}: {summary["seconds"] / 60:.1f} min, {summary["metres"]:.0f} m, '
          f'{summary["goals"]} goals in {len(summary["layouts"])} layout(s), '
          f'{summary["collisions"]} collision(s)')
    for layout in summary['layouts']:
        print(f'  {layout["site"]}: {layout["metres"]:.0f} m, {layout["goals"]} goals'
              + (' (collided: the drive there ended)' if layout['collided'] else ''))
    print('  ' + ', '.join(f'{topic} {n}' for topic, n in sorted(summary['counts'].items())))
    return 0


if __name__ == '__main__':
    sys.exit(main())
