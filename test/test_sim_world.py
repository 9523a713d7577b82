"""The PyBullet Husky world against geometry computed by hand."""

import math

import numpy as np
import pytest
from remove_sim import HuskyWorld, load_scenario, ScenarioError
from remove_sim.scenario import LidarSpec
import yaml

LIDAR = {'beams': 720, 'fov_deg': 360, 'range_min': 0.1, 'range_max': 30.0, 'height': 0.5,
         'rate_hz': 10, 'noise_std': 0.0}


def write_scenario(tmp_path, obstacles=(), lidar=None, name='t', **extra):
    data = {'name': name, 'time_limit_s': 60, 'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0},
            'goal': {'x': 20.0, 'y': 0.0}, 'lidar': dict(LIDAR, **(lidar or {})),
            'obstacles': list(obstacles)}
    data.update(extra)
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def world_with(tmp_path, obstacles=(), **kw):
    return HuskyWorld(load_scenario(write_scenario(tmp_path, obstacles, **kw)), seed=None)


def beam(scan, angle):
    """Index of the beam closest to ``angle`` [rad] (robot frame)."""
    angles = scan.angle_min + np.arange(len(scan.ranges)) * scan.angle_increment
    return int(np.argmin(np.abs(np.angle(np.exp(1j * (angles - angle))))))


WALL_AHEAD = {'shape': 'box', 'x': 3.1, 'y': 0.0, 'size': [0.2, 6.0, 1.0], 'kind': 'solid'}


def test_range_to_a_wall_at_a_known_distance(tmp_path):
    # Wall face at x = 3.0 m; the sensor is at the robot's origin.
    with world_with(tmp_path, [WALL_AHEAD]) as world:
        scan = world.scan()
        assert scan.ranges[beam(scan, 0.0)] == pytest.approx(3.0, abs=0.01)
        # 30 degrees off the axis the same plane is 3 / cos(30 deg) away.
        assert scan.ranges[beam(scan, math.radians(30))] == pytest.approx(
            3.0 / math.cos(math.radians(30)), abs=0.01)


def test_no_return_past_range_max_is_inf(tmp_path):
    with world_with(tmp_path, [WALL_AHEAD], lidar={'range_max': 2.5}) as world:
        scan = world.scan()
        assert math.isinf(scan.ranges[beam(scan, 0.0)]) and scan.ranges[beam(scan, 0.0)] > 0
        assert np.all(np.isposinf(scan.ranges))


def test_angles_follow_rep117_conventions():
    full = LidarSpec(beams=720, fov_deg=360)
    assert full.angle_increment == pytest.approx(2 * math.pi / 720)  # no duplicated beam
    assert full.angle_min == pytest.approx(-math.pi)
    part = LidarSpec(beams=271, fov_deg=270)
    assert part.angle_increment == pytest.approx(math.radians(270) / 270)
    assert part.angle_min + 270 * part.angle_increment == pytest.approx(math.radians(135))


def test_robot_never_sees_its_own_body(tmp_path):
    # At 0.3 m the scan plane cuts the chassis (about 156 of 360 rays hit it if not filtered).
    with world_with(tmp_path, [], lidar={'height': 0.3, 'beams': 360}) as world:
        assert np.all(np.isposinf(world.scan().ranges))


def test_scan_turns_with_the_robot(tmp_path):
    with world_with(tmp_path, [WALL_AHEAD]) as world:
        for _ in range(20):                       # 1 s: the turn rate ramps up at 1 rad/s^2
            world.step(0.0, 1.0, 0.05)
        _, _, yaw = world.pose()
        assert 0.4 < yaw < 0.6
        scan = world.scan()
        # The wall's normal (world +x) now points at -yaw in the robot frame; straight ahead
        # the beam meets the wall at an angle.
        assert scan.ranges[beam(scan, -yaw)] == pytest.approx(3.0, abs=0.01)
        assert scan.ranges[beam(scan, 0.0)] == pytest.approx(3.0 / math.cos(yaw), abs=0.03)


def test_pliable_object_is_seen_but_passed_through(tmp_path):
    cloth = dict(WALL_AHEAD, kind='pliable', name='cloth', x=2.1)
    with world_with(tmp_path, [cloth]) as world:
        scan = world.scan()
        assert scan.ranges[beam(scan, 0.0)] == pytest.approx(2.0, abs=0.01)
        for _ in range(100):                      # 5 s at 1 m/s
            world.step(1.0, 0.0, 0.05)
        x, _, _ = world.pose()
        assert x > 4.0 and not world.collided


