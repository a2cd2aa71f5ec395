"""The recoverability oracle: verdicts, verified plans, and tracking them in the pinned plant."""

from __future__ import annotations

import numpy as np
import pytest

import gaitstop
from gaitstop.control.balancing import BalancingController
from gaitstop.errors import SettingError, StateError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.oracle import (
    OracleController,
    OracleSettings,
    PlanTracker,
    RecoverabilityOracle,
    recoverability,
)
from gaitstop.oracle.tracking import augmented_jacobian, discrete_linearisation
from gaitstop.protocols import Controller
from helpers import assert_jacobian_matches

# post_impact_state(rabbit, 0.25, 0) of the committed sweep:
# gaitstop.stabilize(rabbit, x0, controller="switching", duration=3) falls. (The state
# used before, a draw from the post-impact box, was "recovered" only by turning the hip
# 6.8 rad, the torso through the legs; within the joints' ranges no start finds a plan.)
DROPPED = np.array([1.37847043, 0.51943924, 0.13821379, 0.25, -0.25, 0.25])
# Draw 5 of np.random.default_rng(7) from the post-impact box (q0 ∈ [1.3, 1.7],
# q1 ∈ [−0.2, 0.6], q2 ∈ [−0.8, 0.3]) with velocities ±3 rad/s:
# the first with U(x) = ∅.
BLOCKED = np.array([1.3175768, -0.17145578, -0.2336223, 3.0, 3.0, -3.0])


@pytest.fixture(scope="module")
def rabbit():
    return gaitstop.load_biped("rabbit")


@pytest.fixture(scope="module")
def balancing(rabbit):
    return BalancingController(rabbit)


@pytest.fixture(scope="module")
def dropped_verdict(rabbit):
    return recoverability(rabbit, DROPPED)


def test_the_switching_controller_drops_the_test_state(rabbit, balancing):
    result = gaitstop.stabilize(
        rabbit, DROPPED, controller="switching", duration=3, balancing=balancing
    )
    assert result.outcome == "fell"


def test_a_dropped_state_has_a_verified_plan(rabbit, dropped_verdict):
    verdict = dropped_verdict
    assert verdict.recoverable and verdict.reason == "found" and not verdict.thorough
    assert verdict.starts[-1].outcome == "found"
    plan = verdict.plan
    factor = OracleSettings().starts[verdict.starts_tried - 1][0]  # the start that verified
    assert plan.period == 1e-3 and plan.horizon_time == pytest.approx(3.0 * factor)
    lowest = min(rabbit.joint_heights(x[: rabbit.n_links])[1:].min() for x in plan.states)
    assert lowest >= -1e-6  # the planned motion keeps every joint above the ground
    np.testing.assert_allclose(plan.states[0], DROPPED)
    np.testing.assert_allclose(plan.torques[0], 0.0)
    np.testing.assert_allclose(plan.states[-1], rabbit.equilibrium, atol=1e-6)
    np.testing.assert_allclose(plan.torques[-1], rabbit.equilibrium_input, atol=1e-6)
    assert np.all(np.abs(plan.commands) <= rabbit.torque_limits + 1e-9)
    for x, torque, force in zip(plan.states[::50], plan.torques[::50], plan.grf[::50]):
        np.testing.assert_allclose(rabbit.grf(x, torque), force, atol=1e-9)
    # The verifying closed-loop run settled before the plan's horizon ended.
    assert 0.0 < verdict.settling_time < plan.horizon_time


def test_the_plan_interpolant_is_consistent_with_its_rates(rabbit, dropped_verdict):
    # The cubic Hermite samples: their finite-difference slope of q is the sampled q̇
    # (to the collocation error, largest on the long last intervals), and the sampled
    # τ follows the actuator filter τ̇ = a (u − τ) of the commands.
    plan, n = dropped_verdict.plan, rabbit.n_links
    slope = np.diff(plan.states[:, :n], axis=0) / plan.period
    middle = 0.5 * (plan.states[1:, n:] + plan.states[:-1, n:])
    assert np.max(np.abs(slope - middle)) < 0.1 and np.median(np.abs(slope - middle)) < 5e-3
    torque_slope = np.diff(plan.torques, axis=0) / plan.period
    filtered = 30.0 * (plan.commands[:-1] - 0.5 * (plan.torques[1:] + plan.torques[:-1]))
    assert np.median(np.abs(torque_slope - filtered)) < 1.0


