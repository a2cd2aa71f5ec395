"""The hybrid zero dynamics of Bézier virtual constraints, in CasADi (Westervelt et al. ch. 6).

On the surface Z (y ≡ 0) the walker is a one-degree-of-freedom system in
(θ, σ), σ = M[0, :] q̇ the angular momentum about the stance foot (q[0] is
absolute, so it is cyclic in the kinetic energy):

    σ̇ = −m g x_com(θ),   σ = I(θ) θ̇,   I(θ) = M[0, :](q(θ)) γ(θ),

with q(θ) = H⁻¹ (h_d, θ) and γ = ∂q/∂θ = H⁻¹ (h_d', 1). So ζ = σ²/2 obeys
the quadrature dζ/dθ = −m g x_com(θ) I(θ). The impact sends σ⁻ to σ⁺ = δ σ⁻,
so the restricted Poincaré map is ζ⁻ ↦ δ² ζ⁻ + ΔZ: a fixed point exists
when ΔZ / (1 − δ²) > 0 and is stable when δ² < 1. Everything else on the
gait (q̇, q̈, u, the GRF, the swing foot) follows from (θ, ζ).

The functions take the Bézier coefficients α (flattened column by column,
``reshape(α, n − 1, M + 1)``) and the phase θ⁻ at touchdown; θ⁺ follows
from the relabelling of the touchdown configuration.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitstop.walking.hzd.bezier import bezier, bezier_derivative
from gaitstop.walking.model.walker import Walker
from gaitstop.walking.model.walker_twin import WalkerTwin


class ZeroDynamics:
    """CasADi functions of the hybrid zero dynamics of degree-M Bézier constraints.

    Parameters
    ----------
    walker : Walker
    degree : int
        M.

    Attributes
    ----------
    integrand : casadi.Function
        ``(α, θ⁺, θ⁻, s) → dζ/dθ`` at phase fraction s.
    node : casadi.Function
        ``(α, θ⁺, θ⁻, s, ζ) → (q, q̇, u, grf, swing_foot, dt_dθ, I)`` at phase
        fraction s where ζ = σ²/2: the configuration and velocity on Z, the
        torque that keeps the state on Z, the stance GRF, the swing foot
        (forward, up), the time per unit phase |I|/√(2ζ) and I(θ).
    impact : casadi.Function
        ``(α, θ⁻) → (θ⁺, q⁻, q⁺, v⁺, impulse, lift, foot_rate, δ, I⁻)``: at
        touchdown with θ̇⁻ = 1, q⁺ and v⁺ = q̇⁺ relabelled, the impulse on the
        new stance foot, the old stance foot's velocity after the impact and the
        swing foot's velocity before it (all proportional to θ̇⁻), δ = σ⁺/σ⁻.
    """

    def __init__(self, walker: Walker, degree: int):
        self.walker = walker
        self.degree = degree
        twin = WalkerTwin(walker.pin_model)
        self.twin = twin
        n = walker.n_links
        c = walker.phase_coefficients
        lift = ca.DM(np.linalg.inv(np.vstack([np.eye(n)[1:], c])))
        mass, gravity = walker.total_mass, walker.gravity
        f = twin.functions

        alpha_flat = ca.SX.sym("alpha", (n - 1) * (degree + 1))
        alpha = ca.reshape(alpha_flat, n - 1, degree + 1)
        theta_plus, theta_minus = ca.SX.sym("theta_plus"), ca.SX.sym("theta_minus")
        s, zeta = ca.SX.sym("s"), ca.SX.sym("zeta")
        span = theta_minus - theta_plus
        theta = theta_plus + s * span
        q = ca.mtimes(lift, ca.vertcat(bezier(alpha, s), theta))
        gamma = ca.mtimes(lift, ca.vertcat(bezier_derivative(alpha, s) / span, 1.0))
        gamma_rate = ca.mtimes(lift, ca.vertcat(bezier_derivative(alpha, s, 2) / span**2, 0.0))
        inertia_row = f["mass_matrix"](q)[0, :]
        phase_inertia = ca.mtimes(inertia_row, gamma)
        integrand = -mass * gravity * f["com"](q)[0] * phase_inertia
        self.integrand = ca.Function(
            "integrand", [alpha_flat, theta_plus, theta_minus, s], [integrand]
        )

        theta_rate = ca.sqrt(2.0 * zeta) / ca.fabs(phase_inertia)
        v = gamma * theta_rate
        nonlinear = f["nonlinear_effects"](q, v)
        theta_acceleration = (
            -(ca.mtimes(inertia_row, gamma_rate) * theta_rate**2 + nonlinear[0]) / phase_inertia
        )
        a = gamma * theta_acceleration + gamma_rate * theta_rate**2
        torque = (ca.mtimes(f["mass_matrix"](q), a) + nonlinear)[1:]
        grf = mass * (f["com_acceleration"](q, v, a) + ca.DM([0.0, gravity]))
        self.node = ca.Function(
            "node",
            [alpha_flat, theta_plus, theta_minus, s, zeta],
            [q, v, torque, grf, f["swing_foot"](q), 1.0 / theta_rate, phase_inertia],
        )

        alpha_m = ca.MX.sym("alpha", (n - 1) * (degree + 1))
        theta_m = ca.MX.sym("theta_minus")
        coefficients = ca.reshape(alpha_m, n - 1, degree + 1)
        relabelling = ca.DM(walker.relabelling)
        q_minus = ca.mtimes(lift, ca.vertcat(coefficients[:, -1], theta_m))
        q_plus = ca.mtimes(relabelling, q_minus)
        theta_p = ca.mtimes(ca.DM(c).T, q_plus)
        end_slope = degree * (coefficients[:, -1] - coefficients[:, -2]) / (theta_m - theta_p)
        v_minus = ca.mtimes(lift, ca.vertcat(end_slope, 1.0))
        extended_mass = f["extended_mass_matrix"](q_minus)
        contact = f["swing_foot_jacobian"](q_minus)
        kkt = ca.vertcat(
            ca.horzcat(extended_mass, -contact.T), ca.horzcat(contact, ca.MX.zeros(2, 2))
        )
        rhs = ca.vertcat(ca.mtimes(extended_mass, ca.vertcat(0.0, 0.0, v_minus)), 0.0, 0.0)
        solution = ca.solve(kkt, rhs)
        v_plus = ca.mtimes(relabelling, solution[2 : n + 2])
        sigma_minus = ca.mtimes(f["mass_matrix"](q_minus)[0, :], v_minus)
        sigma_plus = ca.mtimes(f["mass_matrix"](q_plus)[0, :], v_plus)
        foot_rate = ca.mtimes(contact[:, 2:], v_minus)
        self.impact = ca.Function(
            "impact",
            [alpha_m, theta_m],
            [
                theta_p,
                q_minus,
                q_plus,
                v_plus,
                solution[n + 2 :],
                solution[:2],
                foot_rate,
                sigma_plus / sigma_minus,
                sigma_minus,
            ],
        )

    def restricted_fixed_point(
        self, alpha: np.ndarray, theta_minus: float, intervals: int = 400
    ) -> tuple[float, float, float]:
        """ζ⁻* of the restricted Poincaré map, δ² and the lowest ζ on the step.

        Composite Simpson over ``intervals``; ζ⁻* = ΔZ / (1 − δ²).
        """
        outputs = self.impact(alpha.reshape(-1, order="F"), theta_minus)
        theta_plus, delta = float(outputs[0]), float(outputs[7])
        s = np.linspace(0.0, 1.0, 2 * intervals + 1)
        values = np.array(
            self.integrand.map(s.size)(alpha.reshape(-1, order="F"), theta_plus, theta_minus, s)
        ).ravel()
        cumulative = cumulative_simpson(values, (theta_minus - theta_plus) / intervals)
        gain = cumulative[-1]
        zeta_minus = gain / (1.0 - delta**2)
        return zeta_minus, delta**2, float(np.min(delta**2 * zeta_minus + cumulative))


def cumulative_simpson(values, interval: float):
    """∫ from the first point to each point, Simpson on consecutive (end, middle, end) triples.

    ``values`` at 2N + 1 equally spaced points (N intervals of length
    ``interval``); the middles use the quadratic through the triple. Works on
    numpy arrays and CasADi row or column vectors alike.
    """
    total = 0.0
    out = [0.0 * values[0]]
    for i in range(0, values.shape[0] - 1, 2):
        left, middle, right = values[i], values[i + 1], values[i + 2]
        out.append(total + interval / 24.0 * (5.0 * left + 8.0 * middle - right))
        total = total + interval / 6.0 * (left + 4.0 * middle + right)
        out.append(total)
    return ca.vertcat(*out) if isinstance(values, ca.MX | ca.SX) else np.array(out)
