"""
The run report: what a RE-MOVE run (live, or replayed from a bag) did, in words and pictures.

:class:`RunLog` gathers the time series and events of a run from a rosbag2 of its topics
(:meth:`RunLog.from_bag`; :mod:`remove_nav.replay` builds one by running the stack offline);
:func:`write_report` turns it into ``report.md`` with plots:

- ``map.png``: the path coloured by who was driving (the policy, nobody while waiting for
  help, the operator's steps), the obstacles (solid grey, pliable orange and hatched), start,
  goal and every help request as a numbered star;
- ``uncertainty.png``: epistemic uncertainty over time (log scale) with the changepoint
  probability, the help requests and the waiting / executing spans;
- ``costmap_<n>.png``: the robot-centric cost map the policy saw when it asked for help.

Times: a bag's messages are ordered by its receive stamps. A bag with ``/clock`` is told in
sim time (a message's own stamp where it carries one, else the sim time at its receipt);
without ``/clock``, in seconds of receive time since the first message
(:class:`~remove_nav.core.bags.RunClock`). Needs numpy and matplotlib, never rclpy.
"""

import dataclasses
import json
import math
import pathlib
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from remove_nav.core.bags import (BagError, describe_topics, header_seconds, odometry_pose,
                                  read_messages, resolve_topics, run_clock, topic_counts)

NAVIGATING = 'NAVIGATING'
WAITING_FOR_HELP = 'WAITING_FOR_HELP'
EXECUTING_FEEDBACK = 'EXECUTING_FEEDBACK'
GOAL_REACHED = 'GOAL_REACHED'
IDLE = 'IDLE'
UNKNOWN = 'UNKNOWN'

LOG_TOPICS = {
    'scan': 'scan', 'odom': 'odom', 'goal': 'goal_pose', 'costmap': 'remove/costmap',
    'uncertainty': 'remove/uncertainty', 'changepoint': 'remove/changepoint',
    'help_request': 'remove/help_request', 'instruction': 'remove/instruction',
    'action_sequence': 'remove/action_sequence', 'feedback': 'remove/feedback',
    'state': 'remove/state', 'clock': '/clock', 'status': 'remove/sim/status',
}
"""The topic a live run records for each role :meth:`RunLog.from_bag` reads."""

OUTCOMES = ('goal reached', 'collision', 'timeout', 'unknown')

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
# Husky A200 chassis from base_link [m]: the policy node's body_half_length / body_half_width.
ROBOT_HALF_LENGTH = 0.5
ROBOT_HALF_WIDTH = 0.34
_EPISTEMIC_FLOOR = 1e-4
_MAX_MAP_SCANS = 150
_MAX_BEAMS_PER_SCAN = 180


@dataclasses.dataclass
class CostmapSnapshot:
    """
    The cost map at one moment, as published on ``remove/costmap``.

    :param t: time [s] on the run's clock.
    :param values: ``(H, W)`` float32 costs 0..100 (NaN: unknown), ``[row, col]`` = ``[+y,
        +x]`` in ``base_link`` (robot-centric, heading-aligned).
    :param resolution: cell side [m].
    :param origin: ``(x, y)`` [m] of the corner of cell ``(0, 0)`` in ``base_link``.
    :param pose: ``(x, y, yaw)`` of the robot in ``odom`` then, if known.
    """

    t: float
    values: np.ndarray
    resolution: float
    origin: Tuple[float, float]
    pose: Optional[Tuple[float, float, float]] = None


