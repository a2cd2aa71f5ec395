"""Constrained DDP: iLQR with state-dependent control constraints (thesis Ch. 4).

The core is DDP (eq. 39-47; the second derivatives of the dynamics enter eq.
45 when the dynamics provide them, else it is iLQR), with Levenberg-Marquardt
regularisation and a backtracking line search. The backward pass
solves, at each node, a QP on the control step:

- ``variant="box"``: Tassa-Mansard-Todorov control-limited DDP, with the box
  recomputed at every nominal state from the constraint rows
  (:mod:`gaitstop.ddp.inner_box`, the thesis's extension 1);
- ``variant="polytope"``: the exact polytope of linearised rows, solved with
  proxsuite (:mod:`gaitstop.ddp.polytope_qp`).

State constraints enter as eq. 57 rows (extension 2). The forward pass keeps
every node feasible: controls are clipped to the static box, and a node whose
rows are violated (nonlinearity) is restored by Gauss-Newton steps on the
violated rows; a step that cannot be restored is rejected by the line search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from gaitstop.ddp.box_qp import solve_box_qp
from gaitstop.ddp.constraints import (
    StateConstraint,
    control_box,
    general_constraints,
    node_rows,
    node_values,
)
from gaitstop.ddp.feedback import active_set_feedback
from gaitstop.ddp.inner_box import inner_box
from gaitstop.ddp.polytope_qp import PolytopeQP
from gaitstop.ddp.problem import ShootingProblem
from gaitstop.ddp.result import DDPResult, Status
from gaitstop.numbers import check_field_types

VARIANTS = ("box", "polytope")
NON_FINITE = "non-finite"
INFEASIBLE = "infeasible"
REGULARISATIONS = ("state", "control")


@dataclass(frozen=True)
class SolverOptions:
    """Settings of :class:`ConstrainedDDP` (Tassa's defaults where he gives one).

    Attributes
    ----------
    variant : str
        "box" (the thesis's method) or "polytope".
    second_order : bool
        Full DDP (eq. 45 with the ``V'_x · F_xx`` terms) when the dynamics
        provide ``second_derivatives``; otherwise (default) iLQR.
    max_iterations : int
    cost_tolerance : float
        Stop when an accepted step lowers J by less than this.
    gradient_tolerance : float
        Stop when the mean relative feedforward ``|k| / (|u| + 1)`` is below this.
    feasibility_tolerance : float
        Allowed violation of a constraint row in the forward pass.
    regularisation : str
        "control": ``Q_uu + μ I``; "state": μ added to V'_xx, i.e.
        ``Q_uu + μ F_uᵀF_u``, ``Q_ux + μ F_uᵀF_x`` (Tassa's default; fewer
        iterations on the pendulum, more on the car, see the benchmark).
    regularisation_initial, regularisation_factor, regularisation_min, regularisation_max : float
        Levenberg-Marquardt schedule for μ.
    line_search_steps : tuple of float
        Step lengths tried in order.
    acceptance_ratio : float
        Accept a step when actual/expected reduction exceeds this.
    restoration_steps : int
        Gauss-Newton steps allowed to restore a violated node.
    bound_feedback : bool
        Give active state-dependent rows their first-order state dependence in
        the feedback gain (:mod:`gaitstop.ddp.feedback`). False is Tassa's rule,
        no feedback along any clamped direction, as in the thesis.
    """

    variant: str = "box"
    second_order: bool = False
    max_iterations: int = 200
    cost_tolerance: float = 1e-7
    gradient_tolerance: float = 1e-4
    feasibility_tolerance: float = 1e-9
    regularisation: str = "control"
    regularisation_initial: float = 1.0
    regularisation_factor: float = 1.6
    regularisation_min: float = 1e-6
    regularisation_max: float = 1e10
    line_search_steps: tuple = tuple(10.0 ** np.linspace(0.0, -3.0, 11))
    acceptance_ratio: float = 1e-4
    restoration_steps: int = 5
    bound_feedback: bool = True

    def __post_init__(self):
        check_field_types(self)
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown DDP variant {self.variant!r}; choose from {VARIANTS}")
        if self.regularisation not in REGULARISATIONS:
            raise ValueError(
                f"unknown regularisation {self.regularisation!r}; choose from {REGULARISATIONS}"
            )


class RegularisationSchedule:
    """Tassa's Levenberg-Marquardt schedule for μ: grow fast on failure, shrink on success."""

    def __init__(self, options: SolverOptions):
        self.options = options
        self.value = options.regularisation_initial
        self.factor = 1.0

    def increase(self) -> bool:
        """Grow μ; False once it exceeds the maximum."""
        growth = self.options.regularisation_factor
        self.factor = max(self.factor * growth, growth)
        self.value = max(self.value * self.factor, self.options.regularisation_min)
        return self.value <= self.options.regularisation_max

    def decrease(self) -> None:
        """Shrink μ (to zero below the minimum)."""
        growth = self.options.regularisation_factor
        self.factor = min(self.factor / growth, 1.0 / growth)
        self.value *= self.factor
        if self.value < self.options.regularisation_min:
            self.value = 0.0


@dataclass
class _BackwardPass:
    feedforward: np.ndarray
    feedback: np.ndarray
    expected: tuple[float, float]


class ConstrainedDDP:
    """Solve a :class:`~gaitstop.ddp.problem.ShootingProblem` with constrained DDP.

    Parameters
    ----------
    problem : ShootingProblem
    options : SolverOptions, optional
    """

    def __init__(self, problem: ShootingProblem, options: SolverOptions | None = None):
        self.problem = problem
        self.options = options or SolverOptions()
        dynamics = problem.dynamics
        self.nx, self.nu = dynamics.state_dimension, dynamics.control_dimension
        self.lower, self.upper = control_box(problem.constraints, self.nu)
        self.rows = general_constraints(problem.constraints)
        self._workspaces: dict[int, PolytopeQP] = {}
        self._finite_upper, self._finite_lower = np.isfinite(self.upper), np.isfinite(self.lower)
        eye = np.eye(self.nu)
        self._bound_rows = np.vstack([eye[self._finite_upper], -eye[self._finite_lower]])
        self._bound_state_rows = np.zeros((self._bound_rows.shape[0], self.nx))
        self._second_order = self.options.second_order and hasattr(dynamics, "second_derivatives")

    # --- feasibility -----------------------------------------------------------------

    def _feasible_step(self, x: np.ndarray, u: np.ndarray):
        """Clip ``u`` to the box and restore violated rows.

        Returns ``(u, x_next, failure)`` with ``failure`` None, "non-finite" or
        "infeasible".
        """
        u = np.clip(u, self.lower, self.upper)
        x_next = self.problem.dynamics.step(x, u)
        tolerance = self.options.feasibility_tolerance
        for _ in range(self.options.restoration_steps + 1):
            if not np.all(np.isfinite(x_next)):
                return u, x_next, NON_FINITE
            if not self.rows:
                return u, x_next, None
            values = node_values(self.rows, x, u, x_next)
            if not np.all(np.isfinite(values)):
                return u, x_next, NON_FINITE
            violated = values < -tolerance
            if not violated.any():
                return u, x_next, None
            fx, fu = self.problem.dynamics.derivatives(x[None], u[None])
            _, _, cu = node_rows(self.rows, x, u, x_next, fx[0], fu[0])
            target = 10.0 * tolerance - values[violated]
            correction = np.linalg.lstsq(cu[violated], target, rcond=None)[0]
            u = np.clip(u + correction, self.lower, self.upper)
            x_next = self.problem.dynamics.step(x, u)
        return u, x_next, INFEASIBLE

    def _rollout(self, xs, us, feedforward, feedback, step):
        """Closed-loop forward pass: ``(xs, us)``, or the failure at the first bad node."""
        new_xs = np.empty_like(xs)
        new_us = np.empty_like(us)
        new_xs[0] = self.problem.x0
        for i in range(self.problem.horizon):
            u = us[i] + step * feedforward[i] + feedback[i] @ (new_xs[i] - xs[i])
            new_us[i], new_xs[i + 1], failure = self._feasible_step(new_xs[i], u)
            if failure:
                return failure
        return new_xs, new_us

    # --- backward pass ---------------------------------------------------------------

    def _workspace(self, rows: int) -> PolytopeQP:
        if rows not in self._workspaces:
            self._workspaces[rows] = PolytopeQP(self.nu, rows)
        return self._workspaces[rows]

    def _node_rows(self, x, u, x_next, fx, fu):
        """All rows ``C δu ≤ d`` at a node with their state dependence ``C_x``.

        Constraint rows first (``−c_u δu ≤ c``), then the finite static bounds.
        """
        values, cx, cu = node_rows(self.rows, x, u, x_next, fx, fu)
        C = np.concatenate((-cu, self._bound_rows))
        d = np.concatenate(
            (
                np.maximum(values, 0.0),
                (self.upper - u)[self._finite_upper],
                (u - self.lower)[self._finite_lower],
            )
        )
        C_x = np.concatenate((-cx, self._bound_state_rows))
        return C, d, C_x, values.size

    def _box_step(self, Quu, Qu, C, d, n_rows, lower, upper, warm):
        """The thesis's variant: the rows reduced to a box at the nominal, then the box QP.

        Returns ``(k, active, unit_rows)``: the constraint rows that bind on a
        clamped control, and unit rows for the clamped controls no such row explains.
        """
        a, b = inner_box(C[:n_rows], d[:n_rows], lower, upper) if n_rows else (lower, upper)
        solution = solve_box_qp(Quu, Qu, a, b, warm)
        if not solution.success:
            return None
        k = solution.x
        clamped = ~solution.free
        tight = np.abs(C[:n_rows] @ k - d[:n_rows]) <= 1e-9 * (1.0 + np.abs(d[:n_rows]))
        involved = np.zeros(self.nu, dtype=bool)
        active = np.zeros(C.shape[0], dtype=bool)
        for r in np.flatnonzero(tight):
            support = C[r] != 0.0
            if np.any(clamped & support):
                active[r] = True
                involved |= support
        return k, active, np.eye(self.nu)[clamped & ~involved]

    def _node_step(self, Quu, Qu, Qux, x, u, x_next, fx, fu, warm):
        """Constrained minimiser k and gain K of the node QP; None if it fails.

        When the unconstrained minimiser is admissible it is the answer of either
        variant, and the gain is the plain ``−Q_uu⁻¹ Q_ux``.
        """
        try:
            np.linalg.cholesky(Quu)
        except np.linalg.LinAlgError:
            return None
        solved = np.linalg.solve(Quu, np.column_stack([Qu, Qux]))
        k = -solved[:, 0]
        C, d, C_x, n_rows = self._node_rows(x, u, x_next, fx, fu)
        lower, upper = self.lower - u, self.upper - u
        admissible = np.all(C @ k <= d)
        if admissible and n_rows and self.options.variant == "box" and self.nu > 1:
            a, b = inner_box(C[:n_rows], d[:n_rows], lower, upper)
            admissible = np.all(k >= a) and np.all(k <= b)
        if admissible:
            return k, -solved[:, 1:]
        if self.options.variant == "polytope" and n_rows and self.nu > 1:
            solution = self._workspace(C.shape[0]).solve(Quu, Qu, C, d)
            if not solution.success:
                return None
            k, A, A_x = solution.x, C[solution.active], C_x[solution.active]
        else:
            step = self._box_step(Quu, Qu, C, d, n_rows, lower, upper, warm)
            if step is None:
                return None
            k, active, unit_rows = step
            A = np.vstack([C[active], unit_rows])
            A_x = np.vstack([C_x[active], np.zeros((unit_rows.shape[0], self.nx))])
        if not self.options.bound_feedback:
            A_x = np.zeros_like(A_x)
        K = active_set_feedback(Quu, Qux, A, A_x)
        return None if K is None else (k, K)

    def _backward(self, xs, us, feedforward, regularisation) -> _BackwardPass | None:
        problem = self.problem
        fx, fu = problem.dynamics.derivatives(xs[:-1], us)
        second = self._second_order and problem.dynamics.second_derivatives(xs[:-1], us)
        costs = problem.running_cost.derivatives(xs[:-1], us)
        Vx, Vxx = problem.terminal_cost.derivatives(xs[-1])
        N = problem.horizon
        new_k = np.zeros((N, self.nu))
        new_K = np.zeros((N, self.nu, self.nx))
        expected_linear = expected_quadratic = 0.0
        identity = np.eye(self.nu)
        state_regularisation = self.options.regularisation == "state"
        for i in range(N - 1, -1, -1):
            A, B = fx[i], fu[i]
            Vxx_B = Vxx @ B
            Qx = costs.lx[i] + A.T @ Vx
            Qu = costs.lu[i] + B.T @ Vx
            Qxx = costs.lxx[i] + A.T @ Vxx @ A
            Quu = costs.luu[i] + B.T @ Vxx_B
            Qux = costs.lux[i] + Vxx_B.T @ A
            if second:
                fxx, fux, fuu = second[0][i], second[1][i], second[2][i]
                Qxx = Qxx + np.tensordot(Vx, fxx, axes=1)
                Qux = Qux + np.tensordot(Vx, fux, axes=1)
                Quu = Quu + np.tensordot(Vx, fuu, axes=1)
            if state_regularisation:
                Quu_regularised = Quu + regularisation * (B.T @ B)
                Qux_regularised = Qux + regularisation * (B.T @ A)
            else:
                Quu_regularised = Quu + regularisation * identity
                Qux_regularised = Qux
            step = self._node_step(
                Quu_regularised,
                Qu,
                Qux_regularised,
                xs[i],
                us[i],
                xs[i + 1],
                A,
                B,
                feedforward[i],
            )
            if step is None:
                return None
            k, K = step
            Vx = Qx + K.T @ Quu @ k + K.T @ Qu + Qux.T @ k
            Vxx = Qxx + K.T @ Quu @ K + K.T @ Qux + Qux.T @ K
            Vxx = 0.5 * (Vxx + Vxx.T)
            new_k[i], new_K[i] = k, K
            expected_linear += k @ Qu
            expected_quadratic += 0.5 * k @ Quu @ k
        return _BackwardPass(new_k, new_K, (expected_linear, expected_quadratic))

    # --- solve -----------------------------------------------------------------------

    def _line_search(self, xs, us, cost, backward):
        """First step length whose actual/expected reduction passes: ``(xs, us, cost)`` or None."""
        linear, quadratic = backward.expected
        for step in self.options.line_search_steps:
            candidate = self._rollout(xs, us, backward.feedforward, backward.feedback, step)
            if isinstance(candidate, str):
                continue
            new_cost = self.problem.cost(*candidate)
            if not np.isfinite(new_cost):
                continue
            expected = -(step * linear + step**2 * quadratic)
            actual = cost - new_cost
            ratio = actual / expected if expected > 0.0 else np.sign(actual)
            if ratio > self.options.acceptance_ratio:
                return (*candidate, new_cost)
        return None

    def violation(self, xs: np.ndarray, us: np.ndarray) -> float:
        """Largest violation of any constraint (posed rows, bounds, original h) on a trajectory."""
        worst = 0.0
        for constraint in self.problem.constraints:
            worst = max(worst, constraint.violation(xs, us))
        for i in range(self.problem.horizon):
            values = node_values(self.rows, xs[i], us[i], xs[i + 1])
            if values.size:
                worst = max(worst, float(-np.min(values)))
        return worst

    def solve(self, initial_controls: np.ndarray) -> DDPResult:
        """Run DDP from the controls ``initial_controls`` (N, nu), made feasible node by node.

        Returns
        -------
        DDPResult
            Never raises for a numerical failure: the status says what happened.
        """
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            return self._solve(initial_controls)

    def _solve(self, initial_controls: np.ndarray) -> DDPResult:
        problem, options = self.problem, self.options
        N = problem.horizon
        us = np.array(initial_controls, dtype=float).reshape(N, self.nu)
        xs = None
        feedforward = np.zeros((N, self.nu))
        feedback = np.zeros((N, self.nu, self.nx))
        costs, times = [np.inf], []

        def finish(status: Status, iterations: int, message: str) -> DDPResult:
            trajectory = problem.rollout(us) if xs is None else xs
            return DDPResult(
                status=status,
                iterations=iterations,
                costs=costs,
                constraint_violation=self.violation(trajectory, us),
                iteration_times=times,
                xs=trajectory,
                us=us,
                feedforward=feedforward,
                feedback=feedback,
                message=message,
            )

        for constraint in problem.constraints:
            if (
                isinstance(constraint, StateConstraint)
                and np.min(constraint.function(problem.x0)) < 0
            ):
                return finish(Status.INFEASIBLE_START, 0, f"x0 violates {constraint.name}")
        start = self._rollout(np.zeros((N + 1, self.nx)), us, feedforward, feedback, 0.0)
        if start == NON_FINITE:
            return finish(Status.DIVERGED, 0, "initial rollout is not finite")
        if start == INFEASIBLE:
            return finish(
                Status.INFEASIBLE_START,
                0,
                "no feasible control at some node of the initial rollout",
            )
        xs, us = start
        cost = problem.cost(xs, us)
        costs[0] = cost
        if not np.isfinite(cost):
            return finish(Status.DIVERGED, 0, "initial rollout diverged")

        schedule = RegularisationSchedule(options)
        for iteration in range(1, options.max_iterations + 1):
            started = time.perf_counter()
            backward = self._backward(xs, us, feedforward, schedule.value)
            while backward is None:
                if not schedule.increase():
                    times.append(time.perf_counter() - started)
                    return finish(
                        Status.DIVERGED, iteration, "backward pass failed at maximal regularisation"
                    )
                backward = self._backward(xs, us, feedforward, schedule.value)
            gradient = np.mean(np.max(np.abs(backward.feedforward) / (np.abs(us) + 1.0), axis=1))
            if gradient < options.gradient_tolerance and schedule.value < 1e-5:
                feedforward, feedback = backward.feedforward, backward.feedback
                times.append(time.perf_counter() - started)
                return finish(
                    Status.CONVERGED, iteration, f"gradient {gradient:.2e} below tolerance"
                )
            accepted = self._line_search(xs, us, cost, backward)
            times.append(time.perf_counter() - started)
            if accepted is None:
                costs.append(cost)
                if not schedule.increase():
                    return finish(
                        Status.DIVERGED, iteration, "no descent step at maximal regularisation"
                    )
                continue
            xs, us, new_cost = accepted
            feedforward, feedback = backward.feedforward, backward.feedback
            improvement, cost = cost - new_cost, new_cost
            costs.append(cost)
            schedule.decrease()
            if improvement < options.cost_tolerance:
                return finish(
                    Status.CONVERGED, iteration, f"cost change {improvement:.2e} below tolerance"
                )
        return finish(Status.MAX_ITERATIONS, options.max_iterations, "iteration limit reached")
