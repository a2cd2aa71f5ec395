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


def test_the_planned_step_is_walked_when_it_keeps_the_cone(walker, gaits):
    """From the 0.6 m/s orbit: walking on, or the blend towards 0.4 m/s when heading there;
    its margin is its own step's least distance to the cone."""
    slow, fast = gaits
    x = fast.fixed_point
    weight = walker.total_mass * walker.gravity
    on = slowing_step(walker, x, fast, gaits, _simulate)
    assert on.walked is fast and on.target is fast
    towards = slowing_step(walker, x, fast, gaits, _simulate, heading=slow)
    assert towards.walked is not slow and towards.target is slow  # the blend, then 0.4
    cone = walker.friction_cone
    for chosen in (on, towards):
        own = [
            cone.margin(walker.grf(s, u)) for s, u in zip(chosen.step.states, chosen.step.torques)
        ]
        assert chosen.margin == pytest.approx(min(own)) and chosen.margin >= SLOWING_MARGIN * weight
    assert towards.speed < on.speed  # the blend slows the walker


def test_a_planned_step_outside_the_margin_gives_way_to_the_safest_slower_one(
    walker, gaits, monkeypatch
):
    """When the planned step does not keep the margin, the candidate with the most margin
    among the admissible ones that leave the hip slower is walked."""
    from gaitstop.termination import slowing

    slow, fast = gaits
    x = fast.fixed_point
    weight = walker.total_mass * walker.gravity
    candidates = candidate_steps(walker, x, fast, gaits, _simulate)
    own = candidates[0]  # walking on at 0.6 m/s
    better = [c for c in candidates if c.margin > own.margin]
    assert better, "a candidate with more margin than walking on"
    monkeypatch.setattr(slowing, "SLOWING_MARGIN", (own.margin + 1e-6) / weight)
    chosen = slowing_step(walker, x, fast, gaits, _simulate)
    mu = walker.friction_cone.mu
    slower = [c for c in candidates if c.admissible(weight, mu) and c.speed < hip_speed(walker, x)]
    assert chosen.walked is not fast
    assert chosen.margin == pytest.approx(max(c.margin for c in slower))


def test_candidates_that_fall_are_left_out_and_all_falling_is_a_step_failure(walker, gaits):
    def falls(controller, x):
        raise StepFailureError(0.1, "the hip fell below half its standing height")

    assert candidate_steps(walker, gaits[1].fixed_point, gaits[1], gaits, falls) == []
    with pytest.raises(StepFailureError, match="every slowing step falls"):
        slowing_step(walker, gaits[1].fixed_point, gaits[1], gaits, falls)


def test_the_walkers_own_step_is_not_simulated_again_when_given(walker, gaits):
    slow, fast = gaits
    x = fast.fixed_point
    own = candidate_steps(walker, x, fast, gaits, _simulate)[0]
    calls = []

    def counted(controller, state):
        calls.append(controller)
        return _simulate(controller, state)

    again = candidate_steps(walker, x, fast, gaits, counted, (own.controller, own.step))
    assert again[0].step is own.step and len(calls) == len(again) - 1
