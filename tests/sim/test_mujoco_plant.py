"""MujocoPlant: the protocol, its dynamics against the standing model, closed loops under K_B."""

import ast
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import gaitstop
import gaitstop.sim.mujoco_plant as mujoco_plant
from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import OptionalDependencyError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel
from gaitstop.protocols import HELD, LIFT_OFF, OVERLOAD, SLIP, TIME_RESOLUTION, Plant
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.mujoco_plant import MujocoPlant
from gaitstop.sim.plant import PinnedFootPlant
from gaitstop.sim.simulate import simulate
from helpers import random_states

DURATION = 0.5
SMALL_FOOT = 5e-4
"""m: a foot ten times smaller than the default, to show the gap shrinks with the radius."""


@pytest.fixture(scope="module")
def rabbit():
    return gaitstop.load_biped("rabbit")


@pytest.fixture(scope="module")
def balancing(rabbit):
    return make_controller(rabbit, "balancing")


@pytest.fixture(scope="module")
def thesis_runs(rabbit, balancing):
    """K_B from the thesis state on the pinned plant and on MuJoCo with two foot radii."""
    x0 = gaitstop.scenario_state("thesis", rabbit)
    pinned = simulate(rabbit, balancing, x0, plant="pinned", duration=DURATION)
    runs = {"pinned": pinned}
    for radius in (0.005, SMALL_FOOT):
        plant = MujocoPlant(rabbit, foot_radius=radius)
        runs[radius] = simulate(rabbit, balancing, x0, plant=plant, duration=DURATION)
        runs[radius].plant = plant
    return runs


def _gaps(run, reference, n):
    """Largest angle (rad), velocity (rad/s) and GRF (N, per component) gaps over the run."""
    difference = np.abs(run.x - reference.x)
    return difference[:, :n].max(), difference[:, n:].max(), np.abs(run.grf - reference.grf).max(0)


def test_plant_protocol_and_shapes(rabbit):
    plant = MujocoPlant(rabbit)
    assert isinstance(plant, Plant)
    assert plant.biped is rabbit and plant.pinned is False
    assert isinstance(plant.model, mujoco.MjModel)
    start = plant.reset(rabbit.equilibrium, rabbit.equilibrium_input)
    assert start.time == 0.0 and start.contact == HELD and start.slip == 0.0
    state = plant.step(rabbit.equilibrium_input, 10 * TIME_RESOLUTION)
    assert state.time == pytest.approx(1e-3, abs=1e-15)
    assert state.x.shape == (6,) and state.torque.shape == (2,) and state.grf.shape == (2,)
    with pytest.raises(ValueError, match="multiple"):
        plant.step(rabbit.equilibrium_input, 1.5e-4)
    with pytest.raises(ValueError, match="multiple"):
        plant.step(rabbit.equilibrium_input, 0.0)


def test_step_before_reset_and_bad_physics_step(rabbit):
    with pytest.raises(RuntimeError):
        MujocoPlant(rabbit).step(np.zeros(2), 1e-3)
    with pytest.raises(ValueError, match="physics_step"):
        MujocoPlant(rabbit, physics_step=3e-5)


def test_settled_start_has_no_transient(rabbit):
    """Reset sinks the sphere to the soft contact's equilibrium: the weight is carried at once."""
    plant = MujocoPlant(rabbit)
    weight = rabbit.total_mass * rabbit.gravity
    start = plant.reset(rabbit.equilibrium, rabbit.equilibrium_input)
    penetration = plant.foot_radius - plant.data.qpos[mujoco_plant.SLIDE_Z]
    assert 5e-8 < penetration < 5e-7  # measured 1.2e-7 m
    assert start.grf == pytest.approx([0.0, weight], abs=1e-6)
    for _ in range(100):
        state = plant.step(rabbit.equilibrium_input, 1e-3)
        assert np.abs(state.grf - [0.0, weight]).max() < 1e-4
    assert np.abs(state.x - rabbit.equilibrium).max() < 1e-12


@pytest.mark.parametrize("name", ["rabbit", "acrobot", "chain4"])
def test_mass_matrix_and_bias_equal_the_standing_model(models, name):
    biped = models[name]
    plant = MujocoPlant(biped)
    n = biped.n_links
    for x in random_states(biped, 10, seed=11):
        mass_matrix, bias = plant.mass_matrix_and_bias(x)
        np.testing.assert_allclose(mass_matrix, biped.mass_matrix(x[:n]), rtol=0, atol=1e-9)
        np.testing.assert_allclose(bias, biped.nonlinear_effects(x[:n], x[n:]), rtol=0, atol=1e-9)