def test_tracking_the_plan_converges_inside_the_cone(rabbit, balancing, dropped_verdict):
    tracker = PlanTracker(rabbit, dropped_verdict.plan, balancing=balancing)
    result = gaitstop.simulate(rabbit, tracker, DROPPED, duration=4.0, stop_on_convergence=True)
    assert result.outcome == "converged"
    assert np.linalg.norm(result.x[-1] - rabbit.equilibrium) < 1e-2
    assert result.t[-1] == pytest.approx(dropped_verdict.settling_time)
    assert np.all(result.cone_margin >= 0.0)
    assert tracker.log.activations["plan"] == 1


def test_a_failed_search_says_what_each_start_did(rabbit):
    settings = OracleSettings(
        max_iterations=2, starts=((1.0, "braking"), (1.0, "linear")), escalation=()
    )
    verdict = recoverability(rabbit, DROPPED, settings=settings)
    assert not verdict.recoverable and verdict.plan is None and verdict.starts_tried == 2
    assert verdict.status == "unknown"  # a search that finds nothing proves nothing
    assert [start.status for start in verdict.starts] == ["Maximum_Iterations_Exceeded"] * 2
    assert verdict.reason == "no plan found in 2 starts (iteration limit, iteration limit)"
    assert np.isnan(verdict.cost) and np.isnan(verdict.settling_time)


def test_a_blocked_state_is_not_recoverable(rabbit, balancing):
    assert gaitstop.is_blocked(rabbit, BLOCKED)
    verdict = recoverability(rabbit, BLOCKED)
    assert not verdict.recoverable and verdict.plan is None
    assert verdict.reason == "blocked at start" and verdict.starts_tried == 0
    assert verdict.status == "unrecoverable"  # proved: no admissible torque at t = 0
    controller = OracleController(rabbit, balancing=balancing)
    controller.reset(BLOCKED, np.zeros(2))
    assert controller.verdict.reason == "blocked at start"
    assert controller.mode == "K_B"
    assert "no plan found" in controller.log.switches[0].reason


def test_a_grf_outside_the_cone_at_start_is_not_recoverable(rabbit):
    torque0 = np.array([200.0, 200.0])
    assert not rabbit.friction_cone.contains(rabbit.grf(rabbit.equilibrium, torque0))
    verdict = recoverability(rabbit, rabbit.equilibrium, torque0)
    assert not verdict.recoverable and verdict.reason == "GRF outside the cone at start"
    assert verdict.status == "unrecoverable"


def test_trackers_honour_the_controller_protocol(rabbit, balancing):
    assert isinstance(PlanTracker(rabbit, None, balancing=balancing), Controller)
    assert isinstance(OracleController(rabbit, balancing=balancing), Controller)


@pytest.mark.parametrize("name", ["acrobot", "rabbit", "chain4"])
def test_augmented_jacobian_matches_finite_differences(name):
    biped = gaitstop.load_biped(name)
    actuators = ActuatorModel(30.0, biped.torque_limits)
    rng = np.random.default_rng(3)
    n, m = biped.n_links, biped.n_inputs
    x = biped.equilibrium + np.r_[0.3 * rng.standard_normal(n), rng.standard_normal(n)]
    torque, command = 20.0 * rng.standard_normal(m), 20.0 * rng.standard_normal(m)
    z = np.r_[x, torque]

    def field(point, u=command):
        return np.r_[biped.dynamics(point[: 2 * n], point[2 * n :]), 30.0 * (u - point[2 * n :])]

    state, control = augmented_jacobian(biped, actuators, x, torque)
    assert_jacobian_matches(field, state, z)
    assert_jacobian_matches(lambda u: field(z, u), control, command)

    period = 1e-3

    def one_period(point, u=command):
        for _ in range(10):
            point = point + period / 10 * field(point, u)
        return point

    A, B = discrete_linearisation(biped, actuators, x, torque, period)
    assert_jacobian_matches(one_period, A, z, tolerance=1e-3)
    assert_jacobian_matches(lambda u: one_period(z, u), B, command, tolerance=1e-3)


