"""
Reading rosbag2 files (sqlite3 ``.db3`` and ``.mcap``) without ROS, through ``rosbags``.

Bags from other robots are the normal case: topics under other names, beam counts that vary
from message to message, header stamps in sim time while the bag's own receive stamps are
wall-clock, topics of custom types whose definitions the bag does not store. Messages are
ordered and associated by the bag's receive time, the one clock every message shares; topics
that cannot be decoded are skipped and reported once.
"""

import bisect
import contextlib
import math
import pathlib
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from remove_nav.core.actions import ActionSet
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig, ScanError
from remove_nav.core.demonstrations import Demonstrations, snap_to_action
from remove_nav.core.protocol import Topic
from remove_nav.core.transport import quaternion_to_yaw


class BagError(ValueError):
    """A bag that cannot be used, naming the file and what is missing or broken."""


REPLAY_TOPICS = {'scan': 'scan', 'odom': 'odom', 'goal': 'goal_pose', 'state': 'remove/state',
                 'clock': '/clock'}
"""The input topics of a replay or a playback by role; both take overrides."""

# The topics of a live RE-MOVE run (DESIGN.md section 3), as relative names, with their types.
REMOVE_TOPICS = {
    Topic.SCAN: 'sensor_msgs/msg/LaserScan',
    Topic.ODOM: 'nav_msgs/msg/Odometry',
    Topic.GOAL: 'geometry_msgs/msg/PoseStamped',
    Topic.COSTMAP: 'nav_msgs/msg/OccupancyGrid',
    Topic.UNCERTAINTY: 'geometry_msgs/msg/Vector3Stamped',
    Topic.CHANGEPOINT: 'geometry_msgs/msg/Vector3Stamped',
    Topic.HELP_REQUEST: 'std_msgs/msg/String',
    Topic.INSTRUCTION: 'std_msgs/msg/String',
    Topic.ACTION_SEQUENCE: 'std_msgs/msg/String',
    Topic.FEEDBACK: 'std_msgs/msg/String',
    Topic.STATE: 'std_msgs/msg/String',
    Topic.CMD_VEL: 'geometry_msgs/msg/TwistStamped',
    Topic.CLOCK: 'rosgraph_msgs/msg/Clock',
    Topic.SIM_STATUS: 'std_msgs/msg/String',
}

_STORAGE_SUFFIXES = ('.db3', '.mcap')
_DEFINITION_COLUMNS = ('topic_type', 'encoding', 'encoded_message_definition',
                       'type_description_hash')


def _bag_paths(path) -> List[pathlib.Path]:
    path = pathlib.Path(path)
    if not path.exists():
        raise BagError(f'no bag at {path}')
    # A bag is a folder with metadata.yaml; a lone .db3/.mcap file is read through its folder
    # when the metadata sits beside it.
    if path.is_file() and (path.parent / 'metadata.yaml').is_file():
        return [path.parent]
    if path.is_dir() and not (path / 'metadata.yaml').is_file():
        # A recording that was killed never wrote metadata.yaml; its storage files still read.
        files = sorted(p for p in path.iterdir() if p.suffix in _STORAGE_SUFFIXES)
        if not files:
            raise BagError(f'{path} is not a rosbag2: it has neither metadata.yaml nor a '
                           f'.db3 or .mcap file')
        return files
    return [path]


@contextlib.contextmanager
def _tolerate_missing_definitions():
    """
    Let rosbags read sqlite3 bags that store an empty definition for some types.

    rosbag2 (Jazzy) writes a ``message_definitions`` row with an empty encoding for a type it
    has no definition of; rosbags 0.11 fails to open such a bag (KeyError on the encoding).
    Hiding those rows leaves the type without a definition, so its topic is skipped like any
    undecodable one.
    """
    import apsw

    opened = []

    def drop_empty_definitions(cursor, row):
        if len(row) == 4 and row[1] not in ('ros2msg', 'ros2idl') and tuple(
                d[0] for d in cursor.description) == _DEFINITION_COLUMNS:
            return None
        return row

    def hook(connection):
        connection.row_trace = drop_empty_definitions
        opened.append(connection)

    apsw.connection_hooks.append(hook)
    try:
        yield
    finally:
        apsw.connection_hooks.remove(hook)
        for connection in opened:
            connection.row_trace = None