def test_solid_object_stops_the_robot_with_a_collision(tmp_path):
    with world_with(tmp_path, [dict(WALL_AHEAD, name='wall')]) as world:
        for _ in range(100):
            world.step(1.0, 0.0, 0.05)
        x, y, yaw = world.pose()
        # The chassis front (0.59 m ahead of base_link) rests on the wall face at x = 3.0.
        assert 2.3 < x < 2.5
        assert world.collided and world.collided_with == 'wall'
        assert abs(y) < 0.05 and abs(yaw) < 0.05


def test_odometry_follows_commanded_motion(tmp_path):
    with world_with(tmp_path) as world:
        for _ in range(40):                      # 2 s at 0.5 m/s, acceleration limit 1 m/s^2
            world.step(0.5, 0.0, 0.05)
        x, y, _ = world.pose()
        ramp_loss = 0.5 * 0.5 / 1.0 / 2          # distance lost while accelerating
        assert x == pytest.approx(1.0 - ramp_loss, abs=0.01) and abs(y) < 1e-6
        assert world.velocity()[0] == pytest.approx(0.5, abs=1e-6)
    with world_with(tmp_path) as world:
        radius = 2.0
        for _ in range(int(math.pi / 0.25 / 0.05)):   # half a circle at omega = 0.25 rad/s
            world.step(0.25 * radius, 0.25, 0.05)
        x, y, yaw = world.pose()
        assert math.hypot(x, y - radius) == pytest.approx(radius, abs=0.03)
        # Less the ramps at 1 m/s^2 and 1 rad/s^2: 0.25^2 / 2 rad and 0.5^2 / 2 m.
        assert abs(abs(yaw) - (math.pi - 0.25 ** 2 / 2)) < 0.01
        assert world.distance_travelled == pytest.approx(math.pi * radius - 0.125, rel=0.01)


def test_commands_are_clamped_to_the_husky_limits(tmp_path):
    with world_with(tmp_path) as world:
        for _ in range(20):
            world.step(5.0, 0.0, 0.05)
        assert world.velocity()[0] == pytest.approx(1.0, abs=1e-6)
        for _ in range(20):
            world.step(0.0, -9.0, 0.05)
        assert world.velocity()[1] == pytest.approx(-1.0, abs=1e-6)
        world.step(float('nan'), 1.0, 0.05)       # garbage in: treated as a stop command
        assert abs(world.velocity()[1]) < 1.0


def test_wheel_speeds_follow_the_a200_controller_s_effective_separation(tmp_path):
    # diff_drive_controller: wheel speed = (v -+ omega * 0.555 * 1.875 / 2) / r, and no wheel
    # faster than full linear speed needs. (1, 1) asks 1.52 m/s of the outer wheels: both
    # sides scale by 1 / 1.52, the curvature kept.
    with world_with(tmp_path) as world:
        for _ in range(60):
            world.step(1.0, 1.0, 0.05)
        v, omega = world.velocity()
        scale = 1.0 / (1.0 + 0.555 * 1.875 / 2.0)
        assert (v, omega) == (pytest.approx(scale, abs=1e-3), pytest.approx(scale, abs=1e-3))
    # The policy's own arcs (0.6 m/s, 0.5 rad/s) stay within the wheels' reach.
    with world_with(tmp_path) as world:
        for _ in range(40):
            world.step(0.6, 0.5, 0.05)
        assert world.velocity() == (pytest.approx(0.6, abs=1e-3), pytest.approx(0.5, abs=1e-3))


def test_goal_reached_within_tolerance(tmp_path):
    path = write_scenario(tmp_path, goal={'x': 1.0, 'y': 0.0}, goal_tolerance=0.3)
    with HuskyWorld(load_scenario(path), seed=None) as world:
        assert not world.goal_reached
        for _ in range(40):
            world.step(0.5, 0.0, 0.05)
        assert world.goal_reached


