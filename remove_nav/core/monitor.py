"""
The uncertainty monitor's decisions: when to ask for help, and when the detector listens.

The changepoint module computes posteriors; here a rise becomes a request
(:class:`AskRule`: threshold, factor, debounce, hold-off), and :class:`HelpMonitor` decides
when the detector is fed, reset and held off, and makes the help request. The
``uncertainty_monitor`` node and every runner without DDS use it.

The detector is fed only while the robot is NAVIGATING (or before the monitor has heard a
mode at all, as a monitor started late would); after one request it is silent until the robot
navigates again. It starts afresh on every return to NAVIGATING: with the hold-off after help
(the obstacle just handled does not trigger again at once), without it after a new goal.
"""

import dataclasses
import math
from typing import Optional

from remove_nav.core.changepoint import (ChangepointConfig, ChangepointResult,
                                         OnlineChangepointDetector)
from remove_nav.core.protocol import Mode, uncertainty_help
from remove_nav.core.settings import setting, Settings

CALIBRATED = ChangepointConfig(baseline=0.001755, baseline_scale=0.000349, eps_min=0.2,
                               threshold=0.8)
"""
The detector calibrated for the shipped policy by ``remove-nav calibrate`` (90 obstacle-free
episodes, seeds 5000-5089): its obstacle-free level and noise, and a floor of 0.2 nats below
which rises do not count (0.05 and 0.1 let 2 false requests through on the fitting half). Run
it again for another policy.
"""


@dataclasses.dataclass(frozen=True)
class MonitorConfig(Settings):
    """The monitor's settings (the ``uncertainty_monitor`` node's parameters)."""

    changepoint: ChangepointConfig = setting(CALIBRATED, 'The changepoint detector.')


class AskRule:
    """
    When a rise of the epistemic stream is a request for help: RE-MOVE's decision.

    A sample meets the condition when ``changepoint_probability >= threshold`` and the regime
    since the most probable recent changepoint rose by ``factor``:
    ``mean_after + eps >= factor * (mean_before + eps)``, so a decrease never does. Help is
    requested on the sample at which the condition has held for ``debounce`` consecutive
    samples, at most once per changepoint (another request needs a changepoint at least
    ``window`` samples later). Never during warm-up, nor for ``hold_off`` samples after a
    reset with hold-off.

    :param config: the detector's settings (threshold, factor, debounce, window, hold_off).
    """

    def __init__(self, config: ChangepointConfig):
        self.config = config
        self._log_factor = math.log(config.factor)
        self.reset(hold_off=False)

    def reset(self, hold_off: bool = True) -> int:
        """Forget the streak and the last changepoint; return the samples now held off."""
        self._streak, self._last_changepoint = 0, None
        self.hold_off_remaining = self.config.hold_off if hold_off else 0
        return self.hold_off_remaining

    def rises(self, result: ChangepointResult) -> bool:
        """Return whether the regime since the likeliest recent changepoint rose by factor."""
        return result.log_ratio is not None and result.log_ratio >= self._log_factor

    def decide(self, result: ChangepointResult) -> bool:
        """Return whether to ask for help on this sample (each accepted sample counts once)."""
        if result.rejected:
            return False
        held = self.hold_off_remaining > 0
        if held:
            self.hold_off_remaining -= 1
        condition = result.decisive and not held and self.rises(result) and \
            result.changepoint_probability >= self.config.threshold
        self._streak = self._streak + 1 if condition else 0
        if self._streak != self.config.debounce:
            return False
        changepoint = result.changepoint_index
        if self._last_changepoint is not None and \
                changepoint - self._last_changepoint < self.config.window:
            return False
        self._last_changepoint = changepoint
        return True


class HelpDetector:
    """
    The changepoint detector and the rule to ask, fed together: ``update(x).help`` asks.

    :param config: a :class:`ChangepointConfig`, None for the defaults.
    :param overrides: keyword settings replacing those of ``config``.
    """

    def __init__(self, config: Optional[ChangepointConfig] = None, **overrides):
        self.detector = OnlineChangepointDetector(config, **overrides)
        self.config = self.detector.config
        self.rule = AskRule(self.config)

    @property
    def hold_off_remaining(self) -> int:
        """Return the samples before help may be requested again after :meth:`reset`."""
        return self.rule.hold_off_remaining

    def reset(self, hold_off: bool = True):
        """
        Start a new regime: call it when feedback has been executed and the robot moves on.

        With ``hold_off``, no help is requested for the next ``hold_off`` samples, so the
        obstacle just handled does not trigger again at once; with a calibrated baseline those
        samples are also left out of the model (:meth:`OnlineChangepointDetector.reset`).
        """
        self.detector.reset(skip=self.rule.reset(hold_off))

    def update(self, x: float) -> ChangepointResult:
        """Take one sample; the result's ``help`` is True on the sample that asks."""
        result = self.detector.update(x)
        if self.rule.decide(result):
            return dataclasses.replace(result, help=True)
        return result


@dataclasses.dataclass(frozen=True)
class MonitorUpdate:
    """
    What one sample did.

    :param result: the detector's result (``rejected`` for a sample that was not finite).
    :param request: the ``remove/help_request/v2`` payload when it asked, else None.
    """

    result: ChangepointResult
    request: Optional[dict] = None


class HelpMonitor:
    """
    Bayesian online changepoint detection on the epistemic stream, and when to ask.

    :param config: the monitor's settings; the calibrated defaults when None.
    """

    def __init__(self, config: Optional[MonitorConfig] = None):
        self.config = config or MonitorConfig()
        self.detector = HelpDetector(self.config.changepoint)
        self.mode: Optional[Mode] = None
        self.requests = 0
        self._asked = False

    def observe_mode(self, mode) -> str:
        """Take a new mode (``remove/state``); return what the monitor did, for the log."""
        previous, self.mode = self.mode, Mode(mode)
        if self.mode != Mode.NAVIGATING or previous == Mode.NAVIGATING:
            return ''
        self._asked = False
        after_help = previous in (Mode.EXECUTING_FEEDBACK, Mode.WAITING_FOR_HELP)
        self.detector.reset(hold_off=after_help)
        return (f'feedback done: detector reset, hold-off {self.config.changepoint.hold_off} '
                'samples' if after_help else '')

    @property
    def listening(self) -> bool:
        """Whether the next sample feeds the detector."""
        return self.mode in (None, Mode.NAVIGATING) and not self._asked

    def update(self, epistemic: float, t: float, pose=None,
               view=None) -> Optional[MonitorUpdate]:
        """
        One sample of the policy's epistemic uncertainty.

        :param epistemic: mutual information [nats].
        :param t: the sample's stamp [s].
        :param pose: ``(x, y, yaw)`` of the robot then, for the request, or None; or a function
            that gives it (called only for a request: a node reads odometry only then).
        :param view: what the robot saw then, for the request (a
            :class:`~remove_nav.core.view.ViewDescription`), or None; or a function that
            gives it (called only for a request).
        :return: None when the detector is not listening, else the :class:`MonitorUpdate`.
        """
        if not self.listening:
            return None
        result = self.detector.update(epistemic)
        if not result.help:
            return MonitorUpdate(result)
        self._asked = True
        self.requests += 1
        if callable(pose):
            pose = pose()
        if callable(view):
            view = view()
        return MonitorUpdate(result, uncertainty_help(result, epistemic, t, pose, view))
