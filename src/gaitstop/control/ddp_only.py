"""K_D alone: one constrained DDP from x0 to the equilibrium, then K_B (thesis §5.4)."""

from __future__ import annotations

import time

import numpy as np

from gaitstop.control.balancing import BalancingController
from gaitstop.control.robot_ddp import ConeRows, fallback_problem
from gaitstop.control.supervisor import ControllerMemory
from gaitstop.ddp import ConstrainedDDP, SolverOptions
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel
from gaitstop.protocols import BALANCING, DDP, ControllerLog, DDPActivation, Switch


class DDPOnly:
    """Plan once with DDP to x* over ``horizon`` periods, follow its policy, then K_B.

    The DDP starts from K_B's own closed-loop commands (a feasible start where
    K_B keeps the GRF in the cone).

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
    period : float
    balancing : BalancingController
    horizon : int
        DDP horizon (the thesis needed N = 800).
    alpha, max_iterations, control_weight, margin
        As in :class:`~gaitstop.control.supervisor.SwitchingSettings` (``ddp_*``).
    """

    def __init__(
        self,
        biped: StandingModel,
        actuators: ActuatorModel,
        period: float,
        balancing: BalancingController,
        horizon: int = 800,
        alpha: float = 0.5,
        max_iterations: int = 100,
        control_weight: float = 1e-6,
        margin: float = 2.5,
    ):
        for name, value in (("horizon", horizon), ("max_iterations", max_iterations)):
            if not (isinstance(value, (int, np.integer)) and value >= 1):
                raise SettingError(name, value, "a whole number >= 1")
        if not (np.isfinite(alpha) and alpha > 0.0):
            raise SettingError("alpha", alpha, "must be finite and > 0")
        for name, value in (("control_weight", control_weight), ("margin", margin)):
            if not (np.isfinite(value) and value >= 0.0):
                raise SettingError(name, value, "must be finite and >= 0")
        self.biped, self.actuators, self.period = biped, actuators, period
        self.balancing = balancing
        self.horizon, self.alpha = horizon, alpha
        self.options = SolverOptions(max_iterations=max_iterations)
        self.control_weight = control_weight
        self.cone_rows = ConeRows(biped, margin)
        self.memory = ControllerMemory(balancing.n_extension, actuators, period)
        self.reset(biped.equilibrium, np.zeros(biped.n_inputs))

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0; the first command solves the DDP."""
        self._turns = self.biped.turns(x0)
        self.memory.reset(torque0)
        self.lyapunov = np.nan
        self.log = ControllerLog()
        self.mode = DDP
        self.plan = None
        self.step_index = 0

    def _plan(self, t: float, x: np.ndarray) -> None:
        z0 = self.memory.ddp_state(x)
        problem = fallback_problem(
            self.biped,
            self.actuators,
            self.period,
            z0,
            self.biped.equilibrium,
            self.horizon,
            self.cone_rows,
            self.alpha,
            self.control_weight,
        )
        started = time.perf_counter()
        result = ConstrainedDDP(problem, self.options).solve(self._balancing_rollout(problem, x))
        self.log.ddp_activations.append(
            DDPActivation(
                t,
                result.iterations,
                time.perf_counter() - started,
                result.status.value,
                result.cost,
            )
        )
        self.log.activations[DDP] += 1
        self.plan = result

    def _balancing_rollout(self, problem, x: np.ndarray) -> np.ndarray:
        """Initial controls: K_B's commands along its own closed loop on the DDP's model."""
        n = self.biped.n_links
        z, xi = problem.x0.copy(), self.memory.xi.copy()
        controls = np.empty((self.horizon, self.biped.n_inputs))
        for k in range(self.horizon):
            step = self.balancing.step(z[: 2 * n], xi)
            controls[k] = self.actuators.saturate(step.torque)
            z = problem.dynamics.step(z, controls[k])
            xi = xi + self.period * step.extension_rate
        return controls

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """Follow the DDP policy while it lasts, then K_B."""
        x = x + self._turns
        step = self.balancing.step(x, self.memory.xi)
        self.lyapunov = step.lyapunov
        if self.plan is None:
            self._plan(t, x)
        if self.mode == DDP and self.step_index >= self.horizon:
            self.log.switches.append(Switch(t, DDP, BALANCING, "DDP horizon over"))
            self.log.balancing_starts.append((t, step.lyapunov))
            self.log.activations[BALANCING] += 1
            self.mode = BALANCING
        if self.mode == DDP:
            z = self.memory.ddp_state(x)
            command = self.plan.control(self.step_index, z)
            self.step_index += 1
        else:
            command = step.torque
        command = self.actuators.saturate(command)
        self.memory.advance(command, step.extension_rate)
        return command
