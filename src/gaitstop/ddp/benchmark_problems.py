"""The thesis's §4.4 benchmark problems, exactly as specified (eq. 58-67).

- :func:`inverted_pendulum`: eq. 58-61, ω < 1 through eq. 57 with α = 0.1.
- :func:`car_one_obstacle`: eq. 62-65.
- :func:`car_three_obstacles`: eq. 62, 66-67.
- :func:`with_alpha_reading`: the same problem under another reading of eq. 57.
- :func:`initial_controls`, :func:`seeded_starts`: the seeded starts (§4.4).

The car's costs are written in the thesis on x, y, θ, v; with a nonzero
target (three obstacles) they are read as deviations from the target. The
dynamics take a math namespace so that the same formulas serve numpy (DDP)
and CasADi (the IPOPT reference).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from gaitstop.ddp.constraints import ControlBounds, StateConstraint
from gaitstop.ddp.problem import CostDerivatives, ShootingProblem

NUMPY = SimpleNamespace(sin=np.sin, cos=np.cos, sqrt=np.sqrt, arcsin=np.arcsin, stack=np.array)
"""The math namespace of the formulas below; a CasADi one gives their symbolic twins."""


# --- pendulum ------------------------------------------------------------------------


@dataclass(frozen=True)
class PendulumDynamics:
    """Eq. 58: ``φ⁺ = φ + hω``, ``ω⁺ = ω + h sin φ + h u``."""

    time_step: float = 0.05
    state_dimension: int = 2
    control_dimension: int = 1

    def step(self, x, u, ops=NUMPY):
        """Next state (works on numpy arrays or CasADi symbols through ``ops``)."""
        h = self.time_step
        return ops.stack([x[0] + h * x[1], x[1] + h * ops.sin(x[0]) + h * u[0]])

    def derivatives(self, xs, us):
        """``F_x``, ``F_u`` at every node."""
        n = xs.shape[0]
        h = self.time_step
        fx = np.zeros((n, 2, 2))
        fx[:, 0, 0] = fx[:, 1, 1] = 1.0
        fx[:, 0, 1] = h
        fx[:, 1, 0] = h * np.cos(xs[:, 0])
        fu = np.zeros((n, 2, 1))
        fu[:, 1, 0] = h
        return fx, fu

    def second_derivatives(self, xs, us):
        """``F_xx``, ``F_ux``, ``F_uu`` at every node (only ω⁺ is curved, in φ)."""
        n = xs.shape[0]
        fxx = np.zeros((n, 2, 2, 2))
        fxx[:, 1, 0, 0] = -self.time_step * np.sin(xs[:, 0])
        return fxx, np.zeros((n, 2, 1, 2)), np.zeros((n, 2, 1, 1))


@dataclass(frozen=True)
class QuadraticCost:
    """``L = ½ (x−x̄)ᵀ Q (x−x̄) + ½ uᵀ R u`` (diagonal Q, R)."""

    state_weights: np.ndarray
    control_weights: np.ndarray
    target: np.ndarray

    def value(self, x, u=None, ops=NUMPY):
        """L(x, u), or Φ(x) when ``u`` is None (numpy or CasADi through ``ops``)."""
        total = 0.0
        for j, weight in enumerate(self.state_weights):
            total = total + 0.5 * weight * (x[j] - self.target[j]) ** 2
        if u is not None:
            for j, weight in enumerate(self.control_weights):
                total = total + 0.5 * weight * u[j] ** 2
        return total

    def derivatives(self, xs, us=None):
        """Running derivatives for a trajectory, or terminal ``(Φ_x, Φ_xx)`` when ``us`` is None."""
        if us is None:
            return self.state_weights * (xs - self.target), np.diag(self.state_weights)
        n = xs.shape[0]
        nu = us.shape[1]
        return CostDerivatives(
            lx=self.state_weights * (xs - self.target),
            lu=self.control_weights * us,
            lxx=np.broadcast_to(np.diag(self.state_weights), (n, xs.shape[1], xs.shape[1])),
            luu=np.broadcast_to(np.diag(self.control_weights), (n, nu, nu)),
            lux=np.zeros((n, nu, xs.shape[1])),
        )


def inverted_pendulum(horizon: int = 500) -> ShootingProblem:
    """§4.4.1: from (−π, 0) to (0, 0), N = 500, h = 0.05, ω < 1 with α = 0.1.

    ``L = 0.025 (φ² + ω² + u²)`` (eq. 60), ``Φ = 5 (φ² + ω²)`` (eq. 61).
    """
    target = np.zeros(2)
    omega_limit = StateConstraint(
        function=lambda x, ops=NUMPY: ops.stack([1.0 - x[1]]),
        state_jacobian=lambda x: np.array([[0.0, -1.0]]),
        alpha=0.1,
        name="omega < 1",
    )
    return ShootingProblem(
        dynamics=PendulumDynamics(),
        running_cost=QuadraticCost(np.full(2, 0.05), np.full(1, 0.05), target),
        terminal_cost=QuadraticCost(np.full(2, 10.0), np.zeros(1), target),
        x0=np.array([-np.pi, 0.0]),
        horizon=horizon,
        constraints=(omega_limit,),
        name="inverted pendulum",
    )


# --- car -----------------------------------------------------------------------------


@dataclass(frozen=True)
class CarDynamics:
    """Eq. 62, the car of Tassa et al.: X = (x, y, θ, v), u = (steering ω, acceleration a)."""

    time_step: float = 0.03
    axle: float = 2.0
    state_dimension: int = 4
    control_dimension: int = 2

    def step(self, x, u, ops=NUMPY):
        """Next state (numpy arrays or CasADi symbols through ``ops``)."""
        h, d = self.time_step, self.axle
        v, steer = x[3], u[0]
        b = d + h * v * ops.cos(steer) - ops.sqrt(d**2 - (h * v * ops.sin(steer)) ** 2)
        return ops.stack(
            [
                x[0] + b * ops.cos(x[2]),
                x[1] + b * ops.sin(x[2]),
                x[2] + ops.arcsin(h * v * ops.sin(steer) / d),
                v + h * u[1],
            ]
        )

    def derivatives(self, xs, us):
        """``F_x``, ``F_u`` at every node (analytic)."""
        h, d = self.time_step, self.axle
        theta, v, steer = xs[:, 2], xs[:, 3], us[:, 0]
        sin_s, cos_s = np.sin(steer), np.cos(steer)
        root = np.sqrt(d**2 - (h * v * sin_s) ** 2)
        b = d + h * v * cos_s - root
        db_dv = h * cos_s + h**2 * v * sin_s**2 / root
        db_ds = -h * v * sin_s + h**2 * v**2 * sin_s * cos_s / root
        z = h * v * sin_s / d
        dasin = 1.0 / np.sqrt(1.0 - z**2)
        n = xs.shape[0]
        fx = np.zeros((n, 4, 4))
        fx[:, 0, 0] = fx[:, 1, 1] = fx[:, 2, 2] = fx[:, 3, 3] = 1.0
        fx[:, 0, 2] = -b * np.sin(theta)
        fx[:, 0, 3] = db_dv * np.cos(theta)
        fx[:, 1, 2] = b * np.cos(theta)
        fx[:, 1, 3] = db_dv * np.sin(theta)
        fx[:, 2, 3] = dasin * h * sin_s / d
        fu = np.zeros((n, 4, 2))
        fu[:, 0, 0] = db_ds * np.cos(theta)
        fu[:, 1, 0] = db_ds * np.sin(theta)
        fu[:, 2, 0] = dasin * h * v * cos_s / d
        fu[:, 3, 1] = h
        return fx, fu

    def second_derivatives(self, xs, us):
        """``F_xx``, ``F_ux``, ``F_uu`` at every node, from CasADi's exact Hessians."""
        hessians = _car_hessians(self.time_step, self.axle)
        n = xs.shape[0]
        blocks = np.array(hessians.map(n)(xs.T, us.T)).T.reshape(n, 4, 6, 6)
        return blocks[:, :, :4, :4], blocks[:, :, 4:, :4], blocks[:, :, 4:, 4:]


