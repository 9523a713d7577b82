"""
What the simulated world knows that the robot does not: obstacle distances, calibration views.

The distances are to its obstacles; the views are those of the novelty calibration sets (the
expert driving up to each obstacle).

Driving the policy itself is the application's: :mod:`remove_nav.runners.episode`.
"""

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_sim.demonstrations import collect
from remove_sim.expert import GoalSeeker
from remove_sim.scenario import load_scenario
from remove_sim.world import HuskyWorld

OBSTACLE_SCENARIOS = ('scenario1', 'scenario2', 'scenario3', 'tree', 'boat')


def nearest_obstacle(world: HuskyWorld, x: float, y: float, solid_only=False) -> float:
    """Distance [m] from ``(x, y)`` to the nearest obstacle outline of the world (inf: none)."""
    return min((o.distance_to(x, y) for o in world.scenario.obstacles
                if o.solid or not solid_only), default=math.inf)


@dataclasses.dataclass
class NoveltySet:
    """Cost maps with and without a novel obstacle near the robot, for calibration."""

    maps: np.ndarray              # (N, L, L) float32
    goal_distances: np.ndarray    # (N,) [m]
    nearest: np.ndarray           # (N,) [m], distance to the nearest obstacle outline
    nearest_solid: np.ndarray     # (N,) [m], the same for solid obstacles only

    def select(self, mask):
        return self.maps[mask], self.goal_distances[mask]


def obstacle_views(scenarios: Sequence[str] = OBSTACLE_SCENARIOS, seeds: Sequence[int] = (0, 1),
                   costmap: Optional[CostmapConfig] = None, control_hz: float = 10.0
                   ) -> NoveltySet:
    """
    Collect what the robot sees driving at the obstacles of the obstacle scenarios.

    The goal-seeking expert ignores obstacles, so it drives up to (or through, or into) each
    one: every distance from far to touching is represented.
    """
    cfg = costmap or CostmapConfig()
    builder = CostmapBuilder(cfg)
    maps, distances, nearest, solid = [], [], [], []
    for name in scenarios:
        spec = load_scenario(name)
        for seed in seeds:
            with HuskyWorld(spec, seed=seed) as world:
                expert = GoalSeeker()
                goal = world.goal
                while not (world.goal_reached or world.collided or world.timed_out):
                    scan = world.scan()
                    pose = world.pose()
                    maps.append(builder.update(scan.ranges, scan.angle_min,
                                               scan.angle_increment, scan.range_min,
                                               scan.range_max, robot_pose=pose, goal=goal))
                    distances.append(math.hypot(goal[0] - pose[0], goal[1] - pose[1]))
                    nearest.append(nearest_obstacle(world, pose[0], pose[1]))
                    solid.append(nearest_obstacle(world, pose[0], pose[1], solid_only=True))
                    world.step(*expert.command(pose, goal), 1.0 / control_hz)
    return NoveltySet(np.array(maps, dtype=np.float32), np.array(distances, dtype=np.float32),
                      np.array(nearest, dtype=np.float32), np.array(solid, dtype=np.float32))


def free_views(episodes: int = 10, seed: int = 50_000, costmap: Optional[CostmapConfig] = None,
               action_set=None) -> NoveltySet:
    """Held-out obstacle-free views: training-world episodes with seeds no training run uses."""
    from remove_nav.core.actions import load_action_set
    demos = collect(load_scenario('train'), action_set or load_action_set('husky'), episodes,
                    seed=seed, costmap=costmap or CostmapConfig(), control_hz=10.0)
    far = np.full(len(demos), np.inf, dtype=np.float32)
    return NoveltySet(demos.costmaps.astype(np.float32), demos.goal_distances, far, far)
