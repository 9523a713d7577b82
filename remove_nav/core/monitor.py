"""
The uncertainty monitor's decisions: when the detector is fed, reset and held off, and the
help request it makes. The ``uncertainty_monitor`` node and every runner without DDS use it.

The detector is fed only while the robot is NAVIGATING (or before the monitor has heard a
mode at all, as a monitor started late would); after one request it is silent until the robot
navigates again. It starts afresh on every return to NAVIGATING: with the hold-off after help
(the obstacle just handled does not trigger again at once), without it after a new goal.
"""

import dataclasses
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


@dataclasses.dataclass(frozen=True)
class MonitorUpdate:
    """
    What one sample did.

    :param result: the detector's result (``rejected`` for a sample that was not finite).
    :param request: the ``remove/help_request/v1`` payload when it asked, else None.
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
        self.detector = OnlineChangepointDetector(self.config.changepoint)
        self.mode: Optional[Mode] = None
        self.requests = 0
        self._asked = False

    def observe_mode(self, mode) -> str:
        """
        The robot's mode changed (``remove/state``); returns what the monitor did, for the log.
        """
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

    def update(self, epistemic: float, t: float, pose=None) -> Optional[MonitorUpdate]:
        """
        One sample of the policy's epistemic uncertainty.

        :param epistemic: mutual information [nats].
        :param t: the sample's stamp [s].
        :param pose: ``(x, y, yaw)`` of the robot then, for the request, or None; or a function
            that gives it (called only for a request: a node reads odometry only then).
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
        return MonitorUpdate(result, uncertainty_help(result, epistemic, t, pose))
