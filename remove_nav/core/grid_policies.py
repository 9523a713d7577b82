"""
The grid worlds' policies and their uncertainty (PAPER.md section 5).

- :class:`RandomForestPolicy`: the discrete grid world's policy, a scikit-learn random forest
  (500 trees, max depth 50, as in the paper) whose trees are the ensemble members.
- :class:`McDropoutPolicy`: the visual grid world's CNN policies, with MC-dropout as the
  ensemble: goal-conditioned (a CNN branch on the local image and a dense branch on the goal
  vector) or global (two CNN branches, the global image and the local image).

Both give every member's action distribution, ``(N, K, A)``, and split its uncertainty with the
same :func:`~remove_nav.core.uncertainty.decompose` as the Husky's ensemble: epistemic is the
mutual information between the action and the member.

Observations are what :class:`remove_sim.gridworld_observations.Observer` builds: ``(N, F)``
cell vectors for the forest, dicts of uint8 images (``global``, ``local``) and a ``goal``
vector for the CNNs.
"""

import dataclasses
from typing import Dict, Optional

import numpy as np
from remove_nav.core.settings import setting, Settings
from remove_nav.core.uncertainty import decompose
import torch
from torch import nn

N_ACTIONS = 4                # up, right, down, left (config/actions/grid.yaml)


@dataclasses.dataclass(frozen=True)
class Decision:
    """
    What a policy decided for a batch of observations.

    :param actions: ``(N,)`` int64, the most probable action of the members' mean.
    :param probs: ``(N, A)`` float64, the members' mean action distribution.
    :param epistemic: ``(N,)`` float64 mutual information [nats].
    :param aleatoric: ``(N,)`` float64 mean member entropy [nats].
    :param total: ``(N,)`` float64 entropy of the mean [nats].
    """

    actions: np.ndarray
    probs: np.ndarray
    epistemic: np.ndarray
    aleatoric: np.ndarray
    total: np.ndarray


def decide(member_probs: np.ndarray) -> Decision:
    """Return the action and the uncertainty of ``(N, K, A)`` member distributions."""
    epistemic, aleatoric, total = decompose(member_probs)
    mean = member_probs.mean(axis=1)
    return Decision(mean.argmax(axis=1), mean, epistemic, aleatoric, total)


def _check_labels(actions: np.ndarray, n: int) -> np.ndarray:
    actions = np.asarray(actions, dtype=np.int64).ravel()
    if actions.shape != (n,):
        raise ValueError(f'need one action per observation: {n} observations, '
                         f'{actions.size} actions')
    if n == 0:
        raise ValueError('no demonstrations to learn from')
    if actions.min() < 0 or actions.max() >= N_ACTIONS:
        raise ValueError(f'actions must be indices 0..{N_ACTIONS - 1}, got '
                         f'{actions.min()}..{actions.max()}')
    return actions


@dataclasses.dataclass(frozen=True)
class ForestConfig(Settings):
    """Settings of the random-forest policy (paper: 500 trees, depth 50)."""

    trees: int = setting(500, 'Trees in the forest, the ensemble members.', low=2, high=100_000)
    max_depth: int = setting(50, 'Deepest a tree may grow [levels].', low=1, high=10_000)
    seed: int = setting(0, 'Seed of the bootstrap samples and feature choices.', low=0,
                        high=2**32 - 1)
    jobs: int = setting(1, 'Worker threads for fitting (a 2-core machine: 1 or 2).', low=1,
                        high=64)


