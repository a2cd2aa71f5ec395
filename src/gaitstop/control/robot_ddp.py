"""The robot as a DDP problem for the fallback controller K_D (thesis eq. 112-123).

State ``z = (q, q̇, τ)`` (the actuators' torque is a state when they filter;
with ideal actuators ``z = x``), control the commanded torque. The step is
RK4 over one control period with Pinocchio's analytic ABA derivatives
chained through the four stages. The friction cone is a constraint on ``τ``
and hence a state constraint of relative degree one, enforced through eq. 57
(ideal actuators: a constraint on (x, u), eq. 48). Costs are the Huber-type
eq. 120-123 towards the target ``x_f`` of eq. 112.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitstop.ddp import ControlBounds, ControlConstraint, ShootingProblem, StateConstraint
from gaitstop.ddp.problem import CostDerivatives
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel

THESIS_TERMINAL_WEIGHTS = np.array([0.5, 1.0, 1.25, 1.5, 0.75, 2.5])
THESIS_RUNNING_WEIGHTS = 0.1 * np.array([0.5, 0.1, 0.2, 0.3, 0.1, 0.4])


def chain_weights(thesis: np.ndarray, n_links: int) -> np.ndarray:
    """The thesis's per-coordinate weights (n = 3) interpolated to an n-link chain."""
    if n_links == 3:
        return thesis.copy()
    positions, velocities = thesis[:3], thesis[3:]
    grid = np.linspace(0.0, 1.0, n_links)
    return np.concatenate(
        [np.interp(grid, [0, 0.5, 1], positions), np.interp(grid, [0, 0.5, 1], velocities)]
    )