@dataclasses.dataclass
class HelpRequest:
    """
    One help request: when, where, and the ``remove/help_request/v1`` payload (why).

    :param t: time [s] on the run's clock.
    :param pose: ``(x, y, yaw)`` [m, m, rad] in ``odom``, or None.
    :param costmap: the cost map at that moment, or None when none was recorded.
    """

    t: float
    pose: Optional[Tuple[float, float, float]]
    payload: dict
    costmap: Optional[CostmapSnapshot] = None

    def _number(self, key):
        value = self.payload.get(key)
        return float(value) if isinstance(value, (int, float)) and math.isfinite(value) \
            else None

    @property
    def epistemic(self) -> Optional[float]:
        return self._number('epistemic')

    @property
    def changepoint_probability(self) -> Optional[float]:
        return self._number('changepoint_probability')

    @property
    def mean_before(self) -> Optional[float]:
        return self._number('mean_before')

    @property
    def mean_after(self) -> Optional[float]:
        return self._number('mean_after')

    @property
    def reason(self) -> str:
        return str(self.payload.get('reason') or 'uncertainty rose')

    @property
    def message(self) -> str:
        return str(self.payload.get('message') or '')


@dataclasses.dataclass
class Instruction:
    """What the operator typed on ``remove/instruction``, at ``t`` [s]."""

    t: float
    text: str


@dataclasses.dataclass
class ActionSequence:
    """A ``remove/action_sequence/v1`` message: the steps an instruction became."""

    t: float
    command: str
    steps: List[dict]
    source: str = ''
    instruction: str = ''


@dataclasses.dataclass
class Feedback:
    """A ``remove/feedback/v1`` message from the language node to the operator."""

    t: float
    status: str
    message: str = ''
    instruction: str = ''
    steps: List[dict] = dataclasses.field(default_factory=list)


def _empty(shape=(0,)):
    return np.zeros(shape, dtype=np.float64)


