"""
The run report: what a RE-MOVE run (live, or replayed from a bag) did, in words and pictures.

:class:`RunLog` gathers the time series and events of a run from a rosbag2 of its topics
(:meth:`RunLog.from_bag`; :mod:`remove_nav.runners.replay` builds one by running the stack
offline); :func:`write_report` turns it into ``report.md`` with plots:

- ``map.png``: the path coloured by who was driving (the policy, nobody while waiting for
  help, the operator's steps), the obstacles (solid grey, pliable orange and hatched), start,
  goal and every help request as a numbered star;
- ``uncertainty.png``: epistemic uncertainty over time (log scale) with the changepoint
  probability, the help requests and the waiting / executing spans;
- ``costmap_<n>.png``: the robot-centric cost map the policy saw when it asked for help.

The run's data model and reading a bag are :mod:`remove_nav.bags.runlog`'s. Needs numpy and
matplotlib, never rclpy.
"""

import math
import pathlib
from typing import Dict, List, Optional, Sequence

import numpy as np

from remove_nav.bags.runlog import (CostmapSnapshot, EXECUTING_FEEDBACK, finite_number,
                                    GOAL_REACHED, HelpRequest, IDLE, NAVIGATING, RunLog, UNKNOWN,
                                    WAITING_FOR_HELP)
from remove_nav.core import husky
from remove_nav.core.monitor import CALIBRATED
from remove_nav.core.paths import write_json

# Who drives in each mode, as the map and the uncertainty plot draw it.
MODE_STYLE = {
    NAVIGATING: ('#1f77b4', 'policy driving'),
    WAITING_FOR_HELP: ('#d62728', 'waiting for help'),
    EXECUTING_FEEDBACK: ('#2ca02c', "executing the operator's steps"),
    GOAL_REACHED: ('#7f7f7f', 'within the goal tolerance'),
    IDLE: ('#7f7f7f', 'idle'),
    UNKNOWN: ('#555555', 'path (mode not recorded)'),
}
SOLID_COLOUR = '#6b6b6b'
PLIABLE_COLOUR = '#ff8c1a'
_EPISTEMIC_FLOOR = 1e-4


# --- words ------------------------------------------------------------------------------

_UNIT_WORDS = {'m': 'm', 'deg': '°', 's': 's', 'cells': 'cells'}


def _units() -> Dict[str, str]:
    from remove_nav.core.actions import load_action_set
    units = {}
    for name in ('grid', 'husky'):
        try:
            for action in load_action_set(name).actions:
                units[action.name] = action.unit
        except Exception:  # noqa: B902 a missing action set only loses units in the text
            pass
    return units


def format_steps(steps: Sequence[dict], units: Optional[Dict[str, str]] = None) -> str:
    """``forward 2 m, turn_left 60°, stop 1 s`` for a list of action steps."""
    units = _units() if units is None else units
    words = []
    for step in steps:
        action = str(step.get('action', '?'))
        amount = finite_number(step.get('amount'))
        if amount is None:
            words.append(f'{action} (default amount)')
            continue
        unit = _UNIT_WORDS.get(units.get(action, ''), '')
        sep = '' if unit == '°' else ' '
        words.append(f'{action} {amount:g}{sep}{unit}'.rstrip())
    return ', '.join(words) if words else '(no steps)'


def _seconds(t: float) -> str:
    return f'{t:.1f} s'


def _pose_words(pose) -> str:
    if pose is None:
        return 'unknown position'
    x, y, yaw = pose
    return f'({x:.2f}, {y:.2f}) m, heading {math.degrees(yaw):.0f}°'


