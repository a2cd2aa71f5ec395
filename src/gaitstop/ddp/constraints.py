"""Constraints of a DDP problem, each turned into rows on the control at a node.

Every constraint is written ``c ≥ 0``. At a node with state ``x`` and control
``u`` a constraint gives its value ``c`` and its Jacobians ``c_u`` and
``c_x``; linearised, ``c + c_x δx + c_u δu ≥ 0`` (eq. 49-51: the bounds are
recomputed at every nominal state).

- :class:`ControlBounds`: ``lower ≤ u ≤ upper``.
- :class:`ControlConstraint`: ``h(x, u) ≥ 0`` (eq. 48).
- :class:`StateConstraint`: ``h(x) ≥ 0`` of relative degree one, enforced as
  eq. 57, ``∂h/∂x · (f(x, u) − x) + α h(x) ≥ 0``. In Chapter 4 ``f`` is the
  discrete map ``x_{i+1} = f(x_i, u_i)`` (eq. 40), so ``ḣ`` is read as the
  one-step change ``∂h/∂x (f(x, u) − x)`` and α is a rate per step. (Read as
  a rate per second, eq. 57 with α = 0.1 caps the pendulum's ω̇ at
  0.1 (1 − ω) and the thesis's costs cannot be approached; see the benchmark.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ControlBounds:
    """Static bounds ``lower ≤ u ≤ upper`` (entries may be infinite)."""

    lower: np.ndarray
    upper: np.ndarray

    def violation(self, xs: np.ndarray, us: np.ndarray) -> float:
        """Largest amount by which any control leaves the bounds."""
        return float(max(0.0, np.max(self.lower - us), np.max(us - self.upper)))


@dataclass(frozen=True)
class ControlConstraint:
    """``h(x, u) ≥ 0`` (eq. 48), p rows.

    Attributes
    ----------
    function : callable
        ``h(x, u) -> (p,)``.
    control_jacobian : callable
        ``∂h/∂u (x, u) -> (p, nu)``.
    state_jacobian : callable, optional
        ``∂h/∂x (x, u) -> (p, nx)``; gives the feedback on active rows its
        state dependence (omitted: treated as zero).
    name : str
    """

    function: Callable[[np.ndarray, np.ndarray], np.ndarray]
    control_jacobian: Callable[[np.ndarray, np.ndarray], np.ndarray]
    state_jacobian: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    name: str = "h(x, u)"

    def value(self, x, u, x_next):
        """c = h(x, u)."""
        return self.function(x, u)

    def evaluate(self, x, u, x_next, fx, fu):
        """``(c, c_x, c_u)`` at a node."""
        cu = np.atleast_2d(self.control_jacobian(x, u))
        if self.state_jacobian is None:
            cx = np.zeros((cu.shape[0], x.size))
        else:
            cx = np.atleast_2d(self.state_jacobian(x, u))
        return np.atleast_1d(self.function(x, u)), cx, cu

    def violation(self, xs: np.ndarray, us: np.ndarray) -> float:
        """Largest ``−h`` over the nodes (0 if all hold)."""
        return float(max(0.0, max(-np.min(self.function(x, u)) for x, u in zip(xs[:-1], us))))


@dataclass(frozen=True)
class StateConstraint:
    """``h(x) ≥ 0`` of relative degree one, through eq. 57 with per-step rate ``alpha``.

    Attributes
    ----------
    function : callable
        ``h(x) -> (p,)``.
    state_jacobian : callable
        ``∂h/∂x (x) -> (p, nx)``.
    alpha : float or numpy.ndarray
        α > 0 per row (eq. 56).
    state_hessian : callable, optional
        ``∂²h/∂x² (x) -> (p, nx, nx)`` for the exact ``c_x`` (omitted: zero).
    name : str
    """

    function: Callable[[np.ndarray], np.ndarray]
    state_jacobian: Callable[[np.ndarray], np.ndarray]
    alpha: float | np.ndarray
    state_hessian: Callable[[np.ndarray], np.ndarray] | None = None
    name: str = "h(x)"

    def value(self, x, u, x_next):
        """c = ∂h/∂x (f(x, u) − x) + α h(x) (eq. 57)."""
        return self.state_jacobian(x) @ (x_next - x) + self.alpha * self.function(x)

    def evaluate(self, x, u, x_next, fx, fu):
        """``(c, c_x, c_u)`` of eq. 57 at a node (one evaluation of ∂h/∂x)."""
        gradient = np.atleast_2d(self.state_jacobian(x))
        h = np.atleast_1d(self.function(x))
        alpha = np.atleast_1d(self.alpha)
        value = gradient @ (x_next - x) + alpha * h
        cx = gradient @ fx - gradient + alpha[:, None] * gradient
        if self.state_hessian is not None:
            cx = cx + np.einsum("pij,i->pj", self.state_hessian(x), x_next - x)
        return value, cx, gradient @ fu

    def violation(self, xs: np.ndarray, us: np.ndarray) -> float:
        """Largest ``−h(x_i)`` over the states (0 if all hold)."""
        return float(max(0.0, max(-np.min(self.function(x)) for x in xs)))


def general_constraints(constraints) -> list:
    """The constraints other than :class:`ControlBounds`."""
    return [c for c in constraints if not isinstance(c, ControlBounds)]


def node_values(constraints, x, u, x_next) -> np.ndarray:
    """Stacked ``c`` of the given (non-box) constraints at one node."""
    if not constraints:
        return np.zeros(0)
    return np.concatenate([np.atleast_1d(c.value(x, u, x_next)) for c in constraints])


def node_rows(constraints, x, u, x_next, fx, fu) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stacked ``(c, c_x, c_u)`` of the given (non-box) constraints at one node."""
    if not constraints:
        return np.zeros(0), np.zeros((0, x.size)), np.zeros((0, u.size))
    if len(constraints) == 1:
        return constraints[0].evaluate(x, u, x_next, fx, fu)
    triples = [c.evaluate(x, u, x_next, fx, fu) for c in constraints]
    return (
        np.concatenate([t[0] for t in triples]),
        np.vstack([t[1] for t in triples]),
        np.vstack([t[2] for t in triples]),
    )


def control_box(constraints, control_dimension: int) -> tuple[np.ndarray, np.ndarray]:
    """The intersection of all :class:`ControlBounds` (±inf where none)."""
    lower = -np.inf * np.ones(control_dimension)
    upper = np.inf * np.ones(control_dimension)
    for constraint in constraints:
        if isinstance(constraint, ControlBounds):
            lower = np.maximum(lower, constraint.lower)
            upper = np.minimum(upper, constraint.upper)
    return lower, upper
