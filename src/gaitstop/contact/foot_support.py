"""A sagittal foot: the heel-to-toe support a flat foot stands on (issue 23).

A flat foot rests on the ground between its heel and its toe; the chain
pivots at the ankle, whose torque τ_a the foot passes to the ground. With
the ankle a height d above the sole, the foot's mass m_f with its centre of
mass c ahead of the ankle, and F = (F_T, F_N) the force the foot exerts on
the chain at the ankle (the standing model's GRF), the ground pushes on the
foot with ``(F_T, F_N + m_f g)`` at the centre of pressure, a distance

    p = (τ_a + c m_f g − d F_T) / (F_N + m_f g)

ahead of the ankle (the foot's moment balance about the ankle, angles
counter-clockwise from +x to +z). The foot stays flat while
``−heel ≤ p ≤ toe``, and does not slide while the ground force is in the
friction cone: together the sagittal contact wrench cone, linear in
``w = (F_T, F_N, τ_a)``. A point foot is the case heel = toe = d = m_f = 0,
where the rows force τ_a = 0: an unactuated pivot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import SettingError
from gaitstop.numbers import check_field_types


@dataclass(frozen=True)
class FootSupport:
    """The foot's extent on the ground and what it carries, in the sagittal plane.

    Parameters
    ----------
    heel : float
        How far behind the ankle the foot's support reaches, m (≥ 0).
    toe : float
        How far ahead of the ankle it reaches, m (≥ 0).
    ankle_height : float
        d, the ankle axis above the sole, m (≥ 0).
    mass : float
        m_f, the part of the foot below the ankle, kg (≥ 0).
    com_forward : float
        c, its centre of mass ahead of the ankle, m.
    source : str
        Where the numbers come from (a collision geometry, frames, given).
    """

    heel: float = 0.0
    toe: float = 0.0
    ankle_height: float = 0.0
    mass: float = 0.0
    com_forward: float = 0.0
    source: str = "a point foot"

    def __post_init__(self):
        check_field_types(self)
        for name in ("heel", "toe", "ankle_height", "mass"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise SettingError(name, value, "a foot's extent or mass must be finite and >= 0")
        if not np.isfinite(self.com_forward):
            raise SettingError("com_forward", self.com_forward, "must be finite")

    @property
    def is_point(self) -> bool:
        """Whether the foot is a point (no support to shift the pressure along)."""
        return self.heel == 0.0 and self.toe == 0.0

    @property
    def length(self) -> float:
        """Heel to toe, m."""
        return self.heel + self.toe

    def ground_force(self, force: np.ndarray, gravity: float) -> np.ndarray:
        """The ground's force on the foot, ``(F_T, F_N + m_f g)``, from the ankle's F."""
        force = np.asarray(force, dtype=float)
        return force + np.array([0.0, self.mass * gravity])

    def centre_of_pressure(self, force: np.ndarray, ankle_torque: float, gravity: float) -> float:
        """p, the centre of pressure ahead of the ankle, m (nan when nothing presses)."""
        tangential, normal = self.ground_force(force, gravity)
        moment = ankle_torque + self.com_forward * self.mass * gravity
        moment -= self.ankle_height * tangential
        return float(moment / normal) if normal > 0.0 else float("nan")

    def pressure_inequalities(self, gravity: float) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` with ``−heel ≤ p ≤ toe`` as ``G w ≤ h`` on ``w = (F_T, F_N, τ_a)``.

        Rows: the pressure at the toe ``τ_a − d F_T − toe F_N ≤ (toe − c) m_f g``,
        at the heel ``−τ_a + d F_T − heel F_N ≤ (heel + c) m_f g`` (the foot
        would roll about that edge beyond it).
        """
        weight = self.mass * gravity
        d = self.ankle_height
        matrix = np.array([[-d, -self.toe, 1.0], [d, -self.heel, -1.0]])
        bound = np.array(
            [(self.toe - self.com_forward) * weight, (self.heel + self.com_forward) * weight]
        )
        return matrix, bound

    def wrench_inequalities(
        self, cone: FrictionCone | tuple[np.ndarray, np.ndarray], gravity: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The sagittal contact wrench cone as ``G w ≤ h`` on ``w = (F_T, F_N, τ_a)``.

        The friction cone's rows (``cone``, or its ``(G, h)`` on (F_T, F_N):
        a tightened one) on the ground force ``(F_T, F_N + m_f g)``, then the
        two pressure rows of :meth:`pressure_inequalities`.
        """
        cone_matrix, cone_bound = cone.inequalities() if isinstance(cone, FrictionCone) else cone
        offset = cone_matrix @ np.array([0.0, self.mass * gravity])
        friction = np.hstack([cone_matrix, np.zeros((cone_matrix.shape[0], 1))])
        pressure, pressure_bound = self.pressure_inequalities(gravity)
        return np.vstack([friction, pressure]), np.concatenate(
            [cone_bound - offset, pressure_bound]
        )

    def describe(self) -> str:
        """One line naming the contact, for reports."""
        if self.is_point:
            return f"point foot ({self.source})"
        return (
            f"flat foot: heel {self.heel:.3g} m behind and toe {self.toe:.3g} m ahead of the"
            f" ankle, ankle {self.ankle_height:.3g} m above the sole, foot {self.mass:.3g} kg"
            f" ({self.source})"
        )
