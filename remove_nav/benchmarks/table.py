"""
``remove-nav bench table``: the paper's table (PAPER.md section 5), reproduced in simulation.

Seeded trials over scenarios 1-3 (start, goal and obstacles jittered by each scenario's
``randomize`` block; trial ``i`` uses seed ``S + i`` for every method, so the methods meet the
same worlds) and three methods:

- ``dwa``: the DWA baseline (:mod:`remove_nav.core.dwa`), every LiDAR return an obstacle;
- ``remove_no_feedback``: the shipped policy and calibrated monitor; when it asks nobody
  answers, so it stays where it stopped;
- ``remove``: the same, with the scripted operator's words through the language translator.

Also the simulated outdoor case (a tree, a boat on the path) and obstacle-free driving (help
requests per 100 m over at least a kilometre, seeds apart from those the monitor was
calibrated on). In-process by default: the same cores as the ROS nodes, stepped together,
deterministic for a seed.

The obstacle-free driving is in ``train``'s open ground unless ``--free-scenario`` names another
scenario (``office``: indoor sites with nothing new in them); every request there counts as a
false one, whatever is within 2 m (a wall always is). Any scenario beside scenarios 1-3 (the
outdoor ones, ``office_blocked``) also reports how often RE-MOVE asked before contact.

An episode ends at the goal, at a collision, at the scenario's time limit, or when the base
has not moved ``--give-up`` seconds (a robot waiting for an answer that never comes, or DWA
frozen in front of a wall, stays so until the time limit: the outcome is the same, the
benchmark just does not simulate the wait).
"""

import argparse
import dataclasses
import math
import multiprocessing
import pathlib
import sys
import time
from typing import List, Optional

import numpy as np

from remove_nav.benchmarks import write_json
from remove_nav.core import husky
from remove_nav.core.protocol import Mode

METHODS = ('dwa', 'remove_no_feedback', 'remove')
SCENARIOS = ('scenario1', 'scenario2', 'scenario3')
OUTDOOR = ('tree', 'boat')
FREE_SCENARIO = 'train'
# Seeds of obstacle-free driving: apart from the demonstrations (0-119) and the monitor's
# calibration (5000-5089).
FREE_SEED = 9000
FALSE_WITHIN_M = 2.0
AHEAD_HALF_ANGLE_DEG = 60.0

# PAPER.md section 5, the real Husky: success [0..1] and path / straight-line distance.
PAPER = {
    'success_rate': {'dwa': (1.0, 1.0, 0.0), 'remove_no_feedback': (0.4, 0.3, 0.1),
                     'remove': (1.0, 0.9, 0.8)},
    'trajectory_length': {'dwa': (1.241, 1.311, 0.672),
                          'remove_no_feedback': (0.951, 0.863, 0.769),
                          'remove': (1.298, 1.134, 1.093)},
}
NO_FEEDBACK_TIMEOUT_S = 5.0
"""RE-MOVE without feedback: when nobody answers in this long, the robot moves on with its
policy, as the paper's unanswered robot did (the node's default, help_timeout_s 0, waits)."""
LABELS = {'dwa': 'DWA', 'remove_no_feedback': 'RE-MOVE without feedback', 'remove': 'RE-MOVE'}


@dataclasses.dataclass(frozen=True)
class Task:
    scenario: str
    method: str
    seed: int
    give_up_s: float
    keep_path: bool = False
    ros: bool = False
    phrasing: str = 'metric'
    params: Optional[str] = None
    operator: str = 'scripted'


# --- one trial (runs in a worker process) -----------------------------------------------------
_PARTS = {}


