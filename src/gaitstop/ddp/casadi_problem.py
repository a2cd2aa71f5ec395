"""An optimal control problem written in CasADi, for the compiled iLQR.

The same problem as :class:`~gaitstop.ddp.problem.ShootingProblem` (discrete
dynamics, running and terminal costs with their derivatives), given as
symbolic expressions so that a whole iLQR iteration can be generated as C
(:mod:`gaitstop.ddp.compiled_ilqr`). :meth:`CasadiProblem.shooting_problem`
turns it back into the Python solver's form, which is how the compiled solver
is tested against the reference iterate by iterate.

Costs are given with their gradient and a positive semi-definite Hessian
model, so Gauss-Newton costs (:func:`gauss_newton_cost`) cost one Jacobian per
node: least-squares residuals ``½ Σ w_j r_j²`` plus relaxed log barriers
``ρ Σ β(c_j)`` on rows ``c_j ≥ 0`` (:func:`relaxed_barrier`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.ddp.constraints import ControlBounds
from gaitstop.ddp.problem import CostDerivatives, ShootingProblem


def relaxed_barrier(c: ca.SX, relaxation: float) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``β(c)``, ``β'(c)``, ``β''(c)`` of the relaxed log barrier (Feller and Ebenbauer).

    ``β(c) = −ln c`` for ``c ≥ δ``; below δ the quadratic that continues it with
    equal value, slope and curvature, ``½ (((c − 2δ)/δ)² − 1) − ln δ``, so the
    cost stays finite (and its Hessian positive) where a row is violated.
    """
    delta = float(relaxation)
    inside = c >= delta
    outside = 0.5 * (((c - 2 * delta) / delta) ** 2 - 1) - np.log(delta)
    value = ca.if_else(inside, -ca.log(ca.fmax(c, delta)), outside)
    slope = ca.if_else(inside, -1.0 / ca.fmax(c, delta), (c - 2 * delta) / delta**2)
    curvature = ca.if_else(inside, 1.0 / ca.fmax(c, delta) ** 2, 1.0 / delta**2)
    return value, slope, curvature


