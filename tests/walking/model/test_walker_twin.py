"""The CasADi twin of the walker against Pinocchio's algorithms."""

import numpy as np
import pytest

from gaitstop.walking.model.impact import ImpactMap
from gaitstop.walking.model.walker_twin import WalkerTwin
from helpers import assert_jacobian_matches

RNG_SEED = 3


@pytest.fixture(scope="module")
def twin(walker):
    return WalkerTwin(walker.pin_model)


def test_twin_matches_pinocchio_dynamics_and_kinematics(walker, twin):
    impact = ImpactMap(walker)
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(10):
        q, v = rng.uniform(-np.pi, np.pi, 5), 2.0 * rng.standard_normal(5)
        u = rng.uniform(-100.0, 100.0, 4)
        np.testing.assert_allclose(
            twin.evaluate("mass_matrix", q), walker.mass_matrix(q), atol=1e-12
        )
        np.testing.assert_allclose(
            twin.evaluate("nonlinear_effects", q, v).ravel(),
            walker.nonlinear_effects(q, v),
            atol=1e-10,
        )
        np.testing.assert_allclose(
            twin.evaluate("extended_mass_matrix", q), impact.extended_mass_matrix(q), atol=1e-12
        )
        np.testing.assert_allclose(
            twin.evaluate("swing_foot_jacobian", q), impact.swing_foot_jacobian(q), atol=1e-12
        )
        np.testing.assert_allclose(
            twin.evaluate("swing_foot", q).ravel(), walker.swing_foot_position(q), atol=1e-12
        )
        np.testing.assert_allclose(
            twin.evaluate("hip", q).ravel(), walker.hip_position(q), atol=1e-12
        )
        np.testing.assert_allclose(twin.evaluate("com", q).ravel(), walker.com(q), atol=1e-12)
        a = walker.acceleration(q, v, u)
        grf = walker.total_mass * (twin.evaluate("com_acceleration", q, v, a).ravel() + [0.0, 9.8])
        np.testing.assert_allclose(grf, walker.grf(np.concatenate([q, v]), u), atol=1e-8)


def test_twin_swing_foot_jacobian_matches_finite_differences(twin):
    rng = np.random.default_rng(RNG_SEED)
    q = rng.uniform(-1, 1, 5)
    jacobian = twin.evaluate("swing_foot_jacobian", q)[:, 2:]
    assert_jacobian_matches(lambda p: twin.evaluate("swing_foot", p).ravel(), jacobian, q)
