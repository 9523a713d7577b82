"""
A laser blind within 0.9 m of the robot: only the cost map's memory stops it at a wall.

The laser is blind within 0.9 m of the robot's centre (a Velodyne's ``min_range``). In the
PyBullet world, under the RE-MOVE loop, the operator's guarded steps turn the robot towards a
wall it drove past, then tell it to drive on. The wall is 0.7 m ahead, inside what the laser
cannot see: only the cost map's memory of it stops the robot.
"""

import pytest
from remove_nav.core.costmap import CostmapBuilder
from remove_nav.core.loop import HuskyEmbodiment, LoopConfig, RemoveLoop
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.core.protocol import Mode
from remove_sim import HuskyWorld, load_scenario
from stepping import sensed_layer
import yaml

STEPS = [{'action': 'forward', 'amount': 1.5}, {'action': 'turn_left', 'amount': 90.0},
         {'action': 'forward', 'amount': 1.0}]


def wall_beside(tmp_path, face_y):
    """Build a 2 m wall along the path, its face ``face_y`` to the left; a laser blind to 0.9 m."""
    data = {'name': 'wall_beside', 'time_limit_s': 60,
            'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0}, 'goal': {'x': 30.0, 'y': 0.0},
            'lidar': {'beams': 720, 'fov_deg': 360, 'range_min': 0.9, 'range_max': 30.0,
                      'height': 0.5, 'rate_hz': 10, 'noise_std': 0.0, 'drop_close': True},
            'obstacles': [{'name': 'wall', 'shape': 'box', 'x': 1.5, 'y': face_y + 0.1,
                           'size': [2.0, 0.2, 1.0], 'kind': 'solid'}]}
    path = tmp_path / 'wall_beside.yaml'
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def carry_out(scenario, remember=True):
    """Carry out the steps at 20 Hz with a 10 Hz scan; return how it ended."""
    config = LoopConfig()
    loop = RemoveLoop(HuskyEmbodiment(EnsemblePolicy.load_default(), config), config)
    builder = CostmapBuilder(loop.body.costmap)
    with HuskyWorld(scenario, seed=None) as world:
        loop.set_goal(world.goal, 0.0)
        loop.on_sequence(STEPS, 0.0, 'forward 1.5 m, turn left, forward 1 m')
        layer = None
        for k in range(1200):
            t = world.time
            if k % 2 == 0:
                if not remember:          # the scan alone, as a map without memory has it
                    builder = CostmapBuilder(loop.body.costmap)
                layer = sensed_layer(world, builder)
            tick = loop.step(t, world.pose(), t, layer, t)
            if tick.mode != Mode.EXECUTING_FEEDBACK:
                return '; '.join(tr.reason for tr in tick.transitions)
            world.step(*(tick.command or (0.0, 0.0)), 0.05)
            if world.collided:
                return 'collided'
    return 'time limit'


@pytest.mark.parametrize('face_y', [0.7, 0.75])
def test_a_wall_in_the_blind_zone_still_stops_the_steps(tmp_path, face_y):
    ended = carry_out(wall_beside(tmp_path, face_y))
    assert ended == 'emergency stop: obstacle in the way of the steps'


@pytest.mark.parametrize('face_y', [0.7, 0.75])
def test_from_the_scan_alone_the_robot_would_drive_into_it(tmp_path, face_y):
    # What the memory is for: the same steps on maps of one scan each.
    assert carry_out(wall_beside(tmp_path, face_y), remember=False) == 'collided'
