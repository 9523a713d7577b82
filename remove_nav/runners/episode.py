"""
RE-MOVE episodes in-process: the graph's cores stepped together, without DDS.

The simulated world stands in for the robot and the scripted operator for the person; the loop
is :class:`~remove_nav.core.loop.RemoveLoop` and the monitor :class:`~remove_nav.core.monitor.
HelpMonitor`, as in the nodes. The runner reproduces what the graph does between them, so its
figures are the graph's (``remove-nav demo`` runs the nodes in lockstep, the same cycle):

1. at each control instant ``t_k = k / control_hz`` the world is sensed: the pose, and a scan
   when one is due at the LiDAR's rate, made into a cost map at that pose;
2. the inputs reach the loop as the messages carry them (float32 scans, a quaternion heading,
   the 0..100 cost map: :mod:`~remove_nav.core.transport`), and the loop ticks (from ``k = 1``:
   the policy's timer first fires one period after it starts);
3. the tick's policy output goes to the monitor; its request, and the operator's answer when
   it is due (``reply_delay_s`` after the request), act from the next tick on, as one hop over
   DDS does;
4. the world moves one period under the tick's command.

Deterministic for a seed. Also here: the policy alone (calibration) and the DWA baseline.
"""

import dataclasses
import math
from typing import List, Optional

import numpy as np

from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.executor import told_distance
from remove_nav.core.language.grounding import View
from remove_nav.core.loop import (CONTROL_HZ, ControlPeriod, HuskyEmbodiment, LoopConfig,
                                  RemoveLoop)
from remove_nav.core.monitor import HelpMonitor, MonitorConfig
from remove_nav.core.protocol import action_sequence, Mode
from remove_nav.core.safety import velocity_limit
from remove_nav.core.transport import (obstacle_layer_as_sent, pose_as_sent, scan_as_sent,
                                       time_as_sent)
from remove_sim.evaluation import nearest_obstacle
from remove_sim.husky_operator import REPLY_DELAY_S, ReplySchedule
from remove_sim.operators import make_operator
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
    told_m: float = 0.0          # metres of driving the answer asked for
    request: dict = dataclasses.field(default_factory=dict)   # the help request's payload

    @property
    def description(self) -> str:
        """Return what the request said the robot saw ('' when it said nothing)."""
        return str(self.request.get('description') or '')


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
    epistemic: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    policy_distance: float = 0.0     # [m] driven while the policy was in charge (NAVIGATING)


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


class _Sensing:
    """The ``costmap_builder`` node in-process: scans at the LiDAR's rate -> obstacle layer."""

    def __init__(self, world: HuskyWorld, costmap: CostmapConfig, control_hz: float):
        self.world, self.config = world, costmap
        self.builder = CostmapBuilder(costmap)
        self.scan_every = max(1, int(round(control_hz / world.scenario.lidar.rate_hz)))
        self.layer = self.stamp = None

    def sense(self, k: int, t: float, pose):
        if k % self.scan_every:
            return
        scan = self.world.scan()
        grid = self.builder.update(**scan_as_sent(scan.ranges, scan.angle_min,
                                                  scan.angle_increment, scan.range_min,
                                                  scan.range_max),
                                   robot_pose=pose, goal=self.world.goal)
        self.layer, self.stamp = obstacle_layer_as_sent(grid, self.config), t


