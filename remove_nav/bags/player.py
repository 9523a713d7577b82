"""
Playing a bag's inputs on live topics at their recorded pace, serialized bytes as recorded.

``remove-nav replay --publish`` and the replay tests drive running nodes with it.
"""

import time
from typing import Callable, Dict, Optional

from remove_nav.bags.reading import (missing_topic_error, odometry_pose, read_messages,
                                     read_raw, REPLAY_TOPICS, resolve_topics, topic_counts)
from remove_nav.bags.recorder import message_class

_NS = 1_000_000_000


def play_bag(path, rate: float = 1.0, topics: Optional[Dict[str, str]] = None,
             all_topics: bool = False, goal=None, context=None, wait_s: float = 1.0,
             log: Callable[[str], None] = print, clock_hz: float = 40.0) -> Dict[str, int]:
    """
    Publish a bag's messages on live topics at their recorded pace, serialized as recorded.

    The input roles (scan, odometry, goal; see :data:`REPLAY_TOPICS`) are published under the
    stack's names (``scan``, ``odom``, ``goal_pose``) whatever they were called in the bag;
    ``/clock``, ``tf`` and ``tf_static`` (namespaced ones too) keep theirs. A bag without a goal
    gets ``goal`` (or its last odometry pose) published once, latched, on ``goal_pose``. A bag
    without ``/clock`` (a real robot's) gets one from its receive times, at ``clock_hz``, as
    ``ros2 bag play --clock`` does: run the live nodes with ``use_sim_time`` and its scans are
    fresh to them.

    :param rate: pace relative to the recording (2: twice as fast); <= 0 as fast as possible.
    :param all_topics: play every topic, not only the inputs.
    :param context: an rclpy context that is already initialised, or None to init one.
    :param wait_s: how long to wait for subscribers before the first message [s].
    :param clock_hz: rate of the ``/clock`` made for a bag without one [Hz]; 0: none.
    :return: ``{topic: messages published}``.
    :raises BagError: when the bag cannot be read.
    """
    import rclpy

    counts = topic_counts(path)
    roles = resolve_topics(list(counts), {**REPLAY_TOPICS, **(topics or {})})
    own_context = context is None
    if own_context:
        from rclpy.context import Context
        context = Context()
        rclpy.init(context=context)
    node = rclpy.create_node('remove_nav_replay', context=context)
    try:
        publishers = _publishers(node, counts, roles, all_topics, log)
        if roles['scan'] not in {s.lstrip('/') for s in publishers}:
            raise missing_topic_error(path, roles['scan'], None, '--scan-topic')
        if not any(s.lstrip('/') == roles['goal'] for s in publishers):
            _publish_goal(node, goal if goal is not None else _last_pose(path, roles['odom']),
                          log)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and not any(
                p.get_subscription_count() for p, _ in publishers.values()):
            time.sleep(0.02)
        log('playing ' + ', '.join(f'{s} as {t}' if s.lstrip('/') != t.lstrip('/') else s
                                   for s, (_, t) in sorted(publishers.items()))
            + (f' at {rate:g}x' if rate > 0 else ' as fast as possible'))
        clock = None
        if clock_hz > 0 and not any(s.lstrip('/') == roles['clock'] for s in publishers):
            clock = _Clock(node, clock_hz)
            log(f'no {roles["clock"]} in the bag: publishing /clock from its receive times at '
                f'{clock_hz:g} Hz')
        return _play(path, publishers, _Pace(rate), clock)
    finally:
        node.destroy_node()
        if own_context:
            rclpy.try_shutdown(context=context)


def _publishers(node, counts, roles, all_topics, log) -> Dict[str, tuple]:
    """
    Make the publishers: ``{stored topic: (publisher, live name)}``.

    The inputs are renamed, clock and tf kept as they are.
    """
    from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile

    live_name = {roles['scan']: 'scan', roles['odom']: 'odom', roles['goal']: 'goal_pose'}
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publishers = {}
    for stored, (msgtype, _) in sorted(counts.items()):
        name = stored.lstrip('/')
        kept = name == roles['clock'] or name.split('/')[-1] in ('tf', 'tf_static')
        if not (all_topics or name in live_name or kept):
            continue
        cls = message_class(msgtype)
        if cls is None:
            log(f'skipping {stored}: type {msgtype} is not installed here')
            continue
        if name == roles['scan']:
            qos = qos_profile_sensor_data
        elif name in (roles['goal'], roles['state']) or name.endswith('tf_static'):
            qos = latched
        else:
            qos = QoSProfile(depth=10)
        target = live_name.get(name, stored)
        publishers[stored] = (node.create_publisher(cls, target, qos), target)
    return publishers


def _publish_goal(node, goal, log):
    """Publish ``goal`` (x, y in odom) once, latched, on ``goal_pose``; nothing for None."""
    if goal is None:
        return
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    msg = PoseStamped()
    msg.header.frame_id = 'odom'
    msg.pose.position.x, msg.pose.position.y = float(goal[0]), float(goal[1])
    msg.pose.orientation.w = 1.0
    node.create_publisher(PoseStamped, 'goal_pose', latched).publish(msg)
    log(f'published goal ({goal[0]:.2f}, {goal[1]:.2f}) on goal_pose (latched)')


class _Pace:
    """Wall-clock pacing of bag time: sleep until a stamp is due at ``rate`` (<= 0: never)."""

    def __init__(self, rate: float):
        self.rate, self.first, self.start = rate, None, time.monotonic()

    def wait_for(self, stamp: int):
        """Sleep until the bag time ``stamp`` [ns] is due."""
        self.first = stamp if self.first is None else self.first
        if self.rate > 0:
            delay = (stamp - self.first) / _NS / self.rate - (time.monotonic() - self.start)
            if delay > 0:
                time.sleep(delay)


class _Clock:
    """A ``/clock`` from a bag's receive times, ticking at ``hz``, as ``ros2 bag play --clock``."""

    def __init__(self, node, hz: float):
        from rosgraph_msgs.msg import Clock

        self.publisher = node.create_publisher(Clock, '/clock', 10)
        self.period_ns, self.last, self.sent = int(_NS / hz), None, 0

    def up_to(self, stamp: int, pace: _Pace):
        """Tick at the clock's rate of bag time up to ``stamp`` [ns], each tick paced."""
        from builtin_interfaces.msg import Time
        from rosgraph_msgs.msg import Clock

        ticks = [stamp] if self.last is None else \
            range(self.last + self.period_ns, stamp + 1, self.period_ns)
        for tick in ticks:
            pace.wait_for(tick)
            self.publisher.publish(Clock(clock=Time(sec=tick // _NS, nanosec=tick % _NS)))
            self.sent += 1
            self.last = tick


def _play(path, publishers, pace: _Pace, clock: Optional[_Clock]) -> Dict[str, int]:
    """Publish every message of the chosen topics at its time; ``{live topic: count}``."""
    sent = {}
    for stored, _, stamp, raw in read_raw(path, list(publishers)):
        if clock is not None:
            clock.up_to(stamp, pace)
        pace.wait_for(stamp)
        publisher, target = publishers[stored]
        publisher.publish(raw)
        sent[target] = sent.get(target, 0) + 1
    if clock is not None and clock.sent:
        sent['/clock'] = clock.sent
    return sent


def _last_pose(path, odom_topic):
    """Return the last odometry (x, y) of the bag, or None."""
    last = None
    for _, _, msg in read_messages(path, [odom_topic]):
        last = odometry_pose(msg)[:2]
    return last
