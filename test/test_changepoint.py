"""
The changepoint core: detection delay, false requests, exactness against plain references.

Signals are seeded and synthetic, in the style of ruptures' ``pw_constant``: piecewise constant
levels times log-normal noise (a positive, heavy-tailed stand-in for an ensemble's mutual
information), at a random overall level so every test also checks scale awareness.
"""

import dataclasses
import itertools
import math

import numpy as np
import pytest

from remove_nav.core.changepoint import (ChangepointConfig, ChangepointResult,
                                         NormalGammaPrior, OnlineChangepointDetector)
from remove_nav.core.changepoint_calibration import baseline_from, calibrate
from remove_nav.core.changepoint_offline import offline_changepoints, offline_posterior
from remove_nav.core.monitor import HelpDetector
from remove_nav.core.settings import ConfigError

SIGMA = 0.5
"""Log-normal noise of the synthetic uncertainty: 95 % of samples within x0.37 .. x2.7."""
LAG = ChangepointConfig().debounce - 1
"""Samples from the first of a clear new regime to the request (the debounce)."""


def pw_constant(seed, lengths, levels, sigma=SIGMA):
    """
    Piecewise-constant positive signal with log-normal noise.

    :param lengths: samples per regime.
    :param levels: relative level per regime; the whole signal is scaled by a random
        10**U(-3, 0), as different policies' uncertainties are.
    :return: ``(signal, changepoints)``, the changepoints as first indices of new regimes.
    """
    rng = np.random.default_rng(seed)
    scale = 10 ** rng.uniform(-3, 0)
    base = np.repeat(np.asarray(levels, dtype=float), lengths)
    signal = scale * base * np.exp(sigma * rng.standard_normal(base.size))
    return signal, list(np.cumsum(lengths)[:-1])


def help_indices(signal, config=None, **settings):
    detector = HelpDetector(config, **settings)
    return [i for i, x in enumerate(signal) if detector.update(x).help]


# --- decision behaviour -------------------------------------------------------------------

def _first_help_delay(seed):
    signal, (jump,) = pw_constant(seed, [300, 30], [1.0, 10.0])
    helps = help_indices(signal)
    return helps[0] - jump if helps else None


def test_a_tenfold_jump_is_flagged_within_five_samples():
    delays = [_first_help_delay(seed) for seed in range(200)]
    # the first request must come on one of the first five samples of the new regime
    hits = sum(d is not None and 0 <= d < 5 for d in delays)
    fraction = hits / len(delays)
    early = sum(d is not None and d < 0 for d in delays)
    assert fraction >= 0.95, (f'10x jump flagged within 5 samples in {fraction:.1%} of 200 '
                              f'runs ({early} requests before the jump)')


def _false_request_free(seeds):
    clean = 0
    for seed in seeds:
        signal, _ = pw_constant(10_000 + seed, [10_000], [1.0])
        clean += not help_indices(signal)
    return clean / len(seeds)


def test_a_constant_regime_raises_no_request():
    fraction = _false_request_free(range(40))
    assert fraction >= 0.95, (f'{fraction:.1%} of 40 runs of 10,000 constant-regime samples '
                              f'raised no request')


@pytest.mark.slow
def test_a_constant_regime_raises_no_request_200_runs():
    fraction = _false_request_free(range(200))
    assert fraction >= 0.95, (f'{fraction:.1%} of 200 runs of 10,000 constant-regime samples '
                              f'raised no request')


@pytest.mark.parametrize('drop, sigma', [(3.0, 0.2), (10.0, 0.2), (50.0, 0.2), (10.0, SIGMA)])
def test_a_decrease_never_requests_help(drop, sigma):
    # two drops in a row; the detector must see them, and never ask
    seen = 0
    for seed in range(20):
        signal, changes = pw_constant(seed, [200, 150, 150], [1.0, 1 / drop, 1 / drop ** 2],
                                      sigma=sigma)
        detector = HelpDetector()
        results = [detector.update(x) for x in signal]
        assert not any(r.help for r in results), f'a {drop}x decrease requested help'
        # (the second drop may end below the noise floor eps, where nothing counts)
        seen += max(r.changepoint_probability for r in results[changes[0]:][:10]) > 0.99
    assert seen == 20, f'the detector saw the {drop}x decrease in only {seen} of 20 runs'


