"""
Behaviour cloning of the ensemble policy on demonstrations, and its novelty calibration.

Each member of :class:`~remove_nav.core.policy.EnsemblePolicy` is trained by maximum likelihood
(cross entropy) on its own bootstrap resample of the demonstrations and from its own random
initialisation (seed + member index), so the members agree where there was data and disagree
where there was none. The train/validation split holds out whole episodes.
"""

import dataclasses
import math
from typing import Callable, Mapping, Optional, Tuple, Union

import numpy as np
from remove_nav.core import __version__
from remove_nav.core.actions import ActionSet
from remove_nav.core.checkpoint import MANIFEST_KEYS
from remove_nav.core.features import PCAFeaturizer
from remove_nav.core.policy import EnsembleMLP, EnsemblePolicy, PolicyConfig
from remove_nav.core.uncertainty import auroc
import torch
from torch.nn import functional

_MIN_INPUT_STD = 1e-6


@dataclasses.dataclass(frozen=True)
class TrainingReport:
    """
    What a training run did and how well it went; also stored in the policy manifest.

    Accuracies are fractions of demonstration actions reproduced (argmax); validation values
    are None when ``val_fraction`` is 0.
    """

    split: str
    n_train: int
    n_val: int
    train_episodes: int
    val_episodes: int
    action_counts: Mapping[str, int]
    member_train_accuracy: Tuple[float, ...]
    ensemble_train_accuracy: float
    member_val_accuracy: Optional[Tuple[float, ...]]
    ensemble_val_accuracy: Optional[float]
    val_epistemic_median: Optional[float]
    loss_history: Tuple[float, ...]

    def to_mapping(self) -> dict:
        out = dataclasses.asdict(self)
        for key, value in out.items():
            if isinstance(value, tuple):
                out[key] = list(value)
        out['action_counts'] = dict(self.action_counts)
        return out


def train_policy(maps: np.ndarray, goal_distances: np.ndarray, actions: np.ndarray,
                 action_set: ActionSet, config: Optional[PolicyConfig] = None,
                 episode_ids: Optional[np.ndarray] = None,
                 progress: Union[bool, Callable[[int, int, dict], None]] = False,
                 manifest: Optional[Mapping] = None) -> Tuple[EnsemblePolicy, TrainingReport]:
    """
    Behaviour cloning: fit the featurizer and the K members on demonstrations.

    The train/validation split holds out whole episodes, so validation never sees a
    near-copy of a training sample. The PCA featurizer is fitted on the training maps only.

    :param maps: ``(N, L, L)`` float32 cost maps, the observation at each step.
    :param goal_distances: ``(N,)`` distance to the goal at each step [m].
    :param actions: ``(N,)`` expert action per step: indices into ``action_set`` or names.
    :param action_set: the actions to classify over.
    :param config: ensemble shape and training settings; defaults when None.
    :param episode_ids: ``(N,)`` episode of each step; None splits by sample instead.
    :param progress: True for a tqdm bar; or a callable ``progress(epoch, epochs, info)``
        called after each epoch with ``info = {'loss': mean cross entropy}``.
    :param manifest: plain values to record with the policy (dataset description, creation
        time, command line); keys must not clash with those training fills in
        (:data:`~remove_nav.core.checkpoint.MANIFEST_KEYS`).
    :return: the trained policy and a :class:`TrainingReport`.
    :raises ValueError: on inconsistent lengths, unknown actions or too few episodes.
    """
    config = config or PolicyConfig()
    maps, goal_distances, labels, episode_ids = _checked_inputs(
        maps, goal_distances, actions, action_set, episode_ids, manifest)
    n = len(maps)
    val, split, n_train_ep, n_val_ep = _split_by_episode(n, episode_ids,
                                                         config.val_fraction, config.seed)
    train = ~val
    if train.sum() <= config.components:
        raise ValueError(f'{int(train.sum())} training samples cannot fit '
                         f'{config.components} PCA components; record more demonstrations')

    featurizer = PCAFeaturizer(k=config.components).fit(maps[train], goal_distances[train])
    policy = EnsemblePolicy(featurizer, action_set, config)
    obs_train = policy.featurize_batch(maps[train], goal_distances[train])
    obs_val = policy.featurize_batch(maps[val], goal_distances[val])
    y_train, y_val = labels[train], labels[val]

    net = policy.network
    _set_input_normalisation(net, obs_train)
    losses = _fit(net, obs_train, y_train, config, progress)
    policy.refresh()

    member_train, ensemble_train, _ = _accuracies(policy, obs_train, y_train)
    member_val, ensemble_val, val_epistemic = _accuracies(policy, obs_val, y_val)
    counts = np.bincount(y_train, minlength=len(action_set))
    report = TrainingReport(
        split=split, n_train=int(train.sum()), n_val=int(val.sum()),
        train_episodes=n_train_ep, val_episodes=n_val_ep,
        action_counts={name: int(c) for name, c in zip(action_set.names, counts)},
        member_train_accuracy=member_train, ensemble_train_accuracy=ensemble_train,
        member_val_accuracy=member_val, ensemble_val_accuracy=ensemble_val,
        val_epistemic_median=val_epistemic, loss_history=tuple(losses))
    computed = {
        'package_version': __version__,
        'torch_version': str(torch.__version__),
        'seeds': {'split': config.seed,
                  'members': [config.seed + m for m in range(config.members)]},
        'training': report.to_mapping(),
    }
    policy.manifest = {**dict(manifest or {}), **computed}
    return policy, report


