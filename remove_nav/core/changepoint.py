"""
Bayesian changepoint detection on the epistemic-uncertainty stream: when to ask for help.

Two views of one model (PAPER.md section 3):

- :class:`OnlineChangepointDetector`: Bayesian online changepoint detection (Adams & MacKay
  2007) run every control step, with a constant hazard and a conjugate Normal-Gamma model
  (Student-t predictive), in log space. The run length is capped, so each update costs O(cap)
  and the memory is constant over a deployment of hours. (Fearnhead & Liu 2007 bound the
  hypotheses of the same online recursion by resampling; a cap with the tail merged into the
  last bin is deterministic and, for a detector that only asks about recent changes, enough.)
- :func:`~remove_nav.core.changepoint_offline.offline_changepoints` and
  :func:`~remove_nav.core.changepoint_offline.offline_posterior`: the exact offline algorithm
  of Fearnhead 2006 (segment posterior by backward recursion, changepoint marginals by
  forward-backward, MAP segmentation by a Viterbi recursion) for replay and analysis. With the
  same prior and hazard its evidence equals the uncapped online detector's.

The model
---------
Epistemic uncertainty (mutual information, nats) is non-negative and heavy tailed, and what
matters is a *relative* rise (PAPER.md: 10 to 50 times the obstacle-free level). Both views
therefore model ``y = log(x + eps)``, piecewise constant plus Gaussian noise of unknown mean and
precision in each regime. Negative inputs (rounding in an ensemble's mutual information) are
clipped to 0.

Scale awareness: one setting must work across policies whose uncertainty levels differ by
orders of magnitude. The online detector collects the first ``warmup`` samples, then sets

- ``eps = max(eps_fraction * median(x), eps_min)`` (the noise floor: rises below it do not
  count; ``eps_min`` is an absolute floor, 0 by default, for signals with a natural unit:
  the mutual information of K members is at most log K nats, and a rise from 0.001 to
  0.01 nats is 10-fold but means nothing),
- the prior mean ``mu0 = median(y)``,
- the prior noise scale ``s = 1.4826 * median(|diff(y)|) / sqrt(2)`` (a robust scale of the
  differences, unaffected by a level shift), at least ``scale_floor``,
- the Normal-Gamma prior ``(mu0, kappa0 = prior_kappa, alpha0 = prior_alpha,
  beta0 = prior_alpha * s**2)``, so the prior mean of the noise precision is ``1 / s**2``,

and replays the warm-up samples through the detector, so they form its first regime. The
offline functions use the same statistics of the whole signal. Everything else in the
configuration is in units of samples or probabilities, so it carries over between policies.

Deciding and calibrating
------------------------
Help is requested when the posterior mass on a changepoint within the last ``window``
samples passes ``threshold`` and the new regime's mean is ``factor`` times the old one's (a
decrease never asks), for ``debounce`` samples in a row; :meth:`OnlineChangepointDetector.reset`
after feedback starts afresh with a hold-off.
:func:`~remove_nav.core.changepoint_calibration.calibrate` picks ``threshold`` from
obstacle-free runs so that an upper confidence bound of the false-request rate meets a
target, and :func:`~remove_nav.core.changepoint_calibration.baseline_from` sets the
obstacle-free ``baseline`` the detector can start from.

Index conventions
-----------------
Samples are indexed by the count of accepted (finite) samples since construction, from 0; a
rejected sample takes no index. The run length ``r`` of the newest sample ``t`` is the number
of earlier samples in its regime, so ``r = 0`` means ``t`` starts a new regime and
``run_length_posterior[r]`` is ``P(r_t = r | y)``. A reported changepoint is always the *first
sample of the new regime* (``t - r``), online and offline.
"""

import dataclasses
import math
from typing import Optional, Tuple

import numpy as np
from remove_nav.core.settings import ConfigError, setting, Settings
from scipy.special import gammaln, ndtri

MAD_TO_SIGMA = 1.4826
TINY_LEVEL = 1e-12