def _rise_words(request: HelpRequest) -> str:
    before, after = request.mean_before, request.mean_after
    parts = []
    if before is not None and after is not None:
        ratio = (after / before) if before > 0 else math.inf
        fold = f' ({ratio:.0f}-fold)' if math.isfinite(ratio) else ''
        decided = request._number('ratio')
        if decided is not None:
            # What the monitor compared with its factor: both means offset by its noise floor.
            fold += f', {decided:.0f}-fold over its noise floor'
        parts.append(f'epistemic uncertainty rose from {before:.3g} to {after:.3g} nats{fold}')
    elif request.epistemic is not None:
        parts.append(f'epistemic uncertainty was {request.epistemic:.3g} nats')
    if request.changepoint_probability is not None:
        parts.append(f'changepoint probability {request.changepoint_probability:.2f}')
    numbers = ', '.join(parts)
    if request.reason == 'uncertainty rose':
        return numbers or 'uncertainty rose'
    return request.reason + (f' ({numbers})' if numbers else '')


# --- plots ------------------------------------------------------------------------------

def _save_with_legend(fig, handles, path):
    """Put the legend below the axes, then save; Noble's matplotlib 3.6 has no 'outside'."""
    tight = {}
    if handles:
        style = {'handles': handles, 'ncol': min(4, len(handles)), 'fontsize': 9, 'frameon': False}
        try:
            fig.legend(loc='outside lower center', **style)
        except ValueError:
            fig.legend(loc='upper center', bbox_to_anchor=(0.5, 0.0), **style)
            tight = {'bbox_inches': 'tight'}
    fig.savefig(path, **tight)


def _figure(width, height):
    from matplotlib.figure import Figure
    return Figure(figsize=(width, height), dpi=110, layout='constrained')


def _resolve_scenario(scenario, log: RunLog, notes: List[str]):
    """Find the Scenario from an object, a name or path, or the log's scenario name; or None."""
    from remove_sim.scenario import load_scenario, ScenarioError
    if scenario is None and log.scenario:
        try:
            found = load_scenario(log.scenario)
        except (ScenarioError, OSError, ValueError):
            notes.append(f'scenario {log.scenario!r} of the run was not found: no obstacles '
                         'drawn')
            return None
        if found.randomize.obstacle_xy > 0:
            notes.append(f'obstacles drawn where scenario {log.scenario!r} puts them before '
                         f'randomisation (up to {found.randomize.obstacle_xy:g} m off)')
        return found
    if isinstance(scenario, (str, pathlib.Path)):
        return load_scenario(scenario)
    return scenario


def plot_map(log: RunLog, path, scenario=None):
    """``map.png``: obstacles, the path coloured by mode, start, goal, numbered requests."""
    obstacles = list(scenario.obstacles) if scenario is not None else []
    x0, x1, y0, y1 = _map_bounds(log, obstacles)
    width = 10.0
    height = float(np.clip(width * (y1 - y0) / (x1 - x0) + 1.2, 3.8, 9.0))
    fig = _figure(width, height)
    ax = fig.add_subplot()
    handles = []
    _draw_scan_points(ax, log, handles)
    _draw_obstacles(ax, obstacles, handles)
    _draw_path(ax, log, handles)
    _draw_start_and_goal(ax, log, scenario, handles)
    _draw_collision_and_requests(ax, log, handles)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect('equal', adjustable='box')
    ax.grid(True, alpha=0.3)
    ax.set_xlabel('x [m] (odom frame)')
    ax.set_ylabel('y [m] (odom frame)')
    ax.set_title(_title(log))
    _save_with_legend(fig, handles, path)


def _map_bounds(log: RunLog, obstacles) -> tuple:
    """Return the map's ``(x0, x1, y0, y1)`` [m]: the path, goal and obstacles with a margin."""
    xs, ys = list(log.poses[:, 0]), list(log.poses[:, 1])
    if log.goal is not None:
        xs.append(log.goal[0])
        ys.append(log.goal[1])
    for ob in obstacles:
        fp = ob.footprint()
        xs += list(fp[:, 0])
        ys += list(fp[:, 1])
    if not xs and len(log.scan_points):
        xs, ys = list(log.scan_points[:, 0]), list(log.scan_points[:, 1])
    if not xs:
        xs, ys = [-1.0, 1.0], [-1.0, 1.0]
    margin = 1.5
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin, max(ys) + margin
    # Keep a readable height for a long, straight run.
    if (y1 - y0) < 0.35 * (x1 - x0):
        mid, half = 0.5 * (y0 + y1), 0.175 * (x1 - x0)
        y0, y1 = mid - half, mid + half
    return x0, x1, y0, y1


