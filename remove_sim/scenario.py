"""
Scenarios: start, goal, LiDAR and obstacles of a simulated world, loaded from YAML.

Schema (``config/scenarios/*.yaml``)::

    name: example
    description: one line for reports          # optional
    time_limit_s: 120
    goal_tolerance: 0.5                         # [m], optional
    start: {x: 0.0, y: 0.0, yaw: 0.0}           # [m], [rad]
    goal: {x: 12.0, y: 0.0}                     # [m], odom frame
    lidar: {beams: 720, fov_deg: 360, range_min: 0.1, range_max: 30.0, height: 0.5,
            rate_hz: 10, noise_std: 0.0}
    obstacles:
      - {shape: box, x: 3.0, y: 0.0, yaw: 0.0, size: [0.2, 4.0, 1.0], kind: solid}
      - {shape: cylinder, x: 6.0, y: 1.5, radius: 0.3, height: 1.0, kind: pliable}
      - {shape: wall, from: [0, 5], to: [10, 5], thickness: 0.2, height: 1.0, kind: solid}
    randomize:                                  # optional, applied with a seed
      start_xy: 0.3          # uniform jitter [m] of the start position
      start_yaw_deg: 10      # uniform jitter [deg] of the start heading
      goal_xy: 0.3           # uniform jitter [m] of the goal
      obstacle_xy: 0.2       # uniform jitter [m] of every obstacle (each its own draw)
      random_goal: {min_distance: 3.0, max_distance: 20.0}   # goal in a random direction

An indoor site instead of start, goal, obstacles and randomize (:mod:`remove_sim.sites`)::

    site: {family: office, blocked: false, kinds: [corridor, room, doorway]}   # kinds optional

draws walls, furniture, start and goal from the seed; ``blocked: true`` adds something new
across the straight way to the same layout.

``kind: solid`` stops the robot and counts as a collision; ``kind: pliable`` (curtain, table
cloth, tall grass) is seen by the LiDAR but the robot passes through it. Every obstacle may
carry a ``name`` (``table_cloth``, ``tree``) used in reports and by the scripted operator.
"""

import dataclasses
import math
import pathlib
from typing import Optional, Tuple

import numpy as np
from remove_nav.core.paths import config_dir
from remove_nav.core.settings import ConfigError
from remove_sim import sites
import yaml

SHAPES = ('box', 'cylinder', 'wall')
KINDS = ('solid', 'pliable')


class ScenarioError(ConfigError):
    """A scenario file that cannot be used; the message names the file and the field."""


@dataclasses.dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float = 0.0


@dataclasses.dataclass(frozen=True)
class LidarSpec:
    """
    A planar LiDAR.

    ``height`` is the scan plane above the ground [m]; angles are REP-103.
    ``drop_close``: a return closer than ``range_min`` reads +inf, as a driver that filters
    them out gives it (a Velodyne's ``min_range`` 0.9 m through velodyne_laserscan), not
    REP-117's -inf ("something too close").
    """

    beams: int = 720
    fov_deg: float = 360.0
    range_min: float = 0.1
    range_max: float = 30.0
    height: float = 0.5
    rate_hz: float = 10.0
    noise_std: float = 0.0
    drop_close: bool = False

    @property
    def full_circle(self) -> bool:
        return abs(self.fov_deg - 360.0) < 1e-9

    @property
    def angle_increment(self) -> float:
        """``fov/beams`` for a full circle (no duplicated beam), else ``fov/(beams-1)``."""
        fov = math.radians(self.fov_deg)
        return fov / self.beams if self.full_circle else fov / max(self.beams - 1, 1)

    @property
    def angle_min(self) -> float:
        return -math.pi if self.full_circle else -math.radians(self.fov_deg) / 2.0


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """
    One obstacle.

    Boxes and walls are boxes (a wall is given by its end points); ``size`` is
    ``(length_x, width_y, height)`` in the obstacle's frame, rotated by ``yaw``.
    """

    shape: str
    x: float
    y: float
    kind: str = 'solid'
    yaw: float = 0.0
    size: Tuple[float, float, float] = (1.0, 1.0, 1.0)
    radius: float = 0.0
    height: float = 1.0
    name: str = ''

    @property
    def solid(self) -> bool:
        return self.kind == 'solid'

    def footprint(self) -> np.ndarray:
        """``(M, 2)`` polygon of the obstacle's outline on the ground [m] (circle: 24-gon)."""
        if self.shape == 'cylinder':
            t = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
            return np.stack([self.x + self.radius * np.cos(t),
                             self.y + self.radius * np.sin(t)], axis=1)
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return corners @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])

    def distance_to(self, x: float, y: float) -> float:
        """Distance [m] from a ground point to the obstacle's outline (0 inside)."""
        if self.shape == 'cylinder':
            return max(0.0, math.hypot(x - self.x, y - self.y) - self.radius)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.x, y - self.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        qx, qy = abs(lx) - self.size[0] / 2.0, abs(ly) - self.size[1] / 2.0
        return math.hypot(max(qx, 0.0), max(qy, 0.0))


