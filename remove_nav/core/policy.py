"""
The RE-MOVE policy: an ensemble of small MLP classifiers over a discrete action set.

Each of the ``K`` members maps the goal-conditioned observation ``[pc_1 .. pc_k, d_goal]``
(PAPER.md section 2, built by :class:`~remove_nav.core.features.PCAFeaturizer`) to a softmax
over the actions. Members are trained by behaviour cloning (cross entropy, i.e. maximum
likelihood) each on its own bootstrap resample of the demonstrations and from its own random
initialisation (seed + member index), so they agree where there was data and disagree where
there was none; that disagreement is the epistemic uncertainty that tells the robot when to ask
(:mod:`remove_nav.core.uncertainty`). The chosen action is the argmax of the mean distribution.

The members' weights are stacked, ``(K, in, out)`` per layer, so all of them run in one batched
matrix product, in training (torch) and when acting (numpy copies of the same weights: for one
observation numpy's per-call overhead is about half of torch's, and the whole step, features to
uncertainty, stays well under 0.1 ms; ``remove-nav bench policy`` measures it).

One policy file (``torch.save`` of plain values and tensors only, so it loads with
``weights_only=True``) holds everything needed to act: see :data:`REQUIRED_KEYS`.
"""

import dataclasses
import math
import os
import pathlib
import pickle
import re
import warnings
from typing import Callable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import torch
from torch import nn
from torch.nn import functional

import remove_nav
from remove_nav.core.actions import ActionSet
from remove_nav.core.features import PCAFeaturizer
from remove_nav.core.settings import ConfigError, Settings, setting
from remove_nav.core.uncertainty import auroc, decompose

FORMAT = 'remove_nav/policy'
FORMAT_VERSION = 1
REQUIRED_KEYS = ('format', 'format_version', 'config', 'architecture', 'state_dict',
                 'featurizer', 'action_set', 'manifest')
"""Top-level keys of a policy file: a format marker and version, the :class:`PolicyConfig`
mapping, the network shape (members, input_dim, hidden, output_dim), the stacked weights and
input normalisation (a state dict), the PCA featurizer state, the action set mapping, and the
manifest (dataset, seeds, training metrics, package version)."""

MANIFEST_KEYS = ('package_version', 'torch_version', 'seeds', 'training')
"""Manifest entries :meth:`EnsemblePolicy.train` fills in; the caller adds the rest (dataset,
creation time, command line)."""

DEFAULT_MODEL = pathlib.Path(__file__).resolve().parents[1] / 'models' / 'husky_policy.pt'
_TRANSFORM_CHUNK = 4096
_MIN_INPUT_STD = 1e-6


class PolicyFileError(ValueError):
    """A file that is not a usable remove_nav policy, with the path and the reason."""


@dataclasses.dataclass(frozen=True)
class PolicyConfig(Settings):
    """Shape of the ensemble and how it is trained."""

    members: int = setting(
        5, 'Number K of ensemble members [1].', low=1, high=64)
    components: int = setting(
        16, 'Number k of PCA components of the cost map in the observation [1].',
        low=1, high=512)
    hidden_width: int = setting(
        64, 'Units in each hidden layer of a member [1].', low=2, high=1024)
    hidden_layers: int = setting(
        2, 'Hidden layers of a member (ReLU) [1].', low=1, high=8)
    epochs: int = setting(
        30, 'Passes over each member\'s bootstrap sample [1].', low=1, high=100000)
    batch_size: int = setting(
        256, 'Demonstration pairs per gradient step and member [1].', low=1, high=1 << 20)
    learning_rate: float = setting(
        1e-3, 'AdamW learning rate [1].', low=1e-7, high=1.0)
    weight_decay: float = setting(
        1e-4, 'AdamW decoupled weight decay [1].', low=0.0, high=1.0)
    seed: int = setting(
        0, 'Seed of the episode split; member m uses seed + m for its initial weights and '
           'bootstrap sample [1].', low=0, high=2 ** 31 - 1 - 64)
    val_fraction: float = setting(
        0.2, 'Fraction of episodes held out for validation [1]; 0 trains on everything.',
        low=0.0, high=0.9)
    bootstrap: bool = setting(
        True, 'Train each member on a bootstrap resample (with replacement) of the training '
              'set; False: every member sees all of it, only initialisation differs.')
    prior_scale: float = setting(
        3.0, 'Scale beta of each member\'s fixed random prior network, added to its logits '
             '(randomized prior functions, Osband et al. 2018); 0 disables it [1].',
        low=0.0, high=100.0)

    @property
    def hidden(self) -> Tuple[int, ...]:
        return (self.hidden_width,) * self.hidden_layers