def _parts(params: Optional[str] = None):
    """
    Return the policy, the monitor's settings, the loop's settings and the translator.

    The shipped policy and calibrated monitor; with ``params`` (a parameter file such as
    ``remove-nav adapt`` writes), its ``policy.model_path``, its monitor and its loop settings.
    """
    if params not in _PARTS:
        import torch
        from remove_nav.core.actions import load_action_set
        from remove_nav.core.language import Translator
        from remove_nav.core.loop import LoopConfig
        from remove_nav.core.monitor import MonitorConfig
        from remove_nav.core.policy import EnsemblePolicy

        torch.set_num_threads(1)
        policy, monitor, loop = EnsemblePolicy.load_default(), MonitorConfig(), LoopConfig()
        if params is not None:
            from remove_nav.runners.replay import ReplaySettings
            settings = ReplaySettings.from_params(params)
            monitor, loop = settings.monitor, settings.loop
            model = settings.model_path
            policy = EnsemblePolicy.load(model) if model else policy
        _PARTS[params] = {'policy': policy, 'monitor': monitor, 'loop': loop,
                          'translator': Translator(load_action_set('husky'))}
    return _PARTS[params]


def obstacle_ahead(obstacles, pose, half_angle_deg=AHEAD_HALF_ANGLE_DEG) -> float:
    """
    Return the distance [m] from the front bumper to the nearest obstacle outline point ahead.

    Ahead is within ``half_angle_deg`` of the heading, seen from base_link; inf when there is
    none.
    """
    x, y, yaw = pose
    best = math.inf
    for ob in obstacles:
        outline = ob.footprint()
        edges = np.concatenate([outline, outline[:1]])
        pts = np.concatenate([np.linspace(a, b, max(2, int(np.hypot(*(b - a)) / 0.05) + 1))
                              for a, b in zip(edges[:-1], edges[1:])])
        dx, dy = pts[:, 0] - x, pts[:, 1] - y
        bearing = np.degrees(np.arctan2(dy, dx) - yaw)
        bearing = (bearing + 180.0) % 360.0 - 180.0
        ahead = np.abs(bearing) <= half_angle_deg
        if ahead.any():
            best = min(best, float(np.hypot(dx[ahead], dy[ahead]).min()) - husky.HALF_LENGTH)
    return max(best, 0.0)


def _help(obstacles, pose, t, reason, status='', instruction='') -> dict:
    """Make a help request's record: when, where, why, what was said, what lay ahead."""
    x, y = pose[0], pose[1]
    return {'time': round(float(t), 2), 'reason': reason,
            'nearest_obstacle': round(min((o.distance_to(x, y) for o in obstacles),
                                          default=math.inf), 3),
            'obstacle_ahead': round(obstacle_ahead(obstacles, pose), 3),
            'status': status, 'instruction': instruction,
            'pose': [round(float(v), 3) for v in pose]}


def _record(task, reached, collided, stuck, t, path_length, straight_line, helps) -> dict:
    return {'scenario': task.scenario, 'method': task.method, 'seed': task.seed,
            'reached': bool(reached), 'collided': bool(collided), 'stuck': bool(stuck),
            'time': round(float(t), 3), 'path_length': round(float(path_length), 3),
            'straight_line': round(float(straight_line), 3), 'helps': helps}


def _scene(world, path) -> dict:
    """Return the path and the concrete world, for the figure's maps."""
    sc = world.scenario
    return {'path': np.round(np.asarray(path, dtype=np.float64), 3).tolist(),
            'obstacles': [dataclasses.asdict(o) for o in sc.obstacles],
            'start': [sc.start.x, sc.start.y], 'goal': list(world.goal)}


