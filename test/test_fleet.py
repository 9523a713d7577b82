"""One operator, several robots: the fleet's bookkeeping, and the fleet console over real DDS."""

import io
import json

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from remove_nav.core import protocol
from remove_nav.fleet import Fleet, help_namespaces, topic
from remove_nav.nodes.language_feedback import LanguageFeedbackNode
from remove_nav.nodes.operator_console import FleetConsoleNode
from rosutil import executor_with, ros_context, spin_until
from std_msgs.msg import String


def _help(stamp, message='I am unsure'):
    return {'stamp': stamp, 'message': message}


def test_namespaces_come_from_the_help_request_topics():
    names = ['/robot1/remove/help_request', '/robot2/remove/help_request', '/robot1/cmd_vel',
             '/remove/help_request', '/a200_0000/remove/help_request_old', '/rosout']
    assert help_namespaces(names) == ['/', '/robot1', '/robot2']
    assert topic('/robot1', 'remove/instruction') == '/robot1/remove/instruction'
    assert topic('/', 'remove/instruction') == '/remove/instruction'


def test_answers_go_to_the_robot_waiting_longest_unless_one_is_selected():
    fleet = Fleet()
    fleet.discovered(['/robot1', '/robot2', '/robot3'])
    fleet.on_help('/robot2', _help(1), t=10.0)
    fleet.on_help('/robot1', _help(2), t=10.4)
    assert fleet.on_help('/robot2', _help(1), t=15.0) is None      # re-published copy
    assert [r.robot for r in fleet.open_requests()] == ['/robot2', '/robot1']
    assert fleet.target() == '/robot2'
    view = fleet.lines(t=12.0)
    assert view[0].startswith('  robot2 waits   2.0 s') and view[1].startswith('  robot1')
    fleet.answered('/robot2')
    assert fleet.target() == '/robot1'
    assert fleet.select('robot3') == '/robot3' and fleet.target() == '/robot3'
    fleet.answered('/robot3')                       # the selection lasts one answer
    assert fleet.target() == '/robot1'
    # Moving on closes a robot's requests; leaving the graph drops it.
    fleet.on_state('/robot1', {'mode': protocol.Mode.NAVIGATING})
    assert fleet.open_requests() == [] and fleet.target() is None
    assert fleet.discovered(['/robot1']) == ([], ['/robot2', '/robot3'])


class Monitor(Node):
    """Stands in for one robot's uncertainty monitor: publishes its help requests."""

    def __init__(self, ns, **kwargs):
        super().__init__('uncertainty_monitor', namespace=ns, **kwargs)
        self.pub = self.create_publisher(String, protocol.Topic.HELP_REQUEST, 10)

    def ask(self, stamp):
        self.pub.publish(String(data=json.dumps({
            'schema': protocol.HELP_REQUEST_SCHEMA, 'stamp': stamp,
            'reason': 'uncertainty rose', 'message': f'{self.get_namespace()} is unsure',
            'description': f'Something 1.0 m ahead of {self.get_namespace()}.'})))


class Robots(Node):
    """Records what each robot's language node tells its policy."""

    def __init__(self, namespaces, **kwargs):
        super().__init__('recorder', **kwargs)
        self.sequences = {ns: [] for ns in namespaces}
        for ns in namespaces:
            self.create_subscription(
                String, topic(ns, protocol.Topic.ACTION_SEQUENCE),
                lambda m, ns=ns: self.sequences[ns].append(json.loads(m.data)), 10)


