"""K_B alone: the balancing controller's command is sent whatever the cone says."""

from __future__ import annotations

import numpy as np

from gaitstop.control.balancing import BalancingController
from gaitstop.control.supervisor import ControllerMemory
from gaitstop.model.actuator import ActuatorModel
from gaitstop.protocols import BALANCING, ControllerLog


class BalancingOnly:
    """K_B (eq. 70) with its dynamic extension and torque estimate, and no switching.

    Parameters
    ----------
    balancing : BalancingController
    actuators : ActuatorModel
        The controller's model of the actuators (limits, and the filter its
        torque estimate follows).
    period : float
        Control period, s.
    """

    def __init__(self, balancing: BalancingController, actuators: ActuatorModel, period: float):
        self.balancing = balancing
        self.actuators = actuators
        self.memory = ControllerMemory(balancing.n_extension, actuators, period)
        self.reset(balancing.biped.equilibrium, np.zeros(actuators.torque_limits.size))

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0 (ξ = 0)."""
        self._turns = self.balancing.biped.turns(x0)
        self.memory.reset(torque0)
        self.mode = BALANCING
        self.lyapunov = np.nan
        self.log = ControllerLog()
        self._started = False

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """K_B's saturated command for the measured state x."""
        x = x + self._turns
        step = self.balancing.step(x, self.memory.xi)
        self.lyapunov = step.lyapunov
        if not self._started:
            self._started = True
            self.log.balancing_starts.append((t, step.lyapunov))
            self.log.activations[BALANCING] += 1
        command = self.actuators.saturate(step.torque)
        self.memory.advance(command, step.extension_rate)
        return command
