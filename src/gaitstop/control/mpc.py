"""The deployable recovery controller: receding-horizon iLQR with a safety filter.

Every replanning period (3 ms by default) the plan is moved to the new
grid (:func:`planner_grid`, fine first, 0.72 s long) and improved by two
iterations of the compiled iLQR (:class:`~gaitstop.ddp.compiled_ilqr.CompiledILQR`,
multiple shooting) from the measured state:
the real-time-iteration scheme, where the warm start carries the work of
earlier periods and each period's computation is bounded by its iterations.
At the start of a run the plan, from a straight-line guess, is improved at
every control period for ``startup_iterations`` periods (anytime planning:
the first commands come from the first, rough plans, none waits for a
converged one); with ``latency="measured"`` each period's compute time is
paid in the simulation like any other.

Between replans each 1 ms command is the plan's feedback policy,
``u = u_j + K_j (z − z̄(t))`` with ``z = (x, τ̂)`` and z̄ the plan interpolated
in time, and then passes the proxsuite safety filter
(:class:`~gaitstop.control.safety_filter.SafetyFilter`), which keeps the GRF
predicted at the next instant inside the tightened cone. The plan keeps the
same cone through relaxed barriers; both are sized from the model's
uncertainty (:func:`~gaitstop.control.margins.uncertainty_margins`).
τ̂ is the controller's estimate of the actual torques, advanced through the
actuator model after every command; the controller never reads the plant.
With ``measurement_noise`` set, x is an extended Kalman filter's estimate
(:mod:`gaitstop.control.estimator`), not the raw measurement.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg import solve_discrete_are

from gaitstop.control.estimator import StateEstimator
from gaitstop.control.margins import ConeMargins, uncertainty_margins
from gaitstop.control.mpc_problem import PlannerWeights, standing_problem, standing_rows
from gaitstop.control.multipliers import RowMultipliers
from gaitstop.control.plan import Plan, PlanLibrary
from gaitstop.control.safety_filter import SafetyFilter
from gaitstop.ddp.compiled_ilqr import CompiledILQR
from gaitstop.ddp.solver import RegularisationSchedule, SolverOptions
from gaitstop.errors import SettingError
from gaitstop.model.actuator import THESIS_BANDWIDTH, ActuatorModel
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin
from gaitstop.model.time_scale import planning_ratio, speed_ratio
from gaitstop.numbers import check_field_types, is_real
from gaitstop.protocols import ControllerLog, DDPActivation, Switch

PLANNER, FILTER = "MPC", "filter"
PLANNING = ("inline", "simulated", "thread")
CONSTRAINTS = ("barriers", "multipliers")
MPC_MODES = (PLANNER, FILTER)
LINE_SEARCH_STEPS = (1.0, 0.5, 0.25, 0.1, 0.03)
REGULARISATION_CEILING = 1e4
"""Past this μ the plan is kept and the schedule starts again (a receding horizon moves on)."""


def planner_grid() -> tuple:
    """The default planner intervals: 4 × 5 ms, 6 × 10 ms, 8 × 20 ms, 12 × 40 ms (0.72 s).

    Fine first: the GRF moves within milliseconds of a torque change (the
    actuators reach 26 % of a step in 10 ms), and the plan keeps the cone at
    its nodes only.
    """
    return (0.005,) * 4 + (0.01,) * 6 + (0.02,) * 8 + (0.04,) * 12


@dataclass(frozen=True)
class MPCSettings:
    """Tuning of the MPC.

    Attributes
    ----------
    intervals : tuple of float
        Lengths of the planner's intervals, s (:func:`planner_grid`).
    replan_period : float
        s between replans (a whole number of control periods).
    startup_iterations : int
        Control periods at the start of a run with a replan (``iterations`` each).
    iterations : int
        iLQR iterations in every replan. Two: measured on RABBIT's basin with
        nudged twins (``scripts/results/planner_variants_rabbit.md``) one
        iteration recovered 304 of 393 runs with 21 of 131 states on a knife
        edge (recovered from some twins 1e-6 apart, not others), two 326 with
        5, three 325 with 7 at half as much again of the replan's time: the
        plan one iteration leaves is far enough from its optimum that the
        closed loop follows whichever side of a constraint it lands on.
    weights : PlannerWeights
    mass_uncertainty : float
        Relative mass and inertia error the cone margins allow for.
    friction_uncertainty : float
        Error of μ the margins allow for.
    measurement_noise : float
        σ of the state measurement's noise (rad, rad/s): above 0 the MPC plans
        from the estimate of an extended Kalman filter
        (:class:`~gaitstop.control.estimator.StateEstimator`, its model error
        the ``mass_uncertainty``); 0 uses the measurement as it is.
    planning : str
        ``"inline"``: each replan runs inside the control step that asks for it
        (with ``latency="measured"`` that step's command waits for it);
        ``"simulated"``: the planner runs beside the loop, simulated — a plan
        becomes usable its measured compute time after its measurement, the
        loop meanwhile following the last plan (before the first: the
        planner's LQR at x*); ``"thread"``: the same with the planner in a
        thread, for deployment (the loop never waits for it).
    constraints : str
        How the plan keeps its rows: ``"barriers"``, relaxed log barriers
        alone on every row (the tightened cone, torque and joint limits,
        ground clearance); ``"multipliers"``, beside them an augmented
        Lagrangian on the joint limits and the ground clearance whose
        multipliers are updated at every replan
        (:mod:`gaitstop.control.multipliers`), so a kinematic row a plan
        crosses is held more firmly replan by replan. Measured on RABBIT's
        basin with nudged twins, both with one iteration per replan, it
        recovered no more than the barriers (297 against 304 of 393 runs,
        ground strikes 41 against 43: ``planner_variants_rabbit.md`` of
        stop 33), so it is not the default.
    """

    intervals: tuple = field(default_factory=planner_grid)
    replan_period: float = 0.003
    startup_iterations: int = 10
    iterations: int = 2
    weights: PlannerWeights = field(default_factory=PlannerWeights)
    mass_uncertainty: float = 0.1
    friction_uncertainty: float = 0.05
    measurement_noise: float = 0.0
    planning: str = "inline"
    constraints: str = "barriers"

    def __post_init__(self):
        check_field_types(self)
        if self.planning not in PLANNING:
            raise SettingError("planning", self.planning, f"choose from {PLANNING}")
        if self.constraints not in CONSTRAINTS:
            raise SettingError("constraints", self.constraints, f"choose from {CONSTRAINTS}")
        if not (np.isfinite(self.measurement_noise) and self.measurement_noise >= 0.0):
            raise SettingError(
                "measurement_noise", self.measurement_noise, "must be finite and >= 0"
            )
        for name in ("startup_iterations", "iterations"):
            value = getattr(self, name)
            if not (isinstance(value, (int, np.integer)) and value >= 1):
                raise SettingError(name, value, "a whole number >= 1")
        intervals = np.asarray(self.intervals, dtype=float)
        if (
            intervals.ndim != 1
            or intervals.size < 1
            or not np.all(np.isfinite(intervals) & (intervals > 0))
        ):
            raise SettingError("intervals", self.intervals, "one or more finite lengths > 0 s")
        if not (np.isfinite(self.replan_period) and 0.0 < self.replan_period <= intervals.sum()):
            raise SettingError(
                "replan_period",
                self.replan_period,
                f"must be > 0 s and within the horizon ({intervals.sum():.3g} s)",
            )

    @property
    def horizon(self) -> int:
        """N, the number of intervals."""
        return len(self.intervals)

    @classmethod
    def for_robot(
        cls, biped: StandingModel, actuator_bandwidth: float = THESIS_BANDWIDTH, **given
    ) -> MPCSettings:
        """The default settings carried to ``biped``'s time scales, then ``given`` fields.

        With λ = T_RABBIT / T (:func:`gaitstop.model.time_scale.speed_ratio`):
        the velocity weight is divided by λ² (the same trade-off between angle
        error and velocity in the robot's own time), and the planner's
        intervals by min(λ, a / a_RABBIT)
        (:func:`~gaitstop.model.time_scale.planning_ratio`): the same horizon
        in units of the slower of √(ℓ/g) and the actuators' 1/a (by λ alone, a
        small robot's horizon fell below what its actuators need: the double
        pendulum's 0.31 s plan settled on a bent equilibrium; 0.61 s recovers
        it). The cone margins already come from the robot
        (:func:`~gaitstop.control.margins.uncertainty_margins`). On RABBIT with
        its actuators both ratios are 1 exactly and these are the defaults.
        On a flat foot the terminal LQR prices the barriers too
        (``terminal_barriers``): the ankle's torque moves the centre of
        pressure, and a terminal cost that leaves τ free lets a plan end with
        the pressure at an edge (``scripts/results/robots.md``; without it 2 of the
        5 goal humanoids recover the standard push, with it 4), and its barriers
        stay recentred (banded ones have no curvature at x* to price).
        """
        rate = speed_ratio(biped)
        planning = planning_ratio(biped, actuator_bandwidth)
        tuned = cls()
        scaled = cls(
            intervals=tuple(interval / planning for interval in tuned.intervals),
            weights=replace(
                tuned.weights,
                velocity=tuned.weights.velocity / rate**2,
                terminal_barriers=biped.is_flat_footed,
                banded_barriers=not biped.is_flat_footed,
            ),
        )
        return replace(scaled, **given)


@dataclass
class _Plan:
    times: np.ndarray
    xs: np.ndarray
    us: np.ndarray
    gains: np.ndarray
    cost: float  # the plan's cost, ∞ when the iterations diverged (the plan is the reference)
    multipliers: np.ndarray | None = None
    appraisal: object = None  # what MPCController.appraise made of it, when it was planned

    def locate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Interval index and fraction of each time in ``t`` (clamped to the plan)."""
        t = np.clip(t, self.times[0], self.times[-1])
        j = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.us.shape[0] - 1)
        fraction = (t - self.times[j]) / (self.times[j + 1] - self.times[j])
        return j, np.clip(fraction, 0.0, 1.0)

    def locate_one(self, t: float) -> tuple[int, float]:
        """:meth:`locate` of one time, in scalars (the control step's; a tenth of the cost)."""
        times = self.times
        t = min(max(t, times[0]), times[-1])
        j = min(max(int(np.searchsorted(times, t, side="right")) - 1, 0), self.us.shape[0] - 1)
        fraction = (t - times[j]) / (times[j + 1] - times[j])
        return j, min(max(float(fraction), 0.0), 1.0)


@dataclass
class _Pending:
    """A replan in flight: whether it is usable at a time, and its (plan, record)."""

    ready: Callable[[float], bool]
    result: Callable[[], tuple]


class MPCController:
    """Receding-horizon iLQR to x* with a proxsuite safety filter (a Controller).

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
        Finite bandwidth: the plan models the actuators' lag.
    period : float
        Control period, s.
    settings : MPCSettings, optional
    start_plan : Plan, optional
        A plan to x* from (near) the run's initial state, for instance the
        oracle's computed ahead from a predicted state: the first replan of a
        run improves it and the straight line alike and keeps the cheaper (a
        plan from a prediction the run's state has left can be the worse
        start).
    start_plan_time : float
        s into the run from which the start plan can be used (an asynchronous
        planner's compute time; 0: at once). Until then the MPC plans from
        the straight line; the first replan after it improves the start plan,
        sampled from that time on, beside the MPC's own plan and keeps the
        cheaper.
    library : PlanLibrary, optional
        Plans computed ahead (:class:`~gaitstop.oracle.library.RecoveryLibrary`):
        at every reset the start plan is the one nearest the initial state.

    Attributes
    ----------
    start_plan : Plan or None
    start_plan_time : float
    library_distance : float
        Scaled distance from the run's initial state to the library plan's start
        (∞ without a library).
    margins : ConeMargins
        The tightened cone of the plan and the filter.
    planner_time : float
        s of the last command spent on a replan that runs beside the loop
        (``planning="simulated"``; 0 otherwise).
    appraise : callable or None
        ``appraise(configurations, times)``, called by the planner on each new
        plan (its (N, n) configurations at nodes 1..N as the plants report
        angles, and its N + 1 node times): what it returns is kept as the
        plan's ``appraisal``, and its time is the replan's. None (default):
        no appraisal.
    mode : str
        ``"MPC"``, or ``"filter"`` when the filter changed the command.
    log : ControllerLog
        Mode switches, and every replan as an activation (iterations, time, cost).

    Raises
    ------
    SettingError
        Ideal actuators, or an interval that is not a whole number of periods.
    """

    def __init__(
        self,
        biped: StandingModel,
        actuators: ActuatorModel,
        period: float,
        settings: MPCSettings | None = None,
        start_plan: Plan | None = None,
        library: PlanLibrary | None = None,
        start_plan_time: float = 0.0,
    ):
        self.biped, self.actuators, self.period = biped, actuators, period
        self.start_plan = start_plan
        if not (is_real(start_plan_time) and start_plan_time >= 0.0):
            raise SettingError("start_plan_time", start_plan_time, "a finite time >= 0 s")
        self.start_plan_time = float(start_plan_time)
        self.library = library
        self.settings = settings = settings or MPCSettings.for_robot(
            biped, actuator_bandwidth=actuators.bandwidth
        )
        if actuators.ideal:
            raise SettingError(
                "actuator_bandwidth", actuators.bandwidth, "the MPC models the actuator lag: finite"
            )
        ratio = settings.replan_period / period
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise SettingError(
                "replan_period",
                settings.replan_period,
                f"a whole number of control periods ({period} s)",
            )
        self.intervals = np.asarray(settings.intervals, dtype=float)
        self.offsets = np.concatenate([[0.0], np.cumsum(self.intervals)])
        self.parameters = np.concatenate([self.intervals, self.intervals[-1:]])[:, None]
        self.margins: ConeMargins = uncertainty_margins(
            biped, settings.mass_uncertainty, settings.friction_uncertainty
        )
        holding = settings.constraints == "multipliers"
        twin = SymbolicTwin(biped.pin_model, biped.is_flat_footed) if holding else None
        problem = standing_problem(
            biped,
            actuators,
            self.margins,
            settings.horizon,
            self.intervals[-1],
            settings.weights,
            twin,
            multipliers=holding,
        )
        self.multipliers: RowMultipliers | None = None
        if holding:
            pieces = standing_rows(biped, actuators, self.margins, settings.weights, twin)
            penalty = settings.weights.multiplier_penalty
            self.multipliers = RowMultipliers(pieces, settings.horizon, penalty)
        self.options = SolverOptions(line_search_steps=LINE_SEARCH_STEPS)
        self.solver = CompiledILQR(problem, self.options)
        self.filter = SafetyFilter(
            biped, actuators, period, self.margins.contact_inequalities(biped)
        )
        self.z_star = np.concatenate([biped.equilibrium, biped.equilibrium_input])
        self.lqr_gain = self._lqr_gain(problem)
        self._executor: ThreadPoolExecutor | None = None
        self._pending: _Pending | None = None
        self.appraise: Callable[[np.ndarray, np.ndarray], object] | None = None
        self.estimator = (
            StateEstimator(biped, period, settings.measurement_noise, settings.mass_uncertainty)
            if settings.measurement_noise > 0.0
            else None
        )
        self.reset(biped.equilibrium, biped.equilibrium_input)

    def _lqr_gain(self, problem) -> np.ndarray:
        """K∞ of the planner's own LQR at (z*, u*), as the policy's ``−K``."""
        u_star = self.biped.equilibrium_input
        held = np.zeros(problem.np - 1)  # no multiplier holds a row at x*
        node = problem.node(self.z_star, u_star, np.r_[self.intervals[-1], held])
        A, B = np.array(node[1]), np.array(node[2])
        Q, R = np.array(node[6]), np.array(node[7])
        P = solve_discrete_are(A, B, Q + 1e-9 * np.eye(A.shape[0]), R)
        return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0 (no plan yet; with a library,
        its plan nearest x0 as the start plan)."""
        self.library_distance = np.inf
        if self.library is not None:
            self.start_plan, self.library_distance = self.library.nearest(x0)
        self._turns = self.biped.turns(x0)
        self.torque = np.asarray(torque0, dtype=float).copy()
        self.plan: _Plan | None = None
        self.schedule = RegularisationSchedule(self.options)
        self.mode = PLANNER
        self.lyapunov = np.nan
        self.log = ControllerLog(activations={mode: 0 for mode in MPC_MODES})
        self.log.activations[PLANNER] = 1
        self._startup_left = self.settings.startup_iterations
        self._start_offered = False
        self.filter.reset()
        self._estimating = False
        self._applied = self.torque.copy()
        self.planner_time = 0.0
        if self._pending is not None:
            self._pending.result()  # a planner thread's replan of the last run: let it finish
        self._pending = None

    def _references(self, t: float, z: np.ndarray) -> list[tuple]:
        """The warm starts a replan at t improves (it keeps the cheapest result).

        The MPC's own (:meth:`_reference`), and once, at the first replan from
        :attr:`start_plan_time` on, the start plan at the new nodes (its end
        held beyond).
        """
        references = [self._reference(t, z)]
        if (
            self.start_plan is not None
            and not self._start_offered
            and t >= self.start_plan_time - 0.5 * self.period
        ):
            self._start_offered = True
            gains = np.tile(self.lqr_gain, (self.settings.horizon, 1, 1))
            references.append((*self._start_reference(t + self.offsets, z), gains))
        return references

    def _reference(self, t: float, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The warm start at time t: the last plan at the new nodes, or a straight line.

        Without a plan, the straight line (:meth:`_straight_line`; the
        defects are the solver's to close). Beyond the end of the last plan:
        its final state, u* and the LQR gain.
        """
        N, u_star = self.settings.horizon, self.biped.equilibrium_input
        if self.plan is None:
            return self._straight_line(z)
        plan = self.plan
        times = t + self.offsets
        j, fraction = plan.locate(times)
        xs = (1.0 - fraction)[:, None] * plan.xs[j] + fraction[:, None] * plan.xs[j + 1]
        beyond = times[:N] >= plan.times[-1]
        us = plan.us[j[:N]].copy()
        gains = plan.gains[j[:N]].copy()
        us[beyond] = u_star
        gains[beyond] = self.lqr_gain
        return xs, us, gains

    def _straight_line(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States on the straight line from z to z* over the horizon, u* and the LQR gain."""
        N = self.settings.horizon
        share = (self.offsets / self.offsets[-1])[:, None]
        return (
            (1.0 - share) * z + share * self.z_star,
            np.tile(self.biped.equilibrium_input, (N, 1)),
            np.tile(self.lqr_gain, (N, 1, 1)),
        )

    def _start_reference(self, times: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The start plan's states (with actual torques) and commands at ``times``; z first."""
        plan = self.start_plan

        def sample(values: np.ndarray, at: np.ndarray) -> np.ndarray:
            return np.column_stack([np.interp(at, plan.times, column) for column in values.T])

        xs = np.hstack([sample(plan.states, times) + self._turns, sample(plan.torques, times)])
        xs[0] = z
        return xs, sample(plan.commands, times[:-1])

    def _increase_regularisation(self) -> None:
        if not self.schedule.increase() or self.schedule.value > REGULARISATION_CEILING:
            self.schedule = RegularisationSchedule(self.options)

    def _replan(self, t: float, z: np.ndarray) -> None:
        self.plan, activation = self._planned(t, z)
        self.log.ddp_activations.append(activation)

    def _planned(self, t: float, z: np.ndarray) -> tuple[_Plan, DDPActivation]:
        """The replan from the state z measured at t, and its record."""
        started = time.perf_counter()
        self._startup_left = max(self._startup_left - 1, 0)
        references = self._references(t, z)
        multipliers = self._shifted_multipliers(t)
        parameters = self._node_parameters(multipliers)
        schedule = copy.copy(self.schedule)
        best = None
        for reference in references:
            self.schedule = copy.copy(schedule)
            candidate = (*self._improve(z, reference, parameters), self.schedule)
            if best is None or candidate[3] < best[3]:
                best = candidate
        xs, us, gains, cost, self.schedule = best
        if multipliers is not None and np.isfinite(cost):
            multipliers = self.multipliers.updated(multipliers, xs, us)
        plan = _Plan(t + self.offsets, xs, us, gains, cost, multipliers)
        if self.appraise is not None:
            plan.appraisal = self.appraise(self._configurations(plan), plan.times)
        activation = DDPActivation(
            t, self.settings.iterations, time.perf_counter() - started, "planned", cost
        )
        return plan, activation

    def _shifted_multipliers(self, t: float) -> np.ndarray | None:
        """The last plan's multipliers at the nodes of a replan at t (None without them)."""
        if self.multipliers is None:
            return None
        plan = self.plan
        if plan is None or plan.multipliers is None:
            return self.multipliers.zeros()
        times = t + self.offsets[:-1]
        interval, _ = plan.locate(times)
        return self.multipliers.shifted(plan.multipliers, interval, times >= plan.times[-1])

    def _node_parameters(self, multipliers: np.ndarray | None) -> np.ndarray:
        """The problem's parameters node by node: h, and the multipliers when there are."""
        if multipliers is None:
            return self.parameters
        return np.hstack([self.parameters, multipliers])

    def _plan_beside(self, t: float, z: np.ndarray, due: bool) -> None:
        """Asynchronous planning: adopt a finished plan, and ask for the next one.

        ``"simulated"``: the replan is computed here but usable only once its
        measured compute time has passed in the run (whole periods, at least
        one), and its time is reported as :attr:`planner_time`, not the
        loop's. ``"thread"``: the replan runs in a planner thread and is
        adopted at the first period after it has finished.
        """
        pending = self._pending
        if pending is not None and pending.ready(t):
            self.plan, activation = pending.result()
            activation.status = f"planned, used from t = {t:.4f} s"
            self.log.ddp_activations.append(activation)
            self._pending = None
        if self._pending is None and (due or self._startup_left > 0):
            if self.settings.planning == "thread":
                future = self._planner().submit(self._planned, t, z.copy())
                self._pending = _Pending(lambda now: future.done(), future.result)
            else:
                plan, activation = self._planned(t, z)
                self.planner_time += activation.solve_time
                periods = max(1, int(np.ceil(activation.solve_time / self.period - 1e-9)))
                usable = t + periods * self.period - 0.5 * self.period
                self._pending = _Pending(lambda now: now >= usable, lambda: (plan, activation))

    def _planner(self) -> ThreadPoolExecutor:
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mpc-planner")
        return self._executor

    def _improve(
        self,
        z: np.ndarray,
        reference: tuple,
        parameters: np.ndarray,
        iterations: int | None = None,
    ) -> tuple:
        """``(xs, us, gains, cost)`` after ``iterations`` (the settings') from ``reference``.

        A plan that is not finite falls back to the reference (cost ∞).
        """
        xs, us, gains = reference
        cost = np.nan
        for _ in range(iterations or self.settings.iterations):
            result = self.solver.iterate(
                z, xs, us, gains, self.schedule.value, parameters, multiple_shooting=True
            )
            cost = result.cost
            if not result.positive_definite:
                self._increase_regularisation()
                xs, us = result.xs, result.us
                continue
            accepted = self.solver.accept(result)
            gains = result.feedback
            if accepted is None:
                self._increase_regularisation()
                xs, us = result.xs, result.us
            else:
                self.schedule.decrease()
                xs, us, cost = result.candidates[accepted]
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(us)) and np.all(np.isfinite(gains))):
            self._increase_regularisation()
            return (*reference, np.inf)
        return xs, us, gains, cost if np.isfinite(cost) else np.inf

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The torque command at time t for the measured state x, N m."""
        x, z = self.plan_only(t, x)
        plan = self.plan
        if plan is None:  # asynchronous, before the first plan: the planner's LQR at x*
            planned = self.biped.equilibrium_input + self.lqr_gain @ (z - self.z_star)
        else:
            j, fraction = plan.locate_one(t)
            nominal = (1.0 - fraction) * plan.xs[j] + fraction * plan.xs[j + 1]
            planned = plan.us[j] + plan.gains[j] @ (z - nominal)
        if not np.all(np.isfinite(planned)):
            self.log.switches.append(Switch(t, self.mode, self.mode, "plan lost: starting again"))
            self.plan = None
            self._startup_left = self.settings.startup_iterations
            planned = self.biped.equilibrium_input.copy()
        filtered = self.filter.filter(x, self.torque, planned)
        mode = FILTER if filtered.changed else PLANNER
        if mode != self.mode:
            reason = (
                f"next GRF would leave the cone (slack {filtered.slack:.3g} N)"
                if mode == FILTER
                else "plan's command admissible"
            )
            self.log.switches.append(Switch(t, self.mode, mode, reason))
            self.log.activations[mode] += 1
            self.mode = mode
        advanced = self.actuators.advance(self.torque, filtered.command, self.period)
        if self.estimator is not None:
            self._applied = 0.5 * (self.torque + advanced)
        self.torque = advanced
        return filtered.command

    def plan_only(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The planning half of :meth:`command`: take the measurement x at time t and replan
        when due, with no command (a shadow MPC's step, whose commands nobody sends).

        Returns
        -------
        tuple of numpy.ndarray
            The state in the planner's unwrapped angles (estimated, with an estimator) and
            z, that state with the actual torques.
        """
        x = x + self._turns
        if self.estimator is not None:
            x = self._estimate(x)
        z = np.concatenate([x, self.torque])
        plan = self.plan
        due = plan is None or t - plan.times[0] >= self.settings.replan_period - 0.5 * self.period
        self.planner_time = 0.0
        if self.settings.planning != "inline":
            self._plan_beside(t, z, due)
        elif due or self._startup_left > 0:
            self._replan(t, z)
        return x, z

    def refined_plan(self, iterations: int) -> tuple[np.ndarray, np.ndarray]:
        """The current plan improved by ``iterations`` more iterations from its first node.

        A diagnostic of the real-time iteration: how far the plan a run uses is
        from the optimum of its own problem. The controller's plan and
        regularisation are left as they were.

        Returns
        -------
        tuple of numpy.ndarray
            ``(xs, us)``: (N + 1, 2n + m) states with actual torques, in the
            controller's unwrapped angles, and (N, m) commands.

        Raises
        ------
        SettingError
            Before the run's first plan, or ``iterations`` not a whole number ≥ 1.
        """
        if self.plan is None:
            raise SettingError("plan", None, "refine after the run's first plan")
        if not (isinstance(iterations, (int, np.integer)) and iterations >= 1):
            raise SettingError("iterations", iterations, "a whole number >= 1")
        plan, schedule = self.plan, self.schedule
        self.schedule = copy.copy(schedule)
        parameters = self._node_parameters(plan.multipliers)
        reference = (plan.xs.copy(), plan.us.copy(), plan.gains.copy())
        xs, us, _, _ = self._improve(plan.xs[0], reference, parameters, iterations)
        self.schedule = schedule
        return xs, us

    def planned_configurations(self) -> np.ndarray:
        """(N, n) the plan's configurations at nodes 1..N, as the plants report angles (no
        plan: none)."""
        if self.plan is None:
            return np.zeros((0, self.biped.n_links))
        return self._configurations(self.plan)

    def _configurations(self, plan: _Plan) -> np.ndarray:
        n = self.biped.n_links
        return plan.xs[1:, :n] - self._turns[:n]

    def observe(self, t: float, x: np.ndarray) -> None:
        """Take the measurement x at time t without planning or commanding (a shadow MPC's
        step where it leaves the period's computation to the MPC in command): only the
        estimator, when there is one, sees it."""
        if self.estimator is not None:
            self._estimate(x + self._turns)

    def follow(self, leader: MPCController) -> None:
        """Take the actuators' state from the MPC whose commands the robot received.

        For a shadow MPC that plans beside the one in command (both measure the
        same state): its estimate of the actual torques, and of the torque
        applied over the period, become the leader's, as they would had its
        own commands been sent.
        """
        self.torque = leader.torque.copy()
        self._applied = leader._applied.copy()

    def _estimate(self, measured: np.ndarray) -> np.ndarray:
        """The EKF's estimate: its first measurement as it is, then predicted and corrected
        with the torque the actuators applied over the period (mean of its ends)."""
        if not self._estimating:
            self._estimating = True
            return self.estimator.reset(measured).copy()
        return self.estimator.update(measured, self._applied).copy()
