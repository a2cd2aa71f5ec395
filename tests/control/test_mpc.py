"""The MPC: cone margins, the safety filter (Nagumo), settings, and recoveries."""

import numpy as np
import pytest

import gaitstop
from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc import MPCController, MPCSettings, planner_grid
from gaitstop.control.safety_filter import SafetyFilter
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel, default_actuators
from gaitstop.oracle import recoverability
from gaitstop.sim.plant import PinnedFootPlant
from gaitstop.sim.result import FALL_CAUSES
from gaitstop.sweep.states import post_impact_state


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


@pytest.fixture(scope="module")
def mpc(rabbit):
    return gaitstop.make_controller(rabbit, "mpc")


def test_margins_grow_with_the_uncertainty(rabbit):
    none = uncertainty_margins(rabbit, mass_uncertainty=0.0, friction_uncertainty=0.0)
    assert none.friction_coefficient == rabbit.friction_cone.mu and none.normal_floor == 0.0
    small = uncertainty_margins(rabbit, mass_uncertainty=0.05)
    large = uncertainty_margins(rabbit, mass_uncertainty=0.2)
    assert 0.0 < large.friction_coefficient < small.friction_coefficient < rabbit.friction_cone.mu
    assert 0.0 < small.normal_floor < large.normal_floor
    # A 10 % error moves F_N by about 10 % of the weight.
    nominal = uncertainty_margins(rabbit)
    weight = rabbit.total_mass * rabbit.gravity
    assert 0.05 * weight < nominal.normal_floor < 0.2 * weight
    with pytest.raises(SettingError, match="friction_uncertainty"):
        uncertainty_margins(rabbit, friction_uncertainty=rabbit.friction_cone.mu)
    with pytest.raises(SettingError, match="mass_uncertainty"):
        uncertainty_margins(rabbit, mass_uncertainty=-0.1)


def test_safety_filter_keeps_the_next_grf_inside_whenever_it_can(rabbit):
    actuators = default_actuators(rabbit)
    margins = uncertainty_margins(rabbit)
    G, h = margins.inequalities(rabbit.friction_cone)
    safety = SafetyFilter(rabbit, actuators, 1e-3, (G, h))
    plant = PinnedFootPlant(rabbit, actuators)
    rng = np.random.default_rng(11)
    solved = 0
    for index in range(150):
        x = post_impact_state(rabbit, 0.5, index)
        torque = rng.uniform(-60.0, 60.0, 2)
        planned = rng.uniform(-150.0, 150.0, 2)
        result = safety.filter(x, torque, planned)
        assert np.all(np.abs(result.command) <= rabbit.torque_limits + 1e-9)
        if result.status == "inside":
            np.testing.assert_array_equal(result.command, planned)
            continue
        assert result.status == "solved" and result.changed
        if result.slack > 1e-6:
            continue
        solved += 1
        plant.reset(x, torque)
        measurement = plant.step(result.command, 1e-3)
        # Nagumo: the GRF one period later is inside the tightened cone, up to
        # the one-step prediction's error.
        assert np.all(G @ measurement.grf <= h + 2.0)
    assert solved >= 5


def test_the_mpc_replans_every_period_at_the_start_then_every_third(rabbit, mpc):
    # Whether a given state is recovered is the sweeps' measure (sweep_rabbit.md),
    # not a test's: one closed-loop run flips with the CPU.
    x0 = post_impact_state(rabbit, 0.25, 0)
    result = gaitstop.simulate(rabbit, mpc, x0, duration=0.1)
    assert set(np.unique(result.mode)) <= {"MPC", "filter"}
    activations = result.log.ddp_activations
    assert all(a.iterations == mpc.settings.iterations for a in activations)
    startup = mpc.settings.startup_iterations
    # a replan every period at the start, then one per 3 ms
    np.testing.assert_allclose(np.diff([a.time for a in activations[:startup]]), 1e-3)
    later = len(activations) - startup
    assert later == pytest.approx((result.t[-1] - startup * 1e-3) / 0.003, abs=2)


