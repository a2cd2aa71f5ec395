"""Gait termination: the stopping step (eq. 38), the too-late rule, terminate() on both plants,
a stop answered from the stop table."""

import numpy as np
import pytest

import gaitstop
from gaitstop.errors import RobotDescriptionError, SettingError, StepFailureError
from gaitstop.termination.stop_table import StopTable, orbit, stop_entry
from gaitstop.termination.stopping_impact import StoppingImpact
from gaitstop.termination.stopping_step import StoppingPlanner
from gaitstop.walking import HZDController, load_gait, load_walker, simulate_step
from helpers import REPOSITORY

URDF = REPOSITORY / "urdf"
SPEED = 0.6


@pytest.fixture(scope="module")
def walker():
    return load_walker("rabbit5")


@pytest.fixture(scope="module")
def planner(walker):
    return StoppingPlanner(walker, gaitstop.load_biped("rabbit5"))


@pytest.fixture(scope="module")
def walking_step(walker):
    gait = load_gait(SPEED)
    return gait, simulate_step(gait.controller(walker), gait.fixed_point)


def _stop_time(gait, step, fraction):
    """The time of phase fraction ``fraction`` in the walk's second step (every step is alike)."""
    n = gait.fixed_point.size // 2
    phases = np.array([gait.constraints.phase_fraction(x[:n]) for x in step.states])
    return step.duration + float(np.interp(fraction, phases, step.times))


def _state_at_phase(gait, step, fraction):
    n = gait.fixed_point.size // 2
    phases = np.array([gait.constraints.phase_fraction(x[:n]) for x in step.states])
    index = int(np.argmin(np.abs(phases - fraction)))
    return step.times[index], step.states[index]


def test_the_stopping_step_lands_the_swing_foot_at_the_stance_foot(walker, planner, walking_step):
    gait, step = walking_step
    _, x_c = _state_at_phase(gait, step, 0.2)
    plan = planner.plan(x_c, gait.constraints)
    assert plan.feasible, plan.status
    walking = gait.controller(walker)
    stopping = HZDController(walker, plan.constraints, gait.gains)
    # no jump at the stop command: outputs, their rates and the torque continue
    y, y_rate = plan.constraints.outputs(x_c)
    np.testing.assert_allclose(y, 0.0, atol=1e-12)
    np.testing.assert_allclose(y_rate, 0.0, atol=1e-10)
    np.testing.assert_allclose(stopping(x_c), walking(x_c), atol=0.5)
    result = simulate_step(stopping, x_c, impact_map=StoppingImpact(walker))
    x_minus = result.states[-1]
    # eq. 38: the swing foot at the stance foot, the legs' joints identical
    assert np.linalg.norm(walker.swing_foot_position(x_minus[:5])) < 1e-6
    assert planner.legs.mismatch(x_minus).max_angle < 1e-6
    assert walker.swing_foot_velocity(x_minus[:5], x_minus[5:])[1] < 0.0
    # eq. 9-10: the impulse strictly inside the cone, no rebound of the feet's contact
    mu = walker.friction_cone.mu
    touchdown = result.impact
    assert touchdown.is_admissible(mu)
    assert touchdown.distance_inside_cone(mu) > 0.0
    # single support inside the cone and the torques within limits all the way
    margins = [
        walker.friction_cone.margin(walker.grf(x, u)) for x, u in zip(result.states, result.torques)
    ]
    assert min(margins) > 0.0
    assert np.abs(result.torques).max() <= walker.torque_limits.max()
    # the optimiser's prediction of the hand-over is what the closed loop does
    handover = planner.legs.to_standing(touchdown.state)
    np.testing.assert_allclose(handover, plan.standing_state, atol=1e-3)


def test_a_stopping_step_is_refused_when_its_sampled_grf_leaves_the_cone(
    walker, planner, walking_step, monkeypatch
):
    """The plan keeps the cone at its Simpson points; its simulated step is checked at every
    sample, and one outside the walker's cone is refused with the amount."""
    from gaitstop.contact.friction_cone import FrictionCone
    from gaitstop.termination.stop_check import checked_stopping_step

    gait, step = walking_step
    _, x_c = _state_at_phase(gait, step, 0.2)
    plan = planner.plan(x_c, gait.constraints)
    stopping, reason = checked_stopping_step(walker, plan, gait.gains, x_c, 1e-3)
    assert reason is None
    forces = [walker.grf(x, u) for x, u in zip(stopping.states, stopping.torques)]
    assert min(walker.friction_cone.margin(f) for f in forces) > 0.0
    steepest = max(abs(f[0]) / f[1] for f in forces)
    tighter = FrictionCone(0.9 * steepest, walker.friction_cone.f_max)
    monkeypatch.setattr(walker, "friction_cone", tighter)
    _, reason = checked_stopping_step(walker, plan, gait.gains, x_c, 1e-3)
    outside = -min(tighter.margin(f) for f in forces)
    assert outside > 0.0 and f"leaves the cone by {outside:.2f} N" in reason