def test_a_rise_below_the_factor_does_not_request_help():
    signal, _ = pw_constant(5, [300, 100], [1.0, 2.0], sigma=0.1)
    detector = HelpDetector(factor=3.0)
    results = [detector.update(x) for x in signal]
    assert max(r.changepoint_probability for r in results[300:310]) > 0.99
    assert not any(r.help for r in results)
    assert help_indices(signal, factor=1.5) != []


def test_the_result_reports_the_new_regime_and_the_means():
    signal, (jump,) = pw_constant(1, [300, 30], [1.0, 20.0], sigma=0.2)
    detector = HelpDetector()
    results = [detector.update(x) for x in signal]
    first = next(r for r in results if r.help)
    assert first.index - jump == LAG
    assert first.changepoint_index == jump
    assert 15.0 < first.mean_after / first.mean_before < 27.0
    level = np.exp(np.median(np.log(signal[:jump])))
    assert first.mean_before == pytest.approx(level, rel=0.05)
    assert first.ratio >= detector.config.factor
    assert isinstance(first, ChangepointResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        first.help = False
    with pytest.raises(ValueError):
        first.run_length_posterior[0] = 1.0


def test_one_request_per_jump():
    signal, (jump,) = pw_constant(2, [300, 200], [1.0, 30.0])
    assert help_indices(signal) == [jump + LAG]


def test_scale_does_not_change_decisions():
    signal, _ = pw_constant(3, [300, 40, 300, 40], [1.0, 10.0, 1.0, 15.0])
    reference = help_indices(signal)
    assert len(reference) == 2
    for factor in (1e-6, 1e-3, 1e3):
        assert help_indices(signal * factor) == reference


def test_no_request_during_warm_up():
    signal, _ = pw_constant(4, [10, 300], [1.0, 30.0])
    detector = HelpDetector()
    results = [detector.update(x) for x in signal]
    assert all(r.warming_up and not r.help for r in results[:20])
    assert not results[20].warming_up
    # the warm-up samples form the first regime, so the jump inside it is found, too late
    # (more than window samples ago) to ask about
    assert results[40].run_length == 30
    assert not any(r.help for r in results)


def test_reset_with_hold_off_suppresses_an_immediate_retrigger():
    # jump, feedback executed while still near the obstacle, a dip, then high again
    signal, (jump, dip, back) = pw_constant(6, [300, 30, 8, 60], [1.0, 20.0, 1.0, 20.0])

    def run(hold_off):
        detector = HelpDetector()
        helps = []
        for i, x in enumerate(signal):
            if detector.update(x).help:
                helps.append(i)
            if i == jump + 10:
                detector.reset(hold_off=hold_off)
        return helps, detector

    helps, detector = run(hold_off=True)
    assert helps == [jump + LAG]
    assert detector.hold_off_remaining == 0
    unguarded, _ = run(hold_off=False)
    assert len(unguarded) == 2 and unguarded[0] == jump + LAG
    assert back <= unguarded[1] < back + 5


def test_help_comes_back_after_the_hold_off():
    signal, (jump, _, again) = pw_constant(7, [300, 30, 120, 30], [1.0, 20.0, 1.0, 20.0])
    detector = HelpDetector(hold_off=40)
    helps = []
    for i, x in enumerate(signal):
        if detector.update(x).help:
            helps.append(i)
        if i == jump + 30:
            detector.reset()
    assert helps == [jump + LAG, again + LAG]


# --- robustness -------------------------------------------------------------------------------

def test_non_finite_samples_are_rejected_without_touching_the_state():
    signal, _ = pw_constant(8, [100, 40], [1.0, 10.0])
    bad = {50: math.nan, 51: math.inf, 101: -math.inf, 102: math.nan}
    clean = OnlineChangepointDetector()
    dirty = OnlineChangepointDetector()
    before = None
    for i, x in enumerate(signal):
        if i in bad:
            result = dirty.update(bad[i])
            assert result.rejected and not result.help
            np.testing.assert_array_equal(result.run_length_posterior,
                                          before.run_length_posterior)
        expected = clean.update(x)
        got = dirty.update(x)
        assert not got.rejected
        np.testing.assert_array_equal(got.run_length_posterior, expected.run_length_posterior)
        assert got == expected
        before = got
    assert dirty.log_evidence == clean.log_evidence


def test_the_detector_computes_posteriors_and_the_monitor_decides():
    signal, (jump,) = pw_constant(1, [300, 30], [1.0, 20.0], sigma=0.2)
    detector, asking = OnlineChangepointDetector(), HelpDetector()
    results = [detector.update(x) for x in signal]
    asked = [asking.update(x) for x in signal]
    assert not any(r.help for r in results)
    assert [i for i, r in enumerate(asked) if r.help] == [jump + LAG]
    # The same posteriors: asking adds only the decision.
    assert [dataclasses.replace(r, help=False) for r in asked] == results


def test_a_non_finite_first_sample_is_rejected():
    detector = OnlineChangepointDetector()
    result = detector.update(math.nan)
    assert result.rejected and result.index == -1 and result.run_length_posterior.size == 0
    assert detector.update(0.1).index == 0


def test_negative_samples_are_clipped_to_zero():
    a, b = OnlineChangepointDetector(), OnlineChangepointDetector()
    signal, _ = pw_constant(9, [60], [1.0])
    signal[[25, 40]] = [-1e-9, 0.0]
    for x in signal:
        ra, rb = a.update(x), b.update(max(x, 0.0))
    np.testing.assert_array_equal(ra.run_length_posterior, rb.run_length_posterior)


def test_memory_is_bounded_by_the_cap():
    detector = OnlineChangepointDetector(cap=50, window=5)

    def nbytes():
        return sum(v.nbytes for v in vars(detector).values() if isinstance(v, np.ndarray))

    rng = np.random.default_rng(10)
    for _ in range(1000):
        result = detector.update(rng.lognormal())
    size = nbytes()
    for _ in range(4000):
        result = detector.update(rng.lognormal())
    assert result.run_length_posterior.shape == (50,)
    assert result.run_length_posterior.sum() == pytest.approx(1.0)
    assert nbytes() == size


# --- exactness ----------------------------------------------------------------------------

def _log_student_t(history, value, prior):
    """Predictive log density of ``value`` after ``history``, from batch statistics."""
    n = len(history)
    mean = sum(history) / n if n else 0.0
    scatter = sum((h - mean) ** 2 for h in history)
    kappa, alpha = prior.kappa + n, prior.alpha + n / 2
    mu = (prior.kappa * prior.mu + n * mean) / kappa
    beta = prior.beta + scatter / 2 + prior.kappa * n * (mean - prior.mu) ** 2 / (2 * kappa)
    nu, scale2 = 2 * alpha, beta * (kappa + 1) / (alpha * kappa)
    return (math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2)
            - 0.5 * math.log(nu * math.pi * scale2)
            - (nu + 1) / 2 * math.log1p((value - mu) ** 2 / (nu * scale2)))