@pytest.mark.ros
def test_two_robots_asking_at_once_each_answer_moves_only_its_robot():
    spaces = ('/robot1', '/robot2')
    with ros_context() as context:
        languages = [LanguageFeedbackNode(context=context, namespace=ns, parameter_overrides=[
            Parameter('translator.llm.enabled', value=False)]) for ns in spaces]
        monitors = {ns: Monitor(ns, context=context) for ns in spaces}
        robots = Robots(spaces, context=context)
        out = io.StringIO()
        console = FleetConsoleNode(out=out, discover_s=0.2, context=context)
        nodes = [*languages, *monitors.values(), robots, console]
        with executor_with(context, *nodes) as executor:
            assert spin_until(executor, lambda: set(console.fleet.robots) == set(spaces))
            # Matched before the requests go out (DDS discovery of the new subscriptions).
            assert spin_until(executor, lambda: all(
                m.pub.get_subscription_count() >= 2 for m in monitors.values()))
            monitors['/robot1'].ask(100.0)
            monitors['/robot2'].ask(100.3)                # within the same second
            assert spin_until(executor, lambda: len(console.fleet.open_requests()) == 2)
            # Each robot's description is printed under its request, and kept with it.
            for ns in spaces:
                name = ns.strip('/')
                assert (f'*** {name} ASKS FOR HELP: {ns} is unsure\n'
                        f'    {name} sees: Something 1.0 m ahead of {ns}.') in out.getvalue()
            listed = console.fleet.lines(console.now())
            assert listed[1] == '      Something 1.0 m ahead of /robot1.'
            assert listed[3] == '      Something 1.0 m ahead of /robot2.'
            assert spin_until(executor, lambda: all(
                console._handles[ns][0].get_subscription_count() > 0 for ns in spaces))
            assert console.say('go forward 1 m') == '/robot1'          # waited longest
            assert spin_until(executor, lambda: robots.sequences['/robot1'])
            spin_until(executor, lambda: False, timeout_s=0.5)
            assert robots.sequences['/robot2'] == []                   # never moved
            assert robots.sequences['/robot1'][0]['steps'] == [
                {'action': 'forward', 'amount': 1}]
            assert console.say('turn left 30 degrees') == '/robot2'    # next in line
            assert spin_until(executor, lambda: robots.sequences['/robot2'])
            assert console.say('@robot1 turn right 10 degrees') == '/robot1'
            assert spin_until(executor, lambda: len(robots.sequences['/robot1']) == 2)
            spin_until(executor, lambda: False, timeout_s=0.5)
            assert len(robots.sequences['/robot2']) == 1
            assert robots.sequences['/robot2'][0]['steps'] == [
                {'action': 'turn_left', 'amount': 30}]
            # A robot whose monitor leaves the graph drops out of the list.
            monitors['/robot2'].destroy_publisher(monitors['/robot2'].pub)
            assert spin_until(executor, lambda: set(console.fleet.robots) == {'/robot1'})
            assert 'robot2 left the graph' in out.getvalue()
            assert console.say('@robot2 go forward 1 m') is None
            assert "no robot 'robot2'" in out.getvalue()


@pytest.mark.ros
def test_view_draws_the_robot_s_cost_map_in_the_fleet_console_and_sends_nothing():
    import numpy as np
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from remove_nav import conversions
    from remove_nav.core.costmap import CostmapBuilder, CostmapConfig, \
        costmap_to_occupancy_values, map_origin

    config = CostmapConfig()
    angles = -np.pi + np.arange(720) * (2 * np.pi / 720)
    ranges = np.where(np.abs(angles) < 0.15, 1.7 / np.cos(angles), np.inf)   # a crate ahead
    grid = CostmapBuilder(config).update(ranges, -np.pi, 2 * np.pi / 720, 0.1, 30.0,
                                         (0.0, 0.0, 0.0), (0.0, 5.0))
    costmap = conversions.occupancy_grid_msg(
        costmap_to_occupancy_values(grid, config), config.size_cells, config.size_cells,
        config.resolution, map_origin(config), 0.0)
    with ros_context() as context:
        monitor = Monitor('/robot1', context=context)
        robot = Node('robot', namespace='/robot1', context=context)
        heard = []
        robot.create_subscription(String, protocol.Topic.INSTRUCTION, heard.append, 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        map_pub = robot.create_publisher(OccupancyGrid, protocol.Topic.COSTMAP, latched)
        odom_pub = robot.create_publisher(Odometry, protocol.Topic.ODOM, latched)
        state_pub = robot.create_publisher(String, protocol.Topic.STATE, latched)
        out = io.StringIO()
        console = FleetConsoleNode(out=out, discover_s=0.2, context=context)
        with executor_with(context, monitor, robot, console) as executor:
            assert spin_until(executor, lambda: set(console.fleet.robots) == {'/robot1'})
            map_pub.publish(costmap)
            odom_pub.publish(conversions.odometry_msg(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
            state_pub.publish(String(data=json.dumps(protocol.state_payload(
                protocol.Mode.NAVIGATING, 0.0, 'new goal', goal=(0.0, 5.0)))))
            assert spin_until(executor, lambda: '/robot1' in console._goals and
                              console._goals['/robot1'] is not None)
            console.say('view')
            assert 'no robot to draw' in out.getvalue(), 'none waits, none selected'
            for _ in range(20):             # DDS delivers the latched map in a moment
                console.say('@robot1 view')
                if '^' in out.getvalue():
                    break
                spin_until(executor, lambda: False, timeout_s=0.2)
            spin_until(executor, lambda: False, timeout_s=0.5)
        drawn = out.getvalue().split('robot1 sees:')[-1]
        assert 'G goal 5.0 m, 90 deg left' in drawn, drawn
        assert 'Something 1.2 m ahead' in drawn and 'My goal is 5.0 m away' in drawn, drawn
        assert heard == [], 'view is not an instruction'
