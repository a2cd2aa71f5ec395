"""The MPC at two margin levels, the level of a run chosen from a plan's evidence.

The MPC plans, and its safety filter holds, a cone tightened for the model's
uncertainty (:func:`~gaitstop.control.margins.uncertainty_margins`). RABBIT's
default (±10 % mass, 0.05 in μ) plans with μ_c 0.23 where the ground's μ is
0.3: that keeps its recoveries on a ground of μ 0.25 told 0.3, and it loses
the states whose only recoveries use the friction between
(``scripts/results/margins_rabbit.md``). One margin cannot do both, so a run
picks its level at reset from a level source's evidence (a
:class:`LevelSource`: the oracle from the very state, or the nearest plans of
two recovery libraries, :mod:`gaitstop.oracle.library`):

- the **robust** MPC (the settings' uncertainties) where a plan inside the
  robust cone is the evidence: a recovery that keeps the robust cone exists,
  and the run keeps the robustness the margins buy;
- else the **light** MPC (:data:`LIGHT_UNCERTAINTY`), from the source's plan
  inside the light cone when there is one, else from the straight line: no
  recovery inside the robust cone was found, so holding it would only bend
  the plan away from the recoveries there are.

Each MPC keeps its own compiled planner and filter (both built at
construction, so no run waits for a compile). :class:`GradedMPC` takes the
level from a source at reset; :class:`SelfGradedMPC` decides it on line from
the two levels' own plans, with no source to ask. Measured on RABBIT's 62
oracle-recoverable states of the first 30 per level of the sweep, with the
oracle as the source (``library_rabbit.md``): all 62 recovered against the
robust MPC's 55. On the whole committed sweep (``sweep_rabbit.md``, 84
oracle-recoverable states) the self-graded MPC recovers 75 against the
robust MPC's 73 and keeps at least 22 of 24 under every goal perturbation.
The light level is not zero: with no margin at all the filter holds the
GRF on the cone's boundary and RABBIT's MPC slipped within 10 ms from each
of the 7 states tried.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np

from gaitstop.control.fall_evidence import ApproachingFall
from gaitstop.control.mpc import MPCController, MPCSettings
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError
from gaitstop.model.kinematic_falls import KinematicFalls
from gaitstop.model.time_scale import time_scale
from gaitstop.protocols import Switch

ROBUST, LIGHT = "robust", "light"
LEVELS = (ROBUST, LIGHT)
LIGHT_UNCERTAINTY = (0.02, 0.02)
"""(relative mass and inertia error, error of μ) of the light level: on RABBIT μ_c 0.276 and
F_N ≥ 6.7 N, about the oracle's own 5 N inside the true cone."""


def light_settings(
    settings: MPCSettings, uncertainty: tuple[float, float] = LIGHT_UNCERTAINTY
) -> MPCSettings:
    """The robust level's settings with the light level's uncertainties (each at most the
    robust level's own)."""
    return replace(
        settings,
        mass_uncertainty=min(uncertainty[0], settings.mass_uncertainty),
        friction_uncertainty=min(uncertainty[1], settings.friction_uncertainty),
    )


class LevelSource(Protocol):
    """What chooses a run's margin level and start plan."""

    def level(self, x0: np.ndarray) -> tuple[str, Plan | None]:
        """(:data:`ROBUST` or :data:`LIGHT`, the start plan inside that level's cone or None)."""


class _TwoLevels:
    """A robust and a light MPC of one robot, one of them in command (:attr:`active`)."""

    def __init__(self, robust: MPCController, light: MPCController):
        if robust.library is not None or light.library is not None:
            raise SettingError("library", "an MPC's own", "the start plan is the level source's")
        if robust.biped is not light.biped:
            raise SettingError("light", "another model", "both levels control the same model")
        if light.margins.friction_coefficient < robust.margins.friction_coefficient:
            raise SettingError(
                "light", light.margins.friction_coefficient, "a cone no tighter than the robust"
            )
        self.robust, self.light = robust, light
        self.active, self.level = robust, ROBUST

    @property
    def mode(self) -> str:
        """The running level's mode (the planner's command, or the filter's)."""
        return self.active.mode

    @property
    def lyapunov(self) -> float:
        """The running level's V (nan: the MPC has none)."""
        return self.active.lyapunov

    @property
    def log(self):
        """The running level's record of the run."""
        return self.active.log

    @property
    def planner_time(self) -> float:
        """Seconds the running level's simulated planner took in the last step."""
        return self.active.planner_time

    @property
    def start_plan(self) -> Plan | None:
        """The running level's start plan."""
        return self.active.start_plan


