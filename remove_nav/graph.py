"""
What else is in a node's namespace, by graph introspection (rclpy's graph queries, no spinning).

A robot that already publishes odometry or scans (beside which no simulator may run), and
another navigator taking goals or driving ``cmd_vel`` (Nav2 in the same namespace).
"""

import time
from typing import List

from remove_nav.core.protocol import Topic

UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
"""What the graph says of an endpoint whose node discovery has not yet named."""

DRIVER = 'policy'
"""The one node of the stack that publishes ``cmd_vel``."""

GOAL_READERS = frozenset({'policy', 'costmap_builder', 'dwa_baseline'})
"""The nodes of the stack that subscribe to ``goal_pose``."""


def other_navigators(node) -> List[str]:
    """
    Find who else in the node's namespace drives ``cmd_vel`` or takes ``goal_pose``.

    By graph introspection: Nav2's ``bt_navigator`` takes ``goal_pose`` and its controller
    (through the velocity smoother) drives ``cmd_vel``, so two navigators would answer one RViz
    goal and fight over the base.

    :return: one phrase per node found, e.g. ``/a200_0000/bt_navigator subscribes to
        /a200_0000/goal_pose``; empty when the stack is alone.
    """
    namespace = node.get_namespace()
    found = []
    cmd_vel = node.resolve_topic_name(Topic.CMD_VEL)
    for info in node.get_publishers_info_by_topic(cmd_vel):
        if info.node_name != UNKNOWN_NODE and (info.node_name, info.node_namespace) != (
                DRIVER, namespace):
            found.append(f'{_node_path(info)} publishes {cmd_vel}')
    goal = node.resolve_topic_name(Topic.GOAL)
    for info in node.get_subscriptions_info_by_topic(goal):
        ours = info.node_name == UNKNOWN_NODE or info.node_namespace == namespace and (
            info.node_name in GOAL_READERS or info.node_name.startswith('_'))
        if not ours:
            found.append(f'{_node_path(info)} subscribes to {goal}')
    return sorted(set(found))


def _node_path(info) -> str:
    return f'{info.node_namespace.rstrip("/")}/{info.node_name}'


class Refused(RuntimeError):
    """This node must not run here (say why in words); :func:`run_node` exits with status 2."""


def foreign_publishers(node, topics, allowed=()) -> List[str]:
    """
    Find the publishers of ``topics`` other than ``node`` itself and the nodes in ``allowed``.

    The topics are resolved by ``node``, so its namespace and remappings apply; ``allowed``
    names nodes of its namespace.

    :return: one phrase per publisher, e.g. ``/a200_0000/ekf_node publishes
        /a200_0000/odom``.
    """
    ours = {node.get_name(), *allowed}
    found = []
    for name in topics:
        topic = node.resolve_topic_name(name)
        for info in node.get_publishers_info_by_topic(topic):
            if info.node_name == UNKNOWN_NODE:
                continue          # discovered, but not yet whose: known a moment later
            if info.node_namespace == node.get_namespace() and info.node_name in ours:
                continue
            found.append(f'{_node_path(info)} publishes {topic}')
    return sorted(set(found))


def refuse_beside_a_platform(node, topics=('odom', 'scan'), allowed=(), wait_s: float = 0.0):
    """
    Raise :class:`Refused` when something else already publishes odometry or scans.

    Checked in the node's namespace: a simulated robot (or a scripted person) must never stand
    in beside a real one, whose base would then be driven from a made-up world.

    :param wait_s: first watch the graph this long [s, wall clock]: discovery takes a moment,
        and a platform that is not yet seen cannot be refused.
    """
    deadline = time.monotonic() + wait_s
    while True:
        found = foreign_publishers(node, topics, allowed)
        if found:
            raise Refused(
                f'{node.get_name()} refuses to run: {"; ".join(found)}. A robot (or another '
                'simulator) already publishes odometry or scans in this namespace, and this '
                'node would answer for a world that is not there. On the robot, launch '
                'without use_simulator:=true (docs/husky.md).')
        if time.monotonic() >= deadline:
            return
        time.sleep(0.05)