def test_actuators_follow_the_exact_filter_and_saturate(rabbit):
    actuators = ActuatorModel(30.0, rabbit.torque_limits)
    plant = MujocoPlant(rabbit, actuators)
    torque0 = np.array([10.0, -20.0])
    command = np.array([500.0, 40.0])
    plant.reset(rabbit.equilibrium, torque0)
    state = plant.step(command, 3e-3)
    np.testing.assert_allclose(
        state.torque, actuators.advance(torque0, command, 3e-3), rtol=0, atol=1e-12
    )
    ideal = MujocoPlant(rabbit, ActuatorModel(np.inf, rabbit.torque_limits))
    ideal.reset(rabbit.equilibrium, torque0)
    np.testing.assert_array_equal(ideal.step(command, 1e-3).torque, [200.0, 40.0])


def test_overload_and_lift_off(rabbit):
    light_cone = StandingModel(
        rabbit.chain, rabbit.gravity, FrictionCone(rabbit.friction_cone.mu, 300.0)
    )
    overloaded = MujocoPlant(light_cone).reset(rabbit.equilibrium, rabbit.equilibrium_input)
    assert overloaded.contact == OVERLOAD
    spinning = rabbit.equilibrium + np.r_[0.0, 0.0, 0.0, 6.0, 0.0, 0.0]  # ω² h > g: F_N < 0
    plant = MujocoPlant(rabbit)
    assert plant.reset(spinning, rabbit.equilibrium_input).grf[1] == 0.0
    state = plant.step(rabbit.equilibrium_input, 1e-2)
    assert state.contact == LIFT_OFF and np.all(state.grf == 0.0)


def test_grf_at_reset_matches_the_pinned_plant(rabbit):
    """Same state, same torques: the two contact models give the same force to < 0.5 N."""
    x0 = gaitstop.scenario_state("thesis", rabbit)
    torque0 = np.array([-30.0, 10.0])
    grf = MujocoPlant(rabbit).reset(x0, torque0).grf
    pinned = PinnedFootPlant(rabbit).reset(x0, torque0).grf
    assert np.abs(grf - pinned).max() < 0.5  # the 5 mm sphere's rolling: measured 0.4 N


def test_trajectory_under_balancing_matches_the_pinned_plant(thesis_runs, rabbit):
    """K_B from the thesis state, 0.5 s: the gap is the rolling of the sphere foot.

    Measured (mujoco 4.0.1): 5 mm foot 0.067 rad, 0.27 rad/s, GRF (4.0, 12.8) N;
    0.5 mm foot 0.0064 rad, 0.027 rad/s, GRF (0.39, 1.1) N; the foot holds
    (slip 1e-7 m, the soft contact's creep).
    """
    pinned = thesis_runs["pinned"]
    assert pinned.outcome == "timeout" and thesis_runs[0.005].outcome == "timeout"
    angle, velocity, force = _gaps(thesis_runs[0.005], pinned, rabbit.n_links)
    assert angle < 0.08 and velocity < 0.33
    assert force[0] < 5.0 and force[1] < 15.0
    angle, velocity, force = _gaps(thesis_runs[SMALL_FOOT], pinned, rabbit.n_links)
    assert angle < 8e-3 and velocity < 3.3e-2
    assert force[0] < 0.5 and force[1] < 1.5
    for radius in (0.005, SMALL_FOOT):
        assert set(thesis_runs[radius].contact) == {HELD}
        assert np.abs(thesis_runs[radius].slip).max() < 1e-6


def test_gap_to_the_pinned_plant_is_linear_in_the_foot_radius(thesis_runs, rabbit):
    """Ten times smaller a foot, ten times smaller a gap (measured ratios 0.096 and 0.098)."""
    pinned, n = thesis_runs["pinned"], rabbit.n_links
    large = _gaps(thesis_runs[0.005], pinned, n)
    small = _gaps(thesis_runs[SMALL_FOOT], pinned, n)
    for big, little in zip(large[:2], small[:2]):
        assert 0.08 < little / big < 0.12


