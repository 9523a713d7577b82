"""Thin rclpy nodes: message -> conversions -> core -> conversions -> publish."""

import atexit
import ctypes
import os
import re
import signal
import sys

from remove_nav.core.settings import ConfigError, setting


class Reasons:
    """Log each distinct problem once, and again only after it went away and came back."""

    def __init__(self, logger):
        self._logger = logger
        self._active = set()

    def warn(self, key, text):
        if key not in self._active:
            self._active.add(key)
            self._logger.warn(text)

    def clear(self, *keys):
        self._active.difference_update(keys or set(self._active))

    def accept(self, key, what, parse, *args):
        """``parse(*args)``, or None after warning (once) that ``what`` was ignored, and why."""
        try:
            value = parse(*args)
        except ValueError as exc:
            self.warn(key, f'{what} ignored: {exc}')
            return None
        self.clear(key)
        return value

    def guard(self, key, what, callback):
        """
        Wrap ``callback`` for a subscription to a topic anyone may publish on.

        A message it cannot handle, whatever the reason, is warned about (once) and dropped,
        and the node goes on. (The decoders say why in words; this is the net under them.)
        """
        def guarded(msg):
            try:
                callback(msg)
            except Exception as exc:  # noqa: B902 one message must never end the node
                self.warn(key, f'{what} ignored: {type(exc).__name__}: {exc}'[:300])
            else:
                self.clear(key)
        return guarded


class Readers:
    """
    Topics a node reads only when it needs the newest message, not on every one.

    The cost map wants the pose at each scan (10 Hz), the policy at each tick (20 Hz), the
    monitor only for a request, but the base sends odometry at 40 to 50 Hz; a subscription's
    callback costs its node about 0.3 ms of CPU per message here, deserialization half of it.
    These subscriptions belong to a hidden node of the same process (``_<node>_latest``,
    hidden from ``ros2 node list`` by its leading underscore; no parameter or type services,
    no rosout, no clock) that no executor spins: DDS keeps the newest message in the reader
    (depth 1), and :meth:`Latest.get` takes and deserializes it when asked. ``remove-nav bench
    graph``: the RE-MOVE nodes 0.14-0.16 of a core with callbacks taking the raw bytes,
    0.114-0.145 with this (README). The topic is resolved by the owning node, so its
    remappings apply.
    """

    def __init__(self, node):
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        self.owner = node
        # Not the process's global arguments: a launch file's `-r __node:=name` would give
        # it the owner's name; the owner resolves (and remaps) the topics.
        self.node = Node(f'_{node.get_name()}_latest', namespace=node.get_namespace(),
                         context=node.context, enable_rosout=False,
                         start_parameter_services=False, use_global_arguments=False,
                         parameter_overrides=[
                             Parameter('use_sim_time', value=False),
                             Parameter('start_type_description_service', value=False)])

    def latest(self, msg_type, topic, qos, convert=lambda msg: msg, before=None) -> 'Latest':
        """
        Subscribe to the newest message on ``topic`` (``qos``'s depth becomes 1), on demand.

        :param convert: applied to each message taken; :meth:`Latest.get` returns its result.
        :param before: what :meth:`Latest.get` returns before the first message.
        """
        from rclpy.qos import QoSProfile
        if not isinstance(qos, QoSProfile):
            qos = QoSProfile(depth=qos)
        qos = QoSProfile(depth=1, reliability=qos.reliability, durability=qos.durability)
        sub = self.node.create_subscription(msg_type, self.owner.resolve_topic_name(topic),
                                            _never_called, qos, raw=True)
        return Latest(sub, msg_type, convert, before)

    def drop(self, latest: 'Latest'):
        """Stop reading one topic (its :class:`Latest` keeps its last value)."""
        self.node.destroy_subscription(latest.subscription)

    def destroy(self):
        self.node.destroy_node()


def _never_called(_):
    raise AssertionError('a Readers subscription is taken from, never spun')


