"""A posture moved off the ground or the joints' stops: the offset chain is the same robot, A1
stands clear, simple_humanoid's knee is off its stop."""

import warnings

import numpy as np
import pinocchio as pin
import pytest

import gaitstop
from gaitstop.model.ground_clearance import TIP, link_outline
from gaitstop.model.joint_selection import ReductionWarning
from gaitstop.model.posture_search import (
    STANDING_CLEARANCE,
    STANDING_RANGE_MARGIN,
    offset_chain,
    posture_problems,
)
from gaitstop.model.standing_model import StandingModel


def test_an_offset_chain_at_q_is_the_original_at_q_plus_the_offsets(models):
    for name in ("rabbit", "chain4"):
        original = models[name]
        n = original.n_links
        rng = np.random.default_rng(8)
        offsets = rng.uniform(-0.6, 0.6, n - 1)
        moved = StandingModel(
            offset_chain(original.chain, offsets), original.gravity, original.friction_cone
        )
        before, after = link_outline(original.chain), link_outline(moved.chain)
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, n)
            shifted = q + np.r_[0.0, offsets]
            np.testing.assert_allclose(moved.com(q), original.com(shifted), atol=1e-12)
            np.testing.assert_allclose(
                moved.mass_matrix(q), original.mass_matrix(shifted), atol=1e-12
            )
            np.testing.assert_allclose(after.heights(q), before.heights(shifted), atol=1e-12)
            data_moved, data_original = (
                moved.pin_model.createData(),
                original.pin_model.createData(),
            )
            pin.forwardKinematics(moved.pin_model, data_moved, q)
            pin.forwardKinematics(original.pin_model, data_original, shifted)
            for a, b in zip(data_moved.oMi[1:], data_original.oMi[1:]):
                np.testing.assert_allclose(a.translation, b.translation, atol=1e-12)
        if original.chain.position_limits is not None:
            np.testing.assert_allclose(
                moved.chain.position_limits, original.chain.position_limits - offsets[:, None]
            )


def test_a1_on_its_hind_legs_is_moved_off_the_ground_and_says_so():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        a1 = gaitstop.load_example_robot("a1")
    said = [str(w.message) for w in caught if issubclass(w.category, ReductionWarning)]
    assert any("below the ground" in message for message in said)
    moved = a1.reduction.posture_adjusted
    assert set(moved) <= set(a1.chain.joint_names) and moved
    outline = link_outline(a1.chain)
    heights = outline.heights(a1.equilibrium[: a1.n_links])
    tip = heights[outline.names.index(TIP)]
    assert np.min(heights) >= STANDING_CLEARANCE * tip * (1 - 1e-6)
    lows, highs = a1.position_limits.T
    assert np.all(lows <= 0.0) and np.all(highs >= 0.0)  # x* within the joint limits
    assert "posture moved off the ground" in a1.reduction.summary()
    assert not posture_problems(a1)


def test_a_knee_straight_at_its_stop_is_bent_off_it_and_says_so():
    """simple_humanoid's knee range is [−0.7, 0]: upright as given, x* holds it at the stop."""
    with pytest.warns(ReductionWarning, match=r"LLEG_KNEE within 0.05 rad of a range's end"):
        humanoid = gaitstop.load_example_robot("simple_humanoid")
    assert humanoid.reduction.posture_adjusted == {"LLEG_KNEE": pytest.approx(-0.05)}
    knee = humanoid.chain.joint_names.index("LLEG_KNEE")
    low, high = humanoid.position_limits[knee]
    assert (low, high) == pytest.approx((-0.7 + 0.05, 0.05))  # x*'s knee 0.05 rad inside
    assert high == pytest.approx(STANDING_RANGE_MARGIN)
    assert not posture_problems(humanoid)
    outline = link_outline(humanoid.chain)
    assert np.all(outline.heights(humanoid.equilibrium[: humanoid.n_links]) >= 0.0)


def test_a_posture_clear_of_the_ground_is_left_as_it_is(models):
    for model in models.values():
        assert model.reduction is None or not model.reduction.posture_adjusted
    assert pytest.approx(models["rabbit"].equilibrium) == gaitstop.load_biped("rabbit").equilibrium


def test_the_standing_clearance_is_the_mpcs_clearance_and_its_barriers_band():
    weights = gaitstop.PlannerWeights()
    assert weights.clearance + weights.clearance_relaxation == pytest.approx(STANDING_CLEARANCE)
