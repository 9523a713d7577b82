"""
``remove-nav bench soak``: the graph as separate processes, for minutes on end.

The nodes run as ``ros2 run`` starts them, with the simulator's LiDAR at 40 Hz (four times the
Husky's).

The robot drives the obstacle-free training world; each time it reaches its goal the benchmark
sends a new one, so the policy is in charge all the time. Reported per node: memory at the
start and the end of the measured span and its growth, and CPU as a fraction of one core; for
the graph: the gaps between commands while the policy drives (p99 and worst, against the 50 ms
control period), scans that made no cost map, and ticks on stale input (the policy's
diagnostics). The first ``--warm-up`` seconds (imports, model loading, discovery) are not
measured.
"""

import argparse
import contextlib
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
from remove_nav.benchmarks import write_json
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.protocol import Mode, Topic
import yaml

NODES = ('husky_sim', 'costmap_builder', 'policy', 'uncertainty_monitor', 'language_feedback')
LIDAR_HZ = 40.0
CONTROL_PERIOD_S = 1.0 / CONTROL_HZ


def scenario_file(folder: pathlib.Path) -> pathlib.Path:
    from remove_nav.core.paths import config_dir
    spec = yaml.safe_load((config_dir() / 'scenarios' / 'train.yaml').read_text())
    spec['lidar']['rate_hz'] = LIDAR_HZ
    spec['name'] = 'soak'
    spec['time_limit_s'] = 1e6
    path = folder / 'soak.yaml'
    path.write_text(yaml.safe_dump(spec))
    return path


def start_node(name, params, scenario, log_dir):
    from remove_nav.runners.bringup import DEFAULT_PARAMS
    bin_dir = pathlib.Path(sys.executable).parent
    args = [str(bin_dir / name), '--ros-args', '--params-file', str(DEFAULT_PARAMS)]
    extra = {'husky_sim': [f'scenario:={scenario}', 'real_time_factor:=1.0'],
             'language_feedback': ['translator.llm.enabled:=false']}.get(name, [])
    if name != 'husky_sim':
        extra = ['use_sim_time:=true'] + extra
    for p in extra + params:
        args += ['-p', p]
    log = open(log_dir / f'{name}.log', 'w')
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))


def rss_mb(pid) -> float:
    for line in pathlib.Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return math.nan


def cpu_seconds(pid) -> float:
    fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def spin_beside(executor, procs, seconds: float, where: str):
    """
    Spin ``executor`` for ``seconds``; raise if a process exits meanwhile.

    The error says ``where`` to look; ``procs`` is ``{name: Popen}``.
    """
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead:
            raise RuntimeError(f'{dead} exited; {where}')


@contextlib.contextmanager
def probing(probe_type):
    """
    Run a ``probe_type(context)`` in a private rclpy context with its executor, for the block.

    Yields ``(probe, executor)``; shuts both down afterwards.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    context = Context()
    rclpy.init(context=context)
    probe = probe_type(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe.node)
    try:
        yield probe, executor
    finally:
        executor.shutdown()
        probe.node.destroy_node()
        rclpy.try_shutdown(context=context)


def stop_processes(procs):
    """SIGINT every process still running, as Ctrl-C would; kill what is not gone in 10 s."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs.values():
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


class Probe:
    """Listens to the graph; sends a new goal whenever the robot reaches one."""

    def __init__(self, context):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, TwistStamped
        from nav_msgs.msg import OccupancyGrid, Odometry
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String

        self.node = Node('soak_probe', context=context)
        self.cmd_stamps, self.scans, self.maps, self.stale = [], 0, 0, 0
        self.mode, self.pose, self.goals = None, None, 0
        self.measuring = False
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.goal_pub = self.node.create_publisher(PoseStamped, Topic.GOAL, 10)
        self.rng = np.random.default_rng(0)
        n = self.node
        n.create_subscription(TwistStamped, Topic.CMD_VEL, self._cmd, 50)
        n.create_subscription(LaserScan, Topic.SCAN, self._scan, qos_profile_sensor_data)
        n.create_subscription(OccupancyGrid, Topic.COSTMAP, self._map, 10)
        n.create_subscription(String, Topic.STATE, self._state, latched)
        n.create_subscription(Odometry, Topic.ODOM, self._odom, 10)
        n.create_subscription(DiagnosticArray, 'diagnostics', self._diagnostics, 10)

    def _cmd(self, msg):
        if self.measuring and self.mode == Mode.NAVIGATING:
            self.cmd_stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    def _scan(self, _):
        self.scans += self.measuring

    def _map(self, _):
        self.maps += self.measuring

    def _odom(self, msg):
        p = msg.pose.pose.position
        self.pose = (p.x, p.y)

    def _state(self, msg):
        mode = json.loads(msg.data).get('mode')
        if mode != self.mode:
            self.cmd_stamps.append(None)        # a gap across modes is not a late command
        self.mode = mode
        if mode == Mode.GOAL_REACHED and self.pose is not None:
            self._new_goal()

    def _new_goal(self):
        from remove_nav import conversions
        angle, distance = self.rng.uniform(-math.pi, math.pi), self.rng.uniform(6.0, 15.0)
        x, y = self.pose
        goal = (x + distance * math.cos(angle), y + distance * math.sin(angle))
        now = self.node.get_clock().now().nanoseconds * 1e-9
        self.goal_pub.publish(conversions.pose_stamped_msg(goal[0], goal[1], 0.0, now))
        self.goals += 1

    def _diagnostics(self, msg):
        if not self.measuring or self.mode != Mode.NAVIGATING:
            return
        self.stale += sum(s.name in ('policy: odom', 'policy: costmap') and s.level[0] != 0
                          for s in msg.status)

    def gaps_ms(self):
        gaps = []
        for a, b in zip(self.cmd_stamps, self.cmd_stamps[1:]):
            if a is not None and b is not None:
                gaps.append((b - a) * 1000.0)
        return np.array(gaps)