def reference_bocpd(y, prior, hazard, cap=None):
    """
    Plain BOCPD: probabilities normalised each step, predictive from the raw samples.

    Run length r at t = number of earlier samples in the regime of y[t]. With ``cap``, the
    documented approximation: the last bin holds r >= cap - 1 and predicts from the most
    recent cap samples.
    """
    posteriors, log_evidence, post = [], 0.0, []
    for t, value in enumerate(y):
        if t == 0:
            new, norm = [1.0], math.exp(_log_student_t([], value, prior))
        else:
            new = [hazard * math.exp(_log_student_t([], value, prior))]
            for r, p in enumerate(post):
                new.append((1 - hazard) * p * math.exp(_log_student_t(y[t - 1 - r:t], value,
                                                                      prior)))
            if cap is not None and len(new) > cap:
                new[cap - 1] += new.pop()
            norm = sum(new)
        post = [p / sum(new) for p in new]
        log_evidence += math.log(norm)
        posteriors.append(np.array(post))
    return posteriors, log_evidence


def test_online_posterior_matches_an_uncapped_reference():
    signal, _ = pw_constant(11, [120, 50, 90], [1.0, 10.0, 3.0])
    detector = OnlineChangepointDetector(cap=400)
    results = [detector.update(x) for x in signal]
    y = list(np.log(signal + detector.eps))
    posteriors, log_evidence = reference_bocpd(y, detector.prior, detector.config.hazard)
    warmup = detector.config.warmup
    for result, expected in zip(results[warmup - 1:], posteriors[warmup - 1:]):
        np.testing.assert_allclose(result.run_length_posterior, expected, rtol=0, atol=1e-6)
    assert detector.log_evidence == pytest.approx(log_evidence, rel=1e-9)
    assert results[-1].run_length == 89