class RobotStep:
    """RK4 over one period of ``ż = (q̇, q̈(q, q̇, τ), a (u − τ))`` with its Jacobians."""

    def __init__(self, biped: StandingModel, actuators: ActuatorModel, period: float):
        self.biped, self.actuators, self.time_step = biped, actuators, period
        self.n = biped.n_links
        self.m = biped.n_inputs
        self.filtered = not actuators.ideal
        self.state_dimension = 2 * self.n + (self.m if self.filtered else 0)
        self.control_dimension = self.m
        self._data = biped.pin_model.createData()
        self._tau = np.zeros(self.n)
        nz, n, m = self.state_dimension, self.n, self.m
        self._fz_template = np.zeros((nz, nz))
        self._fz_template[:n, n : 2 * n] = np.eye(n)
        self._fu_template = np.zeros((nz, m))
        if self.filtered:
            self._fz_template[2 * n :, 2 * n :] = -actuators.bandwidth * np.eye(m)
            self._fu_template[2 * n :] = actuators.bandwidth * np.eye(m)

    def _field(self, z, u, with_jacobian):
        n = self.n
        q, v = z[:n], z[n : 2 * n]
        torque = z[2 * n :] if self.filtered else u
        tau = self._tau
        tau[1:] = torque
        pin_model = self.biped.pin_model
        if not with_jacobian:
            a = pin.aba(pin_model, self._data, q, v, tau)
            if self.filtered:
                return np.concatenate((v, a, self.actuators.bandwidth * (u - torque))), None, None
            return np.concatenate((v, a)), None, None
        ddq_dq, ddq_dv, ddq_dtau = pin.computeABADerivatives(pin_model, self._data, q, v, tau)
        fz = self._fz_template.copy()
        fz[n : 2 * n, :n] = ddq_dq
        fz[n : 2 * n, n : 2 * n] = ddq_dv
        fu = self._fu_template.copy()
        if self.filtered:
            fz[n : 2 * n, 2 * n :] = ddq_dtau[:, 1:]
            rate = np.concatenate((v, self._data.ddq, self.actuators.bandwidth * (u - torque)))
        else:
            fu[n : 2 * n] = ddq_dtau[:, 1:]
            rate = np.concatenate((v, self._data.ddq))
        return rate, fz, fu

    def step(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """z after one period under command u."""
        h = self.time_step
        k1 = self._field(z, u, False)[0]
        k2 = self._field(z + 0.5 * h * k1, u, False)[0]
        k3 = self._field(z + 0.5 * h * k2, u, False)[0]
        k4 = self._field(z + h * k3, u, False)[0]
        return z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def _step_jacobians(self, z, u):
        h = self.time_step
        k1, a1, b1 = self._field(z, u, True)
        k2, a2, b2 = self._field(z + 0.5 * h * k1, u, True)
        k3, a3, b3 = self._field(z + 0.5 * h * k2, u, True)
        k4, a4, b4 = self._field(z + h * k3, u, True)
        identity = np.eye(z.size)
        dk1x, dk1u = a1, b1
        dk2x = a2 @ (identity + 0.5 * h * dk1x)
        dk2u = a2 @ (0.5 * h * dk1u) + b2
        dk3x = a3 @ (identity + 0.5 * h * dk2x)
        dk3u = a3 @ (0.5 * h * dk2u) + b3
        dk4x = a4 @ (identity + h * dk3x)
        dk4u = a4 @ (h * dk3u) + b4
        fx = identity + h / 6.0 * (dk1x + 2.0 * dk2x + 2.0 * dk3x + dk4x)
        fu = h / 6.0 * (dk1u + 2.0 * dk2u + 2.0 * dk3u + dk4u)
        return fx, fu

    def derivatives(self, zs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``F_z``, ``F_u`` of the RK4 step at every node."""
        pairs = [self._step_jacobians(z, u) for z, u in zip(zs, us)]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


@dataclass(frozen=True)
class HuberCost:
    """``Σ_i c_i (sqrt((z_i − z̄_i)² + p_i²) − p_i) + ε ‖u‖²`` on the (q, q̇) part of z."""

    weights: np.ndarray
    smoothing: np.ndarray
    target: np.ndarray
    control_weight: float = 0.0

    def _parts(self, zs):
        e = zs[..., : self.target.size] - self.target
        root = np.sqrt(e**2 + self.smoothing**2)
        return e, root

    def value(self, z, u=None):
        """L(z, u), or Φ(z) when ``u`` is None."""
        _, root = self._parts(z)
        total = float(np.sum(self.weights * (root - self.smoothing)))
        return total + (0.0 if u is None else self.control_weight * float(u @ u))

    def derivatives(self, zs, us=None):
        """Running derivatives along a trajectory, or terminal ``(Φ_z, Φ_zz)``."""
        e, root = self._parts(zs)
        k = self.target.size
        gradient = self.weights * e / root
        curvature = self.weights * self.smoothing**2 / root**3
        if us is None:
            nz = zs.size
            lx = np.zeros(nz)
            lx[:k] = gradient
            lxx = np.zeros((nz, nz))
            lxx[np.arange(k), np.arange(k)] = curvature
            return lx, lxx
        n, nz = zs.shape
        nu = us.shape[1]
        lx = np.zeros((n, nz))
        lx[:, :k] = gradient
        lxx = np.zeros((n, nz, nz))
        lxx[:, np.arange(k), np.arange(k)] = curvature
        luu = np.broadcast_to(2.0 * self.control_weight * np.eye(nu), (n, nu, nu))
        return CostDerivatives(lx, 2.0 * self.control_weight * us, lxx, luu, np.zeros((n, nu, nz)))


class ConeRows:
    """The friction pyramid as rows ``h = h_F − G_F F(q, q̇, τ) ≥ 0`` and their Jacobians.

    ``F = ḣ_lin(q, q̇, q̈) − m g`` with ``q̈ = ABA(q, q̇, τ)``; the Jacobians chain
    Pinocchio's analytic centroidal-dynamics and ABA derivatives.
    """

    def __init__(self, biped: StandingModel, margin: float = 0.0):
        G, h = biped.friction_cone.inequalities()
        self.G = G
        self.h = h - margin * np.linalg.norm(G, axis=1)
        self.biped = biped
        self._data = biped.pin_model.createData()
        self._tau = np.zeros(biped.n_links)

    def values(self, q, v, torque) -> np.ndarray:
        """h at (q, q̇, τ)."""
        return self.h - self.G @ self.biped.grf(np.concatenate([q, v]), torque)

    def jacobians(self, q, v, torque) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(∂h/∂q, ∂h/∂q̇, ∂h/∂τ)``."""
        pin_model, data = self.biped.pin_model, self._data
        self._tau[1:] = torque
        ddq_dq, ddq_dv, ddq_dtau = pin.computeABADerivatives(pin_model, data, q, v, self._tau)
        a = data.ddq.copy()
        _, dhdot_dq, dhdot_dv, dhdot_da = pin.computeCentroidalDynamicsDerivatives(
            pin_model, data, q, v, a
        )
        plane = slice(0, 3, 2)
        da = dhdot_da[plane]
        dF_dq = dhdot_dq[plane] + da @ ddq_dq
        dF_dv = dhdot_dv[plane] + da @ ddq_dv
        dF_dtau = da @ ddq_dtau[:, 1:]
        return -self.G @ dF_dq, -self.G @ dF_dv, -self.G @ dF_dtau


def fallback_problem(
    biped: StandingModel,
    actuators: ActuatorModel,
    period: float,
    z0: np.ndarray,
    target: np.ndarray,
    horizon: int,
    cone_rows: ConeRows,
    alpha: float,
    control_weight: float,
) -> ShootingProblem:
    """K_D's problem: from z0 to the target x_f over ``horizon`` periods (eq. 113-115, 120-123)."""
    n = biped.n_links
    dynamics = RobotStep(biped, actuators, period)
    running = HuberCost(
        chain_weights(THESIS_RUNNING_WEIGHTS, n), np.full(2 * n, 0.1), target, control_weight
    )
    terminal = HuberCost(chain_weights(THESIS_TERMINAL_WEIGHTS, n), np.full(2 * n, 0.01), target)
    limits = biped.torque_limits
    constraints = [ControlBounds(-limits, limits)]
    if dynamics.filtered:

        def h(z):
            return cone_rows.values(z[:n], z[n : 2 * n], z[2 * n :])

        def h_z(z):
            return np.hstack(cone_rows.jacobians(z[:n], z[n : 2 * n], z[2 * n :]))

        constraints.append(StateConstraint(h, h_z, alpha, name="friction cone"))
    else:

        def h_xu(z, u):
            return cone_rows.values(z[:n], z[n:], u)

        def h_u(z, u):
            return cone_rows.jacobians(z[:n], z[n:], u)[2]

        def h_x(z, u):
            dq, dv, _ = cone_rows.jacobians(z[:n], z[n:], u)
            return np.hstack([dq, dv])

        constraints.append(ControlConstraint(h_xu, h_u, h_x, name="friction cone"))
    return ShootingProblem(dynamics, running, terminal, z0, horizon, tuple(constraints), "K_D")