@dataclasses.dataclass
class RunLog:
    """
    Everything a report shows about one run. Times [s] are on :attr:`clock`.

    :param pose_t: ``(N,)`` odometry times; :param poses: ``(N, 3)`` ``(x, y, yaw)`` in
        ``odom`` [m, m, rad]; :param modes: ``(N,)`` the state-machine mode at each pose
        (``UNKNOWN`` without ``remove/state``).
    :param mode_changes: ``(t, mode, reason)`` of every change, in order.
    :param uncertainty_t: ``(M,)``; :param epistemic, aleatoric, total: ``(M,)`` [nats].
    :param changepoint_t: ``(K,)``; :param changepoint_probability: ``(K,)`` in [0, 1].
    :param outcome: one of :data:`OUTCOMES`; :param outcome_detail: e.g. what was hit.
    :param start_t, end_t: the run's first pose and its end (the outcome, else the last pose).
    :param path_length: metres driven by odometry until ``end_t``; :param straight_line:
        start to goal (to the last pose when there is no goal) [m].
    :param scan_points: ``(P, 2)`` LiDAR returns in ``odom`` along the way (a rough map).
    :param kind: ``'run'`` for a recorded run, ``'replay'`` when the stack was re-run offline.
    :param recorded_help_requests: for a replay, the requests the recorded run made.
    """

    source: str = ''
    clock: str = ''
    pose_t: np.ndarray = dataclasses.field(default_factory=_empty)
    poses: np.ndarray = dataclasses.field(default_factory=lambda: _empty((0, 3)))
    modes: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=object))
    mode_changes: List[Tuple[float, str, str]] = dataclasses.field(default_factory=list)
    uncertainty_t: np.ndarray = dataclasses.field(default_factory=_empty)
    epistemic: np.ndarray = dataclasses.field(default_factory=_empty)
    aleatoric: np.ndarray = dataclasses.field(default_factory=_empty)
    total: np.ndarray = dataclasses.field(default_factory=_empty)
    changepoint_t: np.ndarray = dataclasses.field(default_factory=_empty)
    changepoint_probability: np.ndarray = dataclasses.field(default_factory=_empty)
    help_requests: List[HelpRequest] = dataclasses.field(default_factory=list)
    instructions: List[Instruction] = dataclasses.field(default_factory=list)
    action_sequences: List[ActionSequence] = dataclasses.field(default_factory=list)
    feedback: List[Feedback] = dataclasses.field(default_factory=list)
    outcome: str = 'unknown'
    outcome_detail: str = ''
    start_t: float = 0.0
    end_t: float = 0.0
    path_length: float = 0.0
    straight_line: float = 0.0
    start: Optional[Tuple[float, float, float]] = None
    goal: Optional[Tuple[float, float]] = None
    goal_tolerance: Optional[float] = None
    scenario: Optional[str] = None
    scan_points: np.ndarray = dataclasses.field(default_factory=lambda: _empty((0, 2)))
    topics: Dict[str, str] = dataclasses.field(default_factory=dict)
    skipped_topics: Dict[str, str] = dataclasses.field(default_factory=dict)
    notes: List[str] = dataclasses.field(default_factory=list)
    kind: str = 'run'
    recorded_help_requests: List[HelpRequest] = dataclasses.field(default_factory=list)

    @property
    def duration(self) -> float:
        """Time from the first pose to the end of the run [s]."""
        return max(self.end_t - self.start_t, 0.0)

    @property
    def costmaps(self) -> List[Optional[CostmapSnapshot]]:
        """The cost map at each help request (None where none was recorded)."""
        return [h.costmap for h in self.help_requests]

    def mode_at(self, t: float) -> str:
        """The mode at time ``t`` [s] (``UNKNOWN`` before the first recorded one)."""
        mode = UNKNOWN
        for when, name, _ in self.mode_changes:
            if when > t:
                break
            mode = name
        return mode

    def mode_spans(self) -> List[Tuple[float, float, str]]:
        """``(t0, t1, mode)`` for every stretch of one mode, up to the end of the log."""
        ends = [float(a[-1]) for a in (self.pose_t, self.uncertainty_t) if len(a)]
        end = max([self.end_t] + ends)
        spans = []
        for i, (t0, mode, _) in enumerate(self.mode_changes):
            t1 = self.mode_changes[i + 1][0] if i + 1 < len(self.mode_changes) else end
            if t1 > t0:
                spans.append((t0, t1, mode))
        return spans

    def responses(self, index: int):
        """
        What followed help request ``index`` until the next one.

        :return: ``(instructions, action_sequences, feedback)`` lists.
        """
        t0 = self.help_requests[index].t
        t1 = self.help_requests[index + 1].t if index + 1 < len(self.help_requests) \
            else math.inf

        def between(items):
            return [x for x in items if t0 - 1e-6 <= x.t < t1]
        return (between(self.instructions), between(self.action_sequences),
                between(self.feedback))

    @classmethod
    def from_bag(cls, path, topics: Optional[Dict[str, str]] = None) -> 'RunLog':
        """
        Read the run recorded in a rosbag2 (``.db3`` or ``.mcap``, folder or file).

        Missing topics leave their part of the log empty (and say so in :attr:`notes`);
        republished help requests (``"republished": true``) are ignored, as are JSON
        messages that do not parse (counted in :attr:`notes`).

        :param topics: ``{role: topic}`` overriding :data:`LOG_TOPICS`; a namespaced bag
            (``/robot/scan``) is matched without it.
        :raises BagError: when the bag cannot be read or holds none of the run's topics.
        """
        recorded = read_recording(path, topics)
        log = recorded.to_log()
        wanted = [r for r in LOG_TOPICS if r not in ('clock', 'scan')]
        if not any(recorded.has(role) for role in wanted):
            raise BagError(f'bag {path} holds none of the topics of a RE-MOVE run ('
                           + ', '.join(recorded.topics[r] for r in wanted)
                           + f'); topics in the bag: {describe_topics(recorded.counts)}')
        return log


# --- reading a bag ------------------------------------------------------------------------

def _json_payload(msg) -> Optional[dict]:
    try:
        payload = json.loads(msg.data)
    except (TypeError, ValueError):
        return None
    return payload if isinstance(payload, dict) else None


def _finite(value) -> Optional[float]:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def _pose_of(payload) -> Optional[Tuple[float, float, float]]:
    pose = payload.get('pose') if isinstance(payload, dict) else None
    if not isinstance(pose, dict):
        return None
    x, y, yaw = (_finite(pose.get(k)) for k in ('x', 'y', 'yaw'))
    if x is None or y is None:
        return None
    return x, y, yaw or 0.0


