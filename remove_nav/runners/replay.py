"""
The offline replay: when, and why, RE-MOVE would have asked for help on a recorded drive.

No ROS needed (``remove-nav replay BAG``): the bag's scans and odometry go through the same steps
as the live stack, on 20 Hz control ticks of the bag's time. At each tick the latest scan
becomes the obstacle layer (``CostmapBuilder.update`` at the odometry pose of that scan, then
through the 0..100 OccupancyGrid scaling the policy node receives), the cost map is composed
with the latest odometry pose and the goal, exactly like the policy node does, and the
ensemble's epistemic uncertainty feeds the changepoint detector of the uncertainty monitor,
with its calibrated settings. The policy node's own requests are replayed too: the emergency
stop (an obstacle within ``estop_distance`` in the direction the chosen action drives) and
the progress watchdog.

A bag of a RE-MOVE run (with ``remove/state``) is replayed as it ran: the detector listens
only while the recorded mode is NAVIGATING and is reset with the hold-off when the run moves
on after help, like the live monitor, and a scan's obstacle layer becomes usable when the
recorded run's cost map of it arrived (the live pipeline's latency), so the replay reproduces
the live requests. Without ``remove/state`` every request is followed by a reset with
hold-off, as if help had come at once. The result is the run report of
:mod:`remove_nav.bags.report`.

Clock: messages are ordered by the bag's receive stamps; ticks run in sim time when the bag
holds ``/clock`` (the sim time at each message's receipt), else in receive time
(:class:`~remove_nav.bags.reading.RunClock`). Header stamps are not compared with anything, so
sim-time stamps in a wall-clock bag do no harm.

The goal: ``--goal X Y`` (odom frame), else the bag's goal topic, else the last odometry pose
of the bag (where the robot drove to).
"""

import dataclasses
import math
import pathlib
import sys
from typing import Callable, Dict, List, Optional, Tuple, Union

import numpy as np
from remove_nav.bags.frames import bag_laser_pose
from remove_nav.bags.reading import (latest_before, missing_topic_error, REPLAY_TOPICS,
                                     undecodable_topics)
from remove_nav.bags.runlog import (CostmapSnapshot, fill_poses, finish_path, HelpRequest,
                                    LOG_TOPICS, read_recording, Recording, RunLog)
from remove_nav.core import husky
from remove_nav.core.costmap import (costmap_to_occupancy_values, CostmapBuilder, map_origin,
                                     ScanError)
from remove_nav.core.executor import StepError
from remove_nav.core.loop import ControlPeriod, HuskyEmbodiment, LoopConfig, RemoveLoop
from remove_nav.core.monitor import HelpMonitor, MonitorConfig
from remove_nav.core.paths import config_dir
from remove_nav.core.protocol import ORIGIN_POLICY
from remove_nav.core.settings import ConfigError
from remove_nav.core.transport import obstacle_layer_as_sent
import yaml


