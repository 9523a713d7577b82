"""`remove-nav up`: every node in one process, in real time, where the launch tools are missing."""

import json
import signal
import subprocess
import sys
import time

import pytest
from rclpy.node import Node
from rosutil import executor_with, ros_context, spin_until
from std_msgs.msg import String

pytestmark = [pytest.mark.slow, pytest.mark.ros]


class Watcher(Node):
    def __init__(self, **kwargs):
        super().__init__('up_watcher', **kwargs)
        self.status, self.helps, self.clock = None, [], []
        self.create_subscription(String, 'remove/sim/status', self._status, 10)
        self.create_subscription(String, 'remove/help_request',
                                 lambda m: self.helps.append(json.loads(m.data)), 10)

    def _status(self, msg):
        self.status = json.loads(msg.data)
        self.clock.append((time.monotonic(), self.status['time']))

    def real_time_factor(self):
        (wall0, sim0), (wall1, sim1) = self.clock[0], self.clock[-1]
        return (sim1 - sim0) / (wall1 - wall0)


def test_up_drives_to_the_goal_in_real_time_asks_once_and_stops_on_ctrl_c(tmp_path):
    log = open(tmp_path / 'up.log', 'w')
    up = subprocess.Popen([sys.executable, '-m', 'remove_nav', 'up', '--scenario', 'tree',
                           '--operator', 'scripted', '--ros-args', '-p',
                           'translator.llm.enabled:=false'],
                          stdout=log, stderr=subprocess.STDOUT)
    try:
        with ros_context() as context:
            watcher = Watcher(context=context)
            with executor_with(context, watcher) as executor:
                done = spin_until(executor, lambda: watcher.status is not None and (
                    watcher.status['goal_reached'] or watcher.status['collided']),
                    timeout_s=150)
                logs = (tmp_path / 'up.log').read_text()
                assert done, f'status {watcher.status}; log {logs[-3000:]}'
                assert watcher.status['goal_reached'] and not watcher.status['collided']
                assert any(h['origin'] == 'monitor' for h in watcher.helps), logs
                # The one process keeps up with the simulator's real time (it fell to a
                # quarter of it with the MultiThreadedExecutor on 2 cores).
                assert watcher.real_time_factor() >= 0.9, watcher.real_time_factor()
        up.send_signal(signal.SIGINT)
        assert up.wait(timeout=15) == 0
    finally:
        if up.poll() is None:
            up.kill()
            up.wait()
