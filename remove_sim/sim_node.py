"""
``husky_sim``: the PyBullet Husky world as a ROS node, standing in for the robot.

Publishes ``scan`` (sensor-data QoS, at the scenario's LiDAR rate), ``odom`` (with twist),
``/clock`` (sim time), ``goal_pose`` (transient local) and ``remove/sim/status`` (JSON);
subscribes ``cmd_vel`` (TwistStamped by default, as Clearpath's Jazzy Husky; Twist by
parameter) and holds zero velocity when no command arrived within a timeout. Like
nav2_loopback_sim, the node only moves messages; the physics lives in :mod:`remove_sim.world`.
"""

import dataclasses
from typing import Dict, List, Tuple

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from remove_nav import conversions
from remove_nav.core.protocol import SIM_STATUS_SCHEMA, STATE_SCHEMA, Topic
from remove_nav.core.settings import ConfigError, setting, Settings
from remove_nav.fleet import Fleet, topic
from remove_nav.graph import refuse_beside_a_platform
from remove_nav.nodes import Diagnostics, diagnostics_setting, OK, Reasons, run_node
from remove_nav.params import declare_settings
from remove_sim.husky_operator import REPLY_DELAY_S, ReplySchedule, ScriptedOperator
from remove_sim.operators import make_operator, OPERATORS
from remove_sim.scenario import load_scenario
from remove_sim.world import HuskyConfig, HuskyWorld
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String


@dataclasses.dataclass(frozen=True)
class SimNodeConfig(Settings):
    """Parameters of the ``husky_sim`` node."""

    scenario: str = setting('scenario2', 'Scenario name (config/scenarios) or YAML path.',
                            read_only=True)
    seed: int = setting(0, 'Seed of the scenario randomisation and LiDAR noise.', low=0,
                        read_only=True)
    real_time_factor: float = setting(
        1.0, 'Sim seconds per wall second; 0 runs as fast as the machine allows.', low=0.0,
        high=1000.0)
    tick_hz: float = setting(40.0, 'Sim loop rate in sim time [Hz]: odom is published every '
                             'tick; must divide the physics rate.',
                             low=1.0, high=1000.0, read_only=True)
    clock_hz: float = setting(
        20.0, '/clock rate in sim time [Hz]: at least the control rate (sim-time timers fire '
              'on /clock), and no more: every node with use_sim_time handles every /clock '
              'message; must divide tick_hz. (The in-process lockstep driver publishes it '
              'once per control period.)', low=1.0, high=1000.0, read_only=True)
    lockstep_hz: float = setting(
        0.0, 'Lockstep with the controller: at every 1/lockstep_hz of sim time, while the '
             'last cmd_vel drove the base, wait for the next before going on (runs as fast as '
             'the whole graph allows); 0: free-running.', low=0.0, high=1000.0,
        read_only=True)
    lockstep_timeout_s: float = setting(
        1.0, 'Longest wall-clock wait for a cmd_vel in lockstep; then the sim goes on (and '
             'the command timeout applies) [s].', low=0.01, high=60.0)
    cmd_vel_timeout_s: float = setting(0.5, 'Hold zero velocity when the last cmd_vel is older '
                                       'than this, in sim time [s].', low=0.01, high=10.0)
    cmd_vel_stamped: bool = setting(True, 'Subscribe cmd_vel as TwistStamped (true) or Twist.',
                                    read_only=True)
    status_rate_hz: float = setting(5.0, 'remove/sim/status rate in sim time [Hz].', low=0.1,
                                    high=100.0)
    odom_frame: str = setting('odom', 'Odometry frame (REP-105).', read_only=True)
    base_frame: str = setting('base_link', 'Robot body frame (REP-105); the scan frame too.',
                              read_only=True)
    gui: bool = setting(False, 'Open the PyBullet GUI (needs a display).', read_only=True)
    husky: HuskyConfig = setting(HuskyConfig(), 'The simulated base.')
    platform_wait_s: float = setting(
        1.0, 'Before starting, watch the graph this long for a robot already publishing odom or '
             'scan in this namespace, and refuse to run beside one; the check goes on every '
             'second after [s, wall clock].', low=0.0, high=30.0, read_only=True)
    diagnostics_topic: str = diagnostics_setting()

    def check(self):
        ratio = self.husky.physics_rate_hz / self.tick_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f'tick_hz ({self.tick_hz}) must divide husky.physics_rate_hz '
                              f'({self.husky.physics_rate_hz}) into whole sub-steps')
        ratio = self.tick_hz / self.clock_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f'clock_hz ({self.clock_hz}) must divide tick_hz ({self.tick_hz}):'
                              ' /clock goes out on whole ticks')
        ratio = self.clock_hz / self.lockstep_hz if self.lockstep_hz > 0 else 1.0
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1.0 - 1e-9:
            raise ConfigError(f'lockstep_hz ({self.lockstep_hz}) must divide clock_hz '
                              f'({self.clock_hz}): the controller ticks on /clock')


