"""
Expert demonstrations from the simulator (PAPER.md section 1).

The scripted expert drives the simulated Husky in obstacle-free training worlds to random goals
up to 20 m away. In an indoor site (``office``) it knows the map: it follows the layout's
straight way from its start to its goal, which nothing but walls comes near, and now and then
the robot is pushed off it (:class:`Pushes`). Its smooth ``(v, omega)`` is snapped to the
discrete action set, and the snapped action is what the robot executes (or the push), so the
recorded states are the ones a policy over those actions visits. The file format is
:class:`remove_nav.core.demonstrations.Demonstrations`.
"""

import dataclasses
import math
from typing import Callable, Optional, Tuple

import numpy as np

from remove_nav.core.actions import ActionSet
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.demonstrations import Demonstrations, DRIVING_ACTIONS, snap_to_action
from remove_nav.core.loop import CONTROL_HZ
from remove_sim.expert import GoalSeeker, PathFollower
from remove_sim.scenario import Scenario
from remove_sim.world import HuskyWorld


def expert_for(scenario: Scenario, seed: int, rng: np.random.Generator):
    """Return the expert of one episode: the goal seeker, along the straight way in a site."""
    seeker = GoalSeeker.varied(rng)
    layout = scenario.layout(seed)
    if layout is None:
        return seeker
    # Between walls it follows the straight way (clear by the layout's construction), turns on
    # the spot sooner and drives no faster than 0.7 m/s: aiming at the goal from the start's
    # heading, 3 of 24 corridors ended against a shelf; a grid-planned path hugging furniture
    # 0.5 m off, 1 of 60 doorways against a desk.
    seeker = dataclasses.replace(seeker, max_v=min(seeker.max_v, 0.7),
                                 turn_in_place_error=min(seeker.turn_in_place_error,
                                                         math.radians(45.0)))
    start, goal = np.asarray(layout.start[:2]), np.asarray(layout.goal)
    steps = max(int(np.ceil(np.hypot(*(goal - start)) / 0.1)), 1)
    way = start + np.linspace(0.0, 1.0, steps + 1)[:, None] * (goal - start)
    return PathFollower(way, seeker, lookahead=0.6)


@dataclasses.dataclass(frozen=True)
class Pushes:
    """
    Perturbations of the executed action, the expert's own still the label (DART, Laskey 2017).

    Between walls a policy cloned from an expert that never strays meets states the expert never
    showed (a little off the way, turned a little) and does not know how to come back: the
    shipped policy weaved and hit furniture in 8 of 10 corridors. Now and then the robot is
    pushed (an arc or a turn for a moment) and the expert's commands from there are recorded.

    :param chance: chance per control step that a push starts [1].
    :param seconds: the shortest and longest push [s].
    :param actions: what a push executes, one drawn per push.
    """

    chance: float = 0.015
    seconds: Tuple[float, float] = (0.3, 1.0)
    actions: Tuple[str, ...] = ('forward_left', 'forward_right', 'turn_left', 'turn_right')


def drive_episode(world: HuskyWorld, expert, action_set: ActionSet,
                  builder: CostmapBuilder, control_hz: float,
                  pushes: Optional[Pushes] = None, rng: Optional[np.random.Generator] = None,
                  learner=None):
    """
    Run the expert, snapped to the action set, until goal, collision or time limit.

    :param pushes: perturb what is executed (drawn from ``rng``); the label stays the expert's.
    :param learner: a policy that drives instead of the expert, the expert only labelling what
        it meets (DAgger, Ross 2011): the states a cloned policy gets itself into, with what
        the expert would do there.
    :return: list of per-step records (costmap, goal distance, pose, goal, action, time).
    """
    dt = 1.0 / control_hz
    goal = world.goal
    records = []
    pushed, left = 0, 0
    while not (world.goal_reached or world.collided or world.timed_out):
        scan = world.scan()
        pose = world.pose()
        grid = builder.update(scan.ranges, scan.angle_min, scan.angle_increment,
                              scan.range_min, scan.range_max, robot_pose=pose, goal=goal)
        index = snap_to_action(*expert.command(pose, goal), action_set, DRIVING_ACTIONS)
        distance = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        records.append((grid.astype(np.float16), distance, pose, goal, index, world.time))
        if learner is not None:
            index = learner.act(learner.featurize(grid, distance)).index
        if pushes is not None:
            if left <= 0 and rng.random() < pushes.chance:
                pushed = action_set.index(str(rng.choice(pushes.actions)))
                left = int(round(rng.uniform(*pushes.seconds) * control_hz))
            if left > 0:
                index, left = pushed, left - 1
        action = action_set.actions[index]
        world.step(action.v, action.omega, dt)
    return records


def collect(scenario: Scenario, action_set: ActionSet, episodes: int, seed: int = 0,
            costmap: CostmapConfig = CostmapConfig(), control_hz: float = CONTROL_HZ,
            progress: Optional[Callable[[int, bool, int], None]] = None,
            pushes: Optional[Pushes] = None, learner=None) -> Demonstrations:
    """
    Collect ``episodes`` expert episodes in ``scenario`` (randomised with seeds ``seed + i``).

    :param progress: called after each episode with ``(episode, succeeded, steps)``.
    :param pushes: perturbations of what is executed; None: :class:`Pushes` in a site, none on
        open ground (where the shipped policy drives well without).
    :param learner: a trained policy drives, the expert labels (see :func:`drive_episode`).
    """
    rng = np.random.default_rng(seed)
    if pushes is None and scenario.site is not None:
        pushes = Pushes()
    # Their own stream: open-ground demonstrations stay those of the same seed without them.
    push_rng = np.random.default_rng([seed, 1])
    builder = CostmapBuilder(costmap)
    columns = [[] for _ in range(6)]
    ids = []
    succeeded = 0
    for episode in range(episodes):
        expert = expert_for(scenario, seed + episode, rng)
        with HuskyWorld(scenario, seed=seed + episode) as world:
            records = drive_episode(world, expert, action_set, builder, control_hz, pushes,
                                    push_rng, learner)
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
                'action_set': action_set.to_mapping(),
                'expert': 'GoalSeeker.varied' + (' along the straight way' if scenario.site
                                                 else ''),
                'pushes': dataclasses.asdict(pushes) if pushes is not None else None,
                'learner': (learner.manifest.get('command') or 'a policy') if learner else None},
        episodes_succeeded=succeeded)
