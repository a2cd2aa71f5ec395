"""The HZD walking controller: input-output linearisation of the virtual constraints.

``ÿ = L_g L_f h · u + L_f² h`` with ``y`` the virtual constraints; the
controller sets ``ÿ = −K_p y − K_d ẏ``:

    u = (L_g L_f h)⁻¹ (−L_f² h − K_p y − K_d ẏ),

``L_g L_f h = H_y M⁻¹ B`` and ``L_f² h = −H_y M⁻¹ h − h_d''(θ) θ̇²`` with
``H_y = ∂y/∂q = [0 | I] − h_d'(θ) c`` (θ is linear in q), then clips u to
the torque limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.model.walker import Walker


@dataclass(frozen=True)
class HZDGains:
    """PD gains of the output dynamics ÿ = −K_p y − K_d ẏ (1/s², 1/s).

    The default is critically damped at 20 rad/s.
    """

    proportional: float = 400.0
    derivative: float = 40.0


class HZDController:
    """u(x) enforcing virtual constraints on a walker in single support.

    Parameters
    ----------
    walker : Walker
    constraints : VirtualConstraints
    gains : HZDGains
    """

    def __init__(
        self, walker: Walker, constraints: VirtualConstraints, gains: HZDGains | None = None
    ):
        self.walker = walker
        self.constraints = constraints
        self.gains = HZDGains() if gains is None else gains

    def unsaturated(self, x: np.ndarray) -> np.ndarray:
        """The linearising torque before clipping, N m."""
        walker, constraints = self.walker, self.constraints
        n = walker.n_links
        q, v = x[:n], x[n:]
        c = constraints.phase_coefficients
        theta, theta_rate = c @ q, c @ v
        slope = constraints.desired(theta, 1)
        y = q[1:] - constraints.desired(theta)
        y_rate = v[1:] - slope * theta_rate
        output_jacobian = np.eye(n)[1:] - np.outer(slope, c)
        mass = walker.mass_matrix(q)
        solved = np.linalg.solve(
            mass, np.column_stack([walker.actuation, walker.nonlinear_effects(q, v)])
        )
        decoupling = output_jacobian @ solved[:, :-1]
        drift = -output_jacobian @ solved[:, -1] - constraints.desired(theta, 2) * theta_rate**2
        command = -self.gains.proportional * y - self.gains.derivative * y_rate - drift
        return np.linalg.solve(decoupling, command)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The torque u(x), clipped to ±the walker's torque limits, N m."""
        limits = self.walker.torque_limits
        return np.clip(self.unsaturated(x), -limits, limits)
