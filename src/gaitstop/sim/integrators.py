"""Fixed-step integrators for ``ẋ = f(x, u)`` with the input held constant."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Dynamics = Callable[[np.ndarray, np.ndarray], np.ndarray]


def rk4_step(dynamics: Dynamics, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of length ``dt`` under zero-order-hold input ``u``.

    Parameters
    ----------
    dynamics : callable
        ``f(x, u) -> ẋ``.
    x : numpy.ndarray
        State at the start of the step.
    u : numpy.ndarray
        Input held over the step.
    dt : float
        Step length, s.

    Returns
    -------
    numpy.ndarray
        The state after ``dt``.
    """
    k1 = dynamics(x, u)
    k2 = dynamics(x + 0.5 * dt * k1, u)
    k3 = dynamics(x + 0.5 * dt * k2, u)
    k4 = dynamics(x + dt * k3, u)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
