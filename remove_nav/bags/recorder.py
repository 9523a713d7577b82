"""
Recording chosen topics into a rosbag2, for users without the ROS 2 CLI tools.

``remove-nav record`` and the demo record through it. :class:`BagRecorder` subscribes to each
topic through rclpy with ``raw=True`` (the serialized bytes, never deserialized) and writes
them with ``rosbags`` (rosbag2 format version 8, mcap as Jazzy's ``ros2 bag record`` by
default, or sqlite3), with the message definitions of the ROS 2 Jazzy standard types, each
topic's offered QoS and the receive time on the wall clock, as ``ros2 bag record`` does. Any
node can carry one: the demo attaches it to its own node inside the bringup process.

Quality of service adapts to the publishers, like rosbag2: reliable when every publisher is,
else best effort; transient local (latched) when every publisher is. A topic with no publisher
yet is subscribed when one appears (checked every 0.2 s of wall time), except the stack's own
topics, which are subscribed at once with the stack's QoS so the first messages are not lost.
"""

import importlib
import pathlib
import queue
import threading
import time
from typing import Dict, Mapping, Optional

from remove_nav.bags.reading import REMOVE_TOPICS
from remove_nav.core.protocol import Topic

STORAGES = ('mcap', 'sqlite3')
DEFAULT_STORAGE = 'mcap'
"""What Jazzy's ``ros2 bag record`` writes by default."""
_LATCHED_TOPICS = (Topic.GOAL, Topic.STATE)
_SENSOR_TOPICS = (Topic.SCAN,)
_DEPTH = 100