@dataclasses.dataclass(frozen=True)
class Randomize:
    start_xy: float = 0.0
    start_yaw_deg: float = 0.0
    goal_xy: float = 0.0
    obstacle_xy: float = 0.0
    goal_min_distance: Optional[float] = None
    goal_max_distance: Optional[float] = None


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A scenario as written in its file; :meth:`sample` draws one concrete instance."""

    name: str
    start: Pose2D
    goal: Pose2D
    time_limit_s: float = 120.0
    goal_tolerance: float = 0.5
    lidar: LidarSpec = LidarSpec()
    obstacles: Tuple[Obstacle, ...] = ()
    randomize: Randomize = Randomize()
    description: str = ''
    source: str = ''
    site: Optional[sites.SiteSpec] = None

    def sample(self, seed: Optional[int]) -> 'Scenario':
        """
        Draw the concrete scenario for ``seed``: start, goal and obstacles jittered as configured.

        ``seed=None`` returns the scenario as written. The result has no randomisation left.
        A site's scenario is the layout of ``seed`` (of seed 0 for None): its walls, furniture
        and what is new are the obstacles, and the result has no site left.
        """
        if self.site is not None:
            return self._sample_site(0 if seed is None else seed)
        r = self.randomize
        if seed is None or r == Randomize():
            return dataclasses.replace(self, randomize=Randomize())
        rng = np.random.default_rng(seed)

        def jitter(amount):
            return rng.uniform(-amount, amount, size=2) if amount > 0 else np.zeros(2)

        sx, sy = np.array([self.start.x, self.start.y]) + jitter(r.start_xy)
        syaw = self.start.yaw + math.radians(rng.uniform(-r.start_yaw_deg, r.start_yaw_deg)
                                             if r.start_yaw_deg > 0 else 0.0)
        syaw = math.atan2(math.sin(syaw), math.cos(syaw))
        if r.goal_max_distance is not None:
            d = rng.uniform(r.goal_min_distance or 0.0, r.goal_max_distance)
            a = rng.uniform(-math.pi, math.pi)
            gx, gy = sx + d * math.cos(a), sy + d * math.sin(a)
        else:
            gx, gy = np.array([self.goal.x, self.goal.y]) + jitter(r.goal_xy)
        obstacles = tuple(
            dataclasses.replace(o, x=o.x + j[0], y=o.y + j[1])
            for o, j in ((o, jitter(r.obstacle_xy)) for o in self.obstacles))
        return dataclasses.replace(
            self, start=Pose2D(float(sx), float(sy), float(syaw)),
            goal=Pose2D(float(gx), float(gy)), obstacles=obstacles, randomize=Randomize())

    def layout(self, seed: Optional[int]) -> Optional[sites.Layout]:
        """Return the site's layout of ``seed`` (seed 0 for None), or None without a site."""
        if self.site is None:
            return None
        return self._site_layout(0 if seed is None else seed)

    def _site_layout(self, seed) -> sites.Layout:
        try:
            return self.site.layout(seed)
        except ValueError as exc:
            raise ScenarioError(f'{self.source or self.name}: site: {exc}') from None

    def _sample_site(self, seed) -> 'Scenario':
        site = self._site_layout(seed)
        f = _Fields(self.source or self.name)
        obstacles = tuple(_parse_obstacle(f, piece, f'site seed {seed}: obstacles[{i}]')
                          for i, piece in enumerate(site.obstacles))
        words = f'{self.description} ' if self.description else ''
        return dataclasses.replace(
            self, start=Pose2D(*site.start), goal=Pose2D(*site.goal), obstacles=obstacles,
            randomize=Randomize(), site=None, description=f'{words}({site.description})')

    @property
    def straight_line_distance(self) -> float:
        return math.hypot(self.goal.x - self.start.x, self.goal.y - self.start.y)


