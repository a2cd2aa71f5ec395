"""Swing the thesis's pendulum up (§4.4.1) with ω < 1, posed in CasADi and solved by DDP.

Usage: python examples/pendulum_ddp.py [--horizon 500]
"""

import argparse

import casadi as ca
import numpy as np

from gaitstop.ddp import Problem, StateInequality

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--horizon", type=int, default=500, help="control intervals N")
horizon = parser.parse_args().horizon

x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)  # x = (φ, ω)
h = 0.05
problem = Problem(
    x,
    u,
    next_state=ca.vertcat(x[0] + h * x[1], x[1] + h * ca.sin(x[0]) + h * u[0]),  # eq. 58
    time_step=h,
    running_cost=0.025 * (ca.sumsqr(x) + u[0] ** 2),  # eq. 60
    terminal_cost=5 * ca.sumsqr(x),  # eq. 61
    x0=[-np.pi, 0.0],
    horizon=horizon,
    constraints=[StateInequality(1 - x[1], alpha=0.1, name="ω < 1")],  # eq. 59 through eq. 57
)
seeded = 0.01 * np.random.default_rng(0).standard_normal((horizon, 1))  # the thesis's start
solution = problem.solve("python", initial_controls=seeded)
print(f"{solution.status.value} after {solution.iterations} iterations: J = {solution.cost:.4f}")
print(f"max ω = {solution.xs[:, 1].max():.4f}, final state {np.round(solution.xs[-1], 4)}")
