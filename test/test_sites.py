"""
Indoor sites (``office``, ``office_blocked``): seeded corridors, rooms and doorways.

Checked on what a user gets, ``load_scenario(name).sample(seed)``, with the scenario's own
obstacle geometry, and in the PyBullet world.
"""

import dataclasses
import math

import numpy as np
import pytest
from remove_nav.core import husky
from remove_sim import HuskyWorld, load_scenario, ScenarioError, sites
import yaml

SEEDS = range(30)


def concrete(name, seed):
    return load_scenario(name).sample(seed)


def nearest(obstacles, points):
    """Return the distance [m] from the nearest obstacle to the nearest of ``points``."""
    return min(o.distance_to(float(x), float(y)) for o in obstacles for x, y in points)


def footprint(pose):
    """Points on and in the Husky's 0.99 x 0.67 m footprint at ``pose``."""
    x, y, yaw = pose.x, pose.y, pose.yaw
    u, v = np.meshgrid(np.linspace(-husky.LENGTH / 2, husky.LENGTH / 2, 11),
                       np.linspace(-husky.WIDTH / 2, husky.WIDTH / 2, 7))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * u - s * v, y + s * u + c * v], axis=-1).reshape(-1, 2)


def straight_way(sc, step=0.02):
    n = int(sc.straight_line_distance / step) + 2
    t = np.linspace(0.0, 1.0, n)[:, None]
    return np.array([sc.start.x, sc.start.y]) * (1 - t) + np.array([sc.goal.x, sc.goal.y]) * t


def walls(sc):
    return [o for o in sc.obstacles if o.shape == 'wall']


def test_a_seed_gives_one_layout_and_seeds_differ():
    assert concrete('office', 3) == concrete('office', 3)
    assert load_scenario('office').layout(3) == sites.layout('office', 3)
    drawn = {(sc.start, sc.goal, sc.obstacles)
             for sc in (concrete('office', s) for s in SEEDS)}
    assert len(drawn) == len(SEEDS)
    kinds = [load_scenario('office').layout(s).kind for s in range(6)]
    assert kinds == ['corridor', 'room', 'doorway'] * 2, 'consecutive seeds cover every kind'
    sc = concrete('office', 0)
    assert sc.site is None and sc.sample(0) == sc, 'a concrete scenario samples to itself'
    assert 'corridor' in sc.description


def test_corridors_and_doorways_have_the_sizes_people_drive():
    spec = load_scenario('office')
    corridors = doorways = 0
    for seed in SEEDS:
        sc, kind = spec.sample(seed), spec.layout(seed).kind
        if kind == 'corridor':
            corridors += 1
            long_walls = sorted((o for o in walls(sc) if abs(math.sin(o.yaw)) < 1e-9),
                                key=lambda o: o.y)
            width = long_walls[-1].y - long_walls[0].y - long_walls[0].size[1]
            assert 1.8 <= width <= 3.0, (seed, width)
            # Across the corridor, furniture leaves at least 1.4 m clear everywhere.
            for x in np.arange(0.05, long_walls[0].size[0] - 0.3, 0.25):
                across = [(x, y) for y in np.arange(-width / 2, width / 2, 0.02)]
                free = sum(min(o.distance_to(*p) for o in sc.obstacles) > 0 for p in across)
                assert free * 0.02 >= 1.4 - 0.04, (seed, x, free)
        if kind == 'doorway':
            doorways += 1
            x_min = min(o.x for o in walls(sc))
            x_max = max(o.x for o in walls(sc))
            divider = sorted((o for o in walls(sc) if abs(math.cos(o.yaw)) < 1e-9
                              and x_min < o.x < x_max), key=lambda o: o.y)
            assert len(divider) == 2
            below, above = divider
            door_lo, door_hi = below.y + below.size[0] / 2, above.y - above.size[0] / 2
            assert 1.2 <= door_hi - door_lo <= 2.6, (seed, door_hi - door_lo)
            # The straight way passes the doorway with the robot's width to spare.
            t = (below.x - sc.start.x) / (sc.goal.x - sc.start.x)
            assert 0.0 < t < 1.0
            y = sc.start.y + t * (sc.goal.y - sc.start.y)
            assert door_lo + husky.HALF_WIDTH < y < door_hi - husky.HALF_WIDTH, seed
    assert corridors == doorways == len(SEEDS) // 3


