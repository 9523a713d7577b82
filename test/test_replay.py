"""remove-nav replay: the stack run offline over bags, from this robot and from others."""

import math
import sqlite3

from bagutil import odom_msg, T, TYPESTORE, write_drive_bag
import numpy as np
import pytest
from remove_nav.bags.reading import BagError
from remove_nav.bags.runlog import EXECUTING_FEEDBACK, WAITING_FOR_HELP
from remove_nav.commands.replay import main as replay_main
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.runners.replay import replay_bag, ReplaySettings
from remove_sim import HuskyWorld, load_scenario
from remove_sim.expert import GoalSeeker
from rosbags.rosbag2 import StoragePlugin, Writer
from test_report import write_live_bag

TREE_X, TREE_RADIUS = 7.0, 0.5


@pytest.fixture(scope='module')
def policy():
    return EnsemblePolicy.load_default()


@pytest.fixture(scope='module')
def drive_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('drive') / 'tree'
    goal = write_drive_bag(path, scenario='tree', seconds=8.0)
    return path, goal


@pytest.fixture(scope='module')
def drive_replay(drive_bag, policy):
    path, goal = drive_bag
    return replay_bag(path, goal=goal, policy=policy)


def test_it_asks_for_help_before_the_tree(drive_replay):
    log, times = drive_replay
    assert log.kind == 'replay' and log.clock.startswith('bag receive time')
    assert len(times) >= 1 and times[0] == log.help_requests[0].t
    first = log.help_requests[0]
    # Asked on the way, a good metre before the bark, not after touching it.
    assert 1.0 < first.pose[0] < TREE_X - TREE_RADIUS - 1.0
    # Epistemic uncertainty rose as the tree came into view, by far more than 10-fold.
    calm = np.median(log.epistemic[log.uncertainty_t < times[0] - 1.0])
    near = np.median(log.epistemic[(log.uncertainty_t >= times[0]) &
                                   (log.uncertainty_t < times[0] + 1.0)])
    assert near > 10 * calm and first.mean_after > 10 * first.mean_before
    assert first.costmap is not None and np.nanmax(first.costmap.values) >= 80
    assert any('control ticks at 20 Hz' in n for n in log.notes)


def test_ticks_are_the_control_rate_and_the_calibrated_monitor_is_used(drive_replay):
    from remove_nav.nodes.uncertainty_monitor import MonitorNodeConfig
    log, _ = drive_replay
    assert np.allclose(np.diff(log.uncertainty_t), 0.05)
    assert ReplaySettings.from_params().changepoint == MonitorNodeConfig().changepoint


def test_mcap_replays_the_same(tmp_path, drive_bag, drive_replay, policy):
    path = tmp_path / 'tree_mcap'
    goal = write_drive_bag(path, scenario='tree', seconds=8.0, storage='mcap')
    log, times = replay_bag(next(path.glob('*.mcap')), goal=goal, policy=policy)
    assert times == pytest.approx(drive_replay[1])


