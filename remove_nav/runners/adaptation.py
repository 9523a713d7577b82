"""
Adapting the policy and the monitor to a robot's own place, from bags of ordinary driving.

A person driving around has no goals, so they come from hindsight: at each scan the goal is
where the robot actually was a few metres further along its recorded odometry path (several
horizons), and the label is the first command recorded after the scan, snapped to the shipped
policy's action set. The last ``held_out`` fraction of each bag's time is never trained on: the
adapted policy's epistemic stream along it (20 Hz control ticks, the newest scan's cost map
composed with the newest odometry, one horizon) calibrates the monitor with the rule of
``remove-nav calibrate``, and both policies' requests on it are counted, as if each request
were answered at once.
"""

import dataclasses
import math
import pathlib
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from remove_nav.bags.frames import bag_laser_pose
from remove_nav.bags.reading import (BagError, commanded_scans, latest_before, odometry_pose,
                                     read_streams, scan_arrays, twist_of)
from remove_nav.core import husky
from remove_nav.core.changepoint import ChangepointConfig
from remove_nav.core.changepoint_calibration import baseline_from, calibrate, MIN_THRESHOLD
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig, ScanError
from remove_nav.core.demonstrations import snap_to_action
from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.monitor import CALIBRATED, HelpDetector
from remove_nav.core.paths import config_dir, write_json
from remove_nav.core.settings import ConfigError
import yaml

CONFIDENCE = 0.9
"""Level of the upper bound on the false-request rate, as ``calibrate`` uses it."""


@dataclasses.dataclass(frozen=True)
class AdaptSettings:
    """
    How ``remove-nav adapt`` reads the bags, trains and calibrates.

    :param scan_topic: :param odom_topic: :param cmd_topic: topic names in the bags.
    :param horizons: hindsight goals this far ahead along the driven path [m].
    :param calibration_horizon: the goal of the held-out stream [m] (the end of the drive when
        less is left).
    :param held_out: fraction of each bag's time, at its end, never trained on.
    :param target_rate: false requests per control tick allowed (upper 90 % bound).
    :param eps_min: the monitor's noise floor [nats] (the shipped calibration's).
    :param robot_length: :param robot_width: the chassis [m]; None: the Husky's.
    :param epochs: training passes per member; None: the shipped policy's.
    :param episode_s: training stretches this long are one episode for the validation split [s].
    :param max_command_delay_s: a command later than this after a scan is not its label [s].
    :param control_hz: the rate the live monitor samples the epistemic stream at [Hz].
    """

    scan_topic: str = 'scan'
    odom_topic: str = 'odom'
    cmd_topic: str = 'cmd_vel'
    horizons: Tuple[float, ...] = (2.0, 4.0, 6.0)
    calibration_horizon: float = 4.0
    held_out: float = 0.3
    target_rate: float = 2e-3
    eps_min: float = CALIBRATED.eps_min
    robot_length: Optional[float] = None
    robot_width: Optional[float] = None
    epochs: Optional[int] = None
    episode_s: float = 20.0
    max_command_delay_s: float = 0.5
    control_hz: float = CONTROL_HZ

    def __post_init__(self):
        if not 0.0 < self.held_out < 1.0:
            raise ConfigError(f'held_out must be in (0, 1), got {self.held_out!r}')
        if not 0.0 < self.target_rate < 1.0:
            raise ConfigError(f'target_rate must be in (0, 1), got {self.target_rate!r}')
        if not self.horizons or min(self.horizons) <= 0.0 or self.calibration_horizon <= 0.0:
            raise ConfigError(f'horizons must be positive, got {self.horizons!r} and '
                              f'{self.calibration_horizon!r}')
        try:
            husky.footprint_halves(self.robot_length, self.robot_width)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None

    @property
    def body_half_length(self) -> float:
        """Return base_link to the front bumper [m]."""
        return husky.footprint_halves(self.robot_length, self.robot_width)[0]

    @property
    def body_half_width(self) -> float:
        """Return base_link to either side [m]."""
        return husky.footprint_halves(self.robot_length, self.robot_width)[1]