@functools.lru_cache(maxsize=4)
def _car_hessians(time_step: float, axle: float) -> ca.Function:
    """CasADi function (x, u) -> the four Hessians of F over (x, u), stacked (24, 6)."""
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    ops = SimpleNamespace(
        sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, arcsin=ca.asin, stack=lambda items: ca.vertcat(*items)
    )
    z = ca.vertcat(x, u)
    step = CarDynamics(time_step, axle).step(x, u, ops)
    rows = [ca.hessian(step[k], z)[0] for k in range(4)]
    return ca.Function("car_hessians", [x, u], [ca.vertcat(*rows).T])


def smooth_abs(z, p, ops=NUMPY):
    """Huber-type ``r(z, p) = sqrt(z² + p²) − p`` (thesis §4.4.2)."""
    return ops.sqrt(z**2 + p**2) - p


@dataclass(frozen=True)
class SmoothAbsCost:
    """``L = s (Σ_j w_j r(x_j − x̄_j, p_j) + Σ_j c_j u_j²)``."""

    weights: np.ndarray
    smoothing: np.ndarray
    target: np.ndarray
    control_weights: np.ndarray
    scale: float = 1.0

    def value(self, x, u=None, ops=NUMPY):
        """L(x, u), or Φ(x) when ``u`` is None (numpy or CasADi through ``ops``)."""
        total = 0.0
        for j in range(len(self.weights)):
            total = total + self.weights[j] * smooth_abs(
                x[j] - self.target[j], self.smoothing[j], ops
            )
        if u is not None:
            for j in range(len(self.control_weights)):
                total = total + self.control_weights[j] * u[j] ** 2
        return self.scale * total

    def derivatives(self, xs, us=None):
        """Running derivatives for a trajectory, or terminal ``(Φ_x, Φ_xx)`` when ``us`` is None."""
        e = xs - self.target
        norm = np.sqrt(e**2 + self.smoothing**2)
        gradient = self.scale * self.weights * e / norm
        curvature = self.scale * self.weights * self.smoothing**2 / norm**3
        if us is None:
            return gradient, np.diag(curvature)
        n, nu = us.shape
        nx = xs.shape[1]
        lxx = np.zeros((n, nx, nx))
        lxx[:, np.arange(nx), np.arange(nx)] = curvature
        luu = np.zeros((n, nu, nu))
        luu[:, np.arange(nu), np.arange(nu)] = 2.0 * self.scale * self.control_weights
        return CostDerivatives(
            lx=gradient,
            lu=2.0 * self.scale * self.control_weights * us,
            lxx=lxx,
            luu=luu,
            lux=np.zeros((n, nu, nx)),
        )