def test_capped_posterior_matches_the_documented_merge():
    signal, _ = pw_constant(12, [40, 15, 30], [1.0, 10.0, 0.3])
    detector = OnlineChangepointDetector(cap=7, window=3)
    results = [detector.update(x) for x in signal]
    y = list(np.log(signal + detector.eps))
    posteriors, _ = reference_bocpd(y, detector.prior, detector.config.hazard, cap=7)
    for result, expected in zip(results[19:], posteriors[19:]):
        np.testing.assert_allclose(result.run_length_posterior, expected, rtol=0, atol=1e-9)


def test_reset_starts_the_posterior_afresh():
    signal, _ = pw_constant(13, [80], [1.0])
    detector = OnlineChangepointDetector()
    for x in signal[:50]:
        detector.update(x)
    detector.reset()
    results = [detector.update(x) for x in signal[50:]]
    posteriors, log_evidence = reference_bocpd(list(np.log(signal[50:] + detector.eps)),
                                               detector.prior, detector.config.hazard)
    np.testing.assert_allclose(results[-1].run_length_posterior, posteriors[-1], atol=1e-9)
    assert detector.log_evidence == pytest.approx(log_evidence, rel=1e-9)
    assert results[0].changepoint_index is None and results[0].changepoint_probability == 0.0


# --- offline ------------------------------------------------------------------------------

@pytest.mark.parametrize('seed', range(5))
def test_offline_recovers_three_regimes_exactly(seed):
    signal, changes = pw_constant(seed, [120, 90, 150], [1.0, 10.0, 2.5], sigma=0.2)
    assert offline_changepoints(signal) == changes


def test_offline_recovers_noisier_three_regimes():
    # at sigma 0.3 the 4x step is 4.6 noise sd: now and then a boundary sample is ambiguous
    exact = near = 0
    for seed in range(40):
        signal, changes = pw_constant(seed, [120, 90, 150], [1.0, 10.0, 2.5], sigma=0.3)
        found = offline_changepoints(signal)
        exact += found == changes
        near += len(found) == 2 and all(abs(a - b) <= 1 for a, b in zip(found, changes))
    assert exact >= 38 and near == 40, f'{exact} of 40 exact, {near} within one sample'


def test_offline_finds_nothing_in_a_constant_signal():
    signal, _ = pw_constant(14, [2000], [1.0])
    assert offline_changepoints(signal) == []


def _all_segmentations(n):
    for mask in itertools.product([False, True], repeat=n - 1):
        yield [i + 1 for i, cut in enumerate(mask) if cut]