@dataclasses.dataclass(frozen=True)
class ReplaySettings:
    """
    The parameters of the live nodes a replay reproduces (``config/remove_nav.yaml``).

    :param loop: the ``policy`` node's loop settings (control rate, timeouts, emergency stop,
        progress watch, chassis).
    :param monitor: the ``uncertainty_monitor``'s settings (the calibrated detector).
    :param scan_odom_timeout_s: the cost map builder drops a scan whose latest odometry is
        this much older [s].
    :param laser_pose: ``(x, y, yaw)`` of the laser in ``base_link``; None: where the bag's
        ``tf_static`` puts it, else at base_link.
    :param model_path: the ``policy`` node's policy file; empty: the shipped one.
    """

    loop: LoopConfig = LoopConfig()
    monitor: MonitorConfig = MonitorConfig()
    scan_odom_timeout_s: float = 0.5
    laser_pose: Optional[Tuple[float, float, float]] = None
    model_path: str = ''

    @property
    def changepoint(self):
        """Return the monitor's detector settings."""
        return self.monitor.changepoint

    def with_robot(self, length: Optional[float] = None, width: Optional[float] = None
                   ) -> 'ReplaySettings':
        """
        Return the settings for a robot of this footprint [m] (None: keep that dimension).

        The emergency stop and the blind zone are the chassis', so a bag of a small robot read
        with the Husky's 0.99 x 0.67 m stops for walls the robot passed.
        """
        try:
            half_length, half_width = husky.footprint_halves(length, width)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        changes = {}
        if length is not None:
            changes['body_half_length'] = half_length
        if width is not None:
            changes['body_half_width'] = half_width
        return dataclasses.replace(self, loop=dataclasses.replace(self.loop, **changes)) \
            if changes else self

    @classmethod
    def from_params(cls, path=None) -> 'ReplaySettings':
        """
        Read the settings in a parameter file: ``config/remove_nav.yaml`` when ``path`` is None.

        :raises ConfigError: naming the file and the bad entry.
        """
        path = pathlib.Path(path) if path is not None else config_dir() / 'remove_nav.yaml'
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f'cannot read the parameter file {path}: {exc}') from None
        if not isinstance(data, dict):
            raise ConfigError(f'{path}: expected node blocks, got {type(data).__name__}')

        def block(node, settings_class):
            # Keys are a node name or a pattern that matches it in any namespace (/**/policy).
            key = next((k for k in data if str(k).rstrip('/').split('/')[-1] == node), node)
            params = (data.get(key) or {}).get('ros__parameters') or {}
            if not isinstance(params, dict):
                raise ConfigError(f'{path}: {node}.ros__parameters must be a mapping')
            if settings_class is None:
                return params
            names = {f.name for f in dataclasses.fields(settings_class)}
            return settings_class.from_mapping({k: v for k, v in params.items() if k in names},
                                               f'{path}: {node}')

        builder = block('costmap_builder', None)
        model = block('policy', None).get('model_path') or ''
        laser = tuple(float(builder.get(k, 0.0)) for k in ('laser_x', 'laser_y', 'laser_yaw'))
        try:
            return cls(loop=block('policy', LoopConfig),
                       monitor=block('uncertainty_monitor', MonitorConfig),
                       scan_odom_timeout_s=float(builder.get('odom_timeout_s', 0.5)),
                       laser_pose=None if laser == (0.0, 0.0, 0.0) else laser,
                       model_path=str(model))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f'{path}: {exc}') from None


class _Progress:
    """A one-line progress bar on stderr (a line every 10 % when it is not a terminal)."""

    def __init__(self, total: int, enabled: Union[bool, Callable]):
        self.total = max(total, 1)
        self.callback = enabled if callable(enabled) else None
        self.enabled = bool(enabled)
        self.tty = sys.stderr.isatty()
        self._shown = -1

    def __call__(self, done: int, t: float, requests: int):
        if not self.enabled:
            return
        fraction = done / self.total
        if self.callback is not None:
            self.callback(fraction, t, requests)
            return
        step = int(fraction * (100 if self.tty else 10))
        if step == self._shown and done != self.total:
            return
        self._shown = step
        bar = '#' * int(30 * fraction) + '.' * (30 - int(30 * fraction))
        text = f'[{bar}] {100 * fraction:3.0f}%  t={t:7.1f} s  help requests: {requests}'
        if self.tty:
            sys.stderr.write('\r' + text + ('\n' if done == self.total else ''))
        else:
            sys.stderr.write(text + '\n')
        sys.stderr.flush()


