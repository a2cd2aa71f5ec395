"""One walking step from a measured state, transcribed over its zero dynamics (CasADi).

The stopping step (:mod:`gaitstop.termination.stopping_step`) and the
landing step (:mod:`gaitstop.termination.landing_step`) are both Bézier
virtual constraints ``y = q[1:] − h(θ)`` over θ ∈ [θ_c, θ_g] that take over
from the walking constraints at the state x_c without a jump: α_0, α_1, α_2
reproduce the measured q[1:], its phase slope q̇[1:]/θ̇ and the walking
constraints' curvature at θ_c (so y = ẏ = 0 there and the torque is
continuous), and the zero dynamics start from the measured angular momentum
about the stance foot. This module holds what the two share: the start's
parameters, the first three coefficients, the step sampled at its Simpson
points, and the constraints every step keeps at those points.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics, cumulative_simpson
from gaitstop.walking.model.walker import Walker

START_FIELDS = 3
"""Scalars after the three coefficient columns of the start's parameters: θ_c, ζ_c, sign."""


def bend_sign(q: np.ndarray) -> float:
    """The sign of the bend of the joint next to the stance foot (−1 when straight)."""
    return float(np.sign(q[1])) if q[1] != 0.0 else -1.0


def start_parameters(walker: Walker, x_c: np.ndarray, walking: VirtualConstraints) -> np.ndarray:
    """The start of a step at ``x_c``: q[1:], q̇[1:]/θ̇, the walking curvature, θ_c, ζ_c, the
    sign of σ θ̇, and the stance knee's bend sign (``3 (n − 1) + 4`` values)."""
    n = walker.n_links
    q, v = x_c[:n], x_c[n:]
    c = walker.phase_coefficients
    theta, theta_rate = float(c @ q), float(c @ v)
    sigma = float(walker.mass_matrix(q)[0] @ v)
    return np.concatenate(
        [
            q[1:],
            v[1:] / theta_rate,
            walking.desired(theta, 2),
            [theta, 0.5 * sigma**2, np.sign(sigma * theta_rate), bend_sign(q)],
        ]
    )


@dataclass(frozen=True)
class StepStart:
    """The symbolic start of a step: its parameters and the values read from them.

    Attributes
    ----------
    parameters : casadi.SX
        ``3 (n − 1) + 3`` symbols (:func:`start_parameters` less the knee's bend sign).
    start, slope, curvature : casadi.SX
        q[1:], its phase slope and the walking constraints' curvature at θ_c.
    theta_c, zeta_c, sign : casadi.SX
        The phase, ζ = σ²/2 and the sign of σ θ̇ at the start.
    """

    parameters: ca.SX
    start: ca.SX
    slope: ca.SX
    curvature: ca.SX
    theta_c: ca.SX
    zeta_c: ca.SX
    sign: ca.SX

    @classmethod
    def symbols(cls, inputs: int) -> StepStart:
        """The start's symbols for a walker of ``inputs`` actuated joints."""
        parameters = ca.SX.sym("p", 3 * inputs + START_FIELDS)
        columns = [parameters[i * inputs : (i + 1) * inputs] for i in range(3)]
        scalars = [parameters[3 * inputs + i] for i in range(START_FIELDS)]
        return cls(parameters, *columns, *scalars)

    def first_coefficients(self, theta_g: ca.SX, degree: int) -> tuple[ca.SX, ca.SX, ca.SX]:
        """α_0, α_1, α_2 of a degree-``degree`` curve over [θ_c, θ_g]: no jump at θ_c."""
        span = theta_g - self.theta_c
        first = self.start + span / degree * self.slope
        second = 2.0 * first - self.start + span**2 * self.curvature / (degree * (degree - 1))
        return self.start, first, second


@dataclass(frozen=True)
class SampledStep:
    """A step's zero dynamics at its 2N + 1 Simpson points.

    Attributes
    ----------
    points : numpy.ndarray
        The phase fractions s ∈ [0, 1].
    zeta : casadi.SX
        ζ at each point.
    q, torque, grf, foot : casadi.SX
        Columns per point: configuration, torque, stance GRF, swing foot (forward, up).
    inertia : casadi.SX
        I(θ) at each point.
    duration, effort : casadi.SX
        t_g − t_c and ∫‖u‖² dt.
    last : tuple of casadi.SX
        (q, q̇, u) at θ_g.
    """

    points: np.ndarray
    zeta: ca.SX
    q: ca.SX
    torque: ca.SX
    grf: ca.SX
    foot: ca.SX
    inertia: ca.SX
    duration: ca.SX
    effort: ca.SX
    last: tuple


