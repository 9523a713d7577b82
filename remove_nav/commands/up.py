"""
``remove-nav up``: every node in one process, the stand-in for ros2 launch.

The nodes are those of :func:`remove_nav.runners.bringup.build_nodes`, spun by one executor;
the parameters come from ``config/remove_nav.yaml`` (or ``--params-file``).
"""

import argparse
import pathlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from remove_nav.runners.bringup import build_nodes, DEFAULT_PARAMS, ros_args, running


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='remove-nav up',
        description='Run every remove_nav node in one process (the stand-in for ros2 launch '
                    'where the launch tools are not installed).')
    parser.add_argument('--params-file', default=str(DEFAULT_PARAMS),
                        help=f'ROS parameter file (default {DEFAULT_PARAMS})')
    parser.add_argument('--no-sim', action='store_true',
                        help='no simulator: scan, odom and goal_pose come from a robot or bag')
    parser.add_argument('--scenario', help='simulator scenario (default: from the params file)')
    parser.add_argument('--seed', type=int, help='scenario seed')
    parser.add_argument('--operator', choices=['scripted', 'described', 'none'], default='none',
                        help='scripted: the simulated person answers help requests from what '
                             'it sees of the world; described: from what each request says '
                             'the robot sees (default none: answer with remove-nav operator)')
    parser.add_argument('--gui', action='store_true', help='show the PyBullet GUI')
    parser.add_argument('--threads', type=int, default=1, metavar='N',
                        help='executor threads (default 1, the SingleThreadedExecutor: on 2 '
                             'cores the whole graph kept real time with one thread and fell '
                             'behind with 4)')
    args, rest = parser.parse_known_args(argv)
    if not pathlib.Path(args.params_file).is_file():
        print(f'remove-nav up: no parameter file {args.params_file}', file=sys.stderr)
        return 2
    if args.threads < 1:
        parser.error('--threads must be at least 1')
    rclpy.init(args=ros_args(args.params_file) + rest)
    import torch
    torch.set_num_threads(1)        # the policy's five small MLPs; no pool spinning beside
    try:
        nodes = build_nodes(use_sim=not args.no_sim, scenario=args.scenario, seed=args.seed,
                            operator=args.operator, gui=args.gui)
        with running(nodes, threads=args.threads) as executor:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # Ctrl-C shuts the context down while the executor is mid-step: building its wait set
        # raised RCLError "the given context is not valid", taking a message a pybind11
        # RuntimeError. After the shutdown that is the stop; while the context is up, an error.
        if rclpy.ok():
            raise
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
