"""
``remove-nav bench graph``: the whole graph, run as people run it, against the control period.

- ``processes``: every node its own process, as ``ros2 run`` starts them (the simulator in
  real time, its LiDAR at the Husky's 10 Hz, the obstacle-free training world with a new goal
  whenever the robot reaches one, so the policy drives all the time);
- ``one_process``: every node in one process, as ``remove-nav up`` runs them;
- ``lockstep_demo``: ``remove-nav demo --no-llm`` (scenario2, the deterministic one-process
  lockstep, as fast as the machine allows).

Reported per configuration: CPU as a fraction of one core and memory, the control rate while
the policy drives, the p99 and worst gap between commands (the period is 50 ms), the latency
from a scan's arrival to its cost map and to the first command after that map, and the
simulator's real-time factor; per node (the ``processes`` run): CPU fraction and resident
memory. The first ``--warm-up`` seconds (imports, model loading, discovery) are not measured.
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

from remove_nav.benchmarks import soak, write_json

REMOVE_NODES = ('costmap_builder', 'policy', 'uncertainty_monitor', 'language_feedback')
TARGET_REMOVE_CPU = 0.15
TARGET_LOCKSTEP_RTF = 1.0


class _GraphProbe(soak.Probe):
    """
    The soak probe, plus the latency from a scan to a command, and the simulator's clock.

    The latency is from a scan to the first command that can have used it.

    A scan is followed to its cost map (the same stamp); the first command after the map
    arrived is the first tick that can have driven on it. (The first command after the scan
    itself is usually the tick of the same instant, which still drives on the previous map.)
    """

    def __init__(self, context):
        super().__init__(context)
        from std_msgs.msg import String
        from remove_nav.core.protocol import Topic
        self._scan_arrivals = {}                  # stamp -> arrival (monotonic)
        self._map_of_scan = None                  # the latest map's scan arrival
        self.map_latencies, self.latencies = [], []
        self.sim_times = []                       # (wall, sim) pairs
        self.node.create_subscription(String, Topic.SIM_STATUS, self._status, 10)

    @staticmethod
    def _stamp(msg):
        return msg.header.stamp.sec, msg.header.stamp.nanosec

    def _scan(self, msg):
        super()._scan(msg)
        if self.measuring:
            self._scan_arrivals[self._stamp(msg)] = time.monotonic()
            if len(self._scan_arrivals) > 50:
                del self._scan_arrivals[next(iter(self._scan_arrivals))]

    def _map(self, msg):
        super()._map(msg)
        arrived = self._scan_arrivals.pop(self._stamp(msg), None)
        if arrived is not None:
            self.map_latencies.append((time.monotonic() - arrived) * 1000.0)
            self._map_of_scan = arrived

    def _cmd(self, msg):
        super()._cmd(msg)
        if self._map_of_scan is not None and self.measuring:
            self.latencies.append((time.monotonic() - self._map_of_scan) * 1000.0)
            self._map_of_scan = None

    def _status(self, msg):
        if self.measuring:
            self.sim_times.append((time.monotonic(), json.loads(msg.data)['time']))

    def real_time_factor(self):
        if len(self.sim_times) < 2:
            return None
        (w0, s0), (w1, s1) = self.sim_times[0], self.sim_times[-1]
        return (s1 - s0) / max(w1 - w0, 1e-9)


def _measure(procs, seconds, warm_up, label):
    """Spin a probe beside running processes; CPU, memory and control figures."""
    with soak.probing(_GraphProbe) as (probe, executor):
        def spin_for(span):
            soak.spin_beside(executor, procs, span, f'during the {label} run')
        spin_for(warm_up)
        start_cpu = {n: soak.cpu_seconds(p.pid) for n, p in procs.items()}
        probe.measuring = True
        began = time.monotonic()
        while time.monotonic() - began < seconds:
            spin_for(min(1.0, seconds - (time.monotonic() - began)))
            print(f'\rbench graph: {label} {100 * (time.monotonic() - began) / seconds:5.1f} %',
                  end='', file=sys.stderr, flush=True)
        print(file=sys.stderr)
        wall = time.monotonic() - began
        cpu = {n: (soak.cpu_seconds(p.pid) - start_cpu[n]) / wall for n, p in procs.items()}
        rss = {n: soak.rss_mb(p.pid) for n, p in procs.items()}
    gaps = probe.gaps_ms()
    lat, map_lat = np.array(probe.latencies), np.array(probe.map_latencies)
    driving = gaps.size + 1 if gaps.size else 0
    figures = {
        'cpu_fraction': round(sum(cpu.values()), 3),
        'rss_mb': round(sum(rss.values()), 1),
        'control_hz': round(1000.0 / float(np.mean(gaps)), 2) if gaps.size else None,
        'commands_while_driving': int(driving),
        'gap_p99_ms': round(float(np.percentile(gaps, 99)), 1) if gaps.size else None,
        'gap_worst_ms': round(float(gaps.max()), 1) if gaps.size else None,
        'scan_to_command_ms_median': round(float(np.median(lat)), 1) if lat.size else None,
        'scan_to_command_ms_p99': round(float(np.percentile(lat, 99)), 1) if lat.size else None,
        'scan_to_costmap_ms_median': round(float(np.median(map_lat)), 1) if map_lat.size
        else None,
        'real_time_factor': None if probe.real_time_factor() is None
        else round(probe.real_time_factor(), 3),
        'seconds': round(wall, 1),
    }
    return figures, cpu, rss


def _scenario(folder):
    path = soak.scenario_file(folder)
    import yaml
    spec = yaml.safe_load(path.read_text())
    spec['lidar']['rate_hz'] = 10.0           # the Husky's LiDAR
    spec['name'] = 'graph'
    path.write_text(yaml.safe_dump(spec))
    return path


def run_processes(folder, seconds, warm_up):
    scenario = _scenario(folder)
    procs = {name: soak.start_node(name, [], scenario, folder) for name in soak.NODES}
    try:
        figures, cpu, rss = _measure(procs, seconds, warm_up, 'processes')
    finally:
        soak.stop_processes(procs)
    nodes = {n: {'cpu_fraction': round(cpu[n], 3), 'rss_mb': round(rss[n], 1)} for n in cpu}
    figures['remove_nodes_cpu_fraction'] = round(sum(cpu[n] for n in REMOVE_NODES), 3)
    return figures, nodes


def run_one_process(folder, seconds, warm_up):
    scenario = _scenario(folder)
    log = open(folder / 'up.log', 'w')
    args = [sys.executable, '-m', 'remove_nav', 'up', '--scenario', str(scenario),
            '--ros-args', '-p', 'translator.llm.enabled:=false', '-p', 'real_time_factor:=1.0']
    procs = {'up': subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)}
    try:
        figures, _, _ = _measure(procs, seconds, warm_up, 'one process')
    finally:
        soak.stop_processes(procs)
    return figures


def run_lockstep_demo(folder):
    out = folder / 'demo'
    args = [sys.executable, '-m', 'remove_nav', 'demo', '--no-llm', '--out', str(out)]
    started = time.monotonic()
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = 0.0
    while proc.poll() is None:
        try:
            peak = max(peak, soak.rss_mb(proc.pid))
            cpu = soak.cpu_seconds(proc.pid)
        except (FileNotFoundError, ProcessLookupError):
            break
        time.sleep(0.2)
    proc.wait()
    wall = time.monotonic() - started
    summary = json.loads((out / 'summary.json').read_text())
    return {'real_time_factor': summary['real_time_factor'],
            'sim_time_s': summary['sim_time_s'], 'wall_time_s': summary['wall_time_s'],
            'process_wall_s': round(wall, 1), 'cpu_fraction': round(cpu / max(wall, 1e-9), 3),
            'rss_mb': round(peak, 1), 'outcome': summary['outcome']}


def run(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        prog='remove-nav bench graph',
        description='The graph as separate processes, in one process and in the lockstep '
                    'demo: CPU and memory per node, control rate, command gaps, scan-to-command '
                    'latency, real-time factor.')
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='measured seconds per running configuration (default 60)')
    parser.add_argument('--warm-up', type=float, default=20.0, metavar='S',
                        help='seconds before measuring (default 20)')
    parser.add_argument('--configs', default='processes,one_process,lockstep_demo',
                        help='which configurations, comma separated')
    parser.add_argument('--json', metavar='PATH', help='also write the results as JSON')
    args = parser.parse_args(argv)
    configs = [c for c in args.configs.split(',') if c]
    known = ('processes', 'one_process', 'lockstep_demo')
    if args.seconds <= 0 or args.warm_up < 0 or not configs or set(configs) - set(known):
        parser.error(f'--seconds must be > 0, --warm-up >= 0, --configs among {known}')
    folder = pathlib.Path(tempfile.mkdtemp(prefix='remove_nav_graph_'))
    results = {'configs': {}, 'nodes': {}}
    if 'processes' in configs:
        results['configs']['processes'], results['nodes'] = run_processes(
            folder, args.seconds, args.warm_up)
    if 'one_process' in configs:
        results['configs']['one_process'] = run_one_process(folder, args.seconds, args.warm_up)
    if 'lockstep_demo' in configs:
        results['configs']['lockstep_demo'] = run_lockstep_demo(folder)
    lines = [f'{"config":<14} {"cpu":>6} {"rss MB":>7} {"ctrl Hz":>8} {"gap p99":>8} '
             f'{"worst":>7} {"scan->cmd":>10} {"x real time":>11}']
    for name, r in results['configs'].items():
        def f(key, fmt):
            value = r.get(key)
            return format(value, fmt) if value is not None else '-'
        lines.append(f'{name:<14} {f("cpu_fraction", ".3f"):>6} {f("rss_mb", ".0f"):>7} '
                     f'{f("control_hz", ".2f"):>8} {f("gap_p99_ms", ".1f"):>8} '
                     f'{f("gap_worst_ms", ".1f"):>7} {f("scan_to_command_ms_median", ".1f"):>10} '
                     f'{f("real_time_factor", ".2f"):>11}')
    if results['nodes']:
        lines.append('')
        lines.append(f'{"node":<20} {"cpu":>6} {"rss MB":>7}')
        for name, r in results['nodes'].items():
            lines.append(f'{name:<20} {r["cpu_fraction"]:>6.3f} {r["rss_mb"]:>7.0f}')
    targets = {}
    if 'processes' in results['configs']:
        total = results['configs']['processes']['remove_nodes_cpu_fraction']
        targets['remove_nodes_cpu_fraction'] = {'target': TARGET_REMOVE_CPU, 'measured': total,
                                                'met': total <= TARGET_REMOVE_CPU}
    if 'lockstep_demo' in results['configs']:
        rtf = results['configs']['lockstep_demo']['real_time_factor']
        targets['lockstep_real_time_factor'] = {'target': TARGET_LOCKSTEP_RTF, 'measured': rtf,
                                                'met': rtf >= TARGET_LOCKSTEP_RTF}
    results['targets'] = targets
    lines.append('')
    for key, t in targets.items():
        lines.append(f'{key}: {t["measured"]} (target {t["target"]}) '
                     f'{"met" if t["met"] else "NOT met"}')
    print('\n'.join(lines))
    write_json(args.json, results)
    return results


if __name__ == '__main__':
    run()
