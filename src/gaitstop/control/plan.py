"""A verified plan to x*: the trajectory the oracle found and the MPC or the tracker follows.

The plan is a value shared by its producers (:mod:`gaitstop.oracle`, the
standing plan of :mod:`gaitstop.termination`) and its users (the MPC's start,
:class:`~gaitstop.oracle.tracking.PlanTracker`), so neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Plan:
    """A trajectory to x*, sampled at the control period, whose tracking was verified.

    The samples interpolate the collocation solution: states and torques by
    the cubic Hermite interpolant of Hermite–Simpson (node values and rates),
    commands linear over each interval, taken at the middle of each period.

    Attributes
    ----------
    times : numpy.ndarray
        (K + 1,), s, from 0 to the horizon.
    states : numpy.ndarray
        (K + 1, 2n): x = (q, q̇).
    torques : numpy.ndarray
        (K + 1, n − 1): planned actual joint torques τ, N m.
    commands : numpy.ndarray
        (K + 1, n − 1): commands u, held over each period, N m (the last one
        is the holding torque u*).
    grf : numpy.ndarray
        (K + 1, 2): (F_T, F_N) from ``biped.grf`` at the samples, N.
    period : float
        The control period the samples are spaced by, s.
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    commands: np.ndarray
    grf: np.ndarray
    period: float

    def __repr__(self) -> str:
        return f"<Plan {self.horizon_time:.3f} s, {self.times.size} samples of {self.period} s>"

    @property
    def horizon_time(self) -> float:
        """T, s."""
        return float(self.times[-1])


class PlanLibrary(Protocol):
    """Plans computed ahead, looked up by state (``gaitstop.oracle.library.RecoveryLibrary``)."""

    def nearest(self, x0: np.ndarray) -> tuple[Plan | None, float]:
        """The plan whose start is nearest ``x0`` and its distance (None, ∞ if there is none)."""