def write_foreign_bag(path, seconds=8.0, wall_offset_s=1.7e9):
    """
    Write a drive toward the tree as another robot records it.

    The scan is on ``front_laser/scan``, starts at angle 0 instead of -pi, alternates between
    720 and 480 beams, and reports nothing beyond 12 m; a diagnostics topic of a custom type
    has no definition in the bag (rosbag2 leaves an empty one); header stamps are sim time,
    the bag's wall-clock.
    """
    world = HuskyWorld(load_scenario('tree'), seed=0)
    expert = GoalSeeker()
    with Writer(path, version=8) as writer:
        scan_c = writer.add_connection('/front_laser/scan', 'sensor_msgs/msg/LaserScan',
                                       typestore=TYPESTORE)
        odom_c = writer.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=TYPESTORE)
        thing_c = writer.add_connection('/acme/diagnostics', 'acme_msgs/msg/Health',
                                        msgdef='', rihs01='RIHS01_' + '0' * 64)
        step = 0
        while world.time < seconds:
            t = world.time
            wall = int((t + wall_offset_s) * 1e9)
            writer.write(odom_c, wall, TYPESTORE.serialize_cdr(
                odom_msg(world.pose(), world.velocity(), t), odom_c.msgtype))
            if step % 2 == 0:
                scan = world.scan()
                beams = 720 if step % 4 == 0 else 480
                full = np.roll(scan.ranges, len(scan.ranges) // 2)   # beam 0 now points ahead
                ranges = full[np.linspace(0, len(full), beams, endpoint=False).astype(int)]
                ranges = np.where(ranges > 12.0, np.inf, ranges).astype(np.float32)
                stamp = T['builtin_interfaces/msg/Time'](sec=int(t),
                                                         nanosec=int((t % 1) * 1e9))
                writer.write(scan_c, wall + 1000, TYPESTORE.serialize_cdr(
                    T['sensor_msgs/msg/LaserScan'](
                        header=T['std_msgs/msg/Header'](stamp=stamp, frame_id='laser'),
                        angle_min=0.0, angle_max=2 * math.pi * (1 - 1 / beams),
                        angle_increment=2 * math.pi / beams, time_increment=0.0,
                        scan_time=0.1, range_min=0.05, range_max=12.0, ranges=ranges,
                        intensities=np.ones(beams, np.float32)), scan_c.msgtype))
                writer.write(thing_c, wall + 2000, b'\x00\x01\x00\x00\x07\x00\x00\x00')
            world.step(*expert.command(world.pose(), world.goal), 0.05)
            step += 1
    goal = world.goal
    world.close()
    # What rosbag2 (Jazzy) writes for a type it has no definition of: an empty encoding.
    db = sqlite3.connect(next(path.glob('*.db3')))
    db.execute("UPDATE message_definitions SET encoding = '', type_description_hash = '' "
               "WHERE topic_type = 'acme_msgs/msg/Health'")
    db.commit()
    db.close()
    return goal


def test_a_bag_from_another_robot_works_with_its_scan_topic(tmp_path, policy, drive_replay):
    path = tmp_path / 'foreign'
    goal = write_foreign_bag(path)
    with pytest.raises(BagError, match=r"no messages on 'lidar'.*--scan-topic.*"
                                       r'/front_laser/scan \(sensor_msgs/msg/LaserScan'):
        replay_bag(path, goal=goal, topics={'scan': 'lidar'}, policy=policy)
    log, times = replay_bag(path, goal=goal, topics={'scan': 'front_laser/scan'},
                            policy=policy)
    assert times, 'no help request'
    # The same place as with this robot's own scans, within half a metre.
    assert log.help_requests[0].pose[0] == pytest.approx(
        drive_replay[0].help_requests[0].pose[0], abs=0.5)
    assert any('acme/diagnostics (acme_msgs/msg/Health)' in n for n in log.notes)
    assert not any('scan(s) not used' in n for n in log.notes)


def test_a_namespaced_scan_is_found_without_the_option(tmp_path, policy):
    path = tmp_path / 'foreign'
    goal = write_foreign_bag(path)
    log, times = replay_bag(path, goal=goal, policy=policy)
    assert log.topics['scan'] == 'front_laser/scan' and times


def test_a_bag_without_a_scan_names_what_is_missing(tmp_path, capsys):
    path = tmp_path / 'odom_only'
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        c = writer.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=TYPESTORE)
        for i in range(10):
            writer.write(c, i * 50_000_000, TYPESTORE.serialize_cdr(
                odom_msg((0.0, 0.0, 0.0), (0.0, 0.0), i * 0.05), c.msgtype))
    with pytest.raises(BagError, match=r"no messages on 'scan'; pass its name with "
                                       r'--scan-topic\. Topics in the bag: /odom '
                                       r'\(nav_msgs/msg/Odometry, 10\)'):
        replay_bag(path)
    assert replay_main([str(path), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert "no messages on 'scan'" in err and 'Traceback' not in err


def test_a_truncated_bag_is_a_clear_error(tmp_path, drive_bag, capsys):
    source, _ = drive_bag
    path = tmp_path / 'cut'
    path.mkdir()
    (path / 'metadata.yaml').write_text((source / 'metadata.yaml').read_text())
    db3 = next(source.glob('*.db3'))
    (path / db3.name).write_bytes(db3.read_bytes()[:len(db3.read_bytes()) // 2])
    with pytest.raises(BagError, match='truncated or corrupt'):
        replay_bag(path)
    assert replay_main([str(path), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert 'truncated or corrupt' in err and str(path) in err and 'Traceback' not in err


def test_a_recorded_run_s_answers_reach_the_loop_when_they_reached_the_robot(tmp_path, policy):
    path = tmp_path / 'live'
    write_live_bag(path)
    log, times = replay_bag(path, policy=policy)
    assert log.clock.startswith('sim time') and log.goal == (14.0, 0.0)
    assert [r.t for r in log.recorded_help_requests] == pytest.approx([3.5])
    assert any('action sequence(s) reached the loop' in n for n in log.notes)
    # The recorded operator's steps were taken when the live policy got them ...
    executing = [t0 for t0, _, m in log.mode_spans() if m == EXECUTING_FEEDBACK]
    assert executing and executing[0] == pytest.approx(log.action_sequences[0].t, abs=0.06)
    helped = [(t0, t1) for t0, t1, m in log.mode_spans()
              if m in (WAITING_FOR_HELP, EXECUTING_FEEDBACK)]

    def inside(t):
        return any(t0 + 1e-6 < t < t1 - 1e-6 for t0, t1 in helped)
    # ... and, as live, neither the policy nor the detector ran while someone else drove.
    assert log.uncertainty_t.size and not any(inside(t) for t in log.uncertainty_t)
    assert not any(inside(t) for t in log.changepoint_t)
    assert not any(inside(t) for t in times)


def test_the_command_writes_the_report(drive_bag, tmp_path, capsys):
    path, goal = drive_bag
    out = tmp_path / 'report'
    assert replay_main([str(path), '--out', str(out), '--goal', str(goal[0]), str(goal[1]),
                        '--scenario', 'tree']) == 0
    printed = capsys.readouterr().out
    assert 'would have asked for help' in printed and str(out / 'report.md') in printed
    text = (out / 'report.md').read_text()
    assert 'replay report' in text and '### 1. At' in text
    assert (out / 'map.png').stat().st_size > 10_000 and (out / 'costmap_1.png').is_file()


@pytest.mark.ros
def test_publish_plays_the_inputs_under_the_stack_names(tmp_path):
    import threading

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
    from sensor_msgs.msg import LaserScan

    from remove_nav.bags.player import play_bag
    from rosutil import executor_with, ros_context, spin_until

    path = tmp_path / 'foreign'
    write_foreign_bag(path, seconds=2.0)
    got = {'scan': [], 'odom': [], 'goal': []}
    with ros_context() as context:
        node = rclpy.create_node('listener', context=context)
        node.create_subscription(LaserScan, 'scan', lambda m: got['scan'].append(len(m.ranges)),
                                 qos_profile_sensor_data)
        node.create_subscription(Odometry, 'odom', lambda m: got['odom'].append(m), 50)
        node.create_subscription(
            PoseStamped, 'goal_pose', lambda m: got['goal'].append(m.pose.position.x),
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        with executor_with(context, node) as executor:
            result = {}
            player = threading.Thread(target=lambda: result.update(play_bag(
                path, rate=4.0, topics={'scan': 'front_laser/scan'}, goal=(14.0, 0.0),
                context=context, wait_s=3.0, log=lambda text: None)))
            player.start()
            spin_until(executor, lambda: not player.is_alive(), 20.0)
            spin_until(executor, lambda: len(got['odom']) >= result.get('odom', 1), 2.0)
            player.join(5.0)
    from remove_nav.bags.reading import topic_counts
    counts = topic_counts(path)
    clock = result.pop('/clock')
    assert result == {'scan': counts['/front_laser/scan'][1], 'odom': counts['/odom'][1]}
    assert clock >= 2 * 40 * 0.95, 'no /clock in the bag: one from its receive times, 40 Hz'
    # Best effort may drop a scan; the beam counts vary as recorded.
    assert len(got['scan']) >= 0.75 * result['scan'] and set(got['scan']) == {720, 480}
    assert len(got['odom']) == result['odom'] and got['goal'] == [14.0]


@pytest.mark.ros
def test_a_real_robot_s_bag_drives_a_live_costmap_builder(tmp_path):
    """Wall-clock stamps and no /clock: the replay's /clock makes the scans fresh, as live."""
    import threading

    from rclpy.parameter import Parameter

    from remove_nav.nodes.costmap_builder import CostmapBuilderNode
    from remove_nav.bags.player import play_bag
    from rosutil import executor_with, ros_context, spin_until

    path = tmp_path / 'robot'
    goal = write_drive_bag(path, seconds=3.0, storage='mcap', wall_headers=True)
    with ros_context() as context:
        builder = CostmapBuilderNode(context=context, parameter_overrides=[
            Parameter('use_sim_time', value=True)])
        with executor_with(context, builder) as executor:
            result = {}
            player = threading.Thread(target=lambda: result.update(play_bag(
                path, rate=2.0, goal=goal, context=context, wait_s=3.0,
                log=lambda text: None)))
            player.start()
            spin_until(executor, lambda: not player.is_alive(), 30.0)
            spin_until(executor, lambda: False, 0.5)
            player.join(5.0)
            maps = builder.maps_published
    assert result['/clock'] >= 3 * 40 * 0.95 and result['scan'] >= 30
    assert maps >= 0.8 * result['scan'], (maps, result)


@pytest.mark.ros
def test_publish_keeps_a_husky_s_namespaced_tf(tmp_path):
    from rosbags.rosbag2 import Writer

    from bagutil import odom_msg, scan_msg, TYPESTORE
    from remove_nav.bags.recorder import message_class
    from remove_nav.bags.player import play_bag
    from remove_sim import HuskyWorld, load_scenario
    from rosutil import ros_context

    TFMessage = message_class('tf2_msgs/msg/TFMessage')

    path = tmp_path / 'husky'
    with HuskyWorld(load_scenario('tree'), seed=0) as world, \
            Writer(path, version=8) as writer:
        scan_c = writer.add_connection('/a200_0000/sensors/lidar2d_0/scan',
                                       'sensor_msgs/msg/LaserScan', typestore=TYPESTORE)
        odom_c = writer.add_connection('/a200_0000/platform/odom/filtered',
                                       'nav_msgs/msg/Odometry', typestore=TYPESTORE)
        tf_c = writer.add_connection('/a200_0000/tf', 'tf2_msgs/msg/TFMessage',
                                     typestore=TYPESTORE)
        for k in range(5):
            t = 1.7e9 + 0.1 * k
            writer.write(odom_c, int(t * 1e9), TYPESTORE.serialize_cdr(
                odom_msg(world.pose(), world.velocity(), t), odom_c.msgtype))
            writer.write(scan_c, int(t * 1e9) + 1000, TYPESTORE.serialize_cdr(
                scan_msg(world.scan(), t), scan_c.msgtype))
            writer.write(tf_c, int(t * 1e9) + 2000, TYPESTORE.serialize_cdr(
                TYPESTORE.types['tf2_msgs/msg/TFMessage'](transforms=[]), tf_c.msgtype))
    said = []
    with ros_context() as context:
        result = play_bag(path, rate=1.0, goal=(10.0, 0.0), context=context, wait_s=0.5,
                          topics={'scan': 'a200_0000/sensors/lidar2d_0/scan',
                                  'odom': 'a200_0000/platform/odom/filtered'},
                          log=said.append)
    assert result.get('scan') == 5 and result.get('odom') == 5
    if TFMessage is None:
        # The ros-jazzy wheels here have no tf2_msgs: it is kept, and says why it cannot go.
        assert any(line.startswith('skipping /a200_0000/tf: type tf2_msgs/msg/TFMessage')
                   for line in said), said
    else:
        assert result.get('/a200_0000/tf') == 5