@dataclasses.dataclass
class Recording:
    """
    The messages of a bag by role, each as ``(receive_ns, t, value)`` in receive order.

    ``t`` is the run's clock: with ``/clock``, the message's own sim-time stamp when it has
    one, else the sim time at its receipt; without, receive time since the first message.
    Scans are dicts of :func:`~remove_nav.core.bags.scan_arrays` plus their header ``stamp``;
    :attr:`costmap_receipts` maps a cost map's header stamp to its first receipt. Built by
    :func:`read_recording`; :mod:`remove_nav.replay` reuses it.
    """

    source: str
    clock: object
    topics: Dict[str, str]
    counts: Dict[str, Tuple[str, int]]
    skipped: Dict[str, str] = dataclasses.field(default_factory=dict)
    odom: list = dataclasses.field(default_factory=list)
    scans: list = dataclasses.field(default_factory=list)
    goals: list = dataclasses.field(default_factory=list)
    states: list = dataclasses.field(default_factory=list)
    uncertainty: list = dataclasses.field(default_factory=list)
    changepoint: list = dataclasses.field(default_factory=list)
    help: list = dataclasses.field(default_factory=list)
    instructions: list = dataclasses.field(default_factory=list)
    sequences: list = dataclasses.field(default_factory=list)
    feedback: list = dataclasses.field(default_factory=list)
    costmaps: list = dataclasses.field(default_factory=list)
    status: list = dataclasses.field(default_factory=list)
    malformed: Dict[str, int] = dataclasses.field(default_factory=dict)
    costmap_receipts: Dict[float, int] = dataclasses.field(default_factory=dict)

    def has(self, role: str) -> bool:
        return self.counts.get(self.topics.get(role, ''), ('', 0))[1] > 0 or \
            self.counts.get('/' + self.topics.get(role, ''), ('', 0))[1] > 0

    def when(self, receive_ns: int, own: Optional[float] = None) -> float:
        if own is not None and self.clock.sim and math.isfinite(own):
            return float(own)
        return self.clock(receive_ns)

    def to_log(self) -> RunLog:
        """The :class:`RunLog` of the recorded run."""
        log = RunLog(source=self.source, clock=self.clock.description,
                     topics=dict(self.topics), skipped_topics=dict(self.skipped))
        fill_poses(log, self.odom)
        log.mode_changes = mode_changes([(t, mode, reason) for _, t, (mode, reason)
                                         in self.states])
        if self.uncertainty:
            arr = np.array([(t,) + v for _, t, v in self.uncertainty], dtype=np.float64)
            arr = arr[np.argsort(arr[:, 0], kind='stable')]
            log.uncertainty_t, log.epistemic, log.aleatoric, log.total = arr.T.copy()
        if self.changepoint:
            arr = np.array([(t, v[0]) for _, t, v in self.changepoint], dtype=np.float64)
            arr = arr[np.argsort(arr[:, 0], kind='stable')]
            log.changepoint_t, log.changepoint_probability = arr.T.copy()
        log.help_requests = self.help_requests()
        log.instructions = [Instruction(t, text) for _, t, text in self.instructions]
        log.action_sequences = [
            ActionSequence(t, str(p.get('command', 'execute')), _steps(p.get('steps')),
                           str(p.get('source', '')), str(p.get('instruction', '')))
            for _, t, p in self.sequences]
        log.feedback = [Feedback(t, str(p.get('status', '')), str(p.get('message', '')),
                                 str(p.get('instruction', '')), _steps(p.get('steps')))
                        for _, t, p in self.feedback]
        self.fill_outcome(log)
        log.scan_points = scan_points(self.scans, self.odom)
        self.fill_notes(log)
        return log

    def help_requests(self) -> List[HelpRequest]:
        """The recorded help requests, each with the cost map and pose of its moment."""
        out = []
        for receive, t, payload in self.help:
            pose = _pose_of(payload) or pose_at(self.odom, receive)
            out.append(HelpRequest(t, pose, payload, self.costmap_at(receive)))
        return out

    def costmap_at(self, receive_ns: int) -> Optional[CostmapSnapshot]:
        """The last cost map received at or before ``receive_ns``."""
        chosen = None
        for receive, t, value in self.costmaps:
            if receive > receive_ns:
                break
            chosen = (t, value)
        if chosen is None:
            return None
        t, (values, resolution, origin) = chosen
        grid = values.astype(np.float32)
        grid[values < 0] = np.nan
        return CostmapSnapshot(t, grid, resolution, origin, pose_at(self.odom, receive_ns))

    def fill_outcome(self, log: RunLog):
        """Goal, scenario, outcome, end time, path length and straight line of the run."""
        if self.goals:
            log.goal = self.goals[-1][2]
        for _, _, payload in self.status:
            goal = payload.get('goal')
            if log.goal is None and isinstance(goal, dict) and \
                    _finite(goal.get('x')) is not None and _finite(goal.get('y')) is not None:
                log.goal = (float(goal['x']), float(goal['y']))
            if isinstance(payload.get('scenario'), str) and payload['scenario']:
                log.scenario = payload['scenario']
        end = None
        for _, t, payload in self.status:
            if payload.get('collided'):
                what = payload.get('collided_with')
                end = (t, 'collision', f'hit {what}' if what else '')
            elif payload.get('goal_reached'):
                end = (t, 'goal reached', '')
            elif payload.get('timed_out'):
                end = (t, 'timeout', 'the scenario time limit passed')
            if end:
                break
        if end is None:
            reached = [t for t, mode, _ in log.mode_changes if mode == GOAL_REACHED]
            if reached:
                end = (reached[0], 'goal reached', '')
        if end is None:
            log.outcome, log.outcome_detail = 'unknown', (
                'the recording ended without a goal reached, a collision or a time limit')
            log.end_t = float(log.pose_t[-1]) if len(log.pose_t) else 0.0
        else:
            log.end_t, log.outcome, log.outcome_detail = end
        finish_path(log)

    def fill_notes(self, log: RunLog):
        for role in ('odom', 'state', 'uncertainty', 'help_request'):
            if not self.has(role):
                log.notes.append(f'no messages on {self.topics[role]}: '
                                 + {'odom': 'no path', 'state': 'modes unknown',
                                    'uncertainty': 'no uncertainty recorded',
                                    'help_request': 'no help requests recorded'}[role])
        for topic, count in sorted(self.malformed.items()):
            log.notes.append(f'{count} message(s) on {topic} were not the expected JSON and '
                             'were ignored')
        for topic, why in sorted(self.skipped.items()):
            log.notes.append(f'skipped {topic}: {why}')


