"""The operator console as its own process, talking to the robot over real DDS."""

import json
import os
import subprocess
import sys
import time

import pytest
from rclpy.node import Node
from remove_nav.nodes.operator_console import render
from rosutil import executor_with, ros_context, spin_until
from std_msgs.msg import String

pytestmark = pytest.mark.ros


def test_render_says_what_a_person_needs():
    line = render('help', {'message': 'What should I do?', 'pose': {'x': 1.0, 'y': 2.0}})
    assert 'ASKS FOR HELP at (1.0, 2.0): What should I do?' in line
    assert render('feedback', {'status': 'rejected', 'message': 'I cannot fly'}) == \
        '[rejected] I cannot fly'


def test_typed_instructions_reach_the_robot_and_help_requests_reach_the_operator():
    with ros_context() as context:
        robot = Node('robot', context=context)
        heard = []
        robot.create_subscription(String, 'remove/instruction', heard.append, 10)
        help_pub = robot.create_publisher(String, 'remove/help_request', 10)
        console = subprocess.Popen(
            [sys.executable, '-m', 'remove_nav.nodes.operator_console'], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
        try:
            with executor_with(context, robot) as executor:
                # Discovery between processes takes a moment: publish until the console shows it.
                deadline = time.monotonic() + 20.0
                request = {'schema': 'remove/help_request/v2', 'message': 'Help me past this'}
                while time.monotonic() < deadline and (
                        help_pub.get_subscription_count() == 0
                        or robot.count_publishers('remove/instruction') == 0):
                    executor.spin_once(timeout_sec=0.1)
                help_pub.publish(String(data=json.dumps(request)))
                console.stdin.write('go forward 2 m\n')
                console.stdin.flush()
                assert spin_until(executor, lambda: heard, timeout_s=20.0)
                assert heard[0].data == 'go forward 2 m'
                spin_until(executor, lambda: False, timeout_s=0.5)
                console.stdin.close()
                console.wait(timeout=20)
                out = console.stdout.read()
        finally:
            if console.poll() is None:
                console.kill()
        assert 'ROBOT ASKS FOR HELP: Help me past this' in out, out


def test_the_console_shows_the_emergency_stop():
    pressed = render('state', {'mode': 'WAITING_FOR_HELP', 'reason': 'emergency stop pressed',
                               'estop': True})
    released = render('state', {'mode': 'WAITING_FOR_HELP', 'estop': False,
                                'reason': 'emergency stop released: say "resume" to go on'})
    assert 'EMERGENCY STOP PRESSED' in pressed
    assert 'EMERGENCY' not in released and 'say "resume"' in released