def test_bad_settings_and_states_raise_typed_errors(rabbit):
    with pytest.raises(SettingError):
        OracleSettings(intervals=1)
    with pytest.raises(SettingError):
        OracleSettings(starts=((1.0, "random"),))
    with pytest.raises(SettingError):
        OracleSettings(margin=-1.0)
    with pytest.raises(SettingError):
        OracleSettings(hessian="bfgs")
    with pytest.raises(SettingError):
        OracleSettings(settle_rate=-1.0)
    with pytest.raises(StateError):
        recoverability(rabbit, np.zeros(5))


def test_a_plan_outside_between_nodes_or_slipping_is_solved_again_with_a_wider_margin(
    rabbit, monkeypatch
):
    """The sampled plan's GRF is checked first: outside the cone, the margin widens untracked;
    a slip of the tracking retries the same start, warm-started, at the next margin too, until
    a solve gives no plan; each wider margin keeps the plan's GRF further inside."""
    from gaitstop.oracle.collocation import BETWEEN_NODES, RecoverabilityOracle

    settings = OracleSettings(starts=((1.0, "braking"),), retry_factors=(3.0, 8.0), escalation=())
    oracle = RecoverabilityOracle(rabbit, settings)
    checked, tracked = [], []
    sampled_violation = oracle._violation

    def first_outside(plan):
        checked.append(plan)
        return 1.0 if len(checked) == 1 else sampled_violation(plan)

    def slipping(plan, x0, torque0):
        tracked.append(plan)
        return "tracking fell (slip)", np.nan

    monkeypatch.setattr(oracle, "_violation", first_outside)
    monkeypatch.setattr(oracle, "_track", slipping)
    verdict = oracle.verdict(DROPPED)
    assert verdict.status == "unknown" and verdict.starts_tried == 1
    margins = [report.margin for report in verdict.starts]
    assert margins == [5.0, 15.0, 40.0][: len(margins)] and len(checked) >= 2
    assert all(report.clearance_margin == 0.01 for report in verdict.starts)
    outcomes = [report.outcome for report in verdict.starts]
    assert outcomes[0] == BETWEEN_NODES and not any(plan is checked[0] for plan in tracked)
    assert all(outcome in ("tracking fell (slip)", BETWEEN_NODES) for outcome in outcomes[:-1])
    assert outcomes.count("tracking fell (slip)") == len(tracked)
    G, h = rabbit.friction_cone.inequalities()
    slack = [np.min((h - plan.grf @ G.T) / np.linalg.norm(G, axis=1)) for plan in checked]
    assert all(wider > narrower for narrower, wider in zip(slack, slack[1:]))


def test_a_retry_widens_the_margin_of_the_boundary_crossed():
    """A ground strike widens the clearance margin, anything else the cone's, each through
    the retry factors in turn; a zero margin, or one at its last factor, is not retried."""
    from gaitstop.oracle.collocation import BETWEEN_NODES, GROUND_STRIKE

    settings = OracleSettings(margin=5.0, clearance_margin=0.01, retry_factors=(3.0, 8.0))
    levels, margins = (0, 0), []
    for outcome in ("tracking fell (slip)", GROUND_STRIKE, BETWEEN_NODES, GROUND_STRIKE):
        margins.append(settings.retry_margins(levels))
        levels = settings.widened(levels, outcome)
    np.testing.assert_allclose(margins, [(5, 0.01), (15, 0.01), (15, 0.03), (40, 0.03)])
    assert levels == (2, 2) and settings.widened(levels, GROUND_STRIKE) is None
    assert settings.widened(levels, "tracking fell (overload)") is None
    assert OracleSettings(margin=0.0).widened((0, 0), "tracking fell (slip)") is None
    assert OracleSettings(clearance_margin=0.0).widened((0, 0), GROUND_STRIKE) is None
    with pytest.raises(SettingError, match="clearance_margin"):
        OracleSettings(clearance_margin=-0.01)
    with pytest.raises(SettingError, match="retry_factors"):
        OracleSettings(retry_factors=(0.5,))
    with pytest.raises(SettingError, match="retry_factors"):
        OracleSettings(retry_factors=(np.inf,))