class Latest:
    """The newest message of one :class:`Readers` topic, converted, on demand."""

    KEEP = object()
    """What a ``convert`` returns for a message that cannot be used: the value stays."""

    def __init__(self, subscription, msg_type, convert, before=None):
        self._sub, self._type, self._convert = subscription, msg_type, convert
        self._value = before

    @property
    def subscription(self):
        """Return the hidden node's subscription it takes from."""
        return self._sub

    def get(self):
        """Return the newest message, converted (the same as last time when none came since)."""
        raw = None
        while True:
            taken = self._sub.handle.take_message(self._type, True)
            if taken is None:
                break
            raw = taken[0]
        if raw is not None:
            from rclpy.serialization import deserialize_message
            value = self._convert(deserialize_message(raw, self._type))
            if value is not Latest.KEEP:
                self._value = value
        return self._value


OK, WARN, ERROR = 0, 1, 2
"""``diagnostic_msgs/DiagnosticStatus`` levels."""


def diagnostics_setting():
    """Return the ``diagnostics_topic`` parameter every node has."""
    return setting('diagnostics', "Topic of the node's DiagnosticArray, once a second. "
                   "Relative, so it lands in the robot's namespace, where Clearpath's "
                   'diagnostics aggregator listens (/a200_0000/diagnostics); /diagnostics '
                   'for the global topic of a robot without a namespace.', read_only=True)


class Diagnostics:
    """
    ``diagnostics`` for a node, once a second of wall time.

    Published the way Clearpath's diagnostics aggregator and ``rqt_robot_monitor`` read them:
    one status per check, named ``<node>: <check>``, with its level, a message and key/value
    pairs.

    The topic is relative: in the namespace ``a200_0000`` it is ``/a200_0000/diagnostics``,
    which Clearpath's ``clearpath_diagnostics`` aggregator reads (it remaps ``/diagnostics``
    to ``diagnostics`` in the robot's namespace).

    :param node: the node.
    :param checks: called for each publication; returns ``[(check, level, message,
        {key: value})]``.
    :param topic: the node's ``diagnostics_topic``.
    """

    def __init__(self, node, checks, period_s: float = 1.0, topic: str = 'diagnostics'):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.clock import Clock, ClockType
        self.node, self.checks = node, checks
        self.pub = node.create_publisher(DiagnosticArray, topic, 10)
        # Wall time: a frozen /clock must not silence them.
        node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publish(self):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        array = DiagnosticArray()
        array.header.stamp = self.node.get_clock().now().to_msg()
        for check, level, message, values in self.checks():
            status = DiagnosticStatus(level=bytes([level]), name=f'{self.node.get_name()}: '
                                      f'{check}', message=message, hardware_id='remove_nav')
            status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
            array.status.append(status)
        self.pub.publish(array)


def navigators_check(node, reasons):
    """
    Return the ``navigators`` diagnostics entry.

    The first finding is also warned about in the log, once, until the namespace is clear again.
    """
    from remove_nav.graph import other_navigators
    found = other_navigators(node)
    if not found:
        reasons.clear('navigators')
        return 'navigators', OK, 'no other navigator in this namespace', {}
    text = '; '.join(found)
    reasons.warn('navigators', f'another navigator shares this namespace: {text}. Both would '
                               'take goals and drive cmd_vel: remap one of them (docs/husky.md, '
                               '"Beside Nav2")')
    return 'navigators', WARN, f'another navigator in this namespace: {text}', {
        'found': text}


def age_check(what: str, stamp, now: float, timeout_s: float):
    """``(level, message, values)`` of an input by its age [s]: fresh, stale or never heard."""
    if stamp is None:
        return WARN, f'no {what} yet', {'age_s': 'none'}
    age = now - stamp
    if age > timeout_s:
        return WARN, f'{what} stale: {age:.2f} s old', {'age_s': f'{age:.3f}'}
    return OK, f'{what} fresh', {'age_s': f'{age:.3f}'}


