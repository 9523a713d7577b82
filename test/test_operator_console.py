"""The operator console as its own process, talking to the robot over real DDS."""

import json
import math
import os
import pty
import select
import subprocess
import sys
import time

from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from remove_nav import conversions
from remove_nav.core import protocol
from remove_nav.core.costmap import costmap_to_occupancy_values, CostmapBuilder, CostmapConfig, \
    map_origin
from remove_nav.core.view import describe, DRAWING_SIDE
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
                request = {'schema': 'remove/help_request/v2', 'message': 'Help me past this',
                           'stamp': 5.0}
                while time.monotonic() < deadline and (
                        help_pub.get_subscription_count() == 0
                        or robot.count_publishers('remove/instruction') == 0):
                    executor.spin_once(timeout_sec=0.1)
                help_pub.publish(String(data=json.dumps(request)))
                # Its repetitions while it waits are not shown again; a request the console
                # first hears as a repetition (it started after the robot asked) is.
                help_pub.publish(String(data=json.dumps(protocol.republished(request))))
                late = dict(request, stamp=8.0, message='Asked before you came')
                help_pub.publish(String(data=json.dumps(protocol.republished(late))))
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
        assert out.count('Help me past this') == 1, out
        assert 'ROBOT ASKS FOR HELP: Asked before you came' in out, out
    assert 'the request does not say what the robot sees' in out, out


class Terminal:
    """The console in a pseudo-terminal, typed at and read as a person does."""

    def __init__(self):
        self.master, slave = pty.openpty()
        self.process = subprocess.Popen(
            [sys.executable, '-m', 'remove_nav.nodes.operator_console'], stdin=slave,
            stdout=slave, stderr=slave, env=dict(os.environ), close_fds=True)
        os.close(slave)
        self.screen = ''

    def enter(self, line):
        os.write(self.master, line.encode())

    def read(self, executor, seen, timeout_s=20.0, every=None):
        """Spin and read the screen until ``seen(screen)``, in a bounded loop; whether it did."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not seen(self.screen):
            if every is not None:
                every()
            executor.spin_once(timeout_sec=0.01)
            while select.select([self.master], [], [], 0.0)[0]:
                try:
                    chunk = os.read(self.master, 65536)
                except OSError:          # the console closed its side
                    return seen(self.screen)
                if not chunk:
                    break
                self.screen += chunk.decode(errors='replace').replace('\r', '')
        return seen(self.screen)

    def close(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)
        os.close(self.master)


def _crate_ahead_left():
    """Return the cost map of a crate 1.0-1.4 m ahead, 0.3-1.2 m left, and its description."""
    config = CostmapConfig()
    beams = 1440
    angles = -math.pi + np.arange(beams) * (2 * math.pi / beams)
    ranges = np.full(beams, np.inf)
    for i, a in enumerate(angles):          # the crate's near face and right side
        c, s = math.cos(a), math.sin(a)
        if c > 1e-9 and 0.3 <= 1.0 * s / c <= 1.2:
            ranges[i] = 1.0 / c
        elif s > 1e-9 and 1.0 <= 0.3 * c / s <= 1.4:
            ranges[i] = 0.3 / s
    builder = CostmapBuilder(config)
    grid = builder.update(ranges, angles[0], 2 * math.pi / beams, 0.1, 30.0, (0.0, 0.0, 0.0),
                          (4.0, -3.0))
    return (conversions.occupancy_grid_msg(
        costmap_to_occupancy_values(grid, config), config.size_cells, config.size_cells,
        config.resolution, map_origin(config), 0.0), describe(builder.obstacle_layer, config))


def _drawing(screen):
    """Return the last drawing's rows on the screen (each ``DRAWING_SIDE`` characters)."""
    lines = screen.split('\n')
    ends = [i for i, line in enumerate(lines) if 'me (heading up)' in line]
    if not ends:
        return []
    rows = lines[ends[-1] - DRAWING_SIDE:ends[-1]]
    return rows if all(len(row) == DRAWING_SIDE for row in rows) else []


