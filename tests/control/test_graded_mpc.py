"""The graded MPC: the level and start plan its source chooses, each level its own MPC."""

import time

import numpy as np
import pytest

import gaitstop
from gaitstop.control.graded_mpc import (
    LIGHT,
    LIGHT_UNCERTAINTY,
    ROBUST,
    GradedMPC,
    SelfGradedMPC,
    light_settings,
)
from gaitstop.control.mpc import MPCController, MPCSettings
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError
from gaitstop.model.actuator import default_actuators
from gaitstop.sweep.states import post_impact_state


class Levels:
    """A level source with a fixed answer."""

    def __init__(self, level, plan):
        self.answer, self.asked = (level, plan), []

    def level(self, x0):
        self.asked.append(np.array(x0))
        return self.answer


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


@pytest.fixture(scope="module")
def levels(rabbit):
    """A robust and a light MPC of RABBIT."""
    actuators = default_actuators(rabbit)
    settings = MPCSettings.for_robot(rabbit, actuators.bandwidth)
    robust = MPCController(rabbit, actuators, 1e-3, settings)
    return robust, MPCController(rabbit, actuators, 1e-3, light_settings(settings))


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
    tighter = light_settings(robust.settings, (0.5, 0.5))  # never above the robust's own
    assert tighter.mass_uncertainty == robust.settings.mass_uncertainty
    assert tighter.friction_uncertainty == robust.settings.friction_uncertainty


def test_a_run_takes_the_level_and_start_plan_its_source_chooses(rabbit, levels):
    robust, light = levels
    x0 = post_impact_state(rabbit, 0.25, 0)
    plan = holding_plan(rabbit)
    for level, start in ((ROBUST, plan), (LIGHT, plan), (LIGHT, None), (ROBUST, None)):
        source = Levels(level, start)
        graded = GradedMPC(robust, light, source)
        graded.reset(x0, np.zeros(2))
        np.testing.assert_array_equal(source.asked[0], x0)
        assert graded.level == level and graded.start_plan is start
        assert graded.active is (robust if level == ROBUST else light)
        assert graded.log is graded.active.log and graded.mode == graded.active.mode
    with pytest.raises(SettingError, match="level"):
        GradedMPC(robust, light, Levels("medium", None)).reset(x0, np.zeros(2))


def test_the_graded_commands_are_the_running_levels_own(rabbit, levels):
    """The same run, graded at the light level and by the light MPC alone, commands alike."""
    robust, light = levels
    graded = GradedMPC(robust, light, Levels(LIGHT, None))
    x0 = post_impact_state(rabbit, 0.25, 0)
    graded.reset(x0, np.zeros(2))
    first = [graded.command(k * 1e-3, x0) for k in range(3)]
    light.reset(x0, np.zeros(2))
    again = [light.command(k * 1e-3, x0) for k in range(3)]
    np.testing.assert_array_equal(first, again)


def test_a_graded_mpc_needs_the_tighter_cone_robust_one_model_and_no_own_library(
    rabbit, levels, models
):
    robust, light = levels
    source = Levels(ROBUST, None)
    with pytest.raises(SettingError, match="robust"):
        GradedMPC(light, robust, source)  # the robust level's cone must be the tighter
    with pytest.raises(SettingError, match="model"):
        GradedMPC(gaitstop.make_controller(models["acrobot"], "mpc"), light, source)
    library_backed = gaitstop.make_controller(rabbit, "mpc")
    library_backed.library = Levels(ROBUST, None)  # any plan source of its own
    with pytest.raises(SettingError, match="library"):
        GradedMPC(library_backed, light, source)
    assert isinstance(gaitstop.make_controller(rabbit, "mpc-oracle"), GradedMPC)


def _run(controller, x0, steps: int) -> list:
    return [controller.command(k * 1e-3, x0) for k in range(steps)]


def test_the_self_graded_mpc_commands_as_the_robust_mpc_and_its_shadow_follows(rabbit, levels):
    robust, light = levels
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.5, 0)
    graded.reset(x0, np.zeros(2))
    commands = []
    for k in range(6):
        commands.append(graded.command(k * 1e-3, x0))
        np.testing.assert_array_equal(light.torque, robust.torque)
    assert graded.level == ROBUST and graded.switch_time is None
    robust.reset(x0, np.zeros(2))
    np.testing.assert_array_equal(commands, _run(robust, x0, 6))