def obstacle(centre: tuple[float, float], radius: float, alpha: float) -> StateConstraint:
    """``(x − c_x)² + (y − c_y)² − r² ≥ 0`` through eq. 57 with rate ``alpha``."""
    cx, cy = centre

    def function(x, ops=NUMPY):
        return ops.stack([(x[0] - cx) ** 2 + (x[1] - cy) ** 2 - radius**2])

    def jacobian(x):
        return np.array([[2.0 * (x[0] - cx), 2.0 * (x[1] - cy), 0.0, 0.0]])

    def hessian(x):
        return np.diag([2.0, 2.0, 0.0, 0.0])[None]

    return StateConstraint(function, jacobian, alpha, hessian, name=f"obstacle at {centre}")


def _car_costs(target, position_weights, control_scale, terminal_scale):
    """Running and terminal costs of eq. 64-67 (deviations from ``target``)."""
    running = SmoothAbsCost(
        weights=np.array([*position_weights, 0.0, 0.0]),
        smoothing=np.array([0.1, 0.1, 1.0, 1.0]),
        target=target,
        control_weights=control_scale * np.array([1.0, 0.01]),
    )
    terminal = SmoothAbsCost(
        weights=np.array([0.1, 0.1, 1.0, 0.3]),
        smoothing=np.array([0.01, 0.01, 0.01, 1.0]),
        target=target,
        control_weights=np.zeros(2),
        scale=terminal_scale,
    )
    return running, terminal


