"""The augmented Lagrangian's term: its derivatives, its update, what it prices."""

import casadi as ca
import numpy as np
import pytest

from gaitstop.ddp.casadi_problem import multiplier_cost, updated_multipliers
from helpers import finite_difference_jacobian

PENALTY = 7.0


@pytest.fixture(scope="module")
def term():
    """ψ of two rows of (z, u), as a function of (z, u, λ)."""
    z, u, held = ca.SX.sym("z", 3), ca.SX.sym("u", 2), ca.SX.sym("held", 2)
    rows = ca.vertcat(1.0 - z[0] ** 2 - u[1] ** 2, 0.5 + z[1] * u[0] - z[2])
    value, gradient, hessian = multiplier_cost([z, u], rows, held, PENALTY)
    outputs = [value, *gradient, hessian[0][0], hessian[0][1], hessian[1][1], rows]
    return ca.Function("psi", [z, u, held], outputs)


def test_the_gradient_is_the_values_own(term):
    rng = np.random.default_rng(5)
    for _ in range(6):
        z, u = rng.normal(size=3), rng.normal(size=2)
        held = rng.uniform(0.0, 5.0, size=2)

        def value(point, held=held):
            return np.array([float(term(point[:3], point[3:], held)[0])])

        numeric = finite_difference_jacobian(value, np.r_[z, u]).ravel()
        _, gz, gu, *_ = (np.array(a).ravel() for a in term(z, u, held))
        np.testing.assert_allclose(np.r_[gz, gu], numeric, rtol=1e-6, atol=1e-7)


def test_a_held_row_is_priced_by_its_multiplier_and_a_free_one_costs_nothing(term):
    z, u = np.array([0.2, 0.1, 0.3]), np.array([0.4, 0.5])
    rows = np.array(term(z, u, np.zeros(2))[-1]).ravel()
    assert np.all(rows > 0.0)
    value, gz, gu, hzz, hzu, huu, _ = (np.array(a) for a in term(z, u, np.zeros(2)))
    assert value.item() == 0.0 and not gz.any() and not gu.any() and not huu.any()
    # a multiplier above ρ c holds its row: slope −(λ − ρ c), curvature ρ along ∇c
    held = np.array([PENALTY * rows[0] + 2.0, 0.0])
    value, gz, gu, hzz, hzu, huu, _ = (np.array(a) for a in term(z, u, held))
    jacobian_u = np.array([0.0, -2.0 * u[1]])
    np.testing.assert_allclose(gu.ravel(), -2.0 * jacobian_u, atol=1e-12)
    np.testing.assert_allclose(huu, PENALTY * np.outer(jacobian_u, jacobian_u), atol=1e-12)
    assert value.item() == pytest.approx((4.0 - held[0] ** 2) / (2 * PENALTY))


def test_the_update_raises_a_crossed_rows_multiplier_and_releases_a_kept_one():
    held = np.array([0.0, 3.0, 3.0, 20.0])
    rows = np.array([-0.5, 0.1, 1.0, -10.0])
    updated = updated_multipliers(held, rows, PENALTY, ceiling=25.0)
    np.testing.assert_allclose(updated, [3.5, 2.3, 0.0, 25.0])
