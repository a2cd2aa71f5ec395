"""The quadratic Lyapunov function V = ηᵀPη of the output dynamics (eq. 72, 94).

Under K_B each output obeys ``y⃛ + K2 ÿ + K1 ẏ + K0 y = 0`` (eq. 71), so
``η = (y, ẏ, ÿ)`` (outputs stacked per derivative order) follows ``η̇ = A η``.
P solves ``AᵀP + PA = −Q``, which makes ``V̇ = −ηᵀQη``. The thesis's eq. 118
solved ``AP + PAᵀ = −Q`` (MATLAB ``lyap(A, Q)``) instead: its V is not a
Lyapunov function of the output dynamics (notes §4); it is kept only to show
the difference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov


def output_dynamics_matrix(n_outputs: int, k0: float, k1: float, k2: float) -> np.ndarray:
    """A of ``η̇ = A η`` for ``n_outputs`` decoupled chains ``y⃛ = −K0 y − K1 ẏ − K2 ÿ``."""
    identity = np.eye(n_outputs)
    zero = np.zeros((n_outputs, n_outputs))
    return np.block(
        [
            [zero, identity, zero],
            [zero, zero, identity],
            [-k0 * identity, -k1 * identity, -k2 * identity],
        ]
    )


def lyapunov_matrix(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P with ``AᵀP + PA = −Q`` (eq. 94): V = ηᵀPη decreases as ``V̇ = −ηᵀQη``."""
    P = solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)


def thesis_lyapunov_matrix(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The thesis's eq. 118: P with ``AP + PAᵀ = −Q`` (the transposed, wrong equation)."""
    P = solve_continuous_lyapunov(A, -Q)
    return 0.5 * (P + P.T)


@dataclass(frozen=True)
class QuadraticLyapunov:
    """V(η) = ηᵀPη.

    Attributes
    ----------
    P : numpy.ndarray
    Q : numpy.ndarray
    """

    P: np.ndarray
    Q: np.ndarray

    def value(self, eta: np.ndarray) -> float:
        """V = ηᵀPη."""
        return float(eta @ self.P @ eta)