@dataclasses.dataclass(frozen=True)
class ChangepointConfig(Settings):
    """
    Settings of the changepoint model and of the help decision.

    Defaults are for a 20 Hz control loop, chosen on seeded synthetic streams with log-normal
    noise of sigma 0.5 (``test/test_changepoint.py``): ``cap`` 300 (15 s; an older regime is
    modelled by its last 15 s), ``window`` 10 (0.5 s), ``debounce`` 3 (the request comes two
    samples after a clear jump, and two lone outliers are not enough), ``factor`` 3 (well
    below the 10 to 50 times rise the paper reports), ``hazard`` 1/250 (a regime per 12.5 s a
    priori), ``hold_off`` 40 (2 s). With them 99.5 % of 10x jumps are flagged within 5 samples
    and 99 % of 10,000-sample obstacle-free runs raise no request. The ``threshold`` default
    is a placeholder: :func:`~remove_nav.core.changepoint_calibration.calibrate` sets it from
    obstacle-free runs of the real policy.
    """

    hazard: float = setting(
        1 / 250, 'Prior probability that a new regime starts at any sample (constant hazard, '
        '1 / expected regime length in samples).', low=0.0, high=1.0)
    cap: int = setting(
        300, 'Longest run length tracked [samples]; longer runs share the last bin, so an '
        'update costs O(cap) and memory is constant.', low=2, high=100_000, read_only=True)
    warmup: int = setting(
        20, 'First samples that set the log offset and the prior scale before any decision '
        '[samples].', low=3, high=100_000, read_only=True)
    eps_fraction: float = setting(
        0.1, 'Offset of the log transform as a fraction of the warm-up median; rises below it '
        'do not count.', low=0.0, high=100.0, read_only=True)
    baseline: float = setting(
        0.0, 'Obstacle-free level of the signal (the median of held-out obstacle-free runs, '
        'see baseline_from), in its units; > 0 replaces the warm-up: the detector starts '
        'from this regime, so a stream that is high from the first sample (an obstacle in '
        'view at start) is a rise too. 0: learn the level in the warm-up.', low=0.0,
        high=1e6, read_only=True)
    baseline_scale: float = setting(
        0.0, 'Noise scale of log(x + eps) around the baseline (see baseline_from); 0 uses '
        'scale_floor.', low=0.0, high=100.0, read_only=True)
    eps_min: float = setting(
        0.0, 'Absolute floor of the log offset, in the units of the signal (0: purely '
        'relative).', low=0.0, high=1e6, read_only=True)
    scale_floor: float = setting(
        0.05, 'Smallest prior noise scale of log(x + eps) (0.05: a 5 % relative noise).',
        low=0.0, high=10.0, read_only=True)
    prior_kappa: float = setting(
        0.1, 'Normal-Gamma prior pseudo-count of a regime mean (small: a new regime may lie far '
        'from the warm-up level).', low=0.0, high=1e6, read_only=True)
    prior_alpha: float = setting(
        2.0, 'Normal-Gamma prior shape of the noise precision (half its pseudo-count).',
        low=0.0, high=1e6, read_only=True)
    window: int = setting(
        10, 'A changepoint is recent when it lies within the last window samples [samples].',
        low=1, high=100_000)
    threshold: float = setting(
        0.8, 'Posterior mass on a recent changepoint needed to request help (calibrate it).',
        low=0.0, high=1.0)
    factor: float = setting(
        3.0, 'Required rise of the regime mean: (mean_after + eps) / (mean_before + eps).',
        low=1.0, high=1e6)
    debounce: int = setting(
        3, 'Consecutive samples the condition must hold before help is requested [samples].',
        low=1, high=100_000)
    hold_off: int = setting(
        40, 'Samples after reset() (feedback executed) during which no help is requested '
        '[samples].', low=0, high=10_000_000)

    def check(self):
        name = type(self).__name__
        for field, value in (('hazard', self.hazard), ('threshold', self.threshold)):
            if not 0.0 < value < 1.0:
                raise ConfigError(f'{name}.{field} must be in (0, 1), got {value!r}')
        for field, value in (('eps_fraction', self.eps_fraction),
                             ('prior_kappa', self.prior_kappa),
                             ('prior_alpha', self.prior_alpha)):
            if not value > 0.0:
                raise ConfigError(f'{name}.{field} must be positive, got {value!r}')
        if not self.factor > 1.0:
            raise ConfigError(f'{name}.factor must be greater than 1, got {self.factor!r}')
        if self.window >= self.cap:
            raise ConfigError(f'{name}.window must be less than cap ({self.cap}), '
                              f'got {self.window!r}')


@dataclasses.dataclass(frozen=True)
class NormalGammaPrior:
    """
    Normal-Gamma conjugate prior of one regime of ``y``.

    The regime mean is ``N(mu, 1 / (kappa tau))`` and the noise precision ``tau`` is
    ``Gamma(alpha, beta)`` (shape, rate).
    """

    mu: float
    kappa: float
    alpha: float
    beta: float


