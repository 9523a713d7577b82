r"""
The RE-MOVE stack for a ROS 2 Jazzy install: ``ros2 launch remove_nav remove_nav.launch.py``.

Starts ``costmap_builder``, ``policy``, ``uncertainty_monitor`` and ``language_feedback`` for
the robot, in its own time: with no arguments nothing is simulated and nobody but a person
answers. All run in one namespace with the parameters of one file: the installed
``config/remove_nav.yaml`` unless ``params_file`` names another. ``--show-args`` lists the
arguments. For the Clearpath Husky see docs/husky.md::

    ros2 launch remove_nav remove_nav.launch.py namespace:=a200_0000 \
        odom_topic:=platform/odom/filtered scan_topic:=sensors/lidar2d_0/scan

The simulator only when asked for, as in Nav2's launch files: ``use_simulator:=true`` also
starts the PyBullet ``husky_sim`` (and puts every node on its ``/clock``), and
``scripted_operator:=true`` beside it the scripted person who answers help requests from the
scenario's ground truth. Both refuse to start, and say why, where something else already
publishes odometry or a scan in the namespace: a real robot. ``use_sim_time:=true`` alone
runs the stack on another simulator's ``/clock`` (Clearpath's Gazebo simulation)::

    ros2 launch remove_nav remove_nav.launch.py use_simulator:=true scripted_operator:=true

``planner:=dwa`` starts the classical baseline instead: ``dwa_baseline`` in place of the four
RE-MOVE nodes (it reads scan and odom, drives cmd_vel, and asks nobody anything).

``operator_console`` is deliberately not launched: it reads the operator's instructions from
its terminal, and ``ros2 launch`` gives the processes it starts no usable stdin. Run it in a
terminal of its own, on the robot or on a laptop on the same ROS domain::

    ros2 run remove_nav operator_console --ros-args -r __ns:=/a200_0000

Every node (executable name = node name, DESIGN.md section 3) uses relative topic names, so the
namespace moves the whole graph; ``/clock`` stays global.
"""

import tempfile

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import EqualsSubstitution, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node, PushRosNamespace
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare
import yaml


def any_namespace(params):
    """
    Rewrite a parameter file's node keys so they match those nodes in any namespace.

    rcl matches the key ``policy`` only to the node ``/policy``: pushed into ``/a200_0000``,
    the node would silently start with its defaults. ``/**/policy`` matches it in every
    namespace. Keys that already hold a ``/`` (``/**``, ``a200_0000/policy``) are kept.

    :param params: a parsed parameter file, node name -> ``{'ros__parameters': {...}}``.
    :return: the same blocks under the rewritten keys.
    """
    return {key if '/' in key else f'/**/{key}': block for key, block in params.items()}


def _nodes(context):
    # The file is a launch argument, so it can only be read once the launch has started.
    params_path = LaunchConfiguration('params_file').perform(context)
    with open(params_path, encoding='utf-8') as stream:
        params = yaml.safe_load(stream) or {}
    if not isinstance(params, dict):
        raise RuntimeError(f'params_file {params_path}: expected node name -> '
                           f'{{ros__parameters: ...}} blocks, got {type(params).__name__}')
    # Left for the OS to clean up, like the parameter files launch_ros writes itself.
    with tempfile.NamedTemporaryFile('w', prefix='remove_nav_params_', suffix='.yaml',
                                     delete=False, encoding='utf-8') as stream:
        yaml.safe_dump(any_namespace(params), stream, default_flow_style=False)
    common = {
        'output': 'screen',
        'parameters': [stream.name, {'use_sim_time': ParameterValue(
            LaunchConfiguration('use_sim_time'), value_type=bool)}],
        'remappings': [('cmd_vel', LaunchConfiguration('cmd_vel_topic')),
                       ('odom', LaunchConfiguration('odom_topic')),
                       ('scan', LaunchConfiguration('scan_topic')),
                       ('goal_pose', LaunchConfiguration('goal_topic'))],
        'arguments': ['--ros-args', '--log-level', LaunchConfiguration('log_level')],
    }
    return [
        # Only when asked for: the simulator stands in for the robot (scan, odom, goal_pose and
        # /clock out, cmd_vel in, under the same remappings as the rest of the stack), the
        # scripted operator for the person: it answers help requests in words from the
        # scenario's ground truth. Beside a robot's own odom or scan both refuse to start.
        GroupAction([
            # The simulator makes sim time: it runs on the wall clock itself (its lockstep
            # waits in wall time and would hang on a frozen /clock).
            Node(package='remove_nav', executable='husky_sim',
                 **dict(common, parameters=[stream.name])),
            Node(package='remove_nav', executable='scripted_operator',
                 condition=IfCondition(LaunchConfiguration('scripted_operator')), **common),
        ], condition=IfCondition(LaunchConfiguration('use_simulator'))),
        GroupAction([
            Node(package='remove_nav', executable='costmap_builder', **common),
            Node(package='remove_nav', executable='policy', **common),
            Node(package='remove_nav', executable='uncertainty_monitor', **common),
            Node(package='remove_nav', executable='language_feedback', **common),
        ], condition=IfCondition(EqualsSubstitution(LaunchConfiguration('planner'), 'remove'))),
        Node(package='remove_nav', executable='dwa_baseline',
             condition=IfCondition(EqualsSubstitution(LaunchConfiguration('planner'), 'dwa')),
             **common),
    ]