class EnsembleMLP(nn.Module):
    """
    K MLPs with stacked weights, evaluated together with batched matrix products.

    Parameters ``weights.i`` are ``(K, in, out)``, ``biases.i`` ``(K, 1, out)``; buffers
    ``input_mean`` and ``input_std`` ``(D,)`` standardise the observation first.

    :param members: K.
    :param input_dim: D, the observation length.
    :param hidden: widths of the hidden layers.
    :param output_dim: A, the number of actions.
    """

    def __init__(self, members: int, input_dim: int, hidden: Sequence[int], output_dim: int,
                 prior_scale: float = 0.0):
        super().__init__()
        dims = [int(input_dim)] + [int(h) for h in hidden] + [int(output_dim)]
        self.members = int(members)
        self.dims = tuple(dims)
        self.prior_scale = float(prior_scale)
        self.weights = nn.ParameterList(
            [nn.Parameter(torch.zeros(members, a, b)) for a, b in zip(dims[:-1], dims[1:])])
        self.biases = nn.ParameterList(
            [nn.Parameter(torch.zeros(members, 1, b)) for b in dims[1:]])
        self.register_buffer('input_mean', torch.zeros(dims[0]))
        self.register_buffer('input_std', torch.ones(dims[0]))
        # The range of the standardised training inputs. The trained part sees inputs clipped
        # to it, the prior sees them as they are: beyond the data only the priors, which
        # differ from member to member, keep growing.
        self.register_buffer('input_low', torch.full((dims[0],), -math.inf))
        self.register_buffer('input_high', torch.full((dims[0],), math.inf))
        # Randomized prior functions: a fixed random network per member, never trained. Where
        # the data constrain the members, the trained part learns to cancel its prior; where
        # they do not (a cost map unlike any demonstration), the priors differ and so do the
        # members. Without them, ReLU members extrapolate far-away inputs along directions
        # that often coincide, and agree confidently on what none of them has seen.
        self.prior_layers = len(dims) - 1 if self.prior_scale > 0 else 0
        for i in range(self.prior_layers):
            self.register_buffer(f'prior_weight_{i}', torch.zeros(members, dims[i], dims[i + 1]))
            self.register_buffer(f'prior_bias_{i}', torch.zeros(members, 1, dims[i + 1]))

    def prior_parameters(self):
        return [(getattr(self, f'prior_weight_{i}'), getattr(self, f'prior_bias_{i}'))
                for i in range(self.prior_layers)]

    def reset_parameters(self, seeds: Sequence[int]):
        """Initialise member m like ``nn.Linear`` does, from its own ``seeds[m]``."""
        if len(seeds) != self.members:
            raise ValueError(f'need one seed per member ({self.members}), got {len(seeds)}')
        with torch.no_grad():
            for m, seed in enumerate(seeds):
                generator = torch.Generator().manual_seed(int(seed))
                for w, b in zip(self.weights, self.biases):
                    bound = 1.0 / math.sqrt(w.shape[1])
                    w[m].uniform_(-bound, bound, generator=generator)
                    b[m].uniform_(-bound, bound, generator=generator)
                # The prior is drawn after, from the same stream: member m's weights do not
                # depend on whether it has a prior.
                for w, b in self.prior_parameters():
                    bound = 1.0 / math.sqrt(w.shape[1])
                    w[m].uniform_(-bound, bound, generator=generator)
                    b[m].uniform_(-bound, bound, generator=generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """
        Logits of every member.

        :param x: ``(B, D)`` observations shared by all members, or ``(K, B, D)``, one batch
            per member.
        :return: ``(K, B, A)`` logits.
        """
        x = (x - self.input_mean) / self.input_std
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(self.members, -1, -1)
        clipped = torch.maximum(torch.minimum(x, self.input_high), self.input_low)
        logits = self._mlp(clipped, list(zip(self.weights, self.biases)))
        if self.prior_layers:
            with torch.no_grad():
                prior = self._mlp(x, self.prior_parameters())
            logits = logits + self.prior_scale * prior
        return logits

    @staticmethod
    def _mlp(x, layers):
        last = len(layers) - 1
        for i, (w, b) in enumerate(layers):
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = torch.relu(x)
        return x


@dataclasses.dataclass(frozen=True)
class ActOutput:
    """
    The policy's decision for one observation.

    :param action: name of the chosen action (argmax of the mean distribution).
    :param index: its index in the action set.
    :param probs: ``(K, A)`` float64 member probabilities, rows summing to 1.
    :param mean_probs: ``(A,)`` float64 ensemble mean distribution.
    :param epistemic: mutual information [nats].
    :param aleatoric: mean member entropy [nats].
    :param total: entropy of the mean [nats].
    """

    action: str
    index: int
    probs: np.ndarray
    mean_probs: np.ndarray
    epistemic: float
    aleatoric: float
    total: float


@dataclasses.dataclass(frozen=True)
class BatchPrediction:
    """
    The policy's decisions for N observations.

    :param indices: ``(N,)`` int64 chosen action indices.
    :param probs: ``(N, K, A)`` float64 member probabilities.
    :param epistemic: ``(N,)`` float64 [nats]. :param aleatoric: likewise. :param total: likewise.
    """

    indices: np.ndarray
    probs: np.ndarray
    epistemic: np.ndarray
    aleatoric: np.ndarray
    total: np.ndarray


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


def _to_file_value(value, where):
    """numpy arrays -> tensors, numpy scalars -> python, recursively; else TypeError."""
    if isinstance(value, np.ndarray):
        if value.dtype == object or value.dtype.kind in 'USV':
            raise TypeError(f'{where}: arrays of dtype {value.dtype} cannot be stored')
        return torch.from_numpy(np.ascontiguousarray(value).copy())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().clone()
    if isinstance(value, Mapping):
        return {k: _to_file_value(v, f'{where}.{k}') for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_to_file_value(v, f'{where}[{i}]') for i, v in enumerate(value))
    # Subclasses (torch.__version__ is a str subclass) would be pickled by class and refused
    # by weights_only loading, so store the plain type.
    for plain in (bool, int, float, str):
        if isinstance(value, plain):
            return plain(value)
    if value is None:
        return None
    raise TypeError(f'{where}: {type(value).__name__} cannot be stored in a policy file; use '
                    f'plain python values and numpy arrays')


def _from_file_value(value):
    """The inverse of :func:`_to_file_value` for the featurizer state: tensors -> numpy."""
    if isinstance(value, torch.Tensor):
        return value.numpy()
    if isinstance(value, Mapping):
        return {k: _from_file_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_from_file_value(v) for v in value)
    return value


def _check_state_dict(state: Mapping, expected: Mapping):
    """Raise ValueError naming missing, unexpected and wrongly shaped tensors."""
    problems = []
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing:
        problems.append(f'missing {missing}')
    if unexpected:
        problems.append(f'unexpected {unexpected}')
    for key in sorted(set(state) & set(expected)):
        value = state[key]
        if not isinstance(value, torch.Tensor):
            problems.append(f'{key} is a {type(value).__name__}, not a tensor')
        elif tuple(value.shape) != tuple(expected[key].shape):
            problems.append(f'{key} has shape {tuple(value.shape)}, the architecture needs '
                            f'{tuple(expected[key].shape)}')
    if problems:
        raise ValueError('; '.join(problems))


def _load_failure(path: pathlib.Path, exc: BaseException) -> str:
    """Why ``torch.load`` could not read ``path``, in a few words."""
    try:
        with open(path, 'rb') as f:
            head = f.read(4)
    except OSError as err:
        return f'cannot read it: {err.strerror}'
    if not head:
        return 'the file is empty'
    if isinstance(exc, pickle.UnpicklingError):
        text = str(exc)
        found = re.search(r'Unsupported global: GLOBAL (\S+)', text)
        if found:
            return (f'it needs {found.group(1)} to load, which weights_only loading refuses: '
                    f'only tensors and plain values are allowed')
        found = re.search(r'WeightsUnpickler error:\s*(.+?)(?:\n\n|$)', text, re.S)
        detail = found.group(1).strip() if found else _short(exc)
        return f'not a torch file of tensors and plain values: {detail}'
    if head.startswith(b'PK'):
        return f'corrupt or truncated torch file: {_short(exc).split(". ")[0]}'
    return 'not a torch file: it is neither a torch zip archive nor a pickle'


def _short(exc: BaseException) -> str:
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + '...'


def _softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=-1, keepdims=True)
    np.exp(z, out=z)
    z /= z.sum(axis=-1, keepdims=True)
    return z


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