def replay_bag(path, goal=None, topics: Optional[Dict[str, str]] = None, policy=None,
               progress: Union[bool, Callable] = False,
               settings: Optional[ReplaySettings] = None) -> Tuple[RunLog, List[float]]:
    """
    Run cost map, policy and uncertainty monitor over a bag, offline.

    :param goal: ``(x, y)`` [m] in the odometry frame; None: the bag's goal topic, else the
        last odometry pose.
    :param topics: ``{role: topic}`` overriding :data:`REPLAY_TOPICS` (``scan``, ``odom``,
        ``goal``, ``state``, ``clock``) and the recorded-run topics of
        :data:`~remove_nav.bags.report.LOG_TOPICS`.
    :param policy: an :class:`~remove_nav.core.policy.EnsemblePolicy`; None loads the shipped
        one.
    :param progress: True for a progress bar on stderr, or ``callback(fraction, t, requests)``.
    :param settings: the node parameters to reproduce; None reads ``config/remove_nav.yaml``.
    :return: ``(log, help request times [s])``, times on the clock the log names.
    :raises BagError: when the bag cannot be read or lacks scans or odometry.
    """
    settings = settings or ReplaySettings.from_params()
    wanted = {**LOG_TOPICS, **REPLAY_TOPICS, **(topics or {})}
    rec = read_recording(path, wanted, keep_scans=True)
    for role, option in (('scan', '--scan-topic'), ('odom', '--odom-topic')):
        if not (rec.scans if role == 'scan' else rec.odom):
            raise missing_topic_error(path, wanted[role], rec.skipped, option)
    settings, mount_note = _with_mount(path, wanted['scan'], settings)
    if policy is None:
        from remove_nav.core.policy import EnsemblePolicy
        policy = EnsemblePolicy.load_default()
    run = _Replay(rec, policy, settings, goal)
    run.run(_Progress(run.ticks, progress))
    run.log.notes.insert(0, mount_note)
    return run.log, [h.t for h in run.log.help_requests]


def _with_mount(path, scan_topic, settings):
    """
    Return the settings with the laser where the bag says, and a note saying where it is.

    A parameter file that sets ``laser_x``, ``laser_y`` or ``laser_yaw`` wins over the bag.
    """
    if settings.laser_pose is not None:
        x, y, yaw = settings.laser_pose
        return settings, (f'laser at x {x:+.3f} m, y {y:+.3f} m, yaw {math.degrees(yaw):+.1f} '
                          'deg in base_link (from the parameter file)')
    pose, note = bag_laser_pose(path, scan_topic)
    return dataclasses.replace(settings, laser_pose=pose), note