def _draw_scan_points(ax, log: RunLog, handles: list):
    from matplotlib.lines import Line2D
    if len(log.scan_points):
        ax.scatter(log.scan_points[:, 0], log.scan_points[:, 1], s=1.5, c='#a0a0a0',
                   linewidths=0, zorder=2.5, rasterized=True)
        handles.append(Line2D([], [], ls='', marker='.', color='#b0b0b0',
                              label='LiDAR returns'))


def _draw_obstacles(ax, obstacles, handles: list):
    """Draw the scenario's obstacles, solid grey or pliable orange and hatched, with names."""
    from matplotlib.patches import Patch, Polygon
    kinds = set()
    for ob in obstacles:
        fp = ob.footprint()
        if ob.solid:
            ax.add_patch(Polygon(fp, closed=True, facecolor=SOLID_COLOUR, edgecolor='#333333',
                                 lw=1.2, zorder=2))
        else:
            ax.add_patch(Polygon(fp, closed=True, facecolor=PLIABLE_COLOUR, alpha=0.35,
                                 edgecolor=PLIABLE_COLOUR, hatch='///', lw=1.5, zorder=2))
        kinds.add(ob.kind)
        if ob.name:
            cx, top = float(fp[:, 0].mean()), float(fp[:, 1].max())
            ax.annotate(ob.name.replace('_', ' '), (cx, top), xytext=(0, 4),
                        textcoords='offset points', ha='center', va='bottom', fontsize=9,
                        zorder=6, bbox={'boxstyle': 'round,pad=0.15', 'fc': 'white',
                                        'ec': 'none', 'alpha': 0.8})
    if 'solid' in kinds:
        handles.append(Patch(facecolor=SOLID_COLOUR, edgecolor='#333333',
                             label='solid obstacle'))
    if 'pliable' in kinds:
        handles.append(Patch(facecolor=PLIABLE_COLOUR, alpha=0.35, edgecolor=PLIABLE_COLOUR,
                             hatch='///', label='pliable (seen by the LiDAR, passable)'))


def _draw_path(ax, log: RunLog, handles: list):
    """Draw the path coloured by who was driving; a legend entry per mode that moved."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    if len(log.poses) > 1:
        xy = log.poses[:, :2]
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        modes = [m if m in MODE_STYLE else UNKNOWN for m in log.modes[:-1]]
        colours = [MODE_STYLE[m][0] for m in modes]
        ax.add_collection(LineCollection(segments, colors=colours, linewidths=2.6, zorder=3,
                                         capstyle='round'))
        lengths = np.hypot(*(segments[:, 1] - segments[:, 0]).T)
        for mode in MODE_STYLE:
            # A mode the robot stood still in (waiting) has no visible stretch of path.
            driven = sum(d for d, m in zip(lengths, modes) if m == mode)
            if driven > 0.25 and mode != IDLE:
                handles.append(Line2D([], [], color=MODE_STYLE[mode][0], lw=2.6,
                                      label=MODE_STYLE[mode][1]))


def _draw_start_and_goal(ax, log: RunLog, scenario, handles: list):
    """Draw the start with its heading, and the goal with its tolerance circle."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle
    if log.start is not None:
        sx, sy, syaw = log.start
        ax.plot(sx, sy, 'o', ms=10, mfc='white', mec='black', mew=2, zorder=5)
        ax.annotate('', (sx + 0.7 * math.cos(syaw), sy + 0.7 * math.sin(syaw)), (sx, sy),
                    arrowprops={'arrowstyle': '->', 'lw': 1.5, 'color': 'black'}, zorder=5)
        handles.append(Line2D([], [], ls='', marker='o', ms=9, mfc='white', mec='black',
                              mew=2, label='start'))
    if log.goal is not None:
        gx, gy = log.goal
        tolerance = log.goal_tolerance or (scenario.goal_tolerance if scenario else 0.5)
        ax.add_patch(Circle((gx, gy), tolerance, fill=False, ls='--', lw=1.2, ec='#2ca02c',
                            zorder=4))
        ax.plot(gx, gy, marker='X', ms=12, color='#2ca02c', mec='black', zorder=5)
        handles.append(Line2D([], [], ls='', marker='X', ms=11, color='#2ca02c', mec='black',
                              label='goal'))


