"""The recoverability oracle: is there any admissible way from x0 to x*? (notes §8).

A direct-collocation trajectory optimisation (CasADi + IPOPT) on the symbolic
twin answers it for one initial state and initial actuator torque:

- state ``z = (q, q̇, τ)`` with ``τ`` the actual joint torques, control ``u``
  the commanded torques, ``τ̇ = a (u − τ)`` (eq. 117);
- Hermite–Simpson collocation in separated form (node and midpoint states and
  accelerations, commands linear over each interval) on ``N`` graded intervals;
- ``z(0) = (x0, τ0)``; ``x(T) = x*``, ``τ(T) = u(T) = u*`` (at rest, holding);
- at every node after the first and at every midpoint the friction pyramid
  on ``grf(q, q̇, τ)`` tightened by a margin (each face moved inwards by it,
  F_N ≤ F_max − margin), every joint and the tip above the ground by a
  clearance margin, and ``|u|, |τ| ≤`` the torque limits;
- scaled: torques and commands per unit of their limits, dynamics rows per
  N m of the largest limit, cone rows per m g, cost O(1–100); IPOPT with the
  exact Hessian and ``mu_strategy=adaptive``;
- cost: small effort ``‖(u − u*)/u_max‖²``, smoothness of the command
  ``‖Δu/u_max‖²`` and a distance to x* weighted by ``e^{λ t/T}`` (late
  deviations cost more).

Hermite–Simpson rather than trapezoidal: the actuator pole (a = 30 rad/s)
is as fast as the first intervals of the grid, where the trapezoidal rule's
error on it is ``(a h)³/12`` per interval against HS's ``(a h)⁵/2880``.
Commands are linear over an interval (a free midpoint command let IPOPT
chatter between ±200 N m inside an interval, which the quadrature does not see).

One NLP per (biped, settings), with ``(z0, T)`` as its parameters: every
horizon of the multi-start shares it (the grid is a fixed graded partition
of [0, T]). A start's solution counts only once its tracking is verified:
the plan, sampled at the control period from the Hermite–Simpson cubic
interpolant, is tracked by :class:`~gaitstop.oracle.tracking.PlanTracker`
(then K_B) in the pinned plant from (x0, τ0), and must converge to
‖x − x*‖ < 1e-2 with the GRF inside the true cone at every control instant.
The old open-loop per-interval re-simulation was dropped: on 4 of its 11
failures below it rejected solved plans, and 3 of those states now have a
plan whose tracking is admissible. An IPOPT iterate that stopped unconverged is tracked
too when its constraint violation is below ``track_infeasibility``.

Measured (2 shared cores with a background sweep, RABBIT, default settings:
T = 3 s, N = 60 intervals graded 6:1, starts (3 s braking guess, 3 s
exponential guess, 4 s warm-started from the previous iterate), 150 IPOPT
iterations; 20 dropped states: the first 12 of a seeded draw from the
post-impact box (velocities ±0.5-1 rad/s) that the switching controller
drops within 3 s, and 2 each of ``post_impact_state(rabbit, L, i)`` for
L = 0.25, 0.5, 1, 1.5 that the sweep's switching controller drops;
/tmp/oracle_helper2/):

- 12 of 20 found (before: 9 of 20; on the first 12, 6 against 4). Every
  found plan's tracking converged inside the true cone; settling at
  2.90-2.92 s for the 3 s plans (3.84 s for the one 4 s plan): the plans
  still use their whole horizon.
- The 8 not found: 7 ended every start at the iteration limit with a scaled
  constraint violation 0.1-2 (IPOPT in restoration: likely infeasible at
  these horizons, not proved); 1 solved but its tracking slipped (plans ride
  the 5 N margin between the collocation points).
- Time per state (solves + tracking checks): median 4.7 s; 2.4 s when found,
  9.8 s when not (~2-8 s a start under load; a tracking check 0.3-3.6 s).
- Building the NLP: 2-5 s for RABBIT (once, all horizons); acrobot 1.9 s and
  chain4 8.9 s including the build for a mild state (chain4 was 30 s).

Two checks added since, for the states that measurement left unknown. A
solved plan is sampled at the control period before it is tracked: on one
such state (``post_impact_state(rabbit, 1.0, 0)``, 500 iterations) the 60-node
plan left the cone by 14 N and passed F_max by 8 N between its nodes, and its
tracking slipped where the plan did; the margin now widens without the
tracking run. And a search that finds nothing escalates to a thorough one
(:data:`THOROUGH_SEARCH`, 150 intervals): on that state its first start
solves (157 iterations, 21 s) and the plan's tracking converges. What it adds
over many states is in ``scripts/results/oracle_strength_rabbit.md``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import casadi as ca
import numpy as np

from gaitstop.contact.admissible_set import is_blocked
from gaitstop.control.grf_qp import tightened_cone
from gaitstop.control.margins import ConeMargins
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError
from gaitstop.model.actuator import THESIS_BANDWIDTH, ActuatorModel
from gaitstop.model.ground_clearance import clearance_expressions
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin
from gaitstop.numbers import check_field_types
from gaitstop.oracle.shooting import (
    ShootingNLP,
    build_shooting,
    scaled_bounds,
    shooting_guess,
    shooting_nodes,
)

FOUND = "found"
BLOCKED = "blocked at start"
OUTSIDE_CONE = "GRF outside the cone at start"
PROOFS = (BLOCKED, OUTSIDE_CONE)
"""Reasons that prove a state unrecoverable: no admissible torque at t = 0, or a foot
already slipping. A search that finds no plan proves nothing."""
RECOVERABLE, UNRECOVERABLE, UNKNOWN = "recoverable", "unrecoverable", "unknown"
STATUSES = (RECOVERABLE, UNRECOVERABLE, UNKNOWN)
GUESSES = ("braking", "linear", "exponential", "previous")
"""Initial guesses: ``braking`` (the velocities decay with a 0.2 s time constant,
q follows them, then the remainder to x* decays exponentially), ``linear``
(x linear in t to x*), ``exponential`` (x* + (x0 − x*) e^{−5t/T}), ``previous``
(the last start's final iterate, falling back to ``braking`` at the first start)."""
HESSIANS = ("exact", "limited-memory")
TRANSCRIPTIONS = ("hermite-simpson", "multiple-shooting")
"""The NLP's transcriptions: this module's collocation, :mod:`gaitstop.oracle.shooting`'s RK4."""
STATUS_NAMES = {
    "Solve_Succeeded": "solved",
    "Solved_To_Acceptable_Level": "solved",
    "Maximum_Iterations_Exceeded": "iteration limit",
    "Infeasible_Problem_Detected": "infeasible",
    "Restoration_Failed": "restoration failed",
    "Maximum_CpuTime_Exceeded": "time limit",
}
"""Short names of IPOPT's return statuses in a verdict's reason."""
LOOSENED = "loosened"
"""Outcome of a homotopy solve (a loosened margin): a stepping stone, never a plan."""
BETWEEN_NODES = "plan left the cone between nodes"
"""Outcome of a solved plan whose GRF, sampled at the control period, leaves the cone."""
GROUND_STRIKE = "tracking fell (ground strike)"
"""Outcome of a plan whose tracking put a joint, or the tip, below the ground."""
CONE_MARGIN = 5.0
"""N: the cone margin a plan keeps at most (the outside measurement's on RABBIT)."""
CONE_MARGIN_PER_WEIGHT = 0.016
"""The cone margin at most this fraction of the robot's weight m g."""
THOROUGH_SEARCH = (
    ("intervals", 150),
    ("grading", 3.0),
    (
        "starts",
        ((1.0, "braking"), (1.0, "exponential"), (4.0 / 3.0, "previous"), (5.0 / 3.0, "braking")),
    ),
    ("max_iterations", 300),
)
"""The default escalation (:attr:`OracleSettings.escalation`): 150 intervals graded 3:1
(the first search's 60 graded 6:1 let the plan leave the cone between its nodes, by up to
14 N, and pass F_max), 300 iterations, the first search's starts and a 5/3 × T one. No
homotopy: on 8 RABBIT states the first search leaves unknown (levels 0.25-2 rad/s), the
search with the margins −0.5, −0.2, −0.05, 0 m g solved before each tight one found the
same single plan as the plain 150-interval search, at 124 s against 65 s per state
(medians); loosened by −10 m g (no cone) one of them solves and the homotopy reaches −0.03
m g, never 0: those states look infeasible, not badly started."""


@dataclass(frozen=True)
class OracleSettings:
    """How the oracle poses and solves its NLP.

    Attributes
    ----------
    horizon_time : float
        T of a start of multiple 1, s.
    intervals : int
        N collocation intervals (see ``grading``).
    grading : float
        Ratio of the last interval's length to the first's: the intervals
        grow geometrically, fine where the actuators move the torque from τ0
        and the velocities are largest, coarse near x*.
    margin : float, optional
        N by which the planned GRF stays inside each face of the cone (at the
        nodes and midpoints); the verification checks the true cone. Default
        :data:`CONE_MARGIN` (5 N), or :data:`CONE_MARGIN_PER_WEIGHT` of the
        robot's weight m g if smaller (:meth:`cone_margin`): RABBIT's 5 N is
        1.6% of its 313.6 N; the same 5 N would leave no admissible GRF at x*
        to a robot under 9.7 N at μ = 0.6 (example-robot-data's 0.6 kg double
        pendulum: no plan for any push).
    retry_factors : tuple of float
        When a start's plan is solved but leaves the cone between its nodes or
        its tracking fails (the plan rode a boundary between the collocation
        points, or the tracking left it by its error), the same start is
        solved again, warm-started from that plan, with the margin of the
        boundary crossed multiplied by the next factor: ``clearance_margin``
        after a ground strike, ``margin`` after anything else. Until a plan's
        tracking holds, a solve gives no plan, or the margin to widen has no
        factor left (or is zero). (Widening both at once was measured: at 8×
        the clearance margin RABBIT's plans on a 50-interval shooting grid
        kept the knee 22 cm up and left the cone between their nodes.)
    cone_margins : ConeMargins, optional
        Plan ``margin`` N inside each face of this tightened cone instead of
        the true cone's: a controller's own, so that it can keep the plan
        (the MPC's, for its start plan).
    ground_clearance : float
        Every joint and the chain's tip stay this fraction of the upright
        height above the ground (nodes and midpoints); the verification fails
        a plan whose tracking puts a joint below the ground.
    clearance_margin : float
        Fraction of the upright height the plan keeps above ``ground_clearance``
        besides (the ground's counterpart of ``margin``, widened by the
        retries after a ground strike). Measured on RABBIT's sweep (150
        post-impact states): with none, 21 of the 106 states the oracle left
        unknown had solved plans whose tracking struck the ground (a femur or
        torso cylinder a few mm below the floor) at every retry, since the
        retries widened the cone's margin only; with 0.01 (1.4 cm) 18 of those
        21 have a verified plan (62 plans against 44), and no plan found
        before is lost.
    range_margin : float
        rad by which the angles stay inside the joints' ranges at every node
        after the first (at most a quarter of a range's width, never past
        x*'s angles); the verification checks the true ranges.
    actuator_bandwidth : float
        a of ``a/(s + a)``, rad/s (finite).
    period : float
        Control period the plan is sampled at (and tracked with), s.
    starts : tuple of (float, str)
        Multi-start list: (horizon as a multiple of ``horizon_time``, initial
        guess from :data:`GUESSES`), tried in order until one plan verifies.
        All horizons share one NLP (T is a parameter).
    homotopy : tuple of float
        Loosened margins, as fractions of m g (≤ 0: each face of the cone
        moved outwards by it), solved in order before each start's own
        margin, each solve warm-started from the last: the guess reaches
        the tight problem through feasible neighbours instead of IPOPT's
        restoration phase. Empty: none.
    escalation : tuple of (str, value)
        Settings overridden for a second, more thorough search (a finer grid,
        the homotopy, longer horizons) asked only when these find no plan;
        its starts follow these in the verdict. Empty: no second search.
    effort_weight, smoothness_weight, state_weight : float
        Cost weights (see the module docstring).
    settle_rate : float
        λ of the state weight ``e^{λ t/T}`` (normalised to mean 1): late
        deviations from x* cost more, so the plan settles early.
    transcription : str
        ``"hermite-simpson"`` (the graded collocation of this module) or
        ``"multiple-shooting"`` (RK4 on ``shooting_intervals`` equal intervals,
        :mod:`gaitstop.oracle.shooting`).
    shooting_intervals : int
        N of the multiple-shooting transcription.
    hessian : str
        ``"exact"`` or ``"limited-memory"`` (IPOPT's L-BFGS).
    compiled : bool
        The multiple-shooting NLP's functions as compiled C, built once per
        machine and cached (:mod:`gaitstop.oracle.shooting`); False: CasADi's
        VM, ~9× slower an iteration on RABBIT. The collocation, expanded to
        SX, runs in the VM either way.
    max_iterations : int
        IPOPT iteration limit per start.
    tolerance : float
        IPOPT's convergence tolerance.
    track_infeasibility : float
        An unconverged IPOPT iterate is still tracked (and counts if its
        tracking is admissible) when its largest scaled constraint violation
        is below this.
    print_level : int
        IPOPT's print level (0: silent).
    """

    horizon_time: float = 3.0
    intervals: int = 60
    grading: float = 6.0
    margin: float | None = None
    retry_factors: tuple = (3.0, 8.0)
    cone_margins: ConeMargins | None = None
    ground_clearance: float = 0.0
    clearance_margin: float = 0.01
    range_margin: float = 0.0
    actuator_bandwidth: float = THESIS_BANDWIDTH
    period: float = 1e-3
    starts: tuple = ((1.0, "braking"), (1.0, "exponential"), (4.0 / 3.0, "previous"))
    homotopy: tuple = ()
    escalation: tuple = THOROUGH_SEARCH
    effort_weight: float = 1e-2
    smoothness_weight: float = 1e-2
    state_weight: float = 10.0
    settle_rate: float = 3.0
    transcription: str = "hermite-simpson"
    shooting_intervals: int = 200
    hessian: str = "exact"
    compiled: bool = True
    max_iterations: int = 150
    tolerance: float = 1e-6
    track_infeasibility: float = 1e-3
    print_level: int = 0

    def __post_init__(self):
        check_field_types(self)
        positive = {
            "horizon_time": self.horizon_time,
            "actuator_bandwidth": self.actuator_bandwidth,
            "period": self.period,
            "tolerance": self.tolerance,
            "track_infeasibility": self.track_infeasibility,
        }
        if not (np.isfinite(self.grading) and self.grading >= 1.0):
            raise SettingError("grading", self.grading, "must be finite and at least 1")
        for name, value in positive.items():
            if not (np.isfinite(value) and value > 0.0):
                raise SettingError(name, value, "must be positive and finite")
        if not (isinstance(self.intervals, int) and self.intervals >= 2):
            raise SettingError("intervals", self.intervals, "an integer of at least 2")
        for name in ("margin", "clearance_margin", "range_margin"):
            value = getattr(self, name)
            if name == "margin" and value is None:
                continue
            if not (np.isfinite(value) and value >= 0.0):
                raise SettingError(name, value, "must be non-negative and finite")
        factors = np.asarray(self.retry_factors, dtype=float)
        if factors.ndim != 1 or not np.all(np.isfinite(factors) & (factors > 1.0)):
            raise SettingError("retry_factors", self.retry_factors, "finite factors above 1")
        if not (np.isfinite(self.settle_rate) and self.settle_rate >= 0.0):
            raise SettingError("settle_rate", self.settle_rate, "must be non-negative and finite")
        if self.transcription not in TRANSCRIPTIONS:
            raise SettingError("transcription", self.transcription, f"one of {TRANSCRIPTIONS}")
        if not (isinstance(self.shooting_intervals, int) and self.shooting_intervals >= 2):
            raise SettingError(
                "shooting_intervals", self.shooting_intervals, "an integer of at least 2"
            )
        if self.hessian not in HESSIANS:
            raise SettingError("hessian", self.hessian, f"one of {HESSIANS}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise SettingError("max_iterations", self.max_iterations, "a positive integer")
        loosened = np.asarray(self.homotopy, dtype=float)
        if loosened.ndim != 1 or not np.all(np.isfinite(loosened) & (loosened <= 0.0)):
            raise SettingError("homotopy", self.homotopy, "finite fractions of m g, each <= 0")
        names = {f.name for f in fields(self)} - {"escalation"}
        for entry in self.escalation:
            if len(entry) != 2 or entry[0] not in names:
                raise SettingError(
                    "escalation", entry, "(field name, value) pairs of OracleSettings' fields"
                )
        if self.escalation:
            self.escalated()  # its own values are checked here
        if not self.starts:
            raise SettingError("starts", self.starts, "at least one (horizon time, guess)")
        for factor, guess in self.starts:
            if guess not in GUESSES:
                raise SettingError("starts", guess, f"guesses are one of {GUESSES}")
            if not (np.isfinite(factor) and factor > 0.0):
                raise SettingError("starts", factor, "horizon multiples must be positive")
            if self.horizon_periods(factor) < self.intervals:
                raise SettingError(
                    "starts", factor, "the horizon must hold at least one period per interval"
                )

    def escalated(self) -> OracleSettings | None:
        """The settings of the second, thorough search (None without an escalation)."""
        if not self.escalation:
            return None
        return replace(self, **dict(self.escalation), escalation=())

    def cone_margin(self, biped: StandingModel) -> float:
        """The cone margin planned for ``biped``, N: ``margin``, or its default rule."""
        if self.margin is not None:
            return float(self.margin)
        return min(CONE_MARGIN, CONE_MARGIN_PER_WEIGHT * biped.total_mass * biped.gravity)

    def for_robot(self, biped: StandingModel) -> OracleSettings:
        """These settings with ``margin`` resolved for ``biped`` (:meth:`cone_margin`)."""
        return replace(self, margin=self.cone_margin(biped))

    def retry_margins(self, levels: tuple[int, int]) -> tuple[float, float]:
        """The (cone margin N, clearance margin) of a solve whose margins have been widened
        ``levels`` times each (0: the settings' own; see ``retry_factors``)."""
        factors = (1.0, *self.retry_factors)
        return factors[levels[0]] * self.margin, factors[levels[1]] * self.clearance_margin

    def widened(self, levels: tuple[int, int], outcome: str) -> tuple[int, int] | None:
        """The next retry's ``levels`` after a plan that failed with ``outcome``: the
        clearance's widened after a ground strike, the cone's after anything else; None
        when that margin is zero or has no factor left."""
        which = 1 if outcome == GROUND_STRIKE else 0
        margin = (self.margin, self.clearance_margin)[which]
        if margin == 0.0 or levels[which] == len(self.retry_factors):
            return None
        return (levels[0] + 1, levels[1]) if which == 0 else (levels[0], levels[1] + 1)

    def horizon_periods(self, factor: float) -> int:
        """The horizon ``factor × horizon_time`` in whole control periods."""
        return int(round(factor * self.horizon_time / self.period))

    def interval_fractions(self) -> np.ndarray:
        """Each interval's share of the horizon on the graded grid (they sum to 1)."""
        N = self.intervals
        raw = self.grading ** (np.arange(N) / max(N - 1, 1))
        return raw / raw.sum()


@dataclass(frozen=True)
class StartReport:
    """What one start of the multi-start did.

    Attributes
    ----------
    horizon_time : float
        T, s.
    guess : str
    status : str
        IPOPT's return status (e.g. ``"Maximum_Iterations_Exceeded"``).
    iterations : int
    infeasibility : float
        Largest scaled constraint violation of the final iterate.
    outcome : str
        ``"found"``, or why not: the IPOPT status's short name, or the
        tracking's failure (``"tracking fell (slip)"``, ``"tracking did not
        converge"``).
    solve_time, check_time : float
        Wall time of IPOPT and of the tracking check, s.
    margin : float
        N the planned GRF kept inside each face of the cone.
    clearance_margin : float
        Fraction of the upright height the plan kept above ``ground_clearance``.
    values : numpy.ndarray
        The final iterate (scaled variables): the next start's ``previous`` guess.
    """

    horizon_time: float
    guess: str
    status: str
    iterations: int
    infeasibility: float
    outcome: str
    solve_time: float
    check_time: float
    margin: float
    clearance_margin: float
    values: np.ndarray = field(repr=False, compare=False)


@dataclass(frozen=True)
class OracleVerdict:
    """The oracle's answer for one initial state.

    Attributes
    ----------
    recoverable : bool
        Whether a verified plan to x* was found (False is not a proof:
        :attr:`status` says "unknown" unless the start itself rules it out).
    plan : Plan or None
    reason : str
        "found", "blocked at start", "GRF outside the cone at start" or
        "no plan found in k starts (<outcome of each start>)".
    starts_tried : int
    solve_time : float
        Wall time of the IPOPT solves and verifications, s.
    cost : float
        The plan's cost (``nan`` without one).
    settling_time : float
        When the verifying closed-loop run reached ‖x − x*‖ < 1e-2, s
        (``nan`` without a plan).
    starts : tuple of StartReport
    thorough : bool
        The plan came from the second, thorough search (:attr:`OracleSettings.escalation`).
    """

    recoverable: bool
    plan: Plan | None
    reason: str
    starts_tried: int
    solve_time: float
    cost: float
    settling_time: float = np.nan
    starts: tuple = field(default=(), repr=False)
    thorough: bool = False

    @property
    def status(self) -> str:
        """What the verdict says: :data:`RECOVERABLE` (a verified plan),
        :data:`UNRECOVERABLE` (proved: :data:`PROOFS`) or :data:`UNKNOWN` (no plan
        found: the search may have missed one)."""
        return status_of(self.recoverable, self.reason)


def status_of(recoverable: bool, reason: str) -> str:
    """The verdict's status from its two fields (also of a results table's row).

    Parameters
    ----------
    recoverable : bool
    reason : str
        :attr:`OracleVerdict.reason`.

    Returns
    -------
    str
        One of :data:`STATUSES`.
    """
    if recoverable:
        return RECOVERABLE
    return UNRECOVERABLE if reason in PROOFS else UNKNOWN


@dataclass(frozen=True)
class _Solution:
    """The collocation solution of one start at the nodes, with IPOPT's report."""

    horizon_time: float
    node_times: np.ndarray
    nodes: np.ndarray
    node_rates: np.ndarray
    node_commands: np.ndarray
    cost: float
    values: np.ndarray
    status: str
    iterations: int
    infeasibility: float
    success: bool
    hold: bool = False
    """Commands held over each interval (multiple shooting), else linear between nodes."""


@dataclass(frozen=True)
class _Problem:
    """The NLP: the IPOPT solver, its bounds and its variable blocks."""

    solver: ca.Function
    bounds: dict
    blocks: tuple
    constraint_count: int


class RecoverabilityOracle:
    """The collocation NLP of one biped, built once and reused for every state and horizon.

    Parameters
    ----------
    biped : StandingModel
    settings : OracleSettings, optional

    Raises
    ------
    SettingError
        Ideal actuators (the NLP needs a finite bandwidth).
    """

    def __init__(self, biped: StandingModel, settings: OracleSettings | None = None):
        self.biped = biped
        self.settings = (settings or OracleSettings()).for_robot(biped)
        self.actuators = ActuatorModel(self.settings.actuator_bandwidth, biped.torque_limits)
        limits = biped.torque_limits
        self.torque_scale = np.where(np.isfinite(limits), limits, biped.total_mass * biped.gravity)
        """N m per unit of the scaled torques and commands."""
        self.dynamics_scale = float(np.max(self.torque_scale))
        """N m per unit of the scaled dynamics residual rows."""
        self.fractions = self.settings.interval_fractions()
        self._functions = self._model_functions()
        self._nlp: _Problem | None = None
        self._balancing = None

    def _model_functions(self) -> tuple[ca.Function, ca.Function]:
        """``implicit(z, q̈)``: D q̈ + n − Bτ; ``cone(z, q̈, margin, clearance_margin)``: rows
        ≤ 0 of the plan.

        The rows: the cone (or ``cone_margins``' tightened cone) with each face
        moved in by ``margin`` N, / (m g), and the joints' and tip's height
        above ``ground_clearance + clearance_margin`` of the upright height
        (:func:`clearance_expressions`).
        """
        biped, s = self.biped, self.settings
        n, m = biped.n_links, biped.n_inputs
        weight = biped.total_mass * biped.gravity
        twin = SymbolicTwin(biped.pin_model)
        z, acceleration = ca.SX.sym("z", 2 * n + m), ca.SX.sym("a", n)
        # Implicit dynamics D(q) q̈ + n(q, q̇) = B τ with q̈ a variable: its residual
        # and the GRF m (J_c q̈ + J̇_c q̇) + m g are far smaller expressions than
        # q̈ = D⁻¹(B τ − n), which IPOPT's exact Hessian differentiates twice.
        residual = ca.mtimes(twin.D, acceleration) + twin.n - ca.vertcat(ca.SX(0), z[2 * n :])
        com_velocity = ca.jtimes(twin.com, twin.q, twin.v)
        com_acceleration = ca.jtimes(com_velocity, twin.q, twin.v) + ca.mtimes(
            ca.jacobian(twin.com, twin.q), acceleration
        )
        force = biped.total_mass * com_acceleration + ca.DM([0.0, weight])
        if s.cone_margins is None:
            G, h = tightened_cone(biped.friction_cone, 0.0)
        else:
            G, h = s.cone_margins.inequalities(biped.friction_cone)
        margin, clearance_margin = ca.SX.sym("margin"), ca.SX.sym("clearance_margin")
        rows = ca.vertcat(
            (ca.mtimes(ca.DM(G), force) - ca.DM(h) + margin * ca.DM(np.linalg.norm(G, axis=1)))
            / weight,
            s.ground_clearance + clearance_margin - clearance_expressions(biped, twin.q),
        )
        joint = ca.vertcat(twin.q, twin.v)
        implicit = ca.Function(
            "implicit", [z, acceleration], [ca.substitute(residual, joint, z[: 2 * n])]
        )
        cone = ca.Function(
            "cone",
            [z, acceleration, margin, clearance_margin],
            [ca.substitute(rows, joint, z[: 2 * n])],
        )
        return implicit, cone

    def _problem(self) -> _Problem | ShootingNLP:
        """The NLP of the settings' transcription, built on first use."""
        if self._nlp is None:
            if self.settings.transcription == "multiple-shooting":
                self._nlp = build_shooting(
                    self.biped,
                    self.settings,
                    self._functions[1],
                    self.torque_scale,
                    self._ipopt_options(),
                )
            else:
                self._nlp = self._build()
        return self._nlp

    def _ipopt_options(self) -> dict:
        s = self.settings
        return {
            "expand": True,
            "print_time": False,
            "ipopt.print_level": s.print_level,
            "ipopt.sb": "yes",
            "ipopt.max_iter": s.max_iterations,
            "ipopt.tol": s.tolerance,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.hessian_approximation": s.hessian,
        }

    def _build(self) -> _Problem:
        """The scaled NLP: torques and commands per unit of their limits, rows O(1).

        Parameters of the NLP: ``(z0, T, margin, clearance_margin)`` with z0 in physical units.
        """
        biped, s = self.biped, self.settings
        n, m = biped.n_links, biped.n_inputs
        nz, N = 2 * n + m, s.intervals
        implicit, cone = self._functions
        fractions = self.fractions
        node_fractions = np.cumsum(fractions)

        # Scaled variables: state (q, q̇) as is, torques and commands / torque_scale.
        unit = ca.DM(np.r_[np.ones(2 * n), self.torque_scale])
        torque_unit = ca.DM(self.torque_scale)
        Zs, Zms = ca.MX.sym("Z", nz, N), ca.MX.sym("Zm", nz, N)
        A, Am = ca.MX.sym("A", n, N + 1), ca.MX.sym("Am", n, N)
        Us = ca.MX.sym("U", m, N + 1)
        parameters = ca.MX.sym("p", nz + 3)
        z0, horizon = parameters[:nz], parameters[nz]
        margin, clearance_margin = parameters[nz + 1], parameters[nz + 2]
        Z, Zm = Zs * ca.repmat(unit, 1, N), Zms * ca.repmat(unit, 1, N)
        U = Us * ca.repmat(torque_unit, 1, N + 1)
        Um = 0.5 * (U[:, :N] + U[:, 1:])
        nodes = ca.horzcat(z0, Z)

        def rate(states: ca.MX, accelerations: ca.MX, commands: ca.MX) -> ca.MX:
            return ca.vertcat(
                states[n : 2 * n, :],
                accelerations,
                s.actuator_bandwidth * (commands - states[2 * n :, :]),
            )

        steps = horizon * ca.DM(fractions).T
        step = ca.repmat(steps, nz, 1)
        row_unit = ca.repmat(1.0 / unit, 1, N)
        f_nodes, f_mid = rate(nodes, A, U), rate(Zm, Am, Um)
        left, right = nodes[:, :N], nodes[:, 1:]
        f_left, f_right = f_nodes[:, :N], f_nodes[:, 1:]
        midpoint_defect = (Zm - 0.5 * (left + right) - step / 8 * (f_left - f_right)) * row_unit
        simpson_defect = (right - left - step / 6 * (f_left + 4 * f_mid + f_right)) * row_unit
        dynamics_rows = (
            ca.horzcat(implicit.map(N + 1)(nodes, A), implicit.map(N)(Zm, Am)) / self.dynamics_scale
        )
        cone_values = cone.map(2 * N)(
            ca.horzcat(Z, Zm),
            ca.horzcat(A[:, 1:], Am),
            ca.repmat(margin, 1, 2 * N),
            ca.repmat(clearance_margin, 1, 2 * N),
        )

        x_star, u_star = biped.equilibrium, biped.equilibrium_input
        u_star_scaled = ca.DM(u_star / self.torque_scale)
        state_error = Z[: 2 * n, :] - ca.repmat(ca.DM(x_star), 1, N)
        input_error = Us[:, 1:] - ca.repmat(u_star_scaled, 1, N)
        change = ca.diff(Us, 1, 1)
        growth = np.exp(s.settle_rate * node_fractions)
        time_weight = ca.DM(fractions * growth / np.sum(fractions * growth)).T
        cost = (
            s.state_weight * ca.sum2(time_weight * ca.sum1(state_error**2))
            + s.effort_weight * ca.sum2(ca.DM(fractions).T * ca.sum1(input_error**2))
            + s.smoothness_weight * ca.sumsqr(change)
        )
        terminal = ca.vertcat(
            Zs[:, -1] - ca.DM(np.concatenate([x_star, u_star / self.torque_scale])),
            Us[:, -1] - u_star_scaled,
        )
        equalities = ca.vertcat(
            ca.vec(midpoint_defect), ca.vec(simpson_defect), ca.vec(dynamics_rows), terminal
        )
        variables = ca.vertcat(*(ca.vec(block) for block in (Zs, Zms, A, Am, Us)))
        constraints = ca.vertcat(equalities, ca.vec(cone_values))
        nlp = {"x": variables, "p": parameters, "f": cost, "g": constraints}
        solver = ca.nlpsol("recoverability", "ipopt", nlp, self._ipopt_options())
        z_lower, z_upper, limits = scaled_bounds(biped, self.settings.range_margin)
        accelerations = np.full(n * (2 * N + 1), np.inf)
        upper = np.concatenate([np.tile(z_upper, 2 * N), accelerations, np.tile(limits, N + 1)])
        lower = np.concatenate([np.tile(z_lower, 2 * N), -accelerations, -np.tile(limits, N + 1)])
        n_equal, n_cone = equalities.numel(), cone_values.numel()
        bounds = {
            "lbx": lower,
            "ubx": upper,
            "lbg": np.concatenate([np.zeros(n_equal), np.full(n_cone, -np.inf)]),
            "ubg": np.zeros(n_equal + n_cone),
        }
        blocks = ((nz, N), (nz, N), (n, N + 1), (n, N), (m, N + 1))
        return _Problem(solver, bounds, blocks, n_equal + n_cone)

    def _guess_states(
        self, z0: np.ndarray, horizon: float, kind: str, fractions: np.ndarray
    ) -> np.ndarray:
        """The guessed ``z`` at the given fractions of the horizon, shape (len, nz)."""
        biped, n = self.biped, self.biped.n_links
        z_star = np.concatenate([biped.equilibrium, biped.equilibrium_input])
        t = fractions[:, None] * horizon
        if kind == "linear":
            return z0 + fractions[:, None] * (z_star - z0)
        if kind == "exponential":
            return z_star + np.exp(-5.0 * fractions)[:, None] * (z0 - z_star)
        # braking: q̇ decays with time constant c; q moves by c q̇0 (1 − e^{−t/c}),
        # then the rest of the way to q* with time constant 0.15 T.
        c, slow = 0.2, 0.15 * horizon
        v0, q0 = z0[n : 2 * n], z0[:n]
        brake = np.exp(-t / c)
        settle = np.exp(-t / slow)
        offset = q0 + c * v0 - z_star[:n]
        q = z_star[:n] + offset * settle - c * v0 * brake
        v = -offset * settle / slow + v0 * brake
        torque = z_star[2 * n :] + (z0[2 * n :] - z_star[2 * n :]) * np.exp(-t / c)
        return np.hstack([q, v, torque])

    def _guess(self, z0: np.ndarray, horizon: float, kind: str) -> np.ndarray:
        """Initial guess (scaled) of the transcription's variables."""
        biped, n = self.biped, self.biped.n_links
        z_star = np.concatenate([biped.equilibrium, biped.equilibrium_input])
        if self.settings.transcription == "multiple-shooting":
            N = self.settings.shooting_intervals
            nodes = self._guess_states(z0, horizon, kind, np.arange(N + 1) / N)
            nodes[-1] = z_star
            return shooting_guess(nodes, self.torque_scale, n)
        node_fractions = np.r_[0.0, np.cumsum(self.fractions)]
        mid_fractions = 0.5 * (node_fractions[:-1] + node_fractions[1:])
        nodes = self._guess_states(z0, horizon, kind, node_fractions)
        mids = self._guess_states(z0, horizon, kind, mid_fractions)
        nodes[-1] = z_star
        dt = np.diff(node_fractions) * horizon
        velocities = nodes[:, n : 2 * n]
        accel_nodes = np.gradient(velocities, np.r_[0.0, np.cumsum(dt)], axis=0)
        accel_mids = 0.5 * (accel_nodes[:-1] + accel_nodes[1:])
        commands = nodes[:, 2 * n :]
        scale = np.r_[np.ones(2 * n), self.torque_scale]
        return np.concatenate(
            [
                (nodes[1:] / scale).ravel(),
                (mids / scale).ravel(),
                accel_nodes.ravel(),
                accel_mids.ravel(),
                (commands / self.torque_scale).ravel(),
            ]
        )

    def _solve(
        self,
        z0: np.ndarray,
        horizon: float,
        guess: np.ndarray,
        margin: float,
        clearance_margin: float | None = None,
    ) -> _Solution:
        """One IPOPT solve from ``guess`` (scaled variables), the cone ``margin`` N in, the
        ground ``clearance_margin`` (default the settings') above its clearance."""
        problem = self._problem()
        n = self.biped.n_links
        if clearance_margin is None:
            clearance_margin = self.settings.clearance_margin
        parameters = np.r_[z0, horizon, margin, clearance_margin]
        result = problem.solver(x0=guess, p=parameters, **problem.bounds)
        stats = problem.solver.stats()
        values = np.asarray(result["x"]).ravel()
        g = np.asarray(result["g"]).ravel()
        lbg, ubg = problem.bounds["lbg"], problem.bounds["ubg"]
        infeasibility = float(np.max(np.r_[np.maximum(g - ubg, 0.0), np.maximum(lbg - g, 0.0)]))
        if isinstance(problem, ShootingNLP):
            nodes, rates, commands = shooting_nodes(problem, values, z0, self.torque_scale, n)
            return _Solution(
                horizon_time=horizon,
                node_times=horizon * np.arange(problem.intervals + 1) / problem.intervals,
                nodes=nodes,
                node_rates=rates,
                node_commands=commands,
                cost=float(result["f"]),
                values=values,
                status=str(stats["return_status"]),
                iterations=int(stats["iter_count"]),
                infeasibility=infeasibility,
                success=bool(stats["success"]),
                hold=True,
            )
        sizes = np.cumsum([rows * columns for rows, columns in problem.blocks])[:-1]
        Z, _, A, _, U = (
            block.reshape(columns, rows)
            for block, (rows, columns) in zip(np.split(values, sizes), problem.blocks)
        )
        scale = np.r_[np.ones(2 * n), self.torque_scale]
        nodes = np.vstack([z0, Z * scale])
        commands = U * self.torque_scale
        rates = np.hstack(
            [
                nodes[:, n : 2 * n],
                A,
                self.settings.actuator_bandwidth * (commands - nodes[:, 2 * n :]),
            ]
        )
        node_times = horizon * np.r_[0.0, np.cumsum(self.fractions)]
        return _Solution(
            horizon_time=horizon,
            node_times=node_times,
            nodes=nodes,
            node_rates=rates,
            node_commands=commands,
            cost=float(result["f"]),
            values=values,
            status=str(stats["return_status"]),
            iterations=int(stats["iter_count"]),
            infeasibility=infeasibility,
            success=bool(stats["success"]),
        )

    def _plan(self, solution: _Solution) -> Plan:
        """The solution sampled at the control period: cubic Hermite states, the commands
        linear between nodes (collocation) or held over each interval (shooting)."""
        biped, period = self.biped, self.settings.period
        n = biped.n_links
        count = int(round(solution.horizon_time / period))
        times = period * np.arange(count + 1)
        node_times = solution.node_times
        k = np.clip(np.searchsorted(node_times, times, side="right") - 1, 0, len(node_times) - 2)
        h = node_times[k + 1] - node_times[k]
        s = np.clip((times - node_times[k]) / h, 0.0, 1.0)[:, None]
        z_left, z_right = solution.nodes[k], solution.nodes[k + 1]
        f_left, f_right = solution.node_rates[k], solution.node_rates[k + 1]
        hh = h[:, None]
        z = (
            (2 * s**3 - 3 * s**2 + 1) * z_left
            + (s**3 - 2 * s**2 + s) * hh * f_left
            + (-2 * s**3 + 3 * s**2) * z_right
            + (s**3 - s**2) * hh * f_right
        )
        z[-1] = solution.nodes[-1]
        if solution.hold:
            commands = solution.node_commands[k].copy()
        else:
            mid_times = np.minimum(times + 0.5 * period, node_times[-1])
            commands = np.column_stack(
                [np.interp(mid_times, node_times, u) for u in solution.node_commands.T]
            )
        commands[-1] = solution.node_commands[-1]
        commands = self.actuators.saturate(commands)
        states, torques = z[:, : 2 * n], z[:, 2 * n :]
        grf = np.array([biped.grf(x, torque) for x, torque in zip(states, torques)])
        return Plan(times, states, torques, commands, grf, period)

    def _track(self, plan: Plan, x0: np.ndarray, torque0: np.ndarray) -> tuple[str, float]:
        """Track the plan in the pinned plant: ("found", settling time) or the failure."""
        from gaitstop.control.balancing import BalancingController
        from gaitstop.oracle.tracking import PlanTracker
        from gaitstop.sim.simulate import simulate

        if self._balancing is None:
            self._balancing = BalancingController(self.biped)
        tracker = PlanTracker(
            self.biped, plan, self.actuators, self.settings.period, self._balancing
        )
        result = simulate(
            self.biped,
            tracker,
            x0,
            plant="pinned",
            duration=plan.horizon_time + 1.0,
            period=self.settings.period,
            initial_torque=torque0,
            actuators=self.actuators,
            stop_on_convergence=True,
        )
        inside = bool(np.all(result.cone_margin >= 0.0))
        if result.outcome == "converged" and inside:
            return FOUND, float(result.t[-1])
        if result.outcome == "fell":
            return f"tracking fell ({result.fall_cause})", np.nan
        if not inside:
            return "tracking left the cone", np.nan
        return "tracking did not converge", np.nan

    def verdict(self, x0: np.ndarray, torque0: np.ndarray | None = None) -> OracleVerdict:
        """Whether x0 (with actual torques torque0, default zero) can be brought to x*.

        Parameters
        ----------
        x0 : numpy.ndarray
            Initial state (q, q̇), shape (2n,).
        torque0 : numpy.ndarray, optional
            Actual joint torques at t = 0, N m (default zeros).

        Returns
        -------
        OracleVerdict

        Raises
        ------
        StateError
            x0 or torque0 has the wrong shape or non-finite entries.
        """
        biped, s = self.biped, self.settings
        x0 = biped.check_state(x0, "x0")
        torque0 = (
            np.zeros(biped.n_inputs) if torque0 is None else biped.check_input(torque0, "torque0")
        )
        if is_blocked(biped, x0):
            return OracleVerdict(False, None, BLOCKED, 0, 0.0, np.nan)
        if not biped.friction_cone.contains(biped.grf(x0, torque0)):
            return OracleVerdict(False, None, OUTSIDE_CONE, 0, 0.0, np.nan)
        z0 = np.concatenate([x0, torque0])
        self._problem()
        started = time.perf_counter()
        reports: list[StartReport] = []
        previous = None
        weight = biped.total_mass * biped.gravity
        for tried, (factor, kind) in enumerate(s.starts, start=1):
            horizon = s.horizon_periods(factor) * s.period
            if kind == "previous" and previous is not None:
                guess = previous
            else:
                guess = self._guess(z0, horizon, "braking" if kind == "previous" else kind)
            for fraction in s.homotopy:
                report = self._loosened(z0, horizon, guess, kind, fraction * weight)
                reports.append(report)
                guess = report.values
            levels: tuple[int, int] | None = (0, 0)
            while levels is not None:
                margins = s.retry_margins(levels)
                report, solution, plan, settling = self._attempt(z0, horizon, guess, kind, margins)
                reports.append(report)
                if report.outcome == FOUND:
                    elapsed = time.perf_counter() - started
                    return OracleVerdict(
                        True, plan, FOUND, tried, elapsed, solution.cost, settling, tuple(reports)
                    )
                if plan is None:  # no plan to widen the margins of
                    break
                guess = solution.values  # the plan was solved; its tracking failed
                levels = s.widened(levels, report.outcome)
            previous = reports[-1].values
        elapsed = time.perf_counter() - started
        tried = len(s.starts)
        thorough = s.escalated()
        if thorough is not None:
            second = oracle_for(biped, thorough).verdict(x0, torque0)
            reports += second.starts
            tried += second.starts_tried
            elapsed += second.solve_time
            if second.recoverable:
                return replace(
                    second,
                    starts_tried=tried,
                    solve_time=elapsed,
                    starts=tuple(reports),
                    thorough=True,
                )
        outcomes = ", ".join(report.outcome for report in reports if report.outcome != LOOSENED)
        return OracleVerdict(
            False,
            None,
            f"no plan found in {tried} starts ({outcomes})",
            tried,
            elapsed,
            np.nan,
            np.nan,
            tuple(reports),
        )

    def _loosened(
        self, z0: np.ndarray, horizon: float, guess: np.ndarray, kind: str, margin: float
    ) -> StartReport:
        """One homotopy solve with the cone loosened (``margin`` ≤ 0 N): its iterate."""
        tick = time.perf_counter()
        solution = self._solve(z0, horizon, guess, margin)
        return StartReport(
            horizon,
            kind,
            solution.status,
            solution.iterations,
            solution.infeasibility,
            LOOSENED,
            time.perf_counter() - tick,
            0.0,
            margin,
            self.settings.clearance_margin,
            solution.values,
        )

    def _violation(self, plan: Plan) -> float:
        """How far (N, ≤ 0 inside) the plan's sampled GRF leaves the true cone at worst."""
        G, h = self.biped.friction_cone.inequalities()
        return float(np.max((plan.grf @ G.T - h) / np.linalg.norm(G, axis=1)))

    def _attempt(
        self,
        z0: np.ndarray,
        horizon: float,
        guess: np.ndarray,
        kind: str,
        margins: tuple[float, float],
    ) -> tuple[StartReport, _Solution, Plan | None, float]:
        """One solve at the (cone, clearance) ``margins`` and its plan's tracking check:
        (report, solution, plan, settling)."""
        n = self.biped.n_links
        margin, clearance_margin = margins
        tick = time.perf_counter()
        solution = self._solve(z0, horizon, guess, margin, clearance_margin)
        solved = time.perf_counter()
        outcome = STATUS_NAMES.get(solution.status, solution.status)
        settling, plan = np.nan, None
        if solution.success or solution.infeasibility < self.settings.track_infeasibility:
            plan = self._plan(solution)
            if self._violation(plan) > 0.0:  # the tracking would follow it out: widen first
                outcome = BETWEEN_NODES
            else:
                outcome, settling = self._track(plan, z0[: 2 * n], z0[2 * n :])
        report = StartReport(
            horizon,
            kind,
            solution.status,
            solution.iterations,
            solution.infeasibility,
            outcome,
            solved - tick,
            time.perf_counter() - solved,
            margin,
            clearance_margin,
            solution.values,
        )
        return report, solution, plan, settling


ORACLES = "recoverability oracles"
"""The key of a biped's built oracles (per settings) in ``StandingModel.cache``: kept on the
model, they die with it (a module-level table keyed by the model kept every model alive
through its oracles, a few hundred MB each)."""


def oracle_for(
    biped: StandingModel, settings: OracleSettings | None = None
) -> RecoverabilityOracle:
    """The :class:`RecoverabilityOracle` of (biped, settings), built on first use."""
    settings = settings or OracleSettings()
    built = biped.cache.setdefault(ORACLES, {})
    if settings not in built:
        built[settings] = RecoverabilityOracle(biped, settings)
    return built[settings]


def recoverability(
    biped: StandingModel,
    x0: np.ndarray,
    torque0: np.ndarray | None = None,
    *,
    settings: OracleSettings | None = None,
) -> OracleVerdict:
    """Whether a standing biped can be brought from x0 to x* with the GRF in the cone.

    The one-call form of :meth:`RecoverabilityOracle.verdict`; the NLP of
    each (biped, settings) is built once and kept while the biped lives.

    Parameters
    ----------
    biped : StandingModel
    x0 : numpy.ndarray
        Initial state (q, q̇), shape (2n,).
    torque0 : numpy.ndarray, optional
        Actual joint torques at t = 0, N m (default zeros).
    settings : OracleSettings, optional

    Returns
    -------
    OracleVerdict

    Raises
    ------
    StateError
        x0 or torque0 has the wrong shape or non-finite entries.
    """
    return oracle_for(biped, settings).verdict(x0, torque0)