def test_noise_is_seeded(tmp_path):
    path = write_scenario(tmp_path, [WALL_AHEAD], lidar={'noise_std': 0.02})
    a = HuskyWorld(load_scenario(path), seed=3).scan().ranges
    b = HuskyWorld(load_scenario(path), seed=3).scan().ranges
    c = HuskyWorld(load_scenario(path), seed=4).scan().ranges
    hit = np.isfinite(a)
    assert np.array_equal(a, b) and not np.array_equal(a[hit], c[hit])
    assert np.std(a[hit] - HuskyWorld(load_scenario(write_scenario(
        tmp_path, [WALL_AHEAD], name='clean')), seed=None).scan().ranges[hit]) == \
        pytest.approx(0.02, rel=0.3)


def test_randomisation_is_seeded():
    spec = load_scenario('scenario2')
    assert spec.sample(5) == spec.sample(5)
    assert spec.sample(5).start != spec.sample(6).start
    train = load_scenario('train')
    distances = [train.sample(s).straight_line_distance for s in range(50)]
    assert 2.0 <= min(distances) and max(distances) <= 20.0


@pytest.mark.parametrize('name', ['scenario1', 'scenario2', 'scenario3', 'tree', 'boat',
                                  'train'])
def test_shipped_scenarios_load_and_start_clear(name):
    with HuskyWorld(load_scenario(name), seed=0) as world:
        x, y, _ = world.pose()
        assert not world.collided
        assert all(o.distance_to(x, y) > 1.0 for o in world.scenario.obstacles)


def _has_way(scenario, cloth_is_wall):
    """Whether a Husky-sized disc can get from start to goal past the obstacles' outlines."""
    from remove_nav.core.navfn import ObstacleGrid, navigation_function

    start, goal = (scenario.start.x, scenario.start.y), (scenario.goal.x, scenario.goal.y)
    grid = ObstacleGrid.covering([start, goal], 30.0, 0.1)
    for o in scenario.obstacles:
        if o.solid or cloth_is_wall:
            outline = np.concatenate([o.footprint(), o.footprint()[:1]])
            pts = np.concatenate([np.linspace(a, b, 200) for a, b in zip(outline, outline[1:])])
            rows, cols, inside = grid.cells(pts)
            grid.occupied[rows[inside], cols[inside]] = True
    nf = navigation_function(grid, goal, 0.335, 0.9, 3.0, 0.0)
    return bool(np.isfinite(grid.lookup(nf, np.array(start))))


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_scenario3_has_no_way_but_through_the_cloth(seed):
    sc = load_scenario('scenario3').sample(seed)
    assert not _has_way(sc, cloth_is_wall=True)
    assert _has_way(sc, cloth_is_wall=False)


def test_scenario2_has_a_way_around_the_cloth():
    assert _has_way(load_scenario('scenario2').sample(0), cloth_is_wall=True)


@pytest.mark.parametrize('mutate, message', [
    (lambda d: d.pop('goal'), "missing required field 'goal'"),
    (lambda d: d['start'].update(x='zero'), r"start.x: expected a finite number, got 'zero'"),
    (lambda d: d['lidar'].update(beams=0), r'lidar.beams: expected an integer in \[1, 100000\]'),
    (lambda d: d['lidar'].update(range_min=40.0), 'lidar.range_min: expected a number below'),
    (lambda d: d['obstacles'].append({'shape': 'sphere', 'x': 1, 'y': 1}),
     r"obstacles\[0\].shape: expected one of \['box', 'cylinder', 'wall'\], got 'sphere'"),
    (lambda d: d['obstacles'].append({'shape': 'box', 'x': 1, 'y': 1, 'size': [1, 1]}),
     r'obstacles\[0\].size: expected a list \[length_x, width_y, height\]'),
    (lambda d: d['obstacles'].append({'shape': 'box', 'x': 1, 'y': 1, 'size': [1, 1, 1],
                                      'kind': 'soft'}),
     r"obstacles\[0\].kind: expected one of \['solid', 'pliable'\], got 'soft'"),
    (lambda d: d.update(colour='red'), r"unknown field\(s\) \['colour'\]"),
])
def test_malformed_scenario_names_file_and_field(tmp_path, mutate, message):
    data = yaml.safe_load(write_scenario(tmp_path).read_text())
    mutate(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_unreadable_scenarios_give_clear_errors(tmp_path):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('name: [unclosed\n')
    with pytest.raises(ScenarioError, match='broken.yaml: not valid YAML'):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="no scenario 'nope'.*shipped scenarios are"):
        load_scenario('nope')
    bad.write_text('- just\n- a list\n')
    with pytest.raises(ScenarioError, match='top level: expected a mapping'):
        load_scenario(bad)