def mode_changes(states) -> List[Tuple[float, str, str]]:
    """``(t, mode, reason)`` states without the repeats (the state is re-published)."""
    out = []
    for state in states:
        if not out or out[-1][1:] != state[1:]:
            out.append(state)
    return out


def _steps(steps) -> List[dict]:
    if not isinstance(steps, list):
        return []
    return [s for s in steps if isinstance(s, dict)]


def read_recording(path, topics: Optional[Dict[str, str]] = None,
                   keep_scans: bool = False) -> Recording:
    """
    Read a bag into a :class:`Recording`.

    :param topics: ``{role: topic}`` overriding :data:`LOG_TOPICS`.
    :param keep_scans: keep every scan (as arrays); otherwise at most a few hundred, for the
        map's LiDAR returns.
    :raises BagError: when the bag cannot be read.
    """
    from remove_nav.core.bags import scan_arrays

    counts = topic_counts(path)
    wanted = {**LOG_TOPICS, **(topics or {})}
    resolved = resolve_topics(list(counts), wanted)
    clock = run_clock(path, resolved.get('clock', 'clock'))
    rec = Recording(str(path), clock, resolved, counts)
    by_topic = {}
    for role, topic in resolved.items():
        if role != 'clock':
            by_topic.setdefault(topic, []).append(role)
    n_scans = next((c for name, (_, c) in counts.items()
                    if name.lstrip('/') == resolved.get('scan')), 0)
    scan_every = 1 if keep_scans else max(1, n_scans // _MAX_MAP_SCANS)
    seen_scans = 0
    for topic, receive, msg in read_messages(path, list(by_topic), rec.skipped):
        for role in by_topic[topic]:
            try:
                item = _parse(role, msg)
            except (AttributeError, TypeError, ValueError):
                item = None
            if item is None:
                rec.malformed[topic] = rec.malformed.get(topic, 0) + 1
                continue
            if item is _IGNORED:
                continue
            own, value = item
            if role == 'scan':
                seen_scans += 1
                if (seen_scans - 1) % scan_every:
                    continue
                value = dict(scan_arrays(msg), stamp=own)
            elif role == 'costmap':
                rec.costmap_receipts.setdefault(round(own, 6), receive)
            getattr(rec, _SINKS[role]).append((receive, rec.when(receive, own), value))
    return rec


_IGNORED = object()
_SINKS = {'scan': 'scans', 'odom': 'odom', 'goal': 'goals', 'costmap': 'costmaps',
          'uncertainty': 'uncertainty', 'changepoint': 'changepoint', 'help_request': 'help',
          'instruction': 'instructions', 'action_sequence': 'sequences',
          'feedback': 'feedback', 'state': 'states', 'status': 'status'}


def _parse(role, msg):
    """``(own stamp or None, value)`` of one message for its role; None when malformed."""
    if role == 'scan':
        return header_seconds(msg), None
    if role == 'odom':
        pose = odometry_pose(msg)
        return (header_seconds(msg), pose) if all(math.isfinite(v) for v in pose) else None
    if role == 'goal':
        xy = (float(msg.pose.position.x), float(msg.pose.position.y))
        return (header_seconds(msg), xy) if all(math.isfinite(v) for v in xy) else None
    if role in ('uncertainty', 'changepoint'):
        v = msg.vector
        return header_seconds(msg), (float(v.x), float(v.y), float(v.z))
    if role == 'costmap':
        info = msg.info
        values = np.asarray(msg.data, dtype=np.int8).reshape(int(info.height), int(info.width))
        origin = (float(info.origin.position.x), float(info.origin.position.y))
        return header_seconds(msg), (values, float(info.resolution), origin)
    if role == 'instruction':
        return None, str(msg.data)
    payload = _json_payload(msg)
    if payload is None:
        return None
    if role == 'help_request' and payload.get('republished'):
        return _IGNORED
    if role == 'state':
        if not isinstance(payload.get('mode'), str):
            return None
        return _finite(payload.get('since')), (payload['mode'], str(payload.get('reason', '')))
    own = _finite(payload.get('time' if role == 'status' else 'stamp'))
    return own, payload


def pose_at(odom, receive_ns) -> Optional[Tuple[float, float, float]]:
    """The last odometry pose received at or before ``receive_ns`` (the first one before)."""
    if not odom:
        return None
    chosen = odom[0][2]
    for receive, _, pose in odom:
        if receive > receive_ns:
            break
        chosen = pose
    return tuple(float(v) for v in chosen)


def fill_poses(log: RunLog, odom):
    """Set the log's poses, per-pose modes and start from ``(receive, t, pose)`` records."""
    if odom:
        log.pose_t = np.array([t for _, t, _ in odom], dtype=np.float64)
        log.poses = np.array([p for _, _, p in odom], dtype=np.float64).reshape(-1, 3)
        order = np.argsort(log.pose_t, kind='stable')
        log.pose_t, log.poses = log.pose_t[order], log.poses[order]
        log.start = tuple(float(v) for v in log.poses[0])
        log.start_t = float(log.pose_t[0])


def finish_path(log: RunLog):
    """Per-pose modes, path length until the end, and the straight-line distance."""
    # Poses before the first recorded mode take it: the state is latched and describes the
    # start, it is only received a little after the first odometry.
    first = log.mode_changes[0][1] if log.mode_changes else UNKNOWN
    log.modes = np.array([log.mode_at(t) for t in log.pose_t], dtype=object)
    log.modes[log.modes == UNKNOWN] = first
    if not len(log.poses):
        return
    until = log.pose_t <= log.end_t + 1e-9
    xy = log.poses[until, :2] if until.any() else log.poses[:1, :2]
    log.path_length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    target = log.goal if log.goal is not None else tuple(xy[-1])
    log.straight_line = float(math.hypot(target[0] - log.poses[0, 0],
                                         target[1] - log.poses[0, 1]))


def scan_points(scans, odom, max_points: int = 40_000) -> np.ndarray:
    """``(P, 2)`` LiDAR returns of some of ``scans`` in ``odom``, placed by the pose then."""
    if not scans or not odom:
        return _empty((0, 2))
    every = max(1, len(scans) // _MAX_MAP_SCANS)
    chunks = []
    for receive, _, scan in scans[::every]:
        x, y, yaw = pose_at(odom, receive)
        ranges = np.asarray(scan['ranges'], dtype=np.float64)
        step = max(1, len(ranges) // _MAX_BEAMS_PER_SCAN)
        index = np.arange(0, len(ranges), step)
        r = ranges[index]
        ok = np.isfinite(r) & (r >= scan['range_min']) & (r <= min(scan['range_max'], 12.0))
        angle = yaw + scan['angle_min'] + index[ok] * scan['angle_increment']
        chunks.append(np.stack([x + r[ok] * np.cos(angle), y + r[ok] * np.sin(angle)], 1))
    points = np.concatenate(chunks) if chunks else _empty((0, 2))
    if len(points) > max_points:
        points = points[np.linspace(0, len(points) - 1, max_points).astype(int)]
    return points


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
        amount = _finite(step.get('amount'))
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

def _figure(width, height):
    from matplotlib.figure import Figure
    return Figure(figsize=(width, height), dpi=110, layout='constrained')


def _resolve_scenario(scenario, log: RunLog, notes: List[str]):
    """A Scenario from an object, a name or path, or the log's scenario name; None if none."""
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
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, Polygon

    xs, ys = list(log.poses[:, 0]), list(log.poses[:, 1])
    if log.goal is not None:
        xs.append(log.goal[0])
        ys.append(log.goal[1])
    obstacles = list(scenario.obstacles) if scenario is not None else []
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
    width = 10.0
    height = float(np.clip(width * (y1 - y0) / (x1 - x0) + 1.2, 3.8, 9.0))
    fig = _figure(width, height)
    ax = fig.add_subplot()
    handles = []
    if len(log.scan_points):
        ax.scatter(log.scan_points[:, 0], log.scan_points[:, 1], s=1.5, c='#a0a0a0',
                   linewidths=0, zorder=2.5, rasterized=True)
        handles.append(Line2D([], [], ls='', marker='.', color='#b0b0b0',
                              label='LiDAR returns'))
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
                        zorder=6, bbox=dict(boxstyle='round,pad=0.15', fc='white', ec='none',
                                            alpha=0.8))
    if 'solid' in kinds:
        handles.append(Patch(facecolor=SOLID_COLOUR, edgecolor='#333333',
                             label='solid obstacle'))
    if 'pliable' in kinds:
        handles.append(Patch(facecolor=PLIABLE_COLOUR, alpha=0.35, edgecolor=PLIABLE_COLOUR,
                             hatch='///', label='pliable (seen by the LiDAR, passable)'))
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
    if log.start is not None:
        sx, sy, syaw = log.start
        ax.plot(sx, sy, 'o', ms=10, mfc='white', mec='black', mew=2, zorder=5)
        ax.annotate('', (sx + 0.7 * math.cos(syaw), sy + 0.7 * math.sin(syaw)), (sx, sy),
                    arrowprops=dict(arrowstyle='->', lw=1.5, color='black'), zorder=5)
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
                    bbox=dict(boxstyle='circle,pad=0.2', fc='white', ec='black', lw=0.8))
    if log.help_requests:
        handles.append(Line2D([], [], ls='', marker='*', ms=16, color='#ffd21f', mec='black',
                              label='help request (numbered)'))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect('equal', adjustable='box')
    ax.grid(True, alpha=0.3)
    ax.set_xlabel('x [m] (odom frame)')
    ax.set_ylabel('y [m] (odom frame)')
    ax.set_title(_title(log))
    if handles:
        fig.legend(handles=handles, loc='outside lower center', ncol=min(4, len(handles)),
                   fontsize=9, frameon=False)
    fig.savefig(path)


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
    if handles:
        fig.legend(handles=handles, loc='outside lower center', ncol=min(4, len(handles)),
                   fontsize=9, frameon=False)
    fig.savefig(path)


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
    ax.add_patch(Rectangle((-ROBOT_HALF_LENGTH, -ROBOT_HALF_WIDTH), 2 * ROBOT_HALF_LENGTH,
                           2 * ROBOT_HALF_WIDTH, fill=False, ec='#00a2ff', lw=2, zorder=4))
    ax.annotate('', (0.9, 0.0), (0.0, 0.0), zorder=5,
                arrowprops=dict(arrowstyle='-|>', lw=2, color='#00a2ff', mutation_scale=18))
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
                        zorder=5, arrowprops=dict(arrowstyle='-|>', lw=2, color='#2ca02c',
                                                  ls='--', mutation_scale=16))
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