def test_the_point_foot_is_in_proportion_to_the_robot(rabbit):
    """5 mm on RABBIT (ℓ = 0.70 m); 1% of ℓ on the smaller Bolt (ℓ = 0.38 m), by default."""
    assert mujoco_plant.point_foot_radius(rabbit) == 0.005
    assert MujocoPlant(rabbit).foot_radius == 0.005
    bolt = gaitstop.load_biped("bolt")
    height = float(bolt.com(bolt.equilibrium[: bolt.n_links])[1])
    assert height == pytest.approx(0.38, abs=0.01)
    assert MujocoPlant(bolt).foot_radius == pytest.approx(0.01 * height)
    assert MujocoPlant(bolt, foot_radius=0.004).foot_radius == 0.004


def test_rolling_is_not_slip(thesis_runs):
    """The sphere's centre rolls by −r Δq0 (3.7 mm here); the reported slip removes it."""
    run, plant = thesis_runs[0.005], thesis_runs[0.005].plant
    centre_drift = plant.data.qpos[mujoco_plant.SLIDE_X]
    rolling = -plant.foot_radius * (run.x[-1, 0] - run.x[0, 0])
    assert abs(centre_drift) > 3e-3
    assert centre_drift == pytest.approx(rolling, abs=1e-6)
    assert abs(run.slip[-1]) < 1e-6


def test_low_friction_slips(rabbit, balancing):
    """μ = 0.05 under K_B's demand of |F_T/F_N| up to 0.145: the foot slides (measured 4.6 mm)."""
    x0 = gaitstop.scenario_state("thesis", rabbit)
    plant = MujocoPlant(rabbit, friction_coefficient=0.05)
    run = simulate(
        rabbit, balancing, x0, plant=plant, duration=DURATION, stop_on_contact_loss=False
    )
    assert np.abs(run.slip).max() > 1e-3
    assert SLIP in set(run.contact)
    assert "lift-off" not in set(run.contact)


def test_missing_mujoco_raises_optional_dependency_error(rabbit, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(OptionalDependencyError, match=r"pip install 'gaitstop\[mujoco\]'") as error:
        MujocoPlant(rabbit)
    assert error.value.package == "mujoco" and error.value.extra == "mujoco"


def test_module_imports_mujoco_lazily():
    """No module-level import of mujoco: ``import gaitstop.sim.mujoco_plant`` works without it."""
    tree = ast.parse(Path(mujoco_plant.__file__).read_text())
    modules = {node.module for node in tree.body if isinstance(node, ast.ImportFrom)}
    for node in tree.body:
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
    assert "mujoco" not in modules


@pytest.fixture(scope="module")
def flat_talos():
    from gaitstop.model.example_robots import load_example_robot

    return load_example_robot("talos")


def test_a_flat_foot_plant_carries_the_flat_model_and_holds_it_level(flat_talos):
    biped = flat_talos
    plant = MujocoPlant(biped)
    n = biped.n_links
    for x in random_states(biped, 3, seed=4):
        D, bias = plant.mass_matrix_and_bias(x)
        np.testing.assert_allclose(D, biped.mass_matrix(x[:n]), atol=1e-10)
        np.testing.assert_allclose(bias, biped.nonlinear_effects(x[:n], x[n:]), atol=1e-9)
    x_star, u_star = biped.equilibrium, biped.equilibrium_input
    held = plant.reset(x_star, u_star)
    pinned = PinnedFootPlant(biped).reset(x_star, u_star)
    np.testing.assert_allclose(held.grf, pinned.grf, atol=0.1)
    for _ in range(100):
        held = plant.step(u_star, 1e-3)
    assert held.contact == "held" and abs(held.slip) < 1e-6
    np.testing.assert_allclose(held.x, x_star, atol=1e-4)


def test_an_ankle_torque_past_the_toe_rolls_the_flat_foot(flat_talos):
    biped = flat_talos
    plant = MujocoPlant(biped)
    x_star, u_star = biped.equilibrium, biped.equilibrium_input
    normal = biped.grf(x_star, u_star)[1] + biped.foot.mass * biped.gravity

    def contacts(factor):  # the pressure moved to factor × the toe, held for 60 ms
        command = u_star.copy()
        command[0] += factor * biped.foot.toe * normal
        plant.reset(x_star, u_star)
        return {plant.step(command, 1e-3).contact for _ in range(60)}

    assert contacts(0.5) == {"held"}
    assert "foot roll" in contacts(1.3)
