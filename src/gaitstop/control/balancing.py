"""The balancing controller K_B (thesis §5.2.1, eq. 68-73; notes §4).

For an n-link standing chain, built on the symbolic twin:

1. conjugate momentum ``σ = D[0, :] q̇`` (angular momentum about the foot);
2. collocated partial feedback linearisation ``q̈_s = v``;
3. the partial integral ``h(q) = q0 + ∫_0^{q1} d01/d00 ds`` (Gauss-Legendre);
4. dynamic extension ``v_j = ξ_j``, ``ξ̇_j = w_j`` for j = 2..n−1, so the
   extended state is ``X = (q, q̇, ξ)`` of dimension 3n − 2 and the new
   inputs are ``ν = (v_1, w_2, …)``;
5. outputs ``y_1 = σ + K (h − h*)``, ``y_j = q_j − q_j*``, of relative degree
   three: ``L_G y = L_G L_F y = 0`` and the decoupling matrix ``L_G L_F² y``
   is invertible near x*;
6. ``ν = (L_G L_F² y)⁻¹ (−L_F³ y − K2 ÿ − K1 ẏ − K0 y)`` (eq. 70-71).

The zero dynamics (y ≡ 0) is ``ḣ = −K (h − h*)/d00``: one-dimensional,
exponentially stable and slow.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.codegen import BufferedFunction, compile_function
from gaitstop.control.lyapunov import QuadraticLyapunov, lyapunov_matrix, output_dynamics_matrix
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin
from gaitstop.model.time_scale import speed_ratio

GAUSS_LEGENDRE_NODES = 10


@dataclass(frozen=True)
class BalancingGains:
    """Gains of K_B (thesis §5.4, from example C of its reference [120]).

    ``s³ + K2 s² + K1 s + K0 = (s + 4)(s + 5)(s + 6)`` per output; K weights the
    partial integral in y_1 and sets the zero dynamics' rate K/d00.
    """

    k0: float = 120.0
    k1: float = 74.0
    k2: float = 15.0
    k: float = 6.0

    @classmethod
    def for_robot(cls, biped: StandingModel) -> BalancingGains:
        """These gains carried to ``biped``'s time scale: every pole times λ.

        λ = T_RABBIT / T (:func:`gaitstop.model.time_scale.speed_ratio`), so
        the closed loop has the same poles in units of the robot's own
        √(ℓ/g); on RABBIT λ = 1 exactly.
        """
        rate = speed_ratio(biped)
        tuned = cls()
        return cls(
            k0=tuned.k0 * rate**3, k1=tuned.k1 * rate**2, k2=tuned.k2 * rate, k=tuned.k * rate
        )


@dataclass(frozen=True)
class BalancingStep:
    """What K_B computes at one extended state.

    Attributes
    ----------
    torque : numpy.ndarray
        u_B (n−1,), N m.
    extension_rate : numpy.ndarray
        ξ̇ = w (n−2,).
    eta : numpy.ndarray
        η = (y, ẏ, ÿ), 3(n−1).
    lyapunov : float
        V = ηᵀPη.
    """

    torque: np.ndarray
    extension_rate: np.ndarray
    eta: np.ndarray
    lyapunov: float


class BalancingController:
    """K_B of a standing model, compiled from the symbolic twin.

    Parameters
    ----------
    biped : StandingModel
    gains : BalancingGains, optional
        Default :meth:`BalancingGains.for_robot` of ``biped``.
    Q : numpy.ndarray, optional
        Weight of ``V̇ = −ηᵀQη`` (default identity, as in §5.4).
    compiled : bool
        Evaluate through C compiled from the expressions
        (:mod:`gaitstop.codegen`); False keeps CasADi's VM.
    """

    def __init__(
        self,
        biped: StandingModel,
        gains: BalancingGains | None = None,
        Q: np.ndarray | None = None,
        compiled: bool = True,
    ):
        self.compiled = compiled
        self.biped = biped
        self.gains = gains or BalancingGains.for_robot(biped)
        n = biped.n_links
        self.n_outputs = n - 1
        self.n_extension = n - 2
        twin = SymbolicTwin(biped.pin_model)
        self.twin = twin
        self.lyapunov = self._lyapunov(Q)
        self._build(twin)

    def _lyapunov(self, Q: np.ndarray | None) -> QuadraticLyapunov:
        g = self.gains
        A = output_dynamics_matrix(self.n_outputs, g.k0, g.k1, g.k2)
        Q = np.eye(3 * self.n_outputs) if Q is None else Q
        return QuadraticLyapunov(lyapunov_matrix(A, Q), Q)

    def _build(self, twin: SymbolicTwin) -> None:
        g = self.gains
        n = self.biped.n_links
        q, v = twin.q, twin.v
        xi = ca.SX.sym("xi", self.n_extension)
        X = ca.vertcat(q, v, xi)
        D, nonlinear = twin.D, twin.n
        d00, D0s, Ds0, Dss = D[0, 0], D[0, 1:], D[1:, 0], D[1:, 1:]

        commanded = ca.vertcat(ca.SX(0), xi)
        drift = ca.vertcat(
            v,
            -(ca.mtimes(D0s, commanded) + nonlinear[0]) / d00,
            commanded,
            ca.SX.zeros(self.n_extension),
        )
        input_field = ca.SX.zeros(X.numel(), self.n_outputs)
        input_field[n, 0] = -D[0, 1] / d00
        input_field[n + 1, 0] = 1.0
        for j in range(self.n_extension):
            input_field[2 * n + j, 1 + j] = 1.0

        q_star = self.biped.equilibrium[:n]
        integral = self._partial_integral(D, q)
        integral_star = float(ca.Function("h", [q], [integral])(q_star))
        sigma = ca.mtimes(D[0, :], v)
        y = ca.vertcat(sigma + g.k * (integral - integral_star), q[2:] - q_star[2:])

        def lie(expression):
            return ca.jtimes(expression, X, drift)

        y1 = lie(y)
        y2 = lie(y1)
        y3 = lie(y2)
        decoupling = ca.mtimes(ca.jacobian(y2, X), input_field)
        new_input = ca.solve(decoupling, -y3 - g.k2 * y2 - g.k1 * y1 - g.k0 * y)
        accelerations = ca.vertcat(new_input[0], xi)
        torque = ca.mtimes(Dss - ca.mtimes(Ds0, D0s) / d00, accelerations) + (
            nonlinear[1:] - Ds0 * nonlinear[0] / d00
        )
        extension_rate = new_input[1:] if self.n_extension else ca.SX.zeros(0, 1)
        eta = ca.vertcat(y, y1, y2)

        # V̇ = 2 ηᵀP η̇ with η̇ = ∂η/∂X · Ẋ, Ẋ = (q̇, D⁻¹(Bτ − n), w): affine in τ.
        P = ca.DM(self.lyapunov.P)
        weighted = 2.0 * ca.mtimes(P, eta)
        zero_torque = ca.DM.zeros(self.n_outputs)
        free_acceleration = ca.substitute(twin.acceleration, twin.u, zero_torque)
        free_rate = ca.vertcat(v, free_acceleration, extension_rate)
        V_rate_offset = ca.dot(weighted, ca.jtimes(eta, X, free_rate))
        torque_rates = ca.jacobian(twin.acceleration, twin.u)
        V_rate_gain = ca.vertcat(
            *[
                ca.dot(
                    weighted,
                    ca.jtimes(
                        eta,
                        X,
                        ca.vertcat(
                            ca.SX.zeros(n), torque_rates[:, j], ca.SX.zeros(self.n_extension)
                        ),
                    ),
                )
                for j in range(self.n_outputs)
            ]
        )

        self.symbols = {"X": X, "xi": xi}
        self.expressions = {
            "y": y,
            "y1": y1,
            "y2": y2,
            "y3": y3,
            "decoupling": decoupling,
            "drift": drift,
            "input_field": input_field,
            "integral": integral,
            "joint_accelerations": ca.vertcat(
                -(ca.mtimes(D0s, accelerations) + nonlinear[0]) / d00, accelerations
            ),
        }
        self._step = ca.Function("balancing", [X], [torque, extension_rate, eta], {"cse": True})
        self._rate = ca.Function("lyapunov_rate", [X], [V_rate_offset, V_rate_gain], {"cse": True})
        if self.compiled:
            self._step = compile_function(self._step)
            self._rate = compile_function(self._rate)
        self._step_buffer = BufferedFunction(self._step)
        self._rate_buffer = BufferedFunction(self._rate)
        self._extended = np.zeros(self._step.size1_in(0))
        self.integral_star = integral_star

    def _partial_integral(self, D: ca.SX, q: ca.SX) -> ca.SX:
        """``q0 + ∫_0^{q1} d01/d00 (s, q2, …) ds`` by Gauss-Legendre quadrature."""
        nodes, weights = np.polynomial.legendre.leggauss(GAUSS_LEGENDRE_NODES)
        ratio = D[0, 1] / D[0, 0]
        total = ca.SX(0)
        for node, weight in zip(nodes, weights):
            s = 0.5 * q[1] * (node + 1.0)
            total += 0.5 * q[1] * weight * ca.substitute(ratio, q[1], s)
        return q[0] + total

    def _extend(self, x: np.ndarray, xi: np.ndarray) -> np.ndarray:
        n2 = x.size
        self._extended[:n2] = x
        self._extended[n2:] = xi
        return self._extended

    def step(self, x: np.ndarray, xi: np.ndarray) -> BalancingStep:
        """Evaluate K_B at state x with extension state ξ."""
        torque, rate, eta = self._step_buffer(self._extend(x, xi))
        eta = eta.copy()
        return BalancingStep(
            torque=torque.copy(),
            extension_rate=rate.copy(),
            eta=eta,
            lyapunov=float(eta @ self.lyapunov.P @ eta),
        )

    def lyapunov_rate(self, x: np.ndarray, xi: np.ndarray) -> tuple[float, np.ndarray]:
        """``(a, b)`` with ``V̇ = a + b·τ`` for an applied torque τ, ξ following K_B's w."""
        offset, gain = self._rate_buffer(self._extend(x, xi))
        return float(offset[0]), gain.copy()