def test_view_draws_the_cost_map_in_the_terminal_and_sends_nothing():
    costmap, seen = _crate_ahead_left()
    with ros_context() as context:
        robot = Node('robot', context=context)
        heard = []
        robot.create_subscription(String, 'remove/instruction', heard.append, 10)
        help_pub = robot.create_publisher(String, 'remove/help_request', 10)
        map_pub = robot.create_publisher(OccupancyGrid, 'remove/costmap', 10)
        odom_pub = robot.create_publisher(Odometry, 'odom', 10)
        state_pub = robot.create_publisher(String, 'remove/state', QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        state_pub.publish(String(data=json.dumps(protocol.state_payload(
            protocol.Mode.WAITING_FOR_HELP, 0.0, 'uncertainty rose', goal=(4.0, -3.0)))))
        odom = Odometry()
        odom.pose.pose.orientation.w = 1.0

        def robot_publishes():
            map_pub.publish(costmap)
            odom_pub.publish(odom)

        terminal = Terminal()
        try:
            with executor_with(context, robot) as executor:
                assert terminal.read(executor, lambda s: 'operator console:' in s)
                # Before any cost map: says what it waits for.
                terminal.enter('view\n')
                assert terminal.read(executor, lambda s: 'no cost map yet' in s), terminal.screen
                assert 'waiting for /remove/costmap' in terminal.screen
                # The latched state (with the goal) first: on a busy machine it came after
                # the drawing, whose legend then had no goal.
                assert terminal.read(executor, lambda s: 'robot is WAITING_FOR_HELP' in s), \
                    terminal.screen
                assert spin_until(executor, lambda: help_pub.get_subscription_count() > 0
                                  and map_pub.get_subscription_count() > 0
                                  and robot.count_publishers('remove/instruction') > 0,
                                  timeout_s=20.0)
                help_pub.publish(String(data=json.dumps({
                    'schema': protocol.HELP_REQUEST_SCHEMA, 'message': 'What should I do?',
                    'description': seen.description, 'view': seen.payload()})))
                assert terminal.read(executor, lambda s: seen.description in s,
                                     every=robot_publishes), terminal.screen
                # The request's description is under it.
                asked = terminal.screen.split('ROBOT ASKS FOR HELP: What should I do?')[1]
                assert asked.lstrip('\n').startswith('    ' + seen.description)
                for _ in range(5):           # DDS delivers the first map in a moment
                    terminal.enter('view\n')
                    if terminal.read(executor, lambda s: _drawing(s), timeout_s=3.0,
                                     every=robot_publishes):
                        break
                rows = _drawing(terminal.screen)
                assert rows, terminal.screen
                middle = DRAWING_SIDE // 2
                assert rows[middle][middle] == '^'
                crate = [(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row)
                         if ch == '#']
                assert crate and all(r < middle and c < middle for r, c in crate), rows
                legend = [line for line in terminal.screen.split('\n')
                          if 'me (heading up)' in line][-1]
                assert 'G goal 5.0 m, 37 deg right' in legend, legend
                assert 'G' in ''.join(rows[:middle]) and 'G' not in ''.join(rows[middle:])
                assert seen.description in terminal.screen.split('me (heading up)')[-1]
                # Nothing went to the robot for "view"; an instruction after it does.
                spin_until(executor, lambda: False, timeout_s=1.0)
                assert heard == []
                terminal.enter('go forward 1 m\n')
                assert spin_until(executor, lambda: heard, timeout_s=20.0)
                spin_until(executor, lambda: False, timeout_s=0.5)
                assert [m.data for m in heard] == ['go forward 1 m']
                terminal.enter('\x04')        # Ctrl-D
                terminal.process.wait(timeout=20)
        finally:
            terminal.close()
        print('\n'.join(rows + [legend]))


def test_the_console_shows_the_emergency_stop():
    pressed = render('state', {'mode': 'WAITING_FOR_HELP', 'reason': 'emergency stop pressed',
                               'estop': True})
    released = render('state', {'mode': 'WAITING_FOR_HELP', 'estop': False,
                                'reason': 'emergency stop released: say "resume" to go on'})
    assert 'EMERGENCY STOP PRESSED' in pressed
    assert 'EMERGENCY' not in released and 'say "resume"' in released
