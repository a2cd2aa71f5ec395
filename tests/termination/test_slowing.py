"""Slowing down before a stop: the next walking step is chosen inside the friction cone."""

from __future__ import annotations

import numpy as np
import pytest

from gaitstop.errors import StepFailureError
from gaitstop.termination.slowing import (
    SLOWING_MARGIN,
    blend,
    candidate_steps,
    hip_speed,
    slowing_step,
)
from gaitstop.walking import load_gait, load_walker, simulate_step


@pytest.fixture(scope="module")
def walker():
    return load_walker("rabbit5")


@pytest.fixture(scope="module")
def gaits():
    return [load_gait(0.4), load_gait(0.6)]


def _simulate(controller, x):
    return simulate_step(controller, x)


def test_a_blend_runs_from_the_faster_gaits_constraints_to_the_slower_ones(gaits):
    slower, faster = (gait.constraints for gait in gaits)
    for share, expected in ((0.0, faster), (1.0, slower)):
        mixed = blend(faster, slower, share)
        np.testing.assert_allclose(mixed.coefficients, expected.coefficients)
        assert mixed.theta_plus == pytest.approx(expected.theta_plus)
    halfway = blend(faster, slower)
    np.testing.assert_allclose(
        halfway.coefficients, 0.5 * (faster.coefficients + slower.coefficients)
    )


def test_the_slowing_step_is_the_safest_slower_step_inside_the_cone(walker, gaits):
    """From the 0.6 m/s orbit: of the candidates that keep the GRF inside the cone by the
    margin and leave the hip slower, the one with the most margin; its margin is its own
    step's least distance to the cone."""
    fast = gaits[1]
    x = fast.fixed_point
    chosen = slowing_step(walker, x, fast, gaits, _simulate)
    weight = walker.total_mass * walker.gravity
    assert chosen.margin >= SLOWING_MARGIN * weight
    assert chosen.speed < hip_speed(walker, x)
    cone = walker.friction_cone
    own = [cone.margin(walker.grf(s, u)) for s, u in zip(chosen.step.states, chosen.step.torques)]
    assert chosen.margin == pytest.approx(min(own))
    slower = [
        c
        for c in candidate_steps(walker, x, fast, gaits, _simulate)
        if c.admissible(weight, cone.mu) and c.speed < hip_speed(walker, x)
    ]
    assert chosen.margin == pytest.approx(max(c.margin for c in slower))
    assert chosen.target.target_speed == pytest.approx(0.4)  # it heads for the slower gait


def test_candidates_that_fall_are_left_out_and_all_falling_is_a_step_failure(walker, gaits):
    def falls(controller, x):
        raise StepFailureError(0.1, "the hip fell below half its standing height")

    assert candidate_steps(walker, gaits[1].fixed_point, gaits[1], gaits, falls) == []
    with pytest.raises(StepFailureError, match="every slowing step falls"):
        slowing_step(walker, gaits[1].fixed_point, gaits[1], gaits, falls)
