"""The sagittal foot: centre of pressure and the contact wrench cone."""

import numpy as np
import pytest

from gaitstop.contact.foot_support import FootSupport
from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import SettingError

GRAVITY = 9.81
FOOT = FootSupport(heel=0.05, toe=0.15, ankle_height=0.08, mass=1.2, com_forward=0.03)


def _moment_about(point: float, foot: FootSupport, force, ankle_torque: float) -> float:
    """Moment on the foot about the ground point ``point`` ahead of the ankle (statics).

    The chain pushes on the foot with −F at the ankle, (0, d) from the ankle's
    foot print; gravity pulls m_f g at (c, ·); the actuator turns it by −τ_a.
    """
    tangential, normal = force
    ankle = np.array([-point, foot.ankle_height])
    chain = ankle[0] * -normal - ankle[1] * -tangential
    weight = (foot.com_forward - point) * -foot.mass * GRAVITY
    return chain + weight - ankle_torque


@pytest.mark.parametrize("edge", ["heel", "toe"])
def test_the_pressure_row_is_the_centre_of_pressure_at_the_heel_or_toe(edge):
    force = np.array([20.0, 500.0])
    point = FOOT.toe if edge == "toe" else -FOOT.heel
    # the ankle torque that puts the pressure at that edge: moments about it vanish
    ankle_torque = _moment_about(point, FOOT, force, 0.0)
    assert _moment_about(point, FOOT, force, ankle_torque) == pytest.approx(0.0, abs=1e-9)
    assert FOOT.centre_of_pressure(force, ankle_torque, GRAVITY) == pytest.approx(point)
    G, h = FOOT.pressure_inequalities(GRAVITY)
    slack = h - G @ np.r_[force, ankle_torque]
    active = 0 if edge == "toe" else 1
    assert slack[active] == pytest.approx(0.0, abs=1e-9)
    assert slack[1 - active] > 1.0
    beyond = ankle_torque + (1.0 if edge == "toe" else -1.0)
    assert (h - G @ np.r_[force, beyond])[active] < 0.0


def test_the_wrench_cone_holds_exactly_when_the_ground_force_and_pressure_do():
    cone = FrictionCone(mu=0.6, f_max=900.0)
    G, h = FOOT.wrench_inequalities(cone, GRAVITY)
    rng = np.random.default_rng(4)
    for _ in range(2000):
        w = rng.uniform([-300.0, -50.0, -120.0], [300.0, 1000.0, 120.0])
        ground = FOOT.ground_force(w[:2], GRAVITY)
        pressure = FOOT.centre_of_pressure(w[:2], w[2], GRAVITY)
        expected = cone.contains(ground) and -FOOT.heel <= pressure <= FOOT.toe
        assert bool(np.all(G @ w <= h)) == expected


def test_a_point_foot_admits_no_ankle_torque_and_keeps_the_cone():
    cone = FrictionCone(mu=0.3)
    point = FootSupport()
    assert point.is_point
    G, h = point.wrench_inequalities(cone, GRAVITY)
    cone_G, cone_h = cone.inequalities()
    np.testing.assert_array_equal(G[: len(cone_h), :2], cone_G)
    np.testing.assert_array_equal(h[: len(cone_h)], cone_h)
    standing = np.array([0.0, 300.0])
    assert np.all(G @ np.r_[standing, 0.0] <= h)
    for torque in (1e-6, -1e-6):
        assert not np.all(G @ np.r_[standing, torque] <= h)


@pytest.mark.parametrize("field", ["heel", "toe", "ankle_height", "mass"])
def test_a_negative_extent_or_mass_is_refused(field):
    with pytest.raises(SettingError, match=field):
        FootSupport(**{field: -0.01})
