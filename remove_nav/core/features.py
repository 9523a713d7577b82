"""
The policy's observation: PCA of the local cost map plus the distance to the goal (PAPER.md 2).

``O = [pc_1 .. pc_k, d_goal]``, each column normalised to zero mean and unit standard
deviation over the maps the featurizer was fitted on. The paper's alternative observation
spaces are options of the same featurizer, so their effect on uncertainty can be measured:

- ``goal_conditioned`` (the default, the one RE-MOVE uses): local map PCA + ``d_goal``;
  ``dim = k + 1``.
- ``global``: ``[local pcs (k), global pcs (global_k), d_goal]``, the global pcs from a PCA of
  a whole-world map passed as ``global_maps``; the caller renders into it every obstacle,
  including the ones met only at deployment, and should mark the robot and the goal (as the
  paper's grid world does), or it says nothing about where the robot is. ``dim = k +
  global_k + 1``.
- ``partial_global``: the same computation, but the caller's global map holds only the
  obstacles known beforehand (the prior map), not the novel ones.

The basis is fitted with numpy: an economy SVD for small sets, a seeded randomised SVD
(Halko, Martinsson and Tropp 2011) for large ones, on at most ``max_fit_maps`` maps drawn
without replacement (the mean and the normalisation still use every map), so fitting 100k maps
of 65 x 65 stays within a few hundred MB of working memory and a few seconds.
"""

import dataclasses

import numpy as np

from remove_nav.core.settings import ConfigError, setting, Settings

OBSERVATION_SPACES = ('goal_conditioned', 'global', 'partial_global')
STATE_FORMAT = 'remove_nav/pca_featurizer/v1'

# Working memory allowed for the centred copy of the maps the basis is fitted on [bytes].
FIT_MEMORY_BYTES = 512 * 2 ** 20
# Below this many rows or columns the exact economy SVD is cheap enough.
EXACT_SVD_LIMIT = 768
_OVERSAMPLES = 10
_POWER_ITERATIONS = 5
_CHUNK = 2048
# A column whose standard deviation on the fit data is below this, or below _RELATIVE_STD of
# its block's largest (float32 round-off when the maps have rank < k), is only centred: scaling
# it to unit variance would turn round-off into a feature.
_MIN_STD = 1e-6
_RELATIVE_STD = 1e-5


@dataclasses.dataclass(frozen=True)
class FeaturesConfig(Settings):
    """Settings of :class:`PCAFeaturizer`."""

    k: int = setting(16, 'Number of principal components of the local cost map.',
                     low=1, high=512)
    observation_space: str = setting(
        'goal_conditioned', 'Observation space: local map + goal distance, or with a global '
                            'map (global: every obstacle; partial_global: known ones only).',
        choices=OBSERVATION_SPACES)
    global_k: int = setting(16, 'Number of principal components of the global map (global '
                                'and partial_global only).', low=1, high=512)
    max_fit_maps: int = setting(20000, 'Largest number of maps the PCA basis is fitted on; '
                                       'more are subsampled without replacement [maps].',
                                low=16, high=1000000)
    seed: int = setting(0, 'Seed of the subsampling and of the randomised SVD.',
                        low=0, high=2 ** 31 - 1)