def _draw_collision_and_requests(ax, log: RunLog, handles: list):
    """Draw a cross where a collision ended the run and a numbered star per help request."""
    from matplotlib.lines import Line2D
    if log.outcome == 'collision' and len(log.poses):
        end = log.poses[min(np.searchsorted(log.pose_t, log.end_t), len(log.poses) - 1)]
        ax.plot(end[0], end[1], marker='x', ms=14, mew=3, color='#d62728', zorder=6)
        handles.append(Line2D([], [], ls='', marker='x', ms=12, mew=3, color='#d62728',
                              label='collision'))
    for n, request in enumerate(log.help_requests, 1):
        if request.pose is None:
            continue
        hx, hy, _ = request.pose
        ax.plot(hx, hy, marker='*', ms=22, color='#ffd21f', mec='black', mew=1.2, zorder=7)
        ax.annotate(str(n), (hx, hy), xytext=(9, 9), textcoords='offset points',
                    fontsize=11, fontweight='bold', zorder=8,
                    bbox={'boxstyle': 'circle,pad=0.2', 'fc': 'white', 'ec': 'black',
                          'lw': 0.8})
    if log.help_requests:
        handles.append(Line2D([], [], ls='', marker='*', ms=16, color='#ffd21f', mec='black',
                              label='help request (numbered)'))


def _title(log: RunLog) -> str:
    name = log.scenario or pathlib.Path(log.source).name or 'run'
    n = len(log.help_requests)
    asked = f'{n} help request{"" if n == 1 else "s"}'
    outcome = log.outcome + (f' ({log.outcome_detail})' if log.outcome_detail and
                             log.outcome != 'unknown' else '')
    if log.kind == 'replay':
        recorded = f', recorded run: {outcome}' if log.outcome != 'unknown' else ''
        return f'{name}, replayed offline: {asked} over {log.duration:.1f} s{recorded}'
    return f'{name}: {outcome} after {log.duration:.1f} s, {asked}'


def _with_gaps(t, y, gap_s: float = 0.5):
    """``(t, y)`` with a NaN wherever samples stop for longer than ``gap_s``, to break lines."""
    t, y = np.asarray(t, dtype=np.float64), np.asarray(y, dtype=np.float64)
    breaks = np.flatnonzero(np.diff(t) > gap_s) + 1
    return np.insert(t, breaks, np.nan), np.insert(y, breaks, np.nan)