def run_trial(task: Task) -> dict:
    """One episode of one method in one seeded world; a JSON-ready record."""
    if task.ros:
        return run_ros_trial(task)
    from remove_sim import HuskyWorld, load_scenario
    from remove_nav.runners.episode import run_dwa_episode, run_episode

    with HuskyWorld(load_scenario(task.scenario), seed=task.seed) as world:
        if task.method == 'dwa':
            result = run_dwa_episode(world, seed=task.seed, give_up_s=task.give_up_s)
        else:
            parts = _parts(task.params)
            answered = task.method == 'remove'
            config = dataclasses.replace(
                parts['loop'], help_timeout_s=0.0 if answered else NO_FEEDBACK_TIMEOUT_S)
            result = run_episode(world, parts['policy'], parts['monitor'],
                                 parts['translator'] if answered else None, seed=task.seed,
                                 config=config, give_up_s=task.give_up_s,
                                 phrasing=task.phrasing, operator=task.operator)
        obstacles = world.scenario.obstacles
        helps = []
        for h in result.helps:
            helps.append(_help(obstacles, h.pose, h.time, h.reason, h.status, h.instruction))
            helps[-1]['told_m'] = round(float(h.told_m), 3)
            helps[-1]['description'] = h.description
        record = _record(task, result.reached, result.collided, result.stuck, result.time,
                         result.path_length, result.straight_line, helps)
        record['policy_distance'] = round(float(result.policy_distance), 3)
        if task.keep_path:
            record.update(_scene(world, np.vstack([result.poses[::10, :2],
                                                   result.poses[-1:, :2]])))
            record['path_modes'] = result.modes[::10] + result.modes[-1:]
    return record


def run_ros_trial(task: Task, wall_limit_s: float = 600.0) -> dict:
    """
    Run the same trial through the real ROS graph.

    The simulator node and either the RE-MOVE nodes (with the scripted operator node for
    ``remove``) or ``dwa_baseline``, over DDS in one process, in sim time and deterministic
    lockstep (:class:`~remove_nav.runners.bringup.Lockstep`).
    """
    import rclpy
    from rclpy.context import Context

    from remove_nav.runners.bringup import build_nodes, DEFAULT_PARAMS, in_lockstep, ros_args
    from remove_nav.runners.observer import follow_run

    context = Context()
    rclpy.init(args=ros_args(DEFAULT_PARAMS), context=context)
    try:
        nodes = build_nodes(context=context, scenario=task.scenario, seed=task.seed,
                            operator=task.operator if task.method == 'remove' else 'none',
                            driven=True, llm=False,
                            planner='dwa' if task.method == 'dwa' else 'remove')
        observer = follow_run(context)
        sim = nodes[0]
        poses, anchor, stuck = [], None, False
        started = time.monotonic()
        with in_lockstep(nodes + [observer], context) as step:
            while not observer.finished and time.monotonic() - started < wall_limit_s:
                step.cycle()
                world = sim.world
                here = (*world.pose()[:2], world.time)
                if not poses or here[2] - poses[-1][2] >= 0.5:
                    poses.append(here)
                if anchor is None or math.hypot(here[0] - anchor[0],
                                                here[1] - anchor[1]) > 0.1:
                    anchor = here
                if task.give_up_s > 0 and here[2] - anchor[2] >= task.give_up_s:
                    stuck = True
                    break
            step.settle()
            wall = time.monotonic() - started
            st = sim.status()
            world = sim.world
            obstacles = world.scenario.obstacles
            helps = []
            for h in observer.helps:
                p = h.get('pose') or st['pose']
                helps.append(_help(obstacles, (p['x'], p['y'], p['yaw']),
                                   float(h.get('stamp', 0.0)), h.get('reason', '')))
                helps[-1]['description'] = h.get('description', '')
            for h, f in zip(helps, observer.feedback):
                h['instruction'] = f.get('instruction', '')
                h['status'] = 'ok' if f.get('status') == 'accepted' else f.get('status', '')
            reached = bool(st['goal_reached'] and not st['collided'])
            record = _record(task, reached, st['collided'], stuck and not reached, st['time'],
                             st['distance_travelled'], world.scenario.straight_line_distance,
                             helps)
            record.update(ros=True, wall_s=round(wall, 1))
            if task.keep_path:
                record.update(_scene(world, [(x, y) for x, y, _ in poses]))
    finally:
        rclpy.try_shutdown(context=context)
    return record