def _open_failure(bag, exc) -> BagError:
    text = str(exc) or type(exc).__name__
    if 'magic' in text.lower() or 'malformed' in text.lower() or 'truncat' in text.lower():
        hint = ('the file is truncated or corrupt (was the recording killed?); '
                '"ros2 bag reindex" can rebuild the index of a bag cut short')
    else:
        hint = 'truncated, corrupt or not a rosbag2?'
    return BagError(f'cannot open bag {bag}: {text} ({hint})')


@contextlib.contextmanager
def open_bag(path):
    """
    Open a ``rosbags.highlevel.AnyReader`` over a rosbag2 folder or file.

    Types the bag stores no definition for are taken from the ROS 2 Jazzy standard messages
    when they are among them (older bags store none); others cannot be decoded.

    :raises BagError: when the bag is missing, truncated or corrupt.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    paths = _bag_paths(path)
    default = get_typestore(Stores.ROS2_JAZZY)
    reader = AnyReader(paths, default_typestore=default)
    try:
        try:
            reader.open()
        except KeyError:
            reader = AnyReader(paths, default_typestore=default)
            with _tolerate_missing_definitions():
                reader.open()
    except Exception as exc:  # noqa: B902 rosbags raises many types for broken files
        raise _open_failure(paths[0] if len(paths) == 1 else pathlib.Path(path), exc) from None
    _register_standard_types(reader, default)
    try:
        yield reader
    finally:
        reader.close()


def _register_standard_types(reader, default):
    """Add the standard types (and what they contain) the bag uses but does not define."""
    known = reader.typestore.fielddefs
    wanted = [c.msgtype for c in reader.connections
              if c.msgtype not in known and c.msgtype in default.fielddefs]
    missing = {}
    while wanted:
        name = wanted.pop()
        if name in missing or name in known or name not in default.fielddefs:
            continue
        missing[name] = default.fielddefs[name]
        wanted.extend(_names_in(missing[name]))
    if missing:
        reader.typestore.register(missing)


def _names_in(value):
    if isinstance(value, str):
        yield value
    elif isinstance(value, (tuple, list)):
        for item in value:
            yield from _names_in(item)


def decodable(reader, msgtype: str) -> bool:
    """Tell whether an opened reader can deserialize messages of ``msgtype``."""
    return msgtype in reader.typestore.fielddefs


def topic_types(path) -> Dict[str, str]:
    """``{topic: message type}`` of every connection in the bag."""
    with open_bag(path) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def topic_counts(path) -> Dict[str, Tuple[str, int]]:
    """``{topic: (message type, message count)}`` of the bag, topics as stored."""
    out = {}
    with open_bag(path) as reader:
        for c in reader.connections:
            _, count = out.get(c.topic, (c.msgtype, 0))
            out[c.topic] = (c.msgtype, count + c.msgcount)
    return out


def undecodable_topics(path) -> Dict[str, str]:
    """``{topic: type}`` of the topics whose messages cannot be decoded (no definition)."""
    with open_bag(path) as reader:
        return {c.topic: c.msgtype for c in reader.connections
                if not decodable(reader, c.msgtype)}


def describe_topics(counts: Dict[str, Tuple[str, int]]) -> str:
    """One line listing a bag's topics: ``/scan (sensor_msgs/msg/LaserScan, 80), ...``."""
    if not counts:
        return 'none (the bag is empty)'
    return ', '.join(f'{name} ({msgtype}, {count})'
                     for name, (msgtype, count) in sorted(counts.items()))


def missing_topic_error(path, topic: str, skipped: Optional[dict] = None,
                        option: str = '') -> BagError:
    """
    Return the error for a bag without messages on a topic it needs, listing what it holds.

    :param option: the command-line option that names the topic, suggested in the message.
    """
    name = topic.lstrip('/')
    why = f' ({skipped[name]})' if skipped and name in skipped else ''
    hint = f'; pass its name with {option}' if option else ''
    try:
        present = describe_topics(topic_counts(path))
    except BagError:
        present = 'unknown'
    return BagError(f'bag {path} has no messages on {topic!r}{why}{hint}. Topics in the bag: '
                    f'{present}')


