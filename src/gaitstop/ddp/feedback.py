"""Feedback gains of a constrained node: the active constraints keep holding.

At a node the control step is ``δu = k + K δx``. With active rows
``A δu + A_x δx = const`` (rows that bind at the QP's solution), the gain
minimises the quadratic model over the steps that keep them binding:

    K = −A⁺A_x − Z (Zᵀ Q_uu Z)⁻¹ Zᵀ (Q_ux − Q_uu A⁺A_x),

Z a basis of A's null space. A static bound has ``A_x = 0``: its direction gets
no feedback (Tassa et al.); a state-dependent bound is followed to first order.
"""

from __future__ import annotations

import numpy as np

RANK_TOLERANCE = 1e-10


def active_set_feedback(
    Quu: np.ndarray, Qux: np.ndarray, A: np.ndarray, A_x: np.ndarray
) -> np.ndarray | None:
    """The gain K (nu, nx), or None if Q_uu is not positive definite on the free directions.

    Parameters
    ----------
    Quu : numpy.ndarray
        (nu, nu), regularised.
    Qux : numpy.ndarray
        (nu, nx).
    A : numpy.ndarray
        (r, nu) active rows on the control.
    A_x : numpy.ndarray
        (r, nx) their dependence on the state.
    """
    nu = Quu.shape[0]
    if A.shape[0] == 0:
        null_space, particular = np.eye(nu), np.zeros_like(Qux)
    else:
        left, singular, right = np.linalg.svd(A)
        rank = int(np.sum(singular > RANK_TOLERANCE * max(1.0, singular[0])))
        pseudo_inverse = right[:rank].T @ (left[:, :rank].T / singular[:rank, None])
        particular = pseudo_inverse @ A_x
        null_space = right[rank:].T
    if null_space.shape[1] == 0:
        return -particular
    reduced = null_space.T @ Quu @ null_space
    try:
        factor = np.linalg.cholesky(reduced)
    except np.linalg.LinAlgError:
        return None
    rhs = null_space.T @ (Qux - Quu @ particular)
    coordinates = np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))
    return -particular - null_space @ coordinates