class _Replay:
    """
    One offline pass over a :class:`~remove_nav.bags.runlog.Recording`.

    The bag's inputs drive the same loop and monitor as live, on the policy's control ticks.
    """

    def __init__(self, rec: Recording, policy, settings: ReplaySettings, goal):
        self.rec, self.settings = rec, settings
        self.loop = RemoveLoop(HuskyEmbodiment(policy, settings.loop), settings.loop)
        self.monitor = HelpMonitor(settings.monitor)
        self.costmap = self.loop.body.costmap
        self.builder = CostmapBuilder(self.costmap)
        clock = rec.clock

        # When each message was in the live nodes' hands: in sim time no earlier than its own
        # stamp (the lockstep publishes a period's inputs before its clock), else on receipt.
        def ready(receive, stamp=None):
            t = clock(receive)
            return max(t, stamp) if clock.sim and stamp is not None else t
        inputs = [(ready(r, own), 0, v) for r, own, v in rec.odom]
        inputs += [(ready(r), 2, v) for r, _, v in rec.goals]
        odom_receipts = [r for r, _, _ in rec.odom]
        self.delayed_scans = 0
        for receive, own, arrays in rec.scans:
            i = latest_before(odom_receipts, receive)
            odom = (ready(*rec.odom[i][:2]), rec.odom[i][2]) if i >= 0 else None
            # A recorded run holds the cost map its policy got from this scan: the obstacle
            # layer becomes available when that did, with the live pipeline's latency.
            receipt = rec.costmap_receipts.get(round(arrays['stamp'], 6), receive)
            self.delayed_scans += receipt > receive
            inputs.append((ready(max(receipt, receive), own), 1,
                           (ready(receive, own), arrays, odom)))
        inputs.sort(key=lambda e: (e[0], e[1]))
        self.inputs = inputs
        self.answers = sorted((ready(r), p) for r, _, p in rec.sequences)
        # Not a RE-MOVE run (driven by hand, another planner): nobody answered, so every
        # request is taken as answered at once.
        self.answer_at_once = not (rec.states or rec.sequences)
        if goal is not None:
            self.fixed_goal = (float(goal[0]), float(goal[1]))
            self.goal_words = f'({goal[0]:.2f}, {goal[1]:.2f}) from --goal'
        elif rec.goals:
            self.fixed_goal = None
            self.goal_words = f'from {rec.topics["goal"]}'
        else:
            x, y, _ = rec.odom[-1][2]
            self.fixed_goal = (float(x), float(y))
            self.goal_words = (f'({x:.2f}, {y:.2f}), the last odometry pose of the bag (no '
                               f'{rec.topics["goal"]}; set one with --goal X Y)')
        period = 1.0 / settings.loop.control_hz
        first = max(inputs[0][0], next(t for t, kind, _ in inputs if kind == 1))
        last = inputs[-1][0]
        if clock.sim:
            # The policy's timer fires on whole periods of sim time, the first one period
            # after it started.
            first = max(math.ceil(first / period - 1e-6), 1) * period
        self.tick_times = first + period * np.arange(
            max(int(math.floor((last - first) / period + 1e-6)), 0) + 1)
        self.ticks = len(self.tick_times)
        self.log = RunLog(source=rec.source, clock=rec.clock.description, kind='replay',
                          topics=dict(rec.topics), skipped_topics=dict(rec.skipped))

    def run(self, progress):
        loop, monitor = self.loop, self.monitor
        samples, changepoints, modes = [], [], []
        rejected: Dict[str, int] = {}
        holds: Dict[str, int] = {}
        odom = odom_t = obstacle = obstacle_t = None
        goal = self.fixed_goal
        i = j = 0

        def changed(transition):
            modes.append((transition.t, str(transition.mode), transition.reason))

        period = ControlPeriod(loop, monitor, changed)
        if goal is not None:
            period.set_goal(goal, float(self.tick_times[0]))
        for k, tick in enumerate(self.tick_times):
            tick = float(tick)
            while j < len(self.answers) and self.answers[j][0] < tick - 1e-6:
                self._deliver(period, *self.answers[j])
                j += 1
            scan = None
            while i < len(self.inputs) and self.inputs[i][0] <= tick + 1e-6:
                t, kind, value = self.inputs[i]
                i += 1
                if kind == 0:
                    odom_t, odom = t, value
                elif kind == 1:
                    scan = value
                elif self.fixed_goal is None:
                    goal = value
                    period.set_goal(goal, t)
            if scan is not None and goal is not None:
                layer = self._sense(scan, goal, rejected)
                if layer is not None:
                    obstacle, obstacle_t = layer, scan[0]
            progress(k + 1, tick, len(self.log.help_requests))
            ran = period.run(tick, odom, odom_t, obstacle, obstacle_t)
            result = ran.tick
            if result.hold is not None:
                holds[result.hold[0]] = holds.get(result.hold[0], 0) + 1
            if result.decision is not None:
                d = result.decision
                samples.append((tick, d.epistemic, d.aleatoric, d.total))
            if ran.update is not None and not ran.update.result.rejected:
                changepoints.append((tick, ran.update.result.changepoint_probability))
            if ran.request is not None:
                self._record(ran.request, tick, odom, obstacle, goal)
                if self.answer_at_once:
                    period.resume(tick, 'taken as answered at once (no operator in the bag)')
        self._finish(samples, changepoints, modes, rejected, holds, goal)

    @staticmethod
    def _deliver(period, t, payload):
        """Hand a recorded action sequence to the loop, as the policy node takes it."""
        try:
            period.take(payload, t)
        except StepError:
            pass                        # refused live too: nothing changed

    def _sense(self, scan, goal, rejected):
        """Run the cost map builder on one scan -> the obstacle layer the policy receives."""
        settings = self.settings
        scan_t, arrays, scan_odom = scan
        if scan_odom is None or abs(scan_t - scan_odom[0]) > settings.scan_odom_timeout_s:
            why = f'no odometry within {settings.scan_odom_timeout_s:g} s of the scan'
            rejected[why] = rejected.get(why, 0) + 1
            return None
        try:
            grid = self.builder.update(
                arrays['ranges'], arrays['angle_min'], arrays['angle_increment'],
                arrays['range_min'], arrays['range_max'], robot_pose=scan_odom[1], goal=goal,
                laser_pose=settings.laser_pose)
        except ScanError as exc:
            rejected[str(exc)] = rejected.get(str(exc), 0) + 1
            return None
        return obstacle_layer_as_sent(grid, self.costmap)

    def _record(self, request, tick, pose, obstacle, goal):
        # Taken as answered at once, a stop that lasts (the emergency stop with something
        # still in the way) asks again every tick: one entry, with how long it lasted.
        last = self.log.help_requests[-1] if self.log.help_requests else None
        period = 1.0 / self.settings.loop.control_hz
        if last is not None and request.get('origin') == ORIGIN_POLICY and \
                last.payload.get('origin') == ORIGIN_POLICY and \
                last.payload.get('reason') == request.get('reason') and \
                tick - last.end <= 1.5 * period:
            last.until = tick
            return
        cfg = self.costmap
        snapshot = None
        try:
            grid = self.builder.compose(obstacle, pose, goal)
            values = costmap_to_occupancy_values(grid, cfg).reshape(
                cfg.size_cells, cfg.size_cells).astype(np.float32)
            snapshot = CostmapSnapshot(tick, values, cfg.resolution, map_origin(cfg), pose)
        except ScanError:
            pass
        self.log.help_requests.append(HelpRequest(tick, tuple(pose), request, snapshot))

    def _finish(self, samples, changepoints, modes, rejected, holds, goal):
        rec, log = self.rec, self.log
        fill_poses(log, [(r, rec.clock(r), p) for r, _, p in rec.odom])
        if samples:
            log.uncertainty_t, log.epistemic, log.aleatoric, log.total = \
                np.array(samples, dtype=np.float64).T.copy()
        if changepoints:
            log.changepoint_t, log.changepoint_probability = \
                np.array(changepoints, dtype=np.float64).T.copy()
        log.mode_changes = modes
        recorded = rec.to_log()
        log.recorded_help_requests = recorded.help_requests
        log.instructions, log.action_sequences = recorded.instructions, recorded.action_sequences
        log.feedback = recorded.feedback
        log.scenario = recorded.scenario
        log.outcome, log.outcome_detail = recorded.outcome, recorded.outcome_detail
        if goal is not None:
            log.goal = (float(goal[0]), float(goal[1]))
        log.goal_tolerance = self.settings.loop.goal_tolerance
        log.scan_points = recorded.scan_points
        log.end_t = float(self.tick_times[-1])
        finish_path(log)
        log.notes.append(f'clock: {rec.clock.description}; {self.ticks} control ticks at '
                         f'{self.settings.loop.control_hz:g} Hz')
        log.notes.append(f'inputs: scan from {rec.topics["scan"]}, odometry from '
                         f'{rec.topics["odom"]}; goal {self.goal_words}')
        if self.delayed_scans:
            log.notes.append(f"{self.delayed_scans} scan(s) used when the recorded run's "
                             f'cost map of them arrived ({rec.topics["costmap"]}), as live')
        log.notes.append(
            'no operator in the bag (no remove/state, no remove/action_sequence): each request '
            'was taken as answered at once, and the policy drove on' if self.answer_at_once
            else f"the recorded operator's {len(self.answers)} action sequence(s) reached the "
                 'loop when they reached the live policy (remove/action_sequence)')
        stale = sum(holds.values())
        if stale:
            log.notes.append(f'{stale} tick(s) without fresh odometry or cost map (zero '
                             'velocity, as live)')
        for why, count in sorted(rejected.items()):
            log.notes.append(f'{count} scan(s) not used: {why}')
        log.notes += [n for n in recorded.notes if n.startswith('skipped')]
        unread = {t: m for t, m in undecodable_topics(rec.source).items()
                  if t.lstrip('/') not in rec.skipped}
        if unread:
            log.notes.append('not read, their types have no definition in the bag and are not '
                             'standard messages: ' + ', '.join(
                                 f'{t} ({m})' for t, m in sorted(unread.items())))
