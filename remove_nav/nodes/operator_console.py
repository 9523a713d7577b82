"""
``operator_console`` (also ``remove-nav operator``): the person in the loop, at a terminal.

Shows help requests, the robot's mode and the translator's feedback as they arrive, reads
instructions line by line and publishes them on ``remove/instruction``. Under each help request
it prints what the robot said it saw (the request's ``description``); typing ``view`` draws the
robot's latest ``remove/costmap`` in the terminal (the robot at the centre heading up, the
obstacles, the gaps and the goal's direction) and sends nothing to the robot. It is an ordinary ROS
node, so it works from a laptop on the same ROS domain as the robot (same ``ROS_DOMAIN_ID``;
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, the default, reaches the robot's network).

With ``--fleet`` it serves every robot on the domain: it finds each namespace whose monitor
publishes ``remove/help_request`` (graph introspection, every second; a robot that leaves the
graph drops out), lists the open requests oldest first with how long each robot has waited,
shows every robot's mode, e-stop and last feedback, and sends what the person types to the
robot being answered: the one selected with ``@robot2`` (``@robot2 turn left 30 degrees``
selects and answers at once), else the one waiting longest. ``list`` shows the view again;
``view`` (``@robot2 view``) draws that robot's latest cost map, as the one-robot console does,
and sends nothing.
"""

import sys
import threading
import time
from typing import List, Optional

from nav_msgs.msg import OccupancyGrid, Odometry
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from remove_nav import conversions, fleet as fleet_model
from remove_nav.core import protocol, view as robot_view
from remove_nav.core.protocol import Topic
from remove_nav.nodes import Readers, Reasons
from std_msgs.msg import String


def render(kind: str, payload: dict) -> str:
    """One line for the operator from a help request, feedback or state payload."""
    if kind == 'help':
        where = payload.get('pose')
        try:
            at = f' at ({float(where["x"]):.1f}, {float(where["y"]):.1f})' if where else ''
        except (KeyError, TypeError, ValueError):
            at = ''
        lines = [f'\n*** ROBOT ASKS FOR HELP{at}: {payload.get("message", "")}']
        seen = description(payload)
        if seen:
            lines.append(f'    {seen}')
        return '\n'.join(lines)
    if kind == 'feedback':
        status = payload.get('status', '?')
        return f'[{status}] {payload.get("message", "")}'
    stop = 'EMERGENCY STOP PRESSED; ' if payload.get('estop') else ''
    return f'({stop}robot is {payload.get("mode", "?")}: {payload.get("reason", "")})'


def description(payload: dict) -> Optional[str]:
    """
    Return what a help request says the robot saw, for the line under it (None: nothing).

    A ``remove/help_request/v2`` without a description says so; an older one says nothing.
    """
    text = payload.get('description')
    if isinstance(text, str) and text.strip():
        return text.strip()
    if payload.get('schema') == protocol.HELP_REQUEST_SCHEMA:
        return '(the request does not say what the robot sees)'
    return None


def drawing(costmap: Optional[OccupancyGrid], odom, goal, costmap_topic: str,
            odom_topic: str) -> List[str]:
    """
    Return the drawing of a robot's cost map and what it says in words, or why there is none.

    :param costmap: its latest ``remove/costmap``, or None before the first.
    :param odom: its latest ``(pose, stamp)`` from odometry, or None.
    :param goal: ``remove/state``'s goal ``(x, y)`` in ``odom`` (``protocol.state_goal``), or
        None.
    """
    if costmap is None:
        return [f"(no cost map yet: waiting for {costmap_topic}; is the robot's "
                'costmap_builder running, on this ROS_DOMAIN_ID and namespace?)']
    try:
        seen = conversions.costmap_view(costmap)
    except ValueError as exc:
        return [f'(cannot draw {costmap_topic}: {exc})']
    where = robot_view.goal_in_base(goal, odom[0] if odom is not None else None)
    unknown = 'goal direction unknown (' + (
        'no goal on remove/state' if goal is None else f'no pose on {odom_topic}') + ')'
    described = robot_view.describe(seen.obstacle, seen.config, goal=where)
    return robot_view.draw(seen.obstacle, seen.config, described, goal=where,
                           unknown_goal=unknown) + [described.description]


