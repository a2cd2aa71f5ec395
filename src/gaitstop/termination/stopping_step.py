"""The stopping step: virtual constraints that bring the swing leg to the stance leg (eq. 38).

At the stop command t_c (phase θ_c, state x_c) the walking constraints are
replaced, for the rest of the step, by Bézier constraints of their own,
``y = q[1:] − h_s(θ)`` over θ ∈ [θ_c, θ_g], optimised by IPOPT over their
zero dynamics (as :mod:`gaitstop.walking.hzd.gait_optimisation` does for a
gait). Decision variables: the free Bézier coefficients and the touchdown
phase θ_g.

- No jump at t_c: α_0, α_1, α_2 reproduce the measured q[1:], its phase
  slope q̇[1:]/θ̇ and the walking constraints' curvature at θ_c, so y = ẏ = 0
  there and the torque is continuous; the zero dynamics start from the
  measured angular momentum about the stance foot.
- Eq. 38 at t_g: the last coefficient puts the legs in identical
  configurations (``R q = q``: each swing joint equal to its stance mirror),
  which puts the swing foot at the stance foot.
- A soft touchdown: the swing foot comes down (at least ``touchdown_speed``)
  no faster than ``landing_speed`` in all; the impulsive GRF strictly inside
  the friction cone (eq. 9-10) at the legs-together contact (the total
  impulse on the one point the feet share) and on the landing foot.
- Through the step: torques within a fraction of the limits, the stance GRF
  inside the cone with a margin and above a normal-force floor, the swing
  foot above a clearance profile, the torso and knees within bounds, the
  phase rate above a floor, a bounded duration.
- At the hand-over (t_g⁺, the standing model with the walking torques carried
  over, since actuators cannot jump): the GRF inside the cone with a margin.

The cost is the squared capture-point offset of the legs-together robot right
after the touchdown, ``ξ = x_c + ẋ_c / ω`` (ω = √(g / z_c), centre of mass
relative to the feet): a robot on one point foot comes to rest above it only
when ξ is near zero; plus small terms on the standing state's distance from
upright and on the effort. A step whose optimum leaves |ξ| above
``max_capture_offset`` is infeasible (the problem bounds it): too late to
stop in this step.

Why the stance foot's own impulse is not bounded: with both feet held at one
point, the impulse that stops the legs' relative motion is equal and
opposite on the two feet (a squeeze through the shared point); for RABBIT no
landing direction makes both feet's rigid-impact impulses compressive. The
legs-together model sees only their sum (the thesis's equal sharing,
§3.3.1), which is what eq. 9-10 bound here; the landing is kept slow so that
the squeeze is small.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin
from gaitstop.numbers import check_field_types
from gaitstop.termination.legs_together import LegsTogether
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics, cumulative_simpson
from gaitstop.walking.model.walker import Walker

ACCEPTED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT statuses that count as a stopping step."""


