"""
One RE-MOVE episode in-process: the same cores as the ROS graph, stepped together, no DDS.

Scan -> cost map -> ensemble -> (changepoint detector -> help request -> scripted operator's
words -> translator -> step executor) -> world, at the control rate. Deterministic for a seed;
what the benchmarks and quick checks use. The live graph (``remove-nav demo``) runs the nodes.
"""

import dataclasses
import math
from typing import List, Optional

import numpy as np

from remove_nav.core.changepoint import OnlineChangepointDetector
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.executor import StepExecutor
from remove_nav.core.safety import obstacle_in_path, ProgressWatch, velocity_limit
from remove_sim.evaluation import nearest_obstacle
from remove_sim.operator import ScriptedOperator
from remove_sim.world import HuskyWorld


@dataclasses.dataclass
class HelpEvent:
    time: float
    pose: tuple
    reason: str
    nearest_obstacle: float
    instruction: str = ''
    status: str = ''
    steps: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class EpisodeResult:
    scenario: str
    seed: int
    reached: bool
    collided: bool
    timed_out: bool
    time: float
    path_length: float
    straight_line: float
    helps: List[HelpEvent]
    poses: np.ndarray
    modes: List[str]
    stuck: bool = False


class _Stillness:
    """Whether the base has stayed within ``radius`` of where it was ``period`` s ago."""

    def __init__(self, period: float, radius: float = 0.1):
        self.period, self.radius = period, radius
        self._anchor = None

    def update(self, pose, t) -> bool:
        if self.period <= 0:
            return False
        if self._anchor is None or math.hypot(pose[0] - self._anchor[0],
                                              pose[1] - self._anchor[1]) > self.radius:
            self._anchor = (pose[0], pose[1], t)
        return t - self._anchor[2] >= self.period


def run_episode(world: HuskyWorld, policy, changepoint, translator=None, seed: int = 0,
                control_hz: float = 20.0, estop_distance: float = 0.3,
                max_helps: int = 10, costmap: Optional[CostmapConfig] = None,
                goal_tolerance: float = 0.5, progress_timeout_s: float = 15.0,
                progress_distance: float = 0.5, give_up_s: float = 0.0) -> EpisodeResult:
    """
    Drive one episode with the RE-MOVE loop, as the policy and monitor nodes would.

    :param changepoint: the monitor's :class:`ChangepointConfig`.
    :param translator: a :class:`~remove_nav.core.language.Translator` for the scripted
        operator's words; None: nobody answers (RE-MOVE without feedback: the robot stops
        when it asks and waits until the time limit).
    :param give_up_s: end the episode (``stuck``) when the base has not moved 0.1 m for this
        long [s]; 0: only goal, collision and the time limit end it.
    """
    cfg = costmap or CostmapConfig()
    builder = CostmapBuilder(cfg)
    detector = OnlineChangepointDetector(changepoint)
    executor = StepExecutor(policy.action_set)
    sc = world.scenario
    operator = ScriptedOperator(sc.obstacles, world.goal, seed=seed)
    dt = 1.0 / control_hz
    scan_every = max(1, int(round(control_hz / sc.lidar.rate_hz)))
    mode, helps, poses, modes = 'NAVIGATING', [], [], []
    obstacle_layer = None
    progress = ProgressWatch(progress_timeout_s, progress_distance)
    still = _Stillness(give_up_s)
    stuck = False
    tick = 0
    while not (world.collided or world.timed_out):
        pose = world.pose()
        poses.append(pose)
        modes.append(mode)
        if world.distance_to_goal <= goal_tolerance:
            break
        if still.update(pose, world.time):
            stuck = True
            break
        if tick % scan_every == 0:
            scan = world.scan()
            builder.update(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min,
                           scan.range_max, robot_pose=pose, goal=world.goal)
            obstacle_layer = builder.obstacle_layer
        tick += 1
        v = omega = 0.0
        if mode == 'NAVIGATING':
            grid = builder.compose(obstacle_layer, pose, world.goal)
            out = policy.act(policy.featurize(grid, world.distance_to_goal))
            action = policy.action_set[out.action]
            reason = ''
            if progress.stalled(world.distance_to_goal, world.time):
                reason = 'no progress'
            elif detector.update(out.epistemic).help:
                reason = 'uncertainty rose'
            elif obstacle_in_path(obstacle_layer, cfg, action.v, estop_distance, 0.5, 0.34):
                reason = 'emergency stop'
            if reason and len(helps) < max_helps:
                event = HelpEvent(world.time, pose, reason,
                                  nearest_obstacle(world, pose[0], pose[1]))
                helps.append(event)
                mode = 'WAITING_FOR_HELP'
                progress.restart()
                if translator is not None:
                    answer = operator.answer(pose)
                    translation = translator.translate(answer.text)
                    event.instruction, event.status = answer.text, translation.status
                    event.steps = translation.steps
                    if translation.status == 'ok' and translation.steps:
                        executor.start(translation.steps)
                        mode = 'EXECUTING_FEEDBACK'
            elif reason:
                mode = 'WAITING_FOR_HELP'
            else:
                v, omega = action.v, action.omega
        elif mode == 'EXECUTING_FEEDBACK':
            command = executor.update(pose, world.time)
            v, omega = command.v, command.omega
            if command.finished:
                mode = 'NAVIGATING'
                progress.restart()
                detector.reset(hold_off=True)
            elif command.done:
                mode = 'WAITING_FOR_HELP'
        v, omega = velocity_limit(v, omega, 1.0, 1.0)
        world.step(v, omega, dt)
    reached = world.distance_to_goal <= goal_tolerance and not world.collided
    return EpisodeResult(sc.name, seed, reached, world.collided, world.timed_out and not reached,
                         world.time, world.distance_travelled, sc.straight_line_distance, helps,
                         np.array(poses).reshape(-1, 3), modes, stuck)