@pytest.mark.parametrize('name', ['office', 'office_blocked'])
def test_start_and_goal_keep_half_a_metre_from_everything(name):
    for seed in SEEDS:
        sc = concrete(name, seed)
        assert nearest(sc.obstacles, footprint(sc.start)) >= 0.5 - 1e-6, seed
        goal = nearest(sc.obstacles, [(sc.goal.x, sc.goal.y)])
        assert goal >= husky.HALF_WIDTH + 0.5 - 1e-6, seed
        assert sc.straight_line_distance >= 3.0


@pytest.mark.parametrize('name', ['office', 'office_blocked'])
def test_the_goal_can_be_reached_on_the_grid(name):
    spec = load_scenario(name)
    for seed in SEEDS:
        sc, site = spec.sample(seed), spec.layout(seed)
        path = site.plan((sc.start.x, sc.start.y), (sc.goal.x, sc.goal.y))
        assert path is not None, seed
        assert np.allclose(path[0], (sc.start.x, sc.start.y), atol=0.1)
        assert np.allclose(path[-1], (sc.goal.x, sc.goal.y))
        assert np.all(np.hypot(*np.diff(path, axis=0).T) < 0.15), 'a path of neighbours'
        # Every step of it keeps the robot's half-width from anything solid.
        solid = [o for o in sc.obstacles if o.solid]
        assert nearest(solid, path[::3]) >= husky.HALF_WIDTH, seed


def test_a_closed_doorway_has_no_way_through():
    site = sites.layout('office', 2)
    assert site.kind == 'doorway'
    door = site.doors[0]
    shut = {'shape': 'box', 'x': door.x, 'y': door.y, 'yaw': 0.0,
            'size': [0.15, door.width + 0.1, 2.0], 'kind': 'solid', 'name': 'door'}
    closed = dataclasses.replace(site, new=(shut,))
    assert site.plan(site.start[:2], site.goal) is not None
    assert closed.plan(site.start[:2], site.goal) is None
    through_cloth = dataclasses.replace(site, new=({**shut, 'kind': 'pliable'},))
    assert through_cloth.plan(site.start[:2], site.goal) is not None
    with pytest.raises(ValueError, match='only 0 of 3 goals'):
        closed.random_goals(0, 3, min_distance=site.goal[0] - site.start[0] + 1.0,
                            max_distance=30.0)


def test_nothing_is_in_the_way_in_office():
    for seed in SEEDS:
        sc = concrete('office', seed)
        assert nearest(sc.obstacles, straight_way(sc)) >= husky.HALF_WIDTH + 0.2, seed
        assert all(o.solid for o in sc.obstacles)


def test_office_blocked_is_the_office_layout_with_something_new_across_the_way():
    names = set()
    for seed in SEEDS:
        free, blocked = concrete('office', seed), concrete('office_blocked', seed)
        assert (blocked.start, blocked.goal) == (free.start, free.goal)
        n = len(free.obstacles)
        assert blocked.obstacles[:n] == free.obstacles, seed
        new = blocked.obstacles[n:]
        assert 1 <= len(new) <= 2, seed
        way = straight_way(free)
        for ob in new:
            # Within the robot's half-width of the straight way: driving it, the robot meets it.
            assert nearest([ob], way) < husky.HALF_WIDTH, (seed, ob)
            assert nearest([ob], [(free.start.x, free.start.y)]) >= 2.0
            names.add((ob.name, ob.kind))
        # A way past it remains, through it when it is pliable.
        site = load_scenario('office_blocked').layout(seed)
        assert site.plan(site.start[:2], site.goal, radius=sites.PASS_RADIUS - 0.08) is not None
    assert {('crate', 'solid'), ('cloth', 'pliable'), ('box', 'solid'),
            ('curtain', 'pliable')} <= names, names