# --- summaries --------------------------------------------------------------------------------
def summarise(records: List[dict]) -> dict:
    """Per-cell figures over the trials of one method in one scenario."""
    n = len(records)
    reached = [r for r in records if r['reached']]
    lengths = [r['path_length'] / max(r['straight_line'], 1e-9) for r in records]
    cell = {
        'trials': n,
        'success_rate': len(reached) / n if n else 0.0,
        'trajectory_length': float(np.mean(lengths)) if n else 0.0,
        'collisions': sum(r['collided'] for r in records),
        'stuck': sum(r['stuck'] for r in records),
        'time_limit': sum(not (r['reached'] or r['collided'] or r['stuck']) for r in records),
        'time_to_goal_s': float(np.mean([r['time'] for r in reached])) if reached else None,
    }
    if records and records[0]['method'] != 'dwa':
        helps = [h for r in records for h in r['helps']]
        per_success = [len(r['helps']) for r in reached]
        asked = [h['obstacle_ahead'] for h in helps if h['reason'] == 'uncertainty rose']
        cell.update({
            'help_requests_per_episode': len(helps) / n if n else 0.0,
            'help_requests_per_successful_episode':
                float(np.mean(per_success)) if per_success else None,
            'max_help_requests_successful': max(per_success) if per_success else None,
            'false_help_requests': sum(h['obstacle_ahead'] > FALSE_WITHIN_M for h in helps),
            'help_reasons': {k: sum(h['reason'] == k for h in helps)
                             for k in sorted({h['reason'] for h in helps})},
            'obstacle_ahead_when_asked_m':
                float(np.median(asked)) if asked and np.isfinite(np.median(asked)) else None,
            'instructions_rejected': sum(h['status'] not in ('ok', '') for h in helps),
            'policy_distance_fraction': float(np.mean(
                [r.get('policy_distance', 0.0) / max(r['path_length'], 1e-9)
                 for r in records])) if n else None,
            'told_distance_m': float(np.mean([sum(h.get('told_m', 0.0) for h in r['helps'])
                                              for r in records])) if n else None,
            'most_told_in_one_answer_m': max((h.get('told_m', 0.0) for h in helps),
                                             default=0.0),
        })
    else:
        cell['help_requests_per_episode'] = 0.0
    return cell


def summarise_free(records: List[dict]) -> dict:
    distance = sum(r['path_length'] for r in records)
    helps = [h for r in records for h in r['helps']]
    return {
        'episodes': len(records), 'distance_m': round(distance, 1),
        'help_requests': len(helps),
        'help_reasons': {k: sum(h['reason'] == k for h in helps)
                         for k in sorted({h['reason'] for h in helps})},
        'false_help_per_100m': 100.0 * len(helps) / distance if distance else None,
        'reached': sum(r['reached'] for r in records),
        'collisions': sum(r['collided'] for r in records),
    }


# --- presentation -----------------------------------------------------------------------------
def _fmt(value, pct=False):
    if value is None:
        return '-'
    return f'{100 * value:.0f}' if pct else f'{value:.3g}' if isinstance(value, float) \
        else str(value)


