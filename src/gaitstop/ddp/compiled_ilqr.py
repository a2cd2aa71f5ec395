"""A compiled iLQR: one whole DDP iteration generated as C.

Why this route. The Python DDP spends ~93 % of a K_D solve in its own loop,
not in Pinocchio, so only a compiled solver loop helps. crocoddyl and
mim-solvers were measured fast, but the wheels that are right on the planar
chain (pin 3.9 + crocoddyl 3.2.0) cannot run gaitstop's Pinocchio-4 plant,
and the ones that can (crocoddyl 3.2.1 + pin 4.1.0) compute a wrong q̈ with
armature and crash in their contact model. So the iteration is written once
in CasADi and generated as C: the derivatives at every node (``map``), the
backward Riccati pass with Levenberg-Marquardt regularisation and a Cholesky
factorisation of each ``Q_uu`` written out symbolically, and the
closed-loop forward pass for every line-search step (``map`` over the
steps). One call of the compiled function is one iteration; the schedule
of the regularisation, the acceptance test and the stopping rules stay in
Python and are the reference solver's (:class:`~gaitstop.ddp.ConstrainedDDP`),
so on a problem without active bounds the two produce the same iterates
(tested). Constraints enter as costs (relaxed barriers, see
:func:`~gaitstop.ddp.casadi_problem.gauss_newton_cost`); control bounds are
applied by clipping in every rollout.

An iteration starts from a reference ``(xs, us, K)``: the nominal trajectory
is the closed-loop rollout ``u_i = clip(us_i + K_i (x_i − xs_i))`` from the
given ``x0``. When ``xs`` is itself that rollout (as inside a solve) the
nominal is ``xs``; in a receding horizon the shifted previous plan and its
gains give the warm start from the newly measured state.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.codegen import BufferedFunction, compile_function
from gaitstop.ddp.casadi_problem import CasadiProblem
from gaitstop.ddp.result import DDPResult, Status
from gaitstop.ddp.solver import RegularisationSchedule, SolverOptions

OPTIMISATION_FLAGS = ("-O2", "-shared", "-fPIC")
"""The iteration is called every planning period, so it is built optimised."""
PIVOT_FLOOR = 1e-300


def _cholesky_solve(matrix: ca.SX, right: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``matrix⁻¹ right`` by a Cholesky factorisation written out, and the smallest pivot."""
    m = matrix.shape[0]
    lower = [[ca.SX(0.0) for _ in range(m)] for _ in range(m)]
    pivots = []
    for j in range(m):
        pivot = matrix[j, j] - sum((lower[j][k] ** 2 for k in range(j)), ca.SX(0.0))
        pivots.append(pivot)
        diagonal = ca.sqrt(ca.fmax(pivot, PIVOT_FLOOR))
        lower[j][j] = diagonal
        for i in range(j + 1, m):
            lower[i][j] = (
                matrix[i, j] - sum((lower[i][k] * lower[j][k] for k in range(j)), ca.SX(0.0))
            ) / diagonal
    columns = right.shape[1]
    forward = [[None] * columns for _ in range(m)]
    for c in range(columns):
        for i in range(m):
            forward[i][c] = (
                right[i, c] - sum((lower[i][k] * forward[k][c] for k in range(i)), ca.SX(0.0))
            ) / lower[i][i]
    solution = [[None] * columns for _ in range(m)]
    for c in range(columns):
        for i in reversed(range(m)):
            solution[i][c] = (
                forward[i][c]
                - sum((lower[k][i] * solution[k][c] for k in range(i + 1, m)), ca.SX(0.0))
            ) / lower[i][i]
    result = ca.vertcat(*[ca.horzcat(*row) for row in solution])
    return result, ca.mmin(ca.vertcat(*pivots))