def stop_before_exit(node, publisher, send_zero, wait_s: float = 0.5):
    """Send zero velocity as a node goes, and give it ``wait_s`` to be acknowledged by the base."""
    from rclpy.duration import Duration
    try:
        if not node.context.ok():
            return
        send_zero()
        publisher.wait_for_all_acked(Duration(seconds=wait_s))
    except Exception as exc:  # noqa: B902 going down: say why, never raise
        node.get_logger().warn(f'could not send zero velocity on exit: {exc}')


EVENTS_EXECUTOR = os.environ.get('REMOVE_NAV_EXECUTOR', 'events') == 'events'
"""Nodes spin rclpy's EventsExecutor (``REMOVE_NAV_EXECUTOR=single``: the
SingleThreadedExecutor, to compare)."""


def startup_message(exc: BaseException) -> str:
    """One line of why a node cannot start, without rcl's C source positions."""
    text = ' '.join(str(exc).split())
    return re.sub(r',? at /\S+:\d+', '', text)


def run_node(factory, name, args=None, startup_errors=(), events: bool = True):
    """
    Run one node as the Jazzy ``main`` does.

    Init, build, spin until Ctrl-C, SIGTERM or shutdown, and clean up with the context still
    usable, so a node's last words (the policy's zero velocity) really go out.

    rclpy's own signal handler would shut the context down first; instead SIGINT and SIGTERM
    set a flag the spin loop checks every 0.1 s, and a second signal during clean-up is
    ignored. A node that cannot start because of its configuration (a bad parameter, a
    missing model, a parameter out of its range, a parameter file that is missing or not YAML)
    says why in one line and exits with status 2, instead of a traceback; so does a node
    that refuses to run where it is (:class:`~remove_nav.graph.Refused`: a simulator beside
    a robot), at start-up or later. After a clean
    stop the process exits with status 0 at once, without Python's slow teardown.

    :param factory: builds the node (called after ``rclpy.init``).
    :param name: the node's name, for the start-up error.
    :param startup_errors: exception types, besides ``ConfigError``, that mean "cannot start".
    :param events: spin rclpy's EventsExecutor (False: the SingleThreadedExecutor, for a node
        whose timers run on the steady clock, which the EventsExecutor did not fire here).
    """
    import rclpy
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from remove_nav.graph import Refused
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy._rclpy_pybind11.RCLError as exc:
        # A parameter file that is missing or not YAML: rcl says so, with C source positions.
        print(f'{name}: cannot start: {startup_message(exc)}', file=sys.stderr, flush=True)
        raise SystemExit(2)
    stopping = []
    previous = {sig: signal.signal(sig, lambda *_: stopping.append(sig))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        node = factory()
    except (ConfigError, InvalidParameterTypeException, InvalidParameterValueException) \
            + tuple(startup_errors) as exc:
        rclpy.logging.get_logger(name).error(f'cannot start: {startup_message(exc)}')
        rclpy.try_shutdown()
        raise SystemExit(2)
    except Refused as exc:
        rclpy.logging.get_logger(name).error(str(exc))
        rclpy.try_shutdown()
        raise SystemExit(2)
    # rclpy's EventsExecutor (C++, shipped with Jazzy's rclpy): no wait set rebuilt per
    # callback; see the README for what it saves.
    executor = EventsExecutor() if EVENTS_EXECUTOR and events else SingleThreadedExecutor()
    executor.add_node(node)
    status = 0
    try:
        while not stopping and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Refused as exc:
        node.get_logger().error(str(exc))
        status = 2
    finally:
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)
        # Cleanup (zero velocity, closing the simulator) must not be cut short.
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    # Everything is cleaned up; Python's own teardown after this (torch, the DDS library's
    # threads) took 0.1 to 1.7 s more here, past the 2 s a stopping robot stack is given: run
    # the exit handlers (rclpy's logging) and leave.
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    ctypes.CDLL(None).fflush(None)     # C stdio (rcutils' log lines) buffers into a file
    os._exit(status)