def car_one_obstacle(horizon: int = 500) -> ShootingProblem:
    """§4.4.2: x0 = (1, 1, 3π/2, 0) to 0, obstacle eq. 63, |ω| ≤ π/2, |a| ≤ 8, eq. 64-65."""
    running, terminal = _car_costs(np.zeros(4), (1e-3, 1e-3), 1e-2, 1.0)
    return ShootingProblem(
        dynamics=CarDynamics(),
        running_cost=running,
        terminal_cost=terminal,
        x0=np.array([1.0, 1.0, 3.0 * np.pi / 2.0, 0.0]),
        horizon=horizon,
        constraints=(
            obstacle((-2.0, -3.0), 1.0, alpha=0.1),
            ControlBounds(np.array([-np.pi / 2, -8.0]), np.array([np.pi / 2, 8.0])),
        ),
        name="car, one obstacle",
    )


def car_three_obstacles(horizon: int = 200) -> ShootingProblem:
    """§4.4.2.2: x0 = 0 to (3, 3, π/2, 0), three obstacles, |ω| ≤ π/2, eq. 66-67."""
    running, terminal = _car_costs(np.array([3.0, 3.0, np.pi / 2.0, 0.0]), (1e-4, 1e-3), 1e-4, 0.06)
    return ShootingProblem(
        dynamics=CarDynamics(),
        running_cost=running,
        terminal_cost=terminal,
        x0=np.zeros(4),
        horizon=horizon,
        constraints=(
            obstacle((1.0, 1.0), 0.5, alpha=0.2),
            obstacle((2.5, 2.5), 0.5, alpha=0.01),
            obstacle((1.0, 2.5), 0.5, alpha=0.02),
            ControlBounds(np.array([-np.pi / 2, -np.inf]), np.array([np.pi / 2, np.inf])),
        ),
        name="car, three obstacles",
    )


def with_alpha_reading(problem: ShootingProblem, reading: str) -> ShootingProblem:
    """A copy of ``problem`` whose state constraints read eq. 57 as ``reading``.

    The thesis's α are kept; ``"per_second"`` takes Δt from the dynamics (see
    :class:`~gaitstop.ddp.constraints.StateConstraint` for the readings).
    """
    constraints = tuple(
        dataclasses.replace(c, reading=reading, time_step=problem.dynamics.time_step)
        if isinstance(c, StateConstraint)
        else c
        for c in problem.constraints
    )
    return dataclasses.replace(problem, constraints=constraints)


def initial_controls(problem: ShootingProblem, seed: int = 0, scale: float = 0.01) -> np.ndarray:
    """Small seeded random controls, the thesis's start (§4.4): ``scale · N(0, 1)``."""
    rng = np.random.default_rng(seed)
    return scale * rng.standard_normal((problem.horizon, problem.dynamics.control_dimension))


def seeded_starts(problem: ShootingProblem, count: int, scale: float = 0.01) -> list[np.ndarray]:
    """The multi-start set: :func:`initial_controls` of seeds 0, 1, …, count − 1.

    Seed 0 is the single seeded run's start, so that run is one of the set.
    """
    return [initial_controls(problem, seed, scale) for seed in range(count)]
