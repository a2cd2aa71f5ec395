"""The planar friction cone Q (eq. 7) with a bound on the normal force.

In the plane the cone ``F_N ≥ 0, |F_T| ≤ μ F_N`` is exactly the pyramid
``−F_N ≤ 0, F_T − μF_N ≤ 0, −F_T − μF_N ≤ 0``; with ``F_N ≤ F_max`` it is the
triangle drawn in the thesis's Fig. 5.8.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.numbers import check_field_types


@dataclass(frozen=True)
class FrictionCone:
    """Friction pyramid with coefficient ``mu`` and normal-force bound ``f_max``.

    Parameters
    ----------
    mu : float
        Coefficient of static friction, > 0.
    f_max : float
        Upper bound on F_N, N (``inf`` for none).
    """

    mu: float
    f_max: float = np.inf

    def __post_init__(self):
        check_field_types(self)
        if not (np.isfinite(self.mu) and self.mu > 0.0):
            raise SettingError(
                "mu", self.mu, "the friction coefficient must be positive and finite"
            )
        if not self.f_max > 0.0:
            raise SettingError("f_max", self.f_max, "must be positive (inf: no bound)")
        rows = [[0.0, -1.0], [1.0, -self.mu], [-1.0, -self.mu]]
        bounds = [0.0, 0.0, 0.0]
        if np.isfinite(self.f_max):
            rows.append([0.0, 1.0])
            bounds.append(self.f_max)
        matrix, bound = np.array(rows), np.array(bounds)
        matrix.flags.writeable = False
        bound.flags.writeable = False
        object.__setattr__(self, "_inequalities", (matrix, bound))

    def inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` with the cone as ``G F ≤ h`` on F = (F_T, F_N) (read-only arrays).

        Rows: lift-off ``−F_N ≤ 0``; slip forward ``F_T − μF_N ≤ 0``; slip
        backward ``−F_T − μF_N ≤ 0``; and ``F_N ≤ F_max`` when finite.
        """
        return self._inequalities

    def contains(self, force: np.ndarray, tolerance: float = 0.0) -> bool:
        """Whether (F_T, F_N) satisfies every inequality to within ``tolerance`` N."""
        matrix, bound = self.inequalities()
        return bool(np.all(matrix @ np.asarray(force) <= bound + tolerance))

    def margin(self, force: np.ndarray) -> float:
        """Signed Euclidean distance (N) from (F_T, F_N) to the set's boundary.

        Positive inside, negative outside, zero on the boundary. The set is the
        cone truncated at ``F_max`` (a triangle) or the cone itself.
        """
        tangential, normal = float(force[0]), float(force[1])
        mu = self.mu
        distance = min(
            _distance_to_edge(tangential, normal, mu, self.f_max),
            _distance_to_edge(-tangential, normal, mu, self.f_max),
        )
        if np.isfinite(self.f_max):
            half_width = mu * self.f_max
            along = min(max(tangential, -half_width), half_width)
            distance = min(distance, float(np.hypot(tangential - along, normal - self.f_max)))
        return distance if self.contains(force) else -distance


def _distance_to_edge(tangential: float, normal: float, mu: float, f_max: float) -> float:
    """Distance from (F_T, F_N) to the edge from the apex along (μ, 1), up to F_max."""
    norm_squared = mu * mu + 1.0
    t = max(0.0, (tangential * mu + normal) / norm_squared)
    if np.isfinite(f_max):
        t = min(t, f_max)
    return float(np.hypot(tangential - t * mu, normal - t))