def plot_uncertainty(log: RunLog, path, threshold: Optional[float] = None,
                     baseline: Optional[float] = None):
    """
    ``uncertainty.png``: epistemic (log) and changepoint probability over time.

    :param threshold: the detector's request threshold, on the probability axis.
    :param baseline: the calibrated obstacle-free level [nats], as a reference line.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.ticker import FuncFormatter, NullFormatter

    fig = _figure(11.0, 4.6)
    ax = fig.add_subplot()
    handles = []
    for t0, t1, mode in log.mode_spans():
        if mode in (WAITING_FOR_HELP, EXECUTING_FEEDBACK):
            ax.axvspan(t0, t1, color=MODE_STYLE[mode][0], alpha=0.13, lw=0, zorder=0)
    for mode in (WAITING_FOR_HELP, EXECUTING_FEEDBACK):
        if any(m == mode for _, _, m in log.mode_spans()):
            handles.append(Patch(color=MODE_STYLE[mode][0], alpha=0.25,
                                 label=MODE_STYLE[mode][1]))
    if len(log.uncertainty_t):
        ax.plot(*_with_gaps(log.uncertainty_t, np.maximum(log.epistemic, _EPISTEMIC_FLOOR)),
                color='#1f77b4', lw=1.4, zorder=3)
        handles.insert(0, Line2D([], [], color='#1f77b4', lw=1.6,
                                 label='epistemic uncertainty (left)'))
    else:
        ax.text(0.5, 0.5, 'no uncertainty recorded', transform=ax.transAxes, ha='center',
                color='0.4')
    if baseline is not None and baseline > 0:
        ax.axhline(baseline, color='0.35', ls=':', lw=1.2, zorder=2)
        handles.append(Line2D([], [], color='0.35', ls=':', lw=1.2,
                              label=f'obstacle-free level ({baseline:.2g} nats, calibration)'))
    ax.set_yscale('log')
    values = [v for v in (list(np.maximum(log.epistemic, _EPISTEMIC_FLOOR)) +
                          ([baseline] if baseline else [])) if v > 0]
    if values:
        low, high = min(values), max(values)
        # At least two decades, so a flat line is not blown up into noise.
        ax.set_ylim(min(low / 1.5, high / 100.0), high * 1.5)
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f'{v:g}'))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_ylabel('epistemic uncertainty [nats] (log scale)')
    clock = 'sim time' if log.clock.startswith('sim') else 'time since the bag started'
    ax.set_xlabel(f'time [s] ({clock})')
    ax.grid(True, which='major', alpha=0.3)
    top = ax.twinx()
    if len(log.changepoint_t):
        top.plot(*_with_gaps(log.changepoint_t, log.changepoint_probability), color='#9467bd',
                 lw=1.1,
                 alpha=0.85, drawstyle='steps-post', zorder=2)
        handles.append(Line2D([], [], color='#9467bd', lw=1.2,
                              label='changepoint probability (right)'))
    if threshold is not None:
        top.axhline(threshold, color='#9467bd', ls=':', lw=1)
        handles.append(Line2D([], [], color='#9467bd', ls=':', lw=1,
                              label=f'request threshold {threshold:g} (right)'))
    top.set_ylim(0.0, 1.05)
    top.set_ylabel('changepoint probability')
    for n, request in enumerate(log.help_requests, 1):
        ax.axvline(request.t, color='#d62728', lw=1.6, ls='--', zorder=4)
        ax.annotate(f'help {n}', (request.t, 1.0), xycoords=('data', 'axes fraction'),
                    xytext=(3, -14), textcoords='offset points', color='#d62728',
                    fontweight='bold', fontsize=10)
    for request in log.recorded_help_requests:
        ax.axvline(request.t, color='black', lw=1.0, ls=':', zorder=4)
    if log.help_requests:
        handles.append(Line2D([], [], color='#d62728', ls='--', lw=1.6,
                              label='help request' if log.kind == 'run'
                              else 'help request (replay)'))
    if log.recorded_help_requests:
        handles.append(Line2D([], [], color='black', ls=':', lw=1.0,
                              label='help request (recorded run)'))
    times = [a for a in (log.uncertainty_t, log.pose_t) if len(a)]
    if times:
        ax.set_xlim(min(float(a[0]) for a in times), max(float(a[-1]) for a in times))
    ax.set_title('When the policy was unsure: epistemic uncertainty and the changepoint '
                 'detector')
    _save_with_legend(fig, handles, path)


def plot_costmap(snapshot: CostmapSnapshot, path, number: int, goal=None, scenario=None,
                 request_t: Optional[float] = None):
    """``costmap_<n>.png``: the robot-centric cost map, robot and heading, goal direction."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon, Rectangle

    values = snapshot.values
    h, w = values.shape
    ox, oy = snapshot.origin
    res = snapshot.resolution
    extent = (ox, ox + w * res, oy, oy + h * res)
    fig = _figure(7.2, 6.0)
    ax = fig.add_subplot()
    image = ax.imshow(values, origin='lower', extent=extent, cmap='magma_r', vmin=0, vmax=100,
                      interpolation='nearest')
    bar = fig.colorbar(image, ax=ax, shrink=0.85)
    bar.set_label('cost (0 free .. 100), obstacles dark')
    handles = [Line2D([], [], color='#00a2ff', lw=2, label='robot and heading')]
    ax.add_patch(Rectangle((-husky.HALF_LENGTH, -husky.HALF_WIDTH), 2 * husky.HALF_LENGTH,
                           2 * husky.HALF_WIDTH, fill=False, ec='#00a2ff', lw=2, zorder=4))
    ax.annotate('', (0.9, 0.0), (0.0, 0.0), zorder=5,
                arrowprops={'arrowstyle': '-|>', 'lw': 2, 'color': '#00a2ff',
                            'mutation_scale': 18})
    pose = snapshot.pose
    if pose is not None and goal is not None:
        px, py, yaw = pose
        dx, dy = goal[0] - px, goal[1] - py
        gx = math.cos(yaw) * dx + math.sin(yaw) * dy
        gy = -math.sin(yaw) * dx + math.cos(yaw) * dy
        distance = math.hypot(gx, gy)
        if distance > 1e-6:
            reach = min(distance, 0.8 * min(-ox, -oy, ox + w * res, oy + h * res))
            ax.annotate('', (gx / distance * reach, gy / distance * reach), (0.0, 0.0),
                        zorder=5, arrowprops={'arrowstyle': '-|>', 'lw': 2, 'color': '#2ca02c',
                                              'ls': '--', 'mutation_scale': 16})
            handles.append(Line2D([], [], color='#2ca02c', lw=2, ls='--',
                                  label=f'towards the goal ({distance:.1f} m)'))
    if pose is not None and scenario is not None:
        px, py, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        drawn = set()
        for ob in scenario.obstacles:
            fp = ob.footprint() - np.array([px, py])
            local = np.stack([c * fp[:, 0] + s * fp[:, 1], -s * fp[:, 0] + c * fp[:, 1]], 1)
            lo, hi = local.min(axis=0), local.max(axis=0)
            if hi[0] < extent[0] or lo[0] > extent[1] or hi[1] < extent[2] or lo[1] > extent[3]:
                continue
            colour = '#3cb4ff' if ob.solid else PLIABLE_COLOUR
            ax.add_patch(Polygon(local, closed=True, fill=False, ec=colour, lw=1.6, ls='--',
                                 zorder=3))
            if ob.kind not in drawn:
                drawn.add(ob.kind)
                handles.append(Line2D([], [], color=colour, lw=1.6, ls='--',
                                      label=f'true outline, {ob.kind}'))
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect('equal')
    ax.set_xlabel('x forward [m]')
    ax.set_ylabel('y left [m]')
    when = request_t if request_t is not None else snapshot.t
    ax.set_title(f'Cost map at help request {number} (t = {when:.1f} s), robot-centric')
    ax.legend(handles=handles, loc='upper left', fontsize=8, framealpha=0.85)
    fig.savefig(path)