def run(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        prog='remove-nav bench soak',
        description='Run the graph as separate processes (as ros2 run starts them) for minutes, '
                    "with the LiDAR at 40 Hz, and report each node's memory growth and CPU, "
                    'the gaps between commands while driving, scans that made no cost map and '
                    'stale inputs.')
    parser.add_argument('--minutes', type=float, default=2.0,
                        help='measured minutes (default 2; the README gives 10)')
    parser.add_argument('--warm-up', type=float, default=20.0, metavar='S',
                        help='seconds before measuring (default 20)')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    args = parser.parse_args(argv)
    if args.minutes <= 0:
        parser.error('--minutes must be > 0')
    folder = pathlib.Path(tempfile.mkdtemp(prefix='remove_nav_soak_'))
    scenario = scenario_file(folder)
    procs = {name: start_node(name, [], scenario, folder) for name in NODES}
    try:
        with probing(Probe) as (probe, executor):
            def spin_for(seconds):
                spin_beside(executor, procs, seconds, f'logs in {folder}')
            spin_for(args.warm_up)
            start_rss = {n: rss_mb(p.pid) for n, p in procs.items()}
            start_cpu = {n: cpu_seconds(p.pid) for n, p in procs.items()}
            began = time.monotonic()
            probe.measuring = True
            measured = args.minutes * 60.0
            step = max(1.0, measured / 20)
            while time.monotonic() - began < measured:
                spin_for(min(step, measured - (time.monotonic() - began)))
                done = (time.monotonic() - began) / measured
                print(f'\rsoak: {100 * done:5.1f} %  goals sent {probe.goals}', end='',
                      file=sys.stderr, flush=True)
            print(file=sys.stderr)
            wall = time.monotonic() - began
            end_rss = {n: rss_mb(p.pid) for n, p in procs.items()}
            cpu = {n: (cpu_seconds(p.pid) - start_cpu[n]) / wall for n, p in procs.items()}
    finally:
        stop_processes(procs)
    gaps = probe.gaps_ms()
    result = {
        'minutes': round(wall / 60.0, 2), 'lidar_hz': LIDAR_HZ,
        'nodes': {n: {'rss_start_mb': round(start_rss[n], 1), 'rss_end_mb': round(end_rss[n], 1),
                      'rss_growth_mb': round(end_rss[n] - start_rss[n], 1),
                      'cpu_fraction_of_one_core': round(cpu[n], 3)} for n in NODES},
        'control': {'commands_while_driving': int(gaps.size + 1) if gaps.size else 0,
                    'gap_p99_ms': round(float(np.percentile(gaps, 99)), 1) if gaps.size
                    else None,
                    'gap_worst_ms': round(float(gaps.max()), 1) if gaps.size else None,
                    'period_ms': CONTROL_PERIOD_S * 1000.0},
        'scans': probe.scans, 'cost_maps': probe.maps,
        'scans_without_cost_map': max(probe.scans - probe.maps, 0),
        'stale_input_reports': probe.stale, 'goals_sent': probe.goals,
    }
    print(f'\nsoak: {result["minutes"]} min, LiDAR {LIDAR_HZ:g} Hz, {probe.goals} new goals')
    print('| node | memory start [MB] | end [MB] | growth [MB] | CPU [fraction of a core] |')
    print('|---|---|---|---|---|')
    for n, r in result['nodes'].items():
        print(f'| {n} | {r["rss_start_mb"]} | {r["rss_end_mb"]} | {r["rss_growth_mb"]} | '
              f'{r["cpu_fraction_of_one_core"]} |')
    c = result['control']
    print(f'commands while driving: {c["commands_while_driving"]}, gap p99 {c["gap_p99_ms"]} ms, '
          f'worst {c["gap_worst_ms"]} ms (period {c["period_ms"]:g} ms); scans '
          f'{result["scans"]}, without a cost map {result["scans_without_cost_map"]}; stale '
          f'input reports {result["stale_input_reports"]}')
    write_json(args.json, result)
    return result


def main(argv=None) -> int:
    run(argv)
    return 0