def test_offline_matches_brute_force_enumeration():
    signal, _ = pw_constant(15, [4, 5], [1.0, 6.0])
    n = signal.size
    prior = NormalGammaPrior(mu=-0.5, kappa=0.3, alpha=1.5, beta=0.4)
    eps, hazard = 0.01, 0.2
    y = np.log(signal + eps)

    def log_marginal(segment):
        # chain rule of the predictive: p(y_1..y_m) = prod p(y_i | y_1..y_i-1)
        return sum(_log_student_t(list(segment[:i]), segment[i], prior)
                   for i in range(len(segment)))

    scores = {}
    for cuts in _all_segmentations(n):
        bounds = [0] + cuts + [n]
        scores[tuple(cuts)] = (len(cuts) * math.log(hazard)
                               + (n - 1 - len(cuts)) * math.log1p(-hazard)
                               + sum(log_marginal(y[a:b]) for a, b in zip(bounds, bounds[1:])))
    values = np.array(list(scores.values()))
    top = values.max()
    evidence = top + math.log(np.exp(values - top).sum())
    marginals = np.zeros(n)
    for cuts, score in scores.items():
        marginals[list(cuts)] += math.exp(score - evidence)

    result = offline_posterior(signal, hazard=hazard, prior=prior, eps=eps)
    assert result.log_evidence == pytest.approx(evidence, rel=1e-10)
    np.testing.assert_allclose(result.probabilities, marginals, atol=1e-10)
    assert result.changepoints == list(max(scores, key=scores.get))
    assert offline_changepoints(signal, hazard=hazard, prior=prior, eps=eps) == \
        result.changepoints


def test_offline_evidence_equals_the_uncapped_online_evidence():
    signal, changes = pw_constant(16, [150, 60, 100], [1.0, 10.0, 3.0])
    detector = OnlineChangepointDetector(cap=400)
    for x in signal:
        detector.update(x)
    result = offline_posterior(signal, detector.config, prior=detector.prior, eps=detector.eps)
    assert result.log_evidence == pytest.approx(detector.log_evidence, rel=1e-9)
    assert result.changepoints == changes
    assert all(result.probabilities[c] > 0.5 for c in changes)
    assert result.probabilities.sum() == pytest.approx(len(changes), abs=0.2)


def test_offline_rejects_bad_signals():
    with pytest.raises(ValueError, match=r'sample 3 is nan'):
        offline_changepoints([1.0, 2.0, 1.0, math.nan])
    with pytest.raises(ValueError, match='one-dimensional'):
        offline_changepoints(np.ones((3, 3)))
    assert offline_changepoints([]) == [] and offline_changepoints([0.3]) == []


# --- configuration and calibration -------------------------------------------------------------

@pytest.mark.parametrize('settings, message', [
    ({'hazard': 0.0}, 'ChangepointConfig.hazard must be in (0, 1), got 0.0'),
    ({'hazard': 1.0}, 'ChangepointConfig.hazard must be in (0, 1), got 1.0'),
    ({'hazard': 1.5}, 'ChangepointConfig.hazard must be in [0.0, 1.0], got 1.5'),
    ({'threshold': 1.0}, 'ChangepointConfig.threshold must be in (0, 1), got 1.0'),
    ({'prior_kappa': 0.0}, 'ChangepointConfig.prior_kappa must be positive, got 0.0'),
    ({'prior_alpha': -2.0}, 'ChangepointConfig.prior_alpha must be in [0.0, 1000000.0], got -2.0'),
    ({'eps_fraction': 0.0}, 'ChangepointConfig.eps_fraction must be positive, got 0.0'),
    ({'factor': 1.0}, 'ChangepointConfig.factor must be greater than 1, got 1.0'),
    ({'cap': 1}, 'ChangepointConfig.cap must be in [2, 100000], got 1'),
    ({'cap': 10, 'window': 10}, 'ChangepointConfig.window must be less than cap (10), got 10'),
    ({'debounce': 0}, 'ChangepointConfig.debounce must be in [1, 100000], got 0'),
    ({'hazard': math.nan}, 'ChangepointConfig.hazard must be finite, got nan'),
    ({'cap': 10.5}, 'ChangepointConfig.cap must be an integer, got 10.5'),
])
def test_config_errors_name_the_bad_value(settings, message):
    with pytest.raises(ConfigError) as error:
        ChangepointConfig(**settings)
    assert str(error.value) == message
    with pytest.raises(ConfigError):
        OnlineChangepointDetector(**settings)


