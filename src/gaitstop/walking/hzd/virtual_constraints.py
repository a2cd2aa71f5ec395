"""Virtual constraints of the actuated joints on the phase (HZD; Westervelt et al. ch. 6).

``y = h0(q) − h_d(θ)``: h0(q) = q[1:] (the actuated joints), θ = c q the
walker's phase variable (:meth:`Walker.phase`), and h_d a Bézier polynomial
of the normalised phase s = (θ − θ⁺)/(θ⁻ − θ⁺), s = 0 just after an impact
and s = 1 at the next. On the zero-dynamics surface ``Z = {y = 0, ẏ = 0}``
the state is a function of (θ, θ̇): ``q = H⁻¹ (h_d(θ), θ)`` and
``q̇ = H⁻¹ (h_d'(θ), 1) θ̇`` with ``H = [h0'; c]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.walking.hzd.bezier import bezier_derivative


@dataclass(frozen=True)
class VirtualConstraints:
    """Bézier virtual constraints y = q[1:] − h_d(s).

    Attributes
    ----------
    coefficients : numpy.ndarray
        α, shape (n − 1, M + 1), rad; column k the k-th Bézier coefficient.
    theta_plus, theta_minus : float
        The phase θ just after an impact (s = 0) and at the next one (s = 1), rad.
    phase_coefficients : numpy.ndarray
        c (n,), θ = c q.
    """

    coefficients: np.ndarray
    theta_plus: float
    theta_minus: float
    phase_coefficients: np.ndarray

    def __post_init__(self):
        n = self.phase_coefficients.shape[0]
        if self.coefficients.ndim != 2 or self.coefficients.shape[0] != n - 1:
            raise SettingError(
                "coefficients", self.coefficients.shape, f"shape ({n - 1}, degree + 1)"
            )
        if self.coefficients.shape[1] < 4:
            raise SettingError("coefficients", self.coefficients.shape, "Bézier degree ≥ 3")
        if not abs(self.theta_minus - self.theta_plus) > 0.0:
            raise SettingError("theta_minus", self.theta_minus, "must differ from theta_plus")
        if self.phase_coefficients[0] == 0.0:
            raise SettingError(
                "phase_coefficients", self.phase_coefficients.tolist(), "c[0] ≠ 0 (θ needs q[0])"
            )

    @property
    def degree(self) -> int:
        """M, the Bézier degree."""
        return self.coefficients.shape[1] - 1

    @property
    def span(self) -> float:
        """θ⁻ − θ⁺, rad."""
        return self.theta_minus - self.theta_plus

    @cached_property
    def _lift(self) -> np.ndarray:
        """H⁻¹ with H = [0 | I; c]."""
        n = self.phase_coefficients.shape[0]
        return np.linalg.inv(np.vstack([np.eye(n)[1:], self.phase_coefficients]))

    def phase_fraction(self, q: np.ndarray) -> float:
        """s = (θ − θ⁺)/(θ⁻ − θ⁺)."""
        return float((self.phase_coefficients @ q - self.theta_plus) / self.span)

    def desired(self, theta: float, order: int = 0) -> np.ndarray:
        """d^order h_d / dθ^order at phase θ, shape (n − 1,)."""
        s = (theta - self.theta_plus) / self.span
        return bezier_derivative(self.coefficients, s, order) / self.span**order

    def outputs(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(y, ẏ) at state x."""
        n = self.phase_coefficients.shape[0]
        q, v = x[:n], x[n:]
        theta = self.phase_coefficients @ q
        slope = self.desired(theta, 1)
        return q[1:] - self.desired(theta), v[1:] - slope * (self.phase_coefficients @ v)

    def surface_state(self, theta: float, theta_rate: float) -> np.ndarray:
        """The state on Z at phase θ and phase rate θ̇."""
        q = self._lift @ np.append(self.desired(theta), theta)
        v = self._lift @ np.append(self.desired(theta, 1), 1.0) * theta_rate
        return np.concatenate([q, v])

    def started_at(self, x: np.ndarray) -> VirtualConstraints:
        """These constraints for a step that starts at ``x``: y = ẏ = 0 there.

        θ⁺ becomes θ(x); α_0 and α_1 are set from x's actuated angles and
        their phase slope (``α_1 = α_0 + (θ⁻ − θ⁺) q̇[1:] / (M θ̇)``), the rest
        kept, so the correction fades over the first part of the step. On the
        gait's orbit this returns the constraints themselves (to rounding);
        after a change of gait, or any state off the constraints' surface, it
        removes the jump in the outputs that would otherwise be corrected by
        a torque transient at the step's start.
        """
        n = self.phase_coefficients.shape[0]
        q, v = x[:n], x[n:]
        theta, theta_rate = self.phase_coefficients @ q, self.phase_coefficients @ v
        coefficients = self.coefficients.copy()
        coefficients[:, 0] = q[1:]
        span = self.theta_minus - theta
        coefficients[:, 1] = q[1:] + span * v[1:] / (self.degree * theta_rate)
        return VirtualConstraints(
            coefficients, float(theta), self.theta_minus, self.phase_coefficients
        )
