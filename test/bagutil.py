"""Write real rosbag2 files (sqlite3 or mcap) of a simulated drive, with rosbags."""

import math

from remove_sim import HuskyWorld, load_scenario
from remove_sim.expert import GoalSeeker
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types


def _stamp(seconds):
    sec = int(seconds)
    return T['builtin_interfaces/msg/Time'](sec=sec, nanosec=int((seconds - sec) * 1e9))


def _header(seconds, frame):
    return T['std_msgs/msg/Header'](stamp=_stamp(seconds), frame_id=frame)


def scan_msg(scan, seconds):
    import numpy as np
    return T['sensor_msgs/msg/LaserScan'](
        header=_header(seconds, 'base_link'), angle_min=scan.angle_min,
        angle_max=scan.angle_max, angle_increment=scan.angle_increment, time_increment=0.0,
        scan_time=0.1, range_min=scan.range_min, range_max=scan.range_max,
        ranges=np.asarray(scan.ranges, dtype=np.float32), intensities=np.array([], np.float32))


def odom_msg(pose, velocity, seconds):
    x, y, yaw = pose
    v3 = T['geometry_msgs/msg/Vector3']
    q = T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    point = T['geometry_msgs/msg/Point'](x=x, y=y, z=0.0)
    pose_msg = T['geometry_msgs/msg/Pose'](position=point, orientation=q)
    twist = T['geometry_msgs/msg/Twist'](linear=v3(x=velocity[0], y=0.0, z=0.0),
                                         angular=v3(x=0.0, y=0.0, z=velocity[1]))
    import numpy as np
    return T['nav_msgs/msg/Odometry'](
        header=_header(seconds, 'odom'), child_frame_id='base_link',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose_msg, covariance=np.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))


def cmd_msg(v, omega, seconds):
    v3 = T['geometry_msgs/msg/Vector3']
    return T['geometry_msgs/msg/TwistStamped'](
        header=_header(seconds, 'base_link'),
        twist=T['geometry_msgs/msg/Twist'](linear=v3(x=v, y=0.0, z=0.0),
                                           angular=v3(x=0.0, y=0.0, z=omega)))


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