class OperatorConsoleNode(Node):
    """Prints what the robot says; publishes what the operator types."""

    def __init__(self, out=sys.stdout, **kwargs):
        super().__init__('operator_console', **kwargs)
        self.out = out
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub = self.create_publisher(String, Topic.INSTRUCTION, 10)
        self.reasons = Reasons(self.get_logger())
        for kind, name, qos in (('help', Topic.HELP_REQUEST, 10),
                                ('feedback', Topic.FEEDBACK, 10), ('state', Topic.STATE, latched)):
            self.create_subscription(String, name, self.reasons.guard(
                kind, f'{kind} message', lambda m, kind=kind: self._show(kind, m)), qos)
        self.readers = Readers(self)
        self._costmap = self.readers.latest(OccupancyGrid, Topic.COSTMAP, 1)
        self._odom = self.readers.latest(Odometry, Topic.ODOM, 10, conversions.stamped_pose)
        self._goal = None               # remove/state's goal, in odom
        self._shown_help = None         # the stamp of the last request shown

    def _show(self, kind, msg):
        payload = protocol.decode_or_none(msg.data)
        if payload is None:
            self.get_logger().warn(f'unreadable {kind} message: {str(msg.data)[:80]!r}')
            return
        if kind == 'state':
            self._goal = protocol.state_goal(payload)
        if kind == 'help':
            # The robot repeats a waiting request every few seconds (``republished``): shown
            # once, but shown to a console that started after the robot asked.
            if payload.get('republished') and payload.get('stamp') == self._shown_help:
                return
            self._shown_help = payload.get('stamp')
        text = render(kind, payload)
        if kind == 'help':
            text += '\n    (type "view" to see the robot\'s cost map)'
        print(text, file=self.out, flush=True)

    def view(self) -> List[str]:
        """Return the drawing of the robot's latest cost map, or why there is none."""
        return drawing(self._costmap.get(), self._odom.get(), self._goal,
                       self.resolve_topic_name(Topic.COSTMAP), self.resolve_topic_name(Topic.ODOM))

    def say(self, text: str, wait_s: float = 3.0):
        """
        Publish an instruction to the robot's language node.

        First wait (up to ``wait_s``) for the robot's language node to be matched, so a line
        typed right after start-up is not lost to DDS discovery. ``view`` is not sent: it
        draws the robot's cost map here.
        """
        if text.strip().lower() == 'view':
            print('\n'.join(self.view()), file=self.out, flush=True)
            return
        deadline = time.monotonic() + wait_s
        while self.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        if self.pub.get_subscription_count() == 0:
            print('(nobody is listening on remove/instruction: is language_feedback running, '
                  'on this ROS_DOMAIN_ID and namespace?)', file=self.out, flush=True)
        self.pub.publish(String(data=text))

    def destroy_node(self):
        self.readers.destroy()
        super().destroy_node()


