"""
``remove-nav demo`` (what ``make demo`` runs): the whole RE-MOVE loop against a scenario.

The simulator and the full ROS graph (cost map, policy, monitor, language feedback, and the
scripted operator speaking in words) run in one process in sim time, in deterministic lockstep
(:class:`~remove_nav.runners.bringup.Lockstep`) and as fast as the machine allows. Progress is
shown while it runs (sim time, mode, distance to goal, help requests); a summary ends it; the run
folder holds a rosbag2 of every topic, ``report.md`` and the plots.
"""

import argparse
import datetime
import pathlib
import sys
import threading
import time

from remove_nav.core.paths import write_json

EXIT_OK, EXIT_FAILED = 0, 1


def run(scenario='scenario2', seed=0, operator='scripted', out=None, gui=False,
        llm=True, quiet=False, wall_limit_s=900.0) -> dict:
    """Run the demo; return the summary (also written to the run folder as summary.json)."""
    import rclpy
    from rclpy.context import Context
    from remove_nav.runners.bringup import build_nodes, DEFAULT_PARAMS, in_lockstep, ros_args
    from remove_nav.runners.observer import follow_run
    from remove_nav.bags.reading import REMOVE_TOPICS
    from remove_nav.core.protocol import Mode
    from remove_nav.bags.recorder import BagRecorder
    from remove_sim import load_scenario

    spec = load_scenario(scenario)
    out = pathlib.Path(out or f'runs/demo-{spec.name}-seed{seed}-'
                       f'{datetime.datetime.now().strftime("%Y%m%d-%H%M%S")}')
    out.mkdir(parents=True, exist_ok=True)
    context = Context()
    rclpy.init(args=ros_args(DEFAULT_PARAMS), context=context)
    try:
        nodes = build_nodes(context=context, scenario=scenario, seed=seed,
                            operator=operator if operator in ('scripted', 'described') else
                            'none',
                            driven=True, gui=gui, llm=llm)
        sim = nodes[0]
        observer = follow_run(context)
        nodes.append(observer)
        if operator == 'tty':
            from remove_nav.nodes.operator_console import OperatorConsoleNode, read_lines
            console = OperatorConsoleNode(context=context)
            nodes.append(console)
            threading.Thread(target=read_lines, args=(console,), daemon=True).start()
        recorder_node = rclpy.create_node('demo_recorder', context=context)
        nodes.append(recorder_node)
        recorder = BagRecorder(recorder_node, out / 'bag', REMOVE_TOPICS, storage='mcap')
        started = time.monotonic()
        last_print = -1.0
        with in_lockstep(nodes, context) as step:
            while not observer.finished and time.monotonic() - started < wall_limit_s:
                step.cycle()
                if operator == 'tty' and observer.mode == Mode.WAITING_FOR_HELP:
                    time.sleep(0.05)   # a person at the terminal: sim time at wall pace
                s = observer.status
                if s is not None and not quiet and s['time'] - last_print >= 2.0:
                    last_print = s['time']
                    print(f't={s["time"]:5.1f} s  {observer.mode:18s}  to goal '
                          f'{s["distance_to_goal"]:5.2f} m  help requests '
                          f'{len(observer.helps)}', flush=True)
            step.settle()
            wall = time.monotonic() - started
            recorder.close()
            world = sim.world
            summary = {
                'scenario': spec.name, 'seed': seed, 'operator': operator,
                'outcome': _outcome(world),
                'reached': bool(world.goal_reached and not world.collided),
                'sim_time_s': round(world.time, 2), 'wall_time_s': round(wall, 1),
                'real_time_factor': round(world.time / max(wall, 1e-9), 2),
                'path_over_straight_line': round(
                    world.distance_travelled / world.scenario.straight_line_distance, 3),
                'help_requests': len(observer.helps),
                'exchanges': [{'instruction': f['instruction'], 'status': f['status'],
                               'steps': f.get('steps', []), 'message': f.get('message', '')}
                              for f in observer.feedback],
                'bag': str(out / 'bag'), 'scenario_seeded': world.scenario.name,
            }
    finally:
        rclpy.try_shutdown(context=context)
    from remove_nav.bags.report import write_report
    from remove_nav.bags.runlog import RunLog
    log = RunLog.from_bag(out / 'bag')
    paths = write_report(log, out, scenario=load_scenario(scenario).sample(seed))
    summary['report'] = str(paths.get('report', out / 'report.md'))
    write_json(out / 'summary.json', summary)
    return summary


def _outcome(world) -> str:
    return ('goal reached' if world.goal_reached and not world.collided else
            f'collision with {world.collided_with}' if world.collided else
            'time limit' if world.timed_out else 'stopped')


