"""The admissible torques U(x) (eq. 34/115): a polytope in torque space.

With F = A(x) u + b(x) (notes §3), the cone ``G F ≤ h`` and the torque box
give ``U(x) = {u : G A u ≤ h − G b, |u| ≤ u_max}``. Emptiness (a blocked
state) is decided exactly: an interval for one input, half-plane clipping of
the torque box for two, Fourier-Motzkin elimination to two for three, and a
linear programme beyond.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from gaitstop.contact.friction_cone import FrictionCone

UNBOUNDED_TORQUE = 1e6
"""Box half-width (N m) used for emptiness tests when a joint has no torque limit."""


@dataclass(frozen=True)
class AdmissibleSet:
    """``{u : G u ≤ h}``: the torques keeping the GRF in the cone at one state.

    Attributes
    ----------
    G : numpy.ndarray
        Shape (k, m), cone rows (in torque space) followed by the torque box.
    h : numpy.ndarray
        Shape (k,).
    is_empty : bool
        True when no torque is admissible (U(x) = ∅, a blocked state).
    vertices : numpy.ndarray or None
        For m ≤ 2, the polytope's vertices (m = 1: the interval's two ends;
        m = 2: the polygon, counter-clockwise); None for m > 2.
    """

    G: np.ndarray
    h: np.ndarray
    is_empty: bool
    vertices: np.ndarray | None

    def contains(self, u: np.ndarray, tolerance: float = 1e-9) -> bool:
        """Whether torque ``u`` is admissible to within ``tolerance``."""
        return bool(np.all(self.G @ np.asarray(u) <= self.h + tolerance))


def torque_space_inequalities(
    A: np.ndarray,
    b: np.ndarray,
    cone: FrictionCone | tuple[np.ndarray, np.ndarray],
    torque_limits: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(G, h)`` of U(x) from the contact wrench's affine form ``w = A u + b``.

    Parameters
    ----------
    A : numpy.ndarray
        Shape (k, m): the GRF's (k = 2), or a flat foot's wrench (k = 3).
    b : numpy.ndarray
        Shape (k,).
    cone : FrictionCone or tuple of numpy.ndarray
        The cone, or the contact's ``(G, h)`` on w.
    torque_limits : numpy.ndarray
        Shape (m,); infinite entries add no box row.
    """
    cone_matrix, cone_bound = cone.inequalities() if isinstance(cone, FrictionCone) else cone
    m = A.shape[1]
    rows = [cone_matrix @ A]
    bounds = [cone_bound - cone_matrix @ b]
    finite = np.isfinite(torque_limits)
    identity = np.eye(m)[finite]
    rows += [identity, -identity]
    bounds += [torque_limits[finite], torque_limits[finite]]
    return np.vstack(rows), np.concatenate(bounds)


