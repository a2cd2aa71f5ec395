"""The oracle's second transcription: direct multiple shooting with RK4.

Beside the Hermite–Simpson collocation of :mod:`gaitstop.oracle.collocation`,
the same question (a way from (x0, τ0) to x* inside the cone) posed another
way, so that the two verdicts can be compared and a state either finds is
recoverable:

- nodes ``z_k = (q, q̇, τ)`` on ``N`` equal intervals, ``z_0`` the start;
  a command ``u_k`` held over each interval (zero-order hold, as the
  controllers command);
- ``z_{k+1} = RK4(z_k, u_k, T/N)`` with the explicit dynamics
  ``q̈ = D⁻¹(Bτ − n)`` of the symbolic twin and ``τ̇ = a (u − τ)``;
- at every node after the first the tightened cone and the ground clearance
  (the collocation's own rows, at the node's acceleration) and
  ``|u|, |τ| ≤`` the limits; ``z_N = (x*, u*)``, ``u_{N−1} = u*``;
- the collocation's cost and scaling.

The explicit dynamics make a larger expression than the implicit residual
the collocation uses, but the NLP has no acceleration variables and no
midpoints: fewer variables, a different path for IPOPT from the same guess.

The NLP's functions (the mapped steps' Jacobian and the Lagrangian's
Hessian) are compiled to C once per machine (:func:`gaitstop.codegen.compile_nlp`,
``-O1``): on RABBIT at 200 intervals a Hessian evaluation takes 19 ms against
180 ms in CasADi's VM, the same iterates; the build takes ~35 s (-O0: 14 s,
its Hessian 50 ms). One library serves every horizon, margin, bound and IPOPT
option, since they are parameters, bounds and options of the same functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.codegen import compile_nlp
from gaitstop.model.joint_limits import angle_bounds
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin

COMPILER_FLAGS = ("-O1", "-shared", "-fPIC")
"""The NLP's build flags (``-O1``, measured above against ``-O0``)."""


@dataclass(frozen=True)
class ShootingNLP:
    """The multiple-shooting NLP of one biped: solver, bounds and the model's rate.

    Attributes
    ----------
    solver : casadi.Function
        IPOPT on the scaled variables ``(Z, U)``; parameters
        ``(z0, T, margin, clearance_margin)``.
    bounds : dict
        ``lbx``, ``ubx``, ``lbg``, ``ubg``.
    rate : casadi.Function
        ``ż = f(z, u)`` in physical units.
    intervals : int
    """

    solver: ca.Function
    bounds: dict
    rate: ca.Function
    intervals: int


def shooting_rate(biped: StandingModel, actuator_bandwidth: float) -> ca.Function:
    """``f(z, u) = (q̇, D⁻¹(Bτ − n), a (u − τ))`` of the biped with its actuators."""
    n, m = biped.n_links, biped.n_inputs
    twin = SymbolicTwin(biped.pin_model)
    z, u = ca.SX.sym("z", 2 * n + m), ca.SX.sym("u", m)
    acceleration = ca.substitute(
        twin.acceleration, ca.vertcat(twin.q, twin.v, twin.u), z[: 2 * n + m]
    )
    rate = ca.vertcat(z[n : 2 * n], acceleration, actuator_bandwidth * (u - z[2 * n :]))
    return ca.Function("rate", [z, u], [rate])