def run_dwa_episode(world: HuskyWorld, config=None, seed: int = 0, control_hz: float = 20.0,
                    goal_tolerance: float = 0.5, give_up_s: float = 0.0) -> EpisodeResult:
    """
    Drive one episode with the DWA baseline: scans into its grid at the LiDAR rate, one
    decision per control period, no one to ask.

    :param config: a :class:`~remove_nav.core.dwa.DWAConfig`; None: the defaults.
    :param seed: the world's seed, for the record.
    :param give_up_s: as for :func:`run_episode`.
    """
    from remove_nav.core.dwa import DWAPlanner, scan_points

    planner = DWAPlanner(config)
    sc = world.scenario
    planner.reset(world.pose(), world.goal)
    dt = 1.0 / control_hz
    scan_every = max(1, int(round(control_hz / sc.lidar.rate_hz)))
    poses, modes = [], []
    still = _Stillness(give_up_s)
    stuck = False
    tick = 0
    while not (world.collided or world.timed_out):
        pose = world.pose()
        poses.append(pose)
        if world.distance_to_goal <= goal_tolerance:
            modes.append('GOAL_REACHED')
            break
        if still.update(pose, world.time):
            modes.append('BLOCKED')
            stuck = True
            break
        if tick % scan_every == 0:
            scan = world.scan()
            planner.observe(pose, scan_points(scan.ranges, scan.angle_min, scan.angle_increment,
                                              scan.range_min, scan.range_max), world.time)
        tick += 1
        result = planner.plan(pose, world.velocity())
        modes.append('BLOCKED' if result.blocked else 'NAVIGATING')
        v, omega = velocity_limit(result.v, result.omega, planner.config.max_vel_x,
                                  planner.config.max_vel_theta)
        world.step(v, omega, dt)
    reached = world.distance_to_goal <= goal_tolerance and not world.collided
    return EpisodeResult(sc.name, seed, reached, world.collided, world.timed_out and not reached,
                         world.time, world.distance_travelled, sc.straight_line_distance, [],
                         np.array(poses).reshape(-1, 3), modes, stuck)