def test_random_goals_are_seeded_clear_and_reachable():
    spec = load_scenario('office')
    for seed in (0, 1, 2):
        sc, site = spec.sample(seed), spec.layout(seed)
        goals = site.random_goals(seed=7, count=12, min_distance=2.0, max_distance=15.0)
        assert goals.shape == (12, 2)
        assert np.array_equal(goals, site.random_goals(seed=7, count=12, min_distance=2.0,
                                                       max_distance=15.0))
        assert not np.array_equal(goals, site.random_goals(seed=8, count=12,
                                                           min_distance=2.0, max_distance=15.0))
        far = np.hypot(goals[:, 0] - sc.start.x, goals[:, 1] - sc.start.y)
        assert np.all((far >= 2.0) & (far <= 15.0))
        x0, y0, x1, y1 = site.bounds
        assert np.all((goals[:, 0] > x0) & (goals[:, 0] < x1)
                      & (goals[:, 1] > y0) & (goals[:, 1] < y1)), 'inside the building'
        for goal in goals:
            assert nearest(sc.obstacles, [goal]) >= sites.GOAL_CLEARANCE - 1e-6
            assert site.plan((sc.start.x, sc.start.y), goal) is not None
        elsewhere = site.random_goals(seed=3, count=4, start=goals[0], in_view=True)
        for goal in elsewhere:
            t = np.linspace(0.0, 1.0, 200)[:, None]
            assert nearest(sc.obstacles, goals[0] * (1 - t) + goal * t) >= husky.HALF_WIDTH
    segments = spec.layout(0).wall_segments()
    assert segments.shape == (len(walls(spec.sample(0))), 2, 2)


@pytest.mark.parametrize('seed', [0, 1, 2, 5])
def test_the_lidar_at_the_start_sees_the_walls(seed):
    with HuskyWorld(load_scenario('office'), seed=seed) as world:
        scan = world.scan()
        sc = world.scenario
        x, y, yaw = world.pose()
    assert np.all(np.isfinite(scan.ranges)), 'a closed building: every beam has a return'
    assert np.all(scan.ranges < 25.0)
    angles = scan.angle_min + np.arange(len(scan.ranges)) * scan.angle_increment
    checked = 0
    for i in range(0, len(angles), 12):
        # March along the beam: the exact range to the scenario's outlines.
        direction = np.array([math.cos(yaw + angles[i]), math.sin(yaw + angles[i])])
        r = 0.0
        for _ in range(200):
            step = min(o.distance_to(*(np.array([x, y]) + r * direction)) for o in sc.obstacles)
            if step < 1e-3:
                break
            r += step
        assert scan.ranges[i] == pytest.approx(r, abs=0.06), (i, angles[i])
        checked += 1
    assert checked == 60


def write_site(tmp_path, **fields):
    data = {'name': 'mine', 'site': {'family': 'office'}}
    data.update(fields)
    path = tmp_path / 'mine.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('fields, message', [
    ({'start': {'x': 0, 'y': 0}}, 'site: a site draws start, goal and obstacles from the '
                                  "seed; remove ['start']"),
    ({'site': {'family': 'house'}}, "site.family: expected one of ['office'], got 'house'"),
    ({'site': {'family': 'office', 'kinds': ['attic']}}, 'site.kinds: expected a non-empty'),
    ({'site': {'family': 'office', 'blocked': 'yes'}}, 'site.blocked: expected true or false'),
    ({'site': {'family': 'office', 'floor': 2}}, "site: unknown field(s) ['floor']"),
])
def test_a_bad_site_section_names_the_file_and_the_field(tmp_path, fields, message):
    path = write_site(tmp_path, **fields)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert str(path) in str(exc.value) and message in str(exc.value)


def test_a_site_file_of_ones_own_picks_its_kinds(tmp_path):
    spec = load_scenario(write_site(tmp_path, site={'family': 'office', 'kinds': ['room'],
                                                    'blocked': True}))
    assert {spec.layout(s).kind for s in range(4)} == {'room'}
    assert concrete('office', 1) != spec.sample(1)
    with pytest.raises(ScenarioError, match='seed must be an integer >= 0'):
        spec.sample(-1)
