"""The run report: a RunLog read from a real bag of a RE-MOVE run, and the files it writes."""

import json
import math

from bagutil import _header, odom_msg, T, TYPESTORE
import numpy as np
import pytest
from remove_nav.bags.reading import BagError, REMOVE_TOPICS
from remove_nav.bags.report import format_steps, write_report
from remove_nav.bags.runlog import (EXECUTING_FEEDBACK, GOAL_REACHED, NAVIGATING, RunLog,
                                    WAITING_FOR_HELP)
from remove_nav.core.costmap import costmap_to_occupancy_values, CostmapConfig
from rosbags.rosbag2 import StoragePlugin, Writer

TREE = (7.0, 0.0, 0.5)
INSTRUCTION = 'go around the tree on the left: turn left 45 degrees, then forward 3 m'
STEPS = [{'action': 'turn_left', 'amount': 45.0}, {'action': 'forward', 'amount': 3.0},
         {'action': 'turn_right', 'amount': None}]
HELP_AT = 3.5
SAW = 'Something 1.4 m ahead, from 0.3 m right to 0.5 m left.'
SAW_VIEW = {'frame': 'base_link', 'obstacles': [
    {'distance': 1.4, 'left': 0.5, 'right': -0.3, 'out_of_view': []}], 'gaps': [],
    'ends': {'ahead': 1.53, 'left': 2.03, 'right': 2.03}, 'min_gap': 0.88, 'blocked': None}


def _path(t):
    """Return (x, y, yaw, mode) at sim time t [s] of a scripted run of the tree scenario."""
    if t < 0.2:
        return 0.0, 0.0, 0.0, 'IDLE'
    if t < HELP_AT:
        return 0.8 * (t - 0.2), 0.0, 0.0, NAVIGATING
    x_help = 0.8 * (HELP_AT - 0.2)
    if t < 5.5:
        return x_help, 0.0, 0.0, WAITING_FOR_HELP
    if t < 11.0:
        s = (t - 5.5) / 5.5
        x = x_help + s * (9.5 - x_help)
        y = 1.3 * math.sin(math.pi * s)
        return x, y, math.atan2(1.3 * math.pi * math.cos(math.pi * s), 9.5 - x_help), \
            EXECUTING_FEEDBACK
    if t < 16.0:
        return min(9.5 + 0.8 * (t - 11.0), 13.6), 0.0, 0.0, NAVIGATING
    return 13.6, 0.0, 0.0, GOAL_REACHED


def _ranges(x, y, yaw, beams=360):
    angles = yaw - math.pi + np.arange(beams) * (2 * math.pi / beams)
    cx, cy, r = TREE
    dx, dy = np.cos(angles), np.sin(angles)
    ox, oy = x - cx, y - cy
    b = ox * dx + oy * dy
    disc = b * b - (ox * ox + oy * oy - r * r)
    hit = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    return np.where(hit > 0, hit, np.inf).astype(np.float32)


def _string(payload):
    data = payload if isinstance(payload, str) else json.dumps(payload)
    return T['std_msgs/msg/String'](data=data)