def misdirected(sequences, said, namespace) -> int:
    """
    Count the action sequences a robot carried out that were words meant for another robot.

    :param sequences: the robot's ``remove/action_sequence`` payloads.
    :param said: ``[(namespace, words)]``, everything the operator said, in order.
    """
    mine = [words for ns, words in said if ns == namespace]
    others = {words for ns, words in said if ns != namespace}
    count = 0
    for seq in sequences:
        if seq.get('command') != 'execute':
            continue
        text = seq.get('instruction', '')
        if text in mine:
            mine.remove(text)
        elif text in others:
            count += 1
    return count


def run_fleet(robots: int, scenario='scenario2', seed=0, out=None, llm=True, quiet=False,
              wall_limit_s=1800.0) -> dict:
    """
    Run ``robots`` robots and one scripted person in one deterministic lockstep.

    Each robot has its own simulator world (seeds ``seed``, ``seed + 1``, ...) and its whole
    stack under ``robot1`` .. ``robotN`` on one ROS domain; one scripted person serves them one
    answer at a time (:class:`remove_sim.sim_node.FleetOperatorNode`). Writes a run folder per
    robot and ``fleet.json``.
    """
    import rclpy
    from rclpy.context import Context
    from remove_nav.runners.bringup import DEFAULT_PARAMS, in_lockstep, ros_args
    from remove_sim import load_scenario

    spec = load_scenario(scenario)
    out = pathlib.Path(out or f'runs/fleet-{robots}-{spec.name}-seed{seed}-'
                       f'{datetime.datetime.now().strftime("%Y%m%d-%H%M%S")}')
    out.mkdir(parents=True, exist_ok=True)
    names = [f'robot{k}' for k in range(1, robots + 1)]
    seeds = {name: seed + k for k, name in enumerate(names)}
    context = Context()
    rclpy.init(args=ros_args(DEFAULT_PARAMS), context=context)
    try:
        nodes, sims, observers, recorders = _fleet_stacks(context, scenario, seeds, llm, out)
        operator = _fleet_operator(context, scenario, seeds)
        nodes.append(operator)
        started = time.monotonic()
        with in_lockstep(nodes, context) as step:
            wall = _cycle_fleet(step, observers, started, wall_limit_s, quiet)
            for recorder in recorders.values():
                recorder.close()
            fleet = _fleet_summary(step.sim.world.time, wall, spec, seeds, sims, observers,
                                   operator)
    finally:
        rclpy.try_shutdown(context=context)
    from remove_nav.bags.report import write_report
    from remove_nav.bags.runlog import RunLog
    for name in names:
        log = RunLog.from_bag(out / name / 'bag')
        write_report(log, out / name, scenario=spec.sample(seeds[name]))
    write_json(out / 'fleet.json', fleet)
    return fleet


def _fleet_stacks(context, scenario, seeds, llm, out):
    """
    Build each robot's stack, observer and bag recorder under its namespace.

    :param seeds: ``{robot name: world seed}``, in the robots' order.
    :return: ``(nodes, sims, observers, recorders)``: every node in order, then per robot
        name its simulator node, its run observer and its recorder.
    """
    import rclpy
    from remove_nav.bags.reading import REMOVE_TOPICS
    from remove_nav.bags.recorder import BagRecorder
    from remove_nav.runners.bringup import build_nodes
    from remove_nav.runners.observer import follow_run

    nodes, sims, observers, recorders = [], {}, {}, {}
    for name in seeds:
        stack = build_nodes(context=context, scenario=scenario, seed=seeds[name],
                            operator='none', driven=True, llm=llm, namespace=name)
        sims[name] = stack[0]
        observers[name] = follow_run(context, name)
        recorder_node = rclpy.create_node('demo_recorder', namespace=name, context=context)
        (out / name).mkdir(exist_ok=True)
        recorders[name] = BagRecorder(recorder_node, out / name / 'bag', REMOVE_TOPICS,
                                      storage='mcap')
        nodes += stack + [observers[name], recorder_node]
    return nodes, sims, observers, recorders


def _fleet_operator(context, scenario, seeds):
    """Make the one scripted person who answers every robot, in sim time."""
    from rclpy.parameter import Parameter
    from remove_sim.sim_node import FleetOperatorNode
    return FleetOperatorNode({f'/{n}': (scenario, seeds[n]) for n in seeds},
                             context=context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])


def _cycle_fleet(step, observers, started, wall_limit_s, quiet) -> float:
    """
    Cycle the lockstep until every robot has finished or the wall clock runs out.

    Prints each robot's mode every 5 s of sim time unless ``quiet``.

    :return: the wall time since ``started`` [s], after the last messages are settled.
    """
    last_print = -1.0
    while not all(o.finished for o in observers.values()) and \
            time.monotonic() - started < wall_limit_s:
        step.cycle()
        t = step.sim.world.time
        if not quiet and t - last_print >= 5.0:
            last_print = t
            print(f't={t:5.1f} s  ' + '  '.join(
                f'{n}: {o.mode} ({len(o.helps)} asked)' for n, o in observers.items()),
                flush=True)
    step.settle()
    return time.monotonic() - started


