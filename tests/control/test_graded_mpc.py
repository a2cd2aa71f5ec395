"""The graded MPC: the robust level when its plan source has a plan, the light level else."""

import numpy as np
import pytest

import gaitstop
from gaitstop.control.graded_mpc import LIGHT, LIGHT_UNCERTAINTY, ROBUST, GradedMPC, light_settings
from gaitstop.control.mpc import MPCController, MPCSettings
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError
from gaitstop.model.actuator import default_actuators
from gaitstop.sweep.states import post_impact_state


class Source:
    """A plan source that answers with a fixed plan, or with none."""

    def __init__(self, plan):
        self.plan, self.asked = plan, 0

    def nearest(self, x0):
        self.asked += 1
        return (self.plan, 0.0) if self.plan is not None else (None, np.inf)


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


@pytest.fixture(scope="module")
def levels(rabbit):
    """A robust and a light MPC of RABBIT, each with a plan source the test sets."""
    actuators = default_actuators(rabbit)
    settings = MPCSettings.for_robot(rabbit, actuators.bandwidth)
    robust = MPCController(rabbit, actuators, 1e-3, settings, library=Source(None))
    light = MPCController(rabbit, actuators, 1e-3, light_settings(robust), library=Source(None))
    return robust, light


def holding_plan(rabbit) -> Plan:
    """A plan that stays at x*, holding u* (a stand-in for the oracle's)."""
    times = np.array([0.0, 1e-3])
    states = np.tile(rabbit.equilibrium, (2, 1))
    torques = np.tile(rabbit.equilibrium_input, (2, 1))
    grf = np.tile([0.0, rabbit.total_mass * rabbit.gravity], (2, 1))
    return Plan(times, states, torques, torques.copy(), grf, 1e-3)


def test_the_light_level_plans_in_a_wider_cone_than_the_robust(rabbit, levels):
    robust, light = levels
    assert (light.settings.mass_uncertainty, light.settings.friction_uncertainty) == (
        LIGHT_UNCERTAINTY
    )
    assert light.margins.friction_coefficient > robust.margins.friction_coefficient
    assert light.margins.normal_floor < robust.margins.normal_floor
    assert light.margins.friction_coefficient < rabbit.friction_cone.mu
    tighter = light_settings(robust, (0.5, 0.5))  # never above the robust level's own
    assert tighter.mass_uncertainty == robust.settings.mass_uncertainty
    assert tighter.friction_uncertainty == robust.settings.friction_uncertainty


def test_a_run_is_robust_when_the_robust_source_has_a_plan_and_light_else(rabbit, levels):
    robust, light = levels
    graded = GradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.25, 0)
    plan = holding_plan(rabbit)
    for robust_plan, light_plan, level, start in (
        (plan, plan, ROBUST, plan),
        (None, plan, LIGHT, plan),
        (None, None, LIGHT, None),
    ):
        robust.library, light.library = Source(robust_plan), Source(light_plan)
        graded.reset(x0, np.zeros(2))
        assert graded.level == level and graded.start_plan is start
        assert light.library.asked == (0 if level == ROBUST else 1)
        assert graded.active is (robust if level == ROBUST else light)
        assert graded.log is graded.active.log and graded.mode == graded.active.mode


def test_the_graded_commands_are_the_running_levels_own(rabbit, levels):
    """The same run, graded at the light level and by the light MPC alone, commands alike."""
    robust, light = levels
    robust.library, light.library = Source(None), Source(None)
    graded = GradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.25, 0)
    graded.reset(x0, np.zeros(2))
    first = [graded.command(k * 1e-3, x0) for k in range(3)]
    light.reset(x0, np.zeros(2))
    again = [light.command(k * 1e-3, x0) for k in range(3)]
    np.testing.assert_array_equal(first, again)


def test_a_graded_mpc_needs_a_plan_source_and_one_model(rabbit, levels, models):
    robust, light = levels
    with pytest.raises(SettingError, match="robust"):
        GradedMPC(light, robust)  # the robust level's cone must be the tighter
    plain = gaitstop.make_controller(rabbit, "mpc")
    with pytest.raises(SettingError, match="plan source"):
        GradedMPC(plain, light)
    assert isinstance(gaitstop.make_controller(rabbit, "mpc-oracle"), GradedMPC)