@dataclasses.dataclass
class BagData:
    """
    What one bag gives: training samples and the held-out control ticks.

    :param maps: ``(N, L, L)`` float16 training cost maps; :param goal_distances: ``(N,)`` [m];
        :param actions: ``(N,)`` action indices; :param stretches: ``(N,)`` stretch of each.
    :param held_maps: ``(T, L, L)`` float16 cost maps at the held-out control ticks, with
        ``held_distances`` ``(T,)`` [m].
    """

    path: str
    mount: Tuple[float, float, float]
    mount_note: str
    train_m: float
    held_out_m: float
    train_s: float
    held_out_s: float
    maps: np.ndarray
    goal_distances: np.ndarray
    actions: np.ndarray
    stretches: np.ndarray
    held_maps: np.ndarray
    held_distances: np.ndarray
    skipped: Dict[str, str]
    horizons_reached: Dict[float, int]


def _path_length(xy: np.ndarray) -> np.ndarray:
    """Return ``(N,)`` cumulative path length along ``(N, 2)`` positions [m]."""
    if len(xy) < 2:
        return np.zeros(len(xy))
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def _goal_ahead(xy, s, i, part_end, horizon, clamp):
    """Return the position ``horizon`` metres after odometry ``i`` in its part, or None."""
    wanted = s[i] + horizon
    if wanted > s[part_end]:
        return tuple(xy[part_end]) if clamp else None
    k = int(np.searchsorted(s[:part_end + 1], wanted, side='left'))
    return tuple(xy[min(k, part_end)])


