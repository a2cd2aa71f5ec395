"""The standing recovery as a CasADi optimal control problem (the MPC's planner model).

State ``z = (q, q̇, τ)``: the chain and the actuators' actual torques, with
``τ̇ = a (u − τ)``; control ``u`` the commanded torque. The step is RK4 over
one planner interval of the symbolic twin's dynamics, so with filtered
actuators the GRF ``F(q, q̇, τ)`` is a function of the state alone. Costs:

- running, per second: ``½ (‖q − q*‖²_{w_q} + ‖q̇‖²_{w_v} + ‖u − u*‖²_{w_u})``
  plus relaxed log barriers (weight ρ) on the tightened cone rows, scaled by
  the weight ``m g``, and on the torque limits, banded at x* (flat while a
  row keeps its value there, ``PlannerWeights.banded_barriers``) or
  recentred (no gradient there), so that the optimum stays at x*; and steep ones (their own ρ, δ) on
  the kinematic rows: the joint position limits (every finite range,
  :func:`joint_limit_rows`) and every joint and the tip above the ground by a
  clearance (the plants know no contact but the foot's: a plan through the
  floor, or past a range, is a fall). The ranges were first under the cone's
  barrier (δ = 0.05 rad): on RABBIT's 150 seeded post-impact states of the
  sweep (30 per level) the MPC passed a range in 11 runs and recovered 44;
  under the steep one 6 and 50, no run lost;
- terminal: the LQR cost-to-go ``½ δzᵀ P δz`` of the planner's own
  linearisation at ``(z*, u*)`` (discrete Riccati equation), so a finite
  horizon inherits the infinite-horizon regulator near x*, its stage cost the
  running cost's quadratic weights (or, with ``terminal_barriers``, the
  running cost's whole second-order expansion there); plus the barriers;
- optionally (``multipliers``): an augmented Lagrangian's term on the joint
  limits and the ground clearance, its multipliers parameters of each node
  (:mod:`gaitstop.control.multipliers` updates them between replans).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import solve_discrete_are

from gaitstop.control.margins import ConeMargins
from gaitstop.ddp.casadi_problem import (
    CasadiProblem,
    gauss_newton_cost,
    multiplier_cost,
    scaled_cost,
    with_barrier,
    with_terms,
)
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.ground_clearance import clearance_expressions
from gaitstop.model.joint_limits import joint_ranges
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin
from gaitstop.numbers import check_field_types


@dataclass(frozen=True)
class PlannerWeights:
    """Weights of the planner's running cost (per second, per unit²).

    Attributes
    ----------
    angle : float
        On ``(q − q*)``, per rad².
    velocity : float
        On ``q̇``, per (rad/s)².
    command : float
        On ``(u − u*) / u_s``, dimensionless; u_s the torque scale (the limit, or m g ℓ
        when that is smaller: ``StandingModel.torque_scale``).
    barrier : float
        ρ, on the relaxed log barriers of the cone and torque rows. 1000: at
        the earlier 100 the plan's own optimum crossed the cone (33 of
        RABBIT's 62 oracle-recoverable states had a plan more than 5 % of the
        weight outside the true cone in its first 0.1 s, converged or not;
        ``scripts/results/plan_consistency_rabbit.md``), so the filter, not
        the plan, kept the cone and the run followed a route the plan never
        priced. At 1000: 18 of 62 such plans; the MPC recovers 54 of the 62
        against 50, keeping every one on μ 0.25 and at ±10 % mass
        (``margins_rabbit.md``), and 23 of chain4's 100 seeded post-impact
        states against 6, the acrobot 21 against 23 (``barrier_study.md``).
    relaxation : float
        δ of the barriers: below this (a fraction of the weight for cone rows,
        of the limit for torque rows) the barrier turns quadratic.
    terminal_command : float
        Factor on the command weight in the terminal LQR only (its cost-to-go
        is the terminal cost); ``scripts/terminal_cost_study.py`` measures
        larger factors.
    terminal_barriers : bool
        Whether the terminal LQR's stage cost takes the barriers' curvature
        at x* beside the quadratic weights (:func:`terminal_factor`). Off by
        default (``MPCSettings.for_robot`` turns it on for a flat foot): on a
        point foot it recovers 8 of 10 pushes against 7, but RABBIT's standing
        MPC after walk → stop then slips (``scripts/terminal_cost_study.py``);
        on a flat foot it is what keeps the centre of pressure off the edges
        (5 of 5 humanoids recover against 2).
    clearance : float
        How high every joint and the chain's tip stay above the foot, as a
        fraction of the tip's upright height
        (:func:`~gaitstop.model.ground_clearance.clearance_expressions`).
    clearance_barrier : float
        ρ of the kinematic rows' barriers: the ground clearance and the joint ranges.
    clearance_relaxation : float
        δ of the kinematic rows' barriers (a fraction of the height for the
        clearance, rad for the ranges): small, so that a plan through the
        floor or past a range costs far more than any detour.
    banded_barriers : bool
        Whether every barrier row with room at x* is banded there
        (:func:`~gaitstop.ddp.casadi_problem.banded_barrier`): no value, slope or
        curvature while the row keeps its value at x*, so that near x* the plan
        is the quadratic cost's regulator; else recentred (no slope at x*, but
        the barrier's curvature ρ/c°² on each row, which at ρ 1000 outweighs
        the angle weights on the cone rows and slows the approach to x*).
        Banded by default (``MPCSettings.for_robot`` keeps a flat foot's
        recentred, whose terminal LQR prices that curvature): on RABBIT's 62
        oracle-recoverable states the MPC recovers 55 against 54, keeps 24/24
        on μ 0.25 and at −10 % mass and 22/24 at +10 %, and settles in 2.8 s
        against 3.5 s (median; ``scripts/results/margins_rabbit.md``).
    multiplier_penalty : float
        ρ of the augmented Lagrangian on the joint-limit and clearance rows,
        per second per unit row² (with ``MPCSettings.constraints="multipliers"``);
        the multipliers are capped at ρ (the slope of a whole unit's violation).
    """

    angle: float = 400.0
    velocity: float = 4.0
    command: float = 1.0
    barrier: float = 1000.0
    relaxation: float = 0.05
    terminal_command: float = 1.0
    terminal_barriers: bool = False
    clearance: float = 0.05
    clearance_barrier: float = 100.0
    clearance_relaxation: float = 0.01
    banded_barriers: bool = True
    multiplier_penalty: float = 1e4

    def __post_init__(self):
        check_field_types(self)
        if not (np.isfinite(self.terminal_command) and self.terminal_command > 0.0):
            raise SettingError("terminal_command", self.terminal_command, "must be finite and > 0")
        for name in ("angle", "velocity", "command", "barrier", "clearance_barrier"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise SettingError(name, value, "a planner weight must be finite and >= 0")
        for name in ("relaxation", "clearance_relaxation", "multiplier_penalty"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise SettingError(name, value, "must be finite and > 0")
        if not (np.isfinite(self.clearance) and 0.0 <= self.clearance < 1.0):
            raise SettingError("clearance", self.clearance, "a fraction of the height in [0, 1)")


def joint_limit_rows(biped: StandingModel, q: ca.SX) -> ca.SX:
    """Barrier rows ``angle − lower ≥ 0`` and ``upper − angle ≥ 0`` (rad) of every finite range.

    The ranges are :func:`~gaitstop.model.joint_limits.joint_ranges` (a flat
    foot's ankle, ``q0 − θ_f``, first), the plants' own: ±π included, where a
    link folds onto its neighbour (without those rows RABBIT's plans recovered
    22 of 131 basin states by turning the torso through the legs, up to 6 rad).
    A continuous joint (±inf) has none.
    """
    rows = []
    for joint in joint_ranges(biped):
        angle = q[joint.index] + joint.offset
        if np.isfinite(joint.minimum):
            rows.append(angle - joint.minimum)
        if np.isfinite(joint.maximum):
            rows.append(joint.maximum - angle)
    return ca.vertcat(*rows) if rows else ca.SX(0, 1)


def _rk4(field, z, u, h):
    k1 = field(z, u)
    k2 = field(z + 0.5 * h * k1, u)
    k3 = field(z + 0.5 * h * k2, u)
    k4 = field(z + h * k3, u)
    return z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def filtered_dynamics(
    biped: StandingModel,
    actuators: ActuatorModel,
    interval: ca.SX | float,
    twin: SymbolicTwin | None = None,
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(z, u, z⁺, F)``: symbols, the RK4 step over ``interval`` and the GRF ``F(z)``."""
    twin = twin or SymbolicTwin(biped.pin_model, biped.is_flat_footed)
    n, m = biped.n_links, biped.n_inputs
    q, v, tau = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("tau", m)
    u = ca.SX.sym("u", m)
    acceleration = ca.Function("acceleration", [twin.q, twin.v, twin.u], [twin.acceleration])
    grf = ca.Function("grf", [twin.q, twin.v, twin.u], [twin.grf])
    bandwidth = actuators.bandwidth

    def field(state, command):
        qs, vs, ts = state[:n], state[n : 2 * n], state[2 * n :]
        return ca.vertcat(vs, acceleration(qs, vs, ts), bandwidth * (command - ts))

    z = ca.vertcat(q, v, tau)
    return z, u, _rk4(field, z, u, interval), grf(q, v, tau)


@dataclass(frozen=True)
class StandingRows:
    """The pieces of the recovery problem every planner shares.

    Attributes
    ----------
    z, u, interval : casadi.SX
        State (q, q̇, τ), command and the interval length h.
    next_state : casadi.SX
        The RK4 step over h.
    residuals : casadi.SX
        ``(q − q*, q̇, (u − u*) / u_s)``; the running cost per second is
        ``½ Σ w r²`` with ``running_weights``.
    running_weights : numpy.ndarray
    cone_rows : casadi.SX
        ``(h − G F(z)) / (m g) ≥ 0``: the tightened cone and F_max, per unit weight.
    torque_rows : casadi.SX
        ``1 ∓ u / u_max ≥ 0``.
    limit_rows : casadi.SX
        Joint ranges, rad (:func:`joint_limit_rows`).
    clearance_rows : casadi.SX
        Heights of every joint and the tip above the clearance, per upright height.
    z_star, u_star : numpy.ndarray
    scale, limits : numpy.ndarray
        u_s and the finite torque limits (1e3 N m where there is none).
    """

    z: ca.SX
    u: ca.SX
    interval: ca.SX
    next_state: ca.SX
    residuals: ca.SX
    running_weights: np.ndarray
    cone_rows: ca.SX
    torque_rows: ca.SX
    limit_rows: ca.SX
    clearance_rows: ca.SX
    z_star: np.ndarray
    u_star: np.ndarray
    scale: np.ndarray
    limits: np.ndarray


def standing_rows(
    biped: StandingModel,
    actuators: ActuatorModel,
    margins: ConeMargins,
    weights: PlannerWeights,
    twin: SymbolicTwin | None = None,
) -> StandingRows:
    """The dynamics, residuals and constraint rows of the recovery to x*."""
    n, m = biped.n_links, biped.n_inputs
    interval = ca.SX.sym("h")
    z, u, next_state, force = filtered_dynamics(biped, actuators, interval, twin)
    q, v = z[:n], z[n : 2 * n]
    x_star, u_star = biped.equilibrium, biped.equilibrium_input
    limits = np.where(np.isfinite(actuators.torque_limits), actuators.torque_limits, 1e3)
    scale = np.minimum(limits, biped.torque_scale)
    G, h = margins.contact_inequalities(biped)
    weight = biped.total_mass * biped.gravity
    row_scale = np.full(h.size, weight)
    wrench = force
    if biped.is_flat_footed:  # the ankle's actual torque, and its pressure rows per foot length
        wrench = ca.vertcat(force, z[2 * n])
        row_scale[-2:] *= biped.foot.length
    return StandingRows(
        z=z,
        u=u,
        interval=interval,
        next_state=next_state,
        residuals=ca.vertcat(q - x_star[:n], v, (u - u_star) / scale),
        running_weights=np.concatenate(
            [np.full(n, weights.angle), np.full(n, weights.velocity), np.full(m, weights.command)]
        ),
        cone_rows=(ca.DM(h) - ca.mtimes(ca.DM(G), wrench)) / ca.DM(row_scale),
        torque_rows=ca.vertcat(1.0 - u / ca.DM(limits), 1.0 + u / ca.DM(limits)),
        limit_rows=joint_limit_rows(biped, q),
        clearance_rows=clearance_expressions(biped, q) - weights.clearance,
        z_star=np.concatenate([x_star, u_star]),
        u_star=u_star,
        scale=scale,
        limits=limits,
    )


def running_cost(pieces: StandingRows, weights: PlannerWeights) -> tuple:
    """The running cost per second in (z, u), and the kinematic barrier's pieces.

    Returns
    -------
    cost : tuple
        ``(L, [L_z, L_u], [[L_zz, L_zu], [L_uz, L_uu]])``: the quadratic
        residuals plus the recentred barriers of the cone and torque rows and
        of the kinematic rows (joint ranges, clearance).
    centre : numpy.ndarray
        The cone and torque rows at (z*, u*).
    clearance : tuple
        ``(rows, ρ, δ, rows at z*, banded)`` of the kinematic rows' barrier.
    """
    z, u = pieces.z, pieces.u
    rows = ca.vertcat(pieces.cone_rows, pieces.torque_rows)
    centre = np.array(ca.Function("rows", [z, u], [rows])(pieces.z_star, pieces.u_star)).ravel()
    kinematic = ca.vertcat(pieces.limit_rows, pieces.clearance_rows)
    clearance = (
        kinematic,
        weights.clearance_barrier,
        weights.clearance_relaxation,
        np.array(ca.Function("kinematic", [z], [kinematic])(pieces.z_star)).ravel(),
        weights.banded_barriers,
    )
    cost = with_barrier(
        gauss_newton_cost(
            [z, u],
            pieces.residuals,
            pieces.running_weights,
            rows,
            weights.barrier,
            weights.relaxation,
            centre,
            weights.banded_barriers,
        ),
        [z, u],
        *clearance,
    )
    return cost, centre, clearance


def terminal_factor(
    pieces: StandingRows, terminal_interval: float, weights: PlannerWeights
) -> np.ndarray:
    """L with ``L Lᵀ = P``: the planner's LQR cost-to-go ``½ δzᵀ P δz`` at (z*, u*).

    The LQR's stage cost is the running cost's own second-order expansion at
    (z*, u*) over one interval: the quadratic weights and, with
    ``weights.terminal_barriers``, the barriers' curvature there, so the
    cost-to-go prices what the running cost prices near x*: the command and
    its limits, the GRF's distance to the cone (which is what makes τ
    costly) and the joint limits. The same rule for every robot; the
    expansion is the Gauss-Newton one, positive semi-definite.
    """
    n = (pieces.residuals.numel() - pieces.u.numel()) // 2
    z, u, h = pieces.z, pieces.u, pieces.interval
    jacobians = ca.Function(
        "AB", [z, u, h], [ca.jacobian(pieces.next_state, z), ca.jacobian(pieces.next_state, u)]
    )
    A, B = (np.array(J) for J in jacobians(pieces.z_star, pieces.u_star, terminal_interval))
    torque_floor = np.diag(np.concatenate([np.zeros(2 * n), np.full(u.numel(), 1e-6)]))
    if weights.terminal_barriers:
        (_, _, hessian), _, _ = running_cost(pieces, weights)
        blocks = ca.Function("H", [z, u], [hessian[0][0], hessian[0][1], hessian[1][1]])
        Q, S, R = (np.array(H) for H in blocks(pieces.z_star, pieces.u_star))
    else:
        Q = np.diag(
            np.concatenate(
                [np.full(n, weights.angle), np.full(n, weights.velocity), np.zeros(u.numel())]
            )
        )
        S = np.zeros((z.numel(), u.numel()))
        R = np.diag(weights.command / pieces.scale**2)
    Q, R = Q + torque_floor, R * weights.terminal_command
    P = solve_discrete_are(
        A, B, terminal_interval * Q, terminal_interval * R, s=terminal_interval * S
    )
    return np.linalg.cholesky(0.5 * (P + P.T))


def held_rows(pieces: StandingRows) -> tuple[ca.SX, ca.SX, np.ndarray]:
    """The rows the multipliers hold: ``(running, terminal, terminal_index)``.

    The kinematic rows, functions of the configuration alone: the
    joint ranges and the ground clearance of every joint and the tip (at
    nodes 0..N−1), the clearance at node N, ``running[terminal_index]``. A
    plan can always keep them given time, unlike the cone's rows, which the
    actuators' lag can leave out of reach for the first nodes (an augmented
    Lagrangian on those pushed the commands to their limits and slipped more
    often: ``scripts/results/planner_routes.md``). The multipliers of
    :func:`standing_problem` with ``multipliers=True`` follow this order.
    """
    running = ca.vertcat(pieces.limit_rows, pieces.clearance_rows)
    clearance = pieces.clearance_rows.numel()
    index = running.numel() - clearance + np.arange(clearance)
    return running, pieces.clearance_rows, index


def standing_problem(
    biped: StandingModel,
    actuators: ActuatorModel,
    margins: ConeMargins,
    horizon: int,
    terminal_interval: float,
    weights: PlannerWeights,
    twin: SymbolicTwin | None = None,
    multipliers: bool = False,
) -> CasadiProblem:
    """The recovery problem to x* over ``horizon`` intervals.

    The problem's first parameter is the length h of each interval (s), given
    node by node, so the grid can be fine where the GRF changes fast (the
    first tens of milliseconds) and coarse further out; costs are per second.
    With ``multipliers`` every node's parameters go on with one multiplier
    per row of :func:`held_rows` (the terminal node reads those of its rows),
    and the cost takes the augmented Lagrangian's term
    (:func:`~gaitstop.ddp.casadi_problem.multiplier_cost`, ρ
    ``weights.multiplier_penalty``) beside the barriers: the barriers shape
    the plan inside, the multipliers, updated between replans, hold the
    joint limits and the ground clearance a plan would cross.

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
        Finite bandwidth.
    margins : ConeMargins
        The tightened cone the plan keeps to.
    horizon : int
    terminal_interval : float
        h of the LQR whose cost-to-go is the terminal cost, s.
    weights : PlannerWeights
    twin : SymbolicTwin, optional
        Reuse a built twin.
    multipliers : bool
        Whether the rows have multipliers (parameters ``(h, λ)``, else ``h``).
    """
    pieces = standing_rows(biped, actuators, margins, weights, twin)
    z, u, interval, next_state = pieces.z, pieces.u, pieces.interval, pieces.next_state
    z_star = pieces.z_star
    cone_rows = pieces.cone_rows
    cost, centre, clearance = running_cost(pieces, weights)
    factor = terminal_factor(pieces, terminal_interval, weights)
    terminal = gauss_newton_cost(
        [z],
        ca.mtimes(ca.DM(factor.T), z - z_star),
        np.ones(z_star.size),
        cone_rows,
        terminal_interval * weights.barrier,
        weights.relaxation,
        centre[: cone_rows.numel()],
        weights.banded_barriers,
    )
    terminal = with_barrier(
        terminal, [z], clearance[0], terminal_interval * weights.clearance_barrier, *clearance[2:]
    )
    parameters = interval
    if multipliers:
        running_rows, terminal_rows, index = held_rows(pieces)
        held = ca.SX.sym("multipliers", running_rows.numel())
        penalty = weights.multiplier_penalty
        cost = with_terms(cost, multiplier_cost([z, u], running_rows, held, penalty))
        terminal_term = multiplier_cost([z], terminal_rows, held[index.tolist()], penalty)
        terminal = with_terms(terminal, scaled_cost(terminal_term, terminal_interval))
        parameters = ca.vertcat(interval, held)
    return CasadiProblem(
        z,
        u,
        next_state,
        scaled_cost(cost, interval),
        terminal,
        horizon,
        -actuators.torque_limits,
        actuators.torque_limits,
        parameters=parameters,
        time_step=terminal_interval,
    )