def _checked_inputs(maps, goal_distances, actions, action_set: ActionSet, episode_ids,
                    manifest):
    """
    Convert and check :func:`train_policy`'s data before anything is drawn from a generator.

    :return: ``(maps, goal_distances, labels, episode_ids)`` as arrays of the same length N.
    :raises ValueError: on inconsistent lengths, unknown actions or a clashing manifest key.
    """
    maps = np.asarray(maps, dtype=np.float32)
    goal_distances = np.asarray(goal_distances, dtype=np.float32)
    labels = _labels(actions, action_set)
    n = len(maps)
    if maps.ndim != 3:
        raise ValueError(f'maps must be (N, L, L), got shape {maps.shape}')
    if goal_distances.shape != (n,) or labels.shape != (n,):
        raise ValueError(f'maps, goal_distances and actions must have the same length N; '
                         f'got {n}, {goal_distances.shape}, {labels.shape}')
    if episode_ids is not None:
        episode_ids = np.asarray(episode_ids)
        if episode_ids.shape != (n,):
            raise ValueError(f'episode_ids must have shape ({n},), got {episode_ids.shape}')
    clash = sorted(set(manifest or {}) & set(MANIFEST_KEYS))
    if clash:
        raise ValueError(f'manifest keys {clash} are filled in by training; rename them')
    return maps, goal_distances, labels, episode_ids


def _set_input_normalisation(net: EnsembleMLP, obs_train: np.ndarray):
    """Store the training observations' mean, std and standardised range in ``net``."""
    with torch.no_grad():
        net.input_mean.copy_(torch.from_numpy(obs_train.mean(axis=0)))
        std = obs_train.std(axis=0)
        # Like the featurizer: a constant column is only centred, never blown up.
        safe_std = np.where(std < _MIN_INPUT_STD, 1.0, std).astype(np.float32)
        standard = (obs_train - obs_train.mean(axis=0)) / safe_std
        net.input_low.copy_(torch.from_numpy(standard.min(axis=0)))
        net.input_high.copy_(torch.from_numpy(standard.max(axis=0)))
        net.input_std.copy_(torch.from_numpy(np.where(std < _MIN_INPUT_STD, 1.0, std)
                                             .astype(np.float32)))


def _accuracies(policy: EnsemblePolicy, obs: np.ndarray, y: np.ndarray):
    """
    Score the trained policy on ``(obs, y)``.

    :return: ``(per-member accuracies, ensemble accuracy, median epistemic [nats])``, all
        None when ``obs`` is empty.
    """
    if len(obs) == 0:
        return None, None, None
    pred = policy.predict(obs)
    members = tuple(float(a) for a in (pred.probs.argmax(axis=-1) == y[:, None])
                    .mean(axis=0))
    return members, float((pred.indices == y).mean()), float(np.median(pred.epistemic))


def _labels(actions, action_set: ActionSet) -> np.ndarray:
    actions = np.asarray(actions)
    if actions.dtype.kind in 'USO':
        unknown = sorted(set(actions.tolist()) - set(action_set.names))
        if unknown:
            raise ValueError(f'actions {unknown} are not in the {action_set.name} action '
                             f'set {list(action_set.names)}')
        lookup = {name: i for i, name in enumerate(action_set.names)}
        return np.array([lookup[a] for a in actions.tolist()], dtype=np.int64)
    if actions.dtype.kind not in 'iu':
        raise ValueError(f'actions must be integer indices or names, got dtype '
                         f'{actions.dtype}')
    if actions.size and (actions.min() < 0 or actions.max() >= len(action_set)):
        raise ValueError(f'action indices must be in [0, {len(action_set) - 1}] for the '
                         f'{action_set.name} action set, got [{actions.min()}, '
                         f'{actions.max()}]')
    return actions.astype(np.int64)


