"""The single-support walker: reduction of RABBIT, conventions, GRF two ways, bad input."""

import numpy as np
import pytest

import gaitstop
from gaitstop import errors
from gaitstop.model.catalogue import data_directory
from gaitstop.walking import load_walker
from gaitstop.walking.model.floating_contact import FloatingWalker

RNG_SEED = 7


def _random_states(walker, count, seed, speed=2.0):
    rng = np.random.default_rng(seed)
    n = walker.n_links
    angles = rng.uniform(-1.0, 1.0, size=(count, n))
    return np.hstack([angles, speed * rng.standard_normal((count, n))])


def test_rabbit_reduces_to_five_bodies_in_chain_order(walker):
    chain = walker.chain
    assert chain.body_names == (
        "stance_tibia",
        "stance_femur",
        "torso",
        "swing_femur",
        "swing_tibia",
    )
    assert chain.joint_names == ("stance_knee", "stance_hip", "swing_hip", "swing_knee")
    np.testing.assert_allclose(chain.masses, [3.2, 6.8, 12.0, 6.8, 3.2])
    np.testing.assert_allclose(chain.joint_points[:, 1], [0.0, 0.4, 0.8, 0.8, 0.4])
    np.testing.assert_allclose(chain.coms[:, 1], [0.272, 0.637, 1.0, 0.637, 0.272])
    np.testing.assert_allclose(walker.torque_limits, 100.0)
    assert walker.total_mass == pytest.approx(32.0)
    assert walker.friction_cone.mu == 0.3 and walker.gravity == 9.8