def _fleet_summary(sim_time, wall, spec, seeds, sims, observers, operator) -> dict:
    """Return what ``fleet.json`` holds: the operator's load, and per robot its outcome."""
    fleet = {'robots': {}, 'operator': {
        'answers': len(operator.said),
        'busy_fraction': round(operator.busy_s / max(sim_time, 1e-9), 4)},
        'scenario': spec.name, 'seeds': seeds, 'sim_time_s': round(sim_time, 2),
        'wall_time_s': round(wall, 1),
        'real_time_factor': round(sim_time / max(wall, 1e-9), 2)}
    for name in seeds:
        world = sims[name].world
        fleet['robots'][name] = {
            'outcome': _outcome(world),
            'help_requests': len(observers[name].helps),
            'waited_s': operator.waited[f'/{name}'],
            'answers_to_other_robots': misdirected(observers[name].sequences,
                                                   operator.said, f'/{name}'),
            'sim_time_s': round(world.time, 2),
            'instructions': [w for ns, w in operator.said if ns == f'/{name}']}
    return fleet


def print_fleet(fleet, out):
    print('\nfleet summary')
    for name, r in fleet['robots'].items():
        waits = ', '.join(f'{w:.1f}' for w in r['waited_s']) or '-'
        print(f'  {name:<8} {r["outcome"]:<22} asked {r["help_requests"]}, waited {waits} s, '
              f'answers meant for another robot: {r["answers_to_other_robots"]}')
    op = fleet['operator']
    print(f'  operator {op["answers"]} answers, busy {op["busy_fraction"]:.1%} of '
          f'{fleet["sim_time_s"]} s; {fleet["wall_time_s"]} s wall '
          f'({fleet["real_time_factor"]}x real time)')
    print(f'  run folder {out} (fleet.json; per robot: bag, report.md, plots)')


def print_summary(summary):
    print('\nsummary')
    print(f'  outcome               {summary["outcome"]}')
    print(f'  time                  {summary["sim_time_s"]} s sim, {summary["wall_time_s"]} s '
          'wall')
    print(f'  path / straight line  {summary["path_over_straight_line"]}')
    print(f'  help requests         {summary["help_requests"]}')
    for i, ex in enumerate(summary['exchanges'], 1):
        steps = ', '.join(f'{s["action"]} {s["amount"]:g}' for s in ex['steps']) or '-'
        print(f'  {i}. "{ex["instruction"]}" -> {ex["status"]}: {steps}')
    print(f'  run folder            {pathlib.Path(summary["bag"]).parent} (report.md, plots, '
          'bag)')


def main(argv=None) -> int:
    from remove_sim import list_scenarios
    parser = argparse.ArgumentParser(
        prog='remove-nav demo',
        description='Run the simulated Husky and the whole RE-MOVE graph (cost map, ensemble '
                    'policy, uncertainty monitor, language feedback) against a scenario; the '
                    'scripted operator answers help requests in words. Writes a run folder '
                    'with a rosbag2 of every topic, report.md and plots.')
    parser.add_argument('--scenario', default='scenario2',
                        help=f'scenario (default scenario2, the cloth-covered table; shipped: '
                             f'{", ".join(list_scenarios())})')
    parser.add_argument('--operator', choices=['scripted', 'described', 'tty', 'none'],
                        default='scripted',
                        help='who answers help requests: the scripted operator (who sees the '
                             'world), the described one (who knows only what each request '
                             'says the robot sees), you at this terminal, or nobody (the '
                             'robot waits)')
    parser.add_argument('--seed', type=int, default=0, help='scenario seed (default 0)')
    parser.add_argument('--out', metavar='DIR', help='run folder (default runs/demo-...)')
    parser.add_argument('--gui', action='store_true', help='show the PyBullet GUI')
    parser.add_argument('--no-llm', action='store_true',
                        help='do not load the language model (the parser alone translates)')
    parser.add_argument('--robots', type=int, metavar='N',
                        help='a fleet: N robots, each its own world (seeds SEED, SEED+1, ...) '
                             'and stack under robot1..robotN, one scripted person answering '
                             'them one at a time; writes DIR/fleet.json and a run folder per '
                             'robot')
    args = parser.parse_args(argv)
    if args.robots is not None and args.robots < 1:
        parser.error(f'--robots must be at least 1, got {args.robots}')
    if args.robots is not None:
        if args.operator != 'scripted' or args.gui:
            parser.error('--robots N runs with the scripted fleet operator and no GUI')
        fleet = run_fleet(args.robots, args.scenario, args.seed, args.out,
                          llm=not args.no_llm)
        out = args.out or '(runs/fleet-...)'
        print_fleet(fleet, out)
        return EXIT_OK if all('reached' in r['outcome'] for r in fleet['robots'].values()) \
            else EXIT_FAILED
    summary = run(args.scenario, args.seed, args.operator, args.out, args.gui,
                  llm=not args.no_llm)
    print_summary(summary)
    return EXIT_OK if summary['reached'] else EXIT_FAILED


if __name__ == '__main__':
    sys.exit(main())