class PCAFeaturizer:
    """
    Cost maps (and optionally global maps) and goal distances to normalised observations.

    :param k: local principal components.
    :param observation_space: one of :data:`OBSERVATION_SPACES`.
    :param global_k: global principal components; None means ``k``. Unused for
        ``goal_conditioned``.
    :param max_fit_maps: maps the basis is fitted on at most (subsampled, seeded).
    :param seed: seed of the subsampling and the randomised SVD.
    :raises ConfigError: on a value out of range, naming it.
    """

    def __init__(self, k=16, observation_space='goal_conditioned', global_k=None,
                 max_fit_maps=20000, seed=0):
        self.config = FeaturesConfig(k=k, observation_space=observation_space,
                                     global_k=k if global_k is None else global_k,
                                     max_fit_maps=max_fit_maps, seed=seed)
        self._local = None
        self._global = None
        self._feature_mean = None
        self._feature_std = None
        self.n_fit_maps = 0

    @classmethod
    def from_config(cls, config: FeaturesConfig) -> 'PCAFeaturizer':
        """Build an unfitted featurizer with the given settings."""
        return cls(k=config.k, observation_space=config.observation_space,
                   global_k=config.global_k, max_fit_maps=config.max_fit_maps,
                   seed=config.seed)

    @property
    def k(self) -> int:
        """Local principal components."""
        return self.config.k

    @property
    def observation_space(self) -> str:
        return self.config.observation_space

    @property
    def uses_global_map(self) -> bool:
        """Return True for ``global`` and ``partial_global``: transform needs ``global_maps``."""
        return self.config.observation_space != 'goal_conditioned'

    @property
    def global_k(self) -> int:
        """Global principal components; 0 for ``goal_conditioned``."""
        return self.config.global_k if self.uses_global_map else 0

    @property
    def dim(self) -> int:
        """Length of an observation: ``k + global_k + 1``."""
        return self.k + self.global_k + 1

    @property
    def fitted(self) -> bool:
        return self._local is not None

    @property
    def map_shape(self):
        """``(L, L)`` of the local maps fitted on, or None before fitting."""
        return None if self._local is None else self._local.shape

    @property
    def global_map_shape(self):
        """``(H, W)`` of the global maps fitted on, or None."""
        return None if self._global is None else self._global.shape

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        """``(k,)`` share of the fit maps' variance each local component captures."""
        self._require_fitted()
        return self._local.explained.copy()

    def fit(self, maps, goal_distances, global_maps=None) -> 'PCAFeaturizer':
        """
        Fit the PCA basis (or bases) and the normalisation.

        :param maps: ``(N, L, L)`` local cost maps, N >= k.
        :param goal_distances: ``(N,)`` distance from the robot to the goal [m].
        :param global_maps: ``(N, H, W)`` global maps, required by ``global`` and
            ``partial_global``, refused otherwise.
        :return: self.
        :raises ValueError: on mismatched shapes, too few maps or non-finite values.
        """
        maps = _stack(maps, 'maps')
        n = maps.shape[0]
        goal = _goal_column(goal_distances, n)
        if n < self.k:
            raise ValueError(f'fit needs at least k = {self.k} maps, got {n}; collect more '
                             f'demonstrations or lower k')
        global_maps = self._check_global(global_maps, n)
        if global_maps is not None and n < self.global_k:
            raise ValueError(f'fit needs at least global_k = {self.global_k} global maps, '
                             f'got {n}')
        if not np.isfinite(goal).all():
            raise ValueError('goal_distances contain NaN or inf; drop those samples')
        rng = np.random.default_rng(self.config.seed)
        local = _Basis.fit(maps, self.k, self.config.max_fit_maps, rng, 'maps')
        basis_global = None
        if global_maps is not None:
            basis_global = _Basis.fit(global_maps, self.global_k, self.config.max_fit_maps,
                                      rng, 'global_maps')
        raw = np.empty((n, self.dim), dtype=np.float64)
        for start in range(0, n, _CHUNK):
            stop = min(n, start + _CHUNK)
            raw[start:stop, :self.k] = local.project(maps[start:stop])
            if basis_global is not None:
                raw[start:stop, self.k:-1] = basis_global.project(global_maps[start:stop])
        raw[:, -1] = goal
        std = raw.std(axis=0)
        floor = np.full(self.dim, _MIN_STD)
        for block in (slice(0, self.k), slice(self.k, self.dim - 1)):
            if std[block].size:
                floor[block] = max(_MIN_STD, _RELATIVE_STD * std[block].max())
        self._local, self._global = local, basis_global
        self._feature_mean = raw.mean(axis=0).astype(np.float32)
        self._feature_std = np.where(std < floor, 1.0, std).astype(np.float32)
        self.n_fit_maps = n
        return self

    def transform(self, maps, goal_distances, global_maps=None) -> np.ndarray:
        """
        Observations for a batch.

        :param maps: ``(N, L, L)`` cost maps of the fitted shape.
        :param goal_distances: ``(N,)`` [m].
        :param global_maps: ``(N, H, W)``, for ``global`` and ``partial_global`` only.
        :return: ``(N, dim)`` float32, normalised.
        :raises ValueError: on a wrong shape or a non-finite input.
        """
        self._require_fitted()
        maps = _stack(maps, 'maps')
        n = maps.shape[0]
        goal = _goal_column(goal_distances, n)
        _check_shape(maps.shape[1:], self.map_shape, 'maps')
        global_maps = self._check_global(global_maps, n)
        if global_maps is not None:
            _check_shape(global_maps.shape[1:], self.global_map_shape, 'global_maps')
        out = np.empty((n, self.dim), dtype=np.float32)
        for start in range(0, n, _CHUNK):
            stop = min(n, start + _CHUNK)
            out[start:stop, :self.k] = self._local.project(maps[start:stop])
            if global_maps is not None:
                out[start:stop, self.k:-1] = self._global.project(global_maps[start:stop])
        out[:, -1] = goal
        out -= self._feature_mean
        out /= self._feature_std
        return _checked_finite(out)

    def transform_one(self, grid, goal_distance, global_map=None) -> np.ndarray:
        """
        Return the observation of one control step (the fast path).

        :param grid: ``(L, L)`` cost map, e.g. :meth:`CostmapBuilder.update`'s result.
        :param goal_distance: distance to the goal [m].
        :param global_map: ``(H, W)``, for ``global`` and ``partial_global`` only.
        :return: ``(dim,)`` float32, normalised.
        :raises ValueError: on a wrong shape or a non-finite input.
        """
        self._require_fitted()
        grid = np.asarray(grid)
        _check_shape(grid.shape, self.map_shape, 'grid')
        out = np.empty(self.dim, dtype=np.float32)
        out[:self.k] = self._local.project_one(grid)
        if self.uses_global_map:
            if global_map is None:
                raise ValueError(f'the {self.observation_space} observation needs global_map '
                                 f'of shape {self.global_map_shape}')
            global_map = np.asarray(global_map)
            _check_shape(global_map.shape, self.global_map_shape, 'global_map')
            out[self.k:-1] = self._global.project_one(global_map)
        elif global_map is not None:
            raise ValueError('global_map is only used by the global and partial_global '
                             'observation spaces; this featurizer is goal_conditioned')
        try:
            out[-1] = goal_distance
        except (TypeError, ValueError):
            raise ValueError(f'goal_distance must be a number [m], got '
                             f'{goal_distance!r}') from None
        out -= self._feature_mean
        out /= self._feature_std
        return _checked_finite(out)

    def to_state(self) -> dict:
        """
        Everything needed to rebuild this featurizer: plain Python values and numpy arrays.

        Keys: ``format``, ``observation_space``, ``k``, ``global_k``, ``max_fit_maps``,
        ``seed``, ``n_fit_maps``, ``map_shape``, ``mean`` ``(L * L,)``, ``components``
        ``(k, L * L)``, ``explained_variance_ratio`` ``(k,)``, the same four with a
        ``global_`` prefix (None for ``goal_conditioned``), ``feature_mean`` and
        ``feature_std`` ``(dim,)``; arrays float32.
        """
        self._require_fitted()
        state = {'format': STATE_FORMAT, 'observation_space': self.observation_space,
                 'k': self.k, 'global_k': self.config.global_k,
                 'max_fit_maps': self.config.max_fit_maps, 'seed': self.config.seed,
                 'n_fit_maps': int(self.n_fit_maps),
                 'feature_mean': self._feature_mean.copy(),
                 'feature_std': self._feature_std.copy()}
        for prefix, basis in (('', self._local), ('global_', self._global)):
            state[f'{prefix}map_shape'] = None if basis is None else tuple(basis.shape)
            state[f'{prefix}mean'] = None if basis is None else basis.mean.copy()
            state[f'{prefix}components'] = None if basis is None else basis.components.copy()
            state[f'{prefix}explained_variance_ratio'] = \
                None if basis is None else basis.explained.copy()
        return state

    @classmethod
    def from_state(cls, state) -> 'PCAFeaturizer':
        """
        Rebuild a fitted featurizer from :meth:`to_state`'s dict.

        :raises ValueError: when the dict is not such a state or is inconsistent.
        """
        if not isinstance(state, dict) or state.get('format') != STATE_FORMAT:
            found = state.get('format') if isinstance(state, dict) else type(state).__name__
            raise ValueError(f'not a PCAFeaturizer state: expected format {STATE_FORMAT!r}, '
                             f'got {found!r}')
        try:
            featurizer = cls(k=int(state['k']), observation_space=state['observation_space'],
                             global_k=int(state['global_k']),
                             max_fit_maps=int(state['max_fit_maps']), seed=int(state['seed']))
            featurizer._local = _Basis.from_state(state, '', featurizer.k)
            if featurizer.uses_global_map:
                featurizer._global = _Basis.from_state(state, 'global_',
                                                       featurizer.global_k)
            mean = np.array(state['feature_mean'], dtype=np.float32)
            std = np.array(state['feature_std'], dtype=np.float32)
            n_fit = int(state['n_fit_maps'])
        except KeyError as exc:
            raise ValueError(f'PCAFeaturizer state is missing {exc.args[0]!r}') from None
        except (ConfigError, TypeError) as exc:
            raise ValueError(f'PCAFeaturizer state is inconsistent: {exc}') from None
        if mean.shape != (featurizer.dim,) or std.shape != (featurizer.dim,) \
                or not (std > 0).all():
            raise ValueError(f'PCAFeaturizer state is inconsistent: feature_mean and '
                             f'feature_std must be ({featurizer.dim},) with std > 0')
        featurizer._feature_mean, featurizer._feature_std = mean, std
        featurizer.n_fit_maps = n_fit
        return featurizer

    def _require_fitted(self):
        if self._local is None:
            raise RuntimeError('PCAFeaturizer is not fitted: call fit(maps, goal_distances) '
                               'or build it with PCAFeaturizer.from_state(state)')

    def _check_global(self, global_maps, n):
        if not self.uses_global_map:
            if global_maps is not None:
                raise ValueError('global_maps are only used by the global and partial_global '
                                 'observation spaces; this featurizer is goal_conditioned')
            return None
        if global_maps is None:
            raise ValueError(f'the {self.observation_space} observation needs global_maps '
                             f'of shape (N, H, W) beside the local maps')
        global_maps = _stack(global_maps, 'global_maps')
        if global_maps.shape[0] != n:
            raise ValueError(f'global_maps has {global_maps.shape[0]} maps but maps has {n}')
        return global_maps


