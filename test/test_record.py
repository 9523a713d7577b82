"""BagRecorder: messages published on a real (private) ROS graph end up in a readable rosbag2."""

import json
import time

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile

from remove_nav.bags.reading import read_messages, REMOVE_TOPICS, topic_counts
from remove_nav.bags.recorder import BagRecorder
from remove_nav.commands.record import main as record_main
from rosutil import executor_with, ros_context, spin_until

pytestmark = pytest.mark.ros


def test_record_writes_mcap_by_default_as_ros2_bag_does_in_jazzy():
    from remove_nav.commands import record
    assert record.build_parser().parse_args(['--out', 'x']).storage == 'mcap'
    assert record.DEFAULT_STORAGE == 'mcap'


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_recorder_writes_what_was_published(tmp_path, storage):
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    bag = tmp_path / 'bag'
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    started = time.time_ns()
    with ros_context() as context:
        talker = rclpy.create_node('talker', context=context)
        recorder_node = rclpy.create_node('recorder', context=context)
        with executor_with(context, talker, recorder_node) as executor:
            # Published before the recorder exists: only a latched subscription gets it.
            state_pub = talker.create_publisher(String, 'remove/state', latched)
            state_pub.publish(String(data=json.dumps({'schema': 'remove/state/v1',
                                                      'mode': 'NAVIGATING'})))
            odom_pub = talker.create_publisher(Odometry, 'odom', 10)
            recorder = BagRecorder(recorder_node, bag, {'remove/state': 'std_msgs/msg/String',
                                                        'odom': 'nav_msgs/msg/Odometry',
                                                        'later': None}, storage=storage)
            assert recorder.pending == ['/later']
            assert spin_until(executor, lambda: odom_pub.get_subscription_count() > 0, 5.0)
            for i in range(5):
                msg = Odometry()
                msg.header.frame_id = 'odom'
                msg.pose.pose.position.x = float(i)
                odom_pub.publish(msg)
            # A topic that appears after the recorder started is picked up from the graph.
            later_pub = talker.create_publisher(String, 'later', 10)
            assert spin_until(executor, lambda: not recorder.pending, 5.0)
            assert spin_until(executor, lambda: later_pub.get_subscription_count() > 0, 5.0)
            for text in ('a', 'b', 'c'):
                later_pub.publish(String(data=text))
            assert spin_until(executor, lambda: recorder.counts == {
                '/later': 3, '/odom': 5, '/remove/state': 1}, 10.0), recorder.counts
            counts = recorder.close()
    assert counts == {'/later': 3, '/odom': 5, '/remove/state': 1}
    assert next(bag.glob('*.db3' if storage == 'sqlite3' else '*.mcap')).is_file()
    assert topic_counts(bag) == {'/later': ('std_msgs/msg/String', 3),
                                 '/odom': ('nav_msgs/msg/Odometry', 5),
                                 '/remove/state': ('std_msgs/msg/String', 1)}
    messages = list(read_messages(bag, ['odom', 'later', 'remove/state']))
    assert [m.pose.pose.position.x for t, _, m in messages if t == 'odom'] == [0, 1, 2, 3, 4]
    # Each topic's offered QoS in the metadata, as ros2 bag record keeps it.
    import yaml
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    # Format 8 keeps them as a YAML string; the graph reports neither history nor depth.
    offered = {t['topic_metadata']['name']: yaml.safe_load(t['topic_metadata']
                                                           ['offered_qos_profiles'])
               for t in info['topics_with_message_count']}
    state_qos = offered['/remove/state'][0]
    assert state_qos['durability'] == 1 and state_qos['reliability'] == 1   # latched, reliable
    assert offered['/odom'][0]['durability'] == 2 and offered['/odom'][0]['reliability'] == 1
    assert [m.data for t, _, m in messages if t == 'later'] == ['a', 'b', 'c']
    state = next(m for t, _, m in messages if t == 'remove/state')
    assert json.loads(state.data)['mode'] == 'NAVIGATING'
    # Receive stamps are the wall clock, in order.
    stamps = [s for _, s, _ in messages]
    assert stamps == sorted(stamps) and started <= stamps[0] <= time.time_ns()


def test_recorder_on_a_multithreaded_executor_spinning_in_another_thread(tmp_path):
    # The demo's set-up: callbacks on executor threads, close() while the executor spins.
    import threading

    from rclpy.executors import MultiThreadedExecutor
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String

    bag = tmp_path / 'bag'
    with ros_context() as context:
        talker = rclpy.create_node('talker', context=context)
        recorder_node = rclpy.create_node('recorder', context=context)
        recorder = BagRecorder(recorder_node, bag, None, storage='sqlite3')
        scan_pub = talker.create_publisher(LaserScan, 'scan', 10)
        text_pub = talker.create_publisher(String, 'remove/instruction', 10)
        executor = MultiThreadedExecutor(num_threads=4, context=context)
        executor.add_node(talker)
        executor.add_node(recorder_node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        try:
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline and not (
                    scan_pub.get_subscription_count() and text_pub.get_subscription_count()):
                time.sleep(0.01)
            for i in range(20):
                scan_pub.publish(LaserScan(ranges=[float(i)] * 8))
                text_pub.publish(String(data=f'go {i}'))
            deadline = time.monotonic() + 5.0

            def short():
                counts = recorder.counts
                return counts['/scan'] < 20 or counts['/remove/instruction'] < 20

            while time.monotonic() < deadline and short():
                time.sleep(0.01)
            counts = recorder.close()
            assert spinner.is_alive(), 'a recorder callback killed the executor'
        finally:
            executor.shutdown()
            spinner.join(5.0)
            talker.destroy_node()
            recorder_node.destroy_node()
    # Every stack topic is in the bag, those published with their messages.
    assert counts['/scan'] == 20 and counts['/remove/instruction'] == 20
    assert set(counts) == {('/' + t).replace('//', '/') for t in REMOVE_TOPICS}
    ranges = [m.ranges[0] for t, _, m in read_messages(bag, ['scan'])]
    assert ranges == list(range(20))


def test_recorder_refuses_an_existing_folder_and_unknown_types(tmp_path):
    with ros_context() as context:
        node = rclpy.create_node('recorder', context=context)
        try:
            with pytest.raises(FileExistsError, match='exists'):
                BagRecorder(node, tmp_path, {'odom': 'nav_msgs/msg/Odometry'})
            with pytest.raises(ValueError, match="'acme_msgs/msg/Thing' is not installed"):
                BagRecorder(node, tmp_path / 'bag', {'thing': 'acme_msgs/msg/Thing'})
            with pytest.raises(ValueError, match='storage must be one of'):
                BagRecorder(node, tmp_path / 'bag2', storage='rosbag1')
        finally:
            node.destroy_node()


def test_record_command_refuses_an_existing_folder(tmp_path, capsys):
    assert record_main(['--out', str(tmp_path), '--duration', '0.1']) == 2
    assert 'exists' in capsys.readouterr().err
