"""A chain standing on a flat foot: the ankle its actuated pivot, the pressure its bound."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

import gaitstop
from gaitstop.contact.admissible_set import admissible_set
from gaitstop.contact.foot_support import FootSupport
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import joint_limit_rows
from gaitstop.errors import FootGeometryError, InfeasibleStateError, SettingError
from gaitstop.model.example_robots import load_example_robot
from gaitstop.model.planar_chain import Ankle
from gaitstop.model.standing_model import StandingModel
from gaitstop.protocols import FOOT_ROLL, HELD
from gaitstop.recovery.stabilize import check_initial_state
from gaitstop.sim.plant import PinnedFootPlant, contact_state
from helpers import random_states, random_torques


@pytest.fixture(scope="module")
def talos_feet():
    return load_example_robot("talos", contact="point"), load_example_robot("talos")


def test_a_flat_foot_with_no_extent_at_the_ground_is_the_point_foot(models):
    # heel = toe = 0, the ankle on the ground and the foot massless: the pressure
    # rows admit no ankle torque, and with none the chain is the point-foot chain
    point = models["rabbit"]
    flat = StandingModel(
        dataclasses.replace(point.chain, foot=FootSupport(), ankle=Ankle("pivot", 100.0, 0.0)),
        point.gravity,
        point.friction_cone,
    )
    assert flat.is_flat_footed and flat.n_inputs == point.n_inputs + 1
    states, torques = random_states(point, 5, seed=2), random_torques(point, 5, seed=3)
    for x, u in zip(states, torques):
        with_ankle = np.r_[0.0, u]
        np.testing.assert_allclose(flat.dynamics(x, with_ankle), point.dynamics(x, u), atol=1e-9)
        np.testing.assert_allclose(flat.grf(x, with_ankle), point.grf(x, u), atol=1e-9)
        admissible_flat, admissible_point = admissible_set(flat, x), admissible_set(point, x)
        assert admissible_flat.contains(with_ankle) == admissible_point.contains(u)
        assert not admissible_flat.contains(np.r_[1e-3, u], tolerance=0.0)
    flat_plant, point_plant = PinnedFootPlant(flat), PinnedFootPlant(point)
    x0, u0 = states[0], torques[0]
    a, b = flat_plant.reset(x0, np.r_[0.0, u0]), point_plant.reset(x0, u0)
    for u in torques:
        a, b = flat_plant.step(np.r_[0.0, u], 0.01), point_plant.step(u, 0.01)
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    assert a.contact == b.contact


def test_the_flat_chain_is_the_point_chain_with_its_foot_laid_level(talos_feet):
    point, flat = talos_feet
    assert flat.n_links == point.n_links - 1
    assert flat.total_mass + flat.foot.mass == pytest.approx(point.total_mass)
    assert flat.foot.ankle_height == pytest.approx(point.chain.joint_positions[1, 0])
    assert flat.foot.length == pytest.approx(point.chain.sole.length)
    # the point chain with its foot at the flat foot's angle reaches the same joints
    foot_angle = flat.chain.ankle.foot_angle
    rng = np.random.default_rng(5)
    for q in flat.equilibrium[: flat.n_links] + rng.uniform(-0.3, 0.3, (5, flat.n_links)):
        q_point = np.r_[foot_angle, q[0] - foot_angle, q[1:]]
        np.testing.assert_allclose(
            flat.joint_heights(q), point.joint_heights(q_point)[1:], atol=1e-9
        )
    assert "flat foot" in flat.summary() and "ankle 'leg_left_5_joint'" in flat.summary()


def test_the_foot_rolls_exactly_when_the_pressure_reaches_the_heel_or_the_toe():
    # on a ground that cannot slip, so that the pressure is what gives way
    flat = load_example_robot("talos", contact="flat", friction_coefficient=50.0)
    x, u = flat.equilibrium, flat.equilibrium_input
    foot, g = flat.foot, flat.gravity

    def state(ankle_torque):
        torque = np.r_[ankle_torque, u[1:]]
        return contact_state(flat, flat.grf(x, torque), torque), torque

    assert state(0.0)[0] == HELD
    normal = flat.grf(x, u)[1] + foot.mass * g
    for edge in (foot.toe, -foot.heel):
        inside, outside = 0.0, 1.5 * edge * normal
        assert state(outside)[0] == FOOT_ROLL
        for _ in range(50):  # bisect the ankle torque at which the foot starts to roll
            middle = 0.5 * (inside + outside)
            inside, outside = (middle, outside) if state(middle)[0] == HELD else (inside, middle)
        torque = state(outside)[1]
        centre = foot.centre_of_pressure(flat.grf(x, torque), torque[0], g)
        assert centre == pytest.approx(edge, abs=1e-6)


def test_what_cannot_stand_flat_is_refused_by_name(models):
    with pytest.raises(FootGeometryError, match="shorter than the ankle"):
        load_example_robot("bolt", contact="flat")  # a ball foot on a shin
    with pytest.raises(FootGeometryError, match="no collision or visual geometry"):
        load_example_robot("simple_humanoid", contact="flat")
    with pytest.raises(SettingError, match="contact"):
        gaitstop.load_biped("rabbit", contact="sole")
    for footprint in ((-0.01, 0.1), (0.1,), "0.1,0.2"):
        with pytest.raises(SettingError, match="footprint"):
            gaitstop.load_biped("rabbit", footprint=footprint)
    flat = load_example_robot("g1")
    with pytest.raises(SettingError, match="flat-footed"):
        gaitstop.make_controller(flat, "switching")


def test_the_ankle_keeps_its_limits_from_the_level_foot(talos_feet):
    point, flat = talos_feet
    ankle = flat.chain.ankle
    beyond = flat.equilibrium.copy()
    beyond[0] = ankle.foot_angle + ankle.upper + 0.01
    with pytest.raises(InfeasibleStateError, match="ankle"):
        check_initial_state(flat, beyond, flat.equilibrium_input)
    q = ca.SX.sym("q", flat.n_links)
    rows = ca.Function("rows", [q], [joint_limit_rows(flat, q)])
    at_limit = np.array(rows(np.r_[ankle.foot_angle + ankle.upper, np.zeros(flat.n_links - 1)]))
    assert at_limit[1, 0] == pytest.approx(0.0, abs=1e-12)  # the ankle's upper row, second
    assert joint_limit_rows(flat, q).numel() == joint_limit_rows(point, ca.SX.sym("p", 4)).numel()


def test_a_flat_foot_plans_with_recentred_barriers_a_point_foot_with_banded(talos_feet):
    # the flat foot's terminal LQR prices the barriers' curvature at x*, which
    # banded barriers do not have
    point, flat = talos_feet
    on_point, on_flat = MPCSettings.for_robot(point).weights, MPCSettings.for_robot(flat).weights
    assert on_point.banded_barriers and not on_point.terminal_barriers
    assert on_flat.terminal_barriers and not on_flat.banded_barriers


def test_the_default_controller_is_graded_on_a_point_foot_and_the_mpc_on_a_flat_one(talos_feet):
    from gaitstop.recovery.factory import FLAT_FOOT_CONTROLLERS, default_controller

    point, flat = talos_feet
    assert default_controller(point) == "mpc-graded"
    assert default_controller(flat) == "mpc" and "mpc" in FLAT_FOOT_CONTROLLERS