def test_the_cone_margin_is_5_newtons_or_a_share_of_a_light_robots_weight(rabbit):
    """RABBIT (313.6 N) keeps 5 N; the 0.6 kg double pendulum (5.9 N at μ 0.6) 1.6% of its
    weight: x*'s GRF is 3.0 N from the cone's faces, so 5 N would leave it no plan at all."""
    from gaitstop.model.example_robots import load_example_robot
    from gaitstop.oracle import RecoverabilityOracle

    with pytest.warns(UserWarning, match="empty range"):
        pendulum = load_example_robot("double_pendulum")
    weight = pendulum.total_mass * pendulum.gravity
    assert OracleSettings().cone_margin(rabbit) == 5.0
    assert OracleSettings().cone_margin(pendulum) == pytest.approx(0.016 * weight)
    assert OracleSettings(margin=2.0).cone_margin(pendulum) == 2.0
    with pytest.raises(SettingError, match="margin = '5': a real number or None"):
        OracleSettings(margin="5")
    assert RecoverabilityOracle(rabbit).settings.margin == 5.0
    assert RecoverabilityOracle(pendulum).settings.margin == pytest.approx(0.016 * weight)
    mu = pendulum.friction_cone.mu
    to_the_faces = mu * weight / np.hypot(1.0, mu)
    assert OracleSettings().cone_margin(pendulum) < to_the_faces < 5.0


def test_a_found_plan_keeps_the_cone_at_every_control_period(rabbit, dropped_verdict):
    from gaitstop.oracle.collocation import oracle_for

    assert oracle_for(rabbit)._violation(dropped_verdict.plan) <= 0.0
    assert dropped_verdict.plan.grf[:, 1].max() <= rabbit.friction_cone.f_max


def test_the_homotopy_solves_each_loosened_cone_before_the_tight_one(rabbit):
    from gaitstop.oracle.collocation import LOOSENED

    settings = OracleSettings(
        max_iterations=3, starts=((1.0, "braking"),), homotopy=(-0.5, 0.0), escalation=()
    )
    verdict = recoverability(rabbit, DROPPED, settings=settings)
    weight = rabbit.total_mass * rabbit.gravity
    outcomes = [report.outcome for report in verdict.starts]
    assert outcomes[:2] == [LOOSENED, LOOSENED] and LOOSENED not in outcomes[2:]
    assert [report.margin for report in verdict.starts][:3] == [-0.5 * weight, 0.0, 5.0]
    assert "loosened" not in verdict.reason


def test_a_search_that_finds_nothing_escalates_to_the_thorough_one(rabbit):
    """The second search's starts follow the first's; its settings keep the cone's."""
    settings = OracleSettings(
        max_iterations=2,
        starts=((1.0, "braking"),),
        margin=7.0,
        escalation=(("max_iterations", 3), ("starts", ((1.0, "linear"), (1.2, "linear")))),
    )
    thorough = settings.escalated()
    assert thorough.margin == 7.0 and thorough.max_iterations == 3 and thorough.escalation == ()
    verdict = recoverability(rabbit, DROPPED, settings=settings)
    assert verdict.starts_tried == 3 and verdict.status == "unknown"
    assert [report.guess for report in verdict.starts if report.margin == 7.0] == [
        "braking",
        "linear",
        "linear",
    ]
    assert verdict.reason.startswith("no plan found in 3 starts")
    assert OracleSettings(escalation=()).escalated() is None


@pytest.mark.parametrize(
    "bad",
    [
        {"homotopy": (0.1,)},
        {"homotopy": (np.nan,)},
        {"escalation": (("speed", 1.0),)},
        {"escalation": (("escalation", ()),)},
        {"escalation": (("intervals", 1),)},
    ],
)
def test_bad_homotopy_and_escalation_settings_are_typed_errors(bad):
    with pytest.raises(SettingError):
        OracleSettings(**bad)


