"""
The paper's grid-world study of why the observation space matters (``remove-nav gridworld``).

PAPER.md sections 2 and 5, with the project's own cores. The Dijkstra expert drives
obstacle-free maps; a random forest (discrete grid) and an MC-dropout CNN (the grid rendered
to 100 x 100 images) learn from it in each observation space (global, goal-conditioned,
partial global). Each policy's changepoint detector is calibrated on held-out obstacle-free
maps. Then every policy meets maps with an unseen obstacle across its way, twice: with the
RE-MOVE loop (the detector asks, the scripted operator answers in words, the translator turns
them into grid moves, the agent moves on) and without feedback (nobody answers; the policy
carries on).

Measured per observation space and model: the AUROC of epistemic uncertainty for "an unseen
obstacle within 2 cells" over every free cell of the obstacle maps, the median uncertainty far
from and near the obstacle, help requests per episode (and how many far from it), success with
and without feedback. Writes the JSON, a markdown table and the figures.
"""

import dataclasses
from typing import Dict, List

import numpy as np

SPACES = ('global', 'goal_conditioned', 'partial_global')
MODELS = ('random_forest', 'cnn_mc_dropout', 'cnn_ensemble')
NEAR = 2                     # "an unseen obstacle within 2 cells" (Chebyshev: in the 5 x 5 view)
SIZE = 10                    # inner side L: a 14 x 14 map, 7 px per cell in 100 x 100 images
WINDOW = 5                   # L'

# The detector in grid ticks. factor and debounce are the Husky's (the rise it needs and how
# long it must hold); the settings counted in samples are scaled from a 20 Hz loop of minutes
# to episodes of 10 to 30 ticks; threshold comes from calibration per policy.
GRID_CHANGEPOINT = {'window': 5, 'hold_off': 3, 'hazard': 1 / 50, 'cap': 100, 'warmup': 20,
                    'eps_min': 0.05}

# Seed streams: demonstrations, calibration maps and evaluation maps never share a map.
_DEMOS, _CALIBRATION, _EVALUATION = 1, 2, 3


@dataclasses.dataclass(frozen=True)
class StudySettings:
    maps: int = 30
    seed: int = 0
    train_episodes: int = 2500
    cnn_train_episodes: int = 1000
    calibration_episodes: int = 400
    trees: int = 500
    max_depth: int = 50
    epochs: int = 10
    mc_samples: int = 20
    members: int = 5
    ensemble_epochs: int = 4
    prior_scale: float = 30.0
    density_scale: float = 1.0
    cnn_width: int = 8
    dropout: float = 0.3
    target_rate: float = 5e-3
    max_steps: int = 50
    max_helps: int = 5
    spaces: tuple = SPACES
    models: tuple = MODELS


def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, stream])


@dataclasses.dataclass
class Trained:
    """One observation space and model, trained, calibrated and evaluated."""

    space: str
    model: str
    policy: object
    observer: object
    changepoint: object
    metrics: Dict[str, float]
    with_feedback: list
    without_feedback: list
    cell_uncertainty: List[Dict[tuple, float]]


@dataclasses.dataclass
class Study:
    settings: StudySettings
    evaluation_maps: list
    trained: Dict[tuple, Trained]

    @property
    def results(self) -> Dict[str, Dict[str, Dict[str, float]]]:
        out: Dict[str, Dict[str, Dict[str, float]]] = {}
        for (space, model), t in self.trained.items():
            out.setdefault(space, {})[model] = t.metrics
        return out

    def to_json(self) -> dict:
        s = dataclasses.asdict(self.settings)
        s.update(size=SIZE, window=WINDOW, near_cells=NEAR)
        return {'results': self.results, 'settings': s,
                'changepoint': {f'{k[0]}/{k[1]}': {'threshold': t.changepoint.threshold,
                                                   'baseline': t.changepoint.baseline,
                                                   'baseline_scale': t.changepoint.baseline_scale}
                                for k, t in self.trained.items()}}


