"""The hand-over: the legs-together map and the stopping touchdown with both feet held."""

import numpy as np
import pinocchio as pin
import pytest

import gaitstop
from gaitstop.errors import WalkerStructureError
from gaitstop.termination.legs_together import LegsTogether
from gaitstop.termination.stopping_impact import StoppingImpact
from gaitstop.walking import load_walker

RNG_SEED = 23


@pytest.fixture(scope="module")
def legs():
    return LegsTogether(load_walker("rabbit5"), gaitstop.load_biped("rabbit5"))


def _standing_states(biped, count, seed):
    """Random standing states around upright, knees bent (the walker's legs are then distinct)."""
    rng = np.random.default_rng(seed)
    offsets = np.hstack([rng.uniform(-0.3, 0.3, (count, 3)), rng.uniform(-1.0, 1.0, (count, 3))])
    offsets[:, 1] = rng.uniform(0.1, 1.0, count)
    return biped.equilibrium + offsets


def _standing_points(biped, x):
    """The hip's position and velocity, the torso's orientation and rate, of a standing state."""
    model, data = biped.pin_model, biped.pin_model.createData()
    n = biped.n_links
    pin.forwardKinematics(model, data, x[:n], x[n:])
    hip, torso = data.oMi[n], data.oMi[n]
    velocity = pin.getVelocity(model, data, n, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return hip.translation[[0, 2]], velocity.linear[[0, 2]], torso.rotation, -velocity.angular[1]


def _walker_points(walker, x):
    n = walker.n_links
    model, data = walker.pin_model, walker.pin_model.createData()
    pin.forwardKinematics(model, data, x[:n], x[n:])
    pin.updateFramePlacements(model, data)
    hip = model.getFrameId("hip")
    velocity = pin.getFrameVelocity(model, data, hip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    torso = data.oMi[walker.chain.torso + 1].rotation
    return data.oMf[hip].translation[[0, 2]], velocity.linear[[0, 2]], torso, -velocity.angular[1]


def test_identical_legs_reproduce_the_standing_models_hip_and_torso(legs):
    walker, biped = legs.walker, legs.biped
    for x_standing in _standing_states(biped, 8, RNG_SEED):
        x_walker = legs.to_walker(x_standing)
        assert legs.mismatch(x_walker).max_angle < 1e-12
        assert np.linalg.norm(walker.swing_foot_position(x_walker[:5])) < 1e-12
        hip_s, hip_rate_s, torso_s, turn_s = _standing_points(biped, x_standing)
        hip_w, hip_rate_w, torso_w, turn_w = _walker_points(walker, x_walker)
        np.testing.assert_allclose(hip_w, hip_s, atol=1e-12)
        np.testing.assert_allclose(hip_rate_w, hip_rate_s, atol=1e-12)
        # the torso's orientation: the standing frame is the walker's turned by the reference angle
        turn = torso_s @ torso_w.T
        assert abs(turn[0, 0] - np.cos(biped.chain.reference_angle)) < 1e-12
        assert turn_w == pytest.approx(turn_s, abs=1e-12)
        np.testing.assert_allclose(legs.to_standing(x_walker), x_standing, atol=1e-12)


def test_the_embedding_merges_the_legs_inertia_and_torques(legs):
    walker, biped = legs.walker, legs.biped
    rng = np.random.default_rng(RNG_SEED + 1)
    for x_standing in _standing_states(biped, 5, RNG_SEED + 2):
        q_walker = legs.to_walker(x_standing)[:5]
        embedding = legs.embedding
        np.testing.assert_allclose(
            embedding.T @ walker.mass_matrix(q_walker) @ embedding,
            biped.mass_matrix(x_standing[:3]),
            atol=1e-12,
        )
        torque = rng.uniform(-50.0, 50.0, 4)
        velocity = legs.to_walker(x_standing)[5:]
        # the same power: the standing torques are the generalised forces of the legs' torques
        power_walker = torque @ velocity[1:]
        assert legs.torque_to_standing(torque) @ x_standing[4:] == pytest.approx(power_walker)


def test_the_map_keeps_the_angular_momentum_about_the_feet_when_the_legs_differ(legs):
    walker, biped = legs.walker, legs.biped
    rng = np.random.default_rng(RNG_SEED + 3)
    for x_standing in _standing_states(biped, 5, RNG_SEED + 4):
        x_walker = legs.to_walker(x_standing)
        x_walker[5:] += rng.uniform(-0.5, 0.5, 5)  # the legs' velocities differ
        mapped = legs.to_standing(x_walker)
        sigma_walker = walker.angular_momentum(x_walker, np.zeros(2))
        sigma_standing = biped.mass_matrix(mapped[:3])[0] @ mapped[3:]
        assert sigma_standing == pytest.approx(sigma_walker, rel=1e-10, abs=1e-10)
        assert legs.mismatch(x_walker).max_velocity > 1e-3


def test_the_touchdown_leaves_identical_legs_and_keeps_the_angular_momentum(legs):
    walker, biped = legs.walker, legs.biped
    touchdown = StoppingImpact(walker)
    rng = np.random.default_rng(RNG_SEED + 5)
    for x_standing in _standing_states(biped, 5, RNG_SEED + 6):
        x_minus = legs.to_walker(x_standing)
        x_minus[5:] += rng.uniform(-0.3, 0.3, 5)
        result = touchdown(x_minus)
        assert legs.mismatch(result.state).max_velocity < 1e-10
        np.testing.assert_allclose(result.lift_velocity, 0.0, atol=1e-12)
        before = walker.angular_momentum(x_minus, np.zeros(2))
        assert walker.angular_momentum(result.state, np.zeros(2)) == pytest.approx(before)
        # the momentum-consistent map does nothing more after a touchdown
        np.testing.assert_allclose(
            legs.to_standing(result.state)[3:],
            np.linalg.lstsq(legs.embedding, result.velocity, rcond=None)[0],
            atol=1e-10,
        )


def test_a_standing_model_of_another_robot_is_refused():
    with pytest.raises(WalkerStructureError):
        LegsTogether(load_walker("rabbit5"), gaitstop.load_biped("acrobot"))