def test_a_models_oracles_live_and_die_with_it():
    """Built oracles are kept on the model (reused), never beyond it, and not pickled."""
    import gc
    import pickle
    import weakref

    from gaitstop.oracle.collocation import oracle_for

    biped = gaitstop.load_biped("acrobot")
    oracle = oracle_for(biped)
    assert (
        oracle_for(biped) is oracle and oracle_for(biped, OracleSettings(margin=9.0)) is not oracle
    )
    assert pickle.loads(pickle.dumps(biped)).cache == {}
    gone = weakref.ref(biped)
    del biped, oracle
    gc.collect()
    assert gone() is None


def test_the_oracles_plans_keep_every_joint_in_its_urdf_range(rabbit, dropped_verdict):
    """Both transcriptions bound the angles at every node (the hip's and the knee's ±π: past
    them a link passes through its neighbour), inside by ``range_margin`` if asked, and the
    verified plan keeps them."""
    from gaitstop.model.joint_limits import angle_bounds, joint_ranges, limit_violation

    lower, upper = angle_bounds(rabbit)
    n = rabbit.n_links
    quarter = 0.25 * (upper - lower)  # a margin is at most a quarter of the range
    for transcription, margin in (("hermite-simpson", 0.0), ("multiple-shooting", 0.0)) + (
        ("hermite-simpson", 0.1),
        ("multiple-shooting", 10.0),
    ):
        settings = OracleSettings(
            transcription=transcription, shooting_intervals=20, range_margin=margin, compiled=False
        )
        oracle = RecoverabilityOracle(rabbit, settings)
        bounds = oracle._problem().bounds
        nodes = 20 if transcription == "multiple-shooting" else 2 * oracle.settings.intervals
        size = nodes * (2 * n + n - 1)  # the node states z = (q, q̇, τ) lead the variables
        inside = np.minimum(margin, quarter)
        for bound, expected in ((bounds["lbx"], lower + inside), (bounds["ubx"], upper - inside)):
            angles = bound[:size].reshape(nodes, -1)[:, :n]
            np.testing.assert_array_equal(angles, np.tile(expected, (nodes, 1)))
    ranges = joint_ranges(rabbit)
    assert all(limit_violation(ranges, x[:n]) is None for x in dropped_verdict.plan.states)


def test_a_range_margin_never_bounds_the_angles_off_upright(rabbit, monkeypatch):
    """The last node must reach x*: a range whose end lies within the margin of x*'s angle
    is tightened only up to that angle."""
    from gaitstop.oracle import shooting

    n = rabbit.n_links
    upright = rabbit.equilibrium[:n]
    near = (upright - 0.005, upright + 1.0)  # the lower ends 5 mrad below upright
    monkeypatch.setattr(shooting, "angle_bounds", lambda biped: near)
    lower, upper, _ = shooting.scaled_bounds(rabbit, range_margin=0.05)
    np.testing.assert_allclose(lower[:n], upright)
    np.testing.assert_allclose(upper[:n], upright + 1.0 - 0.05)


def test_a_plans_nodes_keep_the_clearance_margin_above_the_ground_clearance(rabbit):
    """Every joint and the tip stay ``ground_clearance + clearance_margin`` of the upright
    height above the floor at every node after the first (the retries' wider margin too)."""
    import casadi as ca

    from gaitstop.model.ground_clearance import clearance_expressions

    settings = OracleSettings(ground_clearance=0.01, clearance_margin=0.02, escalation=())
    oracle = RecoverabilityOracle(rabbit, settings)
    q = ca.SX.sym("q", rabbit.n_links)
    heights = ca.Function("heights", [q], [clearance_expressions(rabbit, q)])
    z0 = np.r_[DROPPED, np.zeros(rabbit.n_inputs)]
    guess = oracle._guess(z0, 3.0, "braking")
    for clearance_margin in (0.02, 0.06):
        solution = oracle._solve(z0, 3.0, guess, 5.0, clearance_margin)
        assert solution.success
        lowest = min(float(np.min(heights(node[: rabbit.n_links]))) for node in solution.nodes[1:])
        assert lowest >= 0.01 + clearance_margin - 1e-6