def _falling(rabbit, node: int) -> np.ndarray:
    """Plan configurations with the hip past its range from ``node`` on."""
    configurations = np.tile(rabbit.equilibrium[: rabbit.n_links], (30, 1))
    configurations[node:, -1] = np.pi + 0.05
    return configurations


def _plans_show(graded, configurations) -> None:
    """Make the robust planner appraise each new plan as if its configurations were
    ``configurations(node times)``."""
    graded.robust.appraise = lambda _, times: graded.falls.first_fall(configurations(times))


def test_the_light_level_takes_over_once_the_robust_plans_fall_is_approaching(
    rabbit, levels, monkeypatch
):
    robust, light = levels
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.5, 0)
    upright = np.tile(rabbit.equilibrium[: rabbit.n_links], (30, 1))
    startup, span = robust.settings.startup_iterations, graded.evidence.span
    steps = startup + round(span / 1e-3) + 10

    def fixed(times):  # a fall at t = 0.4 s, whenever the plan is made
        return _falling(rabbit, int(np.searchsorted(times[1:], 0.4)))

    def ahead(times=None):  # a fall four nodes ahead of every plan: it recedes with the horizon
        return _falling(rabbit, 4)

    def standing(times=None):
        return upright

    cases = {  # (the robust plan's, the light plan's) configurations: the level at the end
        "a fall fixed in time": ((fixed, standing), LIGHT),
        "both fall": ((fixed, ahead), LIGHT),
        "a fall receding with the horizon": ((ahead, standing), ROBUST),
        "neither": ((standing, standing), ROBUST),
        "the light falls": ((standing, ahead), ROBUST),
    }
    for (robust_plan, light_plan), level in cases.values():
        _plans_show(graded, robust_plan)
        monkeypatch.setattr(light, "planned_configurations", light_plan)
        graded.reset(x0, np.zeros(2))
        _run(graded, x0, startup + round(span / 1e-3) - 5)
        assert graded.level == ROBUST  # neither the startup's plans nor a shorter span decide
        for k in range(startup + round(span / 1e-3) - 5, steps):
            graded.command(k * 1e-3, x0)
        assert graded.level == level and graded.active is (robust if level == ROBUST else light)
        switches = [s for s in graded.log.switches if s.reason.startswith("level")]
        assert len(switches) == (level == LIGHT)
        if level == LIGHT:
            assert "joint limit" in switches[0].reason and "hip" in switches[0].reason
            assert "not receding" in switches[0].reason
            (at, interval), cause, _ = graded.predicted_fall()
            assert cause == "joint limit" and at >= 0.4 > at - interval - 1e-9
            assert graded.switch_time == switches[0].time
            assert graded.switch_time - graded.evidence.streak_start >= span
            assert graded.log is light.log is robust.log  # one record of the run
    graded.reset(x0, np.zeros(2))
    assert graded.level == ROBUST and graded.active is robust and graded.switch_time is None
    assert graded.evidence.streak_start is None


def test_mpc_graded_is_the_self_graded_mpc(rabbit):
    graded = gaitstop.make_controller(rabbit, "mpc-graded")
    assert isinstance(graded, SelfGradedMPC)
    assert graded.light.margins.friction_coefficient > graded.robust.margins.friction_coefficient


def test_after_the_startup_no_period_computes_both_levels_replans(rabbit, levels):
    robust, light = levels
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.5, 0)
    graded.reset(x0, np.zeros(2))
    startup, replans = robust.settings.startup_iterations, []
    for k in range(startup + 30):
        before = (robust.plan, light.plan)
        graded.command(k * 1e-3, x0)
        replans.append((robust.plan is not before[0], light.plan is not before[1]))
    assert graded.level == ROBUST
    assert all(both == (True, True) for both in replans[:startup])
    after = replans[startup:]
    assert not any(r and s for r, s in after)
    period = round(robust.settings.replan_period / 1e-3)
    shadow = [k for k, (_, s) in enumerate(after) if s]
    assert len(shadow) >= len(after) // (period + 1) and max(np.diff(shadow)) <= period + 1


