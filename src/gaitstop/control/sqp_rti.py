"""The MPC's constrained planner: one SQP iteration per replan over a proxsuite sparse QP.

Real-time iteration (Diehl's SQP-RTI): at every replan the dynamics and every
constraint row of :func:`~gaitstop.control.mpc_problem.standing_rows` are
linearised along the warm start (one compiled CasADi call for the whole
horizon), and one QP in the deviations ``(δz_0..δz_N, δu_0..δu_{N−1})`` is
solved by proxsuite's sparse solver (its KKT system keeps the stage
structure). The QP keeps, at every node 1..N, the tightened cone with
F_max, the reachable joint limits and the clearance of every joint and the
tip as linear constraints, and the torque limits as bounds: constraints, not
barriers that one iteration may cross. Each row has a slack with an exact
(L1) penalty, so a state from which no plan keeps every row still gets the
plan that violates them least, and a feasible one gets a plan that keeps
them (up to the linearisation). The cost is the planner's own (running
``½ Σ h w r²`` and the LQR cost-to-go at the end), quadratic in z and u, so
the QP's Hessian is exact and constant.

The 1 ms policy between replans needs feedback gains: the time-varying LQR
of the QP's own linearisation and cost (a Riccati sweep, constraints left
to the safety filter and the next replan).

Route, as measured (``scripts/planner_routes.py``, ``planner_routes.md``;
not yet the MPC's planner): from 31 warm starts of the MPC's own runs on
RABBIT, one step takes 160-180 ms median, almost all of it proxsuite's
sparse solve (22-38 iterations; the linearisation is 0.4 ms), against
0.39 ms for the compiled iLQR iteration; on the same QP with hard rows
DAQP takes 37 ms and HPIPM (told the stage structure) 10 ms. Neither route
keeps the rows from those warm starts: the iLQR plan crosses a row in 23/31
and this step in 22-23/31, nearly all of them the cone at the horizon's
tail (nodes ≥ 20, 0.3-0.7 s ahead), where the warm start is already a fall;
17 of the 31 hard-row QPs are feasible at all (DAQP). Without the proximal
term (μ = 1) full steps leave dynamics defects of 0.2 (median).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import proxsuite
from scipy import sparse

from gaitstop.codegen import BufferedFunction, compile_function
from gaitstop.control.mpc_problem import StandingRows
from gaitstop.errors import SettingError
from gaitstop.numbers import check_field_types

OPTIMISATION_FLAGS = ("-O1", "-shared", "-fPIC")
REGULARISATION = 1e-9
"""Added to the states' curvature: the actual torques have no weight of their own."""
UNBOUNDED = 1e20


