"""K_D on the compiled iLQR: the thesis's fallback problem, solved as generated C.

The same problem as :func:`~gaitstop.control.robot_ddp.fallback_problem`
(z = (q, q̇, τ), RK4 over one control period, the Huber-type costs of eq.
120-123 towards the target ``x_f`` of eq. 112, the torque limits), with one
difference forced by the solver: the friction cone, a hard state constraint
(eq. 57) for the Python DDP, enters as relaxed log barriers on the same
tightened rows. Every command K_D produces still passes the supervisor's
cone check, as it does with the Python solver. The target is a parameter of
the generated function, so one compilation serves every activation.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitstop.control.mpc_problem import filtered_dynamics
from gaitstop.control.robot_ddp import (
    THESIS_RUNNING_WEIGHTS,
    THESIS_TERMINAL_WEIGHTS,
    chain_weights,
)
from gaitstop.ddp.casadi_problem import CasadiProblem, barrier_cost
from gaitstop.ddp.compiled_ilqr import CompiledILQR
from gaitstop.ddp.result import DDPResult
from gaitstop.ddp.solver import SolverOptions
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel

BARRIER_WEIGHT = 0.1
"""ρ per node, against Huber costs of order 0.1-1."""
RELAXATION = 0.02
"""δ of the barriers, a fraction of the weight m g."""
LINE_SEARCH_STEPS = (1.0, 0.5, 0.25, 0.1, 0.03)
COST_TOLERANCE = 1e-5
"""Stop when an accepted step gains less: the barriers' constants put K_D's cost near 10,
and the iterations below 1e-5 changed neither the plan's cost to 5 digits nor the run
(hard scenario)."""
"""Five steps, not the reference's eleven: every step is a rollout in each iteration."""


def _huber(error: ca.SX, weights: np.ndarray, smoothing: float):
    """``Σ c_i (sqrt(e_i² + p²) − p)`` with its gradient and (diagonal, positive) Hessian."""
    root = ca.sqrt(error**2 + smoothing**2)
    c = ca.DM(weights)
    return ca.sum1(c * (root - smoothing)), c * error / root, c * smoothing**2 / root**3


def fallback_casadi_problem(
    biped: StandingModel,
    actuators: ActuatorModel,
    period: float,
    horizon: int,
    margin: float,
    control_weight: float,
) -> CasadiProblem:
    """K_D's problem with the target x_f as the parameter (see the module docstring)."""
    n = biped.n_links
    z, u, next_state, force = filtered_dynamics(biped, actuators, period)
    target = ca.SX.sym("target", 2 * n)
    nz, m = z.numel(), u.numel()
    G, h = biped.friction_cone.inequalities()
    h = h - margin * np.linalg.norm(G, axis=1)
    weight = biped.total_mass * biped.gravity
    rows = (ca.DM(h) - ca.mtimes(ca.DM(G), force)) / weight
    barrier, (barrier_gradient,), ((barrier_hessian,),) = barrier_cost(
        [z], rows, BARRIER_WEIGHT, RELAXATION
    )
    error = z[: 2 * n] - target

    def huber_in_z(weights, smoothing):
        cost, gradient, hessian = _huber(error, weights, smoothing)
        full_gradient = ca.vertcat(gradient, ca.SX.zeros(nz - 2 * n))
        full_hessian = ca.diagcat(ca.diag(hessian), ca.SX.zeros(nz - 2 * n, nz - 2 * n))
        return cost, full_gradient, full_hessian

    cost, gradient, hessian = huber_in_z(chain_weights(THESIS_RUNNING_WEIGHTS, n), 0.1)
    running = (
        cost + control_weight * ca.dot(u, u) + barrier,
        [gradient + barrier_gradient, 2.0 * control_weight * u],
        [
            [hessian + barrier_hessian, ca.SX.zeros(nz, m)],
            [ca.SX.zeros(m, nz), 2.0 * control_weight * ca.SX.eye(m)],
        ],
    )
    cost, gradient, hessian = huber_in_z(chain_weights(THESIS_TERMINAL_WEIGHTS, n), 0.01)
    terminal = (cost + barrier, [gradient + barrier_gradient], [[hessian + barrier_hessian]])
    return CasadiProblem(
        z,
        u,
        next_state,
        running,
        terminal,
        horizon,
        -actuators.torque_limits,
        actuators.torque_limits,
        parameters=target,
        time_step=period,
    )


class CompiledFallback:
    """Solve K_D's problem with :class:`~gaitstop.ddp.compiled_ilqr.CompiledILQR`.

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
        Finite bandwidth.
    period : float
        Control period = K_D's step, s.
    horizon : int
    margin : float
        N by which the cone rows are tightened.
    control_weight : float
        ε of ``ε‖u‖²``.
    max_iterations : int
    """

    def __init__(
        self,
        biped: StandingModel,
        actuators: ActuatorModel,
        period: float,
        horizon: int,
        margin: float,
        control_weight: float,
        max_iterations: int,
    ):
        problem = fallback_casadi_problem(
            biped, actuators, period, horizon, margin, max(control_weight, 1e-9)
        )
        self.solver = CompiledILQR(
            problem,
            SolverOptions(
                max_iterations=max_iterations,
                line_search_steps=LINE_SEARCH_STEPS,
                cost_tolerance=COST_TOLERANCE,
            ),
        )

    def solve(self, z0: np.ndarray, target: np.ndarray, initial_controls: np.ndarray) -> DDPResult:
        """K_D's plan from z0 towards ``target`` (x_f), from ``initial_controls``."""
        return self.solver.solve(z0, initial_controls, parameters=np.asarray(target, float))