def sample_step(
    dynamics: ZeroDynamics,
    alpha_flat: ca.SX,
    theta_c: ca.SX,
    theta_g: ca.SX,
    zeta_c: ca.SX,
    intervals: int,
) -> SampledStep:
    """The step's zero dynamics from ζ_c at θ_c to θ_g, at ``2 intervals + 1`` points."""
    span = theta_g - theta_c
    s = np.linspace(0.0, 1.0, 2 * intervals + 1)
    integrand = ca.vertcat(*[dynamics.integrand(alpha_flat, theta_c, theta_g, p) for p in s])
    zeta = zeta_c + cumulative_simpson(integrand, span / intervals)
    nodes = [
        dynamics.node(alpha_flat, theta_c, theta_g, point, ca.fmax(zeta[i], 1e-9))
        for i, point in enumerate(s)
    ]
    torque = ca.horzcat(*[node[2] for node in nodes])
    time_per_phase = ca.vertcat(*[node[5] for node in nodes])
    return SampledStep(
        points=s,
        zeta=zeta,
        q=ca.horzcat(*[node[0] for node in nodes]),
        torque=torque,
        grf=ca.horzcat(*[node[3] for node in nodes]),
        foot=ca.horzcat(*[node[4] for node in nodes]),
        inertia=ca.vertcat(*[node[6] for node in nodes]),
        duration=cumulative_simpson(time_per_phase, span / intervals)[-1],
        effort=cumulative_simpson(ca.sum1(torque**2).T * time_per_phase, span / intervals)[-1],
        last=(nodes[-1][0], nodes[-1][1], nodes[-1][2]),
    )


class ConstraintList:
    """The NLP's constraints g with their bounds, in the order they are added."""

    def __init__(self):
        self._rows: list[tuple[ca.SX, np.ndarray | float, np.ndarray | float]] = []

    def add(self, expression, lower, upper) -> None:
        """``lower ≤ expression ≤ upper`` (each entry; bounds broadcast)."""
        self._rows.append((ca.vec(expression), lower, upper))

    def add_cone(self, force: ca.SX, mu: float, floor: float, ceiling: float = np.inf) -> None:
        """Each column (F_T, F_N) of ``force`` with |F_T| ≤ μ F_N and floor ≤ F_N ≤ ceiling."""
        self.add(mu * force[1, :] - force[0, :], 0.0, np.inf)
        self.add(mu * force[1, :] + force[0, :], 0.0, np.inf)
        self.add(force[1, :], floor, ceiling)

    def add_cone_distance(self, force: ca.SX, mu: float, distance: float) -> None:
        """Each column (F_T, F_N) of ``force`` at least ``distance`` inside |F_T| ≤ μ F_N (N)."""
        scale = float(np.hypot(1.0, mu))
        self.add((mu * force[1, :] - force[0, :]) / scale, distance, np.inf)
        self.add((mu * force[1, :] + force[0, :]) / scale, distance, np.inf)

    def add_walking_bounds(
        self, walker: Walker, step: SampledStep, sign: ca.SX, knee_sign: ca.SX, spec
    ) -> None:
        """What every step keeps at its points: θ̇ above ``spec.min_phase_rate`` with I(θ) of
        one sign, torques within ``spec.torque_fraction`` of the limits, the torso within
        ``spec.torso_bounds`` and the joints next to the feet bent by ``spec.min_knee_bend``."""
        self.add(2.0 * step.zeta - (spec.min_phase_rate * step.inertia) ** 2, 0.0, np.inf)
        self.add(sign * step.inertia, 0.1, np.inf)
        limits = np.repeat(spec.torque_fraction * walker.torque_limits, step.points.size)
        self.add(ca.vec(step.torque.T), -limits, limits)
        chain = walker.chain
        directions = ca.DM(chain.joint_directions[: chain.torso + 1]).T
        self.add(ca.mtimes(directions, step.q[: chain.torso + 1, :]), *spec.torso_bounds)
        if chain.joints_per_leg >= 2:
            for joint in (1, walker.n_links - 1):
                self.add(knee_sign * step.q[joint, :], spec.min_knee_bend, np.inf)

    def add_clearance(self, step: SampledStep, clearance: float) -> None:
        """The swing foot above ``clearance`` · 16 s²(1 − s)² between the step's ends."""
        s = step.points
        profile = clearance * 16.0 * s**2 * (1.0 - s) ** 2
        self.add(step.foot[1, 1:-1].T - profile[1:-1], 0.0, np.inf)

    def solver(
        self, name: str, decision: ca.SX, parameters: ca.SX, cost: ca.SX, max_iterations: int
    ) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        """IPOPT over these constraints: (solver, lower bounds, upper bounds)."""
        lower = np.concatenate([np.broadcast_to(lo, e.shape[0]) for e, lo, _ in self._rows])
        upper = np.concatenate([np.broadcast_to(up, e.shape[0]) for e, _, up in self._rows])
        options = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": max_iterations,
            "ipopt.tol": 1e-8,
        }
        expressions = ca.vertcat(*[e for e, _, _ in self._rows])
        problem = {"x": decision, "p": parameters, "f": cost, "g": expressions}
        return (
            ca.nlpsol(name, "ipopt", problem, options),
            lower.astype(float),
            upper.astype(float),
        )
