"""
One person, several robots: what a fleet console keeps track of, without ROS.

Every robot runs its whole stack under its own namespace (``/robot1``, ``/a200_0000``); a robot
is in the fleet while something publishes ``<namespace>/remove/help_request`` (its uncertainty
monitor). :class:`Fleet` holds, per robot, its open help requests (a request is open from when it
is heard until the robot's mode leaves ``WAITING_FOR_HELP`` or an answer is sent to it), its mode,
the e-stop and the last feedback (a request keeps what the robot said it saw, its ``description``),
and says which robot an answer goes to: the one the person selected, else the one that has waited
longest.
"""

import dataclasses
from typing import Dict, Iterable, List, Optional, Tuple

from remove_nav.core.protocol import Mode, Topic

HELP_SUFFIX = '/' + Topic.HELP_REQUEST


def help_namespaces(topics: Iterable[str]) -> List[str]:
    """
    Return the namespaces of the topics that are help requests.

    ``/robot1/remove/help_request`` -> ``/robot1``; a stack without a namespace is ``/``.
    """
    out = set()
    for name in topics:
        if name == HELP_SUFFIX:
            out.add('/')
        elif name.endswith(HELP_SUFFIX):
            out.add(name[:-len(HELP_SUFFIX)])
    return sorted(out)


def topic(namespace: str, name: str) -> str:
    """Return the absolute topic ``name`` of the robot under ``namespace``."""
    return f'/{name}' if namespace == '/' else f'{namespace}/{name}'


def robot_name(namespace: str) -> str:
    """Return what the person calls the robot: its namespace without the slash (``robot1``)."""
    return namespace.strip('/') or '(root)'


@dataclasses.dataclass
class Request:
    """A help request waiting for an answer."""

    robot: str
    stamp: object
    heard_at: float
    message: str
    description: str = ''
    """What the robot said it saw (the request's ``description``); empty when it said nothing."""


@dataclasses.dataclass
class Robot:
    """What the console knows about one robot."""

    namespace: str
    mode: str = str(Mode.IDLE)
    estop: bool = False
    feedback: str = ''
    requests: List[Request] = dataclasses.field(default_factory=list)
    answers: int = 0

    @property
    def name(self) -> str:
        return robot_name(self.namespace)


class Fleet:
    """The robots in view, their open requests, and who an answer goes to."""

    def __init__(self):
        self.robots: Dict[str, Robot] = {}
        self.selected: Optional[str] = None

    def discovered(self, namespaces: Iterable[str]) -> Tuple[List[str], List[str]]:
        """Take the namespaces now on the graph; ``(added, dropped)``."""
        now = set(namespaces)
        added = sorted(now - set(self.robots))
        dropped = sorted(set(self.robots) - now)
        for ns in added:
            self.robots[ns] = Robot(ns)
        for ns in dropped:
            del self.robots[ns]
            if self.selected == ns:
                self.selected = None
        return added, dropped

    def on_help(self, namespace: str, payload: dict, t: float) -> Optional[Request]:
        """Take a help request heard at ``t``; the new open request, or None (a copy, unknown)."""
        robot = self.robots.get(namespace)
        if robot is None:
            return None
        stamp = payload.get('stamp')
        if any(r.stamp == stamp for r in robot.requests):
            return None               # re-published while waiting: the same request
        request = Request(namespace, stamp, t, str(payload.get('message', '')),
                          str(payload.get('description') or ''))
        robot.requests.append(request)
        return request

    def on_state(self, namespace: str, payload: dict):
        robot = self.robots.get(namespace)
        if robot is None:
            return
        robot.mode = str(payload.get('mode', robot.mode))
        robot.estop = bool(payload.get('estop', False))
        if robot.mode != Mode.WAITING_FOR_HELP:
            robot.requests.clear()    # helped, moving on, or at the goal

    def on_feedback(self, namespace: str, payload: dict):
        robot = self.robots.get(namespace)
        if robot is not None and payload.get('message'):
            robot.feedback = f"[{payload.get('status', '?')}] {payload['message']}"

    def open_requests(self) -> List[Request]:
        """Every open request, the longest waiting first."""
        return sorted((r for robot in self.robots.values() for r in robot.requests),
                      key=lambda r: r.heard_at)

    def select(self, name: str) -> Optional[str]:
        """Select a robot by name (``robot2``) or namespace; its namespace, or None."""
        for ns in self.robots:
            if name in (ns, robot_name(ns)):
                self.selected = ns
                return ns
        return None

    def target(self) -> Optional[str]:
        """Return who an answer goes to: the selected robot, else the one waiting longest."""
        if self.selected in self.robots:
            return self.selected
        waiting = self.open_requests()
        return waiting[0].robot if waiting else None

    def answered(self, namespace: str):
        """Note an answer sent to ``namespace``: its oldest request closes, the selection ends."""
        robot = self.robots.get(namespace)
        if robot is not None:
            robot.answers += 1
            if robot.requests:
                robot.requests.pop(0)
        self.selected = None

    def lines(self, t: float) -> List[str]:
        """Render the console's view: open requests oldest first, then each robot at a glance."""
        out = []
        for r in self.open_requests():
            out.append(f'  {robot_name(r.robot)} waits {t - r.heard_at:5.1f} s: {r.message}')
            if r.description:
                out.append(f'      {r.description}')
        if not out:
            out.append('  no robot is waiting for help')
        target = self.target()
        for ns in sorted(self.robots):
            robot = self.robots[ns]
            mark = '>' if ns == target else ' '
            stop = ' E-STOP' if robot.estop else ''
            out.append(f'{mark} {robot.name:<12} {robot.mode:<18}{stop} {robot.feedback}'[:160])
        return out