def test_coordinates_are_the_urdf_joint_angles(walker):
    """q[1:] are the URDF angles: bending the swing knee by +0.5 swings the foot forward."""
    q = np.zeros(5)
    q[4] = 0.5
    foot = walker.swing_foot_position(q)
    np.testing.assert_allclose(foot, [0.4 * np.sin(0.5), 0.4 - 0.4 * np.cos(0.5)], atol=1e-12)
    # the stance angle turns the whole robot counter-clockwise about the foot (hip backwards)
    q = np.array([0.3, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(walker.hip_position(q), [-0.8 * np.sin(0.3), 0.8 * np.cos(0.3)])


def test_phase_is_the_angle_of_the_stance_foot_to_hip_line(walker):
    rng = np.random.default_rng(RNG_SEED)
    for q in rng.uniform(-0.8, 0.8, size=(20, 5)):
        hip = walker.hip_position(q)
        assert walker.phase(q) == pytest.approx(np.arctan2(hip[0], hip[1]), abs=1e-12)


def test_relabelling_is_an_involution_that_swaps_the_feet(walker):
    R = walker.relabelling
    np.testing.assert_allclose(R @ R, np.eye(5), atol=0)
    rng = np.random.default_rng(RNG_SEED)
    for q in rng.uniform(-1.0, 1.0, size=(10, 5)):
        swapped = R @ q
        foot = walker.swing_foot_position(q)
        np.testing.assert_allclose(walker.swing_foot_position(swapped), -foot, atol=1e-12)
        np.testing.assert_allclose(walker.hip_position(swapped), walker.hip_position(q) - foot)
        # every body keeps its absolute angle: the bodies are listed the other way round
        np.testing.assert_allclose(
            walker.body_angles(swapped), walker.body_angles(q)[::-1], atol=1e-12
        )


def test_mass_matrix_is_independent_of_the_stance_angle(walker):
    q = np.array([0.1, -0.4, 0.3, -0.2, -0.6])
    shifted = q + np.array([0.7, 0, 0, 0, 0])
    np.testing.assert_allclose(walker.mass_matrix(q), walker.mass_matrix(shifted), atol=1e-12)


def test_grf_from_newton_equals_pinocchio_contact_force(walker):
    floating = FloatingWalker(walker)
    rng = np.random.default_rng(RNG_SEED)
    for x in _random_states(walker, 12, RNG_SEED):
        u = rng.uniform(-100.0, 100.0, 4)
        np.testing.assert_allclose(walker.grf(x, u), floating.stance_grf(x, u), atol=1e-8)


def test_grf_at_rest_upright_is_the_weight(walker):
    """Legs straight and every centre of mass above the foot: an equilibrium with u = 0."""
    x = np.zeros(10)
    np.testing.assert_allclose(walker.acceleration(x[:5], x[5:], np.zeros(4)), 0.0, atol=1e-12)
    np.testing.assert_allclose(walker.grf(x, np.zeros(4)), [0.0, 32.0 * 9.8], atol=1e-9)


def test_unactuated_single_support_conserves_energy(walker):
    """Zero torque, no friction: RK4 over 0.3 s keeps the energy to 1e-8 relative."""
    x = np.array([0.15, -0.3, 0.2, -0.1, -0.4, -1.0, 0.5, 0.3, -0.8, 1.2])
    start = walker.energy(x)
    step, zero = 1e-4, np.zeros(4)
    for _ in range(3000):
        k1 = walker.dynamics(x, zero)
        k2 = walker.dynamics(x + 0.5 * step * k1, zero)
        k3 = walker.dynamics(x + 0.5 * step * k2, zero)
        k4 = walker.dynamics(x + step * k3, zero)
        x = x + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(walker.energy(x) - start) < 1e-8 * abs(start)
    assert np.abs(x[5:]).max() > 0.5  # it moved


def test_angular_momentum_about_the_foot_is_the_conjugate_momentum(walker):
    """σ = M[0, :] q̇ (q[0] is cyclic and absolute), and σ̇ = −m g x_com with u arbitrary."""
    rng = np.random.default_rng(RNG_SEED)
    for x in _random_states(walker, 5, RNG_SEED + 1):
        q, v = x[:5], x[5:]
        sigma = walker.angular_momentum(x, np.zeros(2))
        assert sigma == pytest.approx(walker.mass_matrix(q)[0] @ v, abs=1e-10)
        u = rng.uniform(-100, 100, 4)
        a = walker.acceleration(q, v, u)
        rate = (
            walker.mass_matrix(q)[0] @ a
            + (walker.nonlinear_effects(q, v) - walker.nonlinear_effects(q, np.zeros(5)))[0]
        )
        assert rate == pytest.approx(-32.0 * 9.8 * walker.com(q)[0], abs=1e-8)


def test_a_robot_with_one_foot_is_not_a_walker():
    with pytest.raises(errors.WalkerStructureError, match="one foot link") as caught:
        load_walker(data_directory("urdf") / "acrobot.urdf")
    assert caught.value.names == ("foot",)


def test_asymmetric_legs_are_named():
    text = (data_directory("urdf") / "rabbit5.urdf").read_text()
    swing_knee = text.index('<joint name="swing_knee"')
    longer = text[:swing_knee] + text[swing_knee:].replace('xyz="0 0 -0.4"', 'xyz="0 0 -0.45"', 1)
    with pytest.raises(errors.AsymmetricLegsError) as caught:
        load_walker(longer)
    error = caught.value
    assert (error.stance_joint, error.swing_joint) == ("stance_knee", "swing_knee")
    assert error.offset == pytest.approx(0.05)


def test_heavier_swing_tibia_is_named():
    text = (data_directory("urdf") / "rabbit5.urdf").read_text()
    tibia = text.index('<link name="swing_tibia"')
    heavier = text[:tibia] + text[tibia:].replace('<mass value="3.2"/>', '<mass value="4.0"/>', 1)
    with pytest.raises(errors.WalkerStructureError, match="mirrored") as caught:
        load_walker(heavier)
    assert set(caught.value.names) == {"stance_tibia", "swing_tibia"}


def test_the_walkers_standing_model_is_load_bipeds_without_a_second_parse(walker, monkeypatch):
    """The legs-together model comes from the walker's own parsed tree: the same model
    as ``load_biped`` of the same URDF (masses, cone, equilibrium, GRF map), no URDF read."""
    from gaitstop.model import loader

    expected = gaitstop.load_biped("rabbit5")

    def refused(*arguments, **keywords):
        raise AssertionError("the URDF was parsed again")

    monkeypatch.setattr(loader, "parse_urdf", refused)
    monkeypatch.setattr(loader, "read_source", refused)
    standing = walker.standing_model()
    assert (standing.n_links, standing.gravity) == (expected.n_links, expected.gravity)
    assert standing.friction_cone == expected.friction_cone
    np.testing.assert_allclose(standing.equilibrium, expected.equilibrium, atol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = expected.equilibrium + rng.uniform(-0.3, 0.3, expected.equilibrium.size)
        for got, want in zip(standing.grf_affine(x), expected.grf_affine(x)):
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-9)