class _Fields:
    """Reads typed fields from a mapping, raising errors that name file, field and type."""

    def __init__(self, source):
        self.source = source

    def fail(self, where, expected, got):
        raise ScenarioError(f'{self.source}: {where}: expected {expected}, got {got!r}')

    def mapping(self, data, where, allowed):
        if not isinstance(data, dict):
            self.fail(where, 'a mapping', data)
        unknown = sorted(set(data) - set(allowed))
        if unknown:
            raise ScenarioError(f'{self.source}: {where}: unknown field(s) {unknown}; '
                                f'allowed: {sorted(allowed)}')
        return data

    def number(self, data, key, where, default=None, low=None, high=None, positive=False):
        value = data.get(key, default)
        name = f'{where}.{key}' if where else key
        if value is None:
            self.fail(name, 'a number', value)
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            self.fail(name, 'a finite number', value)
        if positive and value <= 0:
            self.fail(name, 'a number > 0', value)
        if low is not None and value < low or high is not None and value > high:
            self.fail(name, f'a number in [{low}, {high}]', value)
        return float(value)


def _parse(data, source) -> Scenario:
    f = _Fields(source)
    top = f.mapping(data, 'top level', {'name', 'description', 'time_limit_s', 'goal_tolerance',
                                        'start', 'goal', 'lidar', 'obstacles', 'randomize',
                                        'site'})
    site = _parse_site(f, top) if 'site' in top else None
    for key in ('name',) if site else ('name', 'start', 'goal'):
        if key not in top:
            raise ScenarioError(f'{source}: missing required field {key!r}')
    name = top['name']
    if not isinstance(name, str) or not name:
        f.fail('name', 'a non-empty string', name)
    start = f.mapping(top.get('start', {'x': 0.0, 'y': 0.0}), 'start', {'x', 'y', 'yaw'})
    goal = f.mapping(top.get('goal', {'x': 0.0, 'y': 0.0}), 'goal', {'x', 'y'})
    lidar_data = f.mapping(top.get('lidar') or {}, 'lidar',
                           {fl.name for fl in dataclasses.fields(LidarSpec)})
    beams = lidar_data.get('beams', LidarSpec.beams)
    if isinstance(beams, bool) or not isinstance(beams, int) or not 1 <= beams <= 100000:
        f.fail('lidar.beams', 'an integer in [1, 100000]', beams)
    lidar = LidarSpec(
        beams=beams,
        fov_deg=f.number(lidar_data, 'fov_deg', 'lidar', LidarSpec.fov_deg, low=1, high=360),
        range_min=f.number(lidar_data, 'range_min', 'lidar', LidarSpec.range_min, low=0),
        range_max=f.number(lidar_data, 'range_max', 'lidar', LidarSpec.range_max,
                           positive=True),
        height=f.number(lidar_data, 'height', 'lidar', LidarSpec.height, low=0.05, high=3),
        rate_hz=f.number(lidar_data, 'rate_hz', 'lidar', LidarSpec.rate_hz, low=0.1, high=1000),
        noise_std=f.number(lidar_data, 'noise_std', 'lidar', LidarSpec.noise_std, low=0),
        drop_close=_flag(f, lidar_data, 'drop_close', 'lidar', LidarSpec.drop_close))
    if lidar.range_min >= lidar.range_max:
        f.fail('lidar.range_min', f'a number below range_max ({lidar.range_max})',
               lidar.range_min)
    obstacles = []
    raw = top.get('obstacles') or []
    if not isinstance(raw, list):
        f.fail('obstacles', 'a list', raw)
    for i, ob in enumerate(raw):
        obstacles.append(_parse_obstacle(f, ob, f'obstacles[{i}]'))
    rnd = f.mapping(top.get('randomize') or {}, 'randomize',
                    {'start_xy', 'start_yaw_deg', 'goal_xy', 'obstacle_xy', 'random_goal'})
    rg = rnd.get('random_goal')
    gmin = gmax = None
    if rg is not None:
        rg = f.mapping(rg, 'randomize.random_goal', {'min_distance', 'max_distance'})
        gmin = f.number(rg, 'min_distance', 'randomize.random_goal', 0.0, low=0)
        gmax = f.number(rg, 'max_distance', 'randomize.random_goal', positive=True)
        if gmin > gmax:
            f.fail('randomize.random_goal.min_distance', f'at most max_distance ({gmax})', gmin)
    randomize = Randomize(
        start_xy=f.number(rnd, 'start_xy', 'randomize', 0.0, low=0),
        start_yaw_deg=f.number(rnd, 'start_yaw_deg', 'randomize', 0.0, low=0, high=180),
        goal_xy=f.number(rnd, 'goal_xy', 'randomize', 0.0, low=0),
        obstacle_xy=f.number(rnd, 'obstacle_xy', 'randomize', 0.0, low=0),
        goal_min_distance=gmin, goal_max_distance=gmax)
    description = top.get('description', '')
    if not isinstance(description, str):
        f.fail('description', 'a string', description)
    return Scenario(
        name=name, description=description.strip(), source=source,
        start=Pose2D(f.number(start, 'x', 'start'), f.number(start, 'y', 'start'),
                     f.number(start, 'yaw', 'start', 0.0)),
        goal=Pose2D(f.number(goal, 'x', 'goal'), f.number(goal, 'y', 'goal')),
        time_limit_s=f.number(top, 'time_limit_s', '', 120.0, positive=True),
        goal_tolerance=f.number(top, 'goal_tolerance', '', 0.5, positive=True),
        lidar=lidar, obstacles=tuple(obstacles), randomize=randomize, site=site)