def generate_launch_description():
    arguments = [
        DeclareLaunchArgument(
            'use_simulator', default_value='false', choices=['true', 'false'],
            description='true: also start the PyBullet husky_sim in place of a robot (it '
                        'refuses to start where a robot already publishes odom or scan); '
                        "false: drive the robot on the namespace's own topics"),
        DeclareLaunchArgument(
            'use_sim_time', default_value=LaunchConfiguration('use_simulator'),
            choices=['true', 'false'],
            description='Every node on /clock: true with use_simulator (the default follows '
                        "it), or with another simulator's clock (Clearpath's Gazebo); false: "
                        "the robot's own time"),
        DeclareLaunchArgument(
            'planner', default_value='remove', choices=['remove', 'dwa'],
            description='remove: the RE-MOVE nodes (policy, monitor, language); dwa: the DWA '
                        'baseline in their place'),
        DeclareLaunchArgument(
            'scripted_operator', default_value='false', choices=['true', 'false'],
            description='With use_simulator:=true: also start the scripted operator, who '
                        "answers help requests from the scenario's ground truth; false: a "
                        'person answers them in the operator console'),
        DeclareLaunchArgument(
            'namespace', default_value='',
            description='Namespace of every node, e.g. a200_0000 for a Clearpath Husky; the '
                        'relative topic names (scan, odom, cmd_vel, goal_pose, remove/*) move '
                        'with it'),
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution(
                [FindPackageShare('remove_nav'), 'config', 'remove_nav.yaml']),
            description='Parameter file with one ros__parameters block per node name'),
        DeclareLaunchArgument(
            'cmd_vel_topic', default_value='cmd_vel',
            description='Velocity command topic (TwistStamped unless cmd_vel_stamped is '
                        'false), relative to the namespace'),
        DeclareLaunchArgument(
            'odom_topic', default_value='odom',
            description='nav_msgs/Odometry in frame odom, e.g. platform/odom/filtered'),
        DeclareLaunchArgument(
            'scan_topic', default_value='scan',
            description='sensor_msgs/LaserScan, e.g. sensors/lidar2d_0/scan'),
        DeclareLaunchArgument(
            'goal_topic', default_value='goal_pose',
            description='geometry_msgs/PoseStamped goals in odom; e.g. remove/goal_pose beside '
                        'Nav2, whose bt_navigator also takes goal_pose'),
        DeclareLaunchArgument(
            'log_level', default_value='info',
            choices=['debug', 'info', 'warn', 'error', 'fatal'],
            description='Logging level of every node'),
    ]
    stack = GroupAction([
        PushRosNamespace(LaunchConfiguration('namespace')),
        OpaqueFunction(function=_nodes),
    ])
    return LaunchDescription(arguments + [stack])
