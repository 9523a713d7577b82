"""
``remove-nav bench sim``: the simulator's real-time factor, and what each part costs.

Headless, a 720-beam 360-degree LiDAR at 10 Hz, 240 Hz physics, the robot driving a goal
seeker through scenario 1's obstacles. Target: at least 30x real time on a 2-core machine.
"""

import argparse
import time

import numpy as np

from remove_nav.benchmarks import write_json
from remove_nav.core.loop import CONTROL_HZ
from remove_sim import HuskyWorld, load_scenario
from remove_sim.expert import GoalSeeker

TARGET_RTF = 30.0


def run(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        prog='remove-nav bench sim',
        description='Real-time factor of the PyBullet Husky simulator (headless, 720 beams at '
                    '10 Hz, 240 Hz physics), with the ray-casting and physics cost per step.')
    parser.add_argument('--scenario', default='scenario1', help='scenario to drive through')
    parser.add_argument('--sim-seconds', type=float, default=60.0,
                        help='simulated seconds per run (default 60)')
    parser.add_argument('--control-hz', type=float, default=CONTROL_HZ,
                        help='command rate; the world steps this often (default 20)')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    args = parser.parse_args(argv)

    world = HuskyWorld(load_scenario(args.scenario), seed=0)
    lidar = world.scenario.lidar
    expert = GoalSeeker()
    dt = 1.0 / args.control_hz
    scan_every = max(1, int(round(args.control_hz / lidar.rate_hz)))
    steps = int(args.sim_seconds / dt)
    step_times, scan_times = [], []
    start = time.perf_counter()
    setup = 0.0
    for i in range(steps):
        if world.goal_reached or world.collided:
            # A new episode: building the world is not part of simulating it.
            t0 = time.perf_counter()
            world.close()
            world = HuskyWorld(load_scenario(args.scenario), seed=i)
            setup += time.perf_counter() - t0
        if i % scan_every == 0:
            t0 = time.perf_counter()
            world.scan()
            scan_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        world.step(*expert.command(world.pose(), world.goal), dt)
        step_times.append(time.perf_counter() - t0)
    wall = time.perf_counter() - start - setup
    world.close()
    substeps = round(dt * world.husky.physics_rate_hz)
    result = {
        'real_time_factor': steps * dt / wall,
        'target_real_time_factor': TARGET_RTF,
        'target_met': steps * dt / wall >= TARGET_RTF,
        'scan_ms_median': 1e3 * float(np.median(scan_times)),
        'scan_fraction_of_10hz_period': float(np.median(scan_times)) / 0.1,
        'physics_step_us_median': 1e6 * float(np.median(step_times)) / substeps,
        'control_step_ms_median': 1e3 * float(np.median(step_times)),
        'beams': lidar.beams, 'lidar_hz': lidar.rate_hz,
        'physics_hz': world.husky.physics_rate_hz, 'sim_seconds': steps * dt,
        'wall_seconds': wall,
        'world_setup_seconds_excluded': setup,
    }
    print(f'simulator, {args.scenario}, {lidar.beams} beams at {lidar.rate_hz:g} Hz, '
          f'{world.husky.physics_rate_hz:g} Hz physics, {steps * dt:.0f} s simulated')
    print(f'  real-time factor        {result["real_time_factor"]:8.1f} x   '
          f'(target >= {TARGET_RTF:g} x: {"met" if result["target_met"] else "NOT met"})')
    print(f'  ray casting per scan    {result["scan_ms_median"]:8.3f} ms  '
          f'({100 * result["scan_fraction_of_10hz_period"]:.1f} % of a 10 Hz period)')
    print(f'  physics per sub-step    {result["physics_step_us_median"]:8.1f} us  '
          f'({substeps} sub-steps per {1e3 * dt:.0f} ms control step)')
    if setup:
        print(f'  (excluded: {setup:.2f} s building new worlds after collisions or goals)')
    write_json(args.json, result)
    return result
