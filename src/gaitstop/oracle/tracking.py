"""Tracking the oracle's plan: a time-varying LQR, then K_B (notes §8).

:class:`PlanTracker` follows a :class:`~gaitstop.oracle.collocation.Plan`
with a time-varying discrete LQR on the linearised dynamics of the
controller's own state ``z = (x, τ̂)``: ``τ̂`` is its estimate of the actual
joint torques, advanced through the actuator model's exact zero-order-hold
response after every command (as :class:`~gaitstop.control.supervisor.ControllerMemory`
does); it never reads the plant. At each plan sample ``k``

    ż = J(z) z + … ,  J = [[∂f/∂x, ∂f/∂τ], [0, −a I]],  ∂ż/∂u = [0; a I]

is discretised exactly over one period (matrix exponential of the augmented
``[[J, B], [0, 0]]``), and the Riccati recursion runs backwards from the
infinite-horizon solution at x*. When the plan ends it hands over to K_B
(:class:`~gaitstop.control.balancing.BalancingController`), whose dynamic
extension starts at the model's joint accelerations under ``τ̂``.

:class:`OracleController` asks the oracle on ``reset`` and tracks the plan it
gets, or runs K_B alone when there is none.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import solve_discrete_are

from gaitstop.control.balancing import BalancingController
from gaitstop.control.plan import Plan
from gaitstop.control.supervisor import ControllerMemory
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel, default_actuators
from gaitstop.model.standing_model import StandingModel
from gaitstop.oracle.collocation import OracleSettings, OracleVerdict, oracle_for
from gaitstop.protocols import BALANCING, ControllerLog, Switch

PLAN = "plan"
"""Mode name while a plan is tracked."""
EXPONENTIAL_ORDER = 5
"""Terms of the Taylor series of the discretising matrix exponential."""


@dataclass(frozen=True)
class TrackingWeights:
    """LQR weights of the tracker (per unit: rad, rad/s, N m).

    Attributes
    ----------
    angle, velocity, torque : float
        Weights on the errors of q, q̇ and τ̂.
    command : float
        Weight on the command's deviation from the plan's.
    """

    angle: float = 1e3
    velocity: float = 10.0
    torque: float = 1e-4
    command: float = 1e-3


def augmented_jacobian(
    biped: StandingModel, actuators: ActuatorModel, x: np.ndarray, torque: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of ``ż = (f(x, τ), a (u − τ))`` w.r.t. ``z = (x, τ)`` and the command ``u``.

    Returns
    -------
    state : numpy.ndarray
        (2n + m) × (2n + m): ``[[∂f/∂x, ∂f/∂τ], [0, −a I]]``.
    command : numpy.ndarray
        (2n + m) × m: ``[0; a I]``.
    """
    derivatives = biped.dynamics_derivatives(x, torque)
    nx, m = x.size, torque.size
    state = np.zeros((nx + m, nx + m))
    state[:nx, :nx] = derivatives.state
    state[:nx, nx:] = derivatives.input
    state[nx:, nx:] = -actuators.bandwidth * np.eye(m)
    command = np.zeros((nx + m, m))
    command[nx:] = actuators.bandwidth * np.eye(m)
    return state, command


