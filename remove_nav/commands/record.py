"""
``remove-nav record``: write a rosbag2 of chosen topics, for users without the ROS 2 CLI tools.

The recording itself is :class:`remove_nav.bags.recorder.BagRecorder`'s.
"""

import argparse
import sys
import time
from typing import Dict, Optional

from remove_nav.bags.reading import REMOVE_TOPICS
from remove_nav.bags.recorder import BagRecorder, DEFAULT_STORAGE, STORAGES


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='remove-nav record',
        description='Record topics of a running ROS 2 graph into a rosbag2 (no ros2 CLI '
                    'needed). Stop with Ctrl-C or --duration.')
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='the bag folder to create (must not exist)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='topics to record, NAME or NAME:TYPE (pkg/msg/Name); default: '
                             'every topic of the RE-MOVE stack: ' + ' '.join(REMOVE_TOPICS))
    parser.add_argument('--storage', choices=STORAGES, default=DEFAULT_STORAGE,
                        help=f'storage format (default {DEFAULT_STORAGE}, as ros2 bag record '
                             'in Jazzy)')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='stop after S seconds of wall time')
    return parser


def _topics_from(args) -> Optional[Dict[str, Optional[str]]]:
    if not args.topics:
        return None
    topics = {}
    for item in args.topics:
        name, _, msgtype = item.partition(':')
        topics[name] = msgtype or REMOVE_TOPICS.get(name) or REMOVE_TOPICS.get('/' + name)
    return topics


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.duration is not None and args.duration <= 0:
        print('remove-nav record: --duration must be > 0', file=sys.stderr)
        return 2
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node('remove_nav_recorder')
    recorder = None
    try:
        try:
            recorder = BagRecorder(node, args.out, _topics_from(args), args.storage)
        except (FileExistsError, ValueError) as exc:
            print(f'remove-nav record: {exc}', file=sys.stderr)
            return 2
        print(f'recording {len(recorder.counts)} topic(s) into {recorder.path} '
              f'({args.storage}); Ctrl-C stops')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        next_line = time.monotonic() + 5.0
        try:
            while rclpy.ok() and (deadline is None or time.monotonic() < deadline):
                executor.spin_once(timeout_sec=0.1)
                if time.monotonic() >= next_line:
                    next_line += 5.0
                    print(f'  {sum(recorder.counts.values())} messages so far')
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        counts = recorder.close()
        print(f'wrote {sum(counts.values())} messages to {recorder.path}:')
        print(recorder.summary())
        return 0
    finally:
        if recorder is not None:
            recorder.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
