"""Algorithm 1: the switching supervisor over K_B, K_G and K_D (thesis §5.3).

The supervisor owns the switching logic and its log, nothing else:

- K_B while its command keeps the predicted GRF inside the tightened cone;
- otherwise K_G (a GRF phase), whose QP keeps the GRF inside and bounds V's
  growth by the budget the preceding K_B phase earned,
  ``β = ln(V(t_2i)/V(t_2i+1)) / ΔT``, so that ``V(t_2i+2) ≤ V(t_2i)``
  (Theorem 4, eq. 88); a GRF phase lasts at most ΔT (eq. 86);
- K_D when the QP is infeasible or the phase outlasts ΔT: DDP to
  ``x_f = x + (f + g K_B) Δt`` (eq. 112), applied until ``V < V(t_D)``
  (eq. 116) and K_B's command is admissible again.

A K_B phase resumes only once V is below V(t_2i), its value at the start of
the previous K_B phase: with first-order actuators V can grow inside a K_B
phase (the torque lags K_B's command), which Theorem 4 assumes away; this
rule keeps the sequence V(t_2i) decreasing regardless.

Every command the robot receives passes the cone check; a K_D command that
fails it (model mismatch) is projected by the cone-only QP.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from gaitstop.control.balancing import BalancingController
from gaitstop.control.grf_qp import GRFController, predict_grf, tightened_cone
from gaitstop.control.robot_ddp import ConeRows, fallback_problem
from gaitstop.ddp import ConstrainedDDP, SolverOptions
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.time_scale import speed_ratio
from gaitstop.numbers import check_field_types
from gaitstop.protocols import BALANCING, DDP, GRF, ControllerLog, DDPActivation, Switch


@dataclass(frozen=True)
class SwitchingSettings:
    """Tuning of Algorithm 1.

    Attributes
    ----------
    margin : float
        N by which a predicted GRF must stay inside each face of the cone.
    exit_margin : float
        Larger margin K_B's command must meet to end a GRF phase (hysteresis).
    safety_margin : float
        Margin of the last check every command passes (absorbs numerical error).
    ddp_margin : float
        Margin of the cone rows in K_D's problem.
    max_grf_duration : float
        ΔT of eq. 86, s.
    ddp_horizon : int
        N of K_D (thesis: 30).
    ddp_alpha : float
        Per-step rate of eq. 57 for the cone rows in K_D.
    ddp_max_iterations : int
    ddp_variant : str
        "box" (the thesis's) or "polytope".
    ddp_control_weight : float
        ε of a tiny ``ε‖u‖²`` in K_D's running cost (the thesis has none; it
        keeps Q_uu definite where the cone rows are inactive).
    ddp_solver : str
        "python": the thesis's constrained DDP (:class:`~gaitstop.ddp.ConstrainedDDP`,
        the cone as hard rows); "compiled": the same problem on the compiled
        iLQR with the cone as barriers
        (:class:`~gaitstop.control.compiled_fallback.CompiledFallback`),
        ~30 times faster per iteration. Filtered actuators only.
    """

    margin: float = 5.0
    exit_margin: float = 10.0
    safety_margin: float = 0.5
    ddp_margin: float = 2.5
    max_grf_duration: float = 0.02
    ddp_horizon: int = 30
    ddp_alpha: float = 0.5
    ddp_max_iterations: int = 30
    ddp_variant: str = "box"
    ddp_control_weight: float = 1e-6
    ddp_solver: str = "python"

    def __post_init__(self):
        check_field_types(self)
        for name in ("margin", "exit_margin", "safety_margin", "ddp_margin", "ddp_control_weight"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise SettingError(name, value, "must be finite and >= 0")
        for name in ("max_grf_duration", "ddp_alpha"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise SettingError(name, value, "must be finite and > 0")
        for name in ("ddp_horizon", "ddp_max_iterations"):
            value = getattr(self, name)
            if not (isinstance(value, (int, np.integer)) and value >= 1):
                raise SettingError(name, value, "a whole number >= 1")
        if self.exit_margin < self.margin:
            raise SettingError("exit_margin", self.exit_margin, f">= margin ({self.margin})")
        if self.ddp_variant not in ("box", "polytope"):
            raise SettingError("ddp_variant", self.ddp_variant, "'box' or 'polytope'")
        if self.ddp_solver not in ("python", "compiled"):
            raise SettingError("ddp_solver", self.ddp_solver, "'python' or 'compiled'")

    @classmethod
    def for_robot(cls, biped: StandingModel, **given) -> SwitchingSettings:
        """The default settings carried to ``biped``, then ``given`` fields.

        ΔT (a duration) is divided by λ = T_RABBIT / T
        (:mod:`gaitstop.model.time_scale`; exactly 1 on RABBIT). The cone
        margins stay in newtons: they absorb the one-period prediction error
        of the GRF, which does not shrink with the robot's weight (scaled by
        m g they fail on Bolt: a 0.2 N margin lets a 60 N spike through; the
        MPC's margins come from the robot's uncertainty instead,
        :func:`~gaitstop.control.margins.uncertainty_margins`).
        """
        scaled = replace(cls(), max_grf_duration=cls().max_grf_duration / speed_ratio(biped))
        return replace(scaled, **given)


class ControllerMemory:
    """The controller's own states: K_B's extension ξ and its estimate τ̂ of the actual torque."""

    def __init__(self, n_extension: int, actuators: ActuatorModel, period: float):
        self.actuators, self.period = actuators, period
        self.xi = np.zeros(n_extension)
        self.torque = np.zeros(actuators.torque_limits.size)

    def reset(self, torque: np.ndarray) -> None:
        """Start a run with ξ = 0 and τ̂ = the known initial torque."""
        self.xi[:] = 0.0
        self.torque = torque.copy()

    def ddp_state(self, x: np.ndarray) -> np.ndarray:
        """K_D's state: z = (x, τ̂), or x itself with ideal actuators."""
        return x if self.actuators.ideal else np.concatenate([x, self.torque])

    def advance(self, command: np.ndarray, extension_rate: np.ndarray) -> None:
        """After a command: ξ ← ξ + T w, τ̂ ← the filter's exact response."""
        self.xi = self.xi + self.period * extension_rate
        self.torque = self.actuators.advance(self.torque, command, self.period)