class RandomForestPolicy:
    """
    A random forest on flat observations; every tree is one ensemble member.

    :param config: :class:`ForestConfig`; None for the paper's settings.
    """

    def __init__(self, config: Optional[ForestConfig] = None):
        self.config = config or ForestConfig()
        self.forest = None

    def fit(self, observations: np.ndarray, actions: np.ndarray) -> 'RandomForestPolicy':
        """
        Behaviour cloning: fit the forest to expert ``(observation, action)`` pairs.

        :param observations: ``(N, F)`` float32.
        :param actions: ``(N,)`` action indices.
        """
        from sklearn.ensemble import RandomForestClassifier
        observations = np.asarray(observations, dtype=np.float32)
        actions = _check_labels(actions, len(observations))
        cfg = self.config
        self.forest = RandomForestClassifier(
            n_estimators=cfg.trees, max_depth=cfg.max_depth, random_state=cfg.seed,
            n_jobs=cfg.jobs).fit(observations, actions)
        return self

    def member_probs(self, observations: np.ndarray) -> np.ndarray:
        """
        Give each tree's action distribution.

        :return: ``(N, K, A)`` float64 (A = 4 even when the demonstrations lacked an action).
        """
        if self.forest is None:
            raise RuntimeError('the forest is not fitted: call fit() first')
        x = np.ascontiguousarray(observations, dtype=np.float32)
        out = np.zeros((len(x), len(self.forest.estimators_), N_ACTIONS))
        columns = self.forest.classes_.astype(np.int64)
        for k, tree in enumerate(self.forest.estimators_):
            out[:, k, columns] = tree.predict_proba(x, check_input=False)
        return out

    def act(self, observations: np.ndarray) -> Decision:
        return decide(self.member_probs(observations))


@dataclasses.dataclass(frozen=True)
class CnnConfig(Settings):
    """Settings of a CNN policy with MC-dropout."""

    width: int = setting(8, 'Channels of the first convolution (later ones have twice).',
                         low=1, high=256)
    hidden: int = setting(64, 'Units of the dense layer of the head.', low=2, high=4096)
    dropout: float = setting(0.3, 'Dropout probability of the head, in training and in the '
                             'MC samples.', low=0.0, high=0.9)
    mc_samples: int = setting(30, 'Dropout masks drawn per observation: the ensemble members.',
                              low=2, high=10_000)
    epochs: int = setting(10, 'Passes over the demonstrations.', low=1, high=10_000)
    batch_size: int = setting(64, 'Demonstrations per gradient step.', low=1, high=100_000)
    learning_rate: float = setting(2e-3, 'Adam step size.', low=1e-6, high=1.0)
    seed: int = setting(0, 'Seed of the weights, the batches and the dropout masks.', low=0,
                        high=2**32 - 1)


def _image(batch: np.ndarray) -> torch.Tensor:
    # uint8 grey -> float, walls and obstacles (black) high: what the filters must find.
    return 1.0 - torch.as_tensor(batch, dtype=torch.float32) / 255.0


class _ImageBranch(nn.Module):
    """Strided convolutions to a flat feature vector; ``layers`` halvings of the image."""

    def __init__(self, width: int, layers: int):
        super().__init__()
        self.convs = nn.ModuleList()
        channels = 1
        for i in range(layers):
            out = width if i == 0 else 2 * width
            self.convs.append(nn.Conv2d(channels, out, 4 if i == 0 else 3, stride=2))
            channels = out

    @property
    def channels(self):
        return [conv.out_channels for conv in self.convs]

    def forward(self, x, masks=None):
        for i, conv in enumerate(self.convs):
            # leaky: with plain ReLUs the global branch died in training (all features 0)
            x = nn.functional.leaky_relu(conv(x), 0.01)
            if masks is not None:
                x = x * masks[i][:, :, None, None]
        return x.flatten(1)