class EnsemblePolicy:
    """
    A trained (or freshly initialised) ensemble policy with its featurizer and action set.

    :param featurizer: a fitted :class:`PCAFeaturizer`; its ``k`` must equal
        ``config.components``.
    :param action_set: the actions the members classify over, in output order.
    :param config: the ensemble's shape and training settings; defaults when None.
    :param network: trained weights; None initialises members from ``config.seed + m``.
    :param manifest: plain-value description of how the policy was made.
    """

    def __init__(self, featurizer: PCAFeaturizer, action_set: ActionSet,
                 config: Optional[PolicyConfig] = None, network: Optional[EnsembleMLP] = None,
                 manifest: Optional[Mapping] = None):
        self.config = config or PolicyConfig()
        if featurizer.k != self.config.components:
            raise ValueError(f'featurizer has k = {featurizer.k} components but '
                             f'PolicyConfig.components = {self.config.components}')
        self.featurizer = featurizer
        self.action_set = action_set
        if network is None:
            network = EnsembleMLP(self.config.members, featurizer.dim, self.config.hidden,
                                  len(action_set), self.config.prior_scale)
            network.reset_parameters([self.config.seed + m for m in range(self.config.members)])
        expected = (self.config.members, featurizer.dim, self.config.hidden, len(action_set))
        got = (network.members, network.dims[0], network.dims[1:-1], network.dims[-1])
        if got != expected:
            raise ValueError(f'network (members, input, hidden, actions) = {got} does not match '
                             f'the config, featurizer and action set: {expected}')
        self.network = network
        self.manifest = dict(manifest or {})
        self.refresh()

    @property
    def manifest(self) -> dict:
        """Plain-value description of how the policy was made (data, training, metrics)."""
        return self._manifest

    @manifest.setter
    def manifest(self, value: Mapping):
        self._manifest = dict(value)
        self._choosable = self.choosable

    @property
    def choosable(self) -> np.ndarray:
        """
        ``(A,)`` bool: the actions the policy may choose, those its demonstrations contain.

        An imitation policy has no business choosing what it was never shown: out of
        distribution the prior-dominated members can make an undemonstrated action (reversing,
        standing still) the most probable one. Uncertainty is still measured over all actions.
        All actions when the manifest records no training counts.
        """
        counts = (self._manifest.get('training') or {}).get('action_counts') or {}
        mask = np.array([counts.get(name, 1) > 0 for name in self.action_set.names])
        return mask if mask.any() else np.ones(len(mask), dtype=bool)

    @property
    def members(self) -> int:
        return self.network.members

    @property
    def action_names(self) -> Tuple[str, ...]:
        return self.action_set.names

    @property
    def observation_dim(self) -> int:
        return self.featurizer.dim

    def eval(self) -> 'EnsemblePolicy':
        """Evaluation mode, as for an ``nn.Module``; the policy is in it outside training."""
        self.network.eval()
        return self

    def refresh(self):
        """
        Put the network in eval mode and take the numpy copies :meth:`act` uses.

        The input standardisation is folded into the first layer, and the first layer of all
        members into one ``(D, K * H)`` matrix, as every member sees the same observation.
        Call after changing :attr:`network`'s weights in place.
        """
        self.network.eval()
        net = self.network
        with torch.no_grad():
            self._mean = net.input_mean.numpy().astype(np.float32)
            self._inv_std = (1.0 / net.input_std.double().numpy()).astype(np.float32)
            self._low = net.input_low.numpy().astype(np.float32)
            self._high = net.input_high.numpy().astype(np.float32)
            stacks = [(1.0, True, list(zip(net.weights, net.biases)))]
            if net.prior_layers:
                stacks.append((net.prior_scale, False, net.prior_parameters()))
            self._stacks = [(scale, clip, self._numpy_stack(layers))
                            for scale, clip, layers in stacks]
        self._input_shape = (net.dims[0],)

    @staticmethod
    def _numpy_stack(layers):
        """Numpy float32 copies; the first layer of all members as one ``(D, K * H)`` matrix."""
        layers = [(w.detach().double().numpy(), b.detach().double().numpy()) for w, b in layers]
        w0, b0 = layers[0]
        k, d, h = w0.shape
        first = (np.ascontiguousarray(w0.transpose(1, 0, 2).reshape(d, k * h),
                                      dtype=np.float32),
                 b0[:, 0, :].reshape(k * h).astype(np.float32), (k, 1, h))
        return first, [(w.astype(np.float32), b.astype(np.float32)) for w, b in layers[1:]]

    # -- acting ------------------------------------------------------------------------------

    def featurize(self, grid: np.ndarray, goal_distance: float) -> np.ndarray:
        """
        The observation for one cost map.

        :param grid: ``(L, L)`` float32 cost map from ``CostmapBuilder.update``.
        :param goal_distance: distance from the robot to the goal [m].
        :return: ``(k + 1,)`` float32 observation.
        """
        return self.featurizer.transform_one(grid, goal_distance)

    def featurize_batch(self, maps: np.ndarray, goal_distances: np.ndarray) -> np.ndarray:
        """
        Observations for many cost maps, in chunks to bound memory.

        :param maps: ``(N, L, L)`` float32 cost maps. :param goal_distances: ``(N,)`` [m].
        :return: ``(N, k + 1)`` float32.
        """
        maps = np.asarray(maps)
        goal_distances = np.asarray(goal_distances)
        if len(maps) == 0:
            return np.zeros((0, self.featurizer.dim), dtype=np.float32)
        return np.concatenate([
            self.featurizer.transform(maps[i:i + _TRANSFORM_CHUNK],
                                      goal_distances[i:i + _TRANSFORM_CHUNK])
            for i in range(0, len(maps), _TRANSFORM_CHUNK)]).astype(np.float32, copy=False)

    def act(self, obs: np.ndarray) -> ActOutput:
        """
        Choose an action for one observation and say how uncertain the ensemble is.

        One batched pass over all members on numpy copies of the weights (see :meth:`refresh`).

        :param obs: ``(k + 1,)`` observation from :meth:`featurize`.
        :return: the action, member probabilities and the uncertainty decomposition.
        :raises ValueError: on a wrong shape or a non-finite value, rather than driving on it.
        """
        x = np.asarray(obs, dtype=np.float32)
        if x.shape != self._input_shape:
            raise ValueError(f'observation must have shape {self._input_shape}, got {x.shape}')
        if not np.isfinite(x).all():
            raise ValueError('observation has non-finite values; not acting on it')
        standard = (x - self._mean) * self._inv_std
        clipped = np.minimum(np.maximum(standard, self._low), self._high)
        logits = None
        for scale, clip, (first, rest) in self._stacks:
            first_w, first_b, shape = first
            h = (clipped if clip else standard) @ first_w
            h += first_b
            np.maximum(h, 0.0, out=h)
            h = h.reshape(shape)
            last = len(rest) - 1
            for i, (w, b) in enumerate(rest):
                h = h @ w
                h += b
                if i < last:
                    np.maximum(h, 0.0, out=h)
            out = h[:, 0, :].astype(np.float64)
            logits = out if logits is None else logits + scale * out
        if not np.isfinite(logits).all():
            raise ValueError('policy network produced non-finite logits; the weights are broken')
        probs = _softmax(logits)
        epistemic, aleatoric, total = decompose(probs, check=False)
        mean = probs.sum(axis=0) * (1.0 / len(probs))
        index = int(np.where(self._choosable, mean, -1.0).argmax())
        return ActOutput(self.action_set.actions[index].name, index, probs, mean,
                         epistemic, aleatoric, total)

    def member_probabilities(self, observations: np.ndarray) -> np.ndarray:
        """
        Member probabilities for many observations (torch, batched).

        :param observations: ``(N, k + 1)``.
        :return: ``(N, K, A)`` float64.
        """
        obs = np.asarray(observations, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.observation_dim:
            raise ValueError(f'observations must have shape (N, {self.observation_dim}), got '
                             f'{obs.shape}')
        self.network.eval()
        out = []
        with torch.inference_mode():
            for i in range(0, len(obs), _TRANSFORM_CHUNK):
                logits = self.network(torch.from_numpy(obs[i:i + _TRANSFORM_CHUNK]))
                out.append(torch.softmax(logits.double(), dim=-1).permute(1, 0, 2).numpy())
        if not out:
            return np.zeros((0, self.members, len(self.action_set)))
        return np.concatenate(out)

    def predict(self, observations: np.ndarray) -> BatchPrediction:
        """
        :meth:`act` for ``(N, k + 1)`` observations at once.

        :return: indices, ``(N, K, A)`` probabilities and ``(N,)`` uncertainties [nats].
        """
        probs = self.member_probabilities(observations)
        epistemic, aleatoric, total = decompose(probs, check=False)
        mean = np.where(self._choosable, probs.mean(axis=1), -1.0)
        return BatchPrediction(mean.argmax(axis=-1), probs, epistemic, aleatoric, total)

    # -- training ----------------------------------------------------------------------------

    @classmethod
    def train(cls, maps: np.ndarray, goal_distances: np.ndarray, actions: np.ndarray,
              action_set: ActionSet, config: Optional[PolicyConfig] = None,
              episode_ids: Optional[np.ndarray] = None,
              progress: Union[bool, Callable[[int, int, dict], None]] = False,
              manifest: Optional[Mapping] = None) -> Tuple['EnsemblePolicy', TrainingReport]:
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
            time, command line); keys must not clash with those training fills in.
        :return: the trained policy and a :class:`TrainingReport`.
        :raises ValueError: on inconsistent lengths, unknown actions or too few episodes.
        """
        config = config or PolicyConfig()
        maps = np.asarray(maps, dtype=np.float32)
        goal_distances = np.asarray(goal_distances, dtype=np.float32)
        labels = cls._labels(actions, action_set)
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
        val, split, n_train_ep, n_val_ep = _split_by_episode(n, episode_ids,
                                                             config.val_fraction, config.seed)
        train = ~val
        if train.sum() <= config.components:
            raise ValueError(f'{int(train.sum())} training samples cannot fit '
                             f'{config.components} PCA components; record more demonstrations')

        featurizer = PCAFeaturizer(k=config.components).fit(maps[train], goal_distances[train])
        policy = cls(featurizer, action_set, config)
        obs_train = policy.featurize_batch(maps[train], goal_distances[train])
        obs_val = policy.featurize_batch(maps[val], goal_distances[val])
        y_train, y_val = labels[train], labels[val]

        net = policy.network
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
        losses = _fit(net, obs_train, y_train, config, progress)
        policy.refresh()

        def accuracies(obs, y):
            if len(obs) == 0:
                return None, None, None
            pred = policy.predict(obs)
            members = tuple(float(a) for a in (pred.probs.argmax(axis=-1) == y[:, None])
                            .mean(axis=0))
            return members, float((pred.indices == y).mean()), float(np.median(pred.epistemic))

        member_train, ensemble_train, _ = accuracies(obs_train, y_train)
        member_val, ensemble_val, val_epistemic = accuracies(obs_val, y_val)
        counts = np.bincount(y_train, minlength=len(action_set))
        report = TrainingReport(
            split=split, n_train=int(train.sum()), n_val=int(val.sum()),
            train_episodes=n_train_ep, val_episodes=n_val_ep,
            action_counts={name: int(c) for name, c in zip(action_set.names, counts)},
            member_train_accuracy=member_train, ensemble_train_accuracy=ensemble_train,
            member_val_accuracy=member_val, ensemble_val_accuracy=ensemble_val,
            val_epistemic_median=val_epistemic, loss_history=tuple(losses))
        computed = {
            'package_version': remove_nav.__version__,
            'torch_version': str(torch.__version__),
            'seeds': {'split': config.seed,
                      'members': [config.seed + m for m in range(config.members)]},
            'training': report.to_mapping(),
        }
        policy.manifest = {**dict(manifest or {}), **computed}
        return policy, report

    @staticmethod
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

    # -- files -------------------------------------------------------------------------------

    def to_checkpoint(self) -> dict:
        """The policy file's content: plain python values and tensors (:data:`REQUIRED_KEYS`)."""
        return {
            'format': FORMAT,
            'format_version': FORMAT_VERSION,
            'config': _to_file_value(self.config.to_mapping(), 'config'),
            'architecture': {'members': self.members, 'input_dim': self.network.dims[0],
                             'hidden': list(self.network.dims[1:-1]),
                             'output_dim': self.network.dims[-1],
                             'prior_scale': self.network.prior_scale},
            'state_dict': {k: v.detach().cpu().clone()
                           for k, v in self.network.state_dict().items()},
            'featurizer': _to_file_value(self.featurizer.to_state(), 'featurizer'),
            'action_set': _to_file_value(self.action_set.to_mapping(), 'action_set'),
            'manifest': _to_file_value(self.manifest, 'manifest'),
        }

    def save(self, path: Union[str, os.PathLike], manifest: Optional[Mapping] = None
             ) -> pathlib.Path:
        """
        Write the policy to one file (via a temporary file, so a crash never leaves half of one).

        :param path: where to write, conventionally ``*.pt``.
        :param manifest: extra plain values merged into :attr:`manifest` first (e.g. a
            creation timestamp string from the caller).
        :return: the path written.
        """
        if manifest:
            self.manifest = {**self.manifest, **manifest}
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + '.tmp')
        torch.save(self.to_checkpoint(), tmp)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> 'EnsemblePolicy':
        """
        Read a policy file written by :meth:`save` (``weights_only=True``, onto the CPU).

        :raises FileNotFoundError: when there is no file at ``path``.
        :raises PolicyFileError: when the file is not a remove_nav policy, is corrupt, or is
            missing keys (named in the message).
        """
        path = pathlib.Path(path)
        if not path.is_file():
            raise FileNotFoundError(f'no policy file at {path}')
        try:
            with warnings.catch_warnings():
                # A plain pickle (not a torch file) draws a protocol warning before the error
                # this raises anyway.
                warnings.filterwarnings('ignore', message='Detected pickle protocol')
                data = torch.load(path, map_location='cpu', weights_only=True)
        except Exception as exc:  # torch raises many types for files it cannot read
            raise PolicyFileError(f'not a remove_nav policy file: {path} '
                                  f'({_load_failure(path, exc)})') from None
        return cls.from_checkpoint(data, str(path))

    @classmethod
    def load_default(cls) -> 'EnsemblePolicy':
        """
        The shipped Husky policy, ``remove_nav/models/husky_policy.pt``.

        :raises FileNotFoundError: when it has not been produced yet, naming the commands.
        """
        if not DEFAULT_MODEL.is_file():
            raise FileNotFoundError(
                f'no default policy at {DEFAULT_MODEL}: record demonstrations with '
                f'`remove-nav collect` and train with `remove-nav train` (the README lists the '
                f'exact commands that reproduce the shipped model), or pass a policy file path')
        return cls.load(DEFAULT_MODEL)

    @classmethod
    def from_checkpoint(cls, data, source: str = '<checkpoint>') -> 'EnsemblePolicy':
        """
        Rebuild a policy from :meth:`to_checkpoint`'s dict, checking every part.

        :param source: the file it came from, for error messages.
        :raises PolicyFileError: naming the source and what is wrong.
        """
        if not isinstance(data, Mapping):
            raise PolicyFileError(f'not a remove_nav policy file: {source} (it holds a '
                                  f'{type(data).__name__}, not a policy dict)')
        if data.get('format') != FORMAT:
            keys = sorted(map(str, data))[:10]
            raise PolicyFileError(f'not a remove_nav policy file: {source} (no '
                                  f'"format": "{FORMAT}" marker; top-level keys {keys})')
        version = data.get('format_version')
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise PolicyFileError(f'not a remove_nav policy file: {source} (bad format_version '
                                  f'{version!r})')
        if version > FORMAT_VERSION:
            raise PolicyFileError(f'{source}: policy file format version {version} is newer '
                                  f'than this remove_nav {remove_nav.__version__} reads '
                                  f'({FORMAT_VERSION}); upgrade remove_nav')
        missing = [k for k in REQUIRED_KEYS if k not in data]
        if missing:
            raise PolicyFileError(f'incomplete remove_nav policy file: {source} (missing '
                                  f'key(s) {missing})')

        def bad(part, exc):
            return PolicyFileError(f'unusable remove_nav policy file: {source} ({part}: '
                                   f'{_short(exc)})')

        try:
            config = PolicyConfig.from_mapping(data['config'], 'config')
        except ConfigError as exc:
            raise bad('config', exc) from None
        try:
            action_set = ActionSet.from_mapping(data['action_set'], 'action_set')
        except ConfigError as exc:
            raise bad('action_set', exc) from None
        try:
            featurizer = PCAFeaturizer.from_state(_from_file_value(data['featurizer']))
        except Exception as exc:  # the featurizer's own validation may raise anything
            raise bad('featurizer', exc) from None
        arch = data['architecture']
        try:
            network = EnsembleMLP(int(arch['members']), int(arch['input_dim']),
                                  [int(h) for h in arch['hidden']], int(arch['output_dim']),
                                  float(arch.get('prior_scale', 0.0)))
            state = data['state_dict']
            if not isinstance(state, Mapping):
                raise TypeError(f'state_dict is a {type(state).__name__}, not a mapping')
            _check_state_dict(state, network.state_dict())
            network.load_state_dict(dict(state), strict=True)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise bad('architecture/state_dict', exc) from None
        if not all(torch.isfinite(t).all() for t in network.state_dict().values()):
            raise bad('state_dict', ValueError('weights contain NaN or inf'))
        manifest = data['manifest']
        if not isinstance(manifest, Mapping):
            raise bad('manifest', TypeError(f'a {type(manifest).__name__}, not a mapping'))
        try:
            return cls(featurizer, action_set, config, network, _from_file_value(manifest))
        except ValueError as exc:
            raise bad('consistency', exc) from None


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


__all__ = ['ActOutput', 'BatchPrediction', 'DEFAULT_MODEL', 'EnsembleMLP', 'EnsemblePolicy',
           'PolicyConfig', 'PolicyFileError', 'TrainingReport', 'calibration_summary']