def resolve_topics(available: Sequence[str], wanted: Dict[str, str]) -> Dict[str, str]:
    """
    Match wanted topic names to the names in a bag.

    A name matches itself with or without a leading ``/``, else the one topic that ends in
    ``/<name>`` (a namespaced robot: ``/a200_0000/odom`` for ``odom``); an ambiguous or absent
    name stays as given (and finds nothing).

    :param available: topic names in the bag.
    :param wanted: ``{role: topic name}``.
    :return: ``{role: topic name without the leading slash}``.
    """
    names = {t.lstrip('/') for t in available}
    out = {}
    for role, topic in wanted.items():
        name = topic.lstrip('/')
        if name not in names:
            candidates = sorted(n for n in names if n.endswith('/' + name))
            if len(candidates) == 1:
                name = candidates[0]
        out[role] = name
    return out


def read_messages(path, topics, skipped: Optional[dict] = None
                  ) -> Iterator[Tuple[str, int, object]]:
    """
    Yield ``(topic, receive_time_ns, message)`` for the wanted topics, in receive order.

    :param topics: topic names to read; a leading ``/`` is optional.
    :param skipped: filled with ``{topic: reason}`` for topics whose messages cannot be
        decoded (custom types without stored definitions); those are skipped.
    :raises BagError: on a truncated or corrupt bag.
    """
    wanted = {t.lstrip('/') for t in topics}
    skipped = {} if skipped is None else skipped
    with open_bag(path) as reader:
        connections = []
        for c in reader.connections:
            topic = c.topic.lstrip('/')
            if topic not in wanted:
                continue
            if decodable(reader, c.msgtype):
                connections.append(c)
            else:
                skipped[topic] = (f'type {c.msgtype} cannot be decoded: the bag stores no '
                                  'definition of it and it is not a standard ROS 2 message')
        if not connections:
            return
        try:
            for connection, stamp, raw in reader.messages(connections=connections):
                topic = connection.topic.lstrip('/')
                if topic in skipped:
                    continue
                try:
                    message = reader.deserialize(raw, connection.msgtype)
                except Exception as exc:  # noqa: B902 unknown or broken type definitions
                    skipped[topic] = f'{connection.msgtype}: {exc}'
                    continue
                yield topic, stamp, message
        except BagError:
            raise
        except Exception as exc:  # noqa: B902 a truncated file fails mid-iteration
            raise BagError(f'bag {path} is truncated or corrupt: {exc}') from None


def read_raw(path, topics: Optional[Sequence[str]] = None
             ) -> Iterator[Tuple[str, str, int, bytes]]:
    """
    Yield ``(topic as stored, message type, receive_time_ns, CDR bytes)`` in receive order.

    The bytes are the serialized message exactly as recorded, which is what an rclpy
    publisher accepts for raw publishing.

    :param topics: names to read (leading ``/`` optional); None for every topic.
    :raises BagError: on a truncated or corrupt bag.
    """
    wanted = None if topics is None else {t.lstrip('/') for t in topics}
    with open_bag(path) as reader:
        connections = [c for c in reader.connections
                       if wanted is None or c.topic.lstrip('/') in wanted]
        if not connections:
            return
        try:
            for connection, stamp, raw in reader.messages(connections=connections):
                yield connection.topic, connection.msgtype, stamp, bytes(raw)
        except Exception as exc:  # noqa: B902 a truncated file fails mid-iteration
            raise BagError(f'bag {path} is truncated or corrupt: {exc}') from None


def header_seconds(msg) -> float:
    """Return the header stamp of a message [s]."""
    stamp = msg.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9