class GridCnn(nn.Module):
    """
    The CNN of one observation space.

    ``goal_conditioned``: a CNN branch on the local image and a dense branch on the goal
    vector. ``global`` (and ``partial_global``): a CNN branch on the global image and one on
    the local image. Both: a dense layer, then the action logits.

    Dropout follows every layer but the output and the global image's convolutions; the
    local convolutions drop whole channels (spatial dropout), dense layers single units. The
    global branch has none so that it runs once per observation, not once per member: 20
    passes of a 100 x 100 CNN per observation would take most of the study's time (and with
    channel dropout in all three of its layers it learned nothing: its features died).

    Every forward pass takes its dropout masks as an argument, one row per member and
    observation: drawn fresh in training, K fixed members for the MC-dropout ensemble.
    """

    def __init__(self, branches: str, config: CnnConfig, goal_scale: float,
                 local_px: int = 35, global_px: int = 100):
        super().__init__()
        if branches not in ('goal_conditioned', 'global'):
            raise ValueError(f"branches must be 'goal_conditioned' or 'global', got "
                             f'{branches!r}')
        self.branches, self.goal_scale, self.p = branches, float(goal_scale), config.dropout
        self.local = _ImageBranch(config.width, 2)
        sizes = {'local': self.local.channels}
        if branches == 'goal_conditioned':
            self.goal = nn.Linear(3, 16)
            sizes['goal'] = [16]
        else:
            self.glob = _ImageBranch(config.width, 3)
        sizes['hidden'] = [config.hidden]
        self.mask_sizes = sizes
        with torch.no_grad():
            size = self._branches(self._dummy(local_px, global_px), self.ones(1)).shape[1]
        self.fc1 = nn.Linear(size, config.hidden)
        self.fc2 = nn.Linear(config.hidden, N_ACTIONS)

    def _dummy(self, local_px, global_px):
        obs = {'local': np.zeros((1, 1, local_px, local_px), dtype=np.uint8),
               'goal': np.zeros((1, 3), dtype=np.float32),
               'global': np.zeros((1, 1, global_px, global_px), dtype=np.uint8)}
        return obs

    def ones(self, n: int):
        """Dropout masks that keep everything, for ``n`` rows."""
        return {k: [torch.ones(n, c) for c in v] for k, v in self.mask_sizes.items()}

    def draw_masks(self, n: int, generator: torch.Generator):
        """``n`` rows of dropout masks, scaled by ``1 / (1 - p)`` so the mean is kept."""
        keep = 1.0 - self.p
        return {k: [(torch.rand(n, c, generator=generator) < keep) / keep for c in v]
                for k, v in self.mask_sizes.items()}

    def _branches(self, obs, masks, members=1):
        local = np.repeat(obs['local'], members, axis=0) if members > 1 else obs['local']
        parts = [self.local(_image(local), masks['local'])]
        if self.branches == 'goal_conditioned':
            goal = torch.as_tensor(obs['goal'], dtype=torch.float32) / self.goal_scale
            goal = torch.relu(self.goal(goal)).repeat_interleave(members, dim=0)
            parts.append(goal * masks['goal'][0])
        else:
            parts.append(self.glob(_image(obs['global'])).repeat_interleave(members, dim=0))
        return torch.cat(parts, dim=1)

    def forward(self, obs: Dict[str, np.ndarray], masks, members: int = 1) -> torch.Tensor:
        """
        Compute the logits of each observation under ``members`` dropout masks.

        :param masks: :meth:`draw_masks`, ``N * members`` rows, consecutive per observation.
        :return: ``(N * members, A)`` logits.
        """
        hidden = torch.relu(self.fc1(self._branches(obs, masks, members)))
        return self.fc2(hidden * masks['hidden'][0])


