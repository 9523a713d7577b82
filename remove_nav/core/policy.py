"""
The RE-MOVE policy: an ensemble of small MLP classifiers over a discrete action set.

Each of the ``K`` members maps the goal-conditioned observation ``[pc_1 .. pc_k, d_goal]``
(PAPER.md section 2, built by :class:`~remove_nav.core.features.PCAFeaturizer`) to a softmax
over the actions. Members are trained by behaviour cloning (cross entropy, i.e. maximum
likelihood) each on its own bootstrap resample of the demonstrations and from its own random
initialisation (seed + member index), so they agree where there was data and disagree where
there was none (:func:`remove_nav.core.training.train_policy`); that disagreement is the
epistemic uncertainty that tells the robot when to ask (:mod:`remove_nav.core.uncertainty`).
The chosen action is the argmax of the mean distribution.

The members' weights are stacked, ``(K, in, out)`` per layer, so all of them run in one batched
matrix product, in training (torch) and when acting (numpy copies of the same weights: for one
observation numpy's per-call overhead is about half of torch's, and the whole step, features to
uncertainty, stays well under 0.1 ms; ``remove-nav bench policy`` measures it).

One policy file holds everything needed to act; :mod:`remove_nav.core.checkpoint` defines it.
"""

import dataclasses
import math
import os
import pathlib
from typing import Mapping, Optional, Sequence, Tuple, Union

import numpy as np
from remove_nav.core import checkpoint
from remove_nav.core.actions import ActionSet
from remove_nav.core.features import PCAFeaturizer
from remove_nav.core.settings import ConfigError, setting, Settings
from remove_nav.core.uncertainty import decompose
import torch
from torch import nn

DEFAULT_MODEL = pathlib.Path(__file__).resolve().parents[1] / 'models' / 'husky_policy.pt'
_TRANSFORM_CHUNK = 4096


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
        30, "Passes over each member's bootstrap sample [1].", low=1, high=100000)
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
        3.0, "Scale beta of each member's fixed random prior network, added to its logits "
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


def _softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=-1, keepdims=True)
    np.exp(z, out=z)
    z /= z.sum(axis=-1, keepdims=True)
    return z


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
        Return the ``(A,)`` bool mask of the actions the policy may choose: the demonstrated ones.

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

    def eval(self) -> 'EnsemblePolicy':  # noqa: A003 - mirrors nn.Module.eval
        """Set evaluation mode, as for an ``nn.Module``; the policy is in it outside training."""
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
        Return the observation for one cost map.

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

    # -- files -------------------------------------------------------------------------------

    def to_checkpoint(self) -> dict:
        """
        Pack the policy into a policy file's content.

        Plain python values and tensors (:data:`~remove_nav.core.checkpoint.REQUIRED_KEYS`).
        """
        return checkpoint.pack(
            config=self.config.to_mapping(),
            architecture={'members': self.members, 'input_dim': self.network.dims[0],
                          'hidden': list(self.network.dims[1:-1]),
                          'output_dim': self.network.dims[-1],
                          'prior_scale': self.network.prior_scale},
            state_dict=self.network.state_dict(),
            featurizer=self.featurizer.to_state(),
            action_set=self.action_set.to_mapping(),
            manifest=self.manifest)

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
        return checkpoint.write(self.to_checkpoint(), path)

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> 'EnsemblePolicy':
        """
        Read a policy file written by :meth:`save` (``weights_only=True``, onto the CPU).

        :raises FileNotFoundError: when there is no file at ``path``.
        :raises PolicyFileError: when the file is not a remove_nav policy, is corrupt, or is
            missing keys (named in the message).
        """
        path = pathlib.Path(path)
        try:
            data = checkpoint.read(path)
        except checkpoint.CheckpointError as exc:
            raise PolicyFileError(str(exc)) from None
        return cls.from_checkpoint(data, str(path))

    @classmethod
    def load_default(cls) -> 'EnsemblePolicy':
        """
        Load the shipped Husky policy, ``remove_nav/models/husky_policy.pt``.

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
        try:
            checkpoint.check_format(data, source)
        except checkpoint.CheckpointError as exc:
            raise PolicyFileError(str(exc)) from None

        def bad(part, exc):
            return PolicyFileError(f'unusable remove_nav policy file: {source} ({part}: '
                                   f'{checkpoint.one_line(exc)})')

        try:
            config = PolicyConfig.from_mapping(data['config'], 'config')
        except ConfigError as exc:
            raise bad('config', exc) from None
        try:
            action_set = ActionSet.from_mapping(data['action_set'], 'action_set')
        except ConfigError as exc:
            raise bad('action_set', exc) from None
        try:
            featurizer = PCAFeaturizer.from_state(checkpoint.from_file_value(data['featurizer']))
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
            checkpoint.check_state_dict(state, network.state_dict())
            network.load_state_dict(dict(state), strict=True)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise bad('architecture/state_dict', exc) from None
        if not all(torch.isfinite(t).all() for t in network.state_dict().values()):
            raise bad('state_dict', ValueError('weights contain NaN or inf'))
        manifest = data['manifest']
        if not isinstance(manifest, Mapping):
            raise bad('manifest', TypeError(f'a {type(manifest).__name__}, not a mapping'))
        try:
            return cls(featurizer, action_set, config, network,
                       checkpoint.from_file_value(manifest))
        except ValueError as exc:
            raise bad('consistency', exc) from None


__all__ = ['ActOutput', 'BatchPrediction', 'DEFAULT_MODEL', 'EnsembleMLP', 'EnsemblePolicy',
           'PolicyConfig', 'PolicyFileError']