class RunClock:
    """
    The clock a recorded run is told in, as a function of the bag's receive time.

    Messages are ordered by the bag's receive stamps (wall clock when recorded, the one clock
    every message has). When the bag holds ``/clock``, the run is reported in sim time: a
    receive time maps to the sim time ``/clock`` showed then (linear between clock messages,
    held before the first and after the last), which keeps the receive order. Without
    ``/clock`` times are seconds of receive time since the bag's first message.

    :param start_ns: the bag's first receive time [ns].
    :param clock_receive_ns: ``(C,)`` receive times of the ``/clock`` messages [ns].
    :param clock_s: ``(C,)`` the times they carried [s].
    """

    def __init__(self, start_ns: int, clock_receive_ns=(), clock_s=()):
        self.start_ns = int(start_ns)
        receive = np.asarray(clock_receive_ns, dtype=np.float64)
        values = np.asarray(clock_s, dtype=np.float64)
        order = np.argsort(receive, kind='stable')
        receive, values = receive[order], values[order]
        # A sim that restarts sends time backwards; hold the clock instead of going back.
        values = np.maximum.accumulate(values) if values.size else values
        self.sim = values.size >= 2 and values[-1] > values[0]
        self._receive = (receive - self.start_ns) * 1e-9
        self._values = values

    @property
    def description(self) -> str:
        return ("sim time from /clock (messages ordered by the bag's receive time)"
                if self.sim else 'bag receive time (wall clock), seconds since the first '
                                 'message')

    def __call__(self, receive_ns) -> float:
        """Seconds on the run's clock at a receive time [ns]."""
        seconds = (float(receive_ns) - self.start_ns) * 1e-9
        if not self.sim:
            return seconds
        return float(np.interp(seconds, self._receive, self._values))

    def many(self, receive_ns) -> np.ndarray:
        """:meth:`__call__` for an array of receive times."""
        seconds = (np.asarray(receive_ns, dtype=np.float64) - self.start_ns) * 1e-9
        if not self.sim:
            return seconds
        return np.interp(seconds, self._receive, self._values)


def run_clock(path, clock_topic: str = '/clock') -> RunClock:
    """Return the :class:`RunClock` of a bag: sim time when it holds ``clock_topic``."""
    with open_bag(path) as reader:
        start = reader.start_time if reader.connections else 0
    receive, values = [], []
    for _, stamp, msg in read_messages(path, [clock_topic]):
        receive.append(stamp)
        values.append(msg.clock.sec + msg.clock.nanosec * 1e-9)
    return RunClock(start, receive, values)


def latest_before(times: Sequence[float], t: float) -> int:
    """Index of the last of the sorted ``times`` at or before ``t``; -1 when none is."""
    return bisect.bisect_right(times, t) - 1


def odometry_pose(msg):
    p, o = msg.pose.pose, msg.pose.pose.orientation
    return p.position.x, p.position.y, quaternion_to_yaw(o.x, o.y, o.z, o.w)


def twist_of(msg):
    twist = msg.twist if hasattr(msg, 'header') else msg
    return twist.linear.x, twist.angular.z


def scan_arrays(msg) -> dict:
    return {'ranges': np.asarray(msg.ranges, dtype=np.float32),
            'angle_min': float(msg.angle_min), 'angle_increment': float(msg.angle_increment),
            'range_min': float(msg.range_min), 'range_max': float(msg.range_max),
            'intensities': np.asarray(msg.intensities, dtype=np.float32)}


def read_streams(path, topics: Dict[str, str], required: Sequence[str] = (),
                 skipped: Optional[dict] = None) -> Dict[str, List[Tuple[int, object]]]:
    """
    Read the messages of a few topics by role, each role's in receive order.

    :param topics: ``{role: topic name}`` (a leading ``/`` is optional).
    :param required: roles that must have messages.
    :param skipped: filled with ``{topic: reason}`` for topics that cannot be decoded.
    :return: ``{role: [(receive_time_ns, message), ...]}``.
    :raises BagError: naming the first required topic without messages and the bag's topics.
    """
    skipped = {} if skipped is None else skipped
    sinks = {topic.lstrip('/'): [] for topic in topics.values()}
    for topic, stamp, msg in read_messages(path, sinks, skipped):
        sinks[topic].append((stamp, msg))
    streams = {role: sinks[topic.lstrip('/')] for role, topic in topics.items()}
    for role in required:
        name = topics[role]
        if not streams[role]:
            why = f' ({skipped[name.lstrip("/")]})' if name.lstrip('/') in skipped else ''
            raise BagError(f'bag {path} has no messages on {name!r}{why}; topics in the bag: '
                           f'{sorted(topic_types(path))}')
    return streams


