"""Friction cone and admissible set U(x), against brute-force sampling."""

import numpy as np
import pytest

from gaitstop.contact import FrictionCone, admissible_set, is_blocked
from helpers import random_states


def test_cone_inequalities_and_membership():
    cone = FrictionCone(mu=0.3, f_max=700.0)
    assert cone.contains([0.0, 313.6])
    assert cone.contains([0.3 * 100.0, 100.0], tolerance=1e-12)
    assert not cone.contains([31.0, 100.0])
    assert not cone.contains([0.0, -1.0])
    assert not cone.contains([0.0, 701.0])
    assert FrictionCone(mu=0.3).inequalities()[0].shape == (3, 2)


def test_margin_is_signed_euclidean_distance():
    cone = FrictionCone(mu=0.5, f_max=100.0)
    normal = np.array([1.0, -0.5]) / np.hypot(1.0, 0.5)
    on_edge = np.array([25.0, 50.0])
    assert cone.margin(on_edge) == pytest.approx(0.0, abs=1e-12)
    assert cone.margin(on_edge - 2.0 * normal) == pytest.approx(2.0)
    assert cone.margin(on_edge + 3.0 * normal) == pytest.approx(-3.0)
    assert cone.margin([0.0, 105.0]) == pytest.approx(-5.0)
    assert cone.margin([0.0, -4.0]) == pytest.approx(-4.0)
    unbounded = FrictionCone(mu=0.5)
    assert unbounded.margin([0.0, 1e6]) == pytest.approx(1e6 * 0.5 / np.hypot(1.0, 0.5))


def test_invalid_cone_parameters_are_rejected():
    with pytest.raises(ValueError, match="mu"):
        FrictionCone(mu=0.0)
    with pytest.raises(ValueError, match="f_max"):
        FrictionCone(mu=0.3, f_max=-1.0)


def _sampled_admissible(model, x, samples):
    """Which sampled torques keep the GRF in the cone, computed from model.grf directly."""
    cone = model.friction_cone
    inside = []
    for u in samples:
        force = model.grf(x, u)
        inside.append(
            cone.contains(force, tolerance=1e-9) and np.all(np.abs(u) <= model.torque_limits)
        )
    return np.array(inside)


@pytest.mark.parametrize("name", ["acrobot", "rabbit", "chain4"])
def test_admissible_set_against_brute_force_sampling(models, name):
    model = models[name]
    rng = np.random.default_rng(30)
    limits = model.torque_limits
    for x in random_states(model, 6, seed=31, speed=1.5):
        region = admissible_set(model, x)
        samples = rng.uniform(-1.2, 1.2, size=(400, model.n_inputs)) * limits
        expected = _sampled_admissible(model, x, samples)
        claimed = np.array([region.contains(u, tolerance=1e-9) for u in samples])
        np.testing.assert_array_equal(claimed, expected)
        if expected.any():
            assert not region.is_empty
        if region.vertices is not None and not region.is_empty:
            for vertex in region.vertices:
                assert region.contains(vertex, tolerance=1e-6)


@pytest.mark.parametrize("name", ["acrobot", "rabbit"])
def test_blocked_states_have_no_admissible_sample(models, name):
    """Blocked (U(x) = ∅) and free states classified like a dense torque sampling."""
    model = models[name]
    rng = np.random.default_rng(32)
    found = {True: 0, False: 0}
    for x in random_states(model, 60, seed=33, speed=4.0):
        blocked = is_blocked(model, x)
        found[blocked] += 1
        samples = rng.uniform(-1.0, 1.0, size=(3000, model.n_inputs)) * model.torque_limits
        if blocked:
            assert not _sampled_admissible(model, x, samples).any()
    assert found[True] > 0 and found[False] > 0, found


def test_upright_equilibrium_is_not_blocked(model):
    region = admissible_set(model, model.equilibrium)
    assert not region.is_empty
    assert region.contains(model.equilibrium_input)


def test_three_input_emptiness_agrees_with_a_linear_programme(models):
    """Fourier-Motzkin + clipping (m = 3) against scipy's LP on the same polytopes."""
    from gaitstop.contact.admissible_set import _linear_programme_is_feasible

    chain4 = models["chain4"]
    verdicts = set()
    for x in random_states(chain4, 80, seed=34, speed=5.0):
        region = admissible_set(chain4, x)
        assert region.is_empty == (not _linear_programme_is_feasible(region.G, region.h))
        verdicts.add(region.is_empty)
    assert verdicts == {True, False}