@dataclasses.dataclass(frozen=True)
class ChangepointResult:
    """
    What the online detector concluded after one sample (equality ignores the posterior array).

    :param index: index of the sample (accepted samples since construction); for a rejected
        sample, that of the last accepted one (-1 if none).
    :param changepoint_probability: posterior mass on a changepoint within the last
        ``window`` samples, ``P(r_t < window)``; the run that began at the start or at the last
        reset is not a changepoint and never counts.
    :param help: True on the one sample at which help is requested. The detector never sets
        it: the decision is the monitor's (:class:`~remove_nav.core.monitor.HelpDetector`).
    :param run_length_posterior: ``(min(n, cap),)`` float64, ``P(r_t = r)`` for ``r = 0, 1,
        ...``, with n the samples since the start or the last reset; the last bin of a full
        array holds ``P(r_t >= cap - 1)``. Read-only.
    :param run_length: MAP run length [samples].
    :param changepoint_index: first sample of the new regime for the most probable recent
        changepoint (read with ``changepoint_probability``), or None when none is possible.
    :param mean_before: back-transformed mean ``exp(mean(y)) - eps`` of the regime before that
        changepoint (a geometric mean: the median for log-normal noise), original units.
    :param mean_after: the same for the regime since that changepoint, original units.
    :param ratio: ``(mean_after + eps) / (mean_before + eps)``, compared with ``factor``.
    :param log_ratio: ``log(ratio)``, as computed (the comparison is made in logs).
    :param decisive: True when the sample can decide: a changepoint is possible (the posterior
        has a recent run) and it is neither warm-up nor a sample left out after a reset.
    :param rejected: True when the sample was not finite; the state is untouched.
    :param warming_up: True for the first ``warmup`` samples, which set the prior and make no
        decision; the last of them carries the posterior of all of them.
    """

    index: int
    changepoint_probability: float
    help: bool  # noqa: A003 - the result's public field, read as ``update(x).help``
    run_length_posterior: np.ndarray = dataclasses.field(compare=False)
    run_length: int
    changepoint_index: Optional[int] = None
    mean_before: Optional[float] = None
    mean_after: Optional[float] = None
    ratio: Optional[float] = None
    rejected: bool = False
    warming_up: bool = False
    log_ratio: Optional[float] = None
    decisive: bool = False