def test_mpc_holds_the_equilibrium_without_moving(rabbit, mpc):
    result = gaitstop.simulate(rabbit, mpc, rabbit.equilibrium, duration=0.3)
    assert np.max(np.linalg.norm(result.x - rabbit.equilibrium, axis=1)) < 1e-6


@pytest.mark.parametrize(
    "name",
    ["acrobot", pytest.param("chain4", marks=pytest.mark.slow)],  # chain4's C compile: ~80 s
)
def test_mpc_recovers_other_robots_from_a_mild_push(models, name):
    model = models[name]
    x0 = gaitstop.scenario_state("mild", model)
    result = gaitstop.stabilize(model, x0, duration=6.0, stop_on_convergence=True)
    assert result.success, result.summary()


def test_mpc_settings_are_checked(rabbit):
    with pytest.raises(SettingError, match="intervals"):
        MPCSettings(intervals=(0.01, -0.01))
    with pytest.raises(SettingError, match="replan_period"):
        MPCSettings(replan_period=10.0)
    with pytest.raises(SettingError, match="startup_iterations"):
        MPCSettings(startup_iterations=0)
    with pytest.raises(SettingError, match="replan_period"):
        MPCController(rabbit, default_actuators(rabbit), 2e-3, MPCSettings())
    with pytest.raises(SettingError, match="actuator"):
        MPCController(rabbit, ActuatorModel(np.inf, rabbit.torque_limits), 1e-3)
    with pytest.raises(SettingError, match="SwitchingSettings"):
        gaitstop.stabilize(rabbit, rabbit.equilibrium, settings=gaitstop.SwitchingSettings())
    assert sum(planner_grid()) == pytest.approx(0.72)
    with pytest.raises(SettingError, match="barrier"):
        gaitstop.PlannerWeights(barrier=-1.0)
    with pytest.raises(SettingError, match="relaxation"):
        gaitstop.PlannerWeights(relaxation=0.0)
    with pytest.raises(SettingError, match="clearance_relaxation"):
        gaitstop.PlannerWeights(clearance_relaxation=-1.0)
    with pytest.raises(SettingError, match="clearance"):
        gaitstop.PlannerWeights(clearance=1.0)


@pytest.mark.parametrize(
    "perturbation",
    [
        {"mass_scale": 1.1, "inertia_scale": 1.1},
        {"friction_coefficient": 0.25},
        {"measurement_delay": 5},
    ],
)
def test_a_perturbed_recovery_changes_the_run_and_keeps_its_record_honest(
    rabbit, mpc, perturbation
):
    """Under each goal perturbation the run differs from the nominal one, and its record
    is consistent whatever the outcome (the rates are the sweeps' robustness stage):
    a success kept the GRF in the true cone at every instant, a fall names its cause
    and ends at the instant the contact state says so."""
    x0 = post_impact_state(rabbit, 0.25, 0)
    runs = {
        name: gaitstop.simulate(
            rabbit, mpc, x0, duration=1.0, perturbation=gaitstop.Perturbation(**settings)
        )
        for name, settings in (("nominal", {}), ("perturbed", perturbation))
    }
    nominal, perturbed = runs["nominal"], runs["perturbed"]
    steps = min(nominal.t.size, perturbed.t.size)
    moved = np.max(np.abs(nominal.x[:steps] - perturbed.x[:steps]))
    margin = np.max(np.abs(nominal.cone_margin[:steps] - perturbed.cone_margin[:steps]))
    assert max(moved, margin) > 1e-9  # a model error moves the robot, a friction error the cone
    for result in runs.values():
        assert result.outcome in {"converged", "fell", "diverged", "stalled", "timeout"}
        if result.success:
            assert np.all(result.cone_margin >= -1e-9)
            assert np.all(result.contact == "held")
        if result.outcome == "fell":
            assert result.fall_cause in FALL_CAUSES
            assert result.contact[-1] != "held" or result.fall_cause in {"toppled", "ground strike"}
        else:
            assert result.fall_cause is None