def discrete_linearisation(
    biped: StandingModel,
    actuators: ActuatorModel,
    x: np.ndarray,
    torque: np.ndarray,
    period: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of ``z_{k+1} ≈ A_d z_k + B_d u_k`` over one held period (ZOH).

    ``exp([[J, B], [0, 0]] T)`` by its Taylor series to ``EXPONENTIAL_ORDER``:
    at 1 kHz ``‖J‖ T ≲ 0.1``, so the truncation error is below 1e-7, and the
    series costs a fiftieth of :func:`scipy.linalg.expm` (1 ms a call here).
    """
    state, command = augmented_jacobian(biped, actuators, x, torque)
    size, m = state.shape[0], command.shape[1]
    block = np.zeros((size + m, size + m))
    block[:size, :size] = state * period
    block[:size, size:] = command * period
    term = np.eye(size + m)
    exponential = term.copy()
    for order in range(1, EXPONENTIAL_ORDER + 1):
        term = term @ block / order
        exponential += term
    return exponential[:size, :size], exponential[:size, size:]


def _riccati_gains(
    linearisations: list, terminal: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """Feedback gains K_k (u = u_k − K_k δz_k) of the finite-horizon discrete LQR."""
    P = terminal
    gains = []
    for A, B in reversed(linearisations):
        BtP = B.T @ P
        K = np.linalg.solve(R + BtP @ B, BtP @ A)
        P = Q + A.T @ P @ (A - B @ K)
        P = 0.5 * (P + P.T)
        gains.append(K)
    return np.array(gains[::-1])


class PlanTracker:
    """Track a plan with a time-varying LQR, then hand over to K_B (a Controller).

    Parameters
    ----------
    biped : StandingModel
    plan : Plan or None
        The plan to track; None runs K_B from the start.
    actuators : ActuatorModel, optional
        The controller's model of the actuators (default: 30 rad/s and the
        biped's torque limits).
    period : float
        Control period, s; must be the plan's.
    balancing : BalancingController, optional
        Reuse a built K_B.
    weights : TrackingWeights, optional

    Attributes
    ----------
    mode : str
        ``"plan"`` while tracking, then ``"K_B"``.
    lyapunov : float
        K_B's V at the last command (``nan`` while tracking).
    log : ControllerLog
        Activations counted under ``"plan"`` and ``"K_B"``, the hand-over as a switch.

    Raises
    ------
    SettingError
        ``period`` differs from the plan's, or the actuators are ideal.
    """

    def __init__(
        self,
        biped: StandingModel,
        plan: Plan | None,
        actuators: ActuatorModel | None = None,
        period: float = 1e-3,
        balancing: BalancingController | None = None,
        weights: TrackingWeights | None = None,
    ):
        if plan is not None and not np.isclose(plan.period, period, rtol=0.0, atol=1e-12):
            raise SettingError("period", period, f"the plan was built for {plan.period} s")
        self.biped, self.plan, self.period = biped, plan, period
        self.actuators = actuators or default_actuators(biped)
        if self.actuators.ideal:
            raise SettingError("actuators", self.actuators.bandwidth, "a finite bandwidth")
        self.balancing = balancing or BalancingController(biped)
        self.weights = weights or TrackingWeights()
        self.memory = ControllerMemory(self.balancing.n_extension, self.actuators, period)
        self.gains = None if plan is None else self._gains(plan)
        self.reset(biped.equilibrium, np.zeros(biped.n_inputs))

    def _gains(self, plan: Plan) -> np.ndarray:
        biped, w = self.biped, self.weights
        n, m = biped.n_links, biped.n_inputs
        Q = np.diag(np.r_[np.full(n, w.angle), np.full(n, w.velocity), np.full(m, w.torque)])
        R = w.command * np.eye(m)
        linearisations = [
            discrete_linearisation(biped, self.actuators, x, torque, self.period)
            for x, torque in zip(plan.states[:-1], plan.torques[:-1])
        ]
        A, B = discrete_linearisation(
            biped, self.actuators, biped.equilibrium, biped.equilibrium_input, self.period
        )
        return _riccati_gains(linearisations, solve_discrete_are(A, B, Q, R), Q, R)

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0: the plan from its first sample."""
        self._turns = self.biped.turns(x0)
        self.memory.reset(np.asarray(torque0, dtype=float))
        self.mode = PLAN if self.plan is not None else BALANCING
        self.lyapunov = np.nan
        self.log = ControllerLog()
        self.log.activations[PLAN] = 0
        self._started = False

    def _start_balancing(self, t: float, x: np.ndarray) -> None:
        """K_B takes over: ξ from the model's joint accelerations under τ̂."""
        n = self.biped.n_links
        self.memory.xi[:] = self.biped.dynamics(x, self.memory.torque)[n + 2 :]
        lyapunov = self.balancing.step(x, self.memory.xi).lyapunov
        if self.mode == PLAN:
            self.log.switches.append(Switch(t, PLAN, BALANCING, "plan ended"))
        self.log.balancing_starts.append((t, lyapunov))
        self.log.activations[BALANCING] += 1
        self.mode = BALANCING

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The torque command at time t for the measured state x, N m."""
        x = x + self._turns
        if not self._started:
            self._started = True
            if self.mode == PLAN:
                self.log.activations[PLAN] += 1
            else:
                self._start_balancing(t, x)
        index = int(round(t / self.period))
        if self.mode == PLAN and index >= self.gains.shape[0]:
            self._start_balancing(t, x)
        if self.mode == PLAN:
            plan = self.plan
            deviation = np.concatenate(
                [x - plan.states[index], self.memory.torque - plan.torques[index]]
            )
            command = self.actuators.saturate(plan.commands[index] - self.gains[index] @ deviation)
            self.memory.advance(command, np.zeros(self.balancing.n_extension))
            return command
        step = self.balancing.step(x, self.memory.xi)
        self.lyapunov = step.lyapunov
        command = self.actuators.saturate(step.torque)
        self.memory.advance(command, step.extension_rate)
        return command


class OracleController:
    """Ask the oracle at reset; track its plan, or run K_B alone without one (a Controller).

    Parameters
    ----------
    biped : StandingModel
    settings : OracleSettings, optional
        Its ``period`` and ``actuator_bandwidth`` are replaced by this
        controller's.
    actuators : ActuatorModel, optional
        Default: 30 rad/s and the biped's torque limits.
    period : float
        Control period, s.
    balancing : BalancingController, optional

    Attributes
    ----------
    verdict : OracleVerdict or None
        The oracle's answer at the last reset.
    """

    def __init__(
        self,
        biped: StandingModel,
        settings: OracleSettings | None = None,
        actuators: ActuatorModel | None = None,
        period: float = 1e-3,
        balancing: BalancingController | None = None,
    ):
        self.biped, self.period = biped, period
        self.actuators = actuators or default_actuators(biped)
        self.settings = replace(
            settings or OracleSettings(),
            period=period,
            actuator_bandwidth=self.actuators.bandwidth,
        )
        self.balancing = balancing or BalancingController(biped)
        self.verdict: OracleVerdict | None = None
        self._tracker = PlanTracker(biped, None, self.actuators, period, self.balancing)

    @property
    def mode(self) -> str:
        """``"plan"`` while a plan is tracked, else ``"K_B"``."""
        return self._tracker.mode

    @property
    def lyapunov(self) -> float:
        """K_B's V at the last command (``nan`` while tracking)."""
        return self._tracker.lyapunov

    @property
    def log(self) -> ControllerLog:
        """The tracker's log; without a plan its first switch says why."""
        return self._tracker.log

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Ask the oracle from (x0, torque0) and start tracking its plan (or K_B alone)."""
        turned = x0 + self.biped.turns(x0)
        self.verdict = oracle_for(self.biped, self.settings).verdict(turned, torque0)
        plan = self.verdict.plan
        self._tracker = PlanTracker(self.biped, plan, self.actuators, self.period, self.balancing)
        self._tracker.reset(x0, torque0)
        if plan is None:
            self.log.switches.append(
                Switch(0.0, PLAN, BALANCING, f"no plan found: {self.verdict.reason}")
            )

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The torque command at time t for the measured state x, N m."""
        return self._tracker.command(t, x)
