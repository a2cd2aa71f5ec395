"""Peer solvers for scripts/bench_ddp.py, on gaitstop's own problem objects.

- :func:`solve_ipopt`: CasADi + IPOPT, direct multiple shooting, the same
  dynamics, costs and eq. 57 rows (the reference optimum; :func:`symbolic_row`
  poses a state constraint's row under its reading of α).
- :func:`solve_crocoddyl_box_fddp`: crocoddyl's box-FDDP with the control
  bounds only (no state constraints: the baseline).
- :func:`solve_csqp`: mim-solvers' CSQP with the same inequality rows.

Each returns ``(us, iterations, converged)``; the caller evaluates cost and
violation with gaitstop's own functions. crocoddyl's and CSQP's take
``callbacks``, called by the solver after every iteration (crocoddyl's or
mim-solvers' ``CallbackAbstract``, see :func:`iteration_recorder`). These
peers are optional dependencies of the benchmark only.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import casadi as ca
import numpy as np

from gaitstop.ddp.constraints import StateConstraint, control_box

CASADI = SimpleNamespace(
    sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, arcsin=ca.asin, stack=lambda items: ca.vertcat(*items)
)


def symbolic_row(constraint: StateConstraint, nx: int) -> ca.Function:
    """CasADi ``(x, x⁺) -> c``: the constraint's eq. 57 row under its reading."""
    x, x_next = ca.SX.sym("x", nx), ca.SX.sym("x_next", nx)
    h = constraint.function(x, ops=CASADI)
    rate = ca.DM(constraint.rate)
    if constraint.reading == "difference":
        row = constraint.function(x_next, ops=CASADI) - (1.0 - rate) * h
    else:
        if constraint.reading == "normalised":
            gradient = ca.jacobian(h, x)
            h = h / ca.sqrt(ca.sum2(gradient**2))
        row = ca.mtimes(ca.jacobian(h, x), x_next - x) + rate * h
    return ca.Function("row", [x, x_next], [row])


def solve_ipopt(problem, initial_controls, tolerance=1e-10, max_iterations=3000):
    """Multiple shooting with IPOPT from the rollout of ``initial_controls``."""
    dynamics = problem.dynamics
    nx, nu, N = dynamics.state_dimension, dynamics.control_dimension, problem.horizon
    opti = ca.Opti()
    X = opti.variable(nx, N + 1)
    U = opti.variable(nu, N)
    opti.subject_to(X[:, 0] == problem.x0)
    cost = 0
    lower, upper = control_box(problem.constraints, nu)
    barriers = [symbolic_row(c, nx) for c in problem.constraints if isinstance(c, StateConstraint)]
    for i in range(N):
        x, u, x_next = X[:, i], U[:, i], X[:, i + 1]
        opti.subject_to(x_next == dynamics.step(x, u, CASADI))
        cost = cost + problem.running_cost.value(x, u, ops=CASADI)
        for row in barriers:
            opti.subject_to(row(x, x_next) >= 0)
        for j in range(nu):
            if np.isfinite(lower[j]):
                opti.subject_to(u[j] >= lower[j])
            if np.isfinite(upper[j]):
                opti.subject_to(u[j] <= upper[j])
    cost = cost + problem.terminal_cost.value(X[:, N], ops=CASADI)
    opti.minimize(cost)
    xs = problem.rollout(initial_controls)
    opti.set_initial(X, xs.T)
    opti.set_initial(U, np.asarray(initial_controls).T)
    opti.solver(
        "ipopt",
        {"print_time": False, "expand": True},
        {"tol": tolerance, "max_iter": max_iterations, "print_level": 0, "sb": "yes"},
    )
    try:
        solution = opti.solve()
        converged = True
    except RuntimeError:
        solution = opti.debug
        converged = False
    us = np.array(solution.value(U)).reshape(nu, N).T
    iterations = int(solution.stats()["iter_count"])
    return us, iterations, converged


LARGE = 1e10
"""Stand-in for a non-finite value at a peer's trial point (a NaN kills CSQP's process)."""


def _finite(values):
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values), values, LARGE)