def _backward_node(nz: int, nu: int) -> ca.Function:
    """One node of the backward pass (control regularisation, as the reference's).

    With a defect ``d = F(x_i, u_i) − x_{i+1}`` the next node's value is taken
    at the predicted state, ``V'_x + V'_xx d`` (multiple shooting, as FDDP).
    """
    Vx, Vxx = ca.SX.sym("Vx", nz), ca.SX.sym("Vxx", nz, nz)
    A, B = ca.SX.sym("A", nz, nz), ca.SX.sym("B", nz, nu)
    lz, lu = ca.SX.sym("lz", nz), ca.SX.sym("lu", nu)
    lzz, luu, luz = ca.SX.sym("lzz", nz, nz), ca.SX.sym("luu", nu, nu), ca.SX.sym("luz", nu, nz)
    mu, gap = ca.SX.sym("mu"), ca.SX.sym("gap", nz)
    Vx_next = Vx + ca.mtimes(Vxx, gap)
    Qx = lz + ca.mtimes(A.T, Vx_next)
    Qu = lu + ca.mtimes(B.T, Vx_next)
    VxxB = ca.mtimes(Vxx, B)
    Qxx = lzz + ca.mtimes(A.T, ca.mtimes(Vxx, A))
    Quu = luu + ca.mtimes(B.T, VxxB)
    Qux = luz + ca.mtimes(VxxB.T, A)
    solved, pivot = _cholesky_solve(Quu + mu * ca.SX.eye(nu), ca.horzcat(Qu, Qux))
    k, K = -solved[:, 0], -solved[:, 1:]
    Vx_new = Qx + ca.mtimes(K.T, ca.mtimes(Quu, k)) + ca.mtimes(K.T, Qu) + ca.mtimes(Qux.T, k)
    Vxx_new = Qxx + ca.mtimes(K.T, ca.mtimes(Quu, K)) + ca.mtimes(K.T, Qux) + ca.mtimes(Qux.T, K)
    Vxx_new = 0.5 * (Vxx_new + Vxx_new.T)
    linear = ca.dot(k, Qu)
    quadratic = 0.5 * ca.dot(k, ca.mtimes(Quu, k))
    return ca.Function(
        "backward_node",
        [Vx, Vxx, A, B, lz, lu, lzz, luu, luz, mu, gap],
        [Vx_new, Vxx_new, k, ca.reshape(K, nu * nz, 1), linear, quadratic, pivot],
    )


@dataclass
class Iteration:
    """What one compiled iteration returns (arrays node-first, like :class:`DDPResult`).

    Attributes
    ----------
    xs, us : numpy.ndarray
        The nominal trajectory (N+1, nz), (N, nu).
    cost : float
        Its cost.
    feedforward, feedback : numpy.ndarray
        k (N, nu) and K (N, nu, nz) of the backward pass at the nominal.
    expected : tuple of float
        ``(Σ kᵀQ_u, Σ ½ kᵀQ_uu k)``.
    positive_definite : bool
        Every regularised ``Q_uu`` had positive pivots (else k, K are meaningless).
    defect : float
        Largest defect of the nominal (0 for a rollout).
    gaps : numpy.ndarray
        The defects (N, nz).
    candidates : dict
        Forward passes computed so far, by line-search index: ``(xs, us, cost)``
        (the first step's comes with the iteration; :meth:`CompiledILQR.candidate`
        computes the others when asked).
    """

    xs: np.ndarray
    us: np.ndarray
    cost: float
    feedforward: np.ndarray
    feedback: np.ndarray
    expected: tuple
    positive_definite: bool
    defect: float
    gaps: np.ndarray
    candidates: dict


