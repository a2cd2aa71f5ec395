"""The hybrid simulation: touchdown located on the ground, failures reported."""

import numpy as np
import pytest

from gaitstop import errors
from gaitstop.walking import simulate_step, simulate_walk
from gaitstop.walking.hzd.hybrid_simulation import MIN_PHASE


def test_touchdown_is_on_the_ground_moving_down(walker, gait):
    step = simulate_step(gait.controller(walker), gait.fixed_point)
    x_minus = step.states[-1]
    assert walker.swing_foot_position(x_minus[:5])[1] == pytest.approx(0.0, abs=1e-12)
    assert walker.swing_foot_velocity(x_minus[:5], x_minus[5:])[1] < 0.0
    assert gait.constraints.phase_fraction(x_minus[:5]) > MIN_PHASE
    assert np.all(np.diff(step.times) > 0.0) and np.diff(step.times).max() <= 1e-3 + 1e-15
    # the post-impact state is the next step's start, with the new swing foot on the ground
    assert walker.swing_foot_position(step.impact.state[:5])[1] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(step.impact.step, walker.swing_foot_position(x_minus[:5]))


def test_a_walker_pushed_backwards_fails_its_step(walker, gait):
    x = gait.fixed_point.copy()
    x[5:] *= -1.0  # walking backwards: it never reaches the touchdown phase
    with pytest.raises(errors.StepFailureError):
        simulate_step(gait.controller(walker), x, max_duration=1.5)


def test_a_walk_of_several_steps_stays_on_the_orbit(walker, gait):
    steps = simulate_walk(gait.controller(walker), gait.fixed_point, 3)
    for step in steps:
        np.testing.assert_allclose(step.impact.state, gait.fixed_point, atol=1e-6)
    lengths = [step.impact.step[0] for step in steps]
    assert np.ptp(lengths) < 1e-6
