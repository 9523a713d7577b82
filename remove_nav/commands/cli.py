"""
The ``remove-nav`` command: one entry point for the things a user runs by hand.

Each sub-command imports what it needs when it runs, so ``remove-nav --help`` is instant and a
missing optional dependency only affects the command that uses it.
"""

import argparse
import importlib
import os
import sys

# Small matrices on few cores: one BLAS thread is faster than a contended pool (measured: a
# 1000 x 15 QR took 0.1 s with the default pool on 2 busy cores, 0.45 ms with one thread).
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

BENCHMARKS = {
    'sim': 'simulator real-time factor, ray-casting and physics cost',
    'costmap': 'cost map update time for a 720-beam scan, as a fraction of a 10 Hz period',
    'policy': 'per-step policy cost (features + ensemble + uncertainty), fraction of 50 ms',
    'changepoint': 'per-update changepoint cost and memory after a million updates',
    'language': 'translator accuracy and latency per backend on the labelled instructions',
    'table': "the paper's table in simulation: DWA vs RE-MOVE with and without feedback",
    'soak': 'the graph as separate processes for minutes: memory growth, CPU, command gaps',
    'fleet': 'how long robots wait for one person as the fleet grows (demo --robots N)',
    'graph': 'the whole graph as processes, in one process and in lockstep: CPU, gaps, latency',
}


def _bench(args, rest):
    names = list(BENCHMARKS) if args.what == 'all' else [args.what]
    results = {}
    for name in names:
        try:
            module = importlib.import_module(f'remove_nav.benchmarks.{name}')
        except ModuleNotFoundError as exc:
            if exc.name != f'remove_nav.benchmarks.{name}':
                raise
            print(f'bench {name}: not available yet in this version', file=sys.stderr)
            continue
        bench_argv = list(rest)
        if args.out:
            import pathlib
            out = pathlib.Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            bench_argv += ['--json', str(out / f'{name}.json')]
        results[name] = module.run(bench_argv)
    return 0 if results else 1


# command -> (module whose main(argv) runs it, one line of help). Each module parses its own
# options, so `remove-nav <command> --help` shows them.
COMMANDS = {
    'demo': ('remove_nav.commands.demo',
             'run the simulated Husky and the whole RE-MOVE graph through a scenario'),
    'up': ('remove_nav.commands.up',
           'run every node in one process (the stand-in for ros2 launch)'),
    'operator': ('remove_nav.nodes.operator_console',
                 'the operator console: see help requests, type instructions'),
    'translate': ('remove_nav.commands.translate',
                  'translate an operator instruction into steps of an action set (JSON)'),
    'collect': ('remove_nav.commands.collect',
                'record expert demonstrations in the simulator, or from a rosbag2 of a person '
                'driving'),
    'train': ('remove_nav.commands.train',
              'train the ensemble policy on demonstrations and calibrate its uncertainty'),
    'calibrate': ('remove_nav.commands.calibrate',
                  "calibrate the uncertainty monitor on a policy's obstacle-free driving"),
    'adapt': ('remove_nav.commands.adapt',
              'make a policy and a calibrated monitor from bags of ordinary driving of a robot '
              'in its place'),
    'record': ('remove_nav.commands.record',
               'record topics of a running ROS 2 graph into a rosbag2 (no ros2 CLI needed)'),
    'record-drive': ('remove_nav.commands.record_drive',
                     'record a simulated drive around an indoor site, as a teleop bag of the '
                     "owner's robot would look"),
    'replay': ('remove_nav.commands.replay',
               'run the stack offline over a rosbag2: when and why would it have asked for '
               'help? (--publish plays it live)'),
    'gridworld': ('remove_nav.commands.gridworld',
                  "the paper's grid-world study of observation spaces"),
}


# A user's mistake, whichever command meets it: (module, exception class). Looked up when an
# exception arrives, so no command pays for importing what it does not use.
USER_ERRORS = (('remove_nav.core.settings', 'ConfigError'),       # bad YAML, settings, names
               ('remove_nav.bags.reading', 'BagError'),              # missing or corrupt bags
               ('remove_nav.core.policy', 'PolicyFileError'),     # a policy file that is not
               ('remove_nav.core.executor', 'StepError'))


def user_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a user's mistake to report in one line (exit 2), not a bug."""
    if isinstance(exc, (FileNotFoundError, IsADirectoryError, NotADirectoryError,
                        PermissionError)):
        return True
    for module, name in USER_ERRORS:
        cls = getattr(sys.modules.get(module), name, None)
        if cls is not None and isinstance(exc, cls):
            return True
    return False


def _run_command(args, rest):
    module = importlib.import_module(COMMANDS[args.command][0])
    try:
        return module.main(rest)
    except Exception as exc:  # noqa: B902 - sorted into mistakes and bugs right here
        if not user_error(exc):
            raise
        print(f'remove-nav {args.command}: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2


def build_parser():
    parser = argparse.ArgumentParser(
        prog='remove-nav',
        description='RE-MOVE for ROS 2 Jazzy: a learned navigation policy that notices when it '
                    'is out of its depth, asks a person for help in plain words, carries out '
                    'the answer and moves on to its goal.',
        epilog='Run "remove-nav <command> --help" for the options of each command.')
    sub = parser.add_subparsers(dest='command', metavar='<command>')
    for name, (_, text) in COMMANDS.items():
        sub.add_parser(name, add_help=False, help=text).set_defaults(func=_run_command)
    bench = sub.add_parser(
        'bench', add_help=False, help='measure speed (and accuracy) of one part, or all of them',
        description='Benchmarks report ratios and fractions of a physical period (a 10 Hz '
                    'scan, a 20 Hz control loop), never bare wall-clock numbers.\n\n'
                    + '\n'.join(f'  {k:12s} {v}' for k, v in BENCHMARKS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    bench.add_argument('what', nargs='?', choices=list(BENCHMARKS) + ['all'],
                       help='what to measure; "remove-nav bench <what> --help" for its options')
    bench.add_argument('--out', metavar='DIR', help='write each result as DIR/<what>.json')
    bench.set_defaults(func=_bench)
    return parser


def main(argv=None):
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if args.command == 'bench' and args.what is None:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices['bench'].print_help()
        return 0 if any(a in ('-h', '--help') for a in rest) else 2
    return args.func(args, rest) or 0


if __name__ == '__main__':
    sys.exit(main())