def build_shooting(
    biped: StandingModel,
    settings,
    cone: ca.Function,
    torque_scale: np.ndarray,
    ipopt_options: dict,
) -> ShootingNLP:
    """The scaled multiple-shooting NLP (see the module docstring).

    Parameters
    ----------
    biped : StandingModel
    settings : OracleSettings
        ``shooting_intervals``, ``actuator_bandwidth``, ``settle_rate``, the
        cost weights and ``compiled`` are used.
    cone : casadi.Function
        ``cone(z, q̈, margin, clearance_margin)``: the rows ≤ 0 (the collocation's).
    torque_scale : numpy.ndarray
        N m per unit of the scaled torques and commands.
    ipopt_options : dict
        ``nlpsol`` options.

    Returns
    -------
    ShootingNLP
    """
    n, m = biped.n_links, biped.n_inputs
    nz, N = 2 * n + m, settings.shooting_intervals
    rate = shooting_rate(biped, settings.actuator_bandwidth)
    z, u, h = ca.SX.sym("z", nz), ca.SX.sym("u", m), ca.SX.sym("h")
    k1 = rate(z, u)
    k2 = rate(z + 0.5 * h * k1, u)
    k3 = rate(z + 0.5 * h * k2, u)
    k4 = rate(z + h * k3, u)
    step = ca.Function("rk4", [z, u, h], [z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    acceleration = ca.Function("acceleration", [z], [rate(z, ca.DM.zeros(m))[n : 2 * n]])

    unit = ca.DM(np.r_[np.ones(2 * n), torque_scale])
    Zs, Us = ca.MX.sym("Z", nz, N), ca.MX.sym("U", m, N)
    parameters = ca.MX.sym("p", nz + 3)
    z0, horizon = parameters[:nz], parameters[nz]
    margin, clearance_margin = parameters[nz + 1], parameters[nz + 2]
    Z = Zs * ca.repmat(unit, 1, N)
    U = Us * ca.repmat(ca.DM(torque_scale), 1, N)
    starts = ca.horzcat(z0, Z[:, : N - 1])
    ends = step.map(N)(starts, U, ca.repmat(horizon / N, 1, N))
    continuity = (ends - Z) / ca.repmat(unit, 1, N)
    # the path rows at each node after the first (q̈ depends on the state alone: τ is in it)
    rows = cone.map(N)(
        Z, acceleration.map(N)(Z), ca.repmat(margin, 1, N), ca.repmat(clearance_margin, 1, N)
    )

    x_star, u_star = biped.equilibrium, biped.equilibrium_input
    u_star_scaled = ca.DM(u_star / torque_scale)
    node_fractions = np.arange(1, N + 1) / N
    growth = np.exp(settings.settle_rate * node_fractions)
    time_weight = ca.DM(growth / growth.sum()).T
    state_error = Z[: 2 * n, :] - ca.repmat(ca.DM(x_star), 1, N)
    cost = (
        settings.state_weight * ca.sum2(time_weight * ca.sum1(state_error**2))
        + settings.effort_weight / N * ca.sumsqr(Us - ca.repmat(u_star_scaled, 1, N))
        + settings.smoothness_weight * ca.sumsqr(ca.diff(Us, 1, 1))
    )
    terminal = ca.vertcat(
        Zs[:, -1] - ca.DM(np.concatenate([x_star, u_star / torque_scale])),
        Us[:, -1] - u_star_scaled,
    )
    equalities = ca.vertcat(ca.vec(continuity), terminal)
    nlp = {
        "x": ca.vertcat(ca.vec(Zs), ca.vec(Us)),
        "p": parameters,
        "f": cost,
        "g": ca.vertcat(equalities, ca.vec(rows)),
    }
    # kept as MX over mapped step functions (not expanded to SX): each step's
    # derivatives are generated once and mapped, where the expanded graph of
    # N explicit RK4 steps took minutes and gigabytes to differentiate twice
    options = {**ipopt_options, "expand": False}
    if settings.compiled:
        solver = compile_nlp("recoverability_shooting", nlp, options, COMPILER_FLAGS)
    else:
        solver = ca.nlpsol("recoverability_shooting", "ipopt", nlp, options)
    z_lower, z_upper, limits = scaled_bounds(biped, settings.range_margin)
    n_equal, n_rows = equalities.numel(), rows.numel()
    bounds = {
        "lbx": np.concatenate([np.tile(z_lower, N), -np.tile(limits, N)]),
        "ubx": np.concatenate([np.tile(z_upper, N), np.tile(limits, N)]),
        "lbg": np.concatenate([np.zeros(n_equal), np.full(n_rows, -np.inf)]),
        "ubg": np.zeros(n_equal + n_rows),
    }
    return ShootingNLP(solver, bounds, rate, N)


def scaled_bounds(
    biped: StandingModel, range_margin: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both transcriptions' variable bounds: a scaled state's ``(lower, upper)`` and the
    scaled commands' limit.

    The state ``z = (q, q̇, τ / τ_scale)``: the angles within the joints' ranges
    (:func:`~gaitstop.model.joint_limits.angle_bounds`) by ``range_margin`` rad
    (at most a quarter of a range's width, and never past x*'s angle, which the
    last node must reach), the velocities free,
    the torques within ±1 of their limits (free where a limit is infinite);
    the commands within ±the returned limit.
    """
    n = biped.n_links
    limits = np.where(np.isfinite(biped.torque_limits), 1.0, np.inf)
    angle_lower, angle_upper = angle_bounds(biped)
    inside = np.minimum(range_margin, 0.25 * (angle_upper - angle_lower))
    upright = biped.equilibrium[:n]  # the last node is x*: never bounded off it
    angle_lower = angle_lower + np.minimum(inside, np.maximum(upright - angle_lower, 0.0))
    angle_upper = angle_upper - np.minimum(inside, np.maximum(angle_upper - upright, 0.0))
    lower = np.concatenate([angle_lower, np.full(n, -np.inf), -limits])
    upper = np.concatenate([angle_upper, np.full(n, np.inf), limits])
    return lower, upper, limits


def shooting_guess(node_states: np.ndarray, torque_scale: np.ndarray, n: int) -> np.ndarray:
    """The scaled initial guess from states at the nodes 0…N (the commands hold the torques).

    Parameters
    ----------
    node_states : numpy.ndarray
        ``z`` at the N + 1 nodes, shape (N + 1, nz), physical units.
    torque_scale : numpy.ndarray
    n : int
        Links of the chain.
    """
    scale = np.r_[np.ones(2 * n), torque_scale]
    commands = node_states[1:, 2 * n :] / torque_scale
    return np.concatenate([(node_states[1:] / scale).ravel(), commands.ravel()])


def shooting_nodes(
    nlp: ShootingNLP, values: np.ndarray, z0: np.ndarray, torque_scale: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(nodes, rates, commands)`` of a solution, physical units, at the N + 1 nodes.

    ``commands[k]`` is held from node k to node k + 1 (the last, u*, at x*);
    ``rates[k] = f(z_k, commands[k])``.
    """
    N = nlp.intervals
    nz = z0.size
    scale = np.r_[np.ones(2 * n), torque_scale]
    Z = values[: nz * N].reshape(N, nz) * scale
    U = values[nz * N :].reshape(N, -1) * torque_scale
    nodes = np.vstack([z0, Z])
    commands = np.vstack([U, U[-1]])
    rates = np.asarray(nlp.rate.map(N + 1)(nodes.T, commands.T)).T
    return nodes, rates, commands