def markdown(report: dict) -> str:
    sc = report['scenarios']
    names = [s for s in SCENARIOS if s in sc]
    head = '| metric | method | ' + ' | '.join(names) + ' |\n|---|---|' + '---|' * len(names)
    lines = ["### Scenarios 1-3: ours (the paper's real Husky in brackets)", '', head]
    for metric, pct in (('success_rate', True), ('trajectory_length', False)):
        label = 'success %' if pct else 'traj. length'
        for m in METHODS:
            cells = []
            for s in names:
                paper = PAPER[metric][m][SCENARIOS.index(s)]
                cells.append(f'{_fmt(sc[s][m][metric], pct)} ({_fmt(paper, pct)})'
                             if m in sc[s] else '-')
            lines.append(f'| {label} | {LABELS[m]} | ' + ' | '.join(cells) + ' |')
    for metric, label in (('collisions', 'collisions'), ('time_to_goal_s', 'time to goal [s]')):
        for m in METHODS:
            lines.append(f'| {label} | {LABELS[m]} | '
                         + ' | '.join(_fmt(sc[s][m][metric]) if m in sc[s] else '-'
                                      for s in names) + ' |')
    query = (('help_requests_per_episode', 'help requests / episode'),
             ('max_help_requests_successful', 'most help requests, successful episode'),
             ('false_help_requests', f'false requests (nothing within {FALSE_WITHIN_M:g} m '
                                     'ahead)'),
             ('obstacle_ahead_when_asked_m', 'obstacle ahead when asked [m, median]'),
             ('instructions_rejected', 'instructions rejected'),
             ('policy_distance_fraction', 'path driven by the policy (fraction)'),
             ('told_distance_m', 'driving the answers asked for [m / episode]'),
             ('most_told_in_one_answer_m', 'most driving asked for in one answer [m]'))
    for key, label in query:
        lines.append(f'| {label} | {LABELS["remove"]} | '
                     + ' | '.join(_fmt(sc[s]['remove'].get(key)) if 'remove' in sc[s] else '-'
                                  for s in names) + ' |')
    if not names:
        lines = []   # none of scenarios 1-3 was run: no empty table
    outdoor = [s for s in OUTDOOR if s in sc]
    if outdoor:
        lines += _others(sc, outdoor, 'Outdoor: a single solid obstacle on the way')
    others = [s for s in sc if s not in SCENARIOS + OUTDOOR]
    if others:
        lines += _others(sc, others, 'Other scenarios')
    free = report.get('free_driving')
    if free:
        where = f' in {free["scenario"]} layouts' if 'scenario' in free else ''
        lines += ['', f'### Obstacle-free driving{where}: {free["distance_m"]:.0f} m in '
                  f'{free["episodes"]} episodes: {free["help_requests"]} help requests, '
                  f'{_fmt(free["false_help_per_100m"])} per 100 m']
    return '\n'.join(lines) + '\n'


def _others(sc, names, title) -> List[str]:
    """Make the rows of scenarios outside the paper's table: success, length, when it asked."""
    lines = ['', f'### {title}', '',
             '| scenario | method | success % | traj. length | help requests / episode | '
             'asked before contact % |', '|---|---|---|---|---|---|']
    for s in names:
        for m in METHODS:
            if m in sc[s]:
                c = sc[s][m]
                before = c.get('asked_before_contact')
                lines.append(f'| {s} | {LABELS[m]} | {_fmt(c["success_rate"], True)} | '
                             f'{_fmt(c["trajectory_length"])} | '
                             f'{_fmt(c["help_requests_per_episode"])} | '
                             f'{_fmt(before, True)} |')
    return lines


def figure(report: dict, records: List[dict], path: pathlib.Path):
    """Success and length beside the paper's, where RE-MOVE asked, the first trial on each map."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    sc = report['scenarios']
    names = [s for s in SCENARIOS if s in sc]
    colours = {'dwa': '#7f7f7f', 'remove_no_feedback': '#ff7f0e', 'remove': '#1f77b4'}
    fig = plt.figure(figsize=(15, 9), constrained_layout=True)
    grid = fig.add_gridspec(2, 3)
    for col, (metric, label) in enumerate((('success_rate', 'success rate'),
                                           ('trajectory_length', 'path / straight line'))):
        ax = fig.add_subplot(grid[0, col])
        _draw_beside_paper(ax, sc, names, metric, label, colours)
        if col == 0:
            ax.set_ylim(0, 1.05)
            ax.legend(fontsize=8, loc='lower left')
    _draw_where_asked(fig.add_subplot(grid[0, 2]), records, names)
    for col, s in enumerate(names):
        _draw_first_trials(fig.add_subplot(grid[1, col]), records, s, colours)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _draw_beside_paper(ax, sc, names, metric, label, colours):
    """Draw one metric per scenario as bars per method, the paper's value as a black tick."""
    x = np.arange(len(names))
    for k, m in enumerate(METHODS):
        ours = [sc[s][m][metric] if m in sc[s] else np.nan for s in names]
        paper = [PAPER[metric][m][SCENARIOS.index(s)] for s in names]
        pos = x + (k - 1) * 0.27
        ax.bar(pos, ours, 0.25, color=colours[m], label=f'{LABELS[m]} (ours)')
        ax.scatter(pos, paper, marker='_', s=300, color='k', zorder=3,
                   label='paper (real Husky)' if k == 0 else None)
    ax.set_xticks(x, names)
    ax.set_ylabel(label)
    ax.set_title(label + ' per scenario')