def _split_by_episode(n, episode_ids, val_fraction, seed):
    """
    Hold out whole episodes (or, without episode ids, samples) for validation.

    :return: ``(val, split, train_episodes, val_episodes)``: a ``(N,)`` bool mask of the
        validation samples, ``'episode'``, ``'sample'`` or ``'none'``, and episode counts
        (0 when unknown).
    """
    rng = np.random.default_rng(seed)
    if val_fraction == 0.0:
        episodes = 0 if episode_ids is None else len(np.unique(episode_ids))
        return np.zeros(n, dtype=bool), 'none', episodes, 0
    if episode_ids is None:
        val = np.zeros(n, dtype=bool)
        val[rng.permutation(n)[:max(1, int(round(val_fraction * n)))]] = True
        return val, 'sample', 0, 0
    episodes = np.unique(episode_ids)
    if len(episodes) < 2:
        raise ValueError(f'need at least 2 episodes to hold some out for validation, got '
                         f'{len(episodes)}; record more episodes, set val_fraction=0, or pass '
                         f'episode_ids=None to split by sample (optimistic: neighbouring '
                         f'samples of an episode are near copies)')
    n_val = min(len(episodes) - 1, max(1, int(round(val_fraction * len(episodes)))))
    held_out = rng.permutation(episodes)[:n_val]
    return np.isin(episode_ids, held_out), 'episode', len(episodes) - n_val, n_val


def _fit(net: EnsembleMLP, obs: np.ndarray, labels: np.ndarray, config: PolicyConfig,
         progress) -> list:
    """
    Train all members at once; member m sees only its own bootstrap sample and shuffles.

    The loss is the sum of the members' mean cross entropies, and AdamW works elementwise, so
    each member's update is exactly what it would be if it were trained alone.

    :return: mean cross entropy per epoch [nats].
    """
    n = len(obs)
    k = net.members
    rngs = [np.random.default_rng(config.seed + m) for m in range(k)]
    if config.bootstrap:
        samples = [rng.integers(0, n, size=n) for rng in rngs]
    else:
        samples = [np.arange(n) for _ in rngs]
    x_all = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))
    y_all = torch.from_numpy(labels.astype(np.int64))
    batch = min(config.batch_size, n)
    optimiser = torch.optim.AdamW(net.parameters(), lr=config.learning_rate,
                                  weight_decay=config.weight_decay)
    bar = None
    if progress is True:
        from tqdm.auto import tqdm
        bar = tqdm(total=config.epochs, desc=f'training {k} members', unit='epoch')
    callback = progress if callable(progress) else None
    history = []
    net.train()
    try:
        for epoch in range(config.epochs):
            order = torch.from_numpy(np.stack([s[rng.permutation(n)]
                                               for s, rng in zip(samples, rngs)]))
            total, steps = 0.0, 0
            for start in range(0, n, batch):
                idx = order[:, start:start + batch]
                logits = net(x_all[idx])
                loss = functional.cross_entropy(logits.reshape(-1, logits.shape[-1]),
                                                y_all[idx].reshape(-1)) * k
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                optimiser.step()
                total += float(loss.detach()) / k
                steps += 1
            history.append(total / steps)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f'{history[-1]:.4f}')
            if callback is not None:
                callback(epoch + 1, config.epochs, {'loss': history[-1]})
    finally:
        net.eval()
        if bar is not None:
            bar.close()
    return history


def calibration_summary(policy: EnsemblePolicy, free_obs: np.ndarray,
                        novel_obs: np.ndarray) -> dict:
    """
    How well epistemic uncertainty tells novel obstacles from familiar, obstacle-free views.

    :param free_obs: ``(N, k + 1)`` held-out obstacle-free observations.
    :param novel_obs: ``(M, k + 1)`` observations with a novel obstacle near the robot.
    :return: plain dict: counts, median (and free p95) epistemic on each [nats],
        ``ratio_of_medians`` (novel / free; inf when the free median is 0), ``auroc``
        (epistemic, novel = positive), and for comparison ``auroc_total`` of the predictive
        entropy, which also rises where several actions are fine.
    :raises ValueError: when either set is empty.
    """
    if len(free_obs) == 0 or len(novel_obs) == 0:
        raise ValueError(f'calibration needs both sets, got {len(free_obs)} free and '
                         f'{len(novel_obs)} novel observations')
    free = policy.predict(free_obs)
    novel = policy.predict(novel_obs)
    free_median = float(np.median(free.epistemic))
    novel_median = float(np.median(novel.epistemic))
    return {
        'n_free': int(len(free_obs)),
        'n_novel': int(len(novel_obs)),
        'free_median_epistemic': free_median,
        'free_p95_epistemic': float(np.percentile(free.epistemic, 95)),
        'novel_median_epistemic': novel_median,
        'ratio_of_medians': novel_median / free_median if free_median > 0 else math.inf,
        'auroc': auroc(free.epistemic, novel.epistemic),
        'auroc_total': auroc(free.total, novel.total),
    }


__all__ = ['TrainingReport', 'calibration_summary', 'train_policy']
