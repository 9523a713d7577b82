"""
``operator_console`` (also ``remove-nav operator``): the person in the loop, at a terminal.

Shows help requests, the robot's mode and the translator's feedback as they arrive, reads
instructions line by line and publishes them on ``remove/instruction``. It is an ordinary ROS
node, so it works from a laptop on the same ROS domain as the robot (same ``ROS_DOMAIN_ID``;
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, the default, reaches the robot's network).
"""

import json
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String

from remove_nav.core.protocol import Topic


def render(kind: str, payload: dict) -> str:
    """One line for the operator from a help request, feedback or state payload."""
    if kind == 'help':
        where = payload.get('pose')
        at = f' at ({where["x"]:.1f}, {where["y"]:.1f})' if where else ''
        return f'\n*** ROBOT ASKS FOR HELP{at}: {payload.get("message", "")}'
    if kind == 'feedback':
        status = payload.get('status', '?')
        return f'[{status}] {payload.get("message", "")}'
    stop = 'EMERGENCY STOP PRESSED; ' if payload.get('estop') else ''
    return f'({stop}robot is {payload.get("mode", "?")}: {payload.get("reason", "")})'


class OperatorConsoleNode(Node):
    """Prints what the robot says; publishes what the operator types."""

    def __init__(self, out=sys.stdout, **kwargs):
        super().__init__('operator_console', **kwargs)
        self.out = out
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub = self.create_publisher(String, Topic.INSTRUCTION, 10)
        self.create_subscription(String, Topic.HELP_REQUEST,
                                 lambda m: self._show('help', m), 10)
        self.create_subscription(String, Topic.FEEDBACK, lambda m: self._show('feedback', m),
                                 10)
        self.create_subscription(String, Topic.STATE, lambda m: self._show('state', m),
                                 latched)

    def _show(self, kind, msg):
        try:
            payload = json.loads(msg.data)
            if not isinstance(payload, dict):
                raise ValueError('not an object')
        except ValueError:
            self.get_logger().warn(f'unreadable {kind} message: {msg.data[:80]!r}')
            return
        if kind == 'help' and payload.get('republished'):
            return
        print(render(kind, payload), file=self.out, flush=True)

    def say(self, text: str, wait_s: float = 3.0):
        """
        Publish an instruction; first wait (up to ``wait_s``) for the robot's language node to
        be matched, so a line typed right after start-up is not lost to DDS discovery.
        """
        deadline = time.monotonic() + wait_s
        while self.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        if self.pub.get_subscription_count() == 0:
            print('(nobody is listening on remove/instruction: is language_feedback running, '
                  'on this ROS_DOMAIN_ID and namespace?)', file=self.out, flush=True)
        self.pub.publish(String(data=text))


def read_lines(node: OperatorConsoleNode, stream=sys.stdin):
    """Publish each line typed; returns at end of input."""
    for line in stream:
        text = line.strip()
        if text:
            node.say(text)


def main(args=None):
    rclpy.init(args=args)
    node = OperatorConsoleNode()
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