def test_a_plan_that_runs_away_never_reaches_the_robot(models):
    # From this chain4 state the start-up plans ran away (cost 1e33) and the
    # MPC once commanded NaN; it must start again from a fresh guess instead.
    chain4 = models["chain4"]
    x0 = post_impact_state(chain4, 0.5, 14)
    result = gaitstop.stabilize(chain4, x0, duration=0.4)
    assert result.outcome != "diverged"
    assert np.all(np.isfinite(result.command))


def test_the_planner_keeps_a_joint_inside_a_reachable_limit():
    """From the mild push RABBIT's knee bends to 0.09 rad; with the knee limited to 0.05 rad
    in its URDF the MPC recovers without reaching it. The URDF's ±π ranges are rows too."""
    import casadi as ca

    from gaitstop.control.mpc_problem import joint_limit_rows
    from gaitstop.model.catalogue import builtin_robot

    free = gaitstop.load_biped("rabbit")
    q = ca.SX.sym("q", 3)
    rows = ca.Function("rows", [q], [joint_limit_rows(free, q)])
    folded = np.array(rows([np.pi / 2, np.pi, -np.pi])).ravel()
    assert folded == pytest.approx([2 * np.pi, 0.0, 0.0, 2 * np.pi])
    text = builtin_robot("rabbit").urdf.read_text()
    limit = '<limit effort="200.0" lower="-3.141592653589793" upper="3.141592653589793"'
    assert text.count(limit) == 2
    limited = gaitstop.load_biped(
        text.replace(limit, limit.replace('upper="3.1', 'upper="0.05" x="'), 1)
    )
    assert limited.position_limits[0, 1] == 0.05
    x0 = gaitstop.scenario_state("mild", free)
    unconstrained = gaitstop.stabilize(free, x0, duration=1.5)
    assert np.max(unconstrained.x[:, 1]) > 0.08
    result = gaitstop.stabilize(limited, x0, duration=3.0)
    assert result.success
    assert np.max(result.x[:, 1]) < 0.05


def test_terminal_command_factor_is_checked_and_prices_the_terminal_lqr():
    from gaitstop.control.mpc_problem import standing_problem

    with pytest.raises(SettingError, match="terminal_command"):
        gaitstop.PlannerWeights(terminal_command=0.0)
    rabbit = gaitstop.load_biped("rabbit")
    actuators, margins = default_actuators(rabbit), uncertainty_margins(rabbit)
    away = np.concatenate([rabbit.equilibrium, rabbit.equilibrium_input])
    away[rabbit.n_links] = 1.0  # the pivot turning at 1 rad/s

    def terminal(factor):
        weights = gaitstop.PlannerWeights(terminal_command=factor)
        problem = standing_problem(rabbit, actuators, margins, 30, 0.04, weights)
        rest = np.concatenate([rabbit.equilibrium, rabbit.equilibrium_input])
        return float(problem.terminal_cost(away, 0.04)) - float(problem.terminal_cost(rest, 0.04))

    assert terminal(100.0) > 1.2 * terminal(1.0) > 0.0