# --- the report -------------------------------------------------------------------------

def write_report(log: RunLog, out_dir, scenario=None, threshold: Optional[float] = None,
                 baseline: Optional[float] = None) -> Dict[str, pathlib.Path]:
    """
    Write ``report.md``, ``report.json`` (the same in plain values) and the plots.

    All go into ``out_dir``.

    :param scenario: a :class:`~remove_sim.scenario.Scenario` (the sampled one of the run,
        for exact obstacles), a scenario name or YAML path, or None to use the scenario the
        log names (as written, before randomisation), if any.
    :param threshold: the detector's request threshold, drawn on the probability axis;
        :param baseline: its obstacle-free level [nats]; both default to the calibrated
        monitor's (:data:`~remove_nav.core.monitor.CALIBRATED`).
    :return: ``{'report', 'summary', 'map', 'uncertainty', 'costmap_1', ...: path}``.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    notes = list(log.notes)
    scene = _resolve_scenario(scenario, log, notes)
    paths = {'map': out / 'map.png', 'uncertainty': out / 'uncertainty.png'}
    plot_map(log, paths['map'], scene)
    threshold = CALIBRATED.threshold if threshold is None else threshold
    baseline = CALIBRATED.baseline if baseline is None else baseline
    plot_uncertainty(log, paths['uncertainty'], threshold, baseline)
    for n, request in enumerate(log.help_requests, 1):
        if request.costmap is not None:
            paths[f'costmap_{n}'] = out / f'costmap_{n}.png'
            plot_costmap(request.costmap, paths[f'costmap_{n}'], n, log.goal, scene, request.t)
    paths['summary'] = out / 'report.json'
    write_json(paths['summary'], summary(log))
    paths['report'] = out / 'report.md'
    paths['report'].write_text(_markdown(log, paths, notes))
    return paths


def summary(log: RunLog) -> dict:
    """Return the run in plain values (what ``report.json`` holds)."""
    requests = []
    for i, request in enumerate(log.help_requests):
        instructions, sequences, _ = log.responses(i)
        executed = [s for s in sequences if s.command == 'execute']
        requests.append({
            't': request.t, 'pose': None if request.pose is None else list(request.pose),
            'reason': request.reason, 'lasted_s': request.lasted_s,
            'epistemic': request.epistemic,
            'changepoint_probability': request.changepoint_probability,
            'mean_before': request.mean_before, 'mean_after': request.mean_after,
            'description': request.description, 'view': request.view,
            'instructions': [x.text for x in instructions],
            'steps': [s.steps for s in executed]})
    return {'source': log.source, 'kind': log.kind, 'clock': log.clock,
            'scenario': log.scenario, 'outcome': log.outcome, 'detail': log.outcome_detail,
            'duration_s': log.duration, 'path_length_m': log.path_length,
            'straight_line_m': log.straight_line,
            'goal': None if log.goal is None else list(log.goal),
            'help_requests': requests,
            'recorded_help_requests': [r.t for r in log.recorded_help_requests],
            'notes': log.notes}


def _markdown(log: RunLog, paths, notes) -> str:
    title = log.scenario or pathlib.Path(log.source).name or 'run'
    lines = [f'# RE-MOVE {"replay" if log.kind == "replay" else "run"} report: {title}', '']
    if log.kind == 'replay':
        lines += ['The recorded sensor data were run through the cost map, the policy and the '
                  'uncertainty monitor offline: this says when, and why, the robot would have '
                  'asked for help.', '']
    ratio = (f' ({log.path_length / log.straight_line:.2f} times the straight line of '
             f'{log.straight_line:.1f} m)' if log.straight_line > 0.05 else '')
    outcome = log.outcome + (f': {log.outcome_detail}' if log.outcome_detail else '')
    n = len(log.help_requests)
    lines += ['| | |', '|---|---|',
              f'| outcome | {outcome if log.kind == "run" else "recorded: " + outcome} |',
              f'| time | {_seconds(log.duration)} |',
              f'| path length | {log.path_length:.1f} m{ratio} |',
              f'| help requests | {n}{" (replay)" if log.kind == "replay" else ""} |']
    if log.kind == 'replay' and log.recorded_help_requests:
        lines.append(f'| help requests of the recorded run | {len(log.recorded_help_requests)} '
                     '(at ' + ', '.join(_seconds(r.t) for r in log.recorded_help_requests)
                     + ') |')
    if log.goal is not None:
        lines.append(f'| goal | ({log.goal[0]:.2f}, {log.goal[1]:.2f}) m in odom |')
    lines += [f'| clock | {log.clock} |', f'| source | `{log.source}` |', '',
              f'![Map of the run]({paths["map"].name})', '']
    lines += ['## Help requests', '']
    if not log.help_requests:
        lines += ['The robot did not ask for help.' if log.kind == 'run'
                  else 'The robot would not have asked for help.', '']
    units = _units()
    for i, request in enumerate(log.help_requests):
        lines += _request_lines(log, i, request, paths, units)
    lines += ['## Uncertainty over time', '',
              f'![Epistemic uncertainty and changepoint probability]'
              f'({paths["uncertainty"].name})', '']
    if len(log.epistemic):
        lines += [f'Epistemic uncertainty: median {np.median(log.epistemic):.3g} nats, '
                  f'highest {np.max(log.epistemic):.3g} nats at '
                  f'{_seconds(float(log.uncertainty_t[int(np.argmax(log.epistemic))]))}.', '']
    if log.mode_changes:
        lines += ['## Timeline' + (' of the recorded run' if log.kind == 'replay' and
                                   log.recorded_help_requests else ''), '',
                  '| time | mode | why |', '|---|---|---|']
        lines += [f'| {_seconds(t)} | {mode} | {reason} |' for t, mode, reason in
                  log.mode_changes]
        lines.append('')
    if notes:
        lines += ['## Notes', ''] + [f'- {note}' for note in notes] + ['']
    return '\n'.join(lines)


def _request_lines(log: RunLog, i: int, request, paths, units) -> List[str]:
    """Return the report's section on help request ``i``: why, what was said, what followed."""
    lines = [f'### {i + 1}. At {_seconds(request.t)}, {_pose_words(request.pose)}', '']
    lines.append(f'- **Why:** {_rise_words(request)}.')
    if request.lasted_s > 0:
        lines.append(f'- **Lasted** {request.lasted_s:.2f} s, until {_seconds(request.until)} '
                     '(asked again every tick, taken as one).')
    if request.message:
        lines.append(f'- **The robot said:** "{request.message}"')
    if request.description:
        lines.append(f'- **What it saw:** {request.description}')
    instructions, sequences, feedback = log.responses(i)
    # A replay's requests are its own; what the operator said belongs to the recorded run.
    was = 'Recorded ' if log.kind == 'replay' else ''
    for instruction in instructions:
        lines.append(f'- **{was}{"i" if was else "I"}nstruction** at '
                     f'{_seconds(instruction.t)}: "{instruction.text}"')
    if log.kind == 'run' and not instructions:
        lines.append('- **Instruction:** none recorded.')
    for fb in feedback:
        if fb.status in ('rejected', 'confirm', 'cancelled'):
            lines.append(f'- **{was}{"l" if was else "L"}anguage feedback** ({fb.status}) '
                         f'at {_seconds(fb.t)}: {fb.message}')
    for seq in sequences:
        if seq.command == 'execute':
            via = f' (by the {seq.source})' if seq.source else ''
            lines.append(f'- **Became the steps**{via}: {format_steps(seq.steps, units)}')
        else:
            lines.append(f'- **Operator command:** {seq.command} at {_seconds(seq.t)}')
    back = next((t for t, mode, _ in log.mode_changes
                 if t > request.t and mode == NAVIGATING), None)
    if back is not None:
        lines.append(f'- **{"The recorded run moved" if was else "Moved"} on** under the '
                     f'policy at {_seconds(back)} ({back - request.t:.1f} s after asking).')
    key = f'costmap_{i + 1}'
    if key in paths:
        lines += ['', f'![Cost map at help request {i + 1}]({paths[key].name})']
    lines.append('')
    return lines