def _action_models(problem, with_constraints):
    """Crocoddyl action models (running, terminal) wrapping gaitstop's problem objects."""
    import crocoddyl

    dynamics = problem.dynamics
    nx, nu = dynamics.state_dimension, dynamics.control_dimension
    rows = [c for c in problem.constraints if isinstance(c, StateConstraint)]
    lower, upper = control_box(problem.constraints, nu)
    bounded = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
    n_rows = len(rows) + bounded.size if with_constraints else 0

    class Running(crocoddyl.ActionModelAbstract):
        def __init__(self):
            crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(nx), nu, 1, n_rows)
            if n_rows:
                self.g_lb = np.concatenate([np.zeros(len(rows)), lower[bounded]])
                self.g_ub = np.concatenate([np.full(len(rows), 1e20), upper[bounded]])
            elif bounded.size:
                self.u_lb = np.where(np.isfinite(lower), lower, -1e20)
                self.u_ub = np.where(np.isfinite(upper), upper, 1e20)

        def calc(self, data, x, u=None):
            x_next = _finite(dynamics.step(x, u))
            data.xnext = x_next
            data.cost = float(_finite(problem.running_cost.value(x, u)))
            if n_rows:
                values = [float(c.value(x, u, x_next)[0]) for c in rows]
                data.g = _finite(np.concatenate([values, u[bounded]]))

        def calcDiff(self, data, x, u=None):  # noqa: N802 (crocoddyl's name)
            fx, fu = dynamics.derivatives(x[None], u[None])
            data.Fx, data.Fu = _finite(fx[0]), _finite(fu[0])
            d = problem.running_cost.derivatives(x[None], u[None])
            data.Lx, data.Lu = d.lx[0], d.lu[0]
            data.Lxx, data.Luu, data.Lxu = d.lxx[0], d.luu[0], d.lux[0].T
            if n_rows:
                x_next = dynamics.step(x, u)
                triples = [c.evaluate(x, u, x_next, fx[0], fu[0]) for c in rows]
                unit = np.eye(nu)[bounded]
                data.Gx = _finite(
                    np.vstack([t[1] for t in triples] + [np.zeros((bounded.size, nx))])
                )
                data.Gu = _finite(np.vstack([t[2] for t in triples] + [unit]))

    class Terminal(crocoddyl.ActionModelAbstract):
        def __init__(self):
            crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(nx), nu, 1)

        def calc(self, data, x, u=None):
            data.xnext = x
            data.cost = float(_finite(problem.terminal_cost.value(x)))

        def calcDiff(self, data, x, u=None):  # noqa: N802 (crocoddyl's name)
            gradient, hessian = problem.terminal_cost.derivatives(x)
            data.Lx, data.Lxx = gradient, hessian

    return Running(), Terminal()


def _shooting_problem(problem, with_constraints):
    import crocoddyl

    running, terminal = _action_models(problem, with_constraints)
    return crocoddyl.ShootingProblem(problem.x0, [running] * problem.horizon, terminal)


def iteration_recorder(base: type):
    """A callback of class ``base`` that records ``(time, us)`` after every iteration.

    ``base`` is ``crocoddyl.CallbackAbstract`` for box-FDDP and
    ``mim_solvers.CallbackAbstract`` for CSQP; the record is the callback's
    ``iterations`` list (``time.perf_counter()`` and a copy of the controls).
    """

    class IterationRecorder(base):
        def __init__(self):
            base.__init__(self)
            self.iterations = []

        def __call__(self, solver, *_):
            self.iterations.append((time.perf_counter(), np.array(solver.us)))

    return IterationRecorder()


def solve_crocoddyl_box_fddp(problem, initial_controls, max_iterations=500, callbacks=()):
    """crocoddyl's box-FDDP with the control bounds only (state constraints ignored)."""
    import crocoddyl

    solver = crocoddyl.SolverBoxFDDP(_shooting_problem(problem, with_constraints=False))
    solver.th_stop = 1e-9
    if callbacks:
        solver.setCallbacks(list(callbacks))
    xs = list(problem.rollout(initial_controls))
    converged = solver.solve(xs, list(initial_controls), max_iterations, True, 1.0)
    return np.array(solver.us), int(solver.iter), bool(converged)


def solve_csqp(problem, initial_controls, max_iterations=500, tolerance=1e-8, callbacks=()):
    """mim-solvers' CSQP (merit line search) with the same eq. 57 rows and bounds.

    The tolerance is absolute on CSQP's KKT value; looser ones (1e-4, 1e-6)
    leave shooting gaps that the pendulum's unstable rollout amplifies.
    """
    import crocoddyl  # noqa: F401  (must be imported before mim_solvers)
    import mim_solvers

    solver = mim_solvers.SolverCSQP(_shooting_problem(problem, with_constraints=True))
    solver.use_filter_line_search = False
    solver.termination_tolerance = tolerance
    solver.max_qp_iters = 1000
    if callbacks:
        solver.setCallbacks(list(callbacks))
    xs = list(problem.rollout(initial_controls))
    converged = solver.solve(xs, list(initial_controls), max_iterations, True)
    return np.array(solver.us), int(solver.iter), bool(converged)