def _detector_settings():
    """The calibrated monitor settings of the package's parameter file, or None."""
    from remove_nav.core.settings import ConfigError
    from remove_nav.replay import ReplaySettings
    try:
        return ReplaySettings.from_params().changepoint
    except (ConfigError, OSError):
        return None


def write_report(log: RunLog, out_dir, scenario=None, threshold: Optional[float] = None,
                 baseline: Optional[float] = None) -> Dict[str, pathlib.Path]:
    """
    Write ``report.md``, ``report.json`` (the same in plain values) and the plots into
    ``out_dir``.

    :param scenario: a :class:`~remove_sim.scenario.Scenario` (the sampled one of the run,
        for exact obstacles), a scenario name or YAML path, or None to use the scenario the
        log names (as written, before randomisation), if any.
    :param threshold: the detector's request threshold, drawn on the probability axis;
        :param baseline: its obstacle-free level [nats]; both default to the calibrated
        monitor of ``config/remove_nav.yaml``.
    :return: ``{'report', 'summary', 'map', 'uncertainty', 'costmap_1', ...: path}``.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    notes = list(log.notes)
    scene = _resolve_scenario(scenario, log, notes)
    paths = {'map': out / 'map.png', 'uncertainty': out / 'uncertainty.png'}
    plot_map(log, paths['map'], scene)
    if threshold is None or baseline is None:
        detector = _detector_settings()
        if detector is not None:
            threshold = detector.threshold if threshold is None else threshold
            baseline = detector.baseline if baseline is None else baseline
    plot_uncertainty(log, paths['uncertainty'], threshold, baseline)
    for n, request in enumerate(log.help_requests, 1):
        if request.costmap is not None:
            paths[f'costmap_{n}'] = out / f'costmap_{n}.png'
            plot_costmap(request.costmap, paths[f'costmap_{n}'], n, log.goal, scene, request.t)
    paths['summary'] = out / 'report.json'
    paths['summary'].write_text(json.dumps(summary(log), indent=2) + '\n')
    paths['report'] = out / 'report.md'
    paths['report'].write_text(_markdown(log, paths, notes))
    return paths


def summary(log: RunLog) -> dict:
    """The run in plain values (what ``report.json`` holds)."""
    requests = []
    for i, request in enumerate(log.help_requests):
        instructions, sequences, _ = log.responses(i)
        executed = [s for s in sequences if s.command == 'execute']
        requests.append({
            't': request.t, 'pose': None if request.pose is None else list(request.pose),
            'reason': request.reason, 'epistemic': request.epistemic,
            'changepoint_probability': request.changepoint_probability,
            'mean_before': request.mean_before, 'mean_after': request.mean_after,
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
        lines += [f'### {i + 1}. At {_seconds(request.t)}, {_pose_words(request.pose)}', '']
        lines.append(f'- **Why:** {_rise_words(request)}.')
        if request.message:
            lines.append(f'- **The robot said:** "{request.message}"')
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
