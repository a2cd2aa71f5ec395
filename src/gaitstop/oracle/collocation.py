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
  F_N ≤ F_max − margin), and ``|u|, |τ| ≤`` the torque limits;
- cost: small effort ``‖(u − u*)/u_max‖²``, smoothness of the command
  ``‖Δu/u_max‖²`` and a distance to x* weighted by ``t/T`` (late deviations
  cost more, so the plan settles early).

Hermite–Simpson rather than trapezoidal: the actuator pole (a = 30 rad/s)
is as fast as the grid (a h ≈ 1.1 at the mean h = 37.5 ms), where the
trapezoidal rule's error on it is ``(a h)³/12 ≈ 11 %`` per interval against
HS's ``(a h)⁵/2880 ≈ 0.06 %``. Commands are linear over an interval (a free
midpoint command let IPOPT chatter between ±200 N m inside an interval,
which the quadrature does not see; the re-simulation missed by 4 N m).

The NLP is built once per (biped, settings, horizon), with z0 = (x0, τ0) as
its parameter, and reused for every state. A plan is verified independently
before it counts as found: each interval is re-simulated from its node on the
Pinocchio model (``biped.dynamics``, RK4 at the control period with the
command held, the torque through the exact actuator response) and the GRF
is checked against the model's own cone with ``biped.grf`` at every step.
The re-simulation restarts at each node because the upright chain is
unstable: an open-loop replay over seconds diverges whatever the plan.

Measured (2 shared cores, RABBIT, default settings, IPOPT with MUMPS, NLP
already built; the first 12 states of a seeded draw from the post-impact box,
velocities ±0.5-1 rad/s, that the switching controller drops within 3 s):

- 4 of 12 got a verified plan, each at its first start; every plan, tracked
  by :class:`~gaitstop.oracle.tracking.PlanTracker` in the pinned plant,
  converged (‖x − x*‖ < 1e-2 at 2.97-2.98 s: the plans settle at the
  horizon's end, not early) with the GRF inside the cone (least margin
  0.29-4.8 N).
- Solve time per state: median 0.97 s when found (one start, 0.85-1.8 s);
  median 9.5 s when not found (three starts, ~3.2 s a start, most hitting
  the 150-iteration limit rather than proving infeasibility).
- Building the NLP: ~2 s per horizon for RABBIT; the 4-link chain took 30 s
  to build and solve a mild state, the acrobot 1.6 s.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.contact.admissible_set import is_blocked
from gaitstop.control.grf_qp import tightened_cone
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.symbolic_twin import SymbolicTwin

FOUND = "found"
BLOCKED = "blocked at start"
OUTSIDE_CONE = "GRF outside the cone at start"
GUESSES = ("linear", "exponential")
"""Initial guesses: x linear in t to x*, or x* + (x0 − x*) e^{−5t/T}."""


