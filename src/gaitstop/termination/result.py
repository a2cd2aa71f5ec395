"""The record of one gait termination: :class:`TerminationResult`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.model.standing_model import StandingModel
from gaitstop.oracle.collocation import OracleVerdict
from gaitstop.sim.result import StabilizeResult
from gaitstop.termination.legs_together import LegMismatch
from gaitstop.termination.standing_check import StandingCheck
from gaitstop.termination.stopping_impact import StoppingImpactResult
from gaitstop.termination.stopping_step import StoppingPlan
from gaitstop.walking.model.impact import ImpactResult
from gaitstop.walking.model.push import WalkingPush
from gaitstop.walking.model.walker import Walker

if TYPE_CHECKING:  # mujoco_stop imports StopRecord from here
    from gaitstop.termination.mujoco_stop import MujocoStop

STANDSTILL_TOLERANCE = 1e-2
"""‖x − x*‖ of the standing state below which the robot stands still."""


def impulse_margin(impact: ImpactResult, mu: float) -> float:
    """Signed distance of an impact's impulse to the friction cone's boundary, N s.

    A walking impact's impulse on the new stance foot; the stopping
    touchdown's total impulse and landing-foot impulse, whichever is closer
    to the boundary (:class:`StoppingImpactResult`).
    """
    if isinstance(impact, StoppingImpactResult):
        return impact.distance_inside_cone(mu)
    return FrictionCone(mu).margin(impact.impulse)


@dataclass(repr=False)
class StopRecord:
    """The walk and the stopping step of :func:`gaitstop.walk_to_stop`, up to the hand-over.

    Time series run from the walk's start (on the gait's fixed point, right
    after an impact) to the stopping touchdown t_g inclusive.

    Attributes
    ----------
    walker : Walker
    biped : StandingModel
        The legs-together standing model.
    speed : float
        The gait's target speed, m/s.
    time : numpy.ndarray
        (N,), s.
    state : numpy.ndarray
        (N, 2n), walker coordinates in the frame of that sample's stance leg.
    torque : numpy.ndarray
        (N, n − 1), N m.
    grf : numpy.ndarray
        (N, 2), (F_T, F_N) at the stance foot in single support, N.
    stance_foot_x : numpy.ndarray
        (N,), the stance foot's world x, m.
    stance_is_first_leg : numpy.ndarray
        (N,) bool: the stance leg is the URDF's first leg (its ``stance_*`` links).
    phase : numpy.ndarray
        (N,) str: "walk" or "stop step".
    impacts : list of (float, ImpactResult)
        Each impact with its time: the walking impacts, then the stopping
        touchdown (a :class:`StoppingImpactResult`).
    events : list of (float, str, str)
        (time, kind, detail); kinds "stop command", "extra step", "impact",
        "standing plan", "touchdown", "hand-over".
    stop_command_time : float
        t_c, s.
    touchdown_time : float
        t_g, s.
    extra_steps : int
        Walking steps taken after the stop command because it came too late
        (when still too fast at the start of a step, on the next slower
        built-in gait; see ``events``).
    plan : StoppingPlan
        The stopping step that was taken (its solve time, predictions).
    rejected_plans : list of StoppingPlan
        The attempts put off by a step, in order: no stopping step (too
        late), its simulated step refused (it fell or left the cone), or no
        standing recovery from its hand-over.
    leg_mismatch : LegMismatch
        The legs' difference at t_g⁻ (before the touchdown), rad and rad/s.
    handover_state : numpy.ndarray
        The standing state at t_g⁺ (2(k + 1),).
    handover_torque : numpy.ndarray
        The actuators' torques carried over to the standing model, N m.
    standing_check : StandingCheck or None
        The standing recovery checked at the stop command from the simulated
        stopping step's hand-over: the oracle's plan (the MPC's start plan)
        and, when it found none, the MPC rehearsed from the straight line;
        None when not asked for.
    step_gaits : tuple of Gait
        The gait of each step from the walk's start, the stopping step last
        (the gait it was commanded in: its walking part before t_c and its
        HZD gains); a step that changes gait walks a blend of the two.
    push : WalkingPush or None
        The push on the hip during the walk (its force is in ``grf``'s
        balance: the GRF is m (c̈ − g) less the push).
    """

    walker: Walker
    biped: StandingModel
    speed: float
    time: np.ndarray
    state: np.ndarray
    torque: np.ndarray
    grf: np.ndarray
    stance_foot_x: np.ndarray
    stance_is_first_leg: np.ndarray
    phase: np.ndarray
    impacts: list
    events: list
    stop_command_time: float
    touchdown_time: float
    extra_steps: int
    plan: StoppingPlan
    rejected_plans: list
    leg_mismatch: LegMismatch
    handover_state: np.ndarray
    handover_torque: np.ndarray
    standing_check: StandingCheck | None
    step_gaits: tuple
    push: WalkingPush | None

    def __repr__(self) -> str:
        return (
            f"<{type(self).__name__} {self.walker.name} at {self.speed} m/s, stop command at"
            f" {self.stop_command_time:.3f} s, {self.extra_steps} extra step(s), touchdown at"
            f" {self.touchdown_time:.3f} s>"
        )

    @property
    def standing_plan(self) -> OracleVerdict | None:
        """The oracle's standing plan from the hand-over (``standing_check.plan``), None when
        not asked for."""
        return None if self.standing_check is None else self.standing_check.plan

    @property
    def cone_margin(self) -> np.ndarray:
        """(N,) signed distance of the GRF to the cone's boundary before the hand-over, N."""
        cone = self.walker.friction_cone
        return np.array([cone.margin(force) for force in self.grf])

    @property
    def min_impulse_margin(self) -> float:
        """Lowest impulse margin of the run's impacts (:func:`impulse_margin`), N s."""
        mu = self.walker.friction_cone.mu
        return float(min(impulse_margin(impact, mu) for _, impact in self.impacts))

    @property
    def impacts_admissible(self) -> bool:
        """Every impact without slip or rebound (walking: the old stance foot also lifts)."""
        mu = self.walker.friction_cone.mu
        return all(impact.is_admissible(mu) for _, impact in self.impacts)


@dataclass(repr=False)
class TerminationResult(StopRecord):
    """The whole run of :func:`gaitstop.terminate`: walking, the stopping step, standing.

    The fields of :class:`StopRecord`, and the standing part. On MuJoCo
    (``mujoco_stop`` set) the walk's samples are still the pinned walker's
    (the plan the controllers followed there), the hand-over is the MuJoCo
    walker's (:func:`gaitstop.termination.mujoco_stop.with_mujoco_handover`)
    and the MuJoCo walk itself is ``mujoco_stop``.

    Attributes
    ----------
    standing : StabilizeResult
        The standing controller's run from ``handover_state``, its time from
        0 at t_g.
    mujoco_stop : MujocoStop or None
        The walk and the stopping step replayed on the MuJoCo walker, whose
        hand-over the standing part started from; None on the pinned plant.
    """

    standing: StabilizeResult
    mujoco_stop: MujocoStop | None = None

    @classmethod
    def from_record(
        cls,
        record: StopRecord,
        standing: StabilizeResult,
        mujoco_stop: MujocoStop | None = None,
    ) -> TerminationResult:
        """The result of a walk to the stop followed by the standing run ``standing``."""
        return cls(
            **{f.name: getattr(record, f.name) for f in fields(StopRecord)},
            standing=standing,
            mujoco_stop=mujoco_stop,
        )

    def __repr__(self) -> str:
        return (
            f"<TerminationResult {self.walker.name} at {self.speed} m/s: {self.outcome},"
            f" {self.extra_steps} extra step(s); .summary() for the events>"
        )

    @property
    def min_cone_margin(self) -> float:
        """Lowest GRF margin of the whole run (walking, stopping step, standing), N."""
        return float(min(np.min(self.cone_margin), np.min(self.standing.cone_margin)))

    @property
    def mujoco_walk_slipped(self) -> bool:
        """The MuJoCo walk or its stopping touchdown slipped 1 mm or more (False when pinned)."""
        return self.mujoco_stop is not None and not self.mujoco_stop.within_slip_bound

    @property
    def success(self) -> bool:
        """Upright at the end, the GRF in the cone at every instant and at every impact.

        The standing part's own success (converged, contact held, slip under
        1 mm on a free foot), every walking and stopping-step GRF strictly
        inside the cone, every impact admissible; on MuJoCo also the walk and
        the stopping touchdown there slipping less than 1 mm
        (:data:`gaitstop.termination.mujoco_stop.SLIP_BOUND`).
        """
        return bool(
            self.standing.success
            and np.min(self.cone_margin) > 0.0
            and self.impacts_admissible
            and self.min_impulse_margin > 0.0
            and not self.mujoco_walk_slipped
        )

    @property
    def outcome(self) -> str:
        """ "upright", or the first thing that went wrong."""
        if np.min(self.cone_margin) <= 0.0:
            first = float(self.time[np.argmax(self.cone_margin <= 0.0)])
            return f"GRF outside the cone before the hand-over (t = {first:.3f} s)"
        if not self.impacts_admissible or self.min_impulse_margin <= 0.0:
            return "an impact outside the cone"
        if self.mujoco_walk_slipped:
            return f"slipped {1e3 * self.mujoco_stop.slip:.2f} mm walking or landing on MuJoCo"
        standing = self.standing
        if standing.success:
            return "upright"
        if standing.outcome == "fell":
            return f"fell while standing ({standing.fall_cause})"
        if standing.outcome == "converged":
            return f"upright but slipped {1e3 * standing.max_slip:.2f} mm"
        return f"not upright ({standing.outcome})"

    @property
    def time_to_standstill(self) -> float | None:
        """From the stop command t_c until ‖x − x*‖ < 1e-2 for good, s (None: never)."""
        settle = self.standing.time_to_settle(STANDSTILL_TOLERANCE)
        if settle is None:
            return None
        return float(self.touchdown_time - self.stop_command_time + settle)

    def summary(self) -> str:
        """A short human-readable account of the run."""
        mismatch = self.leg_mismatch
        standstill = self.time_to_standstill
        stopping = self.touchdown_time - self.stop_command_time
        lines = [
            f"{self.walker.name} at {self.speed} m/s: {self.outcome}",
            *(f"  t = {t:.3f} s  {kind}: {detail}" for t, kind, detail in self.events),
            f"stopping step: {self.plan.status}, solved in {self.plan.solve_time:.2f} s "
            f"({self.plan.iterations} iterations), {stopping:.3f} s from the stop command to"
            " the touchdown",
            f"legs at t_g: max |Δq| {mismatch.max_angle:.2e} rad, max |Δq̇| "
            f"{mismatch.max_velocity:.3f} rad/s",
            f"minimum cone margin {self.min_cone_margin:.2f} N, impulses "
            f"{self.min_impulse_margin:.4f} N s",
            "time to standstill: "
            + ("not reached" if standstill is None else f"{standstill:.3f} s"),
        ]
        on_mujoco = self.mujoco_stop
        if on_mujoco is not None:
            lines.append(
                f"on MuJoCo: stance foot slipped {1e3 * on_mujoco.max_slip:.2f} mm walking, the"
                f" landing foot {1e3 * on_mujoco.touchdown_slip:.2f} mm (max |F_T/F_N|"
                f" {on_mujoco.max_touchdown_ratio:.2f}), feet {1e3 * on_mujoco.feet_apart:.1f} mm"
                " apart at the touchdown"
            )
        return "\n".join(lines)
