"""The thesis's §4.4 benchmark problems posed through the public :class:`~gaitstop.ddp.Problem`.

The formulas are those of :mod:`gaitstop.ddp.benchmark_problems` (eq. 58-67,
with its readings), evaluated on CasADi symbols: the dynamics, the costs and
every ``h(x)`` come from the same objects, so the Python route solves the
very problem of the hand-built reference (tested iterate by iterate).
"""

from __future__ import annotations

import casadi as ca

from gaitstop.ddp.benchmark_problems import (
    car_one_obstacle as reference_car_one_obstacle,
)
from gaitstop.ddp.benchmark_problems import (
    car_three_obstacles as reference_car_three_obstacles,
)
from gaitstop.ddp.benchmark_problems import inverted_pendulum as reference_pendulum
from gaitstop.ddp.constraints import StateConstraint, control_box
from gaitstop.ddp.inequalities import StateInequality
from gaitstop.ddp.peers import CASADI
from gaitstop.ddp.posed_problem import Problem
from gaitstop.ddp.problem import ShootingProblem


def posed(reference: ShootingProblem) -> Problem:
    """A :class:`Problem` of a :mod:`~gaitstop.ddp.benchmark_problems` problem's formulas.

    Its dynamics, costs and ``h(x)`` must evaluate on CasADi through an
    ``ops`` namespace, as those of :mod:`~gaitstop.ddp.benchmark_problems` do.
    """
    dynamics = reference.dynamics
    x = ca.SX.sym("x", dynamics.state_dimension)
    u = ca.SX.sym("u", dynamics.control_dimension)
    inequalities = [
        StateInequality(c.function(x, ops=CASADI), c.alpha, c.name)
        for c in reference.constraints
        if isinstance(c, StateConstraint)
    ]
    return Problem(
        x,
        u,
        next_state=dynamics.step(x, u, ops=CASADI),
        time_step=dynamics.time_step,
        running_cost=reference.running_cost.value(x, u, ops=CASADI),
        terminal_cost=reference.terminal_cost.value(x, ops=CASADI),
        x0=reference.x0,
        horizon=reference.horizon,
        control_bounds=control_box(reference.constraints, dynamics.control_dimension),
        constraints=inequalities,
        name=reference.name,
    )


def inverted_pendulum(horizon: int = 500) -> Problem:
    """§4.4.1, eq. 58-61: the pendulum from (−π, 0) to 0, ω < 1 through eq. 57 (α = 0.1)."""
    return posed(reference_pendulum(horizon))


def car_one_obstacle(horizon: int = 500) -> Problem:
    """§4.4.2, eq. 62-65: the car around one obstacle, ``|ω| ≤ π/2``, ``|a| ≤ 8``."""
    return posed(reference_car_one_obstacle(horizon))


def car_three_obstacles(horizon: int = 200) -> Problem:
    """§4.4.2.2, eq. 62, 66-67: the car between three obstacles, ``|ω| ≤ π/2``."""
    return posed(reference_car_three_obstacles(horizon))
