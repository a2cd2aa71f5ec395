"""Projected-Newton box QP (Tassa, Mansard and Todorov, ICRA 2014, Algorithm 3).

``min ½ δuᵀ H δu + gᵀ δu  s.t.  lower ≤ δu ≤ upper``: the backward-pass QP of
control-limited DDP. Besides the minimiser it returns which coordinates are
free, and the Cholesky factor of H on them, from which DDP takes its feedback
gain (clamped directions get none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve, cholesky

ARMIJO = 0.1
STEP_DECREASE = 0.6
MIN_STEP = 1e-22
MIN_GRADIENT = 1e-8
MIN_RELATIVE_IMPROVEMENT = 1e-8


@dataclass(frozen=True)
class BoxQPSolution:
    """Minimiser, free mask and the factor of H on the free coordinates.

    Attributes
    ----------
    x : numpy.ndarray
    free : numpy.ndarray
        Boolean mask of the coordinates not clamped at a bound.
    factor : numpy.ndarray or None
        Upper Cholesky factor of ``H[free][:, free]`` (None if nothing is free).
    success : bool
        False when H restricted to the free set is not positive definite.
    """

    x: np.ndarray
    free: np.ndarray
    factor: np.ndarray | None
    success: bool


def _value(H: np.ndarray, g: np.ndarray, x: np.ndarray) -> float:
    return float(g @ x + 0.5 * x @ H @ x)


def solve_box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    x0: np.ndarray | None = None,
    max_iterations: int = 100,
) -> BoxQPSolution:
    """Minimise ``½ xᵀHx + gᵀx`` over the box ``[lower, upper]``.

    Parameters
    ----------
    H : numpy.ndarray
        Symmetric (n, n); positive definite on the free subspace.
    g : numpy.ndarray
        (n,).
    lower, upper : numpy.ndarray
        (n,) bounds, ``lower ≤ upper`` (infinite entries allowed).
    x0 : numpy.ndarray, optional
        Warm start, clamped into the box.
    max_iterations : int

    Returns
    -------
    BoxQPSolution
    """
    n = g.size
    x = np.clip(np.zeros(n) if x0 is None else x0, lower, upper)
    value = _value(H, g, x)
    free = np.ones(n, dtype=bool)
    factor = None
    previous_clamped = None
    for _ in range(max_iterations):
        gradient = g + H @ x
        clamped = ((x <= lower) & (gradient > 0.0)) | ((x >= upper) & (gradient < 0.0))
        free = ~clamped
        if not free.any():
            return BoxQPSolution(x, free, None, True)
        if previous_clamped is None or not np.array_equal(clamped, previous_clamped):
            try:
                factor = cholesky(H[np.ix_(free, free)], lower=False, check_finite=False)
            except np.linalg.LinAlgError:
                return BoxQPSolution(x, free, None, False)
        previous_clamped = clamped
        if np.linalg.norm(gradient[free]) < MIN_GRADIENT:
            break
        search = np.zeros(n)
        clamped_part = H[np.ix_(free, clamped)] @ x[clamped] if clamped.any() else 0.0
        search[free] = (
            -cho_solve((factor, False), g[free] + clamped_part, check_finite=False) - x[free]
        )
        slope = search @ gradient
        if slope >= 0.0:
            break
        step = 1.0
        candidate = np.clip(x + step * search, lower, upper)
        candidate_value = _value(H, g, candidate)
        while (candidate_value - value) / (step * slope) < ARMIJO:
            step *= STEP_DECREASE
            if step < MIN_STEP:
                break
            candidate = np.clip(x + step * search, lower, upper)
            candidate_value = _value(H, g, candidate)
        if step < MIN_STEP:
            break
        improvement = value - candidate_value
        x, value = candidate, candidate_value
        if improvement < MIN_RELATIVE_IMPROVEMENT * abs(value):
            break
    gradient = g + H @ x
    clamped = ((x <= lower) & (gradient > 0.0)) | ((x >= upper) & (gradient < 0.0))
    free = ~clamped
    if free.any() and (previous_clamped is None or not np.array_equal(clamped, previous_clamped)):
        try:
            factor = cholesky(H[np.ix_(free, free)], lower=False, check_finite=False)
        except np.linalg.LinAlgError:
            return BoxQPSolution(x, free, None, False)
    return BoxQPSolution(x, free, factor if free.any() else None, True)
