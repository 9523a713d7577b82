"""
Expert demonstrations from the simulator (PAPER.md section 1).

The scripted expert drives the simulated Husky in obstacle-free training worlds to random goals
up to 20 m away. Its smooth ``(v, omega)`` is snapped to the discrete action set, and the
snapped action is what the robot executes, so the recorded states are the ones a policy over
those actions visits. The file format is :class:`remove_nav.core.demonstrations.Demonstrations`.
"""

import math
from typing import Callable, Optional

import numpy as np

from remove_nav.core.actions import ActionSet
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.demonstrations import Demonstrations, DRIVING_ACTIONS, snap_to_action
from remove_nav.core.loop import CONTROL_HZ
from remove_sim.expert import GoalSeeker
from remove_sim.scenario import Scenario
from remove_sim.world import HuskyWorld


def drive_episode(world: HuskyWorld, expert: GoalSeeker, action_set: ActionSet,
                  builder: CostmapBuilder, control_hz: float):
    """
    Run the expert, snapped to the action set, until goal, collision or time limit.

    :return: list of per-step records (costmap, goal distance, pose, goal, action, time).
    """
    dt = 1.0 / control_hz
    goal = world.goal
    records = []
    while not (world.goal_reached or world.collided or world.timed_out):
        scan = world.scan()
        pose = world.pose()
        grid = builder.update(scan.ranges, scan.angle_min, scan.angle_increment,
                              scan.range_min, scan.range_max, robot_pose=pose, goal=goal)
        index = snap_to_action(*expert.command(pose, goal), action_set, DRIVING_ACTIONS)
        records.append((grid.astype(np.float16), math.hypot(goal[0] - pose[0], goal[1] - pose[1]),
                        pose, goal, index, world.time))
        action = action_set.actions[index]
        world.step(action.v, action.omega, dt)
    return records


def collect(scenario: Scenario, action_set: ActionSet, episodes: int, seed: int = 0,
            costmap: CostmapConfig = CostmapConfig(), control_hz: float = CONTROL_HZ,
            progress: Optional[Callable[[int, bool, int], None]] = None) -> Demonstrations:
    """
    Collect ``episodes`` expert episodes in ``scenario`` (randomised with seeds ``seed + i``).

    :param progress: called after each episode with ``(episode, succeeded, steps)``.
    """
    rng = np.random.default_rng(seed)
    builder = CostmapBuilder(costmap)
    columns = [[] for _ in range(6)]
    ids = []
    succeeded = 0
    for episode in range(episodes):
        expert = GoalSeeker.varied(rng)
        with HuskyWorld(scenario, seed=seed + episode) as world:
            records = drive_episode(world, expert, action_set, builder, control_hz)
            ok = world.goal_reached and not world.collided
        succeeded += ok
        for record in records:
            for column, value in zip(columns, record):
                column.append(value)
        ids.extend([episode] * len(records))
        if progress is not None:
            progress(episode, ok, len(records))
    L = costmap.size_cells
    return Demonstrations(
        costmaps=np.array(columns[0], dtype=np.float16).reshape(-1, L, L),
        goal_distances=np.array(columns[1], dtype=np.float32),
        poses=np.array(columns[2], dtype=np.float32).reshape(-1, 3),
        goals=np.array(columns[3], dtype=np.float32).reshape(-1, 2),
        actions=np.array(columns[4], dtype=np.int16),
        episode_ids=np.array(ids, dtype=np.int32),
        times=np.array(columns[5], dtype=np.float32),
        action_names=action_set.names,
        config={'source': f'simulation:{scenario.name}', 'seed': seed, 'episodes': episodes,
                'control_hz': control_hz, 'costmap': costmap.to_mapping(),
                'action_set': action_set.to_mapping(), 'expert': 'GoalSeeker.varied'},
        episodes_succeeded=succeeded)
