"""Virtual constraints: the zero-dynamics surface, the phase fraction, bad input."""

import numpy as np
import pytest

from gaitstop import errors
from gaitstop.walking import VirtualConstraints, load_gait, load_walker


@pytest.fixture(scope="module")
def constraints():
    return load_gait(0.6).constraints


def test_surface_states_have_zero_outputs(constraints):
    walker = load_walker("rabbit5")
    for s in np.linspace(0.0, 1.0, 7):
        theta = constraints.theta_plus + s * constraints.span
        x = constraints.surface_state(theta, 1.3)
        y, y_rate = constraints.outputs(x)
        np.testing.assert_allclose(y, 0.0, atol=1e-13)
        np.testing.assert_allclose(y_rate, 0.0, atol=1e-13)
        assert walker.phase(x[:5]) == pytest.approx(theta, abs=1e-13)
        assert constraints.phase_fraction(x[:5]) == pytest.approx(s, abs=1e-12)
        assert walker.phase_coefficients @ x[5:] == pytest.approx(1.3, abs=1e-13)


def test_outputs_measure_the_joint_error(constraints):
    x = constraints.surface_state(constraints.theta_plus, 1.0)
    x[3] += 0.1  # swing hip off by 0.1 rad, phase unchanged
    y, _ = constraints.outputs(x)
    np.testing.assert_allclose(y, [0.0, 0.0, 0.1, 0.0], atol=1e-13)


def test_bad_virtual_constraints_are_named(constraints):
    c = constraints.phase_coefficients
    with pytest.raises(errors.SettingError, match="coefficients"):
        VirtualConstraints(np.zeros((3, 7)), -0.2, 0.2, c)
    with pytest.raises(errors.SettingError, match="degree"):
        VirtualConstraints(np.zeros((4, 3)), -0.2, 0.2, c)
    with pytest.raises(errors.SettingError, match="theta_minus"):
        VirtualConstraints(np.zeros((4, 7)), 0.2, 0.2, c)
    with pytest.raises(errors.SettingError, match="phase_coefficients"):
        VirtualConstraints(np.zeros((4, 7)), -0.2, 0.2, np.array([0.0, 1, 0, 0, 0]))


def test_constraints_started_at_a_state_have_zero_outputs_there_and_keep_the_orbit():
    gait = load_gait(0.6)
    on_orbit = gait.constraints.started_at(gait.fixed_point)
    np.testing.assert_allclose(on_orbit.coefficients, gait.constraints.coefficients, atol=1e-9)
    assert on_orbit.theta_plus == pytest.approx(gait.constraints.theta_plus, abs=1e-9)
    # a state of another gait is off this gait's surface until the constraints start there
    other = load_gait(0.8).fixed_point
    y, y_rate = gait.constraints.outputs(other)
    assert np.max(np.abs(y)) > 1e-2
    started = gait.constraints.started_at(other)
    y, y_rate = started.outputs(other)
    np.testing.assert_allclose(y, 0.0, atol=1e-12)
    np.testing.assert_allclose(y_rate, 0.0, atol=1e-12)
    np.testing.assert_array_equal(started.coefficients[:, 2:], gait.constraints.coefficients[:, 2:])
    assert started.theta_minus == gait.constraints.theta_minus
