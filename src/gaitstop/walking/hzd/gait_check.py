"""Check a gait as the field does: fixed point, Poincaré eigenvalues, torques and the cone.

On the full closed-loop hybrid system (Pinocchio plant, HZD controller,
impact map), not on the optimiser's model: Newton's method finds the fixed
point of the return map on the post-impact section, the eigenvalues of its
numerical Jacobian there decide stability, and one simulated period gives
the speed, the torques, the single-support GRF (every sample, the first one
right after the impact) and the impact impulse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.poincare import ReturnMap


@dataclass(frozen=True)
class GaitCheck:
    """What one period of a gait measures on the closed loop.

    Attributes
    ----------
    fixed_point : numpy.ndarray
        x⁺* (2n,).
    residual : float
        ‖P(x⁺*) − x⁺*‖_∞.
    eigenvalues : numpy.ndarray
        Of ∂P/∂x at x⁺*, by decreasing modulus (complex).
    speed, step_length, step_duration : float
        m/s, m, s.
    max_torque : float
        max |u| over the step, N m.
    min_normal_force : float
        Lowest stance F_N in single support, N.
    max_friction_ratio : float
        Highest |F_T / F_N| in single support.
    impact_friction_ratio : float
        |F_T / F_N| of the impact impulse.
    impact_normal_impulse : float
        F_N of the impulse, N s (> 0: no rebound).
    lift_velocity : float
        The old stance foot's vertical velocity after the impact, m/s (≥ 0: it lifts).
    """

    fixed_point: np.ndarray
    residual: float
    eigenvalues: np.ndarray
    speed: float
    step_length: float
    step_duration: float
    max_torque: float
    min_normal_force: float
    max_friction_ratio: float
    impact_friction_ratio: float
    impact_normal_impulse: float
    lift_velocity: float

    @property
    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of the return map's Jacobian."""
        return float(np.abs(self.eigenvalues).max())

    def is_stable(self) -> bool:
        """Every eigenvalue inside the unit circle."""
        return self.spectral_radius < 1.0

    def properties(self) -> dict:
        """The measurements as a JSON-ready dict (eigenvalues as [re, im] pairs)."""
        return {
            "speed": self.speed,
            "step_length": self.step_length,
            "step_duration": self.step_duration,
            "max_torque": self.max_torque,
            "min_normal_force": self.min_normal_force,
            "max_friction_ratio": self.max_friction_ratio,
            "impact_friction_ratio": self.impact_friction_ratio,
            "impact_normal_impulse": self.impact_normal_impulse,
            "lift_velocity": self.lift_velocity,
            "fixed_point_residual": self.residual,
            "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues],
        }


def check_gait(controller: HZDController, guess: np.ndarray, time_step: float = 1e-3) -> GaitCheck:
    """Find the gait's fixed point from ``guess`` and measure one period there.

    Parameters
    ----------
    controller : HZDController
    guess : numpy.ndarray
        A post-impact state near the fixed point (the optimiser's x⁺).
    time_step : float
        RK4 step, s.

    Returns
    -------
    GaitCheck
    """
    walker = controller.walker
    return_map = ReturnMap(controller, time_step)
    fixed_point, residual = return_map.fixed_point(guess)
    eigenvalues = np.linalg.eigvals(return_map.jacobian(fixed_point))
    step = return_map.step(fixed_point)
    forces = np.array([walker.grf(x, u) for x, u in zip(step.states, step.torques)])
    impulse = step.impact.impulse
    return GaitCheck(
        fixed_point=fixed_point,
        residual=residual,
        eigenvalues=eigenvalues[np.argsort(-np.abs(eigenvalues))],
        speed=float(step.impact.step[0] / step.duration),
        step_length=float(step.impact.step[0]),
        step_duration=step.duration,
        max_torque=float(np.abs(step.torques).max()),
        min_normal_force=float(forces[:, 1].min()),
        max_friction_ratio=float(np.abs(forces[:, 0] / forces[:, 1]).max()),
        impact_friction_ratio=float(abs(impulse[0] / impulse[1])),
        impact_normal_impulse=float(impulse[1]),
        lift_velocity=float(step.impact.lift_velocity[1]),
    )
