"""
The record of a RE-MOVE run: :class:`RunLog`, and reading it from a rosbag2.

:class:`RunLog` holds the time series and events, live or replayed; :func:`read_recording` and
:meth:`RunLog.from_bag` read it from a rosbag2.

Times: a bag's messages are ordered by its receive stamps. A bag with ``/clock`` is told in
sim time (a message's own stamp where it carries one, else the sim time at its receipt);
without ``/clock``, in seconds of receive time since the first message
(:class:`~remove_nav.bags.reading.RunClock`). Needs numpy, never rclpy; the pictures and words
are :mod:`remove_nav.bags.report`'s.
"""

import dataclasses
import math
from typing import Dict, List, Optional, Tuple

import numpy as np

from remove_nav.bags.reading import (BagError, describe_topics, header_seconds, odometry_pose,
                                     read_messages, resolve_topics, run_clock, topic_counts)
from remove_nav.core import protocol
from remove_nav.core.protocol import Mode, Topic

NAVIGATING, WAITING_FOR_HELP = Mode.NAVIGATING, Mode.WAITING_FOR_HELP
EXECUTING_FEEDBACK, GOAL_REACHED, IDLE = Mode.EXECUTING_FEEDBACK, Mode.GOAL_REACHED, Mode.IDLE
UNKNOWN = 'UNKNOWN'

LOG_TOPICS = {
    'scan': Topic.SCAN, 'odom': Topic.ODOM, 'goal': Topic.GOAL, 'costmap': Topic.COSTMAP,
    'uncertainty': Topic.UNCERTAINTY, 'changepoint': Topic.CHANGEPOINT,
    'help_request': Topic.HELP_REQUEST, 'instruction': Topic.INSTRUCTION,
    'action_sequence': Topic.ACTION_SEQUENCE, 'feedback': Topic.FEEDBACK,
    'state': Topic.STATE, 'clock': Topic.CLOCK, 'status': Topic.SIM_STATUS,
}
"""The topic a live run records for each role :meth:`RunLog.from_bag` reads."""

OUTCOMES = ('goal reached', 'collision', 'timeout', 'unknown')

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
    One help request: when, where, and the ``remove/help_request`` payload (why, what it saw).

    :param t: time [s] on the run's clock.
    :param pose: ``(x, y, yaw)`` [m, m, rad] in ``odom``, or None.
    :param costmap: the cost map at that moment, or None when none was recorded.
    :param until: for a stop that lasted (the same request tick after tick), its last tick
        [s]; None for a request of one moment.
    """

    t: float
    pose: Optional[Tuple[float, float, float]]
    payload: dict
    costmap: Optional[CostmapSnapshot] = None
    until: Optional[float] = None

    @property
    def end(self) -> float:
        """Return the request's last tick [s]: ``until``, or ``t`` for one moment."""
        return self.t if self.until is None else self.until

    @property
    def lasted_s(self) -> float:
        """Return how long the request stood [s] (0 for one moment)."""
        return self.end - self.t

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

    @property
    def description(self) -> str:
        """Return what the robot said it saw ('' for a request of schema v1, which said none)."""
        value = self.payload.get('description')
        return value if isinstance(value, str) else ''

    @property
    def view(self) -> Optional[dict]:
        """Return the request's ``view`` object (:mod:`remove_nav.core.view`), or None."""
        value = self.payload.get('view')
        return value if isinstance(value, dict) else None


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
        """Return the cost map at each help request (None where none was recorded)."""
        return [h.costmap for h in self.help_requests]

    def mode_at(self, t: float) -> str:
        """Return the mode at time ``t`` [s] (``UNKNOWN`` before the first recorded one)."""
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
        Return what followed help request ``index`` until the next one.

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

def finite_number(value) -> Optional[float]:
    """Read a JSON value as a finite float, or None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def _pose_of(payload) -> Optional[Tuple[float, float, float]]:
    pose = payload.get('pose') if isinstance(payload, dict) else None
    if not isinstance(pose, dict):
        return None
    x, y, yaw = (finite_number(pose.get(k)) for k in ('x', 'y', 'yaw'))
    if x is None or y is None:
        return None
    return x, y, yaw or 0.0


@dataclasses.dataclass
class Recording:
    """
    The messages of a bag by role, each as ``(receive_ns, t, value)`` in receive order.

    ``t`` is the run's clock: with ``/clock``, the message's own sim-time stamp when it has
    one, else the sim time at its receipt; without, receive time since the first message.
    Scans are dicts of :func:`~remove_nav.bags.reading.scan_arrays` plus their header ``stamp``;
    :attr:`costmap_receipts` maps a cost map's header stamp to its first receipt. Built by
    :func:`read_recording`; :mod:`remove_nav.runners.replay` reuses it.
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
    help: list = dataclasses.field(default_factory=list)  # noqa: A003 - _SINKS names it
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
        """Build the :class:`RunLog` of the recorded run."""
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
        """Return the recorded help requests, each with the cost map and pose of its moment."""
        out = []
        for receive, t, payload in self.help:
            pose = _pose_of(payload) or pose_at(self.odom, receive)
            out.append(HelpRequest(t, pose, payload, self.costmap_at(receive)))
        return out

    def costmap_at(self, receive_ns: int) -> Optional[CostmapSnapshot]:
        """Return the last cost map received at or before ``receive_ns``."""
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
            if log.goal is None and isinstance(goal, dict) and None not in (
                    finite_number(goal.get('x')), finite_number(goal.get('y'))):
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
    from remove_nav.bags.reading import scan_arrays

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
    payload = protocol.decode_or_none(msg.data)
    if payload is None:
        return None
    if role == 'help_request' and payload.get('republished'):
        return _IGNORED
    if role == 'state':
        if not isinstance(payload.get('mode'), str):
            return None
        return finite_number(payload.get('since')), (payload['mode'],
                                                     str(payload.get('reason', '')))
    own = finite_number(payload.get('time' if role == 'status' else 'stamp'))
    return own, payload


def pose_at(odom, receive_ns) -> Optional[Tuple[float, float, float]]:
    """Return the last odometry pose received at or before ``receive_ns`` (else the first one)."""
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
