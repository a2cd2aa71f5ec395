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
from gaitstop.termination.step_transcription import (
    ConstraintList,
    StepStart,
    bend_sign,
    sample_step,
    start_parameters,
)
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics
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
        n, legs, degree = walker.n_links, walker.chain.joints_per_leg, spec.degree
        self._dynamics = ZeroDynamics(walker, degree)
        touchdown = self._touchdown()
        grf_standing = SymbolicTwin(biped.pin_model).functions["grf"]

        inputs = n - 1
        begin = StepStart.symbols(inputs)
        free = (degree - 3) * inputs
        decision = ca.SX.sym("w", free + legs + 1)
        theta_g = decision[-1]
        middle = ca.reshape(decision[:free], inputs, degree - 3)
        alpha = ca.horzcat(
            *begin.first_coefficients(theta_g, degree),
            middle,
            self._end_column(decision[free:-1]),
        )
        step = sample_step(
            self._dynamics, ca.vec(alpha), begin.theta_c, theta_g, begin.zeta_c, spec.intervals
        )
        impulse, swing_impulse, foot_velocity, standing, standing_torque, capture = touchdown(
            *step.last
        )
        links = biped.n_links
        handover_grf = grf_standing(standing[:links], standing[links:], standing_torque)

        constraints = ConstraintList()
        cone = walker.friction_cone
        mu = cone.mu - spec.friction_margin
        knee_sign = ca.SX.sym("knee_sign")
        constraints.add(theta_g - begin.theta_c, 0.02, np.inf)
        constraints.add_walking_bounds(walker, step, begin.sign, knee_sign, spec)
        ceiling = cone.f_max - spec.normal_force_margin
        for force in (step.grf, handover_grf):
            constraints.add_cone(force, mu, spec.min_normal_force, ceiling)
        for force in (impulse, swing_impulse):
            constraints.add_cone(force, mu, 1e-3)
        constraints.add(ca.vec(standing_torque), -biped.torque_limits, biped.torque_limits)
        constraints.add_clearance(step, spec.clearance)
        constraints.add(foot_velocity[1], -np.inf, -spec.touchdown_speed)
        constraints.add(ca.sumsqr(foot_velocity), 0.0, spec.landing_speed**2)
        if legs >= 2:
            constraints.add(knee_sign * step.q[1, -1], spec.end_knee_bend, np.inf)
        constraints.add(capture, -spec.max_capture_offset, spec.max_capture_offset)
        constraints.add(step.duration, 0.0, spec.max_duration)

        error = standing - ca.DM(biped.equilibrium)
        cost = (
            (capture / spec.capture_scale) ** 2
            + spec.state_weight * ca.sumsqr(error)
            + spec.effort_weight * step.effort
        )
        all_parameters = ca.vertcat(begin.parameters, knee_sign)
        self._solver, self._lower, self._upper = constraints.solver(
            "stopping_step", decision, all_parameters, cost, spec.max_iterations
        )
        self._report = ca.Function(
            "report",
            [decision, all_parameters],
            [alpha, step.duration, capture, standing, standing_torque, impulse],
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
        middle[-1] += bend_sign(q) * 0.6 * np.sin(np.pi * fractions)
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
        parameters = start_parameters(walker, x_c, walking)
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
