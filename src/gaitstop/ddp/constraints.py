"""Constraints of a DDP problem, each turned into rows on the control at a node.

Every constraint is written ``c ≥ 0``. At a node with state ``x`` and control
``u`` a constraint gives its value ``c`` and its Jacobians ``c_u`` and
``c_x``; linearised, ``c + c_x δx + c_u δu ≥ 0`` (eq. 49-51: the bounds are
recomputed at every nominal state).

- :class:`ControlBounds`: ``lower ≤ u ≤ upper``.
- :class:`ControlConstraint`: ``h(x, u) ≥ 0`` (eq. 48).
- :class:`StateConstraint`: ``h(x) ≥ 0`` of relative degree one, enforced as
  eq. 56-57, ``ḣ(x) + α h(x) ≥ 0`` with ``ḣ = ∂h/∂x f(x, u)``. In Chapter 4
  ``f`` is the discrete map ``x_{i+1} = f(x_i, u_i)`` (eq. 40), so ``ḣ`` and
  α need a reading in discrete time; :data:`ALPHA_READINGS` lists the ones
  implemented (the default, ``"per_step"``: ``ḣ`` the one-step change
  ``∂h/∂x (f(x, u) − x)``, α a rate per step).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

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


ALPHA_READINGS = ("per_step", "per_second", "difference", "normalised")
"""The readings of eq. 57 in discrete time (:class:`StateConstraint`)."""


@dataclass(frozen=True)
class StateConstraint:
    """``h(x) ≥ 0`` of relative degree one, through eq. 57 with rate ``alpha``.

    With ``Δx = f(x, u) − x`` and ``∇h = ∂h/∂x (x)``, the row ``c ≥ 0`` is, by
    ``reading``:

    - ``"per_step"`` (default): ``∇h Δx + α h(x)``: ``ḣ`` is the linearised
      one-step change and α a rate per step, the plain discretisation of eq.
      56. It stays the default because no other reading matches the thesis
      better (``scripts/results/bench_ddp.md``): ``"per_second"`` cannot
      approach the thesis's pendulum cost (J 25.6 against its 10.11);
      ``"difference"`` and ``"normalised"`` equal it on the pendulum's linear
      h and lower the cars' best known J by 0.2-6 %, leaving the thesis's
      three-obstacle 0.0761 out of reach (their best known is twice it).
    - ``"per_second"``: ``∇h Δx + α Δt h(x)``: α a rate per second of the
      continuous eq. 56, ``ḣ`` approximated by ``Δx / Δt``. Its rows are the
      per-step ones with α·Δt < α, a smaller feasible set: its optimum costs
      at least as much.
    - ``"difference"``: ``h(f(x, u)) − (1 − α) h(x)``: ``ḣ`` the exact
      one-step change, the discrete-time control barrier function. For a
      convex h it contains the per-step set (``h(x⁺) ≥ h(x) + ∇h Δx``); the
      same decay bound holds; α = 1 is the hard constraint ``h(x⁺) ≥ 0``.
    - ``"normalised"``: the per-step row on ``g = h / ‖∇h‖`` (row by row),
      α taken from the constraint's gradient: the rate acts on the
      first-order distance to the boundary, so that α no longer depends on
      how h is scaled away from it. For a circle of radius r,
      ``g = (d² − r²) / 2d``: it lets the distance d shrink up to
      ``2d² / (d² + r²)`` times faster than the per-step row, the same on the
      boundary. ``c_x`` is exact for h at most quadratic (the thesis's
      constraints): the third derivatives of h are taken as zero.

    Attributes
    ----------
    function : callable
        ``h(x) -> (p,)``.
    state_jacobian : callable
        ``∂h/∂x (x) -> (p, nx)``.
    alpha : float or numpy.ndarray
        α > 0 per row (eq. 56), per step, or per second under ``"per_second"``.
    state_hessian : callable, optional
        ``∂²h/∂x² (x) -> (p, nx, nx)`` for the exact ``c_x`` (omitted: zero).
    name : str
    reading : str
        One of :data:`ALPHA_READINGS`.
    time_step : float, optional
        Δt of the dynamics, s; needed by ``"per_second"`` only.

    Raises
    ------
    ValueError
        For an unknown ``reading``, or ``"per_second"`` without ``time_step``.
    """

    function: Callable[[np.ndarray], np.ndarray]
    state_jacobian: Callable[[np.ndarray], np.ndarray]
    alpha: float | np.ndarray
    state_hessian: Callable[[np.ndarray], np.ndarray] | None = None
    name: str = "h(x)"
    reading: str = "per_step"
    time_step: float | None = None
    rate: np.ndarray = field(init=False, repr=False, compare=False)
    """α per step, per row: α, or α·Δt under ``"per_second"``."""

    def __post_init__(self):
        if self.reading not in ALPHA_READINGS:
            raise ValueError(
                f"unknown reading {self.reading!r} of eq. 57; choose from {ALPHA_READINGS}"
            )
        if self.reading == "per_second" and self.time_step is None:
            raise ValueError("the per-second reading of α needs the time step")
        alpha = np.atleast_1d(np.asarray(self.alpha, dtype=float))
        scale = self.time_step if self.reading == "per_second" else 1.0
        object.__setattr__(self, "rate", alpha * scale)

    def value(self, x, u, x_next):
        """The row c of eq. 57 under :attr:`reading`."""
        if self.reading == "difference":
            return self.function(x_next) - (1.0 - self.rate) * self.function(x)
        gradient, h = self._barrier(x)
        return gradient @ (x_next - x) + self.rate * h

    def evaluate(self, x, u, x_next, fx, fu):
        """``(c, c_x, c_u)`` of eq. 57 at a node, under :attr:`reading`."""
        rate = self.rate
        if self.reading == "difference":
            gradient, gradient_next = (
                np.atleast_2d(self.state_jacobian(x)),
                np.atleast_2d(self.state_jacobian(x_next)),
            )
            value = np.atleast_1d(self.function(x_next)) - (1.0 - rate) * np.atleast_1d(
                self.function(x)
            )
            cx = gradient_next @ fx - (1.0 - rate)[:, None] * gradient
            return value, cx, gradient_next @ fu
        step = x_next - x
        gradient, h = self._barrier(x)
        value = gradient @ step + rate * h
        cx = gradient @ fx - gradient + rate[:, None] * gradient
        curvature = self._barrier_hessian(x)
        if curvature is not None:
            cx = cx + np.einsum("pij,i->pj", curvature, step)
        return value, cx, gradient @ fu

    def _hessian(self, x) -> np.ndarray | None:
        return None if self.state_hessian is None else np.asarray(self.state_hessian(x))

    def _barrier(self, x) -> tuple[np.ndarray, np.ndarray]:
        """The function the rate acts on and its gradient: ``(∇h, h)``, or ``(∇g, g)``."""
        gradient = np.atleast_2d(self.state_jacobian(x))
        h = np.atleast_1d(self.function(x))
        if self.reading != "normalised":
            return gradient, h
        norm = np.linalg.norm(gradient, axis=1)
        hessian = self._hessian(x)
        g_gradient = gradient / norm[:, None]
        if hessian is not None:
            curved = np.einsum("pij,pj->pi", hessian, gradient)
            g_gradient = g_gradient - (h / norm**3)[:, None] * curved
        return g_gradient, h / norm

    def _barrier_hessian(self, x) -> np.ndarray | None:
        """``∂²h/∂x²``, or ``∂²g/∂x²`` (h's third derivatives taken as zero); None if unknown."""
        hessian = self._hessian(x)
        if hessian is None or self.reading != "normalised":
            return hessian
        gradient = np.atleast_2d(self.state_jacobian(x))
        h = np.atleast_1d(self.function(x))
        norm = np.linalg.norm(gradient, axis=1)
        curved = np.einsum("pij,pj->pi", hessian, gradient)
        outer = np.einsum("pi,pj->pij", gradient, curved)
        return (
            hessian / norm[:, None, None]
            - (outer + outer.transpose(0, 2, 1)) / norm[:, None, None] ** 3
            - (h / norm**3)[:, None, None] * np.einsum("pij,pjk->pik", hessian, hessian)
            + (3.0 * h / norm**5)[:, None, None] * np.einsum("pi,pj->pij", curved, curved)
        )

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
