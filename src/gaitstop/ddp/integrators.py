"""Discrete dynamics ``x⁺ = F(x, u)`` from a continuous field ``ẋ = f(x, u)``.

One step of length h with the control held (zero-order hold):

- ``"euler"``: ``x⁺ = x + h f(x, u)``;
- ``"rk4"``: the classical fourth-order Runge-Kutta step.
"""

from __future__ import annotations

import casadi as ca

INTEGRATORS = ("euler", "rk4")


def discretise(
    state_derivative: ca.SX, state: ca.SX, control: ca.SX, time_step: float, integrator: str
) -> ca.SX:
    """``F(x, u)`` of one step of ``integrator`` on ``ẋ = state_derivative(x, u)``.

    Parameters
    ----------
    state_derivative : casadi.SX
        f, a column of the state's size, in ``state`` and ``control``.
    state, control : casadi.SX
        The symbols x and u.
    time_step : float
        h, s.
    integrator : str
        One of :data:`INTEGRATORS`.

    Returns
    -------
    casadi.SX
        x⁺ in the same symbols.

    Raises
    ------
    ValueError
        An integrator not in :data:`INTEGRATORS` (the caller names it).
    """
    h = float(time_step)
    if integrator == "euler":
        return state + h * state_derivative
    if integrator != "rk4":
        raise ValueError(f"unknown integrator {integrator!r}; choose from {INTEGRATORS}")
    field = ca.Function("field", [state, control], [state_derivative])
    k1 = field(state, control)
    k2 = field(state + h / 2 * k1, control)
    k3 = field(state + h / 2 * k2, control)
    k4 = field(state + h * k3, control)
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
