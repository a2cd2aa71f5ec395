"""The impact map: Pinocchio's impulse dynamics, angular momentum, admissibility."""

import numpy as np
import pytest

from gaitstop.walking.model.floating_contact import FloatingWalker
from gaitstop.walking.model.impact import ImpactMap

RNG_SEED = 11


def _touchdown_states(walker, count, seed):
    """Random states with random velocities (the map is defined for any configuration)."""
    rng = np.random.default_rng(seed)
    n = walker.n_links
    return np.hstack([rng.uniform(-0.8, 0.8, (count, n)), 2.0 * rng.standard_normal((count, n))])


def test_impact_matches_pinocchio_impulse_dynamics(walker):
    impact, floating = ImpactMap(walker), FloatingWalker(walker)
    for x in _touchdown_states(walker, 10, RNG_SEED):
        result = impact(x)
        velocity, foot_velocity, impulse = floating.swing_foot_impact(x)
        np.testing.assert_allclose(result.velocity, velocity, atol=1e-10)
        np.testing.assert_allclose(result.lift_velocity, foot_velocity, atol=1e-10)
        np.testing.assert_allclose(result.impulse, impulse, atol=1e-9)


def test_impact_stops_the_swing_foot_and_conserves_momentum_about_it(walker):
    impact = ImpactMap(walker)
    n = walker.n_links
    for x in _touchdown_states(walker, 10, RNG_SEED + 1):
        result = impact(x)
        q_plus = result.state[:n]
        # the new stance foot is at rest in the new labelling: the swing foot stopped
        extended = np.concatenate([result.lift_velocity, result.velocity])
        np.testing.assert_allclose(impact.swing_foot_jacobian(x[:n]) @ extended, 0.0, atol=1e-10)
        before = walker.angular_momentum(x, result.step)
        after = walker.angular_momentum(result.state, np.zeros(2))
        assert after == pytest.approx(before, rel=1e-10, abs=1e-10)
        # configuration is continuous: the relabelled pose is the same robot
        np.testing.assert_allclose(
            walker.hip_position(q_plus), walker.hip_position(x[:n]) - result.step, atol=1e-12
        )


def test_impact_dissipates_kinetic_energy(walker):
    impact = ImpactMap(walker)
    n = walker.n_links
    for x in _touchdown_states(walker, 10, RNG_SEED + 2):
        result = impact(x)
        before = 0.5 * x[n:] @ walker.mass_matrix(x[:n]) @ x[n:]
        extended = np.concatenate([result.lift_velocity, result.velocity])
        after = 0.5 * extended @ impact.extended_mass_matrix(x[:n]) @ extended
        assert after <= before + 1e-9


def test_admissibility_reads_the_cone_and_the_lift(walker):
    impact = ImpactMap(walker)
    # a symmetric touchdown, legs ±0.25 rad, knees bent, falling forward
    a, knee = 0.25, -0.2
    q = np.array([-a + knee / 2, knee, -a - knee / 2, a - knee / 2, knee])
    assert walker.swing_foot_position(q)[1] == pytest.approx(0.0, abs=1e-12)
    gamma = np.linalg.solve(
        np.vstack([np.eye(5)[1:], walker.phase_coefficients]), np.array([0, 0, 0, 0, 1.0])
    )
    result = impact(np.concatenate([q, 1.0 * gamma]))
    assert result.impulse[1] > 0.0
    assert result.is_admissible(0.3) == (
        result.cone_margin(0.3) >= 0.0 and result.lift_velocity[1] >= 0.0
    )
    upward = impact(np.concatenate([q, -1.0 * gamma]))  # moving backwards: the foot rises
    assert upward.impulse[1] < 0.0 and not upward.is_admissible(0.3)