def commanded_scans(scans, odoms, cmds, max_command_delay_s: float = 0.5,
                    require_command: bool = True) -> Iterator[Tuple[int, object, int, object]]:
    """
    Pair each scan with the latest odometry before it and the first command after it.

    :param scans: ``[(receive_time_ns, LaserScan)]``; :param odoms: the same of Odometry;
        :param cmds: the same of Twist or TwistStamped, all in receive order.
    :param max_command_delay_s: a command later than this after the scan does not count.
    :param require_command: skip scans without such a command; else they come with None.
    :return: ``(scan stamp [ns], scan, index into odoms, command or None)`` per usable scan.
    """
    odom_t = np.array([s for s, _ in odoms])
    cmd_t = np.array([s for s, _ in cmds])
    delay_ns = max_command_delay_s * 1e9
    for stamp, scan in scans:
        i = np.searchsorted(odom_t, stamp, side='right') - 1
        j = np.searchsorted(cmd_t, stamp, side='left')
        commanded = j < len(cmd_t) and cmd_t[j] - stamp <= delay_ns
        if i < 0 or (require_command and not commanded):
            continue
        yield stamp, scan, int(i), cmds[j][1] if commanded else None


def demonstrations_from_bag(path, action_set: ActionSet, costmap: CostmapConfig, *,
                            scan_topic='scan', odom_topic='odom', goal_topic='goal_pose',
                            cmd_topic='cmd_vel', goal=None, max_command_delay_s=0.5):
    """
    Turn a bag of a person driving into demonstrations (see ``remove_sim.demonstrations``).

    Each scan, with the latest odometry before it, becomes one record; its label is the first
    velocity command recorded after it (within ``max_command_delay_s``), snapped to the action
    set. The goal is the bag's latest ``goal_pose``, else ``goal``, else the last odometry
    pose of the bag (where the person drove to).

    :raises BagError: naming the topics that are missing.
    """
    skipped = {}
    streams = read_streams(path, {'scan': scan_topic, 'odom': odom_topic, 'goal': goal_topic,
                                  'cmd': cmd_topic}, ('scan', 'odom', 'cmd'), skipped)
    scans, odoms, goals = streams['scan'], streams['odom'], streams['goal']
    goal_t = np.array([s for s, _ in goals]) if goals else np.array([])
    fallback_goal = goal if goal is not None else odometry_pose(odoms[-1][1])[:2]
    builder = CostmapBuilder(costmap)
    records = []
    for stamp, scan, i, cmd in commanded_scans(scans, odoms, streams['cmd'],
                                               max_command_delay_s):
        pose = odometry_pose(odoms[i][1])
        k = np.searchsorted(goal_t, stamp, side='right') - 1 if len(goal_t) else -1
        target = ((goals[k][1].pose.position.x, goals[k][1].pose.position.y) if k >= 0
                  else fallback_goal)
        try:
            grid = builder.update(**scan_arrays(scan), robot_pose=pose, goal=target)
        except ScanError:
            continue
        records.append((grid.astype(np.float16), math.hypot(target[0] - pose[0],
                                                            target[1] - pose[1]),
                        pose, target, snap_to_action(*twist_of(cmd), action_set),
                        (stamp - scans[0][0]) * 1e-9))
    if not records:
        raise BagError(f'bag {path}: no scan had odometry before it and a command after it '
                       f'within {max_command_delay_s} s')
    L = costmap.size_cells
    return Demonstrations(
        costmaps=np.array([r[0] for r in records]).reshape(-1, L, L),
        goal_distances=np.array([r[1] for r in records], dtype=np.float32),
        poses=np.array([r[2] for r in records], dtype=np.float32),
        goals=np.array([r[3] for r in records], dtype=np.float32),
        actions=np.array([r[4] for r in records], dtype=np.int16),
        episode_ids=np.zeros(len(records), dtype=np.int32),
        times=np.array([r[5] for r in records], dtype=np.float32),
        action_names=action_set.names,
        config={'source': f'rosbag2:{pathlib.Path(path).name}', 'costmap': costmap.to_mapping(),
                'action_set': action_set.to_mapping(), 'skipped_topics': skipped,
                'topics': {'scan': scan_topic, 'odom': odom_topic, 'goal': goal_topic,
                           'cmd_vel': cmd_topic}},
        episodes_succeeded=0)
