"""The stopping touchdown: the swing foot lands at the stance foot and both stay (thesis §3.3.1).

Unlike a walking impact (:mod:`gaitstop.walking.model.impact`), the old stance foot
does not lift: after the touchdown at t_g both feet are held at one point.
A rigid, perfectly inelastic impact with both contacts, in the extended
coordinates ``q_e = (p_x, p_z, q)`` (p the stance foot):

    [M_e  −Eᵀ] [q̇_e⁺]   [M_e q̇_e⁻]
    [E     0 ] [  F  ] = [   0    ],   E = [∂p_stance/∂q_e; ∂p_swing/∂q_e],

F = (F_stance, F_swing) the impulses on the two feet (N s). Every impulse
acts at the one point, so the angular momentum about it is conserved. With
the legs identical (eq. 38) the two contacts leave exactly the legs-together
motions (:mod:`gaitstop.termination.legs_together`): the post-impact velocity has
identical legs. The touchdown is admissible (eq. 9-10: no slip, no rebound)
when the impulse on the shared point (the legs-together contact) and the
landing foot's own are compressive and inside the friction cone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.walking.model.impact import ImpactMap, ImpactResult
from gaitstop.walking.model.walker import Walker


@dataclass(frozen=True)
class StoppingImpactResult(ImpactResult):
    """What the stopping touchdown does.

    ``state`` is x⁺ in the old labelling (no relabelling: both feet stay);
    ``impulse`` is the swing foot's, ``lift_velocity`` the stance foot's
    velocity after the impact (zero: it is held), ``step`` the swing foot
    relative to the stance foot at touchdown (zero when eq. 38 holds).

    Attributes
    ----------
    stance_impulse : numpy.ndarray
        (F_T, F_N) on the stance foot, N s.
    """

    stance_impulse: np.ndarray

    @property
    def total_impulse(self) -> np.ndarray:
        """The impulse on the one ground point of both feet (the legs-together contact), N s."""
        return self.impulse + self.stance_impulse

    def cone_margin(self, mu: float) -> float:
        """min of μ F_N − |F_T| over the total impulse and the landing foot's, N s."""
        return float(min(mu * f[1] - abs(f[0]) for f in (self.total_impulse, self.impulse)))

    def distance_inside_cone(self, mu: float) -> float:
        """The smaller signed distance to the cone's boundary, total or landing impulse, N s."""
        cone = FrictionCone(mu)
        return float(min(cone.margin(self.total_impulse), cone.margin(self.impulse)))

    def is_admissible(self, mu: float, tolerance: float = 0.0) -> bool:
        """No slip, no rebound (eq. 9-10) at the legs-together contact and the landing foot.

        The total impulse and the landing foot's are compressive and inside
        the cone. The stance foot's own share is not bounded (see
        :mod:`gaitstop.termination.stopping_step`: at one point the two feet
        squeeze each other).
        """
        return bool(
            self.impulse[1] > 0.0
            and self.total_impulse[1] > 0.0
            and self.cone_margin(mu) >= -tolerance
        )


class StoppingImpact:
    """The impact of the swing foot with both feet held afterwards.

    Parameters
    ----------
    walker : Walker
    """

    def __init__(self, walker: Walker):
        self.walker = walker
        self._walking = ImpactMap(walker)

    def __call__(self, x_minus: np.ndarray) -> StoppingImpactResult:
        """The touchdown at the pre-impact state ``x_minus`` (2n, stance foot at rest)."""
        walker = self.walker
        x_minus = walker.check_state(x_minus, "x_minus")
        n = walker.n_links
        q, v = x_minus[:n], x_minus[n:]
        mass = self._walking.extended_mass_matrix(q)
        contacts = np.vstack(
            [np.hstack([np.eye(2), np.zeros((2, n))]), self._walking.swing_foot_jacobian(q)]
        )
        kkt = np.block([[mass, -contacts.T], [contacts, np.zeros((4, 4))]])
        rhs = np.concatenate([mass @ np.concatenate([np.zeros(2), v]), np.zeros(4)])
        solution = np.linalg.solve(kkt, rhs)
        velocity = solution[2 : n + 2]
        return StoppingImpactResult(
            state=np.concatenate([q, velocity]),
            velocity=velocity,
            impulse=solution[n + 4 : n + 6],
            lift_velocity=solution[:2],
            step=walker.swing_foot_position(q),
            stance_impulse=solution[n + 2 : n + 4],
        )