def _draw_where_asked(ax, records, names):
    """Draw how far ahead the obstacle was when RE-MOVE asked, stacked by the reason."""
    asked = [h for r in records if r['scenario'] in names and r['method'] == 'remove'
             for h in r['helps']]
    reasons = sorted({h['reason'] for h in asked})
    bins = np.arange(0, 4.01, 0.25)
    ax.hist([[min(h['obstacle_ahead'], 3.99) for h in asked if h['reason'] == k]
             for k in reasons], bins=bins, stacked=True, label=reasons)
    ax.axvline(FALSE_WITHIN_M, color='k', ls='--', lw=1,
               label=f'{FALSE_WITHIN_M:g} m: beyond, a false request')
    ax.set_xlabel('obstacle ahead of the bumper when it asked [m]')
    ax.set_ylabel('help requests')
    ax.set_title('RE-MOVE: where and why it asked (scenarios 1-3)')
    ax.legend(fontsize=8)


def _draw_first_trials(ax, records, s, colours):
    """Draw the map of scenario ``s`` with each method's first trial on it and its requests."""
    drawn = False
    for m in ('dwa', 'remove', 'remove_no_feedback'):
        r = next((r for r in records if r['scenario'] == s and r['method'] == m), None)
        if r is None:
            continue
        if not drawn:
            _draw_world(ax, r)
            drawn = True
        track = np.asarray(r['path'])
        outcome = 'reached' if r['reached'] else 'collided' if r['collided'] else 'stopped'
        ax.plot(track[:, 0], track[:, 1], color=colours[m],
                lw=4 if m == 'remove_no_feedback' else 2,
                label=f'{LABELS[m]}: {outcome}')
        modes = r.get('path_modes')
        if m == 'remove' and modes:
            # Who drove: the operator's steps drawn over the policy's path.
            told = np.array([mode == Mode.EXECUTING_FEEDBACK for mode in modes[:-1]])
            for k in np.nonzero(told)[0]:
                ax.plot(track[k:k + 2, 0], track[k:k + 2, 1], color='#2ca02c', lw=3.5,
                        solid_capstyle='round',
                        label="RE-MOVE: the operator's steps" if k == told.argmax()
                        else None)
        for h in r['helps']:
            ax.plot(h['pose'][0], h['pose'][1], 'v', color=colours[m], ms=8,
                    markeredgecolor='k')
    ax.set_aspect('equal')
    ax.set_xlim(-5, 17)
    ax.set_ylim(-7, 7)
    ax.set_title(f'{s}, seed {r["seed"] if r else "-"} (triangles: help requests; '
                 'hatched: pliable)', fontsize=9)
    ax.legend(fontsize=8, loc='lower right')


def _draw_world(ax, record):
    """Draw a trial's obstacles (pliable ones light and hatched), its start and its goal."""
    from matplotlib.patches import Polygon
    from remove_sim.scenario import Obstacle
    for ob in record['obstacles']:
        o = Obstacle(**{k: tuple(v) if isinstance(v, list) else v for k, v in ob.items()})
        solid = o.solid
        ax.add_patch(Polygon(o.footprint(), closed=True,
                             facecolor='#555555' if solid else '#e8c07a',
                             edgecolor='k', hatch=None if solid else '//',
                             alpha=0.9 if solid else 0.6))
    ax.plot(*record['start'], 'ko', ms=6)
    ax.plot(*record['goal'], 'k*', ms=14)