def read_bag(path, settings: AdaptSettings, action_set, costmap: CostmapConfig) -> BagData:
    """
    Read one bag into hindsight-goal training samples and held-out control ticks.

    :raises BagError: when a topic is missing, the laser is mounted upside down, or nothing
        usable is left.
    """
    skipped = {}
    streams = read_streams(path, {'scan': settings.scan_topic, 'odom': settings.odom_topic,
                                  'cmd': settings.cmd_topic}, ('scan', 'odom', 'cmd'), skipped)
    pose, note = bag_laser_pose(path, settings.scan_topic)
    odoms = streams['odom']
    odom_t = np.array([s for s, _ in odoms], dtype=np.int64)
    poses = np.array([odometry_pose(m) for _, m in odoms], dtype=np.float64)
    xy = poses[:, :2]
    s = _path_length(xy)
    start, end = int(odom_t[0]), int(odom_t[-1])
    split = start + (1.0 - settings.held_out) * (end - start)
    last_train = int(np.searchsorted(odom_t, split, side='left')) - 1
    parts = (max(last_train, 0), len(odoms) - 1)

    builder = CostmapBuilder(costmap)
    maps, distances, actions, stretches = [], [], [], []
    reached = dict.fromkeys(settings.horizons, 0)
    held_t, held_layers = [], []
    for stamp, scan, i, cmd in commanded_scans(streams['scan'], odoms, streams['cmd'],
                                               settings.max_command_delay_s,
                                               require_command=False):
        held = stamp >= split and i > last_train
        robot = tuple(poses[i])
        if held:
            goals = [_goal_ahead(xy, s, i, parts[1], settings.calibration_horizon, True)]
        elif cmd is None:
            continue
        else:
            goals = [_goal_ahead(xy, s, i, parts[0], h, False) for h in settings.horizons]
        if all(g is None for g in goals):
            continue
        first = next(g for g in goals if g is not None)
        try:
            builder.update(**scan_arrays(scan), robot_pose=robot, goal=first, laser_pose=pose)
        except ScanError:
            continue
        layer = builder.obstacle_layer
        if held:
            held_t.append(stamp)
            held_layers.append(layer.astype(np.float16))
            continue
        label = snap_to_action(*twist_of(cmd), action_set)
        for h, goal in zip(settings.horizons, goals):
            if goal is None:
                continue
            reached[h] += 1
            maps.append(builder.compose(layer, robot, goal).astype(np.float16))
            distances.append(math.hypot(goal[0] - robot[0], goal[1] - robot[1]))
            actions.append(label)
            stretches.append(int((stamp - start) * 1e-9 // settings.episode_s))
    held_maps, held_distances = _held_ticks(builder, held_t, held_layers, odom_t, poses, s,
                                            parts[1], settings)
    L = costmap.size_cells
    return BagData(
        path=str(path), mount=tuple(float(v) for v in pose), mount_note=note,
        train_m=float(s[parts[0]]), held_out_m=float(s[-1] - s[parts[0]]),
        train_s=(odom_t[parts[0]] - start) * 1e-9, held_out_s=(end - odom_t[parts[0]]) * 1e-9,
        maps=np.array(maps, dtype=np.float16).reshape(-1, L, L),
        goal_distances=np.array(distances, dtype=np.float32),
        actions=np.array(actions, dtype=np.int64), stretches=np.array(stretches, dtype=np.int64),
        held_maps=held_maps, held_distances=held_distances, skipped=skipped,
        horizons_reached=reached)


def _held_ticks(builder, held_t, held_layers, odom_t, poses, s, part_end, settings):
    """Return the cost maps and goal distances of the held-out part's control ticks."""
    L = builder.config.size_cells
    if not held_t:
        return np.zeros((0, L, L), dtype=np.float16), np.zeros(0, dtype=np.float32)
    period_ns = 1e9 / settings.control_hz
    ticks = np.arange(held_t[0], held_t[-1] + 1, period_ns)
    maps, distances = [], []
    odom_list = odom_t.tolist()
    for t in ticks:
        j = latest_before(held_t, t)
        i = latest_before(odom_list, t)
        robot = tuple(poses[i])
        goal = _goal_ahead(poses[:, :2], s, i, part_end, settings.calibration_horizon, True)
        maps.append(builder.compose(held_layers[j], robot, goal).astype(np.float16))
        distances.append(math.hypot(goal[0] - robot[0], goal[1] - robot[1]))
    return np.array(maps), np.array(distances, dtype=np.float32)


def epistemic(policy, maps, goal_distances, chunk: int = 2000) -> np.ndarray:
    """Return the ensemble's ``(N,)`` epistemic uncertainty [nats] on cost maps."""
    out = [policy.predict(policy.featurize_batch(maps[i:i + chunk].astype(np.float32),
                                                 goal_distances[i:i + chunk])).epistemic
           for i in range(0, len(maps), chunk)]
    return np.concatenate(out) if out else np.zeros(0)


def count_requests(signal, config: ChangepointConfig) -> int:
    """Count the help requests on a stream, each answered at once (reset with hold-off)."""
    detector, requests = HelpDetector(config), 0
    for x in signal:
        if detector.update(float(x)).help:
            requests += 1
            detector.reset(hold_off=True)
    return requests


def calibrate_monitor(signals: Sequence[np.ndarray], settings: AdaptSettings
                      ) -> Tuple[ChangepointConfig, dict]:
    """
    Calibrate the detector on held-out streams as ``remove-nav calibrate`` does.

    With too few samples for ``target_rate`` the lowest rate they can show is used instead, and
    with too few for a baseline the shipped calibration is kept; the returned notes say which.
    """
    samples = int(sum(len(x) for x in signals))
    base = ChangepointConfig(eps_min=settings.eps_min)
    notes = {'samples': samples, 'target_rate': settings.target_rate,
             'confidence': CONFIDENCE}
    try:
        config = baseline_from(signals, base)
    except ConfigError as exc:
        notes.update(calibrated=False, why=str(exc), rate_used=None)
        return CALIBRATED, notes
    decisions = max(sum(max(len(x) - config.warmup, 0) for x in signals), 1)
    showable = -math.log1p(-CONFIDENCE) / decisions
    rate = settings.target_rate
    if rate < showable:
        # The lowest rate the data can show: no false request above the threshold at all.
        rate = min(showable * (1.0 + 1e-9), 0.999)
        notes['why'] = (f'{samples} held-out ticks cannot show {settings.target_rate:g} false '
                        f'requests per tick (that needs '
                        f'{math.ceil(-math.log1p(-CONFIDENCE) / settings.target_rate)}); '
                        f'calibrated for {rate:.3g}, the lowest they can show')
    try:
        threshold = calibrate(signals, target_rate=rate, confidence=CONFIDENCE,
                              config=config).threshold
    except ConfigError as exc:
        notes.update(calibrated=False, why=str(exc), rate_used=rate)
        return dataclasses.replace(config, threshold=0.9999), notes
    notes.update(calibrated=True, rate_used=rate, lowest_safe_threshold=threshold)
    return dataclasses.replace(config, threshold=max(threshold, MIN_THRESHOLD)), notes


def params_file(model_path, changepoint: ChangepointConfig, mount, settings: AdaptSettings
                ) -> dict:
    """Return ``config/remove_nav.yaml`` with the adapted policy, monitor, mount and size."""
    data = yaml.safe_load((config_dir() / 'remove_nav.yaml').read_text())

    def block(node):
        return next(v for k, v in data.items() if str(k).split('/')[-1] == node)[
            'ros__parameters']

    policy = block('policy')
    policy['model_path'] = str(pathlib.Path(model_path).resolve())
    for node in (policy, block('uncertainty_monitor')):
        node['body_half_length'] = float(settings.body_half_length)
        node['body_half_width'] = float(settings.body_half_width)
    builder = block('costmap_builder')
    for key, value in zip(('laser_x', 'laser_y', 'laser_yaw'), mount):
        builder[key] = float(np.round(value, 6))
    monitor = block('uncertainty_monitor')['changepoint']
    for key, value in changepoint.to_mapping().items():
        monitor[key] = float(np.round(value, 6)) if isinstance(value, float) else value
    return data


def adapt(bags: Sequence, out, settings: AdaptSettings = AdaptSettings(),
          log: Callable[[str], None] = print, progress=True, command: str = '') -> dict:
    """
    Make ``out/policy.pt``, ``out/remove_nav.yaml``, ``out/adapt.json`` and ``out/report.md``.

    :param bags: rosbag2 folders or files of ordinary driving.
    :param log: where progress lines go.
    :return: the content of ``adapt.json``.
    :raises BagError: when a bag is unusable or none has enough driving to train on.
    """
    from remove_nav.core.policy import EnsemblePolicy
    shipped = EnsemblePolicy.load_default()
    costmap = CostmapConfig.from_mapping(shipped.manifest.get('costmap', {}), 'shipped policy')
    data = _read_bags(bags, settings, shipped, costmap, log)
    policy, report, n, notes = _train(data, settings, shipped, costmap, progress, command, log)
    held = [b for b in data if len(b.held_maps)]
    adapted_streams = [epistemic(policy, b.held_maps, b.held_distances) for b in held]
    shipped_streams = [epistemic(shipped, b.held_maps, b.held_distances) for b in held]
    monitor, calibration = calibrate_monitor(adapted_streams, settings)
    held_m = sum(b.held_out_m for b in data)
    asks = {'shipped': sum(count_requests(x, CALIBRATED) for x in shipped_streams),
            'adapted': sum(count_requests(x, monitor) for x in adapted_streams)}
    per_100m = {k: (round(100.0 * v / held_m, 2) if held_m > 0 else None)
                for k, v in asks.items()}
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = out / 'policy.pt'
    policy.manifest = {**policy.manifest, 'monitor': monitor.to_mapping(),
                       'calibration': calibration}
    policy.save(model)
    params = params_file(model, monitor, data[0].mount, settings)
    (out / 'remove_nav.yaml').write_text(
        '# Written by remove-nav adapt: config/remove_nav.yaml with the adapted policy, its\n'
        "# calibrated monitor, the bag's laser mount and the robot's size.\n"
        + yaml.safe_dump(params, sort_keys=False))
    summary = _summary(data, settings, asks, per_100m, n, adapted_streams, report, monitor,
                       calibration, notes)
    write_json(out / 'adapt.json', summary, default=float)
    (out / 'report.md').write_text(report_text(summary))
    return summary


def _read_bags(bags, settings, shipped, costmap, log) -> List[BagData]:
    """Read every bag into training samples and held-out ticks, saying what each gave."""
    data: List[BagData] = []
    for k, path in enumerate(bags):
        bag = read_bag(path, settings, shipped.action_set, costmap)
        log(f'{path}: {len(bag.maps)} training samples ({bag.train_m:.1f} m), '
            f'{len(bag.held_maps)} held-out ticks ({bag.held_out_m:.1f} m); {bag.mount_note}')
        for topic, why in bag.skipped.items():
            log(f'  skipped {topic}: {why}')
        data.append(bag)
    mounts = {b.mount for b in data}
    if len(mounts) > 1:
        log(f'  the bags disagree on the laser mount {sorted(mounts)}: the first is written')
    return data


def _train(data, settings, shipped, costmap, progress, command, log):
    """Train the ensemble on the bags' training parts; ``(policy, report, samples, notes)``."""
    import torch
    from remove_nav.core.training import train_policy
    n = sum(len(b.maps) for b in data)
    config = shipped.config
    if n <= config.components:
        raise BagError(
            f'{n} training samples from {len(data)} bag(s) ({sum(b.train_m for b in data):.1f} m '
            f'driven before the held-out part): too little to train on; a sample needs '
            f'{min(settings.horizons):g} m of driving after it')
    stretches = np.concatenate([b.stretches + 100000 * k for k, b in enumerate(data)])
    notes = []
    changes = {'epochs': settings.epochs} if settings.epochs else {}
    if len(np.unique(stretches)) < 2:
        changes['val_fraction'] = 0.0
        notes.append(f'all training is one {settings.episode_s:g} s stretch: no validation '
                     'split')
    config = dataclasses.replace(config, **changes)
    torch.set_num_threads(1)
    torch.manual_seed(config.seed)
    log(f'training {config.members} members on {n} samples, {config.epochs} epochs')
    manifest = {'dataset': {'bags': [str(b.path) for b in data], 'steps': n,
                            'episodes': int(len(np.unique(stretches))),
                            'source': 'rosbag2 of ordinary driving, hindsight goals',
                            'horizons_m': list(settings.horizons)},
                'costmap': costmap.to_mapping(), 'command': command}
    policy, report = train_policy(
        np.concatenate([b.maps for b in data]).astype(np.float32),
        np.concatenate([b.goal_distances for b in data]),
        np.concatenate([b.actions for b in data]), shipped.action_set, config,
        episode_ids=stretches, progress=progress, manifest=manifest)
    return policy, report, n, notes


def _summary(data, settings, asks, per_100m, n, adapted_streams, report, monitor,
             calibration, notes) -> dict:
    """Return what ``adapt.json`` holds."""
    held_m = sum(b.held_out_m for b in data)
    return {
        'train_m': round(sum(b.train_m for b in data), 3),
        'held_out_m': round(held_m, 3),
        'train_s': round(sum(b.train_s for b in data), 1),
        'held_out_s': round(sum(b.held_out_s for b in data), 1),
        'asks': asks, 'asks_per_100m': per_100m,
        'training_samples': n, 'held_out_ticks': int(sum(len(x) for x in adapted_streams)),
        'validation_accuracy': report.ensemble_val_accuracy,
        'monitor': {k: monitor.to_mapping()[k] for k in ('baseline', 'baseline_scale',
                                                         'eps_min', 'threshold')},
        'calibration': calibration,
        'laser_mount': list(data[0].mount),
        'robot': {'body_half_length': settings.body_half_length,
                  'body_half_width': settings.body_half_width},
        'bags': [{'path': b.path, 'train_m': round(b.train_m, 3),
                  'held_out_m': round(b.held_out_m, 3), 'samples': len(b.maps),
                  'horizons_reached': {str(h): c for h, c in b.horizons_reached.items()},
                  'mount': b.mount_note, 'skipped_topics': b.skipped} for b in data],
        'notes': notes,
        'settings': {k: (list(v) if isinstance(v, tuple) else v)
                     for k, v in dataclasses.asdict(settings).items()},
    }


def _fmt(value, digits=1) -> str:
    return 'n/a' if value is None else f'{value:.{digits}f}'


def report_text(summary: dict) -> str:
    """Return ``report.md``: what was learnt from how much, and what it can and cannot show."""
    cal, rate = summary['calibration'], summary['calibration']['target_rate']
    lines = [
        '# remove-nav adapt', '',
        f"Trained on {summary['train_m']:.1f} m ({summary['train_s']:.0f} s) of driving, "
        f"{summary['training_samples']} samples (hindsight goals at "
        f"{', '.join(f'{h:g}' for h in summary['settings']['horizons'])} m of path); held out "
        f"{summary['held_out_m']:.1f} m ({summary['held_out_s']:.0f} s), never trained on.", '',
        '| policy | help requests on the held-out driving | per 100 m |', '|---|---|---|',
        f"| shipped (its calibrated monitor) | {summary['asks']['shipped']} | "
        f"{_fmt(summary['asks_per_100m']['shipped'])} |",
        f"| adapted (monitor calibrated here) | {summary['asks']['adapted']} | "
        f"{_fmt(summary['asks_per_100m']['adapted'])} |", '',
        '## Monitor', '',
        f"Calibrated on the adapted policy's epistemic stream along the held-out driving "
        f"({cal['samples']} control ticks at {summary['settings']['control_hz']:g} Hz, goal "
        f"{summary['settings']['calibration_horizon']:g} m ahead), the rule of "
        f"`remove-nav calibrate`: the lowest threshold whose upper {cal['confidence']:.0%} "
        f'bound of false requests per tick is at most the target rate, and at least '
        f'{MIN_THRESHOLD}. Target rate {rate:g} per tick (about one false request per '
        f"{1.0 / rate / summary['settings']['control_hz']:.0f} s of driving).",
        f"Result: baseline {summary['monitor']['baseline']:.4g} nats, scale "
        f"{summary['monitor']['baseline_scale']:.3g}, threshold "
        f"{summary['monitor']['threshold']:.4g}.", '',
        '## What this data can and cannot show', '',
        f"- With no false request at all, {cal['samples']} ticks bound the rate only to "
        f"{-math.log1p(-cal['confidence']) / max(cal['samples'], 1):.2g} per tick "
        f"({cal['confidence']:.0%} confidence); the shipped default is calibrated for 1e-5, "
        'which needs about 230,000 ticks (3.2 hours).',
        '- The adapted figure counts requests on the same held-out driving the threshold was '
        'set on: out of sample for the policy, in sample for the threshold. Drive a second '
        'recording through `remove-nav replay --params-file` for an independent figure.',
        '- Requests are counted as if answered at once (reset with hold-off); nothing new was '
        'in the way while the person drove, so every request counts as a false one.',
        '- Nothing here measures how the adapted policy drives on its own, nor whether it still '
        'asks at what is new in its way: that needs a run with something new in the way.',
    ]
    if cal.get('why'):
        lines.append(f"- Calibration: {cal['why']}.")
    lines += [f'- {note}.' for note in summary['notes']]
    lines += ['', '## Bags', '']
    lines += [f"- {b['path']}: {b['train_m']:.1f} m trained, {b['held_out_m']:.1f} m held out, "
              f"{b['samples']} samples; {b['mount']}" for b in summary['bags']]
    return '\n'.join(lines) + '\n'
