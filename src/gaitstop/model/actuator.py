"""First-order actuators: ``τ̇ = a (u − τ)``, i.e. ``τ = a/(s + a) u`` (eq. 117)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import SettingError


@dataclass(frozen=True)
class ActuatorModel:
    """Low-pass actuators with bandwidth ``a`` (rad/s) and symmetric torque limits.

    Attributes
    ----------
    bandwidth : float
        a in ``a/(s + a)``; the thesis's 30 (eq. 117). ``inf`` means ideal actuators.
    torque_limits : numpy.ndarray
        Bounds applied to the command before the filter, N m.
    """

    bandwidth: float
    torque_limits: np.ndarray

    def saturate(self, command: np.ndarray) -> np.ndarray:
        """The command clipped to the torque limits."""
        limits = self.torque_limits
        return np.minimum(np.maximum(command, -limits), limits)  # np.clip's cost, a third

    def rate(self, torque: np.ndarray, command: np.ndarray) -> np.ndarray:
        """τ̇ for a (saturated) command (finite bandwidth only)."""
        return self.bandwidth * (command - torque)

    @property
    def ideal(self) -> bool:
        """Whether τ equals the (saturated) command at once."""
        return bool(np.isinf(self.bandwidth))

    def blend(self, period: float) -> float:
        """Fraction ``1 − e^{−a T}`` of the way τ moves to a constant command in ``T`` s."""
        if math.isinf(self.bandwidth):
            return 1.0
        return _blend(self.bandwidth, period)

    def advance(self, torque: np.ndarray, command: np.ndarray, period: float) -> np.ndarray:
        """Exact τ after ``period`` s of a constant command (zero-order hold)."""
        return torque + self.blend(period) * (self.saturate(command) - torque)


@functools.lru_cache(maxsize=64)
def _blend(bandwidth: float, period: float) -> float:
    """``1 − e^{−a T}`` (cached: every control step asks it of the same period)."""
    return float(1.0 - np.exp(-bandwidth * period))


THESIS_BANDWIDTH = 30.0
"""a of the thesis's actuators a/(s + a), rad/s (eq. 117): RABBIT's, the default of every robot."""


def default_actuators(biped, bandwidth: float = THESIS_BANDWIDTH) -> ActuatorModel:
    """The thesis's actuators (eq. 117) with the torque limits of ``biped`` (a StandingModel).

    Raises
    ------
    SettingError
        ``bandwidth`` is not positive (``inf`` means ideal actuators).
    """
    value = float(bandwidth)
    if not value > 0.0:
        raise SettingError(
            "actuator_bandwidth", bandwidth, "must be > 0 rad/s (inf for ideal actuators)"
        )
    return ActuatorModel(value, biped.torque_limits)