# --- the command ------------------------------------------------------------------------------
def _parser():
    p = argparse.ArgumentParser(
        prog='remove-nav bench table',
        description="The paper's table in simulation: DWA, RE-MOVE without feedback and "
                    'RE-MOVE over scenarios 1-3 (and the outdoor tree and boat), plus help '
                    'requests per 100 m of obstacle-free driving. Writes JSON, a markdown '
                    "table and a figure; prints the paper's numbers beside ours.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('--trials', type=int, default=10, help='seeded trials per scenario and method')
    p.add_argument('--seed', type=int, default=0, help='seed of the first trial')
    p.add_argument('--json', metavar='PATH', default='bench_results/table.json',
                   help='write the results here; the markdown table and the figure go beside it')
    p.add_argument('--free-distance', type=float, default=1000.0, metavar='M',
                   help='obstacle-free driving for the false-alarm rate [m]; 0: skip it')
    p.add_argument('--scenarios', default=','.join(SCENARIOS + OUTDOOR),
                   help='comma-separated scenarios')
    p.add_argument('--free-scenario', metavar='NAME',
                   help="drive the obstacle-free part in this scenario's layouts instead of "
                        f"{FREE_SCENARIO}'s open ground (office: indoor sites); every request "
                        'there counts as false, since nothing new is there')
    p.add_argument('--methods', default=','.join(METHODS), help='comma-separated methods')
    p.add_argument('--give-up', type=float, default=20.0, metavar='S',
                   help='end an episode when the base has not moved for this long [s]')
    p.add_argument('--jobs', type=int, default=min(2, multiprocessing.cpu_count()),
                   help='worker processes (results do not depend on it)')
    p.add_argument('--ros', action='store_true',
                   help='run every trial through the real ROS graph (simulator node in '
                        'lockstep, the RE-MOVE nodes or dwa_baseline, DDS on localhost), one '
                        'at a time; about real time per trial instead of 30x')
    p.add_argument('--phrasing', choices=('metric', 'grounded'), default='metric',
                   help="the scripted operator's words at an obstacle: turns and metres, or "
                        "grounded ('go around the crate on the left', 'drive through it', the "
                        "distances worked out from the robot's cost map; in-process only)")
    p.add_argument('--operator', choices=('scripted', 'described'), default='scripted',
                   help='who answers: the scripted person who sees the world (ground truth), '
                        'or one who knows only what each help request says the robot sees '
                        '(its description) and what it answered before')
    p.add_argument('--params-file', metavar='YAML',
                   help='the policy (policy.model_path), monitor and loop settings of this '
                        'parameter file, e.g. the one remove-nav adapt writes (in-process '
                        'only; default: the shipped policy and calibrated monitor)')
    p.add_argument('--no-figure', action='store_true', help='skip the figure')
    return p


def _check(args, parser):
    from remove_sim import list_scenarios

    if args.trials < 1:
        parser.error(f'--trials must be at least 1, got {args.trials}')
    if args.jobs < 1:
        parser.error(f'--jobs must be at least 1, got {args.jobs}')
    if args.free_distance < 0:
        parser.error(f'--free-distance must be >= 0, got {args.free_distance}')
    if args.ros and args.params_file:
        parser.error('--params-file runs in-process only (with --ros, give the nodes the file)')
    if args.operator == 'described' and args.phrasing != 'metric':
        parser.error('--operator described speaks in turns and metres (no --phrasing grounded)')
    if args.ros and args.phrasing != 'metric':
        parser.error("--phrasing grounded runs in-process only (the simulator node's "
                     'operator speaks in turns and metres)')
    known = set(list_scenarios())
    scenarios = [s for s in args.scenarios.split(',') if s]
    unknown = [s for s in scenarios if s not in known]
    if args.free_scenario is not None and args.free_scenario not in known:
        unknown.append(args.free_scenario)
    if unknown:
        parser.error(f'unknown scenario {", ".join(unknown)}; known: {", ".join(sorted(known))}')
    methods = [m for m in args.methods.split(',') if m]
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        parser.error(f'unknown method {", ".join(bad) or "(none)"}; known: {", ".join(METHODS)}')
    return scenarios, methods


def _map(tasks, pool, desc):
    """Run ``tasks`` in ``pool`` (None: here), in order, with a progress bar."""
    from tqdm import tqdm

    runs = map(run_trial, tasks) if pool is None else pool.imap(run_trial, tasks)
    return list(tqdm(runs, total=len(tasks), desc=desc, unit='episode'))


def _drive_free(args, pool) -> List[dict]:
    """Obstacle-free episodes, in batches, until ``--free-distance`` metres are driven."""
    records, seed, batch = [], FREE_SEED, 16
    while sum(r['path_length'] for r in records) < args.free_distance:
        tasks = [Task(args.free_scenario or FREE_SCENARIO, 'remove', seed + i, args.give_up,
                      ros=args.ros, params=args.params_file)
                 for i in range(batch)]
        seed += batch
        driven = sum(r['path_length'] for r in records)
        records += _map(tasks, pool, f'obstacle-free {driven:.0f}/{args.free_distance:.0f} m')
    return records


def run(argv=None) -> dict:
    parser = _parser()
    args = parser.parse_args(argv)
    scenarios, methods = _check(args, parser)
    started = time.monotonic()
    tasks = [Task(s, m, args.seed + i, args.give_up, keep_path=True, ros=args.ros,
                  phrasing=args.phrasing, params=args.params_file, operator=args.operator)
             for s in scenarios for m in methods for i in range(args.trials)]
    # One ROS graph at a time: two in parallel on one domain would hear each other.
    jobs = 1 if args.ros else args.jobs
    pool = multiprocessing.get_context('spawn').Pool(jobs) if jobs > 1 else None
    try:
        records = _map(tasks, pool, 'trials (ROS)' if args.ros else 'trials')
        free = summarise_free(_drive_free(args, pool)) if args.free_distance > 0 else None
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    cells = {}
    for s in scenarios:
        cells[s] = {}
        for m in methods:
            rs = [r for r in records if r['scenario'] == s and r['method'] == m]
            cells[s][m] = summarise(rs)
            if s not in SCENARIOS and m != 'dwa':
                cells[s][m]['asked_before_contact'] = sum(
                    bool(r['helps']) and not (r['collided'] and r['helps'][0]['time'] >= r['time'])
                    for r in rs) / len(rs)
    report = {'scenarios': cells, 'trials': args.trials, 'seed': args.seed,
              'paper': PAPER, 'false_help_per_100m': None, 'phrasing': args.phrasing,
              'operator': args.operator}
    if free is not None:
        if args.free_scenario is not None:
            free['scenario'] = args.free_scenario
        report['free_driving'] = free
        report['false_help_per_100m'] = free['false_help_per_100m']
    report['wall_time_s'] = round(time.monotonic() - started, 1)
    report['machine'] = f'{multiprocessing.cpu_count()} cores, {args.jobs} worker processes'
    report['mode'] = 'ros' if args.ros else 'in-process'
    out = pathlib.Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    table = markdown(report)
    out.with_suffix('.md').write_text(table)
    if not args.no_figure:
        figure(report, records, out.with_suffix('.png'))
    write_json(out, report)
    write_json(out.parent / f'{out.stem}_trials.json', records, indent=None)
    print(table)
    print(f'wrote {out}, {out.with_suffix(".md")}'
          + ('' if args.no_figure else f', {out.with_suffix(".png")}')
          + f' ({report["wall_time_s"]:.0f} s)')
    return report


def main(argv=None) -> int:
    run(argv)
    return 0


if __name__ == '__main__':
    sys.exit(main())
