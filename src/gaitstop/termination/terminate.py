"""``terminate()``: a walker walks, is told to stop, and stands (thesis §3.3, Fig. 3.2).

The walk starts on the gait's fixed point (right after an impact) and runs
the HZD controller on the pinned walker. At the stop command t_c the
stopping step is planned from the measured state
(:class:`gaitstop.termination.stopping_step.StoppingPlanner`); if none exists
(too late in this step), the walker finishes the step and plans again from
the start of the next, up to ``max_extra_steps`` times (a walker still too
fast to stop at the start of a step heads for a slower gait, each step
checked in the cone one step ahead, :func:`gaitstop.termination.slowing.slowing_step`,
landing on a slower gait's surface where the cone allows it,
:mod:`gaitstop.termination.landing_step`).
Each walking step starts its gait's constraints at its own
post-impact state (:meth:`VirtualConstraints.started_at`). A planned stopping
step is simulated before it is used, and one that falls or whose GRF leaves
the cone between the plan's points is put off by a step too
(:mod:`gaitstop.termination.stop_check`). At the stop command
the standing recovery is checked too, from the simulated stopping step's
hand-over (:mod:`gaitstop.termination.standing_check`: the oracle's plan, or
when it finds none the MPC rehearsed from the straight line); a stop that
neither witnesses stand up from is put off by a step like a late one, and
the MPC starts from the plan when there is one. The stopping step's
touchdown at t_g puts the swing foot at the stance foot (eq. 38); the
post-touchdown state is mapped onto the legs-together
standing model (:class:`gaitstop.termination.legs_together.LegsTogether`) with
the walking torques carried over, and :func:`gaitstop.stabilize` takes it to
upright.

With ``plant="mujoco"`` the whole sequence runs on MuJoCo: the walk and the
stopping step planned on the pinned walker (:func:`walk_to_stop`) are
replayed there with the same controllers
(:func:`gaitstop.termination.mujoco_stop.stop_on_mujoco`), and the standing
part starts on MuJoCo's standing plant from the MuJoCo walker's hand-over
(:func:`stand_on_mujoco`); the run counts only when the MuJoCo walk and its
stopping touchdown slip less than 1 mm as well. A study that stands several
controllers after one stop calls the three pieces itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitstop.errors import SettingError, StepFailureError, StoppingError
from gaitstop.numbers import is_real
from gaitstop.oracle.library import mpc_plan_settings
from gaitstop.recovery.factory import CONTROLLERS
from gaitstop.recovery.stabilize import stabilize
from gaitstop.sim.result import StabilizeResult
from gaitstop.sim.simulate import PLANTS
from gaitstop.termination.landing_step import LandingPlanner, landing_steps
from gaitstop.termination.legs_together import LegsTogether
from gaitstop.termination.mujoco_stop import MujocoStop, stop_on_mujoco, with_mujoco_handover
from gaitstop.termination.result import StopRecord, TerminationResult
from gaitstop.termination.slowing import SLOWING_DROP, slowing_step
from gaitstop.termination.standing_check import standing_check
from gaitstop.termination.stop_check import checked_stopping_step, stopping_step
from gaitstop.termination.stop_table import StopTable
from gaitstop.termination.stopping_step import StoppingPlanner
from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.gait import SPEED_TOLERANCE, builtin_gaits, load_gait
from gaitstop.walking.hzd.gait_family import gait_at
from gaitstop.walking.hzd.hybrid_simulation import StepResult, rk4_step, simulate_step
from gaitstop.walking.model.impact import ImpactMap, ImpactResult
from gaitstop.walking.model.push import WalkingPush
from gaitstop.walking.model.walker import Walker, load_walker

WALK, STOP_STEP = "walk", "stop step"


@dataclass
class _Timeline:
    """The samples of the walk and the stopping step as they are simulated."""

    walker: Walker
    time: list = field(default_factory=list)
    state: list = field(default_factory=list)
    torque: list = field(default_factory=list)
    grf: list = field(default_factory=list)
    foot: list = field(default_factory=list)
    first_leg: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    impacts: list = field(default_factory=list)
    events: list = field(default_factory=list)
    stance_foot_x: float = 0.0
    stance_is_first_leg: bool = True

    def record(
        self,
        start: float,
        step: StepResult,
        phase: str,
        since: float = -np.inf,
        until: float = np.inf,
    ) -> None:
        """Append the samples of ``step`` (its times from ``start``) in [since, until)."""
        for index, (t, x, u) in enumerate(zip(step.times, step.states, step.torques)):
            if not since <= start + t < until:
                continue
            self.time.append(start + t)
            self.state.append(x)
            self.torque.append(u)
            self.grf.append(self.walker.grf(x, u, step.hip_force(index)))
            self.foot.append(self.stance_foot_x)
            self.first_leg.append(self.stance_is_first_leg)
            self.phase.append(phase)

    def walking_impact(self, time: float, impact: ImpactResult) -> None:
        """A walking impact: the legs swap roles, the stance foot moves on."""
        self.impacts.append((time, impact))
        self.events.append(
            (
                time,
                "impact",
                f"step of {impact.step[0]:.3f} m, impulse {np.round(impact.impulse, 2)} N s",
            )
        )
        self.stance_foot_x += float(impact.step[0])
        self.stance_is_first_leg = not self.stance_is_first_leg


def _walking_controller(walker: Walker, gait, x: np.ndarray) -> HZDController:
    """The gait's HZD controller for a step starting at ``x``, its constraints started there.

    On the gait's orbit these are the gait's own constraints; after a change
    of gait the step starts on its constraints' surface instead of with a
    torque transient (:meth:`VirtualConstraints.started_at`).
    """
    return HZDController(walker, gait.constraints.started_at(x), gait.gains)


def _state_at(controller: HZDController, step: StepResult, elapsed: float) -> np.ndarray:
    """The closed-loop state ``elapsed`` s into ``step`` (before its touchdown)."""
    index = int(np.searchsorted(step.times, elapsed, side="right")) - 1
    remainder = elapsed - float(step.times[index])
    state = step.states[index]
    if remainder <= 0.0:
        return state.copy()
    walker = controller.walker
    return rk4_step(lambda x: walker.dynamics(x, controller(x)), state, remainder)


def _is_finite(value) -> bool:
    """Whether ``value`` is a finite real number (not text, not a bool)."""
    return is_real(value) and bool(np.isfinite(value))


MAX_WALK_TIME = 120.0
"""Latest stop command, s: a walk of a few hundred steps (a longer one is a mistake)."""
MAX_WALK_STEPS = 200
"""Most steps walked before a stop command."""
MAX_EXTRA_STEPS = 100
"""Most steps taken after the stop command before giving up."""
MAX_TIME_STEP = 1e-2
"""Coarsest integration step of the walk, s."""


def _check_walk(stop_at, walk_steps, max_extra_steps, time_step) -> None:
    if stop_at is not None and not (_is_finite(stop_at) and 0.0 <= float(stop_at) <= MAX_WALK_TIME):
        raise SettingError(
            "stop_at",
            stop_at,
            f"a finite time from 0 to {MAX_WALK_TIME:g} s from the walk's start (or None)",
        )
    if not (isinstance(walk_steps, int | np.integer) and 0 <= walk_steps <= MAX_WALK_STEPS):
        raise SettingError(
            "walk_steps", walk_steps, f"a whole number of steps from 0 to {MAX_WALK_STEPS}"
        )
    if not (
        isinstance(max_extra_steps, int | np.integer) and 0 <= max_extra_steps <= MAX_EXTRA_STEPS
    ):
        raise SettingError(
            "max_extra_steps", max_extra_steps, f"a whole number from 0 to {MAX_EXTRA_STEPS}"
        )
    if not (_is_finite(time_step) and 0.0 < float(time_step) <= MAX_TIME_STEP):
        raise SettingError(
            "time_step", time_step, f"a finite step above 0 and at most {MAX_TIME_STEP:g} s"
        )


def _check_standing(standing_duration, controller, plant) -> None:
    if not (_is_finite(standing_duration) and float(standing_duration) > 0.0):
        raise SettingError("standing_duration", standing_duration, "a finite duration > 0 s")
    if controller not in CONTROLLERS:
        raise SettingError("controller", controller, f"one of {CONTROLLERS}")
    if plant not in PLANTS:
        raise SettingError("plant", plant, f"one of {PLANTS}")


def walk_to_stop(
    walker_or_name: str | Path | Walker = "rabbit5",
    speed: float = 0.6,
    stop_at: float | None = None,
    *,
    walk_steps: int = 2,
    max_extra_steps: int = 8,
    planner: StoppingPlanner | None = None,
    time_step: float = 1e-3,
    plan_standing: bool = True,
    table: StopTable | None = None,
    push: WalkingPush | None = None,
) -> StopRecord:
    """Walk, and stop at ``stop_at``: :func:`terminate` up to the hand-over.

    Parameters and errors are :func:`terminate`'s (less the standing part's);
    with ``plan_standing`` the standing recovery is checked at the stop
    command too, from the simulated stopping step's hand-over
    (:func:`~gaitstop.termination.standing_check.standing_check`: the oracle's
    collocation in the MPC's own tightened cone, the MPC's start plan, and
    when it finds none the MPC rehearsed from the straight line;
    ``StopRecord.standing_check``). With a ``table`` of
    the walker's gait (:mod:`gaitstop.termination.stop_table`) the command is
    answered from it: the walker walks on to the table's next usable stop in
    this step (or the next step's first) and stops from there with the
    tabulated stopping step and standing plan; nothing is solved then. A
    ``push`` (on the hip, while walking: it ends before the stop command)
    takes the walker off its gait's orbit, where the table's stops were not
    made: the stop is then solved as without a table.

    Returns
    -------
    StopRecord
    """
    _check_walk(stop_at, walk_steps, max_extra_steps, time_step)
    walker = walker_or_name if isinstance(walker_or_name, Walker) else load_walker(walker_or_name)
    biped = walker.standing_model()
    speeds = sorted(builtin_gaits(walker.name))
    gait = gait_at(walker, speed)
    walking_speed = gait.target_speed
    impact_map = ImpactMap(walker)
    timeline = _Timeline(walker)
    n = walker.n_links

    if push is not None and not isinstance(push, WalkingPush):
        raise SettingError("push", push, "a gaitstop.walking.WalkingPush")
    if table is not None and not isinstance(table, StopTable):
        raise SettingError("table", table, "a gaitstop.termination.stop_table.StopTable")
    if table is not None and abs(table.time_step - float(time_step)) > 1e-12:
        raise SettingError(
            "table",
            f"built with time_step={table.time_step:g} s",
            f"a stop table of this walk's time_step={float(time_step):g} s (its stops are"
            " whole multiples of the step it was built with)",
        )

    def walking_step(controller: HZDController, x: np.ndarray, begin: float) -> StepResult:
        return simulate_step(
            controller, x, impact_map=impact_map, time_step=time_step, push=push, start=begin
        )

    def step_from_start(controller: HZDController, x: np.ndarray) -> StepResult:
        """The step from ``x`` starting at the current step's start time."""
        return walking_step(controller, x, start)

    x, start, steps, step_gaits = gait.fixed_point.copy(), 0.0, 0, []
    while True:
        walking = _walking_controller(walker, gait, x)
        step = walking_step(walking, x, start)
        reached = steps == walk_steps if stop_at is None else start + step.duration > stop_at
        if reached:
            break
        timeline.record(start, step, WALK)
        start += step.duration
        steps += 1
        step_gaits.append(gait)
        timeline.walking_impact(start, step.impact)
        x = step.impact.state
    step_gaits.append(gait)
    command_time = start if stop_at is None else float(stop_at)
    if push is not None and push.end > command_time:
        raise SettingError("push", push, f"must end before the stop command at {command_time} s")
    if push is not None:
        timeline.events.append(
            (push.time, "push", f"{push.impulse:g} N s on the hip over {push.duration:g} s")
        )
    x_c = _state_at(walking, step, command_time - start)
    timeline.record(start, step, WALK, until=command_time)
    timeline.events.append(
        (
            command_time,
            "stop command",
            f"at s = {walking.constraints.phase_fraction(x_c[:n]):.3f} of step {steps + 1}",
        )
    )

    standing_settings = mpc_plan_settings(biped) if plan_standing else None
    plan_time, extra, rejected = command_time, 0, []
    at_step_start = command_time == start

    def extra_step(detail: str) -> None:
        """Walk the step out from plan_time; the gait's next step starts, nothing planned yet."""
        nonlocal start, step, walking, x_c, plan_time, extra, at_step_start
        timeline.events.append((plan_time, "extra step", detail))
        timeline.record(start, step, WALK, since=plan_time)
        start += step.duration
        timeline.walking_impact(start, step.impact)
        x_c, plan_time, extra, at_step_start = step.impact.state, start, extra + 1, True
        walking = _walking_controller(walker, gait, x_c)
        step = walking_step(walking, x_c, start)
        step_gaits.append(gait)

    tabulated = None
    if table is not None and push is None and table.has_gait(walking_speed):
        tabulated = table.next_stop(walking_speed, command_time - start)
        if tabulated is None and max_extra_steps > 0:  # none left in this step: walk it out
            extra_step("the stop table has no stop later in this step")
            tabulated = table.next_stop(walking_speed, 0.0)
    if tabulated is not None:
        stop_time = start + tabulated.elapsed
        timeline.record(start, step, WALK, since=plan_time, until=stop_time)
        x_c, plan_time = _state_at(walking, step, tabulated.elapsed), stop_time
        plan, standing = tabulated.plan, tabulated.standing_check
        timeline.events.append(
            (stop_time, "table stop", f"the stop table's stop at s = {tabulated.phase:.3f}")
        )
    planner = StoppingPlanner(walker, biped) if planner is None and not tabulated else planner
    # a slowing walker may head for any of these, the walking gait included: one still too
    # fast for the gait it heads for may step back up to one it can walk inside the cone
    slowing_gaits = [load_gait(s, walker.name) for s in speeds if s <= walking_speed]
    stopping, landing = None, None
    while tabulated is None:
        plan = planner.plan(x_c, walking.constraints)
        last_chance = extra == max_extra_steps
        stopping, standing, reason = None, None, f"no stopping step ({plan.status})"
        if plan.feasible:
            stopping, reason = checked_stopping_step(walker, plan, gait.gains, x_c, time_step)
        if stopping is not None and plan_standing and (reason is None or last_chance):
            standing = standing_check(biped, *planner.legs.handover(stopping), standing_settings)
            if reason is None and not standing.standable:
                reason = f"no standing recovery from its hand-over ({standing.reason})"
        if stopping is not None and (reason is None or last_chance):
            break
        rejected.append(plan)
        if last_chance:
            raise StoppingError(plan_time, f"{reason} after {extra} extra steps")
        detail = (
            f"from s = {walking.constraints.phase_fraction(x_c[:n]):.3f}: {reason}; "
            "one more walking step"
        )
        if at_step_start:
            drop = gait.target_speed - SLOWING_DROP + SPEED_TOLERANCE
            heading = [g for g in slowing_gaits if g.target_speed <= drop]
            first = gait.target_speed == walking_speed and heading  # once: more drops (0.6 →
            # 0.4 → 0.3) slowed RABBIT no faster inside the cone and took more steps
            landing = landing or LandingPlanner(walker, planner.spec)
            slower = [
                g for g in slowing_gaits if g.target_speed < gait.target_speed - SPEED_TOLERANCE
            ]
            landings = landing_steps(
                landing, x_c, walking.constraints, gait, slower, step_from_start
            )
            chosen = slowing_step(
                walker,
                x_c,
                gait,
                slowing_gaits,
                step_from_start,
                heading=heading[-1] if first else None,
                walked_on=(walking, step),  # this step, already simulated from x_c
                landings=landings,
            )
            walking, step, step_gaits[-1], gait = (
                chosen.controller,
                chosen.step,
                chosen.walked,
                chosen.target,
            )
            detail += f", at {chosen.speed:.2f} m/s towards the {gait.target_speed} m/s gait"
        extra_step(detail)

    if standing is not None:
        timeline.events.append(
            (
                plan_time,
                "standing plan",
                f"from the hand-over: {standing.reason} in {standing.solve_time:.2f} s"
                + (" (ahead, in the stop table)" if tabulated else ""),
            )
        )
    if stopping is None:  # the stop table's stop
        stopping = stopping_step(walker, plan, gait.gains, x_c, time_step)
    timeline.record(plan_time, stopping, STOP_STEP)
    touchdown_time = plan_time + stopping.duration
    touchdown = stopping.impact
    timeline.impacts.append((touchdown_time, touchdown))
    legs = LegsTogether(walker, biped) if planner is None else planner.legs
    mismatch = legs.mismatch(stopping.states[-1])
    handover_state, handover_torque = legs.handover(stopping)
    timeline.events.append(
        (
            touchdown_time,
            "touchdown",
            f"swing foot at {np.round(touchdown.step, 9)} m from the stance foot, total impulse "
            f"{np.round(touchdown.total_impulse, 3)} N s",
        )
    )
    timeline.events.append(
        (
            touchdown_time,
            "hand-over",
            f"legs differ by {mismatch.max_angle:.1e} rad, {mismatch.max_velocity:.3f} rad/s",
        )
    )
    return StopRecord(
        walker=walker,
        biped=biped,
        speed=walking_speed,
        time=np.array(timeline.time),
        state=np.array(timeline.state),
        torque=np.array(timeline.torque),
        grf=np.array(timeline.grf),
        stance_foot_x=np.array(timeline.foot),
        stance_is_first_leg=np.array(timeline.first_leg, dtype=bool),
        phase=np.array(timeline.phase),
        impacts=timeline.impacts,
        events=sorted(timeline.events, key=lambda event: event[0]),
        stop_command_time=command_time,
        touchdown_time=touchdown_time,
        extra_steps=extra,
        plan=plan,
        rejected_plans=rejected,
        leg_mismatch=mismatch,
        handover_state=handover_state,
        handover_torque=handover_torque,
        standing_check=standing,
        step_gaits=tuple(step_gaits),
        push=push,
    )


def terminate(
    walker_or_name: str | Path | Walker = "rabbit5",
    speed: float = 0.6,
    stop_at: float | None = None,
    *,
    controller: str = "mpc",
    plant: str = "pinned",
    walk_steps: int = 2,
    standing_duration: float = 5.0,
    max_extra_steps: int = 8,
    stop_on_convergence: bool = False,
    planner: StoppingPlanner | None = None,
    time_step: float = 1e-3,
    table: StopTable | None = None,
    push: WalkingPush | None = None,
) -> TerminationResult:
    """Walk, stop at ``stop_at`` and stand: the whole gait termination.

    Parameters
    ----------
    walker_or_name : str, pathlib.Path or Walker
        A built-in walker ("rabbit5"), a walker URDF, or a loaded walker
        (its URDF is parsed once: the standing model is
        :meth:`~gaitstop.walking.Walker.standing_model`).
    speed : float
        The gait to walk with, m/s: a built-in one, or between them (in
        :data:`~gaitstop.walking.hzd.gait_family.SPEED_RANGE`) one optimised
        and checked on first use and cached (:func:`~gaitstop.walking.hzd.gait_family.gait_at`).
    stop_at : float, optional
        The stop command t_c, s from the walk's start; default: at the end of
        ``walk_steps`` steps (right after the walk_steps-th impact).
    controller : str
        The standing controller (:func:`gaitstop.stabilize`): "mpc" or
        "switching" (the thesis's), or any other it knows.
    plant : str
        "pinned": the walk and the stopping step on the pinned walker, the
        standing part on Pinocchio's pinned foot. "mujoco": the whole
        sequence on MuJoCo: the walk and the stopping step planned on the
        pinned walker and replayed on the MuJoCo walker
        (:func:`gaitstop.termination.mujoco_stop.stop_on_mujoco`), the
        standing part on MuJoCo's free foot from that walker's hand-over
        (``result.mujoco_stop`` holds the MuJoCo walk; the run's ``success``
        also asks that it and its stopping touchdown slip less than 1 mm).
    walk_steps : int
        Steps before the stop when ``stop_at`` is None.
    standing_duration : float
        Simulated time of the standing part, s.
    max_extra_steps : int
        Walking steps allowed after a stop command that comes too late. When
        no stopping step exists even from the start of a step, the walker
        heads for the fastest built-in gait
        :data:`~gaitstop.termination.slowing.SLOWING_DROP` slower (a step on
        the blend of the two, then that gait), each step checked one step
        ahead: one that would leave the cone is replaced by the safest that
        keeps it and leaves the walker slower
        (:func:`~gaitstop.termination.slowing.slowing_step`; a change of
        gait is a transient of the HZD controller: from RABBIT's 0.6 m/s
        a step straight onto 0.4 m/s leaves the cone by 82 N). A
        stopping step counts only when its simulated step stays in the cone
        and the standing recovery from its predicted hand-over is found too
        (on the last extra step it is taken as it is).
    stop_on_convergence : bool
        End the standing part once ‖x − x*‖ < 1e-2 (default: run
        ``standing_duration``).
    planner : StoppingPlanner, optional
        Reuse a built planner (building it compiles the NLP).
    time_step : float
        RK4 step of the walking and stopping steps, s.
    table : StopTable, optional
        The walker's stop table (:func:`~gaitstop.termination.stop_table.cached_stop_table`,
        built by ``gaitstop library build --walker``): the stop command is
        answered by a lookup, the walker stopping at the table's next usable
        time, instead of solving the stopping step and the standing plan there.
    push : WalkingPush, optional
        A push on the hip during the walk, ending before the stop command
        (pinned walker only); the stop is then solved at the command (the
        table's stops lie on the undisturbed orbit).

    Returns
    -------
    TerminationResult

    Raises
    ------
    SettingError
        A stop time that is negative or not finite, a speed outside the
        gaits' range (the message names it), an unknown controller or
        plant, a bad number of steps or duration.
    WalkerStructureError
        The URDF is not a walker (one foot, legs not identical, …).
    GaitError
        No checked gait at an off-grid speed.
    StoppingError
        No stopping step even after ``max_extra_steps`` more steps.
    StepFailureError
        On MuJoCo: the walk or the stopping step falls there (MuJoCo
        diverges, the hip falls, a step never touches down); the message
        says it was on the MuJoCo walker. There is no hand-over to stand
        from, so no result: like a stop that cannot be planned, a failed run.
    InfeasibleStateError
        The hand-over state cannot be held on the feet (the standing
        model's GRF outside the cone).
    """
    _check_standing(standing_duration, controller, plant)
    if push is not None and plant != "pinned":
        raise SettingError("push", push, "a push while walking runs on the pinned walker only")
    record = walk_to_stop(
        walker_or_name,
        speed,
        stop_at,
        walk_steps=walk_steps,
        max_extra_steps=max_extra_steps,
        planner=planner,
        time_step=time_step,
        table=table,
        push=push,
    )
    if plant == "mujoco":
        try:
            on_mujoco = stop_on_mujoco(record)
        except StepFailureError as error:
            raise StepFailureError(error.time, f"on the MuJoCo walker, {error.reason}") from error
        return stand_on_mujoco(
            record, on_mujoco, controller, standing_duration, stop_on_convergence
        )
    return stand_from(record, controller, plant, standing_duration, stop_on_convergence)


def stand_from(
    record: StopRecord,
    controller: str,
    plant: str,
    duration: float,
    stop_on_convergence: bool = True,
) -> TerminationResult:
    """The standing part after a stop: ``controller`` on ``plant`` from the record's hand-over.

    The actuators start at the walking torques carried over to the
    legs-together model; the whole run is the record's walk and stop plus
    this standing run. The MPC starts from the record's standing plan when
    one was found. The walk itself stays the record's (pinned); for the
    whole sequence on MuJoCo see :func:`stand_on_mujoco`.
    """
    return TerminationResult.from_record(
        record, _standing_run(record, controller, plant, duration, stop_on_convergence)
    )


def stand_on_mujoco(
    record: StopRecord,
    on_mujoco: MujocoStop,
    controller: str,
    duration: float,
    stop_on_convergence: bool = True,
) -> TerminationResult:
    """The standing part on MuJoCo after the record's walk and stop replayed there.

    Parameters
    ----------
    record : StopRecord
        From :func:`walk_to_stop`.
    on_mujoco : MujocoStop
        ``stop_on_mujoco(record)``: one replay serves every standing run
        after the same stop.
    controller : str
        The standing controller (:func:`gaitstop.stabilize`).
    duration : float
        Simulated time of the standing part, s.
    stop_on_convergence : bool
        End once ‖x − x*‖ < 1e-2.

    Returns
    -------
    TerminationResult
        From the MuJoCo walker's hand-over
        (:func:`~gaitstop.termination.mujoco_stop.with_mujoco_handover`),
        ``mujoco_stop`` set: its ``success`` asks that the MuJoCo walk and
        stopping touchdown slip less than 1 mm too.
    """
    start = with_mujoco_handover(record, on_mujoco)
    standing = _standing_run(start, controller, "mujoco", duration, stop_on_convergence)
    return TerminationResult.from_record(start, standing, on_mujoco)


def _standing_run(
    record: StopRecord, controller: str, plant: str, duration: float, stop_on_convergence: bool
) -> StabilizeResult:
    """:func:`gaitstop.stabilize` from the record's hand-over, the MPC from its standing plan."""
    verdict = record.standing_plan
    start_plan = verdict.plan if controller == "mpc" and verdict is not None else None
    return stabilize(
        record.biped,
        record.handover_state,
        controller=controller,
        plant=plant,
        duration=duration,
        initial_torque=record.handover_torque,
        stop_on_convergence=stop_on_convergence,
        start_plan=start_plan,
    )