def run_study(settings: StudySettings) -> Study:
    """Train, calibrate and evaluate every requested (observation space, model)."""
    from tqdm import tqdm
    from remove_nav.core.actions import load_action_set
    from remove_nav.core.language import Translator
    from remove_sim import gridworld as gw
    demos = gw.demonstrations(SIZE, settings.train_episodes, _rng(settings.seed, _DEMOS))
    cnn_demos = np.flatnonzero(demos.episodes < settings.cnn_train_episodes)
    rng = _rng(settings.seed, _CALIBRATION)
    calibration = [gw.training_map(SIZE, rng) for _ in range(settings.calibration_episodes)]
    rng = _rng(settings.seed, _EVALUATION)
    evaluation = [gw.obstacle_map(SIZE, rng) for _ in range(settings.maps)]
    translator = Translator(load_action_set('grid'))
    jobs = [(s, m) for s in settings.spaces for m in settings.models]
    trained = {}
    stages = ('training', 'calibrating', 'sweeping', 'driving')
    with tqdm(total=len(jobs) * len(stages), desc='gridworld', unit='stage') as bar:
        for space, model in jobs:
            def stage(name):
                bar.set_postfix_str(f'{space} {model}: {name}')

            stage('training')
            policy, observer = train(space, model, demos,
                                     None if model == 'random_forest' else cnn_demos, settings)
            bar.update()
            stage('calibrating')
            changepoint, free, met = calibrate_detector(policy, observer, calibration,
                                                        settings)
            bar.update()
            stage('sweeping')
            cells, near, far = sweep(policy, observer, evaluation)
            bar.update()
            stage('driving')
            trained[space, model] = evaluate(space, model, policy, observer, changepoint, free,
                                             evaluation, translator, settings, cells, near, far)
            trained[space, model].metrics['detector_meets_target_rate'] = met
            bar.update()
    return Study(settings, evaluation, trained)


def train(space, model, demos, subset, settings: StudySettings):
    """Behaviour cloning of one policy on the expert's obstacle-free demonstrations."""
    from remove_nav.core import grid_policies as gp
    from remove_sim.gridworld_observations import Observer
    visual = model.startswith('cnn')
    observer = Observer(space, visual=visual, window=WINDOW)
    index = np.arange(len(demos)) if subset is None else subset
    observations = observer.batch([demos.maps[i] for i in index],
                                  [demos.cells[i] for i in index])
    actions = demos.actions[index]
    if not visual:
        config = gp.ForestConfig(trees=settings.trees, max_depth=settings.max_depth,
                                 seed=settings.seed)
        return gp.RandomForestPolicy(config).fit(observations, actions), observer
    branches = 'goal_conditioned' if space == 'goal_conditioned' else 'global'
    local_px = observations['local'].shape[-1]
    if model == 'cnn_ensemble':
        config = gp.CnnEnsembleConfig(members=settings.members,
                                      prior_scale=settings.prior_scale,
                                      density_scale=settings.density_scale,
                                      width=settings.cnn_width,
                                      epochs=settings.ensemble_epochs,
                                      seed=settings.seed)
        policy = gp.CnnEnsemblePolicy(branches, config, goal_scale=SIZE, local_px=local_px)
        return policy.fit(observations, actions), observer
    config = gp.CnnConfig(width=settings.cnn_width, dropout=settings.dropout,
                          mc_samples=settings.mc_samples, epochs=settings.epochs,
                          seed=settings.seed)
    policy = gp.McDropoutPolicy(branches, config, goal_scale=SIZE, local_px=local_px)
    return policy.fit(observations, actions), observer


def calibrate_detector(policy, observer, maps, settings: StudySettings):
    """
    Calibrate the detector's baseline and threshold on held-out obstacle-free driving.

    :return: ``(ChangepointConfig, episodes, met)``: ``met`` False when no threshold meets
        the target false-request rate (the strictest, 0.9999, is used then).
    """
    from remove_nav.core.changepoint import ChangepointConfig
    from remove_nav.core.changepoint_calibration import baseline_from, calibrate
    from remove_nav.runners.gridworld_episode import run_episodes
    from remove_nav.core.settings import ConfigError
    episodes = run_episodes(maps, policy, observer, max_steps=settings.max_steps)
    signals = [e.epistemic for e in episodes if e.ticks]
    config = baseline_from(signals, ChangepointConfig(**GRID_CHANGEPOINT))
    try:
        return calibrate(signals, target_rate=settings.target_rate, config=config), \
            episodes, True
    except ConfigError as exc:
        if not str(exc).startswith('no threshold meets'):
            raise                      # too little data: an error, not a guess
    # A policy too noisy for the target even at the strictest threshold: it is run at that
    # threshold and reported as not calibrated, rather than stopping the whole study.
    return dataclasses.replace(config, threshold=0.9999), episodes, False