@dataclass(frozen=True)
class OracleSettings:
    """How the oracle poses and solves its NLP.

    Attributes
    ----------
    horizon_time : float
        T of the first start, s.
    intervals : int
        N collocation intervals (see ``grading``). 80: with 60 the seeded
        plans' re-simulated intervals missed their nodes by up to 0.06 rad/s;
        100 cost ~30 % more per iteration and still missed by 0.06 on one
        of two states tried (the miss is where the plan is fastest).
    grading : float
        Ratio of the last interval's length to the first's: the intervals
        grow geometrically (each a whole number of periods), fine where the
        actuators move the torque from τ0 and the velocities are largest,
        coarse near x*. With a uniform grid the first intervals' re-simulation
        missed the plan by up to 0.04 rad/s and 8 N of F_N.
    margin : float
        N by which the planned GRF stays inside each face of the cone.
    actuator_bandwidth : float
        a of ``a/(s + a)``, rad/s (finite).
    period : float
        Control period the plan is sampled at (and re-simulated with), s.
    starts : tuple of (float, str)
        Multi-start list: (horizon as a multiple of ``horizon_time``, initial
        guess from :data:`GUESSES`), tried in order until one plan verifies.
        Each distinct horizon has its own NLP, built on first use.
    effort_weight, smoothness_weight, state_weight : float
        Cost weights (see the module docstring).
    max_iterations : int
        IPOPT iteration limit per start.
    tolerance : float
        IPOPT's convergence tolerance.
    print_level : int
        IPOPT's print level (0: silent).
    verify_tolerance : float
        Largest accepted ‖x_sim − x_node‖∞ at the end of a re-simulated interval.
    """

    horizon_time: float = 3.0
    intervals: int = 80
    grading: float = 2.0
    margin: float = 5.0
    actuator_bandwidth: float = 30.0
    period: float = 1e-3
    starts: tuple = ((1.0, "linear"), (1.0, "exponential"), (1.3, "linear"))
    effort_weight: float = 1e-2
    smoothness_weight: float = 1e-2
    state_weight: float = 10.0
    max_iterations: int = 150
    tolerance: float = 1e-6
    print_level: int = 0
    verify_tolerance: float = 2e-2

    def __post_init__(self):
        positive = {
            "horizon_time": self.horizon_time,
            "actuator_bandwidth": self.actuator_bandwidth,
            "period": self.period,
            "verify_tolerance": self.verify_tolerance,
            "tolerance": self.tolerance,
        }
        if not (np.isfinite(self.grading) and self.grading >= 1.0):
            raise SettingError("grading", self.grading, "must be finite and at least 1")
        for name, value in positive.items():
            if not (np.isfinite(value) and value > 0.0):
                raise SettingError(name, value, "must be positive and finite")
        if not (isinstance(self.intervals, int) and self.intervals >= 2):
            raise SettingError("intervals", self.intervals, "an integer of at least 2")
        if not (np.isfinite(self.margin) and self.margin >= 0.0):
            raise SettingError("margin", self.margin, "must be non-negative and finite")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise SettingError("max_iterations", self.max_iterations, "a positive integer")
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

    def horizon_periods(self, factor: float) -> int:
        """The horizon ``factor × horizon_time`` in whole control periods."""
        return int(round(factor * self.horizon_time / self.period))

    def interval_periods(self, factor: float) -> np.ndarray:
        """Periods in each interval of the graded grid of horizon ``factor × horizon_time``."""
        total, N = self.horizon_periods(factor), self.intervals
        raw = self.grading ** (np.arange(N) / max(N - 1, 1))
        raw = (total - N) * raw / raw.sum()
        periods = np.floor(raw).astype(int)
        remainder = total - N - periods.sum()
        periods[np.argsort(periods - raw)[:remainder]] += 1
        return periods + 1


@dataclass(frozen=True)
class Plan:
    """A verified trajectory to x*, sampled at the control period.

    The samples are the re-simulation on the Pinocchio model (each interval
    from its collocation node), so ``states[k+1]`` follows from ``states[k]``
    under ``commands[k]`` held for one period except at the nodes, where the
    samples restart from the plan (jumps below ``verify_tolerance``).

    Attributes
    ----------
    times : numpy.ndarray
        (K + 1,), s, from 0 to the horizon.
    states : numpy.ndarray
        (K + 1, 2n): x = (q, q̇).
    torques : numpy.ndarray
        (K + 1, n − 1): actual joint torques τ, N m.
    commands : numpy.ndarray
        (K + 1, n − 1): commands u, held over each period, N m (the last one
        is the holding torque u*).
    grf : numpy.ndarray
        (K + 1, 2): (F_T, F_N) from ``biped.grf`` at the samples, N.
    period : float
        The control period the samples are spaced by, s.
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    commands: np.ndarray
    grf: np.ndarray
    period: float

    @property
    def horizon_time(self) -> float:
        """T, s."""
        return float(self.times[-1])


@dataclass(frozen=True)
class OracleVerdict:
    """The oracle's answer for one initial state.

    Attributes
    ----------
    recoverable : bool
        Whether a verified plan to x* was found.
    plan : Plan or None
    reason : str
        "found", "blocked at start", "GRF outside the cone at start" or
        "no plan found in k starts".
    starts_tried : int
    solve_time : float
        Wall time of the IPOPT solves and verifications, s.
    cost : float
        The plan's cost (``nan`` without one).
    """

    recoverable: bool
    plan: Plan | None
    reason: str
    starts_tried: int
    solve_time: float
    cost: float


@dataclass(frozen=True)
class _Solution:
    """The collocation solution of one start, at the nodes and the midpoints."""

    interval_periods: np.ndarray
    nodes: np.ndarray
    midpoints: np.ndarray
    node_commands: np.ndarray
    cost: float


@dataclass(frozen=True)
class _Problem:
    """One horizon's NLP: the IPOPT solver, its bounds and its variable blocks."""

    solver: ca.Function
    interval_periods: np.ndarray
    bounds: dict
    blocks: tuple


