"""Bézier polynomials: end conditions, derivatives against finite differences, CasADi."""

import casadi as ca
import numpy as np

from gaitstop.walking.hzd.bezier import bezier, bezier_derivative
from helpers import finite_difference_jacobian

RNG_SEED = 5


def test_ends_are_the_first_and_last_coefficients_and_slopes():
    rng = np.random.default_rng(RNG_SEED)
    alpha = rng.standard_normal((4, 7))
    np.testing.assert_allclose(bezier(alpha, 0.0), alpha[:, 0], atol=1e-15)
    np.testing.assert_allclose(bezier(alpha, 1.0), alpha[:, -1], atol=1e-15)
    np.testing.assert_allclose(bezier_derivative(alpha, 0.0), 6 * (alpha[:, 1] - alpha[:, 0]))
    np.testing.assert_allclose(bezier_derivative(alpha, 1.0), 6 * (alpha[:, 6] - alpha[:, 5]))


def test_derivatives_match_finite_differences():
    rng = np.random.default_rng(RNG_SEED)
    alpha = rng.standard_normal((3, 6))
    for s in rng.uniform(0.0, 1.0, 5):
        for order in (1, 2):
            numeric = finite_difference_jacobian(
                lambda p, order=order: bezier_derivative(alpha, p[0], order - 1), np.array([s])
            )[:, 0]
            np.testing.assert_allclose(bezier_derivative(alpha, s, order), numeric, atol=1e-7)


def test_constant_coefficients_give_a_constant_and_casadi_agrees():
    alpha = np.tile([[0.3], [-1.2]], (1, 5))
    for s in (0.1, 0.5, 0.9):
        np.testing.assert_allclose(bezier(alpha, s), [0.3, -1.2], atol=1e-14)
    rng = np.random.default_rng(RNG_SEED)
    alpha = rng.standard_normal((2, 5))
    symbol = ca.SX.sym("s")
    function = ca.Function("b", [symbol], [bezier_derivative(ca.DM(alpha), symbol, 1)])
    np.testing.assert_allclose(
        np.array(function(0.37)).ravel(), bezier_derivative(alpha, 0.37), atol=1e-14
    )
