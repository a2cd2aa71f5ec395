"""The swing foot's impact with the ground and the legs' relabelling (thesis §3.7.1, eq. 9).

A rigid, perfectly inelastic impact, the old stance foot free to lift
(Westervelt, Grizzle et al., *Feedback Control of Dynamic Bipedal Robot
Locomotion*, §3.4): in the extended coordinates ``q_e = (p_x, p_z, q)`` (p the
stance foot),

    [M_e  −E2ᵀ] [q̇_e⁺]   [M_e q̇_e⁻]
    [E2     0 ] [ F  ] = [   0    ],

E2 = ∂p_swing/∂q_e, F the impulse on the swing foot; then the legs swap
roles (:meth:`Walker.relabel`). The impact is admissible when F lies in the
friction cone (no slip, F_N > 0: no rebound, eq. 9-10) and the old stance foot
lifts (its vertical velocity after the impact is ≥ 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitstop.walking.model.walker import LOCAL_WORLD_ALIGNED, PLANE, Walker
from gaitstop.walking.model.walker_models import build_walker_model


@dataclass(frozen=True)
class ImpactResult:
    """What the impact does.

    Attributes
    ----------
    state : numpy.ndarray
        x⁺ (2n,), relabelled: the old swing leg is the new stance leg.
    velocity : numpy.ndarray
        q̇⁺ (n,) before relabelling (the old labelling, stance foot free).
    impulse : numpy.ndarray
        (F_T, F_N) on the new stance foot, N s.
    lift_velocity : numpy.ndarray
        The old stance foot's velocity right after the impact (forward, up), m/s.
    step : numpy.ndarray
        The new stance foot relative to the old one (forward, up), m.
    """

    state: np.ndarray
    velocity: np.ndarray
    impulse: np.ndarray
    lift_velocity: np.ndarray
    step: np.ndarray

    def cone_margin(self, mu: float) -> float:
        """μ F_N − |F_T| of the impulse, N s (≥ 0: no slip)."""
        return float(mu * self.impulse[1] - abs(self.impulse[0]))

    def is_admissible(self, mu: float, tolerance: float = 0.0) -> bool:
        """No slip and no rebound (impulse in the cone, F_N > 0) and the old stance foot lifts."""
        return (
            self.impulse[1] > 0.0
            and self.cone_margin(mu) >= -tolerance
            and self.lift_velocity[1] >= -tolerance
        )


class ImpactMap:
    """The impact map of a walker, on Pinocchio's planar-floating (extended) model.

    Parameters
    ----------
    walker : Walker
    """

    def __init__(self, walker: Walker):
        self.walker = walker
        self.model = build_walker_model(walker.chain, walker.gravity, "planar")
        self.data = self.model.createData()
        self._swing_foot = self.model.getFrameId("swing_foot")

    def extended_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_e(q) of the extended coordinates (p_x, p_z, q), shape (n + 2, n + 2)."""
        configuration = np.concatenate([np.zeros(2), q])
        upper = pin.crba(self.model, self.data, configuration)
        return np.triu(upper) + np.triu(upper, 1).T

    def swing_foot_jacobian(self, q: np.ndarray) -> np.ndarray:
        """E2 = ∂p_swing/∂q_e, shape (2, n + 2)."""
        configuration = np.concatenate([np.zeros(2), q])
        jacobian = pin.computeFrameJacobian(
            self.model, self.data, configuration, self._swing_foot, LOCAL_WORLD_ALIGNED
        )
        return jacobian[PLANE]

    def __call__(self, x_minus: np.ndarray) -> ImpactResult:
        """The impact at the pre-impact state ``x_minus`` (2n,).

        Parameters
        ----------
        x_minus : numpy.ndarray
            The state at touchdown, old labelling (stance foot at rest).

        Returns
        -------
        ImpactResult
        """
        walker = self.walker
        x_minus = walker.check_state(x_minus, "x_minus")
        n = walker.n_links
        q, v = x_minus[:n], x_minus[n:]
        mass = self.extended_mass_matrix(q)
        contact = self.swing_foot_jacobian(q)
        kkt = np.block([[mass, -contact.T], [contact, np.zeros((2, 2))]])
        rhs = np.concatenate([mass @ np.concatenate([np.zeros(2), v]), np.zeros(2)])
        solution = np.linalg.solve(kkt, rhs)
        extended_velocity, impulse = solution[: n + 2], solution[n + 2 :]
        velocity = extended_velocity[2:]
        return ImpactResult(
            state=walker.relabel(np.concatenate([q, velocity])),
            velocity=velocity,
            impulse=impulse,
            lift_velocity=extended_velocity[:2],
            step=walker.swing_foot_position(q),
        )