def test_the_detector_takes_a_config_or_keywords():
    config = ChangepointConfig(hazard=0.01, cap=50, window=5)
    assert OnlineChangepointDetector(config).config == config
    assert OnlineChangepointDetector(config, hazard=0.02).config.hazard == 0.02
    assert OnlineChangepointDetector().config == ChangepointConfig()
    with pytest.raises(ConfigError, match=r"unknown ChangepointConfig setting\(s\) \['hazzard'\]"):
        OnlineChangepointDetector(hazzard=0.1)
    assert ChangepointConfig.from_mapping(config.to_mapping()) == config


def _obstacle_free(seeds, sigma, n=5000):
    return [pw_constant(seed, [n], [1.0], sigma=sigma)[0] for seed in seeds]


def test_calibrate_meets_the_target_on_the_calibration_runs():
    # noisier than the defaults were chosen for, from a low threshold that asks too often
    runs = _obstacle_free(range(300, 304), sigma=0.9)
    target = 3e-4
    default_requests = sum(len(help_indices(run, threshold=0.05)) for run in runs)
    config = calibrate(runs, target_rate=target, threshold=0.05)
    requests = sum(len(help_indices(run, config)) for run in runs)
    samples = sum(run.size - config.warmup for run in runs)
    assert default_requests / samples > target
    assert requests / samples <= target, (config.threshold, requests)
    quieter = calibrate(_obstacle_free(range(300, 304), sigma=0.4), target_rate=target)
    assert quieter.threshold < config.threshold
    assert dataclasses.replace(config, threshold=0.05) == ChangepointConfig(threshold=0.05)


def test_calibrate_refuses_too_little_data():
    with pytest.raises(ConfigError, match='needs at least 230259 obstacle-free decision samples'):
        calibrate(_obstacle_free([1], sigma=0.5, n=1000), target_rate=1e-5)
    with pytest.raises(ConfigError, match=r'target_rate must be in \(0, 1\), got 0'):
        calibrate([], target_rate=0)


def test_a_calibrated_baseline_catches_a_stream_that_starts_high():
    # An obstacle already in view at start: the warm-up would learn the high level as
    # normal; a baseline calibrated on obstacle-free runs does not.
    rng = np.random.default_rng(4)
    free = [rng.lognormal(np.log(0.01), 0.5, 400) for _ in range(5)]
    config = baseline_from(free, ChangepointConfig(eps_min=0.05))
    assert config.baseline == pytest.approx(0.01, rel=0.1)
    high = rng.lognormal(np.log(1.3), 0.2, 40)
    primed = HelpDetector(config)
    first = next(i for i, x in enumerate(high) if primed.update(x).help)
    assert first <= 4
    plain = HelpDetector(eps_min=0.05)
    assert not any(plain.update(x).help for x in high)
    # Obstacle-free streams stay quiet with the calibrated baseline.
    quiet = HelpDetector(config)
    assert not any(quiet.update(x).help for x in rng.lognormal(np.log(0.01), 0.5, 5000))


def test_from_a_calibrated_baseline_a_level_still_high_after_the_hold_off_asks_again():
    config = ChangepointConfig(baseline=0.01, baseline_scale=0.01, eps_min=0.05, hold_off=40)
    rng = np.random.default_rng(4)

    def after_feedback(level):
        detector = HelpDetector(config)
        helps = []
        stream = np.concatenate([0.01 * rng.lognormal(0, 0.5, 100), np.full(20, 1.3)])
        for x in stream:
            helps.append(detector.update(x).help)
        assert sum(helps) == 1
        detector.reset(hold_off=True)
        return [i for i, x in enumerate(level) if detector.update(x).help]

    # Still in view: not within the hold-off, at once after it (debounce 3).
    assert after_feedback(np.full(80, 1.3)) == [42]
    # Left behind: the obstacle-free level asks nothing.
    assert after_feedback(0.01 * rng.lognormal(0, 0.5, 400)) == []