class GradedMPC(_TwoLevels):
    """Two MPCs of one robot, at a robust and a light margin level (see the module docstring).

    Parameters
    ----------
    robust, light : MPCController
        The two levels (without libraries: the start plan is the source's); the light
        one's cone no tighter than the robust one's.
    levels : LevelSource

    Attributes
    ----------
    level : str
        The running level, :data:`ROBUST` or :data:`LIGHT`.
    active : MPCController
        The running level's MPC.
    """

    def __init__(self, robust: MPCController, light: MPCController, levels: LevelSource):
        super().__init__(robust, light)
        self.levels = levels

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0, at the level its source chooses."""
        self.level, plan = self.levels.level(x0)
        if self.level not in LEVELS:
            raise SettingError("level", self.level, f"a level source answers one of {LEVELS}")
        self.active = self.robust if self.level == ROBUST else self.light
        self.active.reset(x0, torque0)
        self.active.start_plan = plan

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The running level's torque command at time t for the measured state x, N m."""
        return self.active.command(t, x)


class SelfGradedMPC(_TwoLevels):
    """Both levels plan from every measurement; the light one takes over when the robust
    plan's predicted fall is approaching (the level decided in real time).

    The robust MPC commands the robot and the light one plans beside it as
    its shadow (the same measurements, the robust level's actuator state:
    :meth:`~gaitstop.control.mpc.MPCController.follow`). The robust planner
    checks each of its plans node by node for the falls the plants call from
    a configuration alone (:class:`~gaitstop.model.kinematic_falls.KinematicFalls`:
    toppled, a ground strike, a joint past its range), as part of the replan
    (:attr:`~gaitstop.control.mpc.MPCController.appraise`: beside the loop
    when the planner is, its time the planner's). After a replan of either
    level, once the startup iterations have refined the first plans from the
    straight line, the check's verdict is judged. A single plan's fall is weak
    evidence: most recede as the horizon moves on. The light MPC takes
    command for the rest of the run once the fall is approaching
    (:class:`~gaitstop.control.fall_evidence.ApproachingFall`: shown by every
    replan for half the robot's time scale, T/2, 0.13 s on RABBIT, and not
    receding in time). Whether the light plan shows a fall too is not asked:
    the light cone contains the robust one, so its plans have every recovery
    the robust level has and more, and its shadow plan, made from the robust
    run's states, shows falls its own run avoids. No oracle and no library is
    asked: until the decision the shadow replans too (it plans, with no
    filter: :meth:`~gaitstop.control.mpc.MPCController.plan_only`), through
    the startup in the same periods as the robust level, after it in the
    periods between the robust level's replans (a period where the robust
    level replans, the shadow only observes:
    :meth:`~gaitstop.control.mpc.MPCController.observe`), so no period after
    the startup computes two replans. The robust level is kept for good, and
    the shadow stops, once a whole planning horizon (0.72 s on RABBIT) has
    passed since a robust plan last showed a fall: the run has lived through
    the span a plan can see with none in sight. Until then, a robust plan that
    is not finite (its iterations diverged, so the robust MPC would run on its
    straight line and the LQR gain) hands command over at once when the light
    plan is finite: the robust level has no plan at all. On ANYmal B, whose
    body carries most of its mass, the robust planner diverges from the
    straight line within its first replans while the light one does not.

    Measured on RABBIT's committed sweep (``scripts/results/sweep_rabbit.md``):
    75 of the 84 oracle-recoverable states against the robust MPC's 73, every
    goal perturbation kept on at least 22 of 24 (stop 40's rule, a single
    plan's fall where the light plan showed none, recovered 77 but kept 19 of
    24 under its measured latency and 21 on μ 0.25: it handed over on
    falls that were not coming), 74 of 75 held on MuJoCo, and 1 of 87
    outcomes flipped between the plants. The rule and its span were chosen on
    other states (``scripts/results/fall_evidence_rabbit.md``).

    Parameters
    ----------
    robust, light : MPCController
        The two levels (without libraries); the light one's cone no tighter than the
        robust one's.

    Attributes
    ----------
    level : str
        The level in command, :data:`ROBUST` or :data:`LIGHT`.
    active : MPCController
    switch_time : float or None
        When the light level took command in this run (None: it did not).
    decision_time : float or None
        When the robust level was kept for the rest of the run (None: not yet, or the
        light level took command).
    horizon : float
        The robust planner's horizon, s.
    evidence : ApproachingFall
        Whether the robust plans' predicted fall is approaching.
    """

    def __init__(self, robust: MPCController, light: MPCController):
        super().__init__(robust, light)
        self.falls = KinematicFalls(robust.biped)
        robust.appraise = self._first_fall  # checked by the planner, with each robust plan
        self.horizon = float(np.sum(robust.settings.intervals))
        self.evidence = ApproachingFall(0.5 * time_scale(robust.biped), robust.period)
        self._startup = (robust.settings.startup_iterations - 0.5) * robust.period
        self.reset(robust.biped.equilibrium, robust.biped.equilibrium_input)

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0, the robust level in command."""
        self.robust.reset(x0, torque0)
        self.light.reset(x0, torque0)
        self.active, self.level = self.robust, ROBUST
        self.switch_time: float | None = None
        self.decision_time: float | None = None
        self._start: float | None = None
        self._last_fall = 0.0
        self._judged: tuple = (None, None)
        self._shadow_time = 0.0
        self.evidence.reset()

    @property
    def planner_time(self) -> float:
        """Seconds the simulated planners took in the last step: the level in command's, and
        the shadow's while it plans (a planner's, not the loop's)."""
        return self.active.planner_time + self._shadow_time

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The level in command's torque command at time t for the measured state x, N m."""
        self._shadow_time = 0.0
        if self.level == LIGHT:
            return self.light.command(t, x)
        if self._start is None:
            self._start = self._last_fall = t
        last = self.robust.plan
        command = self.robust.command(t, x)
        if self.decision_time is not None:
            return command
        started = t - self._start >= self._startup
        if started and self.robust.plan is not last:
            self.light.observe(t, x)  # the robust level replanned: the shadow's turn is next
        else:
            self.light.plan_only(t, x)  # its commands are nobody's: no filter
            self._shadow_time = self.light.planner_time
        self.light.follow(self.robust)
        plans = (self.robust.plan, self.light.plan)
        fresh = any(plan is not judged for plan, judged in zip(plans, self._judged))
        if self.robust.plan is not last and self._diverged():
            self._hand_over(t, "the robust plan diverged (not finite), the light one did not")
        elif fresh and started:
            self._judged = plans
            self._judge(t)
        if self.level == ROBUST and t - self._last_fall >= self.horizon:
            self.decision_time = t  # a horizon without a fall in the robust plan
        return command

    def _first_fall(self, configurations: np.ndarray, times: np.ndarray):
        """The robust planner's appraisal of a new plan: its first fall node (see
        :meth:`~gaitstop.model.kinematic_falls.KinematicFalls.first_fall`), or None."""
        return self.falls.first_fall(configurations)

    def predicted_fall(self) -> tuple[tuple[float, float], str, str] | None:
        """The robust plan's first fall: ((its time, s, the interval of the node that shows
        it, s), cause, what shows it), or None (no fall, or no plan yet)."""
        plan = self.robust.plan
        if plan is None or plan.appraisal is None:
            return None
        node, cause, what = plan.appraisal
        return (plan.times[node + 1], plan.times[node + 1] - plan.times[node]), cause, what

    def _judge(self, t: float) -> None:
        """Hand command to the light level once the robust plan's fall is approaching."""
        fall = self.predicted_fall()
        if fall is None:
            self.evidence.observe(t, None)
            return
        self._last_fall = t
        (at, interval), cause, what = fall
        if not self.evidence.observe(t, (at, interval)) or self.light.plan is None:
            return
        since = t - self.evidence.streak_start
        self._hand_over(
            t,
            f"the robust plans have shown a fall for {since:.3f} s,"
            f" not receding: a {cause} in {at - t:.3f} s ({what})",
        )

    def _diverged(self) -> bool:
        """Whether the robust plan is not finite (its iterations diverged: the MPC would run
        on its straight line) while the light level has a finite plan."""
        robust, light = self.robust.plan, self.light.plan
        return (
            robust is not None
            and not np.isfinite(robust.cost)
            and light is not None
            and bool(np.isfinite(light.cost))
        )

    def _hand_over(self, t: float, why: str) -> None:
        """The light level takes command at t for the rest of the run."""
        reason = f"level robust -> light: {why}"
        self.robust.log.switches.append(Switch(t, self.robust.mode, self.light.mode, reason))
        self.light.log = self.robust.log  # one record of the run
        self.active, self.level, self.switch_time = self.light, LIGHT, t
