"""
Calibration of the online changepoint detector on held-out obstacle-free runs of a policy.

:func:`baseline_from` sets the obstacle-free level and noise the detector starts from, and
:func:`calibrate` the lowest ``threshold`` at which an upper confidence bound of the
false-request rate meets a target (the module notes of :mod:`remove_nav.core.changepoint`
describe the model).
"""

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np
from remove_nav.core.changepoint import (ChangepointConfig, configured, MAD_TO_SIGMA,
                                         OnlineChangepointDetector, TINY_LEVEL)
from remove_nav.core.monitor import AskRule
from remove_nav.core.settings import ConfigError
from scipy.special import gammainccinv


MIN_THRESHOLD = 0.8
"""The threshold kept when the calibration allows a lower one: a margin for unseen data."""


def baseline_from(signals: Sequence, config: Optional[ChangepointConfig] = None,
                  **overrides) -> ChangepointConfig:
    """
    Set ``baseline`` and ``baseline_scale`` from held-out obstacle-free runs of the policy.

    The level is the median of all samples; the scale is the robust scale of the
    differences of ``log(x + eps)`` within each run (as the warm-up computes it), pooled.

    :param signals: obstacle-free runs, each ``(N_i,)`` raw uncertainty [nats].
    :return: ``config`` with the two settings filled in.
    :raises ConfigError: when there are fewer than ``warmup`` samples in all.
    """
    base = configured(config, overrides)
    runs = [np.maximum(np.asarray(s, dtype=np.float64).ravel(), 0.0) for s in signals]
    runs = [r[np.isfinite(r)] for r in runs]
    allx = np.concatenate(runs) if runs else np.zeros(0)
    if allx.size < base.warmup:
        raise ConfigError(f'baseline_from needs at least {base.warmup} samples, got '
                          f'{allx.size}')
    level = max(float(np.median(allx)), TINY_LEVEL)
    eps = max(base.eps_fraction * level, base.eps_min)
    diffs = np.concatenate([np.diff(np.log(r + eps)) for r in runs if r.size >= 2])
    scale = MAD_TO_SIGMA * float(np.median(np.abs(diffs))) / math.sqrt(2.0)
    return dataclasses.replace(base, baseline=level, baseline_scale=max(scale, 0.0))


def calibrate(signals: Sequence, target_rate: float = 1e-5, confidence: float = 0.9,
              config: Optional[ChangepointConfig] = None, **overrides) -> ChangepointConfig:
    """
    Pick ``threshold`` from held-out obstacle-free runs so that false requests stay rare.

    Every signal is run through a fresh detector with ``config``. At each decision sample
    (warm-up excluded) the score is ``changepoint_probability`` when the rise condition
    (``factor``) holds, else 0; the debounced score is its minimum over the last ``debounce``
    samples, and at threshold ``tau`` a request is counted wherever the debounced score crosses
    ``tau`` from below. Every crossing counts, also those the once-per-changepoint rule would
    merge, so the count is an upper bound on the detector's requests.

    The returned threshold is the smallest on a fine grid over [0.01, 0.9999] at which the
    one-sided upper ``confidence`` bound of the false-request rate (exact Poisson bound on the
    count, divided by the decision samples) is at most ``target_rate``, and stays so for every
    higher grid value. So a short calibration set cannot pass for a good one: with no false
    request at all the bound is ``-log(1 - confidence) / samples``, and fewer samples than
    that needs is an error. At 20 Hz, 1e-5 per sample is one false request in 1.4 hours, and
    needs 230,000 obstacle-free samples (3.2 hours) at confidence 0.9.

    :param signals: obstacle-free runs, each a ``(N_i,)`` array of raw uncertainty [nats].
    :param target_rate: largest acceptable false requests per sample, in (0, 1).
    :param confidence: level of the upper bound on the rate, in (0, 1).
    :param config: the settings to start from (None: the defaults); only ``threshold`` changes.
    :param overrides: keyword settings replacing those of ``config``.
    :return: ``config`` with the calibrated ``threshold`` (rounded up to 1e-4).
    :raises ConfigError: when ``target_rate`` or ``confidence`` is not in (0, 1), the signals
        are too short to show the target, or no threshold meets it (the message gives the rate;
        raise ``factor`` or ``debounce``).
    """
    base = configured(config, overrides)
    for name, value in (('target_rate', target_rate), ('confidence', confidence)):
        if not 0.0 < value < 1.0:
            raise ConfigError(f'{name} must be in (0, 1), got {value!r}')
    lows, highs, samples = [], [], 0
    k = base.debounce
    rule = AskRule(base)
    for signal in signals:
        detector = OnlineChangepointDetector(base)
        score = []
        for value in np.asarray(signal, dtype=np.float64).ravel():
            result = detector.update(value)
            if result.rejected or result.warming_up:
                continue
            score.append(result.changepoint_probability if rule.rises(result) else 0.0)
        samples += len(score)
        if len(score) < k:
            continue
        score = np.asarray(score)
        windows = np.lib.stride_tricks.sliding_window_view(score, k)
        debounced = np.concatenate([np.zeros(k - 1), windows.min(axis=1)])
        previous = np.concatenate([[0.0], debounced[:-1]])
        rising = debounced > previous
        lows.append(previous[rising])
        highs.append(debounced[rising])
    needed = math.ceil(-math.log1p(-confidence) / target_rate)
    if samples < needed:
        raise ConfigError(
            f'calibrate needs at least {needed} obstacle-free decision samples to show a '
            f'false-request rate of {target_rate:g} at confidence {confidence:g}, got '
            f'{samples} (warm-up of {base.warmup} samples per signal excluded)')
    lows = np.sort(np.concatenate(lows)) if lows else np.zeros(0)
    highs = np.sort(np.concatenate(highs)) if highs else np.zeros(0)
    logit = np.linspace(math.log(0.01 / 0.99), math.log(0.9999 / 0.0001), 4000)
    grid = 1.0 / (1.0 + np.exp(-logit))
    # a crossing from p up to d counts at every tau in (p, d]
    counts = np.searchsorted(lows, grid, side='left') - np.searchsorted(highs, grid, side='left')
    bound = gammainccinv(counts + 1.0, 1.0 - confidence) / samples
    ok = np.flip(np.logical_and.accumulate(np.flip(bound <= target_rate)))
    if not ok.any():
        raise ConfigError(
            f'no threshold meets target_rate {target_rate:g}: at threshold {grid[-1]:.4f} '
            f'there are {counts[-1]} false requests in {samples} samples (upper bound '
            f'{bound[-1]:.3g} per sample); raise factor (now {base.factor:g}) or debounce '
            f'(now {base.debounce})')
    tau = math.ceil(float(grid[np.argmax(ok)]) * 1e4) / 1e4
    return dataclasses.replace(base, threshold=min(tau, 0.9999))