def message_class(msgtype: str):
    """Return the Python class of ``pkg/msg/Name`` (or ``pkg/Name``); None if not installed."""
    package, _, name = msgtype.replace('/msg/', '/').partition('/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError, ValueError):
        return None


def _normalised_type(msgtype: str) -> str:
    package, _, name = msgtype.replace('/msg/', '/').partition('/')
    return f'{package}/msg/{name}'


class BagRecorder:
    """
    Record topics of a running ROS graph into a rosbag2, through a node someone else spins.

    :param node: the rclpy node to subscribe with (it must be spun for messages to arrive).
    :param out_dir: the bag folder to create; it must not exist yet (as with ``ros2 bag
        record -o``).
    :param topics: ``{topic: type}`` with types as ``pkg/msg/Name``; a type of None is learnt
        from the graph once the topic appears. None records the stack's topics
        (:data:`~remove_nav.bags.reading.REMOVE_TOPICS`). Relative names resolve in the node's
        namespace; the bag holds the full names.
    :param storage: ``'sqlite3'`` or ``'mcap'``.
    :param qos: ``{topic: QoSProfile}`` forcing the subscription QoS of some topics.
    :raises FileExistsError: when ``out_dir`` exists.
    :raises ValueError: on an unknown storage or a type that is not installed.
    :raises OSError: when the bag cannot be created.
    """

    def __init__(self, node, out_dir, topics: Optional[Mapping[str, Optional[str]]] = None,
                 storage: str = DEFAULT_STORAGE, qos: Optional[Mapping[str, object]] = None):
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rclpy.clock import Clock, ClockType
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores

        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {STORAGES}, got {storage!r}')
        self.path = pathlib.Path(out_dir)
        if self.path.exists():
            raise FileExistsError(f'{self.path} exists; a bag is written to a new folder, '
                                  'choose another --out')
        self.node = node
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._lock = threading.Lock()
        self._counts: Dict[str, int] = {}
        self._connections = {}
        self._subscriptions = []
        self._qos = {}
        self.missing_definitions = []
        self._pending: Dict[str, Optional[str]] = {}
        topics = dict(REMOVE_TOPICS) if topics is None else dict(topics)
        for name, msgtype in topics.items():
            full = node.resolve_topic_name(name)
            if msgtype is not None and message_class(msgtype) is None:
                raise ValueError(f'cannot record {full}: message type {msgtype!r} is not '
                                 'installed (source its workspace first)')
            self._pending[full] = None if msgtype is None else _normalised_type(msgtype)
        for name, profile in (qos or {}).items():
            self._qos[node.resolve_topic_name(name)] = profile
        self._stack_topics = {node.resolve_topic_name(t): t for t in REMOVE_TOPICS}
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        # rosbags' sqlite3 storage may only be used from the thread that opened it, and a
        # multi-threaded executor runs callbacks anywhere: one thread owns the writer, the
        # callbacks only queue the bytes.
        self._queue = queue.SimpleQueue()
        self._opened = threading.Event()
        self._failure = None
        self._thread = threading.Thread(target=self._write_loop,
                                        args=(Writer, plugin), name='bag_recorder', daemon=True)
        self._thread.start()
        self._opened.wait()
        if self._failure is not None:
            raise OSError(f'cannot write a bag at {self.path}: {self._failure}')
        self._group = MutuallyExclusiveCallbackGroup()
        self._closed = False
        self._subscribe_pending()
        # Discovery runs on wall time: under use_sim_time a node's own timers wait for /clock.
        self._timer = node.create_timer(0.2, self._subscribe_pending, self._group,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def counts(self) -> Dict[str, int]:
        """Messages written per topic (full names), every recorded topic listed."""
        with self._lock:
            return {name: self._counts.get(name, 0) for name in sorted(
                set(self._connections) | set(self._pending))}

    @property
    def pending(self):
        """Topics not subscribed yet (no publisher seen)."""
        with self._lock:
            return sorted(self._pending)

    def summary(self) -> str:
        """One line per topic: count, and why a topic is missing."""
        lines = []
        pending = self.pending
        for name, count in self.counts.items():
            note = ' (never published)' if name in pending else ''
            if name in self.missing_definitions:
                note += ' (type not a standard message: no definition stored)'
            lines.append(f'  {count:7d}  {name}{note}')
        return '\n'.join(lines)

    def _qos_for(self, name):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        if name in self._qos:
            return self._qos[name]
        publishers = self.node.get_publishers_info_by_topic(name)
        if publishers:
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for p in publishers)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in publishers)
        elif name in self._stack_topics:
            relative = self._stack_topics[name]
            reliable = relative not in _SENSOR_TOPICS
            latched = relative in _LATCHED_TOPICS
        else:
            return None
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE if reliable else
            ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else
            DurabilityPolicy.VOLATILE)

    def _subscribe_pending(self):
        if self._closed or not self._pending:
            return
        graph = None
        with self._lock:
            pending = list(self._pending.items())
        for name, msgtype in pending:
            if msgtype is None:
                if graph is None:
                    graph = dict(self.node.get_topic_names_and_types())
                types = graph.get(name)
                if not types:
                    continue
                msgtype = _normalised_type(types[0])
            qos = self._qos_for(name)
            if qos is None:
                continue
            cls = message_class(msgtype)
            if cls is None:
                self.node.get_logger().warn(f'not recording {name}: type {msgtype} is not '
                                            'installed here')
                with self._lock:
                    del self._pending[name]
                continue
            offered = [p.qos_profile for p in self.node.get_publishers_info_by_topic(name)]
            self._queue.put(('topic', name, msgtype, [bag_qos(q) for q in offered or [qos]]))
            self._subscriptions.append(self.node.create_subscription(
                cls, name, self._callback(name), qos, raw=True,
                callback_group=self._group))
            with self._lock:
                self._connections[name] = msgtype
                del self._pending[name]

    def _write_loop(self, writer_class, plugin):
        try:
            writer = writer_class(self.path, version=8, storage_plugin=plugin)
            writer.open()
        except Exception as exc:  # noqa: B902 reported to the constructor's caller
            self._failure = exc
            self._opened.set()
            return
        self._opened.set()
        connections = {}
        failed = False
        while True:
            item = self._queue.get()
            if item is None:
                break
            try:
                if item[0] == 'topic':
                    connections[item[1]] = self._add_connection(writer, *item[1:])
                    continue
                _, name, stamp, raw = item
                writer.write(connections[name], stamp, raw)
                with self._lock:
                    self._counts[name] = self._counts.get(name, 0) + 1
            except Exception as exc:  # noqa: B902 a full disk must not stop the robot
                if not failed:
                    failed = True
                    self.node.get_logger().error(f'bag {self.path}: cannot write: {exc}')
        writer.close()

    def _add_connection(self, writer, name, msgtype, offered=()):
        if msgtype in self._typestore.fielddefs:
            return writer.add_connection(name, msgtype, typestore=self._typestore,
                                         offered_qos_profiles=offered)
        # A custom type: its messages are kept, its definition is not (rosbag2 does the same
        # when it cannot find one); readers skip what they cannot decode.
        self.missing_definitions.append(name)
        return writer.add_connection(name, msgtype, msgdef='', rihs01='RIHS01_' + '0' * 64,
                                     offered_qos_profiles=offered)

    def _callback(self, name):
        def on_message(raw: bytes):
            if not self._closed:
                self._queue.put(('message', name, time.time_ns(), raw))
        return on_message

    def close(self) -> Dict[str, int]:
        """
        Stop recording and finish the bag; returns :attr:`counts`. Safe to call twice.

        Messages arriving later are dropped; the subscriptions go with the node.
        """
        with self._lock:
            closed, self._closed = self._closed, True
        if not closed:
            # The subscriptions stay (idle) until the node goes: destroying them while another
            # thread spins the node makes the executor raise on the next wake-up.
            self._timer.cancel()
            self._queue.put(None)
        self._thread.join()
        return self.counts

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def bag_qos(profile):
    """
    Convert an rclpy ``QoSProfile`` as rosbag2's metadata stores an offered QoS.

    The result is a ``rosbags`` Qos.
    """
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def enum(kind, policy):
        try:
            return kind(int(policy.value))
        except ValueError:
            return kind.UNKNOWN

    def duration(value):
        ns = int(value.nanoseconds)
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)
    return Qos(enum(QosHistory, profile.history), int(profile.depth),
               enum(QosReliability, profile.reliability),
               enum(QosDurability, profile.durability), duration(profile.deadline),
               duration(profile.lifespan), enum(QosLiveliness, profile.liveliness),
               duration(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))