class CompiledILQR:
    """iLQR on a :class:`CasadiProblem`, one iteration per call of generated C.

    Parameters
    ----------
    problem : CasadiProblem
    options : SolverOptions, optional
        The reference solver's options; their regularisation schedule,
        line-search steps, acceptance ratio and tolerances are used.
        ``variant``, ``second_order`` and ``regularisation="state"`` are not
        supported (the iteration is iLQR with control regularisation).
    compile : bool
        Generate and compile C (default); False runs the same iteration in
        CasADi's virtual machine (for tests of the generated code).

    Raises
    ------
    ValueError
        Options the compiled iteration does not implement.
    """

    def __init__(
        self, problem: CasadiProblem, options: SolverOptions | None = None, compile: bool = True
    ):
        self.problem = problem
        self.options = options or SolverOptions()
        if self.options.second_order or self.options.regularisation != "control":
            raise ValueError(
                "the compiled iLQR implements first-order iLQR, control regularisation"
            )
        self.steps = np.asarray(self.options.line_search_steps, dtype=float)
        forward = self._forward_function()
        iteration = self._iteration_function(forward)
        if compile:
            forward = compile_function(forward, OPTIMISATION_FLAGS)
            iteration = compile_function(iteration, OPTIMISATION_FLAGS)
        nz, nu, N, n_p = problem.nz, problem.nu, problem.horizon, problem.np
        trajectory = [(N + 1, nz), (N, nu)]
        self._iteration = BufferedFunction(
            iteration,
            [(nz,), *trajectory, (N, nz, nu), (1,), (N + 1, n_p), (1,)],
            [*trajectory, (1,), (N, nu), (N, nz, nu), (1,), (1,), (1,)]
            + [*trajectory, (1,), (1,), (N, nz)],
        )
        self._forward = BufferedFunction(
            forward,
            [(1,), (nz,), *trajectory, (N, nu), (N, nz, nu), (N + 1, n_p), (N, nz)],
            [*trajectory, (1,)],
        )

    def _forward_function(self) -> ca.Function:
        problem = self.problem
        nz, nu, N = problem.nz, problem.nu, problem.horizon
        alpha = ca.MX.sym("alpha")
        x0, p = ca.MX.sym("x0", nz), ca.MX.sym("p", problem.np, N + 1)
        xs, us = ca.MX.sym("xs", nz, N + 1), ca.MX.sym("us", nu, N)
        k, K = ca.MX.sym("k", nu, N), ca.MX.sym("K", nu * nz, N)
        gaps = ca.MX.sym("gaps", nz, N)
        lower = ca.DM(np.asarray(problem.lower, float))
        upper = ca.DM(np.asarray(problem.upper, float))
        x, new_xs, new_us, cost = x0, [x0], [], 0.0
        for i in range(N):
            gain = ca.reshape(K[:, i], nu, nz)
            u = us[:, i] + alpha * k[:, i] + ca.mtimes(gain, x - xs[:, i])
            u = ca.fmin(ca.fmax(u, lower), upper)
            cost = cost + problem.running_cost(x, u, p[:, i])
            x = problem.step(x, u, p[:, i]) - (1.0 - alpha) * gaps[:, i]
            new_us.append(u)
            new_xs.append(x)
        cost = cost + problem.terminal_cost(x, p[:, N])
        return ca.Function(
            "forward",
            [alpha, x0, xs, us, k, K, p, gaps],
            [ca.horzcat(*new_xs), ca.horzcat(*new_us), cost],
        )

    def _nominal_function(self, forward: ca.Function) -> ca.Function:
        """The nominal trajectory, its cost and defects: a rollout (case 0) or given (case 1).

        A CasADi conditional, so only the selected case is evaluated.
        """
        problem = self.problem
        nz, nu, N = problem.nz, problem.nu, problem.horizon
        x0, p = ca.MX.sym("x0", nz), ca.MX.sym("p", problem.np, N + 1)
        xs_ref, us_ref = ca.MX.sym("xs", nz, N + 1), ca.MX.sym("us", nu, N)
        K_ref = ca.MX.sym("K", nu * nz, N)
        no_gaps = ca.MX.zeros(nz, N)
        rolled = forward(0.0, x0, xs_ref, us_ref, ca.MX.zeros(nu, N), K_ref, p, no_gaps)
        rollout = ca.Function("nominal_rollout", [x0, xs_ref, us_ref, K_ref, p], [*rolled, no_gaps])
        given_xs = ca.horzcat(x0, xs_ref[:, 1:])
        given_next = problem.step.map(N)(given_xs[:, :N], us_ref, p[:, :N])
        given_running = problem.running_cost.map(N)(given_xs[:, :N], us_ref, p[:, :N])
        given_cost = ca.sum2(given_running) + problem.terminal_cost(given_xs[:, N], p[:, N])
        given = ca.Function(
            "nominal_given",
            [x0, xs_ref, us_ref, K_ref, p],
            [given_xs, us_ref, given_cost, given_next - given_xs[:, 1:]],
        )
        return ca.Function.conditional("nominal", [rollout], given)

    def _iteration_function(self, forward: ca.Function) -> ca.Function:
        problem = self.problem
        nz, nu, N = problem.nz, problem.nu, problem.horizon
        x0, p = ca.MX.sym("x0", nz), ca.MX.sym("p", problem.np, N + 1)
        xs_ref, us_ref = ca.MX.sym("xs", nz, N + 1), ca.MX.sym("us", nu, N)
        K_ref, mu = ca.MX.sym("K", nu * nz, N), ca.MX.sym("mu")
        shooting = ca.MX.sym("multiple_shooting")
        xs, us, cost, gaps = self._nominal_function(forward)(shooting, x0, xs_ref, us_ref, K_ref, p)
        node = problem.node.map(N)
        _, A, B, _, lz, lu, lzz, luu, luz = node(xs[:, :N], us, p[:, :N])
        _, Vx, Vxx = problem.terminal_node(xs[:, N], p[:, N])
        backward = _backward_node(nz, nu)
        ks, Ks, linear, quadratic, pivots = [None] * N, [None] * N, 0.0, 0.0, []
        for i in reversed(range(N)):
            block = slice(i * nz, (i + 1) * nz)
            Vx, Vxx, ks[i], Ks[i], lin, quad, pivot = backward(
                Vx,
                Vxx,
                A[:, block],
                B[:, i * nu : (i + 1) * nu],
                lz[:, i],
                lu[:, i],
                lzz[:, block],
                luu[:, i * nu : (i + 1) * nu],
                luz[:, block],
                mu,
                gaps[:, i],
            )
            linear, quadratic = linear + lin, quadratic + quad
            pivots.append(pivot)
        k, K = ca.horzcat(*ks), ca.horzcat(*Ks)
        first = forward(float(self.steps[0]), x0, xs, us, k, K, p, gaps)
        pivot = ca.mmin(ca.vertcat(*pivots))
        largest_gap = ca.mmax(ca.fabs(gaps))
        return ca.Function(
            "ilqr_iteration",
            [x0, xs_ref, us_ref, K_ref, mu, p, shooting],
            [xs, us, cost, k, K, linear, quadratic, pivot, *first, largest_gap, gaps],
        )

    def _parameters(self, parameters: np.ndarray | None) -> np.ndarray:
        """Parameter values node by node, (N+1, np)."""
        problem = self.problem
        if parameters is None:
            return np.zeros((problem.horizon + 1, problem.np))
        values = np.asarray(parameters, dtype=float)
        return np.broadcast_to(values, (problem.horizon + 1, problem.np))

    def iterate(
        self,
        x0: np.ndarray,
        xs: np.ndarray,
        us: np.ndarray,
        feedback: np.ndarray | None,
        regularisation: float,
        parameters: np.ndarray | None = None,
        multiple_shooting: bool = False,
    ) -> Iteration:
        """One iteration from the reference ``(xs, us, feedback)`` and initial state ``x0``.

        By default the nominal is the closed-loop rollout of the reference
        from ``x0``. With ``multiple_shooting`` it is the reference itself
        (its first state replaced by ``x0``), defects and all: the backward
        pass takes the defects into account and a step of length α closes a
        fraction α of each (feasibility-driven DDP), so an unstable rollout
        never has to be integrated from a poor guess.

        Parameters
        ----------
        x0 : numpy.ndarray
            (nz,).
        xs, us : numpy.ndarray
            Reference (N+1, nz) and (N, nu).
        feedback : numpy.ndarray or None
            Gains (N, nu, nz) of the closed-loop nominal rollout; None for open loop.
        regularisation : float
            μ added to every ``Q_uu``.
        parameters : numpy.ndarray, optional
            Values of the problem's parameters, (np,) for every node alike or
            (N+1, np) node by node.
        multiple_shooting : bool
        """
        gains = 0.0 if feedback is None else np.transpose(feedback, (0, 2, 1))
        p = self._parameters(parameters)
        self._last_parameters = p
        out = self._iteration(x0, xs, us, gains, regularisation, p, float(multiple_shooting))
        cost = float(out[2][0])
        candidate = (out[8].copy(), out[9].copy(), float(out[10][0]))
        return Iteration(
            xs=out[0].copy(),
            us=out[1].copy(),
            cost=cost,
            feedforward=out[3].copy(),
            feedback=out[4].transpose(0, 2, 1).copy(),
            expected=(float(out[5][0]), float(out[6][0])),
            positive_definite=bool(out[7][0] > 0.0) and np.isfinite(cost),
            defect=float(out[11][0]),
            gaps=out[12].copy(),
            candidates={0: candidate},
        )

    def candidate(self, iteration: Iteration, index: int) -> tuple:
        """``(xs, us, cost)`` of the forward pass with line-search step ``index``."""
        if index not in iteration.candidates:
            out = self._forward(
                self.steps[index],
                iteration.xs[0],
                iteration.xs,
                iteration.us,
                iteration.feedforward,
                np.transpose(iteration.feedback, (0, 2, 1)),
                self._last_parameters,
                iteration.gaps,
            )
            iteration.candidates[index] = (out[0].copy(), out[1].copy(), float(out[2][0]))
        return iteration.candidates[index]

    def accept(self, iteration: Iteration) -> int | None:
        """Index of the first line-search step that passes the reference's test, or None.

        Forward passes are computed in the order of the steps, only as far as
        needed. A nominal with defects accepts its first finite step, as FDDP
        does while infeasible: the step's job is to close the defects.
        """
        linear, quadratic = iteration.expected
        for index, step in enumerate(self.steps):
            xs, _, new_cost = self.candidate(iteration, index)
            if not np.isfinite(new_cost) or not np.all(np.isfinite(xs)):
                continue
            if iteration.defect > 0.0:
                return index
            expected = -(step * linear + step**2 * quadratic)
            actual = iteration.cost - new_cost
            ratio = actual / expected if expected > 0.0 else np.sign(actual)
            if ratio > self.options.acceptance_ratio:
                return index
        return None

    def solve(
        self,
        x0: np.ndarray,
        initial_controls: np.ndarray,
        parameters: np.ndarray | None = None,
        max_iterations: int | None = None,
    ) -> DDPResult:
        """Solve from the open-loop rollout of ``initial_controls``, as the reference does.

        Returns
        -------
        DDPResult
            Never raises for a numerical failure: the status says what happened.
        """
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            return self._solve(x0, initial_controls, parameters, max_iterations)

    def _solve(self, x0, initial_controls, parameters, max_iterations) -> DDPResult:
        options, problem = self.options, self.problem
        N, nz, nu = problem.horizon, problem.nz, problem.nu
        limit = options.max_iterations if max_iterations is None else max_iterations
        xs = np.zeros((N + 1, nz))
        us = np.array(initial_controls, dtype=float).reshape(N, nu)
        feedforward, feedback = np.zeros((N, nu)), None
        costs, times = [], []
        schedule = RegularisationSchedule(options)

        def finish(status: Status, iterations: int, message: str) -> DDPResult:
            return DDPResult(
                status=status,
                iterations=iterations,
                costs=costs,
                constraint_violation=0.0,
                iteration_times=times,
                xs=xs,
                us=us,
                feedforward=feedforward,
                feedback=np.zeros((N, nu, nz)) if feedback is None else feedback,
                message=message,
            )

        gains = None
        for iteration_count in range(1, limit + 1):
            started = time.perf_counter()
            result = self.iterate(x0, xs, us, gains, schedule.value, parameters)
            if iteration_count == 1:
                xs, us = result.xs, result.us
                costs.append(result.cost)
                if not (np.isfinite(result.cost) and np.all(np.isfinite(xs))):
                    return finish(Status.DIVERGED, 0, "initial rollout diverged")
            while not result.positive_definite:
                if not schedule.increase():
                    times.append(time.perf_counter() - started)
                    return finish(
                        Status.DIVERGED,
                        iteration_count,
                        "backward pass failed at maximal regularisation",
                    )
                result = self.iterate(x0, xs, us, gains, schedule.value, parameters)
            gradient = np.mean(np.max(np.abs(result.feedforward) / (np.abs(us) + 1.0), axis=1))
            if gradient < options.gradient_tolerance and schedule.value < 1e-5:
                feedforward, feedback = result.feedforward, result.feedback
                times.append(time.perf_counter() - started)
                return finish(
                    Status.CONVERGED, iteration_count, f"gradient {gradient:.2e} below tolerance"
                )
            accepted = self.accept(result)
            times.append(time.perf_counter() - started)
            if accepted is None:
                costs.append(costs[-1])
                if not schedule.increase():
                    return finish(
                        Status.DIVERGED,
                        iteration_count,
                        "no descent step at maximal regularisation",
                    )
                continue
            xs, us, new_cost = result.candidates[accepted]
            feedforward, feedback = result.feedforward, result.feedback
            gains = feedback
            improvement = costs[-1] - new_cost
            costs.append(new_cost)
            schedule.decrease()
            if improvement < options.cost_tolerance:
                return finish(
                    Status.CONVERGED,
                    iteration_count,
                    f"cost change {improvement:.2e} below tolerance",
                )
        return finish(Status.MAX_ITERATIONS, limit, "iteration limit reached")