class _Basis:
    """A mean map and its top principal directions."""

    def __init__(self, shape, mean, components, explained):
        self.shape = tuple(int(s) for s in shape)
        self.mean = mean
        self.components = components
        self.explained = explained

    @classmethod
    def fit(cls, maps, k, max_fit_maps, rng, what):
        n = maps.shape[0]
        size = int(np.prod(maps.shape[1:]))
        if k > size:
            raise ValueError(f'{what} have {size} cells, fewer than the {k} components '
                             f'asked for')
        total = np.zeros(size, dtype=np.float64)
        for start in range(0, n, _CHUNK):
            chunk = np.asarray(maps[start:start + _CHUNK], dtype=np.float64).reshape(-1, size)
            if not np.isfinite(chunk).all():
                raise ValueError(f'{what} contain NaN or inf; drop those samples')
            total += chunk.sum(axis=0)
        mean = (total / n).astype(np.float32)
        budget = max(k, FIT_MEMORY_BYTES // (4 * size))
        n_fit = min(n, max(max_fit_maps, k), budget)
        rows = np.arange(n) if n_fit == n else np.sort(rng.choice(n, n_fit, replace=False))
        x = np.asarray(maps[rows], dtype=np.float32).reshape(n_fit, size)
        x -= mean
        singular, components = _top_directions(x, k, rng)
        total_var = float(np.einsum('ij,ij->', x, x, dtype=np.float64))
        explained = (singular.astype(np.float64) ** 2 / max(total_var, 1e-300))
        return cls(maps.shape[1:], mean, components.astype(np.float32),
                   explained.astype(np.float32))

    @classmethod
    def from_state(cls, state, prefix, k):
        shape = tuple(int(s) for s in state[f'{prefix}map_shape'])
        size = int(np.prod(shape))
        mean = np.array(state[f'{prefix}mean'], dtype=np.float32)
        components = np.array(state[f'{prefix}components'], dtype=np.float32)
        explained = np.array(state[f'{prefix}explained_variance_ratio'], dtype=np.float32)
        if mean.shape != (size,) or components.shape != (k, size) or explained.shape != (k,):
            raise ValueError(f'PCAFeaturizer state is inconsistent: {prefix}mean '
                             f'{mean.shape}, {prefix}components {components.shape}, '
                             f'{prefix}explained_variance_ratio {explained.shape} do not fit '
                             f'k = {k} and map shape {shape}')
        return cls(shape, mean, components, explained)

    def project(self, maps):
        flat = np.asarray(maps, dtype=np.float32).reshape(len(maps), -1) - self.mean
        return flat @ self.components.T

    def project_one(self, grid):
        return self.components @ (np.asarray(grid, dtype=np.float32).reshape(-1) - self.mean)


def _top_directions(x, k, rng):
    """Top ``k`` singular values ``(k,)`` and right singular vectors ``(k, D)`` of ``x``."""
    n, d = x.shape
    if min(n, d) <= EXACT_SVD_LIMIT:
        _, singular, vt = np.linalg.svd(x, full_matrices=False)
        singular, vt = singular[:k], vt[:k]
    else:
        width = min(k + _OVERSAMPLES, n, d)
        q, _ = np.linalg.qr(x @ rng.standard_normal((d, width), dtype=np.float32))
        # Power iterations sharpen the range estimate when the spectrum decays slowly; the
        # QR between them keeps float32 from collapsing onto the top direction.
        for _ in range(_POWER_ITERATIONS):
            z, _ = np.linalg.qr(x.T @ q)
            q, _ = np.linalg.qr(x @ z)
        _, singular, vt = np.linalg.svd(
            (q.T @ x).astype(np.float64), full_matrices=False)
        singular, vt = singular[:k], vt[:k]
    # SVD signs are arbitrary: make each direction's largest loading positive, so refits of
    # the same data give the same features.
    biggest = np.abs(vt).argmax(axis=1)
    signs = np.sign(vt[np.arange(len(vt)), biggest])
    signs[signs == 0] = 1.0
    if len(vt) < k:
        pad = k - len(vt)
        vt = np.vstack([vt, np.zeros((pad, d), dtype=vt.dtype)])
        singular = np.concatenate([singular, np.zeros(pad, dtype=singular.dtype)])
        signs = np.concatenate([signs, np.ones(pad)])
    return singular, vt * signs[:, None]


def _stack(maps, what):
    if not hasattr(maps, 'shape') or not hasattr(maps, 'dtype'):
        try:
            maps = np.asarray(maps, dtype=np.float32)
        except (TypeError, ValueError):
            raise ValueError(f'{what} must be an (N, H, W) array of numbers') from None
    if maps.ndim != 3 or maps.shape[0] == 0:
        raise ValueError(f'{what} must have shape (N, H, W) with N >= 1, got {maps.shape}')
    return maps


def _goal_column(goal_distances, n):
    try:
        goal = np.asarray(goal_distances, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError('goal_distances must be an (N,) array of distances [m]') from None
    if goal.shape != (n,):
        raise ValueError(f'goal_distances must have shape ({n},), one per map, got '
                         f'{goal.shape}')
    return goal


def _check_shape(shape, expected, what):
    if tuple(shape) != tuple(expected):
        raise ValueError(f'{what} must be {tuple(expected)} maps like the ones the '
                         f'featurizer was fitted on, got {tuple(shape)}')


def _checked_finite(out):
    if not np.isfinite(out).all():
        raise ValueError('observation is not finite: the map or the goal distance contains '
                         'NaN or inf')
    return out