@dataclass(frozen=True)
class StoppingSpec:
    """What a stopping step must satisfy, and how it is weighed.

    Attributes
    ----------
    degree : int
        Bézier degree M of the stopping constraints (≥ 5).
    intervals : int
        Simpson intervals over the step.
    friction_margin : float
        |F_T| ≤ (μ − margin) F_N for the stance GRF, the impulses and the
        hand-over GRF.
    min_normal_force : float
        F_N floor through the step and at the hand-over, N.
    normal_force_margin : float
        F_N ≤ F_max − margin at the Simpson points, N (between them the force
        can peak higher).
    torque_fraction : float
        |u| ≤ fraction × the walker's torque limits.
    clearance : float
        Swing-foot height floor at mid-step, m (profile clearance · 16 s²(1 − s)²).
    touchdown_speed : float
        The swing foot comes down at least this fast at t_g, m/s.
    landing_speed : float
        Bound on the swing foot's speed at t_g, m/s (a soft touchdown).
    min_phase_rate : float
        θ̇ floor through the step, rad/s.
    max_duration : float
        s.
    torso_bounds : (float, float)
        The torso's absolute angle from upright, rad.
    min_knee_bend : float
        The joints next to the feet stay bent at least this much (their
        walking sign), rad.
    end_knee_bend : float
        ... and at least this much at t_g (straight legs make the two-foot
        contact singular), rad.
    max_capture_offset : float
        |ξ| bound after the touchdown, m (beyond: too late to stop).
    capture_scale : float
        ξ is weighed as (ξ / scale)², m.
    state_weight : float
        Weight of ‖x_s − x*‖² of the standing state at t_g⁺.
    effort_weight : float
        Weight of ∫‖u‖² dt, 1/(N² m² s).
    max_iterations : int
        IPOPT iterations.
    """

    degree: int = 8
    intervals: int = 20
    friction_margin: float = 0.05
    min_normal_force: float = 50.0
    normal_force_margin: float = 100.0
    torque_fraction: float = 0.95
    clearance: float = 0.02
    touchdown_speed: float = 0.02
    landing_speed: float = 0.05
    min_phase_rate: float = 0.05
    max_duration: float = 1.5
    torso_bounds: tuple[float, float] = (-0.3, 0.3)
    min_knee_bend: float = 0.05
    end_knee_bend: float = 0.3
    max_capture_offset: float = 0.08
    capture_scale: float = 0.1
    state_weight: float = 1.0
    effort_weight: float = 1e-5
    max_iterations: int = 200

    def __post_init__(self):
        check_field_types(self)
        if self.degree < 5:
            raise SettingError("degree", self.degree, "a Bézier degree ≥ 5")
        if self.intervals < 2:
            raise SettingError("intervals", self.intervals, "at least 2")
        if not 0.0 < self.touchdown_speed <= self.landing_speed:
            raise SettingError(
                "touchdown_speed",
                self.touchdown_speed,
                f"in (0, landing_speed={self.landing_speed}]",
            )


@dataclass(frozen=True)
class StoppingPlan:
    """The optimiser's stopping step and what it predicts.

    Attributes
    ----------
    constraints : VirtualConstraints
        θ⁺ = θ_c (the stop command), θ⁻ = θ_g (the touchdown).
    feasible : bool
        IPOPT converged: a stopping step exists from x_c.
    status : str
        IPOPT's return status.
    iterations : int
    solve_time : float
        Wall time of the solve, s.
    duration : float
        t_g − t_c on the zero dynamics, s.
    capture_offset : float
        ξ after the touchdown, m.
    standing_state : numpy.ndarray
        The predicted standing state at t_g⁺ (2(k + 1),).
    standing_torque : numpy.ndarray
        The predicted actuator torques carried over to the standing model at t_g, N m.
    impulse : numpy.ndarray
        The predicted total impulse at the feet, (F_T, F_N), N s.
    """

    constraints: VirtualConstraints
    feasible: bool
    status: str
    iterations: int
    solve_time: float
    duration: float
    capture_offset: float
    standing_state: np.ndarray
    standing_torque: np.ndarray
    impulse: np.ndarray


def _bend_sign(q: np.ndarray) -> float:
    """The sign of the bend of the joint next to the stance foot (−1 when straight)."""
    return float(np.sign(q[1])) if q[1] != 0.0 else -1.0


