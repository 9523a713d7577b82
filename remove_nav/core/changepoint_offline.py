"""
The exact offline changepoint algorithm of Fearnhead 2006, for replay and analysis.

The model is the online detector's (:mod:`remove_nav.core.changepoint`): ``log(x + eps)``
piecewise constant plus Gaussian noise, a Normal-Gamma prior per segment and a constant
hazard. The segment posterior comes from a backward recursion, the changepoint marginals from
forward-backward and the MAP segmentation from a Viterbi recursion. With the same prior and
hazard its evidence equals the uncapped online detector's.
"""

import dataclasses
import math
from typing import List, Optional

import numpy as np
from remove_nav.core.changepoint import (ChangepointConfig, configured, NormalGammaPrior,
                                         scale_aware_prior)
from scipy.special import gammaln


class _Segments:
    """
    Normal-Gamma log marginal likelihood of segments ``y[t:s + 1]`` (Fearnhead 2006 ``P(t, s)``).

    For all starts of one end or all ends of one start, from cumulative sums.
    """

    def __init__(self, y: np.ndarray, prior: NormalGammaPrior):
        z = y - prior.mu
        self._c1 = np.concatenate([[0.0], np.cumsum(z)])
        self._c2 = np.concatenate([[0.0], np.cumsum(z * z)])
        m = np.arange(len(y) + 1, dtype=np.float64)
        m[0] = 1.0
        alpha = prior.alpha + 0.5 * m
        kappa = prior.kappa + m
        self._m = m
        self._alpha = alpha
        # prior.kappa * m ybar**2 / (2 kappa_m) = prior.kappa s1**2 / (2 m kappa_m)
        self._shrink = prior.kappa / (2.0 * m * kappa)
        self._const = (gammaln(alpha) - gammaln(prior.alpha) + prior.alpha * math.log(prior.beta)
                       + 0.5 * (math.log(prior.kappa) - np.log(kappa))
                       - 0.5 * m * math.log(2.0 * math.pi))
        self._beta0 = prior.beta

    def _loglik(self, s1, s2, m):
        m_count = self._m[m]
        scatter = np.maximum(s2 - s1 * s1 / m_count, 0.0)
        beta = self._beta0 + 0.5 * scatter + self._shrink[m] * s1 * s1
        return self._const[m] - self._alpha[m] * np.log(beta)

    def ending_at(self, s: int) -> np.ndarray:
        """``(s + 1,)`` log p(y[t:s + 1]) for t = 0 .. s."""
        lengths = slice(s + 1, 0, -1)
        return self._loglik(self._c1[s + 1] - self._c1[:s + 1],
                            self._c2[s + 1] - self._c2[:s + 1], lengths)

    def starting_at(self, t: int) -> np.ndarray:
        """``(n - t,)`` log p(y[t:s + 1]) for s = t .. n - 1."""
        lengths = slice(1, len(self._c1) - t)
        return self._loglik(self._c1[t + 1:] - self._c1[t], self._c2[t + 1:] - self._c2[t],
                            lengths)


def _logsumexp(a: np.ndarray) -> float:
    top = a.max()
    if not np.isfinite(top):
        return float(top)
    return float(top + math.log(np.exp(a - top).sum()))


def _offline_inputs(signal, config, overrides, prior, eps):
    cfg = configured(config, overrides)
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f'signal must be one-dimensional, got shape {x.shape}')
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f'signal must be finite; sample {bad[0]} is {x[bad[0]]}')
    x = np.maximum(x, 0.0)
    if (prior is None) != (eps is None):
        raise ValueError('give both prior and eps, or neither')
    if prior is None and x.size:
        eps, prior = scale_aware_prior(x, cfg)
    y = np.log(x + eps) if x.size else x
    return cfg, y, prior, eps


@dataclasses.dataclass(frozen=True)
class OfflineResult:
    """
    Exact posterior of the offline model (Fearnhead 2006).

    :param changepoints: MAP segmentation, first index of each new regime, ascending.
    :param probabilities: ``(n,)`` posterior probability that sample i starts a new regime
        (0 at index 0).
    :param log_evidence: ``log p(y)`` summed over all segmentations.
    :param eps: log offset used, original units (None for an empty signal).
    :param prior: Normal-Gamma prior used for ``log(x + eps)`` (None for an empty signal).
    """

    changepoints: List[int]
    probabilities: np.ndarray
    log_evidence: float
    eps: Optional[float]
    prior: Optional[NormalGammaPrior]


