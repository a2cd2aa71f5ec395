"""The MuJoCo walker: its dynamics against Pinocchio's, the state mapping, walking the gaits."""

import numpy as np
import pytest

from gaitstop import errors
from gaitstop.sim.mjcf import LIFT_CLEARANCE
from gaitstop.walking import ImpactMap, load_gait, load_walker, simulate_walk
from gaitstop.walking.mujoco.closed_loop import simulate_walk_mujoco
from gaitstop.walking.mujoco.walker import SHALLOW, MujocoWalker
from gaitstop.walking.mujoco.walker_mjcf import LEGS, STANDING_SOLREF

SPEEDS = (0.4, 0.6, 0.8)
STEPS = 5


@pytest.fixture(scope="module")
def walker():
    return load_walker("rabbit5")


@pytest.fixture(scope="module")
def plant(walker):
    return MujocoWalker(walker)


def _random_states(count: int, seed: int, n: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.hstack([rng.uniform(-1.0, 1.0, (count, n)), 3.0 * rng.standard_normal((count, n))])


@pytest.fixture(scope="module")
def walks(walker):
    """Each built-in gait: STEPS steps on MuJoCo and on the pinned Pinocchio walker."""
    runs = {}
    for speed in SPEEDS:
        gait = load_gait(speed)
        controller = gait.controller(walker)
        mujoco_walk = simulate_walk_mujoco(
            lambda _, controller=controller: controller,
            gait.fixed_point,
            STEPS,
            plant=MujocoWalker(walker),
        )
        runs[speed] = (mujoco_walk, simulate_walk(controller, gait.fixed_point, STEPS))
    return runs


@pytest.mark.parametrize("stance_leg", LEGS)
def test_dynamics_held_at_the_stance_foot_equal_pinocchio(walker, plant, stance_leg):
    for x in _random_states(8, seed=11 + stance_leg):
        mass, bias, actuation = plant.walker_dynamics(x, stance_leg)
        np.testing.assert_allclose(mass, walker.mass_matrix(x[:5]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(bias, walker.nonlinear_effects(x[:5], x[5:]), rtol=0, atol=1e-11)
        np.testing.assert_array_equal(actuation, walker.actuation)


def test_the_labellings_differ_by_the_relabelling(walker, plant):
    np.testing.assert_array_equal(plant.angle_map(1) @ walker.relabelling, plant.angle_map(0))
    u = np.array([1.0, -2.0, 3.0, -4.0])
    rates = np.array([0.3, -0.1, 0.7, 0.2, -0.5])
    for leg in LEGS:
        hinge_rates = plant.angle_map(leg) @ rates
        assert plant.motor_torques(u, leg) @ hinge_rates[1:] == pytest.approx(u @ rates[1:])


@pytest.mark.parametrize("stance_leg", LEGS)
def test_the_state_mapping_round_trips(walker, plant, stance_leg):
    for x in _random_states(5, seed=3):
        plant.place(x, stance_leg, foot_x=0.7)
        np.testing.assert_allclose(plant.walker_state(stance_leg), x, atol=1e-14)
        np.testing.assert_allclose(
            plant.walker_state(1 - stance_leg), walker.relabel(x), atol=1e-14
        )
        np.testing.assert_allclose(plant.foot_centre(stance_leg), [0.7, plant.foot_radius])
        np.testing.assert_allclose(plant.contact_point_velocity(stance_leg), 0.0, atol=1e-14)
        swing = plant.foot_centre(1 - stance_leg) - plant.foot_centre(stance_leg)
        np.testing.assert_allclose(swing, walker.swing_foot_position(x[:5]), atol=1e-14)


def test_reset_sinks_the_stance_foot_to_rest(walker, plant):
    gait = load_gait(0.6)
    controller = gait.controller(walker)
    still = np.concatenate([gait.fixed_point[:5], np.zeros(5)])
    plant.reset(still, 1, controller(still), foot_x=-0.2)
    penetration = plant.foot_radius - plant.foot_centre(1)[1]
    assert SHALLOW < penetration < 1e-6
    assert abs(plant.foot_acceleration(1)[1]) < 1e-9
    np.testing.assert_allclose(plant.walker_state(1), still, atol=1e-14)
    assert plant.foot_centre(1)[0] == pytest.approx(-0.2)


def test_reset_leaves_a_foot_the_motion_lifts_at_the_least_depth(walker, plant):
    """At the gait's post-impact state the foot's centre accelerates up at any depth."""
    gait = load_gait(0.6)
    plant.reset(gait.fixed_point, 0, gait.controller(walker)(gait.fixed_point))
    assert plant.foot_radius - plant.foot_centre(0)[1] == pytest.approx(SHALLOW, rel=1e-6)
    assert plant.foot_acceleration(0)[1] > 0.5
    assert plant.ground_force(0)[1] > 250.0 and plant.ground_force(1)[1] == 0.0


@pytest.mark.parametrize("speed", SPEEDS)
def test_the_gaits_walk_in_mujoco_as_on_pinocchio(walks, walker, speed):
    walk, reference = walks[speed]
    assert len(walk.steps) == STEPS
    assert [step.stance_leg for step in walk.steps] == [0, 1, 0, 1, 0]
    impact_map = ImpactMap(walker)
    for step, pinned in zip(walk.steps, reference, strict=True):
        assert step.max_slip < 1e-3 and step.max_stance_lift < LIFT_CLEARANCE
        assert step.duration == pytest.approx(pinned.duration, rel=0.03)
        assert step.step_length == pytest.approx(pinned.impact.step[0], rel=0.01)
        assert step.min_friction_margin > 0.04 and step.lifted_cleanly
        impulse = impact_map(step.touchdown_state).impulse
        ratio = abs(step.touchdown_impulse[0] / step.touchdown_impulse[1])
        assert ratio == pytest.approx(abs(impulse[0] / impulse[1]), abs=0.01)
        assert step.touchdown_impulse[1] == pytest.approx(impulse[1], rel=0.05)


def test_the_samples_follow_the_stance_leg(walks):
    walk, _ = walks[0.6]
    assert np.allclose(np.diff(walk.times), 1e-3)
    np.testing.assert_array_equal(walk.stance_legs, walk.step_indices % 2)
    assert walk.states.shape == (walk.times.size, 10)
    assert walk.foot_forces.shape == (walk.times.size, 2, 2)
    stance = np.arange(walk.times.size), walk.stance_legs
    # the stance contact drops out for a physics step now and then, at nanometre heights;
    # a landing sphere is found up to one physics step's travel (≤ 0.1 mm) into the ground
    assert np.mean(walk.foot_forces[stance][:, 1] > 50.0) > 0.95
    assert np.abs(walk.foot_heights[stance]).max() < LIFT_CLEARANCE
    assert walk.times[-1] > walk.steps[-1].touchdown_time


def test_the_standing_plants_contact_rebounds_at_touchdown(walker):
    """Critically damped, the landing foot leaves at e⁻² of its landing speed and comes back."""
    gait = load_gait(0.6)
    controller = gait.controller(walker)
    plant = MujocoWalker(walker, solref=STANDING_SOLREF)
    walk = simulate_walk_mujoco(lambda _: controller, gait.fixed_point, 2, plant=plant)
    rebound = walk.steps[1]
    assert rebound.max_stance_lift > LIFT_CLEARANCE and rebound.max_slip > 1e-3


def test_bad_inputs_raise_typed_errors(walker, plant):
    gait = load_gait(0.6)
    controller = gait.controller(walker)
    x0 = gait.fixed_point.copy()
    nan_state = x0.copy()
    nan_state[3] = np.nan
    with pytest.raises(errors.StateError, match="x0"):
        simulate_walk_mujoco(lambda _: controller, nan_state, 1, plant=plant)
    with pytest.raises(errors.StateError, match="torque"):
        simulate_walk_mujoco(lambda _: lambda x: np.full(4, np.nan), x0, 1, plant=plant)
    with pytest.raises(errors.SettingError):
        simulate_walk_mujoco(lambda _: controller, x0, 0, plant=plant)
    with pytest.raises(errors.SettingError):
        simulate_walk_mujoco(lambda _: controller, x0, 1, plant=plant, stance_leg=2)
    with pytest.raises(errors.SettingError):
        simulate_walk_mujoco(lambda _: controller, x0, 1, plant=plant, control_period=2.5e-4 / 3)
    with pytest.raises(errors.SettingError):
        simulate_walk_mujoco(lambda _: controller, x0, 1, plant=plant, impact_window=1e-3)
    with pytest.raises(errors.SettingError):
        MujocoWalker(walker, physics_step=3e-5)


def test_a_walker_pushed_backwards_falls(walker, plant):
    gait = load_gait(0.6)
    controller = gait.controller(walker)
    backwards = np.concatenate([gait.fixed_point[:5], -gait.fixed_point[5:]])
    with pytest.raises(errors.StepFailureError, match="hip"):
        simulate_walk_mujoco(lambda _: controller, backwards, 1, plant=plant)
