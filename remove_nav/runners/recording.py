"""
Recordings of ordinary driving in a simulated site, as a person's teleop bag would look.

An expert that knows the map (a path planned on the layout, followed as a person steers)
drives the simulated Husky to random reachable goals, layout after layout, and the bag holds
what a robot's ``ros2 bag record`` of teleop holds: ``scan`` from a laser mounted off the base
(its mount in ``tf_static``), ``odom``, ``cmd_vel`` (TwistStamped, or Twist), wall-clock
stamps, no goal and no ``/clock``. The owner's pipeline (``remove-nav adapt``, ``replay``)
must work from the bag alone.
"""

import dataclasses
from typing import Callable, Optional, Tuple

from remove_nav.bags.writer import (BagWriter, odom_msg, scan_msg, tf_static_msg, twist,
                                    twist_stamped)
from remove_nav.core.loop import CONTROL_HZ
from remove_sim.sites import EXPERT_CLEARANCE

WALL_CLOCK_S = 1.7e9
"""Where the recording's clock starts [s since the epoch]: a robot's bag is wall-clock."""


@dataclasses.dataclass(frozen=True)
class RecordingSettings:
    """
    What to record.

    :param scenario: a site's scenario name (``office``) or YAML.
    :param seed: the first layout's seed; layout ``k`` is ``seed + k``.
    :param minutes: driving time in all [min of sim time].
    :param layouts: how many layouts the time is spread over.
    :param laser: ``(x, y, yaw)`` of the laser in base_link [m, m, rad] (a real mount).
    :param stamped: TwistStamped commands (Jazzy's controllers), else Twist.
    :param storage: ``mcap`` or ``sqlite3``.
    """

    scenario: str = 'office'
    seed: int = 0
    minutes: float = 10.0
    layouts: int = 4
    laser: Tuple[float, float, float] = (0.1, 0.0, 0.0)
    stamped: bool = True
    storage: str = 'mcap'


def record_site_drive(out, settings: RecordingSettings = RecordingSettings(),
                      progress: Optional[Callable[[float], None]] = None) -> dict:
    """
    Drive and record a bag at ``out``; return what it holds.

    :param progress: called with the sim time driven so far [s].
    :return: ``{"seconds", "metres", "goals", "collisions", "layouts", "counts"}``.
    :raises ConfigError: for a scenario that is not a site.
    """
    from remove_sim.scenario import load_scenario, ScenarioError

    spec = load_scenario(settings.scenario)
    if spec.layout(settings.seed) is None:
        raise ScenarioError(f'{settings.scenario} is not a site (no site: section): record in '
                            'office, or a scenario with a site')
    total = 60.0 * settings.minutes
    summary = {'seconds': 0.0, 'metres': 0.0, 'goals': 0, 'collisions': 0, 'layouts': []}
    with BagWriter(out, settings.storage) as bag:
        bag.write('/tf_static', tf_static_msg(
            [('base_footprint', 'base_link', (0.0, 0.0, 0.0)),
             ('base_link', 'laser', settings.laser)], WALL_CLOCK_S), int(WALL_CLOCK_S * 1e9),
            latched=True)
        clock = 0.0
        for k in range(settings.layouts):
            share = (total - clock) / (settings.layouts - k)
            seed = settings.seed + k
            driven = _drive_layout(bag, spec, seed, share, clock, settings, summary, progress)
            clock += driven
        summary['seconds'] = clock
        summary['counts'] = dict(bag.counts)
    return summary


def _drive_layout(bag, spec, seed, seconds, clock, settings, summary, progress) -> float:
    """Drive one layout for ``seconds`` of sim time, from ``clock`` on; return the time."""
    from remove_sim.world import HuskyWorld

    layout = spec.layout(seed)
    world = HuskyWorld(spec.sample(seed), seed=seed)
    dt, step, goals, metres = 1.0 / CONTROL_HZ, 0, 0, 0.0
    follower = None
    try:
        while world.time < seconds and not world.collided:
            if follower is None or follower.remaining(world.pose()) < 0.3:
                follower = _next_path(layout, world.pose(), seed, goals)
                if follower is None:
                    break
                goals += 1
            now = WALL_CLOCK_S + clock + world.time
            stamp_ns = int(now * 1e9)
            bag.write('/odom', odom_msg(world.pose(), world.velocity(), now,
                                        'base_footprint'), stamp_ns)
            if step % 2 == 0:
                bag.write('/scan', scan_msg(world.scan(settings.laser), now, 'laser'),
                          stamp_ns + 1_000_000)
            v, omega = follower.command(world.pose())
            bag.write('/cmd_vel', twist_stamped(v, omega, now) if settings.stamped
                      else twist(v, omega), stamp_ns + 2_000_000)
            before = world.distance_travelled
            world.step(v, omega, dt)
            metres += world.distance_travelled - before
            step += 1
            if progress is not None and step % 200 == 0:
                progress(clock + world.time)
        summary['collisions'] += int(world.collided)
        summary['goals'] += goals
        summary['metres'] += metres
        summary['layouts'].append({'seed': seed, 'site': layout.description,
                                   'seconds': world.time, 'metres': metres, 'goals': goals,
                                   'collided': bool(world.collided)})
        return world.time
    finally:
        world.close()


def _next_path(layout, pose, seed, count):
    """Return a follower of the path to the next random goal, or None when there is none."""
    from remove_sim.expert import GoalSeeker, PathFollower

    for attempt in range(20):
        try:
            goal = layout.random_goals(seed * 1000 + count * 20 + attempt, 1, start=pose[:2],
                                       min_distance=2.0, max_distance=12.0)[0]
        except ValueError:
            return None
        path = layout.plan(pose[:2], goal, radius=EXPERT_CLEARANCE, new=False)
        if path is not None and len(path) > 1:
            seeker = GoalSeeker(max_v=0.7, slow_radius=1.0, heading_gain=1.8)
            return PathFollower(path, seeker, lookahead=0.6)
    return None