def run_episode(world: HuskyWorld, policy, monitor: Optional[MonitorConfig] = None,
                translator=None, seed: int = 0, config: Optional[LoopConfig] = None,
                max_helps: int = 10, give_up_s: float = 0.0,
                reply_delay_s: float = REPLY_DELAY_S, listen: bool = True,
                phrasing: str = 'metric', operator: str = 'scripted') -> EpisodeResult:
    """
    Drive one episode with the RE-MOVE loop, as the graph would (see the module docstring).

    :param policy: an :class:`~remove_nav.core.policy.EnsemblePolicy`.
    :param monitor: the monitor's settings; None: the calibrated defaults.
    :param translator: a :class:`~remove_nav.core.language.Translator` for the scripted
        operator's words; None: nobody answers (RE-MOVE without feedback: the robot stops
        when it asks and waits until the time limit).
    :param config: the loop's settings; None: the defaults (the policy node's).
    :param max_helps: requests after this many are not answered.
    :param give_up_s: end the episode (``stuck``) when the base has not moved 0.1 m for this
        long [s]; 0: only goal, collision and the time limit end it.
    :param listen: False: no monitor at all (the policy alone, for calibration).
    :param phrasing: the scripted operator's words at an obstacle: ``metric`` (turns and
        metres) or ``grounded`` ("go around the crate on the left", left to the robot's cost
        map); see :class:`~remove_sim.husky_operator.ScriptedOperator`.
    :param operator: who answers: ``scripted`` (the person who sees the world) or
        ``described`` (one who knows only what the request says,
        :class:`~remove_sim.described_operator.DescribedOperator`).
    """
    config = config or LoopConfig()
    loop = RemoveLoop(HuskyEmbodiment(policy, config), config)
    period = ControlPeriod(loop, HelpMonitor(monitor) if listen else None)
    sensing = _Sensing(world, loop.body.costmap, config.control_hz)
    sc = world.scenario
    operator = make_operator(operator, sc.obstacles, world.goal, seed=seed, phrasing=phrasing)
    schedule = ReplySchedule(reply_delay_s)
    dt = 1.0 / config.control_hz
    helps, poses, modes, epistemic = [], [], [], []
    policy_distance = 0.0
    still = _Stillness(give_up_s)
    stuck = False
    period.set_goal(world.goal, 0.0)
    k = 0
    while not (world.collided or world.timed_out):
        t = time_as_sent(world.time)
        pose = pose_as_sent(world.pose())
        poses.append(world.pose())
        modes.append(str(loop.mode))
        if world.distance_to_goal <= config.goal_tolerance:
            break
        if still.update(pose, t):
            stuck = True
            break
        sensing.sense(k, t, pose)
        command, driving = loop.body.zero, False
        if k > 0:
            ran = period.run(t, pose, t, sensing.layer, sensing.stamp)
            tick, asked = ran.tick, ran.request
            # Nothing sent: the base holds the last command, which was a stop.
            command = tick.command if tick.command is not None else loop.body.zero
            driving = tick.mode == Mode.NAVIGATING
            if tick.policy_output is not None:
                epistemic.append(tick.policy_output.epistemic)
            if asked is not None:
                helps.append(HelpEvent(t, world.pose(), asked['reason'],
                                       nearest_obstacle(world, pose[0], pose[1]),
                                       request=dict(asked)))
                if translator is not None and len(helps) <= max_helps:
                    schedule.hear(asked, t)
            if translator is not None and schedule.due(t) and \
                    _answer(period, operator, translator, sensing, helps[-1], pose, t):
                command = loop.body.zero     # the node sends zero at once on a stop
        before = world.distance_travelled
        world.step(*command, dt)
        policy_distance += (world.distance_travelled - before) if driving else 0.0
        k += 1
    reached = world.distance_to_goal <= config.goal_tolerance and not world.collided
    return EpisodeResult(sc.name, seed, reached, world.collided, world.timed_out and not reached,
                         world.time, world.distance_travelled, sc.straight_line_distance, helps,
                         np.array(poses).reshape(-1, 3), modes, stuck, np.array(epistemic),
                         policy_distance)


def _answer(period, operator, translator, sensing, event, pose, t) -> bool:
    """
    Let the person speak, the language node translate and the policy take the steps.

    :return: True when the words were a stop (the policy node stops the base at once).
    """
    answer = operator.reply(event.request, pose)
    view = None if sensing.layer is None else View(sensing.layer, sensing.config)
    translation = translator.translate(answer.text, view=view)
    if translation.status == 'rejected' and answer.fallback:
        # The robot said it could not work it out; the person says it in turns and metres.
        answer = dataclasses.replace(answer, text=f'{answer.text} / {answer.fallback}')
        translation = translator.translate(answer.fallback, view=view)
    event.instruction, event.status = answer.text, translation.status
    event.steps = translation.steps
    if translation.status != 'ok':
        return False
    # What the language node would publish for these words, taken as the policy node takes it.
    if translation.command in ('stop', 'cancel'):
        command = 'cancel'
    elif translation.steps:
        command = 'execute'
    else:
        return False
    taken = period.take(action_sequence(t, command, translation.steps, instruction=answer.text,
                                        through=translation.through), t)
    if command == 'execute':
        event.told_m = told_distance(translator.action_set, translation.steps)
    return taken.stop_now


def drive_policy(world: HuskyWorld, policy, config: Optional[LoopConfig] = None
                 ) -> EpisodeResult:
    """
    Drive the policy alone, until goal, collision or the time limit.

    This is the loop with nobody listening, no emergency stop and no progress watch (the
    calibration's obstacle-free driving).
    """
    config = config or LoopConfig(estop_distance=0.0, progress_timeout_s=0.0)
    return run_episode(world, policy, config=config, listen=False)


def free_driving_success(policy, episodes: int = 20, seed: int = 1000,
                         scenario: str = 'train') -> List[EpisodeResult]:
    """Seeded policy episodes in the obstacle-free training world (random goals <= 20 m)."""
    from remove_sim.scenario import load_scenario
    spec = load_scenario(scenario)
    results = []
    for i in range(episodes):
        with HuskyWorld(spec, seed=seed + i) as world:
            results.append(drive_policy(world, policy))
            results[-1].seed = seed + i
    return results


def run_dwa_episode(world: HuskyWorld, config=None, seed: int = 0,
                    control_hz: float = CONTROL_HZ, goal_tolerance: float = 0.5,
                    give_up_s: float = 0.0) -> EpisodeResult:
    """
    Drive one episode with the DWA baseline, which has no one to ask.

    Scans go into its grid at the LiDAR rate; it decides once per control period.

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
            modes.append(str(Mode.GOAL_REACHED))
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
        modes.append('BLOCKED' if result.blocked else str(Mode.NAVIGATING))
        v, omega = velocity_limit(result.v, result.omega, planner.config.max_vel_x,
                                  planner.config.max_vel_theta)
        world.step(v, omega, dt)
    reached = world.distance_to_goal <= goal_tolerance and not world.collided
    return EpisodeResult(sc.name, seed, reached, world.collided, world.timed_out and not reached,
                         world.time, world.distance_travelled, sc.straight_line_distance, [],
                         np.array(poses).reshape(-1, 3), modes, stuck)
