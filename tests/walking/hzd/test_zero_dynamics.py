"""The zero dynamics in CasADi against the Pinocchio plant, the controller and the impact map."""

import numpy as np
import pytest

from gaitstop.walking import ImpactMap
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics, cumulative_simpson


@pytest.fixture(scope="module")
def dynamics(walker, gait):
    return ZeroDynamics(walker, gait.constraints.degree)


def _flat(gait):
    return gait.constraints.coefficients.reshape(-1, order="F")


def test_node_torque_and_grf_are_the_controllers_on_the_surface(walker, gait, dynamics):
    constraints = gait.constraints
    controller = gait.controller(walker)
    for s in (0.0, 0.3, 0.7, 1.0):
        q, v, u, grf, foot, _, inertia = (
            np.array(value).ravel()
            for value in dynamics.node(
                _flat(gait), constraints.theta_plus, constraints.theta_minus, s, 40.0
            )
        )
        x = np.concatenate([q, v])
        theta = constraints.theta_plus + s * constraints.span
        np.testing.assert_allclose(
            x, constraints.surface_state(theta, np.sqrt(80.0) / abs(inertia[0])), atol=1e-12
        )
        np.testing.assert_allclose(u, controller.unsaturated(x), atol=1e-8)
        np.testing.assert_allclose(grf, walker.grf(x, u), atol=1e-8)
        np.testing.assert_allclose(foot, walker.swing_foot_position(q), atol=1e-12)
        # ζ = σ²/2 with σ the angular momentum about the stance foot
        assert walker.angular_momentum(x, np.zeros(2)) ** 2 / 2 == pytest.approx(40.0, rel=1e-10)


def test_impact_function_matches_the_impact_map(walker, gait, dynamics):
    constraints = gait.constraints
    theta_plus, q_minus, q_plus, v_plus, impulse, lift, foot_rate, delta, sigma = (
        np.array(value).ravel() for value in dynamics.impact(_flat(gait), constraints.theta_minus)
    )
    assert theta_plus[0] == pytest.approx(constraints.theta_plus, abs=1e-12)
    x_minus = constraints.surface_state(constraints.theta_minus, 1.0)
    result = ImpactMap(walker)(x_minus)
    np.testing.assert_allclose(result.state, np.concatenate([q_plus, v_plus]), atol=1e-10)
    np.testing.assert_allclose(result.impulse, impulse, atol=1e-10)
    np.testing.assert_allclose(result.lift_velocity, lift, atol=1e-10)
    np.testing.assert_allclose(
        walker.swing_foot_velocity(x_minus[:5], x_minus[5:]), foot_rate, atol=1e-12
    )
    after = walker.angular_momentum(result.state, np.zeros(2))
    assert delta[0] == pytest.approx(after / sigma[0], rel=1e-10)


def test_restricted_fixed_point_is_the_gaits(walker, gait, dynamics):
    """ζ⁺* = δ² ζ⁻* from the quadrature gives the closed loop's fixed-point momentum."""
    zeta_minus, eigenvalue, lowest = dynamics.restricted_fixed_point(
        gait.constraints.coefficients, gait.constraints.theta_minus
    )
    sigma_plus = walker.angular_momentum(gait.fixed_point, np.zeros(2))
    assert sigma_plus**2 / 2 == pytest.approx(eigenvalue * zeta_minus, rel=1e-6)
    assert lowest > 0.0 and eigenvalue < 1.0


def test_cumulative_simpson_is_exact_for_cubics_at_the_ends_and_quadratics_between():
    x = np.linspace(0.0, 2.0, 9)
    cubic = cumulative_simpson(3 * x**2 - x**3, 0.5)
    np.testing.assert_allclose(cubic[::2], (x**3 - x**4 / 4)[::2], atol=1e-13)
    quadratic = cumulative_simpson(3 * x**2 - x, 0.5)
    np.testing.assert_allclose(quadratic, x**3 - x**2 / 2, atol=1e-13)