class SwitchingController:
    """K_B / K_G / K_D under Algorithm 1.

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
    period : float
        Control period, s.
    settings : SwitchingSettings, optional
    balancing : BalancingController, optional
        Reuse an already built K_B.
    """

    def __init__(
        self,
        biped: StandingModel,
        actuators: ActuatorModel,
        period: float,
        settings: SwitchingSettings | None = None,
        balancing: BalancingController | None = None,
    ):
        self.biped, self.actuators, self.period = biped, actuators, period
        self.settings = settings or SwitchingSettings.for_robot(biped)
        self.balancing = balancing or BalancingController(biped)
        self.grf = GRFController(biped, actuators, period, self.settings.margin)
        self.safety = GRFController(biped, actuators, period, self.settings.safety_margin)
        self.cone_rows = ConeRows(biped, self.settings.ddp_margin)
        self.memory = ControllerMemory(self.balancing.n_extension, actuators, period)
        self.ddp_options = SolverOptions(
            variant=self.settings.ddp_variant, max_iterations=self.settings.ddp_max_iterations
        )
        self._compiled = None
        if self.settings.ddp_solver == "compiled":
            if actuators.ideal:
                raise SettingError(
                    "ddp_solver", "compiled", "the compiled K_D models filtered actuators"
                )
            from gaitstop.control.compiled_fallback import CompiledFallback

            self._compiled = CompiledFallback(
                biped,
                actuators,
                period,
                self.settings.ddp_horizon,
                self.settings.ddp_margin,
                self.settings.ddp_control_weight,
                self.settings.ddp_max_iterations,
            )
        self._enter = tightened_cone(biped.friction_cone, self.settings.margin)
        self._exit = tightened_cone(biped.friction_cone, self.settings.exit_margin)
        self._cone = tightened_cone(biped.friction_cone, self.settings.safety_margin)
        self.reset(biped.equilibrium, np.zeros(biped.n_inputs))

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0: K_B active, empty log."""
        self._turns = self.biped.turns(x0)
        self.memory.reset(torque0)
        self.mode = BALANCING
        self.lyapunov = np.nan
        self.log = ControllerLog()
        self._phase_start = 0.0
        self._budget = 0.0
        self._ddp = None
        self._started = False
        self.grf.reset()
        self.safety.reset()

    @property
    def _phase_reference(self) -> float:
        """V(t_2i): V at the start of the last K_B phase; K_B resumes only below it (eq. 88)."""
        return self.log.balancing_starts[-1][1]

    def _switch(self, t: float, target: str, reason: str, lyapunov: float) -> None:
        self.log.switches.append(Switch(t, self.mode, target, reason))
        if target == BALANCING:
            self.log.balancing_starts.append((t, lyapunov))
        if target == GRF:
            start_value = self.log.balancing_starts[-1][1]
            earned = np.log(start_value / lyapunov) if lyapunov < start_value else 0.0
            self._budget = earned / self.settings.max_grf_duration
        self.log.activations[target] += 1
        self.mode = target
        self._phase_start = t

    def _solve_ddp(self, t: float, x: np.ndarray, balancing_torque: np.ndarray) -> None:
        settings = self.settings
        horizon_time = settings.ddp_horizon * self.period
        target = x + horizon_time * self.biped.dynamics(x, balancing_torque)
        z0 = self.memory.ddp_state(x)
        initial = np.tile(self.memory.torque, (settings.ddp_horizon, 1))
        started = time.perf_counter()
        if self._compiled is not None:
            result = self._compiled.solve(z0, target, initial)
        else:
            problem = fallback_problem(
                self.biped,
                self.actuators,
                self.period,
                z0,
                target,
                settings.ddp_horizon,
                self.cone_rows,
                settings.ddp_alpha,
                settings.ddp_control_weight,
            )
            result = ConstrainedDDP(problem, self.ddp_options).solve(initial)
        elapsed = time.perf_counter() - started
        self.log.ddp_activations.append(
            DDPActivation(t, result.iterations, elapsed, result.status.value, result.cost)
        )
        usable = result.status.value in ("converged", "max iterations")
        self._ddp = {"result": result if usable else None, "step": 0, "entry": None}

    def _ddp_plan_over(self) -> bool:
        return self._ddp["step"] >= self.settings.ddp_horizon

    def _ddp_command(self, x: np.ndarray) -> np.ndarray | None:
        """The plan's feedback command, or None if its solve failed (then K_B, projected)."""
        plan = self._ddp
        step, plan["step"] = plan["step"], plan["step"] + 1
        if plan["result"] is None:
            return None
        z = self.memory.ddp_state(x)
        return plan["result"].control(step, z)

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The torque command at time t for the measured state x."""
        x = x + self._turns
        step = self.balancing.step(x, self.memory.xi)
        u_b, lyapunov = step.torque, step.lyapunov
        self.lyapunov = lyapunov
        if not self._started:
            self._started = True
            self.log.balancing_starts.append((t, lyapunov))
            self.log.activations[BALANCING] += 1
        prediction = predict_grf(self.biped, self.actuators, x, self.memory.torque, self.period)
        command = self._select(t, x, u_b, lyapunov, prediction)
        if not prediction.satisfies(command, *self._cone):
            rate = self.balancing.lyapunov_rate(x, self.memory.xi)
            safe = self.safety.solve(
                prediction, self.memory.torque, command, rate, lyapunov, np.inf
            )
            if safe.torque is not None:
                command = safe.torque
        command = self.actuators.saturate(command)
        self.memory.advance(command, step.extension_rate)
        return command

    def _select(self, t, x, u_b, lyapunov, prediction) -> np.ndarray:
        settings = self.settings
        if self.mode == BALANCING:
            if prediction.satisfies(u_b, *self._enter):
                return u_b
            self._switch(t, GRF, "K_B's command would leave the cone", lyapunov)
        if self.mode == GRF:
            if prediction.satisfies(u_b, *self._exit) and lyapunov < self._phase_reference:
                self._switch(t, BALANCING, "K_B's command admissible again", lyapunov)
                return u_b
            if t - self._phase_start <= settings.max_grf_duration:
                rate = self.balancing.lyapunov_rate(x, self.memory.xi)
                solution = self.grf.solve(
                    prediction, self.memory.torque, u_b, rate, lyapunov, self._budget
                )
                if solution.torque is not None:
                    return solution.torque
                reason = "no admissible torque keeps V within its budget (QP infeasible)"
            else:
                reason = "GRF phase longer than ΔT"
            self._switch(t, DDP, reason, lyapunov)
            self._solve_ddp(t, x, u_b)
            self._ddp["entry"] = lyapunov
        if lyapunov < min(self._ddp["entry"], self._phase_reference) and prediction.satisfies(
            u_b, *self._exit
        ):
            self._switch(t, BALANCING, "V below V(t_D) (eq. 116) and below V(t_2i)", lyapunov)
            return u_b
        if self._ddp_plan_over():
            entry = self._ddp["entry"]
            self.log.activations[DDP] += 1
            self._solve_ddp(t, x, u_b)
            self._ddp["entry"] = entry
        command = self._ddp_command(x)
        return u_b if command is None else command