def test_a_start_plan_replaces_the_straight_line_and_leads_the_recovery(rabbit):
    # The oracle finds a recovery from this state within the joints' ranges, and the MPC
    # started from it follows it to x*. (The state used before, (0.25, 2), had only a
    # plan that turned the hip more than π, the torso through the legs.)
    x0 = post_impact_state(rabbit, 0.25, 0)
    verdict = recoverability(rabbit, x0, np.zeros(rabbit.n_inputs))
    assert verdict.recoverable
    plan = verdict.plan
    mpc = gaitstop.make_controller(rabbit, "mpc")
    mpc.start_plan = plan
    mpc.reset(x0, np.zeros(rabbit.n_inputs))
    z = np.concatenate([x0, np.zeros(rabbit.n_inputs)])
    straight, (xs, us, _) = mpc._references(0.0, z)
    np.testing.assert_array_equal(straight[0], mpc._straight_line(z)[0])
    k = 10
    np.testing.assert_array_equal(xs[0], z)
    expected = [np.interp(mpc.offsets[k], plan.times, column) for column in plan.states.T]
    np.testing.assert_allclose(xs[k, : 2 * rabbit.n_links], expected)
    assert len(mpc._references(0.003, z)) == 1  # offered once
    # A start plan usable only after an asynchronous planner's compute time: before it the
    # MPC's own warm start alone, then the plan sampled from that time on, once.
    mpc.start_plan_time = 0.2
    mpc.reset(x0, np.zeros(rabbit.n_inputs))
    assert len(mpc._references(0.1, z)) == 1
    _, (late, _, _) = mpc._references(0.2, z)
    expected = [np.interp(0.2 + mpc.offsets[k], plan.times, column) for column in plan.states.T]
    np.testing.assert_allclose(late[k, : 2 * rabbit.n_links], expected)
    assert len(mpc._references(0.203, z)) == 1
    with pytest.raises(SettingError, match="start_plan_time"):
        MPCController(rabbit, mpc.actuators, 1e-3, start_plan_time=-1.0)
    result = gaitstop.stabilize(
        rabbit, x0, initial_torque=np.zeros(2), start_plan=plan, stop_on_convergence=True
    )
    assert result.success, result.summary()
    with pytest.raises(SettingError, match="start_plan"):
        gaitstop.stabilize(rabbit, x0, controller="switching", start_plan=plan)


def test_a_refined_plan_costs_no_more_and_leaves_the_run_as_it_was(rabbit):
    mpc = gaitstop.make_controller(rabbit, "mpc")
    with pytest.raises(SettingError, match="plan"):
        mpc.refined_plan(5)
    gaitstop.simulate(rabbit, mpc, post_impact_state(rabbit, 1.0, 5), duration=0.02)
    plan, regularisation = mpc.plan, mpc.schedule.value
    kept = (plan.xs.copy(), plan.us.copy())
    with pytest.raises(SettingError, match="iterations"):
        mpc.refined_plan(0)
    xs, us = mpc.refined_plan(30)
    assert mpc.plan is plan and mpc.schedule.value == regularisation
    np.testing.assert_array_equal(plan.xs, kept[0])
    np.testing.assert_array_equal(plan.us, kept[1])
    assert xs.shape == plan.xs.shape and us.shape == plan.us.shape
    np.testing.assert_array_equal(xs[0], plan.xs[0])

    def cost(states, commands):  # the problem's cost of a plan, its own nominal
        return mpc.solver.iterate(
            plan.xs[0], states, commands, None, 1e-6, mpc.parameters, multiple_shooting=True
        ).cost

    assert cost(xs, us) <= cost(plan.xs, plan.us) * (1 + 1e-12)


def test_a_plan_locates_one_time_as_it_locates_many(rabbit, mpc):
    x0 = post_impact_state(rabbit, 0.5, 0)
    mpc.reset(x0, np.zeros(2))
    mpc.command(0.0, x0)
    plan = mpc.plan
    times = np.r_[plan.times[0] - 1.0, plan.times, plan.times[:-1] + 1e-4, plan.times[-1] + 1.0]
    many_j, many_fraction = plan.locate(times)
    for t, j, fraction in zip(times, many_j, many_fraction):
        one_j, one_fraction = plan.locate_one(float(t))
        assert one_j == j and one_fraction == pytest.approx(fraction, abs=1e-12)


def test_the_actuators_advance_by_the_exact_blend_within_their_limits(rabbit):
    actuators = ActuatorModel(30.0, rabbit.torque_limits)
    assert actuators.blend(1e-3) == pytest.approx(1.0 - np.exp(-30.0 * 1e-3), rel=1e-14)
    command = np.array([1e4, -1e4])
    limits = rabbit.torque_limits
    np.testing.assert_array_equal(actuators.saturate(command), [limits[0], -limits[1]])
    inside = np.array([0.5, -0.25]) * limits
    np.testing.assert_array_equal(actuators.saturate(inside), inside)
    assert ActuatorModel(np.inf, rabbit.torque_limits).blend(1e-3) == 1.0