def test_the_robust_level_is_kept_a_horizon_after_its_plan_last_showed_a_fall(
    rabbit, levels, monkeypatch
):
    robust, light = levels
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.5, 0)
    both_fall = (_falling(rabbit, 4), _falling(rabbit, 20))  # a fall, but no light escape
    _plans_show(graded, lambda _: both_fall[0])
    monkeypatch.setattr(light, "planned_configurations", lambda: both_fall[1])
    graded.reset(x0, np.zeros(2))
    horizon = round(graded.horizon / 1e-3)
    for k in range(40):
        graded.command(k * 1e-3, x0)
    upright = np.tile(rabbit.equilibrium[: rabbit.n_links], (30, 1))
    _plans_show(graded, lambda _: upright)
    for k in range(40, 40 + horizon + 5):
        graded.command(k * 1e-3, x0)
    assert graded.level == ROBUST
    assert graded.decision_time == pytest.approx((39 + horizon) * 1e-3, abs=3.5e-3)
    shadowed = light.plan
    for k in range(45 + horizon, 50 + horizon):
        graded.command(k * 1e-3, x0)
    assert light.plan is shadowed  # the shadow has stopped planning


def test_the_shadows_simulated_planning_is_the_planners_time_not_the_loops(rabbit):
    actuators = default_actuators(rabbit)
    settings = MPCSettings.for_robot(rabbit, actuators.bandwidth, planning="simulated")
    robust = MPCController(rabbit, actuators, 1e-3, settings)
    light = MPCController(rabbit, actuators, 1e-3, light_settings(settings))
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.5, 0)
    graded.reset(x0, np.zeros(2))
    graded.command(0.0, x0)  # the startup: both levels plan in every period
    assert robust.planner_time > 0.0 and light.planner_time > 0.0
    assert graded.planner_time == robust.planner_time + light.planner_time


def test_the_robust_planner_checks_each_plan_for_falls_as_it_makes_it(rabbit, levels):
    """Each robust plan carries its own fall check (the shadow's none), and in a simulated
    planner the check's time is the replan's: the plan waits for it."""
    robust, light = levels
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.25, 1)  # a state whose robust plans show a fall
    graded.reset(x0, np.zeros(2))
    appraised = []
    for k in range(80):
        graded.command(k * 1e-3, x0)
        plan = robust.plan
        assert plan.appraisal == graded.falls.first_fall(robust.planned_configurations())
        appraised.append(plan.appraisal is not None)
        assert light.plan is None or light.plan.appraisal is None
    assert any(appraised)

    actuators = default_actuators(rabbit)
    settings = MPCSettings.for_robot(rabbit, actuators.bandwidth, planning="simulated")
    robust = MPCController(rabbit, actuators, 1e-3, settings)
    graded = SelfGradedMPC(robust, MPCController(rabbit, actuators, 1e-3, light_settings(settings)))
    check = robust.appraise

    def slow_check(configurations, times):
        time.sleep(3e-3)
        return check(configurations, times)

    robust.appraise = slow_check
    graded.reset(x0, np.zeros(2))
    graded.command(0.0, x0)
    assert robust.planner_time >= 3e-3
    for k in range(1, 4):  # its replan took more than three periods: no plan yet
        graded.command(k * 1e-3, x0)
        assert robust.plan is None


def _diverging(z, reference, parameters, iterations=None):
    """What an MPC's iterations return when they diverge: the reference, cost ∞."""
    return (*reference, np.inf)


def test_a_robust_plan_that_diverged_hands_command_to_a_finite_light_plan(
    rabbit, levels, monkeypatch
):
    robust, light = levels
    graded = SelfGradedMPC(robust, light)
    x0 = post_impact_state(rabbit, 0.5, 0)
    graded.reset(x0, np.zeros(2))
    graded.command(0.0, x0)
    assert np.isfinite(robust.plan.cost) and np.isfinite(light.plan.cost)
    assert robust.plan.cost == robust.log.ddp_activations[-1].cost
    assert graded.level == ROBUST

    monkeypatch.setattr(robust, "_improve", _diverging)
    graded.reset(x0, np.zeros(2))
    graded.command(0.0, x0)
    assert robust.plan.cost == np.inf and np.isfinite(light.plan.cost)
    assert graded.level == LIGHT and graded.active is light and graded.switch_time == 0.0
    (switch,) = [s for s in graded.log.switches if s.reason.startswith("level")]
    assert "diverged" in switch.reason
    diverged, light_plans = robust.plan, {id(light.plan)}
    for k in range(1, 6):  # the light level plans and commands; the robust one is idle
        graded.command(k * 1e-3, x0)
        light_plans.add(id(light.plan))
    assert robust.plan is diverged and len(light_plans) > 1
    assert graded.log is light.log is robust.log

    monkeypatch.setattr(light, "_improve", _diverging)  # no finite plan at either level
    graded.reset(x0, np.zeros(2))
    for k in range(5):
        graded.command(k * 1e-3, x0)
    assert graded.level == ROBUST and graded.switch_time is None