def _interval(G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    lower, upper = -UNBOUNDED_TORQUE, UNBOUNDED_TORQUE
    for coefficient, bound in zip(G[:, 0], h):
        if coefficient > 0.0:
            upper = min(upper, bound / coefficient)
        elif coefficient < 0.0:
            lower = max(lower, bound / coefficient)
        elif bound < 0.0:
            return None
    return np.array([[lower], [upper]]) if lower <= upper else None


def _clip_polygon(G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """Sutherland-Hodgman clipping of a large square by each half-plane ``g·u ≤ h``.

    Plain floats: for a handful of vertices this is several times faster than
    numpy's per-call overhead.
    """
    s = UNBOUNDED_TORQUE
    polygon = [(-s, -s), (s, -s), (s, s), (-s, s)]
    for (g0, g1), bound in zip(G.tolist(), h.tolist()):
        values = [g0 * a + g1 * b - bound for a, b in polygon]
        if max(values) <= 0.0:
            continue
        if min(values) > 0.0:
            return None
        clipped = []
        count = len(polygon)
        for index in range(count):
            following = (index + 1) % count
            value, next_value = values[index], values[following]
            if value <= 0.0:
                clipped.append(polygon[index])
            if (value <= 0.0) != (next_value <= 0.0):
                t = value / (value - next_value)
                (a0, a1), (b0, b1) = polygon[index], polygon[following]
                clipped.append((a0 + t * (b0 - a0), a1 + t * (b1 - a1)))
        polygon = clipped
    return np.array(polygon)


def _eliminate_last_input(G: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fourier-Motzkin: the projection of ``{u : G u ≤ h}`` onto all inputs but the last."""
    last = G[:, -1]
    upper, lower, free = last > 0.0, last < 0.0, last == 0.0
    scaled_upper = np.hstack([G[upper, :-1], h[upper, None]]) / last[upper, None]
    scaled_lower = np.hstack([G[lower, :-1], h[lower, None]]) / -last[lower, None]
    combined = (scaled_upper[:, None, :] + scaled_lower[None, :, :]).reshape(-1, G.shape[1])
    return (
        np.vstack([G[free, :-1], combined[:, :-1]]),
        np.concatenate([h[free], combined[:, -1]]),
    )


def _linear_programme_is_feasible(G: np.ndarray, h: np.ndarray) -> bool:
    m = G.shape[1]
    result = linprog(
        np.zeros(m),
        A_ub=G,
        b_ub=h,
        bounds=[(-UNBOUNDED_TORQUE, UNBOUNDED_TORQUE)] * m,
        method="highs",
    )
    return result.status == 0


def polytope(G: np.ndarray, h: np.ndarray) -> AdmissibleSet:
    """The :class:`AdmissibleSet` ``{u : G u ≤ h}`` with its emptiness decided exactly."""
    m = G.shape[1]
    if m == 1:
        vertices = _interval(G, h)
        return AdmissibleSet(G, h, vertices is None, vertices)
    if m == 2:
        vertices = _clip_polygon(G, h)
        return AdmissibleSet(G, h, vertices is None, vertices)
    if m == 3:
        projected = _clip_polygon(*_eliminate_last_input(G, h))
        return AdmissibleSet(G, h, projected is None, None)
    return AdmissibleSet(G, h, not _linear_programme_is_feasible(G, h), None)


def admissible_set(biped, x: np.ndarray, cone: FrictionCone | None = None) -> AdmissibleSet:
    """U(x): torques that keep the GRF in the cone, under F_max and the torque limits.

    Parameters
    ----------
    biped : StandingModel
    x : numpy.ndarray
        State (q, q̇), shape (2n,).
    cone : FrictionCone, optional
        Defaults to the model's own.

    Returns
    -------
    AdmissibleSet
    """
    A, b = biped.wrench_affine(biped.check_state(x))
    G, h = torque_space_inequalities(A, b, biped.contact_inequalities(cone), biped.torque_limits)
    return polytope(G, h)


def is_blocked(biped, x: np.ndarray, cone: FrictionCone | None = None) -> bool:
    """Whether U(x) = ∅: no admissible torque keeps the foot from slipping or lifting."""
    return admissible_set(biped, x, cone).is_empty


FEASIBLE, BLOCKED, OUTSIDE_THE_CONE = "feasible", "blocked", "outside the cone"


def initial_feasibility(biped, x0: np.ndarray, torque0: np.ndarray) -> str:
    """Whether the foot can be held from x0 with actual torques torque0.

    Returns
    -------
    str
        ``"feasible"``; ``"blocked"`` (U(x0) = ∅: no torque keeps the GRF in
        the cone); or ``"outside the cone"`` (the GRF under torque0 already is).
    """
    if is_blocked(biped, x0):
        return BLOCKED
    G, h = biped.contact_inequalities()
    wrench = biped.contact_wrench(biped.grf(x0, torque0), torque0)
    return FEASIBLE if np.all(G @ wrench <= h + 1e-9) else OUTSIDE_THE_CONE