@pytest.fixture(scope="module")
def mujoco_run(walker, planner):
    """plant="mujoco": the walk at 0.4 m/s told to stop at a quarter of its second step."""
    gait = load_gait(0.4)
    step = simulate_step(gait.controller(walker), gait.fixed_point)
    result = gaitstop.terminate(
        walker,
        0.4,
        _stop_time(gait, step, 0.25),
        controller="switching",
        plant="mujoco",
        planner=planner,
        standing_duration=0.05,
    )
    return result, step


def test_the_mujoco_plant_walks_stops_and_stands_on_mujoco(mujoco_run):
    """plant="mujoco": the walk replayed on MuJoCo, the standing part from MuJoCo's hand-over."""
    result, _ = mujoco_run
    on_mujoco = result.mujoco_stop
    assert len(on_mujoco.walk.steps) == len(result.step_gaits)
    np.testing.assert_allclose(result.handover_state, on_mujoco.handover_state)
    np.testing.assert_allclose(result.standing.x[0], on_mujoco.handover_state, atol=1e-9)
    assert not result.standing.foot_pinned
    assert result.success <= on_mujoco.within_slip_bound
    assert "on MuJoCo" in result.summary()


def test_a_fall_while_walking_on_mujoco_is_a_step_failure_that_says_so(monkeypatch):
    """No hand-over to stand from: a typed error naming the MuJoCo walker, not a result."""
    from gaitstop.termination import terminate as termination

    def falls(record):
        raise StepFailureError(0.21, "the hip fell below half its standing height")

    monkeypatch.setattr(termination, "walk_to_stop", lambda *arguments, **options: None)
    monkeypatch.setattr(termination, "stop_on_mujoco", falls)
    with pytest.raises(StepFailureError, match="on the MuJoCo walker, the hip fell") as caught:
        gaitstop.terminate(plant="mujoco")
    assert caught.value.time == pytest.approx(0.21)


@pytest.mark.parametrize(
    "request_, error",
    [
        ({"stop_at": -0.1}, SettingError),
        ({"stop_at": float("nan")}, SettingError),
        ({"stop_at": float("inf")}, SettingError),
        ({"stop_at": "soon"}, SettingError),
        ({"speed": 1.5}, SettingError),
        ({"speed": float("nan")}, SettingError),
        ({"standing_duration": float("nan")}, SettingError),
        ({"controller": "pid"}, SettingError),
        ({"walk_steps": -1}, SettingError),
        ({"walk_steps": 10**6}, SettingError),
        ({"stop_at": 1e6}, SettingError),
        ({"time_step": 0.0}, SettingError),
        ({"time_step": float("nan")}, SettingError),
        ({"walker_or_name": URDF / "acrobot.urdf"}, RobotDescriptionError),
    ],
)
def test_bad_requests_are_typed_errors(request_, error):
    with pytest.raises(error):
        gaitstop.terminate(**request_)


def test_a_speed_outside_the_gaits_names_their_range():
    with pytest.raises(SettingError, match=r"\[0\.3, 0\.9\] m/s"):
        gaitstop.terminate(speed=1.3)


def test_the_stop_replayed_on_mujoco_lands_the_feet_together_without_slipping(mujoco_run):
    """The same controllers on MuJoCo's walker: eq. 38 to millimetres, no slip, a near hand-over."""
    result, step = mujoco_run
    on_mujoco = result.mujoco_stop
    assert len(on_mujoco.walk.steps) == len(result.step_gaits) == 2
    assert abs(on_mujoco.feet_apart) < 5e-3
    assert on_mujoco.max_slip < 1e-3 and on_mujoco.touchdown_slip < 1e-3
    assert on_mujoco.stopping_step.duration == pytest.approx(
        result.touchdown_time - step.duration, rel=0.05
    )
    n = result.biped.n_links  # the pinned walker's predicted hand-over against MuJoCo's
    np.testing.assert_allclose(
        on_mujoco.handover_state[:n], result.plan.standing_state[:n], atol=0.02
    )


