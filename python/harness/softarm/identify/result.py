"""The identified parameters with their uncertainty, as one object."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softarm.identify.arm import Arm
from softarm.identify.measurement import Measurements
from softarm.identify.output_error import MAX_RESIDUAL_RATIO, OutputErrorFit
from softarm.identify.regression import RegressionEstimate

__all__ = ["Estimate", "IdentificationResult"]

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


@dataclass
class Estimate:
    """Per-segment values (n,) with standard deviations and 95 % intervals."""

    value: np.ndarray
    sd: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def _log_estimate(x: np.ndarray, sd: np.ndarray) -> Estimate:
    # Log-parametrised: the interval is multiplicative, the sd its first order.
    v = np.exp(x)
    return Estimate(value=v, sd=v * sd, lower=np.exp(x - Z95 * sd), upper=np.exp(x + Z95 * sd))


def _linear_estimate(x: np.ndarray, sd: np.ndarray) -> Estimate:
    return Estimate(value=x, sd=sd, lower=np.maximum(x - Z95 * sd, 0.0), upper=x + Z95 * sd)


@dataclass
class IdentificationResult:
    arm: Arm
    measurements: Measurements
    regression: RegressionEstimate
    fit: OutputErrorFit

    def _sd(self) -> np.ndarray:
        return np.sqrt(np.diag(self.fit.covariance))

    @property
    def n(self) -> int:
        return self.arm.n

    @property
    def converged(self) -> bool:
        """The output-error search met its convergence criteria within its
        budget (output_error.py); otherwise the estimates are where the
        search stopped and the intervals do not describe their error."""
        return bool(self.fit.converged)

    @property
    def explains_the_record(self) -> bool:
        """The fit is down to (near) the mocap noise: the model accounts for
        the record and the intervals mean what they say."""
        return self.fit.weighted_rms <= MAX_RESIDUAL_RATIO

    @property
    def stiffness(self) -> Estimate:
        n = self.n
        return _log_estimate(self.fit.x[:n], self._sd()[:n])

    @property
    def damping(self) -> Estimate:
        n = self.n
        return _log_estimate(self.fit.x[n:2 * n], self._sd()[n:2 * n])

    @property
    def actuator_gain(self) -> Estimate:
        n = self.n
        return _log_estimate(self.fit.x[2 * n:3 * n], self._sd()[2 * n:3 * n])

    @property
    def viscous_friction(self) -> Estimate:
        n = self.n
        return _linear_estimate(self.fit.x[3 * n:3 * n + 1], self._sd()[3 * n:3 * n + 1])

    @property
    def coulomb_friction(self) -> Estimate:
        n = self.n
        return _linear_estimate(self.fit.x[3 * n + 1:3 * n + 2], self._sd()[3 * n + 1:3 * n + 2])

    @property
    def valve_time_constant(self) -> Estimate:
        n = self.n
        return _log_estimate(self.fit.x[3 * n + 2:], self._sd()[3 * n + 2:])