def offline_changepoints(signal, config: Optional[ChangepointConfig] = None, *,
                         prior: Optional[NormalGammaPrior] = None, eps: Optional[float] = None,
                         **overrides) -> List[int]:
    """
    MAP changepoints of a whole recorded signal (Fearnhead 2006 model, Viterbi recursion).

    The model is the online detector's: ``log(x + eps)`` piecewise constant plus Gaussian
    noise, a Normal-Gamma prior per segment and a geometric prior on segment lengths from
    ``hazard`` (a changepoint before each sample with probability ``hazard``). Without
    ``prior`` and ``eps``, both come from robust statistics of the whole signal
    (:func:`scale_aware_prior`). O(n**2) time, vectorised over segment starts, O(n) memory,
    no pruning: about 0.1 s for 3,000 samples, 1 s for 10,000.

    :param signal: ``(n,)`` raw uncertainty, finite; negatives are clipped to 0.
    :param config: settings (``hazard``, ``prior_*``, ``eps_fraction``, ``scale_floor`` are
        used); None for the defaults. Keyword overrides replace single settings.
    :param prior: Normal-Gamma prior of ``log(x + eps)``, to match an online detector.
    :param eps: the log offset that goes with ``prior``.
    :return: changepoint indices ascending, each the first sample of a new regime.
    :raises ValueError: when the signal is not 1-D or holds a non-finite sample (named).
    """
    cfg, y, prior, eps = _offline_inputs(signal, config, overrides, prior, eps)
    n = len(y)
    if n < 2:
        return []
    segments = _Segments(y, prior)
    log_h, log_1mh = math.log(cfg.hazard), math.log1p(-cfg.hazard)
    # log g(l) and log(1 - G(l - 1)) of a segment of l samples: (l - 1) log(1 - H) (+ log H)
    survival = np.arange(n) * log_1mh
    # best[t]: log max over segmentations of y[:t] followed by a changepoint at t
    best = np.empty(n + 1)
    best[0] = 0.0
    back = np.zeros(n + 1, dtype=np.int64)
    for s in range(n - 1):
        score = best[:s + 1] + segments.ending_at(s) + survival[s::-1]
        back[s + 1] = int(score.argmax())
        best[s + 1] = score[back[s + 1]] + log_h
    score = best[:n] + segments.ending_at(n - 1) + survival[::-1]
    t = int(score.argmax())
    changepoints = []
    while t > 0:
        changepoints.append(t)
        t = int(back[t])
    return changepoints[::-1]


def offline_posterior(signal, config: Optional[ChangepointConfig] = None, *,
                      prior: Optional[NormalGammaPrior] = None, eps: Optional[float] = None,
                      **overrides) -> OfflineResult:
    """
    Exact changepoint posterior of a whole signal (Fearnhead 2006).

    The backward recursion

    ``Q(t) = sum_{s=t}^{n-2} P(t, s) g(s - t + 1) Q(s + 1) + P(t, n - 1) (1 - G(n - t - 1))``

    (Theorem 1 with indices from 0: ``Q(t)`` the probability of ``y[t:]`` given a changepoint
    at t, ``P(t, s)`` the marginal likelihood of segment ``y[t:s + 1]``, ``g`` the geometric
    segment-length pmf ``H (1 - H)**(l - 1)`` and ``G`` its distribution function), the
    matching forward recursion for ``p(y[:t], changepoint at t)``, their product for the
    changepoint marginals, and the MAP segmentation. Arguments as for
    :func:`offline_changepoints`. O(n**2) time, O(n) memory.

    :return: an :class:`OfflineResult`.
    """
    cfg, y, prior, eps = _offline_inputs(signal, config, overrides, prior, eps)
    n = len(y)
    if n == 0:
        return OfflineResult([], np.zeros(0), 0.0, eps, prior)
    segments = _Segments(y, prior)
    log_h, log_1mh = math.log(cfg.hazard), math.log1p(-cfg.hazard)
    survival = np.arange(n) * log_1mh
    # Fearnhead 2006 Theorem 1, from the end: back[t] = log Q(t)
    back = np.empty(n + 1)
    back[n] = 0.0
    for t in range(n - 1, -1, -1):
        terms = segments.starting_at(t) + survival[:n - t]
        terms[:-1] += log_h + back[t + 1:n]
        back[t] = _logsumexp(terms)
    # forward[t] = log p(y[:t], changepoint at t)
    forward = np.empty(n)
    forward[0] = 0.0
    for t in range(1, n):
        forward[t] = log_h + _logsumexp(forward[:t] + segments.ending_at(t - 1)
                                        + survival[t - 1::-1])
    probabilities = np.exp(forward + back[:n] - back[0])
    probabilities[0] = 0.0
    changepoints = offline_changepoints(signal, cfg, prior=prior, eps=eps)
    return OfflineResult(changepoints, np.minimum(probabilities, 1.0), float(back[0]), eps,
                         prior)
