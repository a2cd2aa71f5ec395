"""Peer solvers for scripts/bench_ddp.py, on gaitstop's own problem objects.

- :func:`solve_ipopt`: CasADi + IPOPT, direct multiple shooting, the same
  dynamics, costs and eq. 57 rows (the reference optimum).
- :func:`solve_crocoddyl_box_fddp`: crocoddyl's box-FDDP with the control
  bounds only (no state constraints: the baseline).
- :func:`solve_csqp`: mim-solvers' CSQP with the same inequality rows.

Each returns ``(us, iterations, converged)``; the caller evaluates cost and
violation with gaitstop's own functions. These peers are optional
dependencies of the benchmark only.
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

from gaitstop.ddp.constraints import ControlBounds, StateConstraint, control_box

CASADI = SimpleNamespace(sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, arcsin=ca.asin, stack=lambda items: ca.vertcat(*items))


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
    symbol = ca.MX.sym("x", nx)
    barriers = []
    for constraint in problem.constraints:
        if isinstance(constraint, StateConstraint):
            h = constraint.function(symbol, ops=CASADI)
            barriers.append(
                (ca.Function("h", [symbol], [h]),
                 ca.Function("dh", [symbol], [ca.jacobian(h, symbol)]),
                 constraint.alpha)
            )
    for i in range(N):
        x, u, x_next = X[:, i], U[:, i], X[:, i + 1]
        opti.subject_to(x_next == dynamics.step(x, u, CASADI))
        cost = cost + problem.running_cost.value(x, u, ops=CASADI)
        for h, dh, alpha in barriers:
            opti.subject_to(ca.mtimes(dh(x), x_next - x) + alpha * h(x) >= 0)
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
        {"print_time": False},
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