class McDropoutPolicy:
    """
    A CNN policy whose dropout masks are the ensemble members (Gal & Ghahramani 2016).

    :param branches: ``goal_conditioned`` or ``global`` (the two-branch net, also for
        partial global visibility).
    :param config: :class:`CnnConfig`.
    :param goal_scale: divides the goal vector [cells], e.g. the inner side L.
    :param local_px: side of the local image [px].
    """

    def __init__(self, branches: str, config: Optional[CnnConfig] = None,
                 goal_scale: float = 10.0, local_px: int = 35):
        self.config = config or CnnConfig()
        with torch.random.fork_rng():      # seeded weights, the caller's generator untouched
            torch.manual_seed(self.config.seed)
            self.net = GridCnn(branches, self.config, goal_scale, local_px)
        self.losses = []
        self._members = None

    def fit(self, observations: Dict[str, np.ndarray], actions: np.ndarray,
            progress=None) -> 'McDropoutPolicy':
        """
        Behaviour cloning with cross-entropy and Adam.

        :param observations: dict of stacked arrays (see the module docstring).
        :param actions: ``(N,)`` action indices.
        :param progress: called with no argument after each epoch (a progress bar), or None.
        """
        n = len(next(iter(observations.values())))
        labels = torch.as_tensor(_check_labels(actions, n))
        cfg = self.config
        generator = torch.Generator().manual_seed(cfg.seed)
        optimiser = torch.optim.Adam(self.net.parameters(), lr=cfg.learning_rate)
        loss_fn = nn.CrossEntropyLoss()
        self.net.train()
        for _ in range(cfg.epochs):
            order = torch.randperm(n, generator=generator).numpy()
            total = 0.0
            for start in range(0, n, cfg.batch_size):
                index = order[start:start + cfg.batch_size]
                batch = {k: v[index] for k, v in observations.items()}
                logits = self.net(batch, self.net.draw_masks(len(index), generator))
                loss = loss_fn(logits, labels[index])
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                total += float(loss.detach()) * len(index)
            self.losses.append(total / n)
            if progress is not None:
                progress()
        self.net.eval()
        self._members = None
        return self

    def member_probs(self, observations: Dict[str, np.ndarray], chunk: int = 32) -> np.ndarray:
        """
        Give the action distribution under each of K = ``mc_samples`` dropout masks.

        The masks are drawn once from ``config.seed``: member k is the same network for every
        observation, so an observation's uncertainty does not depend on the batch it comes in.

        :return: ``(N, K, A)`` float64.
        """
        k = self.config.mc_samples
        n = len(next(iter(observations.values())))
        if self._members is None:
            generator = torch.Generator().manual_seed(self.config.seed + 1)
            self._members = self.net.draw_masks(k, generator)
        out = np.empty((n, k, N_ACTIONS))
        self.net.eval()
        with torch.inference_mode():
            for start in range(0, n, chunk):
                batch = {key: v[start:start + chunk] for key, v in observations.items()}
                m = len(batch['local'])
                masks = {key: [mask.repeat(m, 1) for mask in v]
                         for key, v in self._members.items()}
                logits = self.net(batch, masks, members=k).double().reshape(m, k, N_ACTIONS)
                out[start:start + m] = torch.softmax(logits, dim=2).numpy()
        return out

    def act(self, observations: Dict[str, np.ndarray]) -> Decision:
        return decide(self.member_probs(observations))


@dataclasses.dataclass(frozen=True)
class CnnEnsembleConfig(Settings):
    """Settings of an ensemble of CNNs with randomized prior functions."""

    members: int = setting(5, 'CNNs in the ensemble, each on its own bootstrap resample.',
                           low=2, high=100)
    prior_scale: float = setting(
        3.0, 'beta: each member outputs trained(x) + beta * prior(x), the prior a fixed random '
             'CNN of the same shape (Osband et al. 2018).', low=0.0, high=100.0)
    width: int = setting(8, 'Channels of the first convolution (later ones have twice).',
                         low=1, high=256)
    hidden: int = setting(64, 'Units of the dense layer of the head.', low=2, high=4096)
    epochs: int = setting(10, "Passes over each member's resample.", low=1, high=10_000)
    batch_size: int = setting(64, 'Demonstrations per gradient step.', low=1, high=100_000)
    learning_rate: float = setting(2e-3, 'Adam step size.', low=1e-6, high=1.0)
    seed: int = setting(0, 'Seed of the weights, the priors, the resamples and the batches.',
                        low=0, high=2**32 - 1)
    density_scale: float = setting(
        0.0, 'Gate the priors by how unlike the demonstrations the local view is: the distance '
             'of its cell-averaged darkness to the nearest demonstration view, over this, '
             'clipped to 1 (0: no gate, the priors always act).', low=0.0, high=100.0)


def view_features(local: np.ndarray, cell_px: int = 7) -> np.ndarray:
    """Average the local images over each cell: ``(N, (px / cell_px) ** 2)`` darkness."""
    x = 1.0 - np.asarray(local, dtype=np.float32).reshape(len(local), -1) / 255.0
    side = int(round(np.sqrt(x.shape[1])))
    cells = side // cell_px
    x = x.reshape(len(local), cells, cell_px, cells, cell_px)
    return x.mean(axis=(2, 4)).reshape(len(local), -1)


