"""The committed gaits, checked on the closed loop: periodic, stable, inside the cone."""

import numpy as np
import pytest

from gaitstop.walking import builtin_gaits, check_gait, load_gait
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics

SPEEDS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
FRICTION_MARGIN = 0.05
"""The optimiser's margin (μ − 0.05); between its constraint points the margin may shrink a
little, never below 0.045."""


CHECKED = tuple(
    speed if speed == 0.4 else pytest.param(speed, marks=pytest.mark.slow) for speed in SPEEDS
)
"""The default run checks the 0.4 m/s gait (12 s a check); ``pytest -m slow`` the others.
The termination tests walk the 0.6 m/s gait inside the cone in every run."""


@pytest.fixture(scope="module")
def checks(walker):
    """Each gait's check, run on first use."""
    done = {}

    def check(speed):
        if speed not in done:
            gait = load_gait(speed)
            done[speed] = check_gait(gait.controller(walker), gait.fixed_point)
        return done[speed]

    return check


def test_every_builtin_gait_is_checked():
    assert tuple(sorted(builtin_gaits("rabbit5"))) == SPEEDS


@pytest.mark.parametrize("speed", CHECKED)
def test_gait_is_a_fixed_point_of_the_return_map(checks, speed):
    check = checks(speed)
    assert check.residual < 1e-6
    np.testing.assert_allclose(check.fixed_point, load_gait(speed).fixed_point, atol=1e-9)
    assert check.speed == pytest.approx(speed, abs=1e-4)


@pytest.mark.parametrize("speed", CHECKED)
def test_gait_is_stable_and_its_eigenvalue_is_the_zero_dynamics(walker, checks, speed):
    check = checks(speed)
    assert check.is_stable()
    gait = load_gait(speed)
    _, restricted, _ = ZeroDynamics(walker, gait.constraints.degree).restricted_fixed_point(
        gait.constraints.coefficients, gait.constraints.theta_minus
    )
    assert check.eigenvalues[0].real == pytest.approx(restricted, abs=1e-4)
    assert np.abs(check.eigenvalues[1:]).max() < 0.01


@pytest.mark.parametrize("speed", CHECKED)
def test_gait_stays_in_the_friction_cone_and_within_the_torque_limits(walker, checks, speed):
    check = checks(speed)
    mu = walker.friction_cone.mu
    assert mu - check.max_friction_ratio >= FRICTION_MARGIN - 0.005
    assert mu - check.impact_friction_ratio >= FRICTION_MARGIN - 1e-6
    assert check.impact_normal_impulse > 0.0 and check.min_normal_force >= 50.0 - 1.0
    assert check.lift_velocity >= 0.0
    assert check.max_torque <= 100.0


@pytest.mark.parametrize("speed", CHECKED)
def test_gait_file_records_what_the_check_measures(checks, speed):
    recorded = load_gait(speed).properties
    measured = checks(speed).properties()
    for key in ("speed", "step_length", "step_duration", "max_torque", "max_friction_ratio"):
        assert recorded[key] == pytest.approx(measured[key], rel=1e-6), key