@dataclass(frozen=True)
class SQPSettings:
    """Tuning of the QP of every replan.

    Attributes
    ----------
    violation_weight : float
        L1 weight on each row's slack (per unit of the row): exact when it
        exceeds the row's multiplier, so a plan that can keep a row keeps it.
    violation_curvature : float
        Quadratic weight on the slacks, keeping the QP strictly convex in them.
    proximal : float
        Levenberg–Marquardt weight ``½ μ ‖(δz, δu)‖²`` (per unit²): keeps each
        step where the linearisation holds.
    tolerance : float
        proxsuite's absolute tolerance.
    max_iterations : int
        proxsuite's iteration limit.
    """

    violation_weight: float = 1e4
    violation_curvature: float = 1e2
    proximal: float = 100.0
    tolerance: float = 1e-7
    max_iterations: int = 200

    def __post_init__(self):
        check_field_types(self)
        for name in ("violation_weight", "violation_curvature", "tolerance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise SettingError(name, value, "must be finite and > 0")
        if not (isinstance(self.max_iterations, (int, np.integer)) and self.max_iterations >= 1):
            raise SettingError("max_iterations", self.max_iterations, "a whole number >= 1")


@dataclass(frozen=True)
class SQPIterate:
    """One replan's result.

    Attributes
    ----------
    xs : numpy.ndarray
        (N + 1, nz) planned states z = (q, q̇, τ) (multiple shooting: the
        nodes, not a rollout).
    us : numpy.ndarray
        (N, nu) planned commands.
    gains : numpy.ndarray
        (N, nu, nz) the policy's feedback ``u = u_j + K_j (z − z_j)``.
    cost : float
        The planner's cost of the plan plus the slacks' penalty.
    violation : float
        The largest slack: how far the linearised plan leaves a row (0 when
        the QP could keep every row).
    solved : bool
        proxsuite reported the QP solved.
    """

    xs: np.ndarray
    us: np.ndarray
    gains: np.ndarray
    cost: float
    violation: float
    solved: bool


@dataclass(frozen=True)
class Linearisation:
    """The horizon linearised along a warm start.

    Attributes
    ----------
    next_states : numpy.ndarray
        (N, nz) f(z̄_k, ū_k, h_k).
    A, B : numpy.ndarray
        (N, nz, nz) and (N, nz, nu): ∂f/∂z and ∂f/∂u.
    rows : numpy.ndarray
        (N, nc) the constraint rows c(z̄_k) ≥ 0 at nodes 1..N (cone and
        F_max, joint limits, clearance).
    row_jacobians : numpy.ndarray
        (N, nc, nz) ∂c/∂z at nodes 1..N.
    """

    next_states: np.ndarray
    A: np.ndarray
    B: np.ndarray
    rows: np.ndarray
    row_jacobians: np.ndarray


class RealTimeSQP:
    """The recovery problem's SQP-RTI step with hard constraints (see the module).

    Parameters
    ----------
    pieces : StandingRows
    factor : numpy.ndarray
        L of the terminal cost ``½ ‖Lᵀ (z_N − z*)‖²``
        (:func:`~gaitstop.control.mpc_problem.terminal_factor`).
    intervals : numpy.ndarray
        (N,) interval lengths h_k, s.
    settings : SQPSettings, optional
    """

    def __init__(
        self,
        pieces: StandingRows,
        factor: np.ndarray,
        intervals: np.ndarray,
        settings: SQPSettings | None = None,
    ):
        self.settings = settings = settings or SQPSettings()
        self.intervals = np.asarray(intervals, dtype=float)
        self.z_star, self.u_star = pieces.z_star, pieces.u_star
        self.limits = pieces.limits
        N = self.horizon = self.intervals.size
        nz, nu = pieces.z.numel(), pieces.u.numel()
        self.nz, self.nu = nz, nu
        rows = ca.vertcat(pieces.cone_rows, pieces.limit_rows, pieces.clearance_rows)
        nc = self.nc = rows.numel()
        self._linearisation = self._compiled(pieces, rows)
        self.terminal = factor @ factor.T
        n = pieces.running_weights.size - nu
        self.state_weight = np.concatenate([pieces.running_weights[:n], np.zeros(nz - n)])
        self.command_weight = pieces.running_weights[n:] / pieces.scale**2
        self._layout(N, nz, nu, nc)
        self.qp = None

    def _compiled(self, pieces: StandingRows, rows: ca.SX) -> BufferedFunction:
        z, u, h = pieces.z, pieces.u, pieces.interval
        node = ca.Function(
            "sqp_node",
            [z, u, h],
            [
                ca.densify(pieces.next_state),
                ca.densify(ca.jacobian(pieces.next_state, z)),
                ca.densify(ca.jacobian(pieces.next_state, u)),
                ca.densify(rows),
                ca.densify(ca.jacobian(rows, z)),
            ],
        )
        N = self.horizon
        zs, us, hs = (
            ca.MX.sym("zs", z.numel(), N),
            ca.MX.sym("us", u.numel(), N),
            ca.MX.sym("hs", 1, N),
        )
        terminal = ca.MX.sym("zN", z.numel())
        mapped = node.map(N)(zs, us, hs)
        rows_at = ca.Function("sqp_rows", [z], [ca.densify(rows), ca.densify(ca.jacobian(rows, z))])
        last = rows_at(terminal)
        whole = ca.Function(
            "sqp_linearisation",
            [zs, us, hs, terminal],
            [*mapped, *last],
        )
        whole = compile_function(whole, OPTIMISATION_FLAGS)
        nz, nu, nc = z.numel(), u.numel(), rows.numel()
        return BufferedFunction(
            whole,
            [(N, nz), (N, nu), (N,), (nz,)],
            [(N, nz), (N, nz, nz), (N, nu, nz), (N, nc), (N, nz, nc), (nc,), (nz, nc)],
        )

    def _layout(self, N: int, nz: int, nu: int, nc: int) -> None:
        """Index patterns of the QP's matrices (fixed; only their values change)."""
        self.n_states, self.n_commands, self.n_slacks = nz * (N + 1), nu * N, nc * N
        self.n_variables = self.n_states + self.n_commands + self.n_slacks
        state = np.arange(self.n_states).reshape(N + 1, nz)
        command = self.n_states + np.arange(self.n_commands).reshape(N, nu)
        slack = self.n_states + self.n_commands + np.arange(self.n_slacks).reshape(N, nc)
        self.state_index, self.command_index, self.slack_index = state, command, slack
        h = self.intervals
        diagonal = np.concatenate(
            [
                (h[:, None] * self.state_weight).ravel(),
                np.zeros(nz),
                (h[:, None] * self.command_weight).ravel(),
                np.full(self.n_slacks, self.settings.violation_curvature),
            ]
        )
        self.diagonal = diagonal
        regularised = diagonal.copy()
        regularised[: self.n_states] += REGULARISATION
        regularised[: self.n_states + self.n_commands] += self.settings.proximal
        hessian = sparse.diags(regularised).tolil()
        hessian[state[N][:, None], state[N][None, :]] += self.terminal
        self.hessian = sparse.csc_matrix(hessian)
        # Equalities: δz_0 = z − z̄_0; δz_{k+1} − A_k δz_k − B_k δu_k = f_k − z̄_{k+1}.
        rows = [np.arange(nz)]
        cols = [state[0]]
        for k in range(N):
            block = np.arange(nz * (k + 1), nz * (k + 2))
            rows += [block, np.repeat(block, nz), np.repeat(block, nu)]
            cols += [state[k + 1], np.tile(state[k], nz), np.tile(command[k], nz)]
        self.eq_rows, self.eq_cols = np.concatenate(rows), np.concatenate(cols)
        # Inequalities: command bounds; c_k + C_k δz_k + s_k ≥ 0 at nodes 1..N; s ≥ 0.
        bounds = np.arange(self.n_commands)
        rows = [bounds]
        cols = [command.ravel()]
        offset = self.n_commands
        for k in range(N):
            block = offset + np.arange(nc * k, nc * (k + 1))
            rows += [np.repeat(block, nz), block]
            cols += [np.tile(state[k + 1], nc), slack[k]]
        slack_rows = offset + self.n_slacks + np.arange(self.n_slacks)
        rows.append(slack_rows)
        cols.append(slack.ravel())
        self.in_rows, self.in_cols = np.concatenate(rows), np.concatenate(cols)
        self.n_equalities = nz * (N + 1)
        self.n_inequalities = self.n_commands + 2 * self.n_slacks

    def _matrices(self, A, B, C_stack):
        N, nz, nc = self.horizon, self.nz, self.nc
        eq_values = [np.ones(nz)]
        for k in range(N):
            eq_values += [np.ones(nz), -A[k].ravel(), -B[k].ravel()]
        equality = sparse.csc_matrix(
            (np.concatenate(eq_values), (self.eq_rows, self.eq_cols)),
            shape=(self.n_equalities, self.n_variables),
        )
        in_values = [np.ones(self.n_commands)]
        for k in range(N):
            in_values += [C_stack[k].ravel(), np.ones(nc)]
        in_values.append(np.ones(self.n_slacks))
        inequality = sparse.csc_matrix(
            (np.concatenate(in_values), (self.in_rows, self.in_cols)),
            shape=(self.n_inequalities, self.n_variables),
        )
        return equality, inequality

    def linearise(self, xs: np.ndarray, us: np.ndarray) -> Linearisation:
        """The dynamics and the rows of nodes 1..N, linearised along ``(xs, us)``."""
        N = self.horizon
        arguments = self._linearisation.arguments
        arguments[0][:] = xs[:N]
        arguments[1][:] = us
        arguments[2][:] = self.intervals
        arguments[3][:] = xs[N]
        f, A, B, c, C, c_last, C_last = self._linearisation()
        # CasADi's storage is column-major: A[k] holds A_kᵀ, C[k] holds C_kᵀ.
        return Linearisation(
            f.copy(),
            np.transpose(A, (0, 2, 1)).copy(),
            np.transpose(B, (0, 2, 1)).copy(),
            np.vstack([c[1:], c_last[None, :]]),
            np.concatenate([np.transpose(C[1:], (0, 2, 1)), C_last.T[None]], axis=0),
        )

    def iterate(self, z: np.ndarray, xs: np.ndarray, us: np.ndarray) -> SQPIterate:
        """One SQP step from the warm start ``(xs, us)`` for the measured ``z``."""
        N, nz, nu = self.horizon, self.nz, self.nu
        linear = self.linearise(xs, us)
        f, A_k, B_k, rows_c, C_rows = (
            linear.next_states,
            linear.A,
            linear.B,
            linear.rows,
            linear.row_jacobians,
        )
        equality, inequality = self._matrices(A_k, B_k, C_rows)
        b = np.concatenate([z - xs[0], (f - xs[1:]).ravel()])
        deviation = np.concatenate(
            [(xs - self.z_star).ravel(), (us - self.u_star).ravel(), np.zeros(self.n_slacks)]
        )
        g = self.diagonal * deviation
        g[self.state_index[N]] += self.terminal @ (xs[N] - self.z_star)
        g[self.n_states + self.n_commands :] = self.settings.violation_weight
        lower = np.concatenate(
            [
                (-self.limits - us).ravel(),
                -rows_c.ravel(),
                np.zeros(self.n_slacks),
            ]
        )
        upper = np.concatenate([(self.limits - us).ravel(), np.full(2 * self.n_slacks, UNBOUNDED)])
        solution, solved = self._solve(g, equality, b, inequality, lower, upper)
        dz = solution[: self.n_states].reshape(N + 1, nz)
        du = solution[self.n_states : self.n_states + self.n_commands].reshape(N, nu)
        slacks = solution[self.n_states + self.n_commands :]
        new_xs, new_us = xs + dz, us + du
        cost = self.cost(new_xs, new_us) + self.settings.violation_weight * float(
            np.sum(np.maximum(slacks, 0.0))
        )
        gains = self.gains(A_k, B_k)
        return SQPIterate(new_xs, new_us, gains, cost, float(max(slacks.max(), 0.0)), solved)

    def _solve(self, g, equality, b, inequality, lower, upper) -> tuple[np.ndarray, bool]:
        first = self.qp is None
        if first:
            self.qp = proxsuite.proxqp.sparse.QP(
                self.n_variables, self.n_equalities, self.n_inequalities
            )
            self.qp.settings.eps_abs = self.settings.tolerance
            self.qp.settings.eps_rel = 0.0
            self.qp.settings.max_iter = self.settings.max_iterations
            self.qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
            self.qp.init(self.hessian, g, equality, b, inequality, lower, upper)
        else:
            self.qp.update(None, g, equality, b, inequality, lower, upper)
        self.qp.solve()
        solved = self.qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        return np.array(self.qp.results.x), bool(solved)

    def reset(self) -> None:
        """A fresh QP workspace: no warm start from an earlier run."""
        self.qp = None

    def cost(self, xs: np.ndarray, us: np.ndarray) -> float:
        """The planner's cost of a plan (running and terminal, no penalty)."""
        dz, du = xs - self.z_star, us - self.u_star
        running = self.intervals[:, None] * self.state_weight * dz[:-1] ** 2
        commands = self.intervals[:, None] * self.command_weight * du**2
        return 0.5 * float(running.sum() + commands.sum() + dz[-1] @ self.terminal @ dz[-1])

    def gains(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """(N, nu, nz) time-varying LQR gains of the linearisation and the cost."""
        P = self.terminal
        gains = np.empty((self.horizon, self.nu, self.nz))
        for k in range(self.horizon - 1, -1, -1):
            h = self.intervals[k]
            PA, PB = P @ A[k], P @ B[k]
            R = np.diag(h * self.command_weight) + B[k].T @ PB
            K = -np.linalg.solve(R, PB.T @ A[k])
            P = np.diag(h * self.state_weight) + A[k].T @ PA + (A[k].T @ PB) @ K
            P = 0.5 * (P + P.T)
            gains[k] = K
        return gains