def configured(config, overrides) -> ChangepointConfig:
    config = ChangepointConfig() if config is None else config
    if not isinstance(config, ChangepointConfig):
        raise ConfigError(f'expected a ChangepointConfig, got {config!r}')
    if not overrides:
        return config
    known = {f.name for f in dataclasses.fields(ChangepointConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(f'unknown ChangepointConfig setting(s) {unknown}; '
                          f'known: {sorted(known)}')
    return dataclasses.replace(config, **overrides)


def scale_aware_prior(samples, config: ChangepointConfig) -> Tuple[float, NormalGammaPrior]:
    """
    Log offset and Normal-Gamma prior from a stretch of the raw signal (see the module notes).

    :param samples: ``(N,)`` raw uncertainty, N >= 1, finite; negatives are clipped to 0.
    :return: ``(eps, prior)``; the prior is for ``y = log(x + eps)``.
    """
    x = np.maximum(np.asarray(samples, dtype=np.float64), 0.0)
    level = float(np.median(x))
    if level <= 0.0:
        level = float(np.mean(x))
    eps = max(config.eps_fraction * max(level, TINY_LEVEL), config.eps_min)
    y = np.log(x + eps)
    scale = 0.0
    if y.size >= 2:
        scale = MAD_TO_SIGMA * float(np.median(np.abs(np.diff(y)))) / math.sqrt(2.0)
    scale = max(scale, config.scale_floor, 1e-6)
    prior = NormalGammaPrior(mu=float(np.median(y)), kappa=config.prior_kappa,
                             alpha=config.prior_alpha, beta=config.prior_alpha * scale * scale)
    return eps, prior


def _student_t_terms(prior: NormalGammaPrior, n):
    """
    Constants of the Student-t predictive after ``n`` samples of a regime.

    With ``q = kappa_n / (2 (kappa_n + 1))`` the predictive log density of ``y`` is
    ``c_n - log(beta_n) / 2 - a_n log1p(q_n (y - mu_n)**2 / beta_n)``, a Student-t with
    ``2 alpha_n`` degrees of freedom (Murphy 2007, Conjugate Bayesian analysis of the Gaussian
    distribution), and the conjugate update is ``mu += (y - mu) / (kappa_n + 1)``,
    ``beta += q_n (y - mu)**2``.
    """
    kappa = prior.kappa + n
    alpha = prior.alpha + 0.5 * n
    q = kappa / (2.0 * (kappa + 1.0))
    c = gammaln(alpha + 0.5) - gammaln(alpha) + 0.5 * np.log(q / math.pi)
    return c, alpha + 0.5, q, 1.0 / (kappa + 1.0)


class OnlineChangepointDetector:
    """
    Bayesian online changepoint detector: the run-length posterior of the epistemic stream.

    Model: Adams & MacKay 2007 (the run-length recursion of eq. 3 and Algorithm 1, with a
    constant hazard ``H``) on ``y = log(x + eps)``, with a Normal-Gamma prior set after a
    warm-up (module notes). The first sample of a new regime is scored with the prior
    predictive, a continuing regime's next sample with the Student-t predictive of the regime
    so far.

    Cap: run lengths ``0 .. cap - 2`` are exact; the last bin holds the mass of all run lengths
    ``>= cap - 1`` and predicts from the most recent ``cap`` samples of the regime (a sliding
    window). While no run has reached ``cap - 1`` the posterior is exact. The hypotheses live
    in a ring indexed by the sample each run began at, so an update moves no data: O(cap) time,
    constant memory, no allocation but the result.

    Each result carries what the decision to ask needs (the changepoint probability within
    ``window`` samples, the most probable recent changepoint, the regimes' means before and
    after it); the decision itself (threshold, factor, debounce, hold-off) is the monitor's:
    :class:`~remove_nav.core.monitor.HelpDetector`.

    :param config: a :class:`ChangepointConfig`, None for the defaults.
    :param overrides: keyword settings replacing those of ``config``.
    """

    def __init__(self, config: Optional[ChangepointConfig] = None, **overrides):
        self.config = configured(config, overrides)
        cfg = self.config
        cap = cfg.cap
        self._log_h = math.log(cfg.hazard)
        self._log_1mh = math.log1p(-cfg.hazard)
        self._log_post = np.full(cap, -np.inf)
        self._mu = np.zeros(cap)
        self._beta = np.ones(cap)
        self._log_beta = np.zeros(cap)
        self._log_beta_new = np.zeros(cap)
        self._d = np.empty(cap)
        self._tmp = np.empty(cap)
        self._lp = np.empty(cap)
        self._e = np.empty(cap)
        # Rings of the cumulative sum of (y - mu0) and of the MAP run length: enough history
        # for the regime before a changepoint up to window samples old (at most cap long).
        self._ring = cap + cfg.window + 2
        self._csum = np.zeros(self._ring)
        self._map_hist = np.zeros(self._ring, dtype=np.int64)
        self._warm = np.empty(cfg.warmup)
        # ring slots in run-length order start at slot u % cap and run backwards
        self._order = np.tile(np.arange(cap - 1, -1, -1), 2)
        self._eps = None
        self._prior = None
        self._count = 0
        self._last = None
        self._begin()
        if cfg.baseline > 0:
            self._prime()

    def _prime(self):
        """
        Start from the calibrated obstacle-free regime instead of a warm-up.

        The prior comes from ``baseline`` and ``baseline_scale``, and ``warmup`` pseudo-samples
        of that regime (normal quantiles around its log level, interleaved, no randomness) are
        run through the recursion as if they preceded sample 0: a prior written as data, so
        the first real samples are judged against it like any later regime.
        """
        cfg = self.config
        self._eps = max(cfg.eps_fraction * cfg.baseline, cfg.eps_min)
        scale = max(cfg.baseline_scale, cfg.scale_floor, 1e-6)
        self._prior = NormalGammaPrior(mu=math.log(cfg.baseline + self._eps),
                                       kappa=cfg.prior_kappa, alpha=cfg.prior_alpha,
                                       beta=cfg.prior_alpha * scale * scale)
        self._set_tables()
        n = cfg.warmup
        quantiles = ndtri((np.arange(n) + 0.5) / n)
        order = (np.arange(n) * 7919) % n if math.gcd(n, 7919) == 1 else np.arange(n)
        for i, q in enumerate(quantiles[order]):
            self._step(self._prior.mu + scale * float(q), i - n, decisive=False)

    def _begin(self):
        self._n = 0
        self._n_warm = 0
        self._skip = 0
        self._prime_after_skip = False
        self._log_evidence = 0.0

    @property
    def eps(self) -> Optional[float]:
        """Offset of the log transform, original units; None during the first warm-up."""
        return self._eps

    @property
    def prior(self) -> Optional[NormalGammaPrior]:
        """Normal-Gamma prior of ``log(x + eps)``; None during the first warm-up."""
        return self._prior

    @property
    def warming_up(self) -> bool:
        return self._prior is None

    @property
    def log_evidence(self) -> float:
        """``log p(y)`` of the samples since the start or last reset (exact below the cap)."""
        return self._log_evidence

    def reset(self, skip: int = 0):
        """
        Start a new regime: call it when feedback has been executed and the robot moves on.

        The run-length posterior and the regime statistics are forgotten; the log offset and
        the prior learned in the warm-up are kept (a reset during the first warm-up restarts
        it).

        With a calibrated ``baseline`` the detector starts from that regime again, after
        ``skip`` samples that are left out of the model (the monitor's hold-off): a level
        still high when they end is a rise from the obstacle-free regime, so the robot asks
        again rather than drive on what it does not know (something new in view, or the
        operator's steps did not get it past). Without a baseline every sample is modelled,
        ``skip`` is ignored, and only a new rise after the hold-off asks.

        :param skip: samples to leave out before the regime starts again (baseline only).
        """
        self._begin()
        self._last = None
        if self.config.baseline > 0:
            if skip > 0:
                self._skip, self._prime_after_skip = int(skip), True
            else:
                self._prime()

    def update(self, x: float) -> ChangepointResult:
        """
        Take one sample of epistemic uncertainty: the posterior after it.

        :param x: epistemic uncertainty (mutual information) [nats], >= 0; negatives are
            clipped to 0. A NaN or infinite value is rejected: the result is the previous one
            with ``rejected=True`` (and not decisive), and the state is as if the sample never
            came.
        :return: the :class:`ChangepointResult` of this sample.
        """
        x = float(x)
        if not math.isfinite(x):
            if self._last is None:
                return ChangepointResult(index=self._count - 1, changepoint_probability=0.0,
                                         help=False, run_length_posterior=_frozen(np.zeros(0)),
                                         run_length=0, rejected=True,
                                         warming_up=self.warming_up)
            return dataclasses.replace(self._last, help=False, rejected=True, decisive=False)
        x = max(x, 0.0)
        index = self._count
        self._count += 1
        if self._prime_after_skip:
            if self._skip > 0:
                self._skip -= 1
                self._last = ChangepointResult(index=index, changepoint_probability=0.0,
                                               help=False, run_length_posterior=_frozen(
                                                   np.zeros(0)), run_length=0)
                return self._last
            self._prime_after_skip = False
            self._prime()
        if self._prior is None:
            self._warm[self._n_warm] = x
            self._n_warm += 1
            if self._n_warm < self.config.warmup:
                post = np.zeros(self._n_warm)
                post[-1] = 1.0
                self._last = ChangepointResult(
                    index=index, changepoint_probability=0.0, help=False,
                    run_length_posterior=_frozen(post), run_length=self._n_warm - 1,
                    warming_up=True)
                return self._last
            self._eps, self._prior = scale_aware_prior(self._warm, self.config)
            self._set_tables()
            first = index - self.config.warmup + 1
            for i, value in enumerate(self._warm):
                result = self._step(math.log(value + self._eps), first + i, decisive=False)
            result = dataclasses.replace(result, warming_up=True)
        else:
            result = self._step(math.log(x + self._eps), index)
        self._last = result
        return result

    def _set_tables(self):
        cap = self.config.cap
        prior = self._prior
        c, a, q, inv = _student_t_terms(prior, np.arange(1, cap + 1))
        c0, a0, q0, inv0 = _student_t_terms(prior, 0)
        self._c0, self._a0, self._q0, self._inv0 = float(c0), float(a0), float(q0), float(inv0)
        self._log_beta0 = math.log(prior.beta)

        # Tables by run length, reversed and doubled: slot k of the ring holds the run whose
        # first sample s had s = k (mod cap), and [(-u) % cap:][:cap] lines them up at step u.
        def ring(table):
            return np.concatenate([table[::-1], table[::-1]])

        self._ring_c = ring(c + self._log_1mh)
        self._ring_alpha = ring(a - 0.5)
        self._ring_a = ring(a)
        self._ring_q = ring(q)
        self._ring_inv = ring(inv)

    def _step(self, y: float, index: int, decisive: bool = True) -> ChangepointResult:
        # One pass of the recursion over the ring, in one piece on purpose: it is the monitor's
        # per-sample hot path (bench changepoint), written with in-place numpy on preallocated
        # buffers; parts would add calls and temporaries to every sample.
        cfg = self.config
        cap = cfg.cap
        prior = self._prior
        u = self._n
        slot = u % cap
        d0 = y - prior.mu
        beta_first = prior.beta + self._q0 * d0 * d0
        log_beta_first = math.log(beta_first)
        log_pred0 = self._c0 + (self._a0 - 0.5) * self._log_beta0 - self._a0 * log_beta_first
        mu, beta, log_post, e = self._mu, self._beta, self._log_post, self._e
        if u == 0:
            log_post.fill(-np.inf)
            log_post[slot] = 0.0
            mu.fill(prior.mu)
            beta.fill(prior.beta)
            self._log_beta.fill(self._log_beta0)
            e.fill(0.0)
            e[slot] = 1.0
            total = 1.0
            lse = log_pred0
        else:
            s = (-u) % cap
            d, tmp, lp, log_beta_new = self._d, self._tmp, self._lp, self._log_beta_new
            np.subtract(y, mu, out=d)
            np.multiply(d, d, out=tmp)
            tmp *= self._ring_q[s:s + cap]
            beta += tmp
            np.log(beta, out=log_beta_new)
            # Student-t predictive written with the updated beta, so one log serves both:
            # c + alpha log(beta) - (alpha + 1/2) log(beta'), beta' = beta + q (y - mu)**2
            np.multiply(self._ring_alpha[s:s + cap], self._log_beta, out=lp)
            lp += self._ring_c[s:s + cap]
            np.multiply(self._ring_a[s:s + cap], log_beta_new, out=tmp)
            lp -= tmp
            # growth (Adams & MacKay eq. 3), log(1 - H) folded into the table
            lp += log_post
            merged = (u + 1) % cap
            lp[merged] = _logaddexp(float(lp[merged]), float(lp[slot]))
            # changepoint (eq. 3 with r_t = 0): the normalised posterior sums to 1
            lp[slot] = self._log_h + log_pred0
            top = float(np.maximum.reduce(lp))
            np.subtract(lp, top, out=e)
            np.exp(e, out=e)
            total = float(np.add.reduce(e))
            lse = top + math.log(total)
            np.subtract(lp, lse, out=log_post)
            np.multiply(d, self._ring_inv[s:s + cap], out=tmp)
            mu += tmp
            self._log_beta, self._log_beta_new = log_beta_new, self._log_beta
        mu[slot] = prior.mu + d0 * self._inv0
        beta[slot] = beta_first
        self._log_beta[slot] = log_beta_first
        self._log_evidence += lse
        self._n = n = u + 1

        length = min(n, cap)
        post = e.take(self._order[cap - 1 - slot:cap - 1 - slot + length])
        post /= total
        post.flags.writeable = False
        run_length = int(post.argmax())
        ring = self._ring
        csum = self._csum
        here = (index + 1) % ring
        csum[here] = csum[index % ring] + d0
        self._map_hist[index % ring] = run_length

        # the run that began at the start or reset (r = n - 1) is not a changepoint
        recent = min(cfg.window, n - 1)
        if recent <= 0:
            return ChangepointResult(index, 0.0, False, post, run_length)
        head = post[:recent]
        cp_prob = float(np.add.reduce(head))
        r_star = int(head.argmax())
        cp = index - r_star
        after = (csum[here] - csum[cp % ring]) / (r_star + 1)
        r_before = int(self._map_hist[(cp - 1) % ring])
        before = (csum[cp % ring] - csum[(cp - 1 - r_before) % ring]) / (r_before + 1)
        log_ratio = after - before
        eps = self._eps
        return ChangepointResult(
            index, cp_prob, False, post, run_length, cp,
            max(math.exp(prior.mu + before) - eps, 0.0),
            max(math.exp(prior.mu + after) - eps, 0.0), math.exp(log_ratio),
            log_ratio=log_ratio, decisive=decisive)


def _logaddexp(a: float, b: float) -> float:
    if a < b:
        a, b = b, a
    if b == -math.inf:
        return a
    return a + math.log1p(math.exp(b - a))


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array