def banded_barrier(c: ca.SX, relaxation: float, band: np.ndarray) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The relaxed barrier less its second-order expansion at ``b``, and 0 above ``b``.

    ``β_b(c) = β(c) − β(b) − β'(b) (c − b) − ½ β''(b) (c − b)²`` for ``c < b``
    and 0 for ``c ≥ b``: twice continuously differentiable, convex (β'' does
    not increase), its slope β's less at most 2/b, and with no value,
    slope or curvature wherever a row keeps ``b`` of room. With ``b`` the
    rows' values at the target the barrier leaves the regulator there to the
    quadratic cost alone. ``b`` must be above δ: at or below it β is
    quadratic on (−∞, b] and β_b vanishes everywhere.
    """
    b = ca.DM(np.asarray(band, float))
    value, slope, curvature = relaxed_barrier(c, relaxation)
    at_band = relaxed_barrier(b, relaxation)
    step = c - b
    below = c < b
    return (
        ca.if_else(below, value - at_band[0] - at_band[1] * step - 0.5 * at_band[2] * step**2, 0),
        ca.if_else(below, slope - at_band[1] - at_band[2] * step, 0),
        ca.if_else(below, curvature - at_band[2], 0),
    )


def barrier_cost(
    variables: list[ca.SX],
    rows: ca.SX,
    weight: float,
    relaxation: float,
    centre: np.ndarray | None = None,
    banded: bool = False,
) -> tuple[ca.SX, list[ca.SX], list[list[ca.SX]]]:
    """``ρ Σ β(c_j)`` with its gradient and Gauss-Newton Hessian (see :func:`gauss_newton_cost`).

    With ``banded`` (and ``centre``) a row whose value at the target is above
    2δ takes :func:`banded_barrier` at that value instead of the recentred
    barrier; the others stay recentred.
    """
    value, slope, curvature = relaxed_barrier(rows, relaxation)
    if centre is not None:
        centre = np.asarray(centre, float)
        _, centre_slope, _ = relaxed_barrier(ca.DM(centre), relaxation)
        value = value - centre_slope * rows
        slope = slope - centre_slope
        if banded:
            band = np.maximum(centre, 2.0 * relaxation)
            banded_terms = banded_barrier(rows, relaxation, band)
            room = ca.DM((centre > 2.0 * relaxation).astype(float))
            value, slope, curvature = (
                room * b + (1 - room) * r for b, r in zip(banded_terms, (value, slope, curvature))
            )
    jacobians = [ca.jacobian(rows, v) for v in variables]
    gradient = [weight * ca.mtimes(Ja.T, slope) for Ja in jacobians]
    hessian = [
        [weight * ca.mtimes(Ja.T, ca.mtimes(ca.diag(curvature), Jb)) for Jb in jacobians]
        for Ja in jacobians
    ]
    return weight * ca.sum1(value), gradient, hessian


def gauss_newton_cost(
    variables: list[ca.SX],
    residuals: ca.SX,
    weights: np.ndarray,
    rows: ca.SX | None = None,
    barrier_weight: float = 0.0,
    relaxation: float = 1.0,
    centre: np.ndarray | None = None,
    banded: bool = False,
) -> tuple[ca.SX, list[ca.SX], list[list[ca.SX]]]:
    """``½ Σ w_j r_j² + ρ Σ β(c_j)`` with its gradient and Gauss-Newton Hessian.

    With ``centre`` (the rows' values at the target) each barrier is
    recentred, ``β(c) − β'(c°) c``, so that it has no gradient at the target
    and does not move the optimum away from it (Feller and Ebenbauer's
    gradient recentring).

    Parameters
    ----------
    variables : list of casadi.SX
        The arguments the derivatives are taken with respect to (``[z, u]`` or ``[z]``).
    residuals : casadi.SX
        r, a column.
    weights : numpy.ndarray
        w ≥ 0, one per residual.
    rows : casadi.SX, optional
        c, the rows that should stay ≥ 0.
    barrier_weight : float
        ρ.
    relaxation : float
        δ of :func:`relaxed_barrier`.
    centre : numpy.ndarray, optional
        c° for recentring.
    banded : bool
        Band the rows with room at the target instead (:func:`barrier_cost`).

    Returns
    -------
    cost : casadi.SX
    gradient : list of casadi.SX
        One column per variable.
    hessian : list of list of casadi.SX
        Blocks ``H[a][b] = Σ w_j ∇_a r_j ∇_b r_jᵀ + ρ Σ β''(c_j) ∇_a c_j ∇_b c_jᵀ``.
    """
    weights = ca.DM(np.asarray(weights, dtype=float))
    cost = 0.5 * ca.sum1(weights * residuals**2)
    jacobians = [ca.jacobian(residuals, v) for v in variables]
    gradient = [ca.mtimes(J.T, weights * residuals) for J in jacobians]
    hessian = [
        [ca.mtimes(Ja.T, ca.mtimes(ca.diag(weights), Jb)) for Jb in jacobians] for Ja in jacobians
    ]
    cost = (cost, gradient, hessian)
    if rows is not None and rows.numel() and barrier_weight > 0.0:
        cost = with_barrier(cost, variables, rows, barrier_weight, relaxation, centre, banded)
    return cost


def with_barrier(
    cost: tuple,
    variables: list[ca.SX],
    rows: ca.SX,
    weight: float,
    relaxation: float,
    centre: np.ndarray | None = None,
    banded: bool = False,
) -> tuple:
    """A :func:`gauss_newton_cost` result plus ``ρ Σ β(c_j)`` of further rows (their own ρ, δ)."""
    return with_terms(cost, barrier_cost(variables, rows, weight, relaxation, centre, banded))


def multiplier_cost(
    variables: list[ca.SX], rows: ca.SX, multipliers: ca.SX, penalty: float
) -> tuple[ca.SX, list[ca.SX], list[list[ca.SX]]]:
    """The augmented Lagrangian's term ``Σ ψ(c_j, λ_j)`` of rows ``c_j ≥ 0``, with derivatives.

    ``ψ(c, λ) = (max(0, λ − ρ c)² − λ²) / (2ρ)`` (Powell-Hestenes-Rockafellar):
    its slope in c is ``−max(0, λ − ρ c)``, so a row that a multiplier λ ≥ 0
    holds is priced by λ at c = 0 and the minimiser keeps it exactly once λ has
    converged; a row far inside (ρ c > λ) costs nothing. The multipliers are
    parameters, updated between iterations by :func:`updated_multipliers`.
    The Hessian is the Gauss-Newton one, ``ρ ∇c ∇cᵀ`` on the rows held.
    """
    held = ca.fmax(0.0, multipliers - penalty * rows)
    active = ca.if_else(held > 0.0, 1.0, 0.0)
    jacobians = [ca.jacobian(rows, v) for v in variables]
    gradient = [-ca.mtimes(J.T, held) for J in jacobians]
    hessian = [
        [penalty * ca.mtimes(Ja.T, ca.mtimes(ca.diag(active), Jb)) for Jb in jacobians]
        for Ja in jacobians
    ]
    return ca.sum1(held**2 - multipliers**2) / (2.0 * penalty), gradient, hessian


def updated_multipliers(
    multipliers: np.ndarray, rows: np.ndarray, penalty: float, ceiling: float
) -> np.ndarray:
    """The first-order update ``λ ← min(max(0, λ − ρ c), λ_max)`` of :func:`multiplier_cost`.

    The ceiling keeps a row no plan can keep (one the current state already
    breaks) from growing a multiplier without bound.
    """
    return np.clip(multipliers - penalty * rows, 0.0, ceiling)


def with_terms(cost: tuple, term: tuple) -> tuple:
    """The sum of two :func:`gauss_newton_cost`-like results in the same variables."""
    value, gradient, hessian = cost
    extra, extra_gradient, extra_hessian = term
    return (
        value + extra,
        [g + e for g, e in zip(gradient, extra_gradient)],
        [[h + e for h, e in zip(row, extra_row)] for row, extra_row in zip(hessian, extra_hessian)],
    )


def scaled_cost(cost: tuple, factor: ca.SX | float) -> tuple:
    """A :func:`gauss_newton_cost` result with cost, gradient and Hessian times ``factor``."""
    value, gradient, hessian = cost
    return (
        factor * value,
        [factor * g for g in gradient],
        [[factor * block for block in row] for row in hessian],
    )


@dataclass
class CasadiProblem:
    """Discrete dynamics and costs as CasADi functions, N intervals.

    Parameters
    ----------
    state, control : casadi.SX
        Symbols z (nz) and u (nu).
    next_state : casadi.SX
        ``F(z, u)``.
    running : tuple
        ``(L, [L_z, L_u], [[L_zz, L_zu], [L_uz, L_uu]])`` in z and u, as
        returned by :func:`gauss_newton_cost` with ``variables=[z, u]``.
    terminal : tuple
        ``(Φ, [Φ_z], [[Φ_zz]])`` in z.
    horizon : int
        N.
    lower, upper : numpy.ndarray
        Bounds on u applied in every rollout (may be infinite).
    parameters : casadi.SX, optional
        Symbols every expression may depend on (a target, weights); values are
        passed with each iteration.
    time_step : float
        Interval length, s (for information).
    """

    state: ca.SX
    control: ca.SX
    next_state: ca.SX
    running: tuple
    terminal: tuple
    horizon: int
    lower: np.ndarray
    upper: np.ndarray
    parameters: ca.SX | None = None
    time_step: float = 1.0

    def __post_init__(self):
        if self.horizon < 1:
            raise ValueError(f"the horizon must be at least 1 interval, got {self.horizon}")
        z, u = self.state, self.control
        p = self.parameters if self.parameters is not None else ca.SX.sym("p", 0)
        self.parameters = p
        self.nz, self.nu, self.np = z.numel(), u.numel(), p.numel()
        cost, (lz, lu), ((lzz, lzu), (_, luu)) = self.running
        phi, (phiz,), ((phizz,),) = self.terminal
        self.step = ca.Function("step", [z, u, p], [self.next_state])
        self.running_cost = ca.Function("running_cost", [z, u, p], [cost])
        self.terminal_cost = ca.Function("terminal_cost", [z, p], [phi])
        self.node = ca.Function(
            "node",
            [z, u, p],
            [
                self.next_state,
                ca.jacobian(self.next_state, z),
                ca.jacobian(self.next_state, u),
                cost,
                lz,
                lu,
                lzz,
                luu,
                lzu.T,
            ],
        )
        self.terminal_node = ca.Function("terminal_node", [z, p], [phi, phiz, phizz])

    def shooting_problem(
        self, x0: np.ndarray, parameters: np.ndarray | None = None
    ) -> ShootingProblem:
        """The same problem for the Python reference :class:`~gaitstop.ddp.ConstrainedDDP`."""
        p = np.zeros(0) if parameters is None else np.asarray(parameters, dtype=float)
        problem = self
        bounds = ()
        if np.any(np.isfinite(self.lower)) or np.any(np.isfinite(self.upper)):
            bounds = (ControlBounds(np.asarray(self.lower, float), np.asarray(self.upper, float)),)

        class _Dynamics:
            state_dimension, control_dimension, time_step = (
                problem.nz,
                problem.nu,
                problem.time_step,
            )

            def step(self, z, u):
                return np.array(problem.step(z, u, p)).ravel()

            def derivatives(self, zs, us):
                nodes = [problem.node(z, u, p) for z, u in zip(zs, us)]
                return np.array([np.array(n[1]) for n in nodes]), np.array(
                    [np.array(n[2]) for n in nodes]
                )

        class _Running:
            def value(self, z, u):
                return float(problem.running_cost(z, u, p))

            def derivatives(self, zs, us):
                nodes = [problem.node(z, u, p) for z, u in zip(zs, us)]

                def stack(k, flat=False):
                    arrays = [np.array(n[k]) for n in nodes]
                    return np.array([a.ravel() for a in arrays]) if flat else np.array(arrays)

                return CostDerivatives(stack(4, True), stack(5, True), stack(6), stack(7), stack(8))

        class _Terminal:
            def value(self, z):
                return float(problem.terminal_cost(z, p))

            def derivatives(self, z):
                _, gradient, hessian = problem.terminal_node(z, p)
                return np.array(gradient).ravel(), np.array(hessian)

        return ShootingProblem(
            _Dynamics(),
            _Running(),
            _Terminal(),
            np.asarray(x0, float),
            self.horizon,
            bounds,
            "casadi",
        )