class HuskySimNode(Node):
    """The simulated Husky: physics and LiDAR in, ROS topics out."""

    def __init__(self, driven: bool = False, **kwargs):
        """
        Declare the parameters, load the scenario's world and make the topics.

        :param driven: no loop of its own: a lockstep driver in the same process calls
            :meth:`publish_odometry`, :meth:`publish_scan`, :meth:`publish_clock` and
            :meth:`advance` (:func:`remove_nav.runners.bringup.lockstep`).
        """
        super().__init__('husky_sim', **kwargs)
        self.config = declare_settings(self, SimNodeConfig)
        cfg = self.config
        if not driven:
            refuse_beside_a_platform(self, wait_s=cfg.platform_wait_s)
        self.world = HuskyWorld(load_scenario(cfg.scenario), seed=cfg.seed, gui=cfg.gui,
                                husky=cfg.husky)
        scenario = self.world.scenario
        self._tick = 1.0 / cfg.tick_hz
        self._scan_period = 1.0 / scenario.lidar.rate_hz
        self._next_scan = 0.0
        self._next_clock = 0.0
        self._next_status = 0.0
        self._cmd = (0.0, 0.0)
        self._cmd_time = None
        self._timed_out_logged = False
        self._reported = set()

        self.scan_pub = self.create_publisher(
            LaserScan, 'scan', qos_profile_sensor_data)
        self.odom_pub = self.create_publisher(Odometry, 'odom', 10)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.goal_pub = self.create_publisher(PoseStamped, 'goal_pose', latched)
        self.status_pub = self.create_publisher(String, Topic.SIM_STATUS, 10)
        self.reasons = Reasons(self.get_logger())
        self.create_subscription(conversions.velocity_type(cfg.cmd_vel_stamped), 'cmd_vel',
                                 self.reasons.guard('cmd-failed', 'cmd_vel', self._on_cmd_vel),
                                 10)
        self.goal_pub.publish(conversions.pose_stamped_msg(
            scenario.goal.x, scenario.goal.y, 0.0, 0.0, cfg.odom_frame))
        self._lockstep = 1.0 / cfg.lockstep_hz if cfg.lockstep_hz > 0 else None
        self._next_control = self._lockstep or 0.0
        self._cmd_seen = False
        self._free = False
        self._waiting_since = None
        period = self._tick / cfg.real_time_factor if cfg.real_time_factor > 0 else 1e-4
        if self._lockstep is not None and cfg.real_time_factor == 0:
            # Polling for the controller's answer: often enough, without starving the
            # other nodes of the process of the interpreter.
            period = 1e-3
        if not driven:
            # The sim drives sim time, so its own loop runs on the steady wall clock.
            self.create_timer(period, self._on_tick,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._publish_sensors(scan=True)
        self.diagnostics = Diagnostics(self, self._diagnose, topic=cfg.diagnostics_topic)
        self.get_logger().info(
            f'scenario {scenario.name!r} (seed {cfg.seed}): start ({scenario.start.x:.2f}, '
            f'{scenario.start.y:.2f}), goal ({scenario.goal.x:.2f}, {scenario.goal.y:.2f}), '
            f'{len(scenario.obstacles)} obstacles, real-time factor '
            f'{cfg.real_time_factor or "max"}')

    def _diagnose(self):
        refuse_beside_a_platform(self)        # a robot that appeared later: stop at once
        return [('simulation', OK, f'{self.world.scenario.name} at t={self.world.time:.1f} s',
                 {'collided': self.world.collided, 'goal_reached': self.world.goal_reached})]

    def _on_cmd_vel(self, msg):
        v, omega = conversions.twist_values(msg)
        self._cmd_seen = True
        self._cmd = (v, omega)
        self._cmd_time = self.world.time
        self._timed_out_logged = False

    def _command(self):
        if self._cmd_time is None or \
                self.world.time - self._cmd_time > self.config.cmd_vel_timeout_s:
            if self._cmd_time is not None and not self._timed_out_logged:
                self.get_logger().warn(
                    f'no cmd_vel for {self.config.cmd_vel_timeout_s} s: holding zero velocity')
                self._timed_out_logged = True
            return 0.0, 0.0
        return self._cmd

    def _on_tick(self):
        if self._lockstep is None:
            self._advance()
            return
        # Lockstep: run to the next control instant, then wait for the controller's command.
        while self.world.time + 1e-9 < self._next_control:
            self._advance()
        # A stopped controller may fall silent (the policy does, so a joystick can drive):
        # wait for a command only while the last one drove the base.
        if not self._cmd_seen and not self._free and self._cmd != (0.0, 0.0):
            now = self.get_clock().now().nanoseconds * 1e-9
            if self._waiting_since is None:
                self._waiting_since = now
            if now - self._waiting_since < self.config.lockstep_timeout_s:
                return
            # The controller is gone: run free (its command timeout stops the base) until
            # it speaks again.
            self._free = True
            self.get_logger().warn(f'lockstep: no cmd_vel for {self.config.lockstep_timeout_s}'
                                   ' s, running free until one arrives')
        if self._cmd_seen:
            self._free = False
        self._cmd_seen = False
        self._waiting_since = None
        self._next_control += self._lockstep
        self._advance()

    def _advance(self):
        v, omega = self._command()
        self.world.step(v, omega, self._tick)
        self._publish_sensors(scan=self.scan_due)
        self._after_step()

    def _after_step(self):
        if self.world.time + 1e-9 >= self._next_status:
            self._next_status += 1.0 / self.config.status_rate_hz
            self.status_pub.publish(conversions.json_msg(self.status()))
        self._report_events()

    def _publish_sensors(self, scan: bool):
        if self.world.time + 1e-9 >= self._next_clock:
            self._next_clock += 1.0 / self.config.clock_hz
            self.publish_clock()
        self.publish_odometry()
        if scan:
            self.publish_scan()

    def publish_clock(self):
        self.clock_pub.publish(conversions.clock_msg(self.world.time))

    def publish_odometry(self):
        world, cfg = self.world, self.config
        x, y, yaw = world.pose()
        v, omega = world.velocity()
        self.odom_pub.publish(conversions.odometry_msg(
            x, y, yaw, v, omega, world.time, cfg.odom_frame, cfg.base_frame))

    @property
    def scan_due(self) -> bool:
        return self.world.time + 1e-9 >= self._next_scan

    def publish_scan(self):
        world, cfg = self.world, self.config
        self._next_scan += self._scan_period
        s = world.scan()
        self.scan_pub.publish(conversions.laser_scan_msg(
            s.ranges, s.angle_min, s.angle_increment, s.range_min, s.range_max, world.time,
            cfg.base_frame, self._scan_period))

    def advance(self, period: float):
        """
        Move the world one control period under the latest command (driven lockstep).

        As the in-process runner does: one :meth:`~remove_sim.world.HuskyWorld.step` per period.
        """
        v, omega = self._command()
        self.world.step(v, omega, period)
        self._after_step()

    def status(self) -> dict:
        """Return the ``remove/sim/status/v1`` payload."""
        w = self.world
        x, y, yaw = w.pose()
        return {'schema': SIM_STATUS_SCHEMA, 'scenario': w.scenario.name, 'time': round(w.time, 4),
                'pose': {'x': x, 'y': y, 'yaw': yaw},
                'goal': {'x': w.scenario.goal.x, 'y': w.scenario.goal.y},
                'distance_to_goal': w.distance_to_goal,
                'distance_travelled': w.distance_travelled,
                'collided': w.collided, 'collided_with': w.collided_with,
                'goal_reached': w.goal_reached, 'timed_out': w.timed_out}

    def _report_events(self):
        w = self.world
        for event, happened, text in (
                ('collision', w.collided, f'collision with {w.collided_with!r}'),
                ('goal', w.goal_reached, 'goal reached'),
                ('timeout', w.timed_out, f'time limit {w.scenario.time_limit_s} s passed')):
            if happened and event not in self._reported:
                self._reported.add(event)
                self.get_logger().info(f't={w.time:.2f} s: {text}')

    def destroy_node(self):
        self.world.close()
        super().destroy_node()


@dataclasses.dataclass(frozen=True)
class OperatorNodeConfig(Settings):
    """Parameters of the ``scripted_operator`` node (the simulated person in the loop)."""

    scenario: str = setting('scenario2', 'Scenario it knows the ground truth of (the same as '
                            'husky_sim).', read_only=True)
    seed: int = setting(0, 'Scenario seed (the same as husky_sim) and phrasing seed.', low=0,
                        read_only=True)
    knows: str = setting('scripted', "What the person knows: scripted (the scenario's ground "
                         'truth, as if standing beside the robot) or described (only what each '
                         'help request says the robot sees, and its own earlier answers).',
                         choices=OPERATORS, read_only=True)
    reply_delay_s: float = setting(REPLY_DELAY_S, 'Time it takes to answer, in sim time [s].',
                                   low=0.0, high=60.0)
    platform_wait_s: float = setting(
        1.0, 'Before starting, watch the graph this long for a robot already publishing odom or '
             'scan in this namespace, and refuse to run beside one; the check goes on every '
             'second after [s, wall clock].', low=0.0, high=30.0, read_only=True)
    diagnostics_topic: str = diagnostics_setting()


class ScriptedOperatorNode(Node):
    """
    Answers help requests in words on ``remove/instruction``.

    From the scenario's ground truth (:class:`remove_sim.husky_operator.ScriptedOperator`), or
    with ``knows: described`` from what the request says the robot sees
    (:class:`remove_sim.described_operator.DescribedOperator`); this node only waits for a
    request, looks up the robot's pose (odometry) and speaks.
    """

    def __init__(self, **kwargs):
        super().__init__('scripted_operator', **kwargs)
        self.config = declare_settings(self, OperatorNodeConfig)
        # It answers from the simulator's ground truth: beside a real robot, never.
        refuse_beside_a_platform(self, allowed=('husky_sim',), wait_s=self.config.platform_wait_s)
        scenario = load_scenario(self.config.scenario).sample(self.config.seed)
        self.operator = make_operator(self.config.knows, scenario.obstacles,
                                      (scenario.goal.x, scenario.goal.y), seed=self.config.seed)
        self._request = None
        self.answers = []
        self.schedule = ReplySchedule(self.config.reply_delay_s)
        self._pose = None
        self.pub = self.create_publisher(String, Topic.INSTRUCTION, 10)
        self.reasons = Reasons(self.get_logger())
        self.create_subscription(String, Topic.HELP_REQUEST, self.reasons.guard(
            'help-failed', 'help request', self._on_help), 10)
        self.create_subscription(Odometry, 'odom', self._on_odom, 10)
        self.create_timer(0.05, self._on_timer)
        self.diagnostics = Diagnostics(self, self._diagnose, topic=self.config.diagnostics_topic)

    def _diagnose(self):
        refuse_beside_a_platform(self, allowed=('husky_sim',))
        return [('operator', OK, f'{len(self.answers)} answers given',
                 {'scenario': self.config.scenario, 'answers': len(self.answers)})]

    def _on_odom(self, msg):
        self._pose, _ = conversions.odometry_pose(msg)

    def _on_help(self, msg):
        try:
            request = conversions.help_request_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warn(f'help request ignored: {exc}')
            return
        if self.schedule.hear(request, self.get_clock().now().nanoseconds * 1e-9):
            self._request = request

    def _on_timer(self):
        if self._pose is None or not self.schedule.due(
                self.get_clock().now().nanoseconds * 1e-9):
            return
        answer = self.operator.reply(self._request or {}, self._pose)
        self.answers.append(answer)
        self.get_logger().info(f'operator says: {answer.text!r}')
        self.pub.publish(String(data=answer.text))


class FleetOperatorNode(Node):
    """
    The scripted person looking after a fleet: one person, one answer at a time.

    It serves every robot of :class:`remove_nav.fleet.Fleet` (the fleet console's
    bookkeeping): it takes the request that has waited longest, spends ``reply_delay_s`` of
    sim time answering it (the rest queue meanwhile), and says the words of that robot's own
    :class:`~remove_sim.husky_operator.ScriptedOperator` (its world's ground truth, where the
    robot is by its odometry) on that robot's ``remove/instruction``. It keeps what a fleet report
    needs: per robot the waits, and which words went where.

    :param robots: ``{namespace: (scenario name, seed)}`` of the robots it looks after.
    :param reply_delay_s: the time one answer takes [s of sim time].
    """

    def __init__(self, robots: Dict[str, Tuple[str, int]], reply_delay_s: float = REPLY_DELAY_S,
                 **kwargs):
        super().__init__('fleet_operator', **kwargs)
        self.fleet = Fleet()
        self.reasons = Reasons(self.get_logger())
        self.fleet.discovered(robots)
        self.reply_delay_s = float(reply_delay_s)
        self.operators, self.publishers_ = {}, {}
        self.waited: Dict[str, List[float]] = {ns: [] for ns in robots}
        self.said: List[Tuple[str, str]] = []        # (namespace, words), in order
        self.busy_s = 0.0
        self._answering = None                         # (request, done at)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for ns, (scenario, seed) in robots.items():
            world = load_scenario(scenario).sample(seed)
            self.operators[ns] = ScriptedOperator(world.obstacles, (world.goal.x, world.goal.y),
                                                  seed=seed)
            self.publishers_[ns] = self.create_publisher(String, topic(ns, Topic.INSTRUCTION),
                                                         10)
            self.create_subscription(String, topic(ns, Topic.HELP_REQUEST), self.reasons.guard(
                (ns, 'help'), f'help request from {ns}', lambda m, ns=ns: self._on_help(ns, m)),
                10)
            self.create_subscription(String, topic(ns, Topic.STATE), self.reasons.guard(
                (ns, 'state'), f'state from {ns}', lambda m, ns=ns: self._on_state(ns, m)),
                latched)
            self.create_subscription(Odometry, topic(ns, Topic.ODOM),
                                     lambda m, ns=ns: self._on_odom(ns, m), 10)
        self._poses = {}
        self.create_timer(0.05, self._on_timer)

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_help(self, ns, msg):
        self.fleet.on_help(ns, conversions.help_request_from_msg(msg), self.now())

    def _on_state(self, ns, msg):
        self.fleet.on_state(ns, conversions.parse_json_msg(msg, STATE_SCHEMA))

    def _on_odom(self, ns, msg):
        self._poses[ns], _ = conversions.odometry_pose(msg)

    def _on_timer(self):
        t = self.now()
        if self._answering is not None:
            request, done = self._answering
            if t + 1e-6 < done:
                return
            self._answering = None
            self.busy_s += self.reply_delay_s
            pose = self._poses.get(request.robot, (0.0, 0.0, 0.0))
            answer = self.operators[request.robot].answer(pose)
            self.fleet.answered(request.robot)
            self.waited[request.robot].append(round(t - request.heard_at, 3))
            self.said.append((request.robot, answer.text))
            self.get_logger().info(f'to {request.robot}: {answer.text!r}')
            self.publishers_[request.robot].publish(String(data=answer.text))
            return
        waiting = self.fleet.open_requests()
        if waiting:
            self._answering = (waiting[0], t + self.reply_delay_s)


def main(args=None):
    # Its loop runs on a steady-clock timer: the SingleThreadedExecutor fires it.
    run_node(HuskySimNode, 'husky_sim', args, events=False)


def operator_main(args=None):
    run_node(ScriptedOperatorNode, 'scripted_operator', args)


if __name__ == '__main__':
    main()
