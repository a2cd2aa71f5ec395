"""Polytope-constrained backward-pass QP, solved with proxsuite and polished.

``min ½ δuᵀ H δu + gᵀ δu  s.t.  C δu ≤ d``. proxsuite's dense solver finds
the minimiser and its active set; the active set's equality-constrained KKT
system is then solved exactly, which both polishes the minimiser and gives
the feedback gain's null-space projector (the polytope analogue of the box
QP's "clamped directions get no feedback").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite

ACTIVE_TOLERANCE = 1e-7
INFINITY = 1e20


@dataclass(frozen=True)
class PolytopeQPSolution:
    """Minimiser, active rows and the null-space basis of the active rows.

    Attributes
    ----------
    x : numpy.ndarray
    active : numpy.ndarray
        Boolean mask of the rows of C that hold with equality.
    null_space : numpy.ndarray
        (n, r) orthonormal basis of the directions the active rows leave free.
    success : bool
        False when the QP is infeasible or H is not positive definite on the
        null space.
    """

    x: np.ndarray
    active: np.ndarray
    null_space: np.ndarray
    success: bool


class PolytopeQP:
    """A reusable proxsuite workspace for QPs of one size (n variables, p rows)."""

    def __init__(self, n: int, p: int):
        self.n, self.p = n, p
        self.solver = proxsuite.proxqp.dense.QP(n, 0, p)
        self.solver.settings.eps_abs = 1e-10
        self.solver.settings.eps_rel = 0.0
        self.solver.settings.max_iter = 1000
        self.initialised = False
        self._lower = -INFINITY * np.ones(p)

    def solve(
        self, H: np.ndarray, g: np.ndarray, C: np.ndarray, d: np.ndarray
    ) -> PolytopeQPSolution:
        """Minimise ``½ xᵀHx + gᵀx`` subject to ``C x ≤ d``."""
        bound = np.minimum(d, INFINITY)
        if self.initialised:
            self.solver.update(H, g, None, None, C, self._lower, bound)
        else:
            self.solver.init(H, g, None, None, C, self._lower, bound)
            self.initialised = True
        self.solver.solve()
        status = self.solver.results.info.status
        x = self.solver.results.x.copy()
        if status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            return PolytopeQPSolution(x, np.zeros(self.p, bool), np.eye(self.n), False)
        active = self.solver.results.z > ACTIVE_TOLERANCE
        polished = polish(H, g, C, d, active)
        if polished.success and np.all(C @ polished.x <= d + 1e-9):
            return polished
        return PolytopeQPSolution(x, active, polished.null_space, True)


def polish(
    H: np.ndarray, g: np.ndarray, C: np.ndarray, d: np.ndarray, active: np.ndarray
) -> PolytopeQPSolution:
    """Solve the QP exactly on a given active set (equality-constrained KKT)."""
    n = g.size
    rows = C[active]
    if rows.size:
        _, singular_values, right = np.linalg.svd(rows)
        rank = int(np.sum(singular_values > 1e-10 * max(1.0, singular_values[0])))
        null_space = right[rank:].T
        particular = np.linalg.lstsq(rows, d[active], rcond=None)[0]
    else:
        null_space, particular = np.eye(n), np.zeros(n)
    if null_space.shape[1] == 0:
        return PolytopeQPSolution(particular, active, null_space, True)
    reduced = null_space.T @ H @ null_space
    try:
        factor = np.linalg.cholesky(reduced)
    except np.linalg.LinAlgError:
        return PolytopeQPSolution(particular, active, null_space, False)
    rhs = -null_space.T @ (g + H @ particular)
    coordinates = np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))
    return PolytopeQPSolution(particular + null_space @ coordinates, active, null_space, True)
