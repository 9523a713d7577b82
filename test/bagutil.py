"""Write real rosbag2 files (sqlite3 or mcap) of a simulated drive, with rosbags."""

from remove_nav.bags.writer import header as _header
from remove_nav.bags.writer import odom_msg, scan_msg, T, twist_stamped, TYPESTORE
from remove_sim import HuskyWorld, load_scenario
from remove_sim.expert import GoalSeeker
from rosbags.rosbag2 import StoragePlugin, Writer

__all__ = ['_header', 'cmd_msg', 'odom_msg', 'scan_msg', 'T', 'TYPESTORE', 'write_drive_bag']


def cmd_msg(v, omega, seconds):
    """Return the TwistStamped the drive's commands are recorded as."""
    return twist_stamped(v, omega, seconds)


def write_drive_bag(path, scenario='tree', seconds=8.0, storage='sqlite3', topics=None,
                    wall_offset_s=1.7e9, wall_headers=False):
    """
    Drive the expert through ``scenario`` and record scan (10 Hz), odom and cmd_vel (20 Hz).

    Header stamps are in sim time, the bag's own stamps wall-clock (``wall_offset_s`` later),
    as with a simulator recorded by ``ros2 bag record``; with ``wall_headers`` the headers are
    wall-clock too, as on a real robot.
    """
    names = {'scan': 'scan', 'odom': 'odom', 'cmd_vel': 'cmd_vel'}
    names.update(topics or {})
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    world = HuskyWorld(load_scenario(scenario), seed=0)
    expert = GoalSeeker()
    with Writer(path, version=8, storage_plugin=plugin) as writer:
        conns = {
            'scan': writer.add_connection(names['scan'], 'sensor_msgs/msg/LaserScan',
                                          typestore=TYPESTORE),
            'odom': writer.add_connection(names['odom'], 'nav_msgs/msg/Odometry',
                                          typestore=TYPESTORE),
            'cmd_vel': writer.add_connection(names['cmd_vel'], 'geometry_msgs/msg/TwistStamped',
                                             typestore=TYPESTORE)}

        def write(kind, msg, t):
            raw = TYPESTORE.serialize_cdr(msg, conns[kind].msgtype)
            writer.write(conns[kind], int((t + wall_offset_s) * 1e9), raw)

        step = 0
        while world.time < seconds:
            t = world.time
            h = t + wall_offset_s if wall_headers else t
            write('odom', odom_msg(world.pose(), world.velocity(), h), t)
            if step % 2 == 0:
                write('scan', scan_msg(world.scan(), h), t + 0.001)
            v, omega = expert.command(world.pose(), world.goal)
            write('cmd_vel', cmd_msg(v, omega, h), t + 0.002)
            world.step(v, omega, 0.05)
            step += 1
    goal = world.goal
    world.close()
    return goal