class _LocalPrior(nn.Module):
    """
    A fixed random function of the local image alone: the gated members' prior.

    Random filters, pooled, and a random projection to the logits: the gated members' own
    opinion where the view is new. Cheap beside a prior of the trained network's shape, whose
    global branch doubled the cost.
    """

    def __init__(self, local_px: int, channels: int = 16):
        super().__init__()
        self.conv = nn.Conv2d(1, channels, 5, stride=2)
        size = ((local_px - 5) // 2 + 1) ** 2 * channels
        self.out = nn.Linear(size, N_ACTIONS)

    def ones(self, n: int):
        return None

    def forward(self, obs, masks=None):
        x = nn.functional.leaky_relu(self.conv(_image(obs['local'])), 0.01)
        return self.out(x.flatten(1))


def _chunks(observations: Dict[str, np.ndarray], size: int):
    n = len(next(iter(observations.values())))
    for start in range(0, n, size):
        yield {key: v[start:start + size] for key, v in observations.items()}


class CnnEnsemblePolicy:
    """
    The visual grid world's CNNs as an ensemble with randomized prior functions.

    This is the project's method beside the paper's MC-dropout (:class:`McDropoutPolicy`), the
    one that made the Husky policy's uncertainty reliable.

    Member k outputs ``f_k(x) + beta * p_k(x)``: ``f_k`` trained by behaviour cloning on a
    bootstrap resample, ``p_k`` a fixed, randomly initialised network of the same shape that
    is never trained. On the demonstrations every ``f_k`` learns to cancel its own prior; on
    an image unlike any it was trained on (an obstacle in the local view) the priors differ
    and nothing cancels them, so the members disagree. MC-dropout masks of one network that
    ignores its image cannot disagree about it.

    :param branches: ``goal_conditioned`` or ``global`` (as :class:`GridCnn`).
    :param config: :class:`CnnEnsembleConfig`.
    :param goal_scale: divides the goal vector [cells].
    :param local_px: side of the local image [px].
    """

    def __init__(self, branches: str, config: Optional[CnnEnsembleConfig] = None,
                 goal_scale: float = 10.0, local_px: int = 35):
        self.config = config or CnnEnsembleConfig()
        cfg = self.config
        net_config = CnnConfig(width=cfg.width, hidden=cfg.hidden, dropout=0.0, seed=cfg.seed)
        self.trained, self.priors = [], []
        with torch.random.fork_rng():
            torch.manual_seed(cfg.seed)
            for _ in range(cfg.members):
                self.trained.append(GridCnn(branches, net_config, goal_scale, local_px))
                prior = _LocalPrior(local_px) if cfg.density_scale else \
                    GridCnn(branches, net_config, goal_scale, local_px)
                prior.requires_grad_(False)
                prior.eval()
                self.priors.append(prior)
        # Each prior's logits are standardised over the demonstrations (fit): a random
        # network's raw outputs are ~0.1, nothing next to trained logits.
        self._prior_stats = [(torch.zeros(N_ACTIONS), torch.ones(N_ACTIONS))] * cfg.members
        self._bounds = [None] * cfg.members
        self._views = None               # the demonstrations' view features, for the gate
        self.losses = []

    def novelty(self, batch) -> np.ndarray:
        """Return the gate in [0, 1]: 0 for a view like a demonstration's, 1 for one unlike all."""
        n = len(batch['local'])
        if not self.config.density_scale or self._views is None:
            return np.ones(n, dtype=np.float32)
        f = torch.as_tensor(view_features(batch['local']))
        distance = torch.cdist(f, self._views, compute_mode='donot_use_mm_for_euclid_dist').min(
            dim=1).values.numpy()
        return np.clip(distance / self.config.density_scale, 0.0, 1.0).astype(np.float32)

    def _prior(self, k: int, batch) -> torch.Tensor:
        prior = self.priors[k]
        with torch.no_grad():
            mean, std = self._prior_stats[k]
            return (prior(batch, prior.ones(len(batch['local']))) - mean) / std

    def _trained(self, k: int, batch) -> torch.Tensor:
        net = self.trained[k]
        features = net._branches(batch, net.ones(len(batch['local'])))
        if self._bounds[k] is not None:
            # As the Husky's members: the trained part sees its features clipped to the range
            # of the demonstrations, so beyond them it cannot extrapolate its way to agreeing.
            low, high = self._bounds[k]
            features = torch.maximum(torch.minimum(features, high), low)
        return net.fc2(torch.relu(net.fc1(features)))

    def _logits(self, k: int, batch, gate=None) -> torch.Tensor:
        trained = self._trained(k, batch)
        if gate is not None:
            gate = torch.as_tensor(gate[:len(trained)])
            if not bool(gate.any()):
                return trained               # nothing new in view: no prior to add
            return trained + self.config.prior_scale * self._prior(k, batch) * gate[:, None]
        return trained + self.config.prior_scale * self._prior(k, batch)

    def fit(self, observations: Dict[str, np.ndarray], actions: np.ndarray,
            progress=None) -> 'CnnEnsemblePolicy':
        """
        Behaviour cloning of each member on its own bootstrap resample (cross-entropy, Adam).

        :param progress: called with no argument after each member's epoch, or None.
        """
        n = len(next(iter(observations.values())))
        labels = torch.as_tensor(_check_labels(actions, n))
        cfg = self.config
        generator = torch.Generator().manual_seed(cfg.seed)
        loss_fn = nn.CrossEntropyLoss()
        probe = {key: v[:min(n, 4096)] for key, v in observations.items()}
        self._views = torch.as_tensor(np.unique(view_features(observations['local']), axis=0))
        for k, prior in enumerate(self.priors):
            with torch.no_grad():
                raw = prior(probe, prior.ones(len(probe['local'])))
            self._prior_stats[k] = (raw.mean(0), raw.std(0).clamp_min(1e-6))
        for k, net in enumerate(self.trained):
            no_prior = np.zeros(min(n, cfg.batch_size), np.float32) if cfg.density_scale \
                else None
            resample = torch.randint(n, (n,), generator=generator).numpy()
            optimiser = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate)
            net.train()
            losses = []
            for _ in range(cfg.epochs):
                order = resample[torch.randperm(n, generator=generator).numpy()]
                total = 0.0
                for start in range(0, n, cfg.batch_size):
                    index = order[start:start + cfg.batch_size]
                    batch = {key: v[index] for key, v in observations.items()}
                    # With the gate, the demonstrations' views are all familiar (gate 0): the
                    # members learn without their priors, which act only on what is new.
                    loss = loss_fn(self._logits(k, batch, no_prior), labels[index])
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()
                    total += float(loss.detach()) * len(index)
                losses.append(total / n)
                if progress is not None:
                    progress()
            net.eval()
            self.losses.append(losses)
            with torch.no_grad():
                features = torch.cat([net._branches(b, net.ones(len(b['local'])))
                                      for b in _chunks(observations, 1024)])
            self._bounds[k] = (features.min(0).values, features.max(0).values)
        return self

    def member_probs(self, observations: Dict[str, np.ndarray], chunk: int = 256) -> np.ndarray:
        """Each member's action distribution: ``(N, K, A)`` float64."""
        n = len(next(iter(observations.values())))
        out = np.empty((n, self.config.members, N_ACTIONS))
        with torch.inference_mode():
            for start in range(0, n, chunk):
                batch = {key: v[start:start + chunk] for key, v in observations.items()}
                gate = self.novelty(batch) if self.config.density_scale else None
                for k in range(self.config.members):
                    logits = self._logits(k, batch, gate).double()
                    out[start:start + len(batch['local']), k] = torch.softmax(logits,
                                                                              dim=1).numpy()
        return out

    def act(self, observations: Dict[str, np.ndarray]) -> Decision:
        return decide(self.member_probs(observations))
