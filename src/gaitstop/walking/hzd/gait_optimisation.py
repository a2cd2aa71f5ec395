"""Periodic HZD gaits by optimisation over the zero dynamics (CasADi + IPOPT).

Why the zero dynamics rather than collocation on the full dynamics: on the
surface Z the single support is the quadrature ζ(θ) = ζ⁺ + ∫ dζ/dθ
(:mod:`gaitstop.walking.hzd.zero_dynamics`), so the decision variables are only
the Bézier coefficients α, the touchdown phase θ⁻ and ζ⁻ (≈ 30 for RABBIT)
with no dynamics defects, and every gait it returns is exactly invariant and
periodic for the closed loop (Westervelt et al. §6.6). For RABBIT it
converged from the same crude initial guess (:func:`initial_guess`) in about
40 IPOPT iterations (5-12 s) at every speed tried, 0.4 to 1.0 m/s.

Constraints, at the 2N + 1 Simpson points of the step and at the impact:

- impact invariance (Westervelt et al. §6.4): α_0 = h0(R q⁻) and α_1 fixed
  by the post-impact velocity, so that x⁺ lies on Z;
- periodicity: ζ at touchdown equals ζ⁻, with ζ⁺ = δ² ζ⁻ (the fixed point of
  the restricted Poincaré map), δ² below a bound (its stability);
- the swing foot on the ground at θ⁻, moving down, above a clearance profile
  during the step; the old stance foot lifting at the impact;
- torques within a fraction of the limits; the stance GRF in the friction
  cone with a margin, |F_T| ≤ (μ − margin) F_N, and F_N above a floor; the
  impact impulse in the same cone;
- joint and torso bounds; θ̇ above a floor (the step is completed), θ̇⁺ > 0
  and I(θ) = σ/θ̇ of one sign (the zero dynamics stay regular);
- the average speed (step length / step duration) equal to the target.

The cost is the integral of ‖u‖² over the step per metre walked.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.errors import SettingError
from gaitstop.numbers import check_field_types
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics, cumulative_simpson
from gaitstop.walking.model.walker import Walker


@dataclass(frozen=True)
class GaitSpec:
    """What a gait must satisfy.

    Attributes
    ----------
    speed : float
        Average walking speed, m/s.
    degree : int
        Bézier degree M.
    intervals : int
        N Simpson intervals over the step (2N + 1 constraint points).
    friction_margin : float
        |F_T| ≤ (μ − margin) F_N in single support and at the impact.
    min_normal_force : float
        F_N floor in single support, N.
    clearance : float
        Swing-foot height at mid-step, m; the floor is clearance · 16 s²(1 − s)².
    torque_fraction : float
        |u| ≤ fraction × the torque limits.
    touchdown_speed : float
        The swing foot comes down at least this fast, m/s.
    lift_speed : float
        The old stance foot leaves the ground at least this fast, m/s.
    min_phase_rate : float
        θ̇ floor through the step, rad/s.
    max_restricted_eigenvalue : float
        Bound on δ², the restricted Poincaré map's eigenvalue.
    joint_bounds : tuple of (float, float), optional
        Per actuated joint (q[1:]), rad; None: unbounded.
    torso_bounds : (float, float)
        The torso's absolute angle from upright, rad.
    knee_bend : float
        Initial guess only: the joint next to each foot at touchdown, rad.
    step_length_guess : float
        Initial guess only, m.
    """

    speed: float
    degree: int = 6
    intervals: int = 20
    friction_margin: float = 0.05
    min_normal_force: float = 50.0
    clearance: float = 0.05
    torque_fraction: float = 0.95
    touchdown_speed: float = 0.05
    lift_speed: float = 0.01
    min_phase_rate: float = 0.2
    max_restricted_eigenvalue: float = 0.9
    joint_bounds: tuple[tuple[float, float], ...] | None = None
    torso_bounds: tuple[float, float] = (-0.3, 0.3)
    knee_bend: float = -0.3
    step_length_guess: float = 0.4

    def __post_init__(self):
        check_field_types(self)
        if not self.speed > 0.0:
            raise SettingError("speed", self.speed, "a walking speed > 0 m/s")
        if self.degree < 4:
            raise SettingError("degree", self.degree, "a Bézier degree ≥ 4")
        if self.intervals < 2:
            raise SettingError("intervals", self.intervals, "at least 2")


@dataclass(frozen=True)
class GaitSolution:
    """The optimiser's gait and what it predicts.

    Attributes
    ----------
    constraints : VirtualConstraints
    zeta_minus : float
        ζ⁻ = σ⁻²/2 at touchdown, (kg m²/s)².
    post_impact_state : numpy.ndarray
        x⁺ on Z (2n,), the fixed point the optimiser predicts.
    step_length, step_duration, cost : float
        m, s, (N m)² s / m.
    restricted_eigenvalue : float
        δ².
    success : bool
        IPOPT's verdict.
    status : str
        IPOPT's return status.
    iterations : int
    """

    constraints: VirtualConstraints
    zeta_minus: float
    post_impact_state: np.ndarray
    step_length: float
    step_duration: float
    cost: float
    restricted_eigenvalue: float
    success: bool
    status: str
    iterations: int


def initial_guess(walker: Walker, spec: GaitSpec) -> np.ndarray:
    """A crude symmetric gait: decision vector (α flattened column-wise, θ⁻, ζ⁻).

    At touchdown the stance and swing legs lean by ∓a (a from
    ``spec.step_length_guess``), the joints next to the feet bent by
    ``spec.knee_bend``, the torso upright; the actuated joints go linearly from
    the relabelled touchdown posture to it, the swing leg's distal joint bending
    twice as much at mid-step. ζ⁻ is the target speed's, raised if need be so
    that ζ stays above the θ̇ floor through the step after the guess's impact.
    """
    chain = walker.chain
    n, legs = chain.n_links, chain.joints_per_leg
    leg_length = float(
        np.sum(np.linalg.norm(np.diff(chain.joint_points[: legs + 1], axis=0), axis=1))
    )
    lean = float(np.arcsin(min(0.9, spec.step_length_guess / (2.0 * leg_length))))
    bend = spec.knee_bend
    angles = np.zeros(n)
    angles[:legs] = -lean - bend / 2.0
    angles[0] = -lean + bend / 2.0
    angles[legs + 1 :] = lean - bend / 2.0
    angles[-1] = lean + bend / 2.0
    q_minus = np.concatenate([[angles[0]], np.diff(angles) / chain.joint_directions[1:]])
    q_plus = walker.relabelling @ q_minus
    s = np.linspace(0.0, 1.0, spec.degree + 1)
    alpha = np.outer(q_plus[1:], 1.0 - s) + np.outer(q_minus[1:], s)
    alpha[-1] += bend * np.sin(np.pi * s)
    theta_minus = walker.phase(q_minus)
    flat = alpha.reshape(-1, order="F")
    dynamics = ZeroDynamics(walker, spec.degree)
    impact = dynamics.impact(flat, theta_minus)
    theta_plus, delta, inertia = (float(impact[index]) for index in (0, 7, 8))
    s = np.linspace(0.0, 1.0, 2 * spec.intervals + 1)
    integrand = np.array(dynamics.integrand.map(s.size)(flat, theta_plus, theta_minus, s)).ravel()
    gained = cumulative_simpson(integrand, (theta_minus - theta_plus) / spec.intervals)
    floor = (spec.min_phase_rate * inertia) ** 2
    zeta = max(0.5 * (inertia * spec.speed / leg_length) ** 2, (floor - gained.min()) / delta**2)
    return np.concatenate([flat, [theta_minus, zeta]])


def optimise_gait(
    walker: Walker,
    spec: GaitSpec,
    guess: np.ndarray | None = None,
    *,
    verbose: bool = False,
    max_iterations: int = 3000,
) -> GaitSolution:
    """Solve for a periodic gait at ``spec.speed``.

    Parameters
    ----------
    walker : Walker
    spec : GaitSpec
    guess : numpy.ndarray, optional
        Decision vector (α column-wise, θ⁻, ζ⁻); default :func:`initial_guess`.
    verbose : bool
        Print IPOPT's iterations.
    max_iterations : int

    Returns
    -------
    GaitSolution
    """
    n, degree, intervals = walker.n_links, spec.degree, spec.intervals
    dynamics = ZeroDynamics(walker, degree)
    guess = initial_guess(walker, spec) if guess is None else np.asarray(guess, dtype=float)
    size = (n - 1) * (degree + 1)
    decision = ca.MX.sym("w", size + 2)
    alpha_flat, theta_minus, zeta_minus = decision[:size], decision[size], decision[size + 1]
    alpha = ca.reshape(alpha_flat, n - 1, degree + 1)
    c = ca.DM(walker.phase_coefficients)
    (theta_plus, q_minus, q_plus, v_plus, impulse, lift, foot_rate, delta, sigma_minus) = (
        dynamics.impact(alpha_flat, theta_minus)
    )
    span = theta_minus - theta_plus
    rate_minus = ca.sqrt(2.0 * zeta_minus) / ca.fabs(sigma_minus)

    points = 2 * intervals + 1
    s = np.linspace(0.0, 1.0, points)
    repeat = [ca.repmat(value, 1, points) for value in (alpha_flat, theta_plus, theta_minus)]
    integrand = dynamics.integrand.map(points)(*repeat, ca.DM(s).T)
    zeta = delta**2 * zeta_minus + cumulative_simpson(integrand.T, span / intervals)
    q, _, torque, grf, foot, time_per_phase, inertia = dynamics.node.map(points)(
        *repeat, ca.DM(s).T, zeta.T
    )
    duration = cumulative_simpson(time_per_phase.T, span / intervals)[-1]
    effort = cumulative_simpson((ca.sum1(torque**2) * time_per_phase).T, span / intervals)[-1]
    step_length = dynamics.twin.functions["swing_foot"](q_minus)[0]
    sign = 1.0 if float(dynamics.impact(guess[:size], guess[size])[-1]) > 0.0 else -1.0

    constraints: list[tuple[ca.MX, float | np.ndarray, float | np.ndarray]] = []

    def add(expression, lower, upper):
        constraints.append((expression, lower, upper))

    margin = walker.friction_cone.mu - spec.friction_margin
    add(alpha[:, 0] - q_plus[1:], 0.0, 0.0)
    add(
        alpha[:, 1] - alpha[:, 0] - span / degree * v_plus[1:] / ca.mtimes(c.T, v_plus),
        0.0,
        0.0,
    )
    add(dynamics.twin.functions["swing_foot"](q_minus)[1], 0.0, 0.0)
    add(ca.mtimes(c.T, v_plus), 0.1, np.inf)
    add(margin * impulse[1] - impulse[0], 0.0, np.inf)
    add(margin * impulse[1] + impulse[0], 0.0, np.inf)
    add(lift[1] * rate_minus, spec.lift_speed, np.inf)
    add(foot_rate[1] * rate_minus, -np.inf, -spec.touchdown_speed)
    add(zeta[-1] - zeta_minus, 0.0, 0.0)
    add(delta**2, 0.0, spec.max_restricted_eigenvalue)
    add(step_length - spec.speed * duration, 0.0, 0.0)
    add(step_length, 0.05, np.inf)
    add(2.0 * zeta.T - (spec.min_phase_rate * inertia) ** 2, 0.0, np.inf)
    add(sign * inertia, 0.1, np.inf)
    limits = np.repeat(spec.torque_fraction * walker.torque_limits, points)
    add(ca.vec(torque.T), -limits, limits)
    add(margin * grf[1, :] - grf[0, :], 0.0, np.inf)
    add(margin * grf[1, :] + grf[0, :], 0.0, np.inf)
    add(grf[1, :], spec.min_normal_force, np.inf)
    floor = spec.clearance * 16.0 * s**2 * (1.0 - s) ** 2
    add(foot[1, 1:-1], floor[1:-1], np.inf)
    torso = walker.chain.torso
    directions = ca.DM(walker.chain.joint_directions[: torso + 1]).T
    add(ca.mtimes(directions, q[: torso + 1, :]), *spec.torso_bounds)
    if spec.joint_bounds is not None:
        bounds = np.asarray(spec.joint_bounds, dtype=float)
        add(ca.vec(q[1:, :].T), np.repeat(bounds[:, 0], points), np.repeat(bounds[:, 1], points))

    expressions = [ca.vec(expression) for expression, _, _ in constraints]
    lower = np.concatenate(
        [np.broadcast_to(lo, e.shape[0]) for e, (_, lo, _) in zip(expressions, constraints)]
    )
    upper = np.concatenate(
        [np.broadcast_to(up, e.shape[0]) for e, (_, _, up) in zip(expressions, constraints)]
    )
    cost = effort / step_length * 1e-3
    problem = {"x": decision, "f": cost, "g": ca.vertcat(*expressions)}
    options = {
        "ipopt.max_iter": max_iterations,
        "ipopt.tol": 1e-9,
        "ipopt.constr_viol_tol": 1e-10,
        "ipopt.print_level": 5 if verbose else 0,
        "print_time": verbose,
    }
    solver = ca.nlpsol("gait", "ipopt", problem, options)
    bounds_x = np.full(size + 2, np.inf)
    lower_x = -bounds_x.copy()
    lower_x[size + 1] = 1e-6
    result = solver(x0=guess, lbg=lower, ubg=upper, lbx=lower_x, ubx=bounds_x)
    stats = solver.stats()
    solution = np.array(result["x"]).ravel()
    report = ca.Function("report", [decision], [theta_plus, step_length, duration, delta**2, cost])
    theta_p, length, time, eigenvalue, final_cost = (float(value) for value in report(solution))
    virtual = VirtualConstraints(
        coefficients=solution[:size].reshape(n - 1, degree + 1, order="F"),
        theta_plus=theta_p,
        theta_minus=float(solution[size]),
        phase_coefficients=walker.phase_coefficients.copy(),
    )
    post_impact = _post_impact_state(virtual, solution[size + 1], eigenvalue, dynamics)
    return GaitSolution(
        constraints=virtual,
        zeta_minus=float(solution[size + 1]),
        post_impact_state=post_impact,
        step_length=length,
        step_duration=time,
        cost=final_cost * 1e3,
        restricted_eigenvalue=eigenvalue,
        success=bool(stats["success"]),
        status=str(stats["return_status"]),
        iterations=int(stats["iter_count"]),
    )


def _post_impact_state(
    constraints: VirtualConstraints, zeta_minus: float, eigenvalue: float, dynamics: ZeroDynamics
) -> np.ndarray:
    """x⁺ on Z: phase θ⁺ and θ̇⁺ = √(2 ζ⁺)/|I(θ⁺)|, ζ⁺ = δ² ζ⁻."""
    alpha = constraints.coefficients.reshape(-1, order="F")
    zeta_plus = eigenvalue * zeta_minus
    inertia = float(
        dynamics.node(alpha, constraints.theta_plus, constraints.theta_minus, 0.0, zeta_plus)[-1]
    )
    return constraints.surface_state(
        constraints.theta_plus, np.sqrt(2.0 * zeta_plus) / abs(inertia)
    )