def sweep(policy, observer, maps):
    """
    Epistemic uncertainty with the agent on every free cell of every map (goal excluded).

    Independent of where a policy happens to drive (one stuck in front of the obstacle would
    otherwise count the same state over and over).

    :return: ``(per-map {cell: nats}, near, far)`` with ``near`` / ``far`` the values with an
        unseen obstacle within / beyond :data:`NEAR` cells.
    """
    per_map, near, far = [], [], []
    for grid_map in maps:
        cells = [c for c in grid_map.free_cells() if c != grid_map.goal]
        epistemic = policy.act(observer.batch([grid_map] * len(cells), cells)).epistemic
        distance = grid_map.obstacle_distance()
        per_map.append(dict(zip(cells, epistemic.tolist())))
        for cell, value in zip(cells, epistemic):
            (near if distance[cell] <= NEAR else far).append(value)
    return per_map, np.asarray(near), np.asarray(far)


def _visited(episodes):
    """Epistemic at each newly visited cell of each episode, split near / far."""
    near, far = [], []
    for e in episodes:
        seen = set()
        for cell, value, distance in zip(e.cells, e.epistemic, e.obstacle_distance):
            if cell in seen:
                continue
            seen.add(cell)
            (near if distance <= NEAR else far).append(value)
    return np.asarray(near), np.asarray(far)


def _auroc(far, near):
    from remove_nav.core.uncertainty import auroc
    return auroc(far, near) if len(far) and len(near) else None


def evaluate(space, model, policy, observer, changepoint, free, maps, translator,
             settings: StudySettings, cells, near, far) -> Trained:
    """Drive the obstacle maps with and without feedback and measure."""
    from remove_nav.runners.gridworld_episode import run_episodes
    run = {'max_steps': settings.max_steps, 'max_helps': settings.max_helps,
           'seed': settings.seed}
    with_feedback = run_episodes(maps, policy, observer, changepoint, translator, **run)
    without = run_episodes(maps, policy, observer, changepoint, None, **run)
    visited_near, visited_far = _visited(without)
    helps = [len(e.helps) for e in with_feedback]
    far_helps = [sum(h.obstacle_distance > NEAR for h in e.helps) for e in with_feedback]
    free_signal = np.concatenate([e.epistemic for e in free])
    metrics = {
        'auroc': _auroc(far, near),
        'success_with_feedback': float(np.mean([e.reached for e in with_feedback])),
        'success_without_feedback': float(np.mean([e.reached for e in without])),
        'help_requests_per_episode': float(np.mean(helps)),
        'help_requests_far_per_episode': float(np.mean(far_helps)),
        'median_uncertainty_far': float(np.median(far)) if len(far) else None,
        'median_uncertainty_near': float(np.median(near)) if len(near) else None,
        'median_uncertainty_obstacle_free': float(np.median(free_signal)),
        'auroc_along_trajectories': _auroc(visited_far, visited_near),
        'success_obstacle_free': float(np.mean([e.reached for e in free])),
        'instructions_rejected': sum(h.status not in ('', 'ok')
                                     for e in with_feedback for h in e.helps),
    }
    return Trained(space, model, policy, observer, changepoint, metrics, with_feedback,
                   without, cells)


def _fmt(value, digits=2):
    return '-' if value is None else f'{value:.{digits}f}'


def markdown_table(results) -> str:
    """Return the study's table: one row per observation space and model."""
    rows = ['| observation space | model | AUROC (obstacle within 2 cells) | median uncertainty '
            'far / near [nats] | help requests per episode (far from the obstacle) | success '
            'with feedback | success without feedback |',
            '|---|---|---|---|---|---|---|']
    uncalibrated = False
    for space, models in results.items():
        for model, m in models.items():
            mark = '' if m.get('detector_meets_target_rate', True) else ' *'
            uncalibrated |= bool(mark)
            rows.append(
                f"| {space} | {model}{mark} | {_fmt(m['auroc'])} | "
                f"{_fmt(m['median_uncertainty_far'], 3)} / "
                f"{_fmt(m['median_uncertainty_near'], 3)} | "
                f"{_fmt(m['help_requests_per_episode'])} "
                f"({_fmt(m['help_requests_far_per_episode'])}) | "
                f"{100 * m['success_with_feedback']:.0f} % | "
                f"{100 * m['success_without_feedback']:.0f} % |")
    if uncalibrated:
        rows.append('\n\\* no detector threshold met the target false-request rate on the '
                    'obstacle-free calibration maps; run at the strictest (0.9999).')
    return '\n'.join(rows) + '\n'
