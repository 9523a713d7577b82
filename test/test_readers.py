"""`nodes.Readers`: the newest message of a topic, read when a node needs it, not on each one."""

from nav_msgs.msg import Odometry
import pytest
from rclpy.node import Node

from remove_nav import conversions
from remove_nav.nodes import Readers
from rosutil import executor_with, ros_context, spin_until

pytestmark = pytest.mark.ros


def odometry(x, stamp_s):
    return conversions.odometry_msg(x, 0.0, 0.0, 0.0, 0.0, stamp_s, 'odom', 'base_link')


@pytest.fixture
def context():
    with ros_context() as ctx:
        yield ctx


def test_the_newest_message_wins_and_stays_until_a_newer_one(context):
    owner = Node('owner', context=context)
    readers = Readers(owner)
    pose = readers.latest(Odometry, 'odom', 10, conversions.stamped_pose, before='none yet')
    base = Node('base', context=context)
    pub = base.create_publisher(Odometry, 'odom', 10)
    with executor_with(context, base) as executor:
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout_s=5)
        assert pose.get() == 'none yet'
        for k in range(5):
            pub.publish(odometry(float(k), 10.0 + k))
        assert spin_until(executor, lambda: pose.get() != 'none yet' and
                          pose.get()[1] == pytest.approx(14.0), timeout_s=5)
        assert pose.get()[0][0] == pytest.approx(4.0)
        spin_until(executor, lambda: False, timeout_s=0.2)
        assert pose.get()[0][0] == pytest.approx(4.0)        # nothing new: the same
        pub.publish(odometry(7.0, 20.0))
        assert spin_until(executor, lambda: pose.get()[0][0] == pytest.approx(7.0), timeout_s=5)
    readers.destroy()
    owner.destroy_node()


def test_the_owners_remapping_and_namespace_apply(context):
    # A Husky owner remaps odometry on the node (`-r policy:odom:=...` reaches only that node).
    owner = Node('owner', context=context, namespace='robot1',
                 cli_args=['--ros-args', '-r', 'odom:=platform/odom'])
    readers = Readers(owner)
    pose = readers.latest(Odometry, 'odom', 10, conversions.stamped_pose)
    base = Node('base', context=context)
    remapped = base.create_publisher(Odometry, '/robot1/platform/odom', 10)
    plain = base.create_publisher(Odometry, '/robot1/odom', 10)
    with executor_with(context, base) as executor:
        assert spin_until(executor, lambda: remapped.get_subscription_count() > 0, timeout_s=5)
        assert plain.get_subscription_count() == 0
        remapped.publish(odometry(3.0, 1.0))
        assert spin_until(executor, lambda: pose.get() is not None, timeout_s=5)
        assert pose.get()[0][0] == pytest.approx(3.0)
        # In the owner's namespace, and hidden from `ros2 node list` by its underscore.
        assert ('_owner_latest', '/robot1') in base.get_node_names_and_namespaces()
    readers.destroy()
    owner.destroy_node()


def test_a_launch_file_s_node_name_is_not_given_to_the_reader():
    # launch_ros names a node with a global `-r __node:=...`; the reader must not take it too.
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, args=['--ros-args', '-r', '__node:=front_policy'])
    try:
        owner = Node('policy', context=context)
        readers = Readers(owner)
        readers.latest(Odometry, 'odom', 10)
        names = [n for n, _ in owner.get_node_names_and_namespaces()]
        assert owner.get_name() == 'front_policy'
        assert names.count('front_policy') == 1 and '_front_policy_latest' in names
        readers.destroy()
        owner.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