def _vector(t, x, y, z):
    v3 = T['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))
    return T['geometry_msgs/msg/Vector3Stamped'](header=_header(t, 'base_link'), vector=v3)


def write_live_bag(path, storage='sqlite3', seconds=17.0, wall_offset_s=1.7e9, speedup=2.0):
    """
    Record a scripted RE-MOVE run of the tree scenario as the live demo does.

    Every topic of a live run; header and JSON stamps in sim time, the bag's own stamps
    wall-clock, the sim running ``speedup`` times faster than the wall clock.
    """
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    # A 4 m map (cells of 0.125 m), so the tree 3.5 m ahead is on it when the robot asks: the
    # report reads the geometry from the messages, whatever the policy's.
    cfg = CostmapConfig(resolution=0.125)
    L, res = cfg.size_cells, cfg.resolution
    with Writer(path, version=8, storage_plugin=plugin) as writer:
        conns = {topic: writer.add_connection(topic if topic.startswith('/') else '/' + topic,
                                              msgtype, typestore=TYPESTORE)
                 for topic, msgtype in REMOVE_TOPICS.items()}

        def write(topic, msg, t, delay=0.0):
            c = conns[topic]
            writer.write(c, int((wall_offset_s + (t + delay) / speedup) * 1e9),
                         TYPESTORE.serialize_cdr(msg, c.msgtype))

        def state(mode, t, reason):
            write('remove/state', _string({'schema': 'remove/state/v1', 'mode': mode,
                                           'since': t, 'reason': reason}), t, 0.001)

        goal = T['geometry_msgs/msg/Pose'](
            position=T['geometry_msgs/msg/Point'](x=14.0, y=0.0, z=0.0),
            orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
        write('goal_pose', T['geometry_msgs/msg/PoseStamped'](header=_header(0.0, 'odom'),
                                                              pose=goal), 0.0)
        mode = None
        for step in range(int(seconds * 20)):
            t = step * 0.05
            x, y, yaw, now = _path(t)
            if now != mode:
                state(now, t, {'IDLE': 'no goal yet', NAVIGATING: 'new goal',
                               WAITING_FOR_HELP: 'uncertainty rose',
                               EXECUTING_FEEDBACK: '3 operator step(s)',
                               GOAL_REACHED: 'within 0.40 m of the goal'}[now])
                mode = now
            write('/clock', T['rosgraph_msgs/msg/Clock'](clock=_header(t, '').stamp), t)
            write('odom', odom_msg((x, y, yaw), (0.8, 0.0), t), t, 0.0005)
            if step % 2 == 0:
                ranges = _ranges(x, y, yaw)
                write('scan', T['sensor_msgs/msg/LaserScan'](
                    header=_header(t, 'base_link'), angle_min=-math.pi,
                    angle_max=math.pi - 2 * math.pi / 360, angle_increment=2 * math.pi / 360,
                    time_increment=0.0, scan_time=0.1, range_min=0.1, range_max=30.0,
                    ranges=ranges, intensities=np.array([], np.float32)), t, 0.001)
                grid = np.full((L, L), 0.05 * math.hypot(14.0 - x, y), np.float32)
                cx, cy = math.cos(yaw) * (TREE[0] - x) + math.sin(yaw) * (TREE[1] - y), \
                    -math.sin(yaw) * (TREE[0] - x) + math.cos(yaw) * (TREE[1] - y)
                cols = (np.arange(L) + 0.5 - L / 2) * res
                near = np.hypot(cols[None, :] - cx, cols[:, None] - cy) < TREE[2] + 0.35
                grid[near] = 10.0
                write('remove/costmap', T['nav_msgs/msg/OccupancyGrid'](
                    header=_header(t, 'base_link'), info=T['nav_msgs/msg/MapMetaData'](
                        map_load_time=_header(t, '').stamp, resolution=res, width=L,
                        height=L, origin=T['geometry_msgs/msg/Pose'](
                            position=T['geometry_msgs/msg/Point'](x=-L / 2 * res,
                                                                  y=-L / 2 * res, z=0.0),
                            orientation=T['geometry_msgs/msg/Quaternion'](
                                x=0.0, y=0.0, z=0.0, w=1.0))),
                    data=costmap_to_occupancy_values(grid, cfg)), t, 0.002)
            if now == NAVIGATING:
                epistemic = 0.9 if 3.2 <= t < HELP_AT else 0.004 + 0.001 * math.sin(t)
                write('remove/uncertainty', _vector(t, epistemic, 0.3, 0.3 + epistemic), t,
                      0.003)
                write('remove/changepoint', _vector(t, 0.95 if 3.25 <= t < HELP_AT else 0.01,
                                                    0.004, epistemic), t, 0.004)
            write('cmd_vel', T['geometry_msgs/msg/TwistStamped'](
                header=_header(t, 'base_link'), twist=T['geometry_msgs/msg/Twist'](
                    linear=T['geometry_msgs/msg/Vector3'](x=0.8, y=0.0, z=0.0),
                    angular=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0))), t, 0.005)
            if step % 4 == 0:
                write('remove/sim/status', _string({
                    'schema': 'remove/sim/status/v1', 'scenario': 'tree', 'time': t,
                    'pose': {'x': x, 'y': y, 'yaw': yaw}, 'goal': {'x': 14.0, 'y': 0.0},
                    'distance_to_goal': math.hypot(14.0 - x, y), 'distance_travelled': x,
                    'collided': False, 'collided_with': '', 'timed_out': False,
                    'goal_reached': now == GOAL_REACHED}), t, 0.006)
            if abs(t - HELP_AT) < 1e-6:
                request = {'schema': 'remove/help_request/v2', 'stamp': t,
                           'reason': 'uncertainty rose', 'epistemic': 0.9,
                           'changepoint_probability': 0.95, 'mean_before': 0.004,
                           'mean_after': 0.9, 'ratio': 225.0,
                           'pose': {'x': x, 'y': y, 'yaw': yaw},
                           'message': 'I am not sure how to go on: my uncertainty jumped '
                                      '225-fold, so I stopped. What should I do?',
                           'description': SAW, 'view': SAW_VIEW}
                write('remove/help_request', _string(request), t, 0.004)
            if abs(t - 8.5) < 1e-6:  # the policy's periodic re-publication, to be ignored
                write('remove/help_request', _string(dict(request, republished=True,
                                                          origin='policy')), t)
            if abs(t - 5.0) < 1e-6:
                write('remove/instruction', _string(INSTRUCTION), t)
                write('remove/instruction', _string('{not json'), t, 0.001)
            if abs(t - 5.5) < 1e-6:
                write('remove/feedback', _string({
                    'schema': 'remove/feedback/v1', 'stamp': t, 'status': 'accepted',
                    'instruction': INSTRUCTION, 'message': 'Doing it.', 'steps': STEPS}), t)
                write('remove/action_sequence', _string({
                    'schema': 'remove/action_sequence/v1', 'stamp': t, 'command': 'execute',
                    'steps': STEPS, 'source': 'parser', 'instruction': INSTRUCTION}), t,
                    0.0005)
                write('remove/feedback', _string('[1, 2]'), t, 0.001)


@pytest.fixture(scope='module')
def live_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('run') / 'bag'
    write_live_bag(path)
    return path


@pytest.fixture(scope='module')
def live_log(live_bag):
    return RunLog.from_bag(live_bag)


def test_the_log_holds_the_run(live_log):
    log = live_log
    assert log.clock.startswith('sim time')
    assert log.outcome == 'goal reached' and log.scenario == 'tree'
    # Sim time (the bag's own stamps run at half that pace): the goal at 16 s of sim time.
    assert log.duration == pytest.approx(16.0, abs=0.1)
    assert log.goal == (14.0, 0.0)
    xy = np.array([_path(0.05 * i)[:2] for i in range(321)])
    assert log.path_length == pytest.approx(np.hypot(*np.diff(xy, axis=0).T).sum(), rel=1e-3)
    assert log.path_length > 14.0 and log.straight_line == pytest.approx(14.0)
    # One request; its republished copy is ignored.
    assert len(log.help_requests) == 1
    request = log.help_requests[0]
    assert request.t == pytest.approx(HELP_AT) and request.mean_after == 0.9
    assert request.pose[0] == pytest.approx(2.64)
    assert request.costmap is not None and request.costmap.values.shape == (65, 65)
    # The tree's inflated outline, 3.5 m ahead, is on the cost map of the request.
    assert np.nanmax(request.costmap.values[32, 50:]) > 80
    assert [i.text for i in log.instructions] == [INSTRUCTION, '{not json']
    assert log.action_sequences[0].steps == STEPS
    assert [f.status for f in log.feedback] == ['accepted']
    assert any('remove/feedback' in n and 'ignored' in n for n in log.notes)
    modes = [m for _, m, _ in log.mode_changes]
    assert modes == ['IDLE', NAVIGATING, WAITING_FOR_HELP, EXECUTING_FEEDBACK, NAVIGATING,
                     GOAL_REACHED]
    assert log.mode_at(4.0) == WAITING_FOR_HELP and log.mode_at(7.0) == EXECUTING_FEEDBACK
    assert set(log.modes) >= {NAVIGATING, WAITING_FOR_HELP, EXECUTING_FEEDBACK}
    assert log.epistemic.max() == pytest.approx(0.9) and len(log.changepoint_t) > 100
    assert len(log.scan_points) > 100


def test_the_report_tells_the_story(live_log, tmp_path):
    from remove_sim.scenario import load_scenario
    paths = write_report(live_log, tmp_path / 'out', scenario=load_scenario('tree'))
    text = paths['report'].read_text()
    assert 'goal reached' in text and '1. At 3.5 s' in text
    assert 'from 0.004 to 0.9 nats (225-fold)' in text
    assert INSTRUCTION in text
    assert 'turn_left 45°, forward 3 m, turn_right (default amount)' in text
    assert 'by the parser' in text
    for name in ('map.png', 'uncertainty.png', 'costmap_1.png'):
        assert f']({name})' in text
    for key in ('map', 'uncertainty', 'costmap_1'):
        _assert_real_image(paths[key])
    summary = json.loads(paths['summary'].read_text())
    assert summary['outcome'] == 'goal reached'
    assert summary['help_requests'][0]['instructions'][0] == INSTRUCTION
    assert summary['help_requests'][0]['steps'] == [STEPS]
    # What the robot said it saw, with the request, in both.
    assert f'**What it saw:** {SAW}' in text
    assert summary['help_requests'][0]['description'] == SAW
    assert summary['help_requests'][0]['view'] == SAW_VIEW


def _assert_real_image(path):
    import matplotlib.image
    image = matplotlib.image.imread(path)
    h, w = image.shape[:2]
    assert h > 300 and w > 500
    # Non-trivial: many distinct colours, not a blank canvas.
    colours = np.unique((image[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 50


def test_a_bag_without_run_topics_is_refused_by_name(tmp_path):
    path = tmp_path / 'other'
    with Writer(path, version=8) as writer:
        c = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=TYPESTORE)
        writer.write(c, 1, TYPESTORE.serialize_cdr(T['std_msgs/msg/String'](data='hi'),
                                                   c.msgtype))
    with pytest.raises(BagError, match=r'none of the topics.*remove/state.*/chatter'):
        RunLog.from_bag(path)


def test_a_run_without_state_or_scenario_still_reports(tmp_path):
    path = tmp_path / 'bare'
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        c = writer.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=TYPESTORE)
        for i in range(50):
            writer.write(c, int(1e9 + i * 1e8), TYPESTORE.serialize_cdr(
                odom_msg((0.1 * i, 0.0, 0.0), (1.0, 0.0), i * 0.1), c.msgtype))
    log = RunLog.from_bag(path)
    assert log.clock.startswith('bag receive time') and log.outcome == 'unknown'
    assert log.duration == pytest.approx(4.9) and log.path_length == pytest.approx(4.9)
    paths = write_report(log, tmp_path / 'out')
    text = paths['report'].read_text()
    assert 'did not ask for help' in text and 'no messages on remove/state' in text
    _assert_real_image(paths['map'])
    assert 'costmap_1' not in paths


def test_steps_read_in_units():
    assert format_steps([{'action': 'forward', 'amount': 2}, {'action': 'stop', 'amount': 1.5},
                         {'action': 'up', 'amount': 3}]) == 'forward 2 m, stop 1.5 s, up 3 cells'
    assert format_steps([]) == '(no steps)'