def test_a_stop_without_a_standing_witness_is_put_off_by_a_step(walker, planner, monkeypatch):
    """The stop counts only when the stand from its simulated hand-over is witnessed too."""
    from gaitstop.oracle import OracleVerdict
    from gaitstop.termination import terminate as termination
    from gaitstop.termination.standing_check import Rehearsal, StandingCheck

    asked = []

    def first_refused(biped, state, torque, settings, rehearsal=True):
        asked.append(np.array(state))
        if len(asked) == 1:
            refused = OracleVerdict(False, None, "refused by the test", 1, 0.0, np.inf)
            return StandingCheck(refused, Rehearsal(False, "fell (slip)", None, 0.0))
        return real_check(biped, state, torque, settings, rehearsal)

    real_check = termination.standing_check
    monkeypatch.setattr(termination, "standing_check", first_refused)
    gait = load_gait(0.4)
    step = simulate_step(gait.controller(walker), gait.fixed_point)
    record = gaitstop.walk_to_stop(walker, 0.4, _stop_time(gait, step, 0.25), planner=planner)
    assert record.extra_steps == 1 and len(asked) == 2
    refusal = next(d for _, k, d in record.events if k == "extra step")
    assert "no standing recovery" in refusal and "fell (slip)" in refusal
    assert record.standing_check.standable
    assert record.standing_plan is record.standing_check.plan
    np.testing.assert_allclose(record.handover_state, asked[-1])  # the simulated hand-over


def test_a_stop_refused_at_a_steps_start_lands_that_step_on_a_slower_gait(
    walker, planner, monkeypatch
):
    """Refused at the start of a 0.5 m/s step, the walker plans landings onto the slower
    gaits only (never its own) and walks the one it takes: it ends on that gait's touchdown."""
    from gaitstop.oracle import OracleVerdict
    from gaitstop.termination import terminate as termination
    from gaitstop.termination.standing_check import Rehearsal, StandingCheck

    checks, offered = [], []

    def first_refused(biped, state, torque, settings, rehearsal=True):
        checks.append(state)
        if len(checks) == 1:
            refused = OracleVerdict(False, None, "refused by the test", 1, 0.0, np.inf)
            return StandingCheck(refused, Rehearsal(False, "fell (slip)", None, 0.0))
        return real_check(biped, state, torque, settings, rehearsal)

    def recorded(landing, x, walking, current, gaits, simulate):
        offered.append([gait.target_speed for gait in gaits])
        return real_landings(landing, x, walking, current, gaits, simulate)

    real_check, real_landings = termination.standing_check, termination.landing_steps
    monkeypatch.setattr(termination, "standing_check", first_refused)
    monkeypatch.setattr(termination, "landing_steps", recorded)
    record = gaitstop.walk_to_stop(walker, 0.5, None, walk_steps=1, planner=planner)
    assert record.extra_steps == 1 and offered == [[0.3, 0.4]]
    landed = record.step_gaits[-2]
    assert landed.target_speed in (0.3, 0.4) and record.step_gaits[-1] is not landed
    ending = landed.constraints
    np.testing.assert_allclose(
        ending.desired(ending.theta_minus, 0),
        load_gait(landed.target_speed).constraints.desired(ending.theta_minus, 0),
        atol=1e-9,
    )


def test_a_stop_table_of_another_time_step_or_type_is_a_typed_error(walker, quarter_table):
    """The table's stops are whole multiples of its own time step: another walk's is refused."""
    with pytest.raises(SettingError, match="time_step=0.002"):
        gaitstop.walk_to_stop(walker, 0.4, 0.6, table=quarter_table, time_step=2e-3)
    with pytest.raises(SettingError, match="StopTable"):
        gaitstop.walk_to_stop(walker, 0.4, 0.6, table="stop_table.pkl")


