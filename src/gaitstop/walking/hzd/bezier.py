"""Bézier polynomials of the phase, for numpy arrays and CasADi expressions alike.

``b(s) = Σ_k α_k C(M, k) s^k (1 − s)^(M − k)``, one row of α per output,
s ∈ [0, 1]. Its derivative is the Bézier polynomial of degree M − 1 with
coefficients M (α_{k+1} − α_k); at the ends b(0) = α_0, b(1) = α_M,
b'(0) = M (α_1 − α_0) and b'(1) = M (α_M − α_{M−1}).
"""

from __future__ import annotations

from math import comb


def bezier(coefficients, s):
    """The Bézier polynomial with ``coefficients`` (outputs × (M + 1)) at phase ``s``.

    Works on numpy arrays (returns shape (outputs,)) and on CasADi matrices
    (returns a column).
    """
    degree = coefficients.shape[1] - 1
    total = 0.0
    for k in range(degree + 1):
        total = total + coefficients[:, k] * (comb(degree, k) * s**k * (1 - s) ** (degree - k))
    return total


def bezier_derivative(coefficients, s, order: int = 1):
    """The ``order``-th derivative d^order b / ds^order at ``s`` (order < M + 1)."""
    for _ in range(order):
        degree = coefficients.shape[1] - 1
        coefficients = degree * (coefficients[:, 1:] - coefficients[:, :-1])
    return bezier(coefficients, s)