class RecoverabilityOracle:
    """The collocation NLPs of one biped, built once and reused for every state.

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
        self.settings = settings or OracleSettings()
        self.actuators = ActuatorModel(self.settings.actuator_bandwidth, biped.torque_limits)
        self._functions = self._model_functions()
        self._problems: dict[float, _Problem] = {}

    def _model_functions(self) -> tuple[ca.Function, ca.Function]:
        """``implicit(z, q̈)``: D q̈ + n − Bτ; ``cone(z, q̈)``: tightened cone rows / (m g)."""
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
        G, h = tightened_cone(biped.friction_cone, s.margin)
        rows = (ca.mtimes(ca.DM(G), force) - ca.DM(h)) / weight
        joint = ca.vertcat(twin.q, twin.v)
        implicit = ca.Function(
            "implicit", [z, acceleration], [ca.substitute(residual, joint, z[: 2 * n])]
        )
        cone = ca.Function("cone", [z, acceleration], [ca.substitute(rows, joint, z[: 2 * n])])
        return implicit, cone

    def _problem(self, factor: float) -> _Problem:
        """The NLP of horizon ``factor × horizon_time``, built on first use."""
        if factor not in self._problems:
            self._problems[factor] = self._build(factor)
        return self._problems[factor]

    def _build(self, factor: float) -> _Problem:
        biped, s = self.biped, self.settings
        n, m = biped.n_links, biped.n_inputs
        nz, N = 2 * n + m, s.intervals
        implicit, cone = self._functions
        interval_periods = s.interval_periods(factor)
        steps = interval_periods * s.period
        node_times = np.cumsum(steps)

        Z, Zm = ca.MX.sym("Z", nz, N), ca.MX.sym("Zm", nz, N)
        A, Am = ca.MX.sym("A", n, N + 1), ca.MX.sym("Am", n, N)
        U = ca.MX.sym("U", m, N + 1)
        Um = 0.5 * (U[:, :N] + U[:, 1:])
        z0 = ca.MX.sym("z0", nz)
        nodes = ca.horzcat(z0, Z)

        def rate(states: ca.MX, accelerations: ca.MX, commands: ca.MX) -> ca.MX:
            return ca.vertcat(
                states[n : 2 * n, :],
                accelerations,
                s.actuator_bandwidth * (commands - states[2 * n :, :]),
            )

        step = ca.repmat(ca.DM(steps).T, nz, 1)
        f_nodes, f_mid = rate(nodes, A, U), rate(Zm, Am, Um)
        left, right = nodes[:, :N], nodes[:, 1:]
        f_left, f_right = f_nodes[:, :N], f_nodes[:, 1:]
        midpoint_defect = Zm - 0.5 * (left + right) - step / 8 * (f_left - f_right)
        simpson_defect = right - left - step / 6 * (f_left + 4 * f_mid + f_right)
        dynamics_rows = ca.horzcat(implicit.map(N + 1)(nodes, A), implicit.map(N)(Zm, Am))
        cone_values = cone.map(2 * N)(ca.horzcat(Z, Zm), ca.horzcat(A[:, 1:], Am))

        x_star, u_star = biped.equilibrium, biped.equilibrium_input
        scale = ca.DM(np.where(np.isfinite(biped.torque_limits), biped.torque_limits, 1.0))
        state_error = Z[: 2 * n, :] - ca.repmat(ca.DM(x_star), 1, N)
        input_error = (U[:, 1:] - ca.repmat(ca.DM(u_star), 1, N)) / ca.repmat(scale, 1, N)
        change = ca.diff(U, 1, 1) / ca.repmat(scale, 1, N)
        time_weight = ca.DM(steps * node_times / node_times[-1]).T
        cost = (
            s.state_weight * ca.sum2(time_weight * ca.sum1(state_error**2))
            + s.effort_weight * ca.sum2(ca.DM(steps).T * ca.sum1(input_error**2))
            + s.smoothness_weight * ca.sumsqr(change)
        )
        terminal = ca.vertcat(
            Z[:, -1] - ca.DM(np.concatenate([x_star, u_star])), U[:, -1] - ca.DM(u_star)
        )
        equalities = ca.vertcat(
            ca.vec(midpoint_defect), ca.vec(simpson_defect), ca.vec(dynamics_rows), terminal
        )
        variables = ca.vertcat(*(ca.vec(block) for block in (Z, Zm, A, Am, U)))
        nlp = {"x": variables, "p": z0, "f": cost, "g": ca.vertcat(equalities, ca.vec(cone_values))}
        options = {
            "expand": True,
            "print_time": False,
            "ipopt.print_level": s.print_level,
            "ipopt.sb": "yes",
            "ipopt.max_iter": s.max_iterations,
            "ipopt.tol": s.tolerance,
        }
        solver = ca.nlpsol("recoverability", "ipopt", nlp, options)
        limits = np.where(np.isfinite(biped.torque_limits), biped.torque_limits, np.inf)
        z_bound = np.concatenate([np.full(2 * n, np.inf), limits])
        upper = np.concatenate(
            [
                np.tile(z_bound, 2 * N),
                np.full(n * (2 * N + 1), np.inf),
                np.tile(limits, N + 1),
            ]
        )
        n_equal, n_cone = equalities.numel(), cone_values.numel()
        bounds = {
            "lbx": -upper,
            "ubx": upper,
            "lbg": np.concatenate([np.zeros(n_equal), np.full(n_cone, -np.inf)]),
            "ubg": np.zeros(n_equal + n_cone),
        }
        blocks = ((nz, N), (nz, N), (n, N + 1), (n, N), (m, N + 1))
        return _Problem(solver, interval_periods, bounds, blocks)

    def _guess(self, z0: np.ndarray, node_fractions: np.ndarray, kind: str) -> np.ndarray:
        """Initial guess: states by ``kind``, zero accelerations, commands linear in time."""
        biped, N = self.biped, self.settings.intervals
        z_star = np.concatenate([biped.equilibrium, biped.equilibrium_input])
        fractions = node_fractions[1:]
        mid_fractions = 0.5 * (node_fractions[:-1] + node_fractions[1:])
        if kind == "linear":
            nodes = z0 + np.outer(fractions, z_star - z0)
            mids = z0 + np.outer(mid_fractions, z_star - z0)
        else:
            nodes = z_star + np.outer(np.exp(-5.0 * fractions), z0 - z_star)
            mids = z_star + np.outer(np.exp(-5.0 * mid_fractions), z0 - z_star)
            nodes[-1] = z_star
        torque0, torque_star = z0[2 * biped.n_links :], biped.equilibrium_input
        commands = torque0 + np.outer(node_fractions, torque_star - torque0)
        accelerations = np.zeros(biped.n_links * (2 * N + 1))
        return np.concatenate([nodes.ravel(), mids.ravel(), accelerations, commands.ravel()])

    def _solve(self, z0: np.ndarray, factor: float, guess: str) -> _Solution | None:
        """One IPOPT solve; None unless IPOPT reports success."""
        problem = self._problem(factor)
        periods = problem.interval_periods
        node_fractions = np.r_[0.0, np.cumsum(periods)] / periods.sum()
        result = problem.solver(x0=self._guess(z0, node_fractions, guess), p=z0, **problem.bounds)
        if not problem.solver.stats()["success"]:
            return None
        values = np.asarray(result["x"]).ravel()
        sizes = np.cumsum([rows * columns for rows, columns in problem.blocks])[:-1]
        Z, Zm, _, _, U = (
            block.reshape(columns, rows)
            for block, (rows, columns) in zip(np.split(values, sizes), problem.blocks)
        )
        return _Solution(periods, np.vstack([z0, Z]), Zm, U, float(result["f"]))

    def _verify(self, solution: _Solution) -> Plan | None:
        """Re-simulate every interval on Pinocchio; None if it drifts or leaves the cone."""
        biped, s = self.biped, self.settings
        n, period, cone = biped.n_links, s.period, biped.friction_cone
        samples: dict[str, list] = {"x": [], "torque": [], "command": [], "grf": []}
        for k, count in enumerate(solution.interval_periods):
            x = solution.nodes[k, : 2 * n].copy()
            torque = solution.nodes[k, 2 * n :].copy()
            u_left, u_right = solution.node_commands[k], solution.node_commands[k + 1]
            for j in range(count):
                command = u_left + (j + 0.5) / count * (u_right - u_left)
                force = biped.grf(x, torque).copy()
                if not cone.contains(force):
                    return None
                for key, value in zip(samples, (x, torque, command, force)):
                    samples[key].append(value)
                x, torque = self._rk4(x, torque, command, period)
            if np.max(np.abs(x - solution.nodes[k + 1, : 2 * n])) > s.verify_tolerance:
                return None
        x_end, torque_end = solution.nodes[-1, : 2 * n], solution.nodes[-1, 2 * n :]
        end = (x_end, torque_end, solution.node_commands[-1], biped.grf(x_end, torque_end).copy())
        for key, value in zip(samples, end):
            samples[key].append(value)
        return Plan(
            times=period * np.arange(len(samples["x"])),
            states=np.array(samples["x"]),
            torques=np.array(samples["torque"]),
            commands=np.array(samples["command"]),
            grf=np.array(samples["grf"]),
            period=period,
        )

    def _rk4(
        self, x: np.ndarray, torque: np.ndarray, command: np.ndarray, duration: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """One RK4 step of (x, τ) on the Pinocchio model with the command held."""
        biped, a = self.biped, self.settings.actuator_bandwidth

        def rate(state: np.ndarray, actual: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return biped.dynamics(state, actual), a * (command - actual)

        k1x, k1t = rate(x, torque)
        k2x, k2t = rate(x + 0.5 * duration * k1x, torque + 0.5 * duration * k1t)
        k3x, k3t = rate(x + 0.5 * duration * k2x, torque + 0.5 * duration * k2t)
        k4x, k4t = rate(x + duration * k3x, torque + duration * k3t)
        return (
            x + duration / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            torque + duration / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t),
        )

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
        biped = self.biped
        x0 = biped.check_state(x0, "x0")
        torque0 = (
            np.zeros(biped.n_inputs) if torque0 is None else biped.check_input(torque0, "torque0")
        )
        if is_blocked(biped, x0):
            return OracleVerdict(False, None, BLOCKED, 0, 0.0, np.nan)
        if not biped.friction_cone.contains(biped.grf(x0, torque0)):
            return OracleVerdict(False, None, OUTSIDE_CONE, 0, 0.0, np.nan)
        z0 = np.concatenate([x0, torque0])
        started = time.perf_counter()
        for tried, (factor, guess) in enumerate(self.settings.starts, start=1):
            solution = self._solve(z0, factor, guess)
            plan = None if solution is None else self._verify(solution)
            if plan is not None:
                elapsed = time.perf_counter() - started
                return OracleVerdict(True, plan, FOUND, tried, elapsed, solution.cost)
        elapsed = time.perf_counter() - started
        tried = len(self.settings.starts)
        return OracleVerdict(
            False, None, f"no plan found in {tried} starts", tried, elapsed, np.nan
        )


_ORACLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Built oracles per biped, then per settings: the one-call form reuses them."""


def oracle_for(
    biped: StandingModel, settings: OracleSettings | None = None
) -> RecoverabilityOracle:
    """The :class:`RecoverabilityOracle` of (biped, settings), built on first use."""
    settings = settings or OracleSettings()
    built = _ORACLES.setdefault(biped, {})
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
