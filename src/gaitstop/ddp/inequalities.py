"""Inequality constraints of a :class:`~gaitstop.ddp.Problem`, written in CasADi.

- :class:`StateInequality`: ``h(x) ≥ 0`` of relative degree one, held
  through eq. 57 with a per-step rate α (see :mod:`gaitstop.ddp.constraints`).
- :class:`ControlInequality`: ``g(x, u) ≥ 0`` (eq. 48).
- :class:`RelaxedBarrier`: how the compiled iLQR takes such rows instead, as
  the cost ``ρ Σ β(c_j)`` (:func:`~gaitstop.ddp.casadi_problem.relaxed_barrier`).

Each turns into the Python solver's constraint object with derivatives from
CasADi, and gives the rows ``c(x, u) ≥ 0`` it stands for at a node.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.ddp.casadi_models import Pointwise
from gaitstop.ddp.constraints import ControlConstraint, StateConstraint
from gaitstop.errors import SettingError


@dataclass(frozen=True)
class StateInequality:
    """``h(x) ≥ 0`` through eq. 57: ``∂h/∂x (F(x, u) − x) + α h(x) ≥ 0`` at every node.

    Attributes
    ----------
    expression : casadi.SX
        h, a column of p rows in the problem's state symbols only.
    alpha : float
        α > 0, a rate per step (the same for every row).
    name : str
    """

    expression: ca.SX
    alpha: float
    name: str = "h(x)"

    def constraint(self, state: ca.SX) -> StateConstraint:
        """The Python solver's :class:`~gaitstop.ddp.constraints.StateConstraint`."""
        h = self.expression
        p, n = h.numel(), state.numel()
        value = Pointwise("h", [state], [h])
        jacobian = Pointwise("h_x", [state], [ca.jacobian(h, state)])
        hessians = ca.vertcat(*[ca.hessian(h[j], state)[0] for j in range(p)])
        hessian = Pointwise("h_xx", [state], [hessians])
        return StateConstraint(
            function=lambda x: value(x)[0],
            state_jacobian=lambda x: jacobian(x)[0].reshape(p, n),
            alpha=float(self.alpha),
            state_hessian=lambda x: hessian(x)[0].reshape(p, n, n),
            name=self.name,
        )

    def rows(self, state: ca.SX, next_state: ca.SX) -> ca.SX:
        """Eq. 57's rows ``∂h/∂x (F(x, u) − x) + α h(x)`` in x and u."""
        h = self.expression
        return ca.mtimes(ca.jacobian(h, state), next_state - state) + self.alpha * h


@dataclass(frozen=True)
class ControlInequality:
    """``g(x, u) ≥ 0`` (eq. 48), rows that depend on the control.

    Attributes
    ----------
    expression : casadi.SX
        g, a column in the problem's state and control symbols.
    name : str
    """

    expression: ca.SX
    name: str = "g(x, u)"

    def constraint(self, state: ca.SX, control: ca.SX) -> ControlConstraint:
        """The Python solver's :class:`~gaitstop.ddp.constraints.ControlConstraint`."""
        g = self.expression
        p, nx, nu = g.numel(), state.numel(), control.numel()
        value = Pointwise("g", [state, control], [g])
        control_jacobian = Pointwise("g_u", [state, control], [ca.jacobian(g, control)])
        state_jacobian = Pointwise("g_x", [state, control], [ca.jacobian(g, state)])
        return ControlConstraint(
            function=lambda x, u: value(x, u)[0],
            control_jacobian=lambda x, u: control_jacobian(x, u)[0].reshape(p, nu),
            state_jacobian=lambda x, u: state_jacobian(x, u)[0].reshape(p, nx),
            name=self.name,
        )

    def rows(self, state: ca.SX, next_state: ca.SX) -> ca.SX:
        """The rows g(x, u) themselves."""
        return self.expression


@dataclass(frozen=True)
class RelaxedBarrier:
    """Rows ``c ≥ 0`` as the running cost ``ρ Σ_j β(c_j)`` (Feller and Ebenbauer).

    ``β`` is ``−ln c`` above the relaxation δ and its quadratic continuation
    below, so the cost stays finite where a row is violated: the rows are
    kept approximately, not exactly, and the optimum moves by the barrier's
    pull (smaller ρ, smaller pull; smaller δ, a stiffer wall).

    Attributes
    ----------
    weight : float
        ρ > 0.
    relaxation : float
        δ > 0.
    """

    weight: float = 1e-3
    relaxation: float = 1e-2

    def __post_init__(self):
        for name in ("weight", "relaxation"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise SettingError(name, value, "a positive, finite number")
