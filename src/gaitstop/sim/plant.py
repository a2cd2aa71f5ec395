"""The simulated robot: contact dynamics with the foot pinned, and its actuators.

The plant integrates ``(q, q̇, τ)``: Pinocchio's ``constraintDynamics`` on the
floating-base chain with the foot held by a point contact gives ``q̈`` and
the GRF; the actuators filter the commanded torque (eq. 117). The moment the
GRF leaves the friction cone the foot would slip or lift: the plant reports
it, and keeps the foot pinned (the caller decides whether that ends the run).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.model.contact_dynamics import PointContactChain
from gaitstop.model.standing_model import StandingModel
from gaitstop.sim.actuator import ActuatorModel


@dataclass
class PlantState:
    """Time, robot state x = (q, q̇), actual joint torques τ, and the GRF at that instant."""

    time: float
    x: np.ndarray
    torque: np.ndarray
    grf: np.ndarray


class PinnedFootPlant:
    """RK4 simulation of the standing robot on a pinned foot with first-order actuators.

    Parameters
    ----------
    model : StandingModel
    actuators : ActuatorModel
    substeps : int
        RK4 steps per control period.
    """

    def __init__(self, model: StandingModel, actuators: ActuatorModel, substeps: int = 1):
        self.model = model
        self.actuators = actuators
        self.substeps = substeps
        self.contact = PointContactChain(model.chain, model.gravity)
        self.n = model.n_links

    def _derivative(self, state: np.ndarray, command: np.ndarray) -> np.ndarray:
        n = self.n
        x, torque = state[: 2 * n], state[2 * n :]
        if self.actuators.ideal:
            acceleration, _ = self.contact.solve(x, command)
            return np.concatenate([x[n:], acceleration, np.zeros(n - 1)])
        acceleration, _ = self.contact.solve(x, torque)
        return np.concatenate([x[n:], acceleration, self.actuators.rate(torque, command)])

    def grf(self, x: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """GRF (F_T, F_N) from the contact solve at x with actual torques τ."""
        return self.contact.solve(x, torque)[1]

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> PlantState:
        """The plant's state at t = 0."""
        return PlantState(0.0, x0.copy(), torque0.copy(), self.grf(x0, torque0))

    def step(self, state: PlantState, command: np.ndarray, period: float) -> PlantState:
        """Advance one control period under the (saturated, held) command."""
        command = self.actuators.saturate(command)
        y = np.concatenate([state.x, state.torque])
        h = period / self.substeps
        for _ in range(self.substeps):
            k1 = self._derivative(y, command)
            k2 = self._derivative(y + 0.5 * h * k1, command)
            k3 = self._derivative(y + 0.5 * h * k2, command)
            k4 = self._derivative(y + h * k3, command)
            y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x = y[: 2 * self.n]
        torque = command.copy() if self.actuators.ideal else y[2 * self.n :]
        return PlantState(state.time + period, x, torque, self.grf(x, torque))
