"""
The PyBullet Husky world: a skid-steer base, a planar LiDAR and the scenario's obstacles.

The base follows the commanded ``(v, omega)`` through the skid-steer kinematics of Clearpath's
A200 (wheel speeds limited, acceleration limited) and is moved by setting its velocity every
physics sub-step; contacts with solid obstacles are resolved by Bullet, so a wall stops the
robot. The wheels do not touch the ground in the physics: a skid-steer base on Bullet's
friction model turns at a fraction of the commanded rate (measured here: 0.15 rad/s for a
1.0 rad/s command), which no wheel odometry on a real Husky would report either.

Collision groups keep the three kinds of body apart: the robot collides only with solid
obstacles; pliable ones (curtains, table cloths) are hit by LiDAR rays but not by the robot;
rays never hit the robot's own body, whatever the scan height.
"""

import contextlib
import ctypes
import dataclasses
import math
import os
import sys
from typing import Optional

import numpy as np

from remove_nav.core import husky
from remove_nav.core.settings import setting, Settings
from remove_sim.scenario import Obstacle, Scenario

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def _quiet_stdout():
    """Silence Bullet's C-level URDF warnings (links without inertia), which are harmless."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers until exit otherwise, past the redirect
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


with _quiet_stdout():  # pybullet prints its build time on import
    import pybullet
    import pybullet_data
    from pybullet_utils import bullet_client

GROUP_SOLID = 1
GROUP_PLIABLE = 4
GROUP_ROBOT = 8
RAY_MASK = GROUP_SOLID | GROUP_PLIABLE


@dataclasses.dataclass(frozen=True)
class HuskyConfig(Settings):
    """
    The simulated Clearpath Husky A200, with the values of Clearpath's ROS 2 Jazzy controller.

    They are those of ``clearpath_control/config/a200/control/diff_4wd.yaml``:
    ``wheel_separation`` 0.555, ``wheel_separation_multiplier`` 1.875, ``wheel_radius`` 0.1651,
    ``linear.x`` and ``angular.z`` ``max_velocity`` 1.0 and ``max_acceleration`` 1.0.

    ``diff_drive_controller`` turns a command into wheel speeds with the separation times its
    multiplier (1.04 m: a skid-steer base slips as it turns, so its wheels must turn faster
    than a two-wheeled base's would), and so does this model's wheel-speed limit.
    """

    max_linear_speed: float = setting(
        husky.MAX_LINEAR_SPEED, 'Largest |v| the base accepts [m/s].', low=0.0, high=2.0)
    max_angular_speed: float = setting(
        husky.MAX_ANGULAR_SPEED, 'Largest |omega| the base accepts [rad/s].', low=0.0, high=4.0)
    max_linear_accel: float = setting(
        husky.MAX_LINEAR_ACCEL, 'Linear acceleration limit [m/s^2].', low=0.1, high=20.0)
    max_angular_accel: float = setting(
        husky.MAX_ANGULAR_ACCEL, 'Angular acceleration limit [rad/s^2].', low=0.1, high=40.0)
    wheel_separation: float = setting(
        husky.WHEEL_SEPARATION, 'Distance between left and right wheels [m] '
        "(diff_drive_controller's wheel_separation).", low=0.1, high=2.0)
    wheel_separation_multiplier: float = setting(
        husky.WHEEL_SEPARATION_MULTIPLIER, 'Skid-steer slip: the controller turns a command '
        'into wheel speeds with wheel_separation times this (Clearpath A200: 1.875).', low=0.5,
        high=5.0)
    wheel_radius: float = setting(husky.WHEEL_RADIUS, 'Wheel radius used by the skid-steer '
                                  'model [m].', low=0.05, high=0.5)
    physics_rate_hz: float = setting(240.0, 'Physics sub-steps per simulated second [Hz].',
                                     low=60.0, high=2000.0)
    urdf: str = setting('husky/husky.urdf', 'Robot URDF, relative to pybullet_data.')
    body_radius: float = setting(0.58, 'Radius of a circle around the footprint [m] '
                                 '(half the diagonal of the 1.0 x 0.57 m chassis).', low=0.1,
                                 high=2.0)

    @property
    def track(self) -> float:
        """Return the separation the controller computes wheel speeds by [m]: 1.04 for the A200."""
        return self.wheel_separation * self.wheel_separation_multiplier

    @property
    def max_wheel_speed(self) -> float:
        """Wheel angular speed limit [rad/s]: what full linear speed needs."""
        return self.max_linear_speed / self.wheel_radius


WHEEL_JOINTS = (2, 3, 4, 5)  # front_left, front_right, rear_left, rear_right (the URDF's order)


@dataclasses.dataclass(frozen=True)
class Scan:
    """
    One LaserScan's worth of data (REP-117: +inf no return, -inf closer than range_min).

    :param ranges: (N,) float32 [m], beam i at ``angle_min + i * angle_increment``.
    """

    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    time: float

    @property
    def angle_max(self) -> float:
        return self.angle_min + (len(self.ranges) - 1) * self.angle_increment


class HuskyWorld:
    """
    A scenario instantiated in its own PyBullet client (DIRECT unless ``gui``).

    ::

        world = HuskyWorld(load_scenario('scenario2'), seed=0)
        scan = world.scan()
        world.step(0.5, 0.0, 0.05)
        x, y, yaw = world.pose()
    """

    def __init__(self, scenario: Scenario, seed: Optional[int] = 0, gui: bool = False,
                 husky: HuskyConfig = HuskyConfig()):
        self.spec = scenario
        self.scenario = scenario.sample(seed)
        self.husky = husky
        self.time = 0.0
        self.collided = False
        self.collided_with = ''
        self.goal_reached = False
        self.distance_travelled = 0.0
        self._rng = np.random.default_rng(None if seed is None else seed + 7919)
        self._v = 0.0
        self._omega = 0.0
        self._dt = 1.0 / husky.physics_rate_hz
        self._gui = gui
        with _quiet_stdout():
            self._client = bullet_client.BulletClient(
                connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        self._cid = self._client._client
        c = self._client
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        c.setGravity(0.0, 0.0, 0.0)
        c.setTimeStep(self._dt)
        start = self.scenario.start
        with _quiet_stdout():
            self._plane = c.loadURDF('plane.urdf')
            self._robot = c.loadURDF(husky.urdf, [start.x, start.y, 0.0],
                                     c.getQuaternionFromEuler([0.0, 0.0, start.yaw]))
        c.setCollisionFilterGroupMask(self._plane, -1, 0, 0)
        for link in range(-1, c.getNumJoints(self._robot)):
            c.setCollisionFilterGroupMask(self._robot, link, GROUP_ROBOT, GROUP_SOLID)
            c.changeDynamics(self._robot, link, linearDamping=0.0, angularDamping=0.0)
        self._wheel_angles = np.zeros(4)
        self._solid_ids = {}
        self._bodies = []
        for obstacle in self.scenario.obstacles:
            body = self._add_obstacle(obstacle)
            self._bodies.append(body)
            if obstacle.solid:
                self._solid_ids[body] = obstacle.name or obstacle.shape
        lidar = self.scenario.lidar
        angles = lidar.angle_min + np.arange(lidar.beams) * lidar.angle_increment
        self._beam_dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        # Bullet's broadphase only knows the bodies after one collision pass: without it the
        # first scan sees nothing.
        c.performCollisionDetection()
        self._xy = np.array([start.x, start.y])
        self._check_goal()

    # --- construction -------------------------------------------------------------------
    def _add_obstacle(self, ob: Obstacle) -> int:
        c = self._client
        if ob.shape == 'cylinder':
            col = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=ob.radius,
                                         height=ob.height)
            vis = c.createVisualShape(pybullet.GEOM_CYLINDER, radius=ob.radius,
                                      length=ob.height, rgbaColor=self._colour(ob))
        else:
            half = [ob.size[0] / 2, ob.size[1] / 2, ob.size[2] / 2]
            col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                      rgbaColor=self._colour(ob))
        body = c.createMultiBody(0.0, col, vis, [ob.x, ob.y, ob.height / 2.0],
                                 c.getQuaternionFromEuler([0.0, 0.0, ob.yaw]))
        if ob.solid:
            c.setCollisionFilterGroupMask(body, -1, GROUP_SOLID, GROUP_ROBOT | GROUP_SOLID)
        else:
            # Non-zero mask so rays still test against it; the robot's mask excludes it.
            c.setCollisionFilterGroupMask(body, -1, GROUP_PLIABLE, GROUP_SOLID)
        return body

    @staticmethod
    def _colour(ob: Obstacle):
        return [0.45, 0.45, 0.5, 1.0] if ob.solid else [0.95, 0.55, 0.15, 0.5]

    # --- state ---------------------------------------------------------------------------
    def pose(self):
        """``(x, y, yaw)`` of base_link in the odom frame [m, m, rad]."""
        pos, orn = pybullet.getBasePositionAndOrientation(self._robot, physicsClientId=self._cid)
        yaw = pybullet.getEulerFromQuaternion(orn)[2]
        return float(pos[0]), float(pos[1]), float(yaw)

    def velocity(self):
        """``(v, omega)`` the base is actually moving with [m/s, rad/s], body frame."""
        lin, ang = self._client.getBaseVelocity(self._robot)
        _, _, yaw = self.pose()
        v = lin[0] * math.cos(yaw) + lin[1] * math.sin(yaw)
        return float(v), float(ang[2])

    @property
    def goal(self):
        return self.scenario.goal.x, self.scenario.goal.y

    @property
    def distance_to_goal(self) -> float:
        x, y, _ = self.pose()
        return math.hypot(self.scenario.goal.x - x, self.scenario.goal.y - y)

    @property
    def timed_out(self) -> bool:
        return self.time >= self.scenario.time_limit_s

    # --- commands ------------------------------------------------------------------------
    def _skid_steer(self, v, omega):
        """Clamp a command to the base's limits through its wheel speeds."""
        h = self.husky
        v = float(np.clip(v, -h.max_linear_speed, h.max_linear_speed))
        omega = float(np.clip(omega, -h.max_angular_speed, h.max_angular_speed))
        left = (v - omega * h.track / 2.0) / h.wheel_radius
        right = (v + omega * h.track / 2.0) / h.wheel_radius
        peak = max(abs(left), abs(right))
        if peak > h.max_wheel_speed:
            # Scale both sides together so the path's curvature is kept.
            left, right = left * h.max_wheel_speed / peak, right * h.max_wheel_speed / peak
        v = (left + right) * h.wheel_radius / 2.0
        omega = (right - left) * h.wheel_radius / h.track
        return v, omega

    def step(self, v: float, omega: float, dt: float):
        """
        Advance ``dt`` seconds under the command ``(v, omega)`` [m/s, rad/s], clamped to limits.

        Non-finite commands are treated as zero. Time advances in whole physics sub-steps.
        """
        if not (math.isfinite(v) and math.isfinite(omega)):
            v, omega = 0.0, 0.0
        if dt <= 0 or not math.isfinite(dt):
            raise ValueError(f'dt must be a positive number of seconds, got {dt}')
        target_v, target_omega = self._skid_steer(v, omega)
        h = self.husky
        dv_max, dw_max = h.max_linear_accel * self._dt, h.max_angular_accel * self._dt
        cid, robot, dt_sub = self._cid, self._robot, self._dt
        reset_velocity, step_simulation = pybullet.resetBaseVelocity, pybullet.stepSimulation
        # Heading is read once and advanced analytically between sub-steps; a contact that
        # turns the robot is picked up at the next call.
        yaw = self.pose()[2]
        substeps = max(1, int(round(dt / dt_sub)))
        for _ in range(substeps):
            self._v += min(max(target_v - self._v, -dv_max), dv_max)
            self._omega += min(max(target_omega - self._omega, -dw_max), dw_max)
            heading = yaw + 0.5 * self._omega * dt_sub
            reset_velocity(robot, [self._v * math.cos(heading), self._v * math.sin(heading), 0.0],
                           [0.0, 0.0, self._omega], physicsClientId=cid)
            step_simulation(physicsClientId=cid)
            yaw += self._omega * dt_sub
        self.time += substeps * self._dt
        self._settle(substeps * self._dt)
        self._check_contacts()
        self._check_goal()

    def _settle(self, elapsed):
        """Keep the base upright on the ground: a contact may tip it in the weightless world."""
        c = self._client
        pos, orn = c.getBasePositionAndOrientation(self._robot)
        roll, pitch, yaw = c.getEulerFromQuaternion(orn)
        if abs(roll) > 1e-4 or abs(pitch) > 1e-4 or abs(pos[2]) > 1e-4:
            c.resetBasePositionAndOrientation(self._robot, [pos[0], pos[1], 0.0],
                                              c.getQuaternionFromEuler([0.0, 0.0, yaw]))
        xy = np.array(pos[:2])
        self.distance_travelled += float(np.linalg.norm(xy - self._xy))
        self._xy = xy
        if self._gui:
            self._spin_wheels(elapsed)

    def _spin_wheels(self, elapsed):
        h = self.husky
        left = (self._v - self._omega * h.track / 2) / h.wheel_radius
        right = (self._v + self._omega * h.track / 2) / h.wheel_radius
        self._wheel_angles += np.array([left, right, left, right]) * elapsed
        for joint, angle in zip(WHEEL_JOINTS, self._wheel_angles):
            self._client.resetJointState(self._robot, joint, float(angle))

    def _check_contacts(self):
        if self.collided or not self._solid_ids:
            return
        for contact in self._client.getContactPoints(bodyA=self._robot):
            other = contact[2]
            if other in self._solid_ids and contact[8] < 0.005:
                self.collided = True
                self.collided_with = self._solid_ids[other]
                return

    def _check_goal(self):
        if not self.goal_reached and self.distance_to_goal <= self.scenario.goal_tolerance:
            self.goal_reached = True

    # --- sensing -------------------------------------------------------------------------
    def scan(self, mount=None) -> Scan:
        """
        Cast the LiDAR's beams from the sensor origin at the scan height.

        :param mount: ``(x, y, yaw)`` of the laser in base_link [m, m, rad], as a robot's
            ``tf_static`` gives it (the bearings are the laser's own); None: at base_link.
        :return: a :class:`Scan`; +inf where a beam has no return within range_max, -inf where
            the return is closer than range_min (REP-117).
        """
        lidar = self.scenario.lidar
        x, y, yaw = self.pose()
        if mount is not None:
            mx, my, myaw = (float(v) for v in mount)
            x += math.cos(yaw) * mx - math.sin(yaw) * my
            y += math.sin(yaw) * mx + math.cos(yaw) * my
            yaw += myaw
        c, s = math.cos(yaw), math.sin(yaw)
        dirs = self._beam_dirs @ np.array([[c, s], [-s, c]])
        n = len(dirs)
        origin = np.array([x, y, lidar.height])
        starts = np.broadcast_to(origin, (n, 3))
        ends = np.empty((n, 3))
        ends[:, :2] = origin[:2] + lidar.range_max * dirs
        ends[:, 2] = lidar.height
        hits = pybullet.rayTestBatch(starts.tolist(), ends.tolist(),
                                     collisionFilterMask=RAY_MASK, physicsClientId=self._cid)
        fraction = np.fromiter((h[2] for h in hits), dtype=np.float64, count=n)
        hit = np.fromiter((h[0] >= 0 for h in hits), dtype=bool, count=n)
        ranges = np.full(n, np.inf)
        ranges[hit] = fraction[hit] * lidar.range_max
        if lidar.noise_std > 0:
            ranges[hit] += self._rng.normal(0.0, lidar.noise_std, int(hit.sum()))
        ranges[hit & (ranges < lidar.range_min)] = np.inf if lidar.drop_close else -np.inf
        ranges[hit & (ranges > lidar.range_max)] = np.inf
        return Scan(ranges.astype(np.float32), lidar.angle_min, lidar.angle_increment,
                    lidar.range_min, lidar.range_max, self.time)

    # --- lifetime ------------------------------------------------------------------------
    def close(self):
        if self._client is not None:
            try:
                self._client.disconnect()
            except pybullet.error:
                pass
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: B902 interpreter shutdown: nothing left to report to
            pass
