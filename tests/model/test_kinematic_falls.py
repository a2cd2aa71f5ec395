"""The falls a configuration shows: each cause on its own, the batch check against the
one-by-one check, and the plants' message kept."""

import numpy as np
import pytest

from gaitstop.model.kinematic_falls import GROUND_STRIKE, JOINT_LIMIT, TOPPLED, KinematicFalls


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


def test_the_upright_posture_shows_no_fall(rabbit):
    falls = KinematicFalls(rabbit)
    upright = rabbit.equilibrium[: rabbit.n_links]
    assert falls.fall(upright) is None
    assert falls.first_fall(np.tile(upright, (5, 1))) is None
    assert falls.first_fall(np.zeros((0, rabbit.n_links))) is None


def test_link_zero_past_ninety_degrees_is_toppled_whatever_the_turn(rabbit):
    falls = KinematicFalls(rabbit)
    q = rabbit.equilibrium[: rabbit.n_links].copy()
    for tilt in (0.5 * np.pi + 0.01, -0.5 * np.pi - 0.01):
        for turn in (0.0, 2.0 * np.pi, -4.0 * np.pi):
            tilted = q.copy()
            tilted[0] += tilt + turn
            assert falls.fall(tilted)[0] == TOPPLED
    nearly = q.copy()
    nearly[0] += 0.5 * np.pi - 0.01
    assert falls.fall(nearly) is None or falls.fall(nearly)[0] != TOPPLED


def test_a_joint_past_its_range_is_a_joint_limit_naming_the_joint(rabbit):
    falls = KinematicFalls(rabbit)
    q = rabbit.equilibrium[: rabbit.n_links].copy()
    joint = falls.ranges[-1]
    q[joint.index] = joint.maximum - joint.offset + 0.01
    cause, what = falls.fall(q)
    assert cause == JOINT_LIMIT and joint.label in what
    q[joint.index] = joint.maximum - joint.offset - 0.01
    found = falls.fall(q)
    assert found is None or found[0] != JOINT_LIMIT


def test_the_batch_check_finds_what_the_one_by_one_check_finds(models):
    rng = np.random.default_rng(3)
    for name in ("rabbit", "acrobot", "chain4"):
        biped = models[name]
        falls = KinematicFalls(biped)
        upright = biped.equilibrium[: biped.n_links]
        configurations = upright + rng.uniform(-2.0, 2.0, (400, biped.n_links))
        one_by_one = [falls.fall(q) for q in configurations]
        causes = {found[0] for found in one_by_one if found}
        assert {GROUND_STRIKE, TOPPLED} <= causes  # the sample reaches the causes
        for q, found in zip(configurations, one_by_one):
            batch = falls.first_fall(q[None])
            assert (batch is None) == (found is None)
            assert batch is None or batch[1:] == found
        safe = np.tile(upright, (3, 1))
        for index in (0, 2, 399):
            if one_by_one[index] is not None:
                sequence = np.vstack([safe, configurations[index : index + 1], configurations])
                assert falls.first_fall(sequence) == (3, *one_by_one[index])
        heights = falls.outline.heights(configurations[:20])
        expected = np.array([falls.outline.heights(q) for q in configurations[:20]])
        np.testing.assert_array_equal(heights, expected)


def test_a_ground_strike_is_the_outlines_lowest_point_below_the_ground(rabbit):
    falls = KinematicFalls(rabbit)
    rng = np.random.default_rng(5)
    upright = rabbit.equilibrium[: rabbit.n_links]
    struck = 0
    for q in upright + rng.uniform(-1.5, 1.5, (300, rabbit.n_links)):
        found = falls.fall(q)
        lowest, part = falls.outline.lowest(q)
        if found is not None and found[0] == GROUND_STRIKE:
            struck += 1
            assert lowest < 0.0 and found[1] == f"{part} {-lowest:.3f} m below the ground"
        elif found is None:
            assert lowest >= 0.0
    assert struck > 0