@pytest.mark.parametrize("max_extra_steps", [0, 8])
def test_a_refused_stopping_step_is_put_off_by_a_step_except_on_the_last_chance(
    walker, planner, monkeypatch, max_extra_steps
):
    """A stop whose simulated step is refused walks one more step; on the last chance it is
    taken as it is."""
    from gaitstop.termination import terminate as termination

    checked = termination.checked_stopping_step
    calls = []

    def first_refused(*arguments):
        step, _ = checked(*arguments)
        calls.append(step)
        refusal = "its stopping step leaves the cone by 1.00 N (the test)"
        return (step, refusal) if len(calls) == 1 else (step, None)

    monkeypatch.setattr(termination, "checked_stopping_step", first_refused)
    gait = load_gait(0.4)
    step = simulate_step(gait.controller(walker), gait.fixed_point)
    stop_at = _stop_time(gait, step, 0.25)
    record = gaitstop.walk_to_stop(
        walker, 0.4, stop_at, planner=planner, max_extra_steps=max_extra_steps
    )
    assert (
        record.extra_steps == (1 if max_extra_steps else 0) and len(calls) == 1 + record.extra_steps
    )
    if max_extra_steps:
        extra = next(d for _, k, d in record.events if k == "extra step")
        assert "leaves the cone by 1.00 N (the test)" in extra
        assert len(record.rejected_plans) == 1


def test_the_robot_argument_is_read_and_parsed_once(monkeypatch):
    """``terminate("rabbit5", …)`` builds the walker and its standing model from one parse."""
    import importlib

    from gaitstop.errors import SettingError

    calls = []
    for name in ("gaitstop.model.loader", "gaitstop.walking.model.walker"):
        module = importlib.import_module(name)
        real = module.parse_urdf

        def counting(*arguments, real=real, **keywords):
            calls.append(arguments[1])
            return real(*arguments, **keywords)

        monkeypatch.setattr(module, "parse_urdf", counting)
    with pytest.raises(SettingError, match="speed"):  # after the robot is loaded, before walking
        gaitstop.walk_to_stop("rabbit5", speed=1.5)
    assert len(calls) == 1


@pytest.fixture(scope="module")
def quarter_table(walker, planner):
    """A table of the 0.4 m/s gait with one stop, a quarter into the step, solved as built."""
    rows = orbit(walker, 0.4, 4, 1e-3)
    return StopTable("rabbit5", "test", 1e-3, (stop_entry(planner, *rows[1]),))


def test_a_mid_step_stop_is_answered_from_the_table_and_stops_in_that_step_inside_the_cone(
    walker, quarter_table, monkeypatch
):
    """Nothing is solved: the walker walks on to the tabulated time and stops, in that step,
    from the very state the table's stop was planned from (the orbit is periodic)."""
    entry = quarter_table.entries[0]
    assert entry.usable and 0.2 < entry.phase < 0.3
    monkeypatch.setattr(StoppingPlanner, "__init__", lambda *a: pytest.fail("built a planner"))
    duration = load_gait(0.4).properties["step_duration"]
    stop_at = duration + 0.5 * entry.elapsed  # in the second step, before the table's time
    result = gaitstop.terminate(
        walker, 0.4, stop_at, table=quarter_table, standing_duration=1.0, stop_on_convergence=True
    )
    assert result.extra_steps == 0
    kinds = [kind for _, kind, _ in result.events]
    assert kinds == [
        "impact",
        "stop command",
        "table stop",
        "standing plan",
        "touchdown",
        "hand-over",
    ]
    assert result.stop_command_time == pytest.approx(stop_at)
    stop_time = result.events[2][0]
    assert stop_time == pytest.approx(result.impacts[0][0] + entry.elapsed)
    assert result.plan is entry.plan and result.standing_plan is entry.standing_plan
    np.testing.assert_allclose(result.state[result.phase == "stop step"][0], entry.state, atol=1e-6)
    assert np.min(result.cone_margin) > 0.0 and result.min_impulse_margin > 0.0
    assert result.impacts_admissible
    n = walker.n_links
    count = result.time.size
    assert result.state.shape == (count, 2 * n) and result.torque.shape == (count, n - 1)
    assert result.grf.shape == (count, 2) and result.phase.shape == (count,)
    assert set(result.phase) == {"walk", "stop step"}
    assert np.all(np.diff(result.time) >= 0.0)
    # one walking impact: the second leg stands, one step ahead
    assert not result.stance_is_first_leg[-1] and result.stance_is_first_leg[0]
    assert result.stance_foot_x[-1] == pytest.approx(result.impacts[0][1].step[0])
    assert result.leg_mismatch.max_angle < 1e-6
    np.testing.assert_allclose(result.standing.x[0], result.handover_state)
    assert result.mujoco_stop is None
    # a command after the step's last tabulated stop: the next step's first
    late = gaitstop.walk_to_stop(walker, 0.4, duration + 1.5 * entry.elapsed, table=quarter_table)
    assert late.extra_steps == 1 and late.plan is entry.plan
    assert "no stop later in this step" in dict((k, d) for _, k, d in late.events)["extra step"]