class FleetConsoleNode(Node):
    """The console for several robots, each under its own namespace."""

    def __init__(self, out=sys.stdout, discover_s: float = 1.0, **kwargs):
        super().__init__('fleet_console', **kwargs)
        self.out = out
        self.fleet = fleet_model.Fleet()
        self._lock = threading.Lock()
        self._handles = {}              # namespace -> (publisher, subscriptions)
        self.reasons = Reasons(self.get_logger())
        self.sent = []                  # (namespace, text): what went where
        self.readers = Readers(self)
        self._seen = {}                 # namespace -> (its cost map, its odometry) readers
        self._goals = {}                # namespace -> remove/state's goal, in odom
        self.create_timer(discover_s, self.discover)

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def discover(self):
        """Follow the graph: robots whose monitor publishes help requests are in the fleet."""
        names = [name for name, _ in self.get_topic_names_and_types()]
        present = [ns for ns in fleet_model.help_namespaces(names)
                   if self.count_publishers(fleet_model.topic(ns, Topic.HELP_REQUEST)) > 0]
        with self._lock:
            added, dropped = self.fleet.discovered(present)
        for ns in added:
            self._attach(ns)
            print(f'(robot {fleet_model.robot_name(ns)} joined)', file=self.out, flush=True)
        for ns in dropped:
            with self._lock:
                publisher, subscriptions = self._handles.pop(ns)
            for sub in subscriptions:
                self.destroy_subscription(sub)
            self.destroy_publisher(publisher)
            for latest in self._seen.pop(ns, ()):
                self.readers.drop(latest)
            print(f'(robot {fleet_model.robot_name(ns)} left the graph)', file=self.out,
                  flush=True)

    def _attach(self, ns):
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        t = fleet_model.topic
        subs = [self.create_subscription(String, t(ns, name), self.reasons.guard(
                    (ns, kind), f'{kind} message from {ns}',
                    lambda m, ns=ns, kind=kind: self._on(kind, ns, m)), qos)
                for kind, name, qos in (('help', Topic.HELP_REQUEST, 10),
                                        ('state', Topic.STATE, latched),
                                        ('feedback', Topic.FEEDBACK, 10))]
        publisher = self.create_publisher(String, t(ns, Topic.INSTRUCTION), 10)
        seen = (self.readers.latest(OccupancyGrid, t(ns, Topic.COSTMAP), 1),
                self.readers.latest(Odometry, t(ns, Topic.ODOM), 10, conversions.stamped_pose))
        with self._lock:
            self._handles[ns] = (publisher, subs)
            self._seen[ns] = seen

    def _on(self, kind, ns, msg):
        payload = protocol.decode_or_none(msg.data)
        if payload is None:
            self.get_logger().warn(f'unreadable {kind} message from {ns}: '
                                   f'{str(msg.data)[:80]!r}')
            return
        name = fleet_model.robot_name(ns)
        with self._lock:
            if kind == 'help':
                if self.fleet.on_help(ns, payload, self.now()) is not None:
                    seen = description(payload)
                    print(f'\n*** {name} ASKS FOR HELP: {payload.get("message", "")}'
                          + (f'\n    {name} sees: {seen}' if seen else ''),
                          file=self.out, flush=True)
            elif kind == 'state':
                self.fleet.on_state(ns, payload)
                self._goals[ns] = protocol.state_goal(payload)
            else:
                self.fleet.on_feedback(ns, payload)
                print(f'{name}: {render("feedback", payload)}', file=self.out, flush=True)

    def show(self):
        with self._lock:
            lines = self.fleet.lines(self.now())
        print('\n'.join(lines), file=self.out, flush=True)

    def say(self, text: str) -> Optional[str]:
        """
        Send a typed line to the robot being answered (``@name`` first selects one).

        :return: the namespace it went to, or None (nobody to send it to, said why).
        """
        text = text.strip()
        if text == 'list':
            self.show()
            return None
        with self._lock:
            if text.startswith('@'):
                name, _, text = text[1:].partition(' ')
                if self.fleet.select(name) is None:
                    known = ', '.join(r.name for r in self.fleet.robots.values()) or 'none'
                    print(f'(no robot {name!r}; robots: {known})', file=self.out, flush=True)
                    return None
                text = text.strip()
            ns = self.fleet.target()
            if not text:
                print(f'(answering {fleet_model.robot_name(ns)})', file=self.out, flush=True)
                return None
            if text.lower() == 'view':
                self._draw(ns)
                return None
            if ns is None:
                print('(no robot is waiting for help; say @name first to talk to one)',
                      file=self.out, flush=True)
                return None
            if ns not in self._handles:
                print(f'({fleet_model.robot_name(ns)} is still joining; say it again)',
                      file=self.out, flush=True)
                return None
            self.fleet.answered(ns)
            publisher = self._handles[ns][0]
        publisher.publish(String(data=text))
        self.sent.append((ns, text))
        print(f'(to {fleet_model.robot_name(ns)}: {text})', file=self.out, flush=True)
        return ns

    def _draw(self, ns):
        """Print the drawing of robot ``ns``'s latest cost map (the lock held); send nothing."""
        if ns is None or ns not in self._seen:
            print('(no robot to draw: say "@robot2 view" for one)' if ns is None else
                  f'({fleet_model.robot_name(ns)} is still joining; say it again)',
                  file=self.out, flush=True)
            return
        costmap, odom = self._seen[ns]
        t = fleet_model.topic
        lines = drawing(costmap.get(), odom.get(), self._goals.get(ns),
                        t(ns, Topic.COSTMAP), t(ns, Topic.ODOM))
        print(f'{fleet_model.robot_name(ns)} sees:\n' + '\n'.join(lines), file=self.out,
              flush=True)

    def destroy_node(self):
        self.readers.destroy()
        super().destroy_node()


def read_lines(node, stream=sys.stdin):
    """Publish each line typed; returns at end of input."""
    for line in stream:
        text = line.strip()
        if text:
            node.say(text)


def main(args=None):
    argv = list(sys.argv[1:] if args is None else args)
    fleet = '--fleet' in argv
    argv = [a for a in argv if a != '--fleet']
    if '-h' in argv or '--help' in argv:
        print('usage: remove-nav operator [--fleet] [--ros-args ...]\n\n' + __doc__.strip(),
              flush=True)
        return 0
    rclpy.init(args=['operator_console'] + argv)
    node = FleetConsoleNode() if fleet else OperatorConsoleNode()
    if fleet:
        print('fleet console: answers go to the robot waiting longest; "@robot2 ..." picks one, '
              '"list" shows every robot, "view" draws its cost map, Ctrl-D quits', flush=True)
    else:
        print('operator console: type an instruction and press Enter ("stop" halts the robot, '
              'Ctrl-D quits)', flush=True)
    reader = threading.Thread(target=read_lines, args=(node,), daemon=True)
    reader.start()
    try:
        while rclpy.ok() and reader.is_alive():
            rclpy.spin_once(node, timeout_sec=0.1)
        # Let the last instruction go out before leaving.
        for _ in range(10):
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