class StoppingPlanner:
    """The stopping-step NLP of a walker, built once and solved at each stop command.

    Parameters
    ----------
    walker : Walker
    biped : StandingModel
        The same robot with its legs together.
    spec : StoppingSpec, optional

    Notes
    -----
    Building compiles the problem (a few seconds); :meth:`plan` then solves it
    for the measured state at the stop command.
    """

    def __init__(self, walker: Walker, biped: StandingModel, spec: StoppingSpec | None = None):
        self.walker = walker
        self.biped = biped
        self.spec = StoppingSpec() if spec is None else spec
        self.legs = LegsTogether(walker, biped)
        self._build()

    def _end_column(self, stance_values: ca.SX) -> ca.SX:
        """α_M with identical legs from the stance-leg values (joints 1..k)."""
        chain = self.walker.chain
        directions = chain.joint_directions
        column = [None] * self.walker.n_inputs
        for joint in range(1, chain.joints_per_leg + 1):
            mirror = chain.mirror_joint(joint)
            column[joint - 1] = stance_values[joint - 1]
            column[mirror - 1] = -directions[joint] / directions[mirror] * stance_values[joint - 1]
        return ca.vertcat(*column)

    def _touchdown(self) -> ca.Function:
        """(q⁻, q̇⁻, u⁻) → (total impulse, swing impulse, swing-foot velocity, x_s⁺, u_s, ξ)."""
        walker, legs = self.walker, self.legs
        n = walker.n_links
        functions = self._dynamics.twin.functions
        q, v, u = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("u", n - 1)
        mass = functions["extended_mass_matrix"](q)
        contacts = ca.vertcat(
            ca.horzcat(ca.DM.eye(2), ca.DM.zeros(2, n)), functions["swing_foot_jacobian"](q)
        )
        kkt = ca.vertcat(ca.horzcat(mass, -contacts.T), ca.horzcat(contacts, ca.DM.zeros(4, 4)))
        rhs = ca.vertcat(ca.mtimes(mass, ca.vertcat(0.0, 0.0, v)), ca.DM.zeros(4))
        solution = ca.solve(kkt, rhs)
        v_plus = solution[2 : n + 2]
        stance_impulse, swing_impulse = solution[n + 2 : n + 4], solution[n + 4 : n + 6]
        foot_velocity = ca.mtimes(functions["swing_foot_jacobian"](q)[:, 2:], v)
        embedding = ca.DM(legs.embedding)
        inertia = functions["mass_matrix"](q)
        standing_velocity = ca.solve(
            ca.mtimes([embedding.T, inertia, embedding]),
            ca.mtimes([embedding.T, inertia, v_plus]),
        )
        configuration = ca.DM(legs.configuration_offset) + ca.mtimes(
            ca.DM(legs.configuration_matrix), q
        )
        standing_torque = ca.mtimes(embedding.T, ca.vertcat(0.0, u))[1:]
        com = functions["com"](q)
        com_velocity = ca.mtimes(ca.jacobian(com, q), v_plus)
        capture = com[0] + com_velocity[0] / ca.sqrt(walker.gravity / com[1])
        return ca.Function(
            "touchdown",
            [q, v, u],
            [
                stance_impulse + swing_impulse,
                swing_impulse,
                foot_velocity,
                ca.vertcat(configuration, standing_velocity),
                standing_torque,
                capture,
            ],
        )

    def _build(self) -> None:
        walker, biped, spec = self.walker, self.biped, self.spec
        chain = walker.chain
        n, legs, degree = walker.n_links, chain.joints_per_leg, spec.degree
        self._dynamics = ZeroDynamics(walker, degree)
        touchdown = self._touchdown()
        grf_standing = SymbolicTwin(biped.pin_model).functions["grf"]

        inputs = n - 1
        parameters = ca.SX.sym("p", 3 * inputs + 3)
        start, slope, curvature = (
            parameters[:inputs],
            parameters[inputs : 2 * inputs],
            parameters[2 * inputs : 3 * inputs],
        )
        theta_c, zeta_c, sign = (parameters[3 * inputs + i] for i in range(3))
        free = (degree - 3) * inputs
        decision = ca.SX.sym("w", free + legs + 1)
        theta_g = decision[-1]
        span = theta_g - theta_c
        first = start + span / degree * slope
        second = 2.0 * first - start + span**2 * curvature / (degree * (degree - 1))
        middle = ca.reshape(decision[:free], inputs, degree - 3)
        alpha = ca.horzcat(start, first, second, middle, self._end_column(decision[free:-1]))
        alpha_flat = ca.vec(alpha)

        intervals = spec.intervals
        s = np.linspace(0.0, 1.0, 2 * intervals + 1)
        integrand = ca.vertcat(
            *[self._dynamics.integrand(alpha_flat, theta_c, theta_g, point) for point in s]
        )
        zeta = zeta_c + cumulative_simpson(integrand, span / intervals)
        nodes = [
            self._dynamics.node(alpha_flat, theta_c, theta_g, point, ca.fmax(zeta[i], 1e-9))
            for i, point in enumerate(s)
        ]
        q = ca.horzcat(*[node[0] for node in nodes])
        torque = ca.horzcat(*[node[2] for node in nodes])
        grf = ca.horzcat(*[node[3] for node in nodes])
        foot = ca.horzcat(*[node[4] for node in nodes])
        time_per_phase = ca.vertcat(*[node[5] for node in nodes])
        inertia = ca.vertcat(*[node[6] for node in nodes])
        duration = cumulative_simpson(time_per_phase, span / intervals)[-1]
        effort = cumulative_simpson(ca.sum1(torque**2).T * time_per_phase, span / intervals)[-1]
        impulse, swing_impulse, foot_velocity, standing, standing_torque, capture = touchdown(
            nodes[-1][0], nodes[-1][1], nodes[-1][2]
        )
        links = biped.n_links
        handover_grf = grf_standing(standing[:links], standing[links:], standing_torque)

        constraints: list[tuple[ca.SX, np.ndarray | float, np.ndarray | float]] = []

        def add(expression, lower, upper):
            constraints.append((ca.vec(expression), lower, upper))

        cone = walker.friction_cone
        mu = cone.mu - spec.friction_margin
        points = s.size
        add(span, 0.02, np.inf)
        add(2.0 * zeta - (spec.min_phase_rate * inertia) ** 2, 0.0, np.inf)
        add(sign * inertia, 0.1, np.inf)
        limits = np.repeat(spec.torque_fraction * walker.torque_limits, points)
        add(ca.vec(torque.T), -limits, limits)
        for force, floor in ((grf, spec.min_normal_force), (handover_grf, spec.min_normal_force)):
            add(mu * force[1, :] - force[0, :], 0.0, np.inf)
            add(mu * force[1, :] + force[0, :], 0.0, np.inf)
            add(force[1, :], floor, cone.f_max - spec.normal_force_margin)
        for force in (impulse, swing_impulse):
            add(mu * force[1] - force[0], 0.0, np.inf)
            add(mu * force[1] + force[0], 0.0, np.inf)
            add(force[1], 1e-3, np.inf)
        add(ca.vec(standing_torque), -biped.torque_limits, biped.torque_limits)
        floor_profile = spec.clearance * 16.0 * s**2 * (1.0 - s) ** 2
        add(foot[1, 1:-1].T - floor_profile[1:-1], 0.0, np.inf)
        add(foot_velocity[1], -np.inf, -spec.touchdown_speed)
        add(ca.sumsqr(foot_velocity), 0.0, spec.landing_speed**2)
        torso = chain.torso
        directions = ca.DM(chain.joint_directions[: torso + 1]).T
        add(ca.mtimes(directions, q[: torso + 1, :]), *spec.torso_bounds)
        knee_sign = ca.SX.sym("knee_sign")
        if legs >= 2:
            for joint in (1, n - 1):
                add(knee_sign * q[joint, :], spec.min_knee_bend, np.inf)
            add(knee_sign * q[1, -1], spec.end_knee_bend, np.inf)
        add(capture, -spec.max_capture_offset, spec.max_capture_offset)
        add(duration, 0.0, spec.max_duration)

        error = standing - ca.DM(biped.equilibrium)
        cost = (
            (capture / spec.capture_scale) ** 2
            + spec.state_weight * ca.sumsqr(error)
            + spec.effort_weight * effort
        )
        all_parameters = ca.vertcat(parameters, knee_sign)
        expressions = ca.vertcat(*[e for e, _, _ in constraints])
        self._lower = np.concatenate(
            [np.broadcast_to(lo, e.shape[0]) for e, lo, _ in constraints]
        ).astype(float)
        self._upper = np.concatenate(
            [np.broadcast_to(up, e.shape[0]) for e, _, up in constraints]
        ).astype(float)
        options = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": spec.max_iterations,
            "ipopt.tol": 1e-8,
        }
        problem = {"x": decision, "p": all_parameters, "f": cost, "g": expressions}
        self._solver = ca.nlpsol("stopping_step", "ipopt", problem, options)
        self._report = ca.Function(
            "report",
            [decision, all_parameters],
            [alpha, duration, capture, standing, standing_torque, impulse],
        )
        self._free = free

    def _parameters(self, x_c: np.ndarray, walking: VirtualConstraints) -> np.ndarray:
        walker = self.walker
        n = walker.n_links
        q, v = x_c[:n], x_c[n:]
        c = walker.phase_coefficients
        theta, theta_rate = float(c @ q), float(c @ v)
        sigma = float(walker.mass_matrix(q)[0] @ v)
        knee_sign = _bend_sign(q)
        return np.concatenate(
            [
                q[1:],
                v[1:] / theta_rate,
                walking.desired(theta, 2),
                [theta, 0.5 * sigma**2, np.sign(sigma * theta_rate), knee_sign],
            ]
        )

    def _guess(self, x_c: np.ndarray) -> np.ndarray:
        """Linear to identical legs (stance leg as at t_c), the swing knee bent mid-way.

        θ_g is the phase at which the centre of mass of that end posture is
        above the stance foot.
        """
        walker, spec = self.walker, self.spec
        n, degree = walker.n_links, spec.degree
        q = x_c[:n]
        stance = q[1 : walker.chain.joints_per_leg + 1]
        end = np.array(self._end_column(ca.DM(stance))).ravel()
        fractions = np.arange(3, degree) / degree
        middle = np.outer(q[1:], 1.0 - fractions) + np.outer(end, fractions)
        middle[-1] += _bend_sign(q) * 0.6 * np.sin(np.pi * fractions)
        lift = np.linalg.inv(np.vstack([np.eye(n)[1:], walker.phase_coefficients]))
        phases = np.linspace(-0.6, 0.6, 241)
        com = np.array([walker.com(lift @ np.append(end, t))[0] for t in phases])
        theta_c = walker.phase(q)
        theta_g = max(float(phases[np.argmin(np.abs(com))]), theta_c + 0.05)
        return np.concatenate([middle.reshape(-1, order="F"), stance, [theta_g]])

    def plan(self, x_c: np.ndarray, walking: VirtualConstraints) -> StoppingPlan:
        """Solve for the stopping step from the state at the stop command.

        Parameters
        ----------
        x_c : numpy.ndarray
            The walker's state at t_c (2n), in single support.
        walking : VirtualConstraints
            The walking constraints in force at t_c (their curvature at θ_c
            continues, so the torque does not jump).

        Returns
        -------
        StoppingPlan
            ``feasible`` False when no stopping step exists from x_c (IPOPT
            reports infeasibility or does not converge): too late in this step.
        """
        walker = self.walker
        x_c = walker.check_state(x_c, "x_c")
        parameters = self._parameters(x_c, walking)
        started = time.perf_counter()
        result = self._solver(x0=self._guess(x_c), p=parameters, lbg=self._lower, ubg=self._upper)
        solve_time = time.perf_counter() - started
        stats = self._solver.stats()
        solution = np.array(result["x"]).ravel()
        alpha, duration, capture, standing, standing_torque, impulse = (
            np.array(value) for value in self._report(solution, parameters)
        )
        theta_c = float(walker.phase_coefficients @ x_c[: walker.n_links])
        return StoppingPlan(
            constraints=VirtualConstraints(
                coefficients=alpha,
                theta_plus=theta_c,
                theta_minus=float(solution[-1]),
                phase_coefficients=walker.phase_coefficients.copy(),
            ),
            feasible=stats["return_status"] in ACCEPTED,
            status=str(stats["return_status"]),
            iterations=int(stats["iter_count"]),
            solve_time=solve_time,
            duration=duration.item(),
            capture_offset=capture.item(),
            standing_state=standing.ravel(),
            standing_torque=standing_torque.ravel(),
            impulse=impulse.ravel(),
        )
