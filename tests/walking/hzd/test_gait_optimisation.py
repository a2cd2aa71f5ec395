"""The gait optimiser: a warm-started solve at a new speed, checked independently."""

import numpy as np
import pytest

from gaitstop import errors
from gaitstop.walking import (
    GaitSpec,
    HZDController,
    ImpactMap,
    ReturnMap,
    load_gait,
    optimise_gait,
)
from gaitstop.walking.hzd.gait_family import gait_guess, gait_spec
from gaitstop.walking.hzd.gait_optimisation import initial_guess


@pytest.fixture(scope="module")
def solution(walker):
    """0.7 m/s from the 0.6 m/s gait (α, θ⁻ and ζ⁻ from its fixed point)."""
    spec = gait_spec(0.7)
    return optimise_gait(walker, spec, gait_guess(walker, load_gait(0.6))), spec


def test_warm_started_solve_reaches_the_new_speed(solution):
    result, spec = solution
    assert result.success, result.status
    assert result.iterations < 100
    assert result.step_length / result.step_duration == pytest.approx(spec.speed, rel=1e-8)
    assert 0.0 < result.restricted_eigenvalue <= spec.max_restricted_eigenvalue + 1e-9


def test_post_impact_state_is_on_the_zero_dynamics_surface(walker, solution):
    """Impact invariance, checked with Pinocchio's impact map, not the optimiser's."""
    result, _ = solution
    constraints = result.constraints
    for rate in (0.5, 1.0, 2.0):  # Z ∩ S is invariant whatever the speed
        impact = ImpactMap(walker)(constraints.surface_state(constraints.theta_minus, rate))
        y, y_rate = constraints.outputs(impact.state)
        np.testing.assert_allclose(y, 0.0, atol=1e-9)
        np.testing.assert_allclose(y_rate, 0.0, atol=1e-8)
        assert constraints.phase_fraction(impact.state[:5]) == pytest.approx(0.0, abs=1e-9)


def test_predicted_fixed_point_returns_to_itself(walker, solution):
    result, _ = solution
    return_map = ReturnMap(HZDController(walker, result.constraints))
    np.testing.assert_allclose(
        return_map(result.post_impact_state), result.post_impact_state, atol=1e-5
    )


def test_crude_guess_has_the_swing_foot_on_the_ground(walker):
    guess = initial_guess(walker, GaitSpec(speed=0.5))
    alpha = guess[:-2].reshape(4, 7, order="F")
    q_minus = np.linalg.solve(
        np.vstack([np.eye(5)[1:], walker.phase_coefficients]), np.append(alpha[:, -1], guess[-2])
    )
    assert walker.swing_foot_position(q_minus)[1] == pytest.approx(0.0, abs=1e-12)
    assert guess[-1] > 0.0


def test_bad_specs_are_named():
    with pytest.raises(errors.SettingError, match="speed"):
        GaitSpec(speed=0.0)
    with pytest.raises(errors.SettingError, match="degree"):
        GaitSpec(speed=0.5, degree=3)