def _parse_site(f, top) -> sites.SiteSpec:
    """Read the ``site:`` section; a site draws start, goal and obstacles, so none is given."""
    drawn = sorted({'start', 'goal', 'obstacles', 'randomize'} & set(top))
    if drawn:
        raise ScenarioError(f'{f.source}: site: a site draws start, goal and obstacles from '
                            f'the seed; remove {drawn}')
    data = f.mapping(top['site'], 'site', {'family', 'blocked', 'kinds'})
    family = data.get('family')
    if family not in sites.FAMILIES:
        f.fail('site.family', f'one of {list(sites.FAMILIES)}', family)
    kinds = data.get('kinds', list(sites.KINDS))
    if not isinstance(kinds, list) or not kinds or any(k not in sites.KINDS for k in kinds):
        f.fail('site.kinds', f'a non-empty list of {list(sites.KINDS)}', kinds)
    return sites.SiteSpec(family, _flag(f, data, 'blocked', 'site', False), tuple(kinds))


def _flag(f, data, key, where, default) -> bool:
    value = data.get(key, default)
    if not isinstance(value, bool):
        f.fail(f'{where}.{key}', 'true or false', value)
    return value


def _parse_obstacle(f, ob, where) -> Obstacle:
    common = {'shape', 'kind', 'name'}
    if not isinstance(ob, dict):
        f.fail(where, 'a mapping', ob)
    shape = ob.get('shape')
    if shape not in SHAPES:
        f.fail(f'{where}.shape', f'one of {list(SHAPES)}', shape)
    kind = ob.get('kind', 'solid')
    if kind not in KINDS:
        f.fail(f'{where}.kind', f'one of {list(KINDS)}', kind)
    name = ob.get('name', '')
    if not isinstance(name, str):
        f.fail(f'{where}.name', 'a string', name)
    if shape == 'box':
        f.mapping(ob, where, common | {'x', 'y', 'yaw', 'size'})
        size = ob.get('size')
        if not isinstance(size, list) or len(size) != 3:
            f.fail(f'{where}.size', 'a list [length_x, width_y, height] in metres', size)
        dims = tuple(f.number({str(i): s}, str(i), f'{where}.size', positive=True)
                     for i, s in enumerate(size))
        return Obstacle(shape, f.number(ob, 'x', where), f.number(ob, 'y', where), kind,
                        yaw=f.number(ob, 'yaw', where, 0.0), size=dims, height=dims[2],
                        name=name)
    if shape == 'cylinder':
        f.mapping(ob, where, common | {'x', 'y', 'radius', 'height'})
        radius = f.number(ob, 'radius', where, positive=True)
        height = f.number(ob, 'height', where, 1.0, positive=True)
        return Obstacle(shape, f.number(ob, 'x', where), f.number(ob, 'y', where), kind,
                        radius=radius, height=height, size=(2 * radius, 2 * radius, height),
                        name=name)
    f.mapping(ob, where, common | {'from', 'to', 'thickness', 'height'})
    ends = []
    for key in ('from', 'to'):
        point = ob.get(key)
        if not isinstance(point, list) or len(point) != 2:
            f.fail(f'{where}.{key}', 'a point [x, y] in metres', point)
        ends.append([f.number({str(i): v}, str(i), f'{where}.{key}')
                     for i, v in enumerate(point)])
    (x0, y0), (x1, y1) = ends
    length = math.hypot(x1 - x0, y1 - y0)
    if length <= 0:
        f.fail(f'{where}.to', 'a point different from "from"', ob.get('to'))
    thickness = f.number(ob, 'thickness', where, 0.2, positive=True)
    height = f.number(ob, 'height', where, 1.0, positive=True)
    return Obstacle('wall', (x0 + x1) / 2, (y0 + y1) / 2, kind,
                    yaw=math.atan2(y1 - y0, x1 - x0), size=(length, thickness, height),
                    height=height, name=name)


def scenario_dir() -> pathlib.Path:
    return config_dir() / 'scenarios'


def list_scenarios():
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in scenario_dir().glob('*.yaml'))


def load_scenario(path_or_name) -> Scenario:
    """
    Load a scenario from a YAML path, or a shipped one by name (``scenario2``).

    :raises ScenarioError: naming the file, the field and what was expected.
    """
    path = pathlib.Path(path_or_name)
    if not path.is_file():
        candidate = scenario_dir() / f'{path.stem if path.suffix else path_or_name}.yaml'
        if path.suffix in ('', '.yaml', '.yml') and candidate.is_file() and path.parent == \
                pathlib.Path('.'):
            path = candidate
        else:
            raise ScenarioError(f'no scenario {str(path_or_name)!r}: not a file, and the '
                                f'shipped scenarios are {list_scenarios()}')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f'{path}: not valid YAML: {exc}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f'{path}: cannot read: {exc}') from None
    return _parse(data, str(path))
