"""Blocked regions (thesis §3.4.2, Fig. 3.3): velocities at which U(x) = ∅.

At a fixed configuration q the GRF is ``F = A(q) u + b(q, q̇)`` with A
independent of q̇ and b exactly quadratic in q̇ (Coriolis and centripetal
terms), so b's quadratic form is recovered exactly from a few evaluations
and the whole velocity grid is evaluated at once. With two inputs, U(x) is a
polygon in a fixed set of directions (the cone rows G_F A and the torque
box): it is non-empty exactly when one of the pairwise intersections of its
edge lines satisfies every row, which is tested for all grid points together.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from gaitstop.contact.admissible_set import is_blocked, torque_space_inequalities
from gaitstop.model.standing_model import StandingModel

TOLERANCE = 1e-9


def grf_offset_quadratic_form(biped: StandingModel, q: np.ndarray):
    """``(b0, M)`` with ``b(q, q̇) = b0 + [q̇ᵀ M_k q̇]_k`` at configuration q (exact)."""
    n = biped.n_links

    def offset(v):
        return biped.grf_affine(np.concatenate([q, v]))[1]

    b0 = offset(np.zeros(n))
    M = np.zeros((2, n, n))
    single = [offset(np.eye(n)[i]) - b0 for i in range(n)]
    for i in range(n):
        M[:, i, i] = single[i]
        for j in range(i + 1, n):
            both = offset(np.eye(n)[i] + np.eye(n)[j]) - b0
            M[:, i, j] = M[:, j, i] = 0.5 * (both - single[i] - single[j])
    return b0, M


def _nonempty_polygons(G: np.ndarray, H: np.ndarray) -> np.ndarray:
    """For rows ``G u ≤ H[p]`` (2 inputs, one bound vector per point p): non-empty?"""
    found = np.zeros(H.shape[0], dtype=bool)
    for i, j in combinations(range(G.shape[0]), 2):
        pair = G[[i, j]]
        if abs(np.linalg.det(pair)) < 1e-12:
            continue
        vertices = np.linalg.solve(pair, H[:, [i, j]].T).T
        feasible = np.all(vertices @ G.T <= H + TOLERANCE * (1.0 + np.abs(H)), axis=1)
        found |= feasible
    return found


def blocked_regions(biped: StandingModel, q: np.ndarray, velocity_grid: np.ndarray) -> np.ndarray:
    """Which velocities at configuration q admit no torque keeping the GRF in the cone.

    Parameters
    ----------
    biped : StandingModel
    q : numpy.ndarray
        Configuration, shape (n,).
    velocity_grid : numpy.ndarray
        Velocities, shape (P, n).

    Returns
    -------
    numpy.ndarray
        Boolean, shape (P,): True where U(x) = ∅ under the torque limits and F_max.
    """
    q = np.asarray(q, dtype=float)
    velocities = np.atleast_2d(np.asarray(velocity_grid, dtype=float))
    if biped.n_inputs != 2:
        return np.array([is_blocked(biped, np.concatenate([q, v])) for v in velocities])
    A, b0 = biped.grf_affine(np.concatenate([q, np.zeros(biped.n_links)]))
    _, M = grf_offset_quadratic_form(biped, q)
    offsets = b0 + np.einsum("pi,kij,pj->pk", velocities, M, velocities)
    G, _ = torque_space_inequalities(A, np.zeros(2), biped.friction_cone, biped.torque_limits)
    cone_matrix, cone_bound = biped.friction_cone.inequalities()
    n_cone = cone_matrix.shape[0]
    bounds = np.empty((velocities.shape[0], G.shape[0]))
    bounds[:, :n_cone] = cone_bound - offsets @ cone_matrix.T
    finite = biped.torque_limits[np.isfinite(biped.torque_limits)]
    bounds[:, n_cone:] = np.concatenate([finite, finite])
    return ~_nonempty_polygons(G, bounds)
