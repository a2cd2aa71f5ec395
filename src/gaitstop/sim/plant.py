"""The pinned-foot plant (the plant protocol is in :mod:`gaitstop.protocols`).

A plant is the simulated robot the controller acts on. It has

- ``biped``: the :class:`~gaitstop.model.standing_model.StandingModel` it
  simulates (possibly a perturbed copy of the controller's);
- ``pinned``: whether the foot is held whatever the force (then a contact
  state other than "held" says where the foot would have slipped or lifted);
- ``reset(x0, torque0) -> PlantMeasurement``: start at x0 with actual
  torques torque0;
- ``step(command, duration) -> PlantMeasurement``: hold ``command`` for
  ``duration`` s (a multiple of :data:`TIME_RESOLUTION`) and report the
  state reached.

:class:`PinnedFootPlant` integrates ``(q, q̇, τ)`` with the foot held by a
point contact: Pinocchio's ``constraintDynamics`` on the floating-base chain
gives ``q̈`` and the GRF; the actuators filter the commanded torque
(eq. 117). The moment the GRF leaves the plant's friction cone the foot would
slip or lift: the plant reports it and keeps the foot pinned (the caller
decides whether that ends the run).
"""

from __future__ import annotations

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.model.actuator import ActuatorModel, default_actuators
from gaitstop.model.contact_dynamics import PointContactChain
from gaitstop.model.standing_model import StandingModel
from gaitstop.protocols import FOOT_ROLL, HELD, LIFT_OFF, OVERLOAD, SLIP, PlantMeasurement


def contact_state(
    biped: StandingModel,
    grf: np.ndarray,
    torque: np.ndarray,
    pressure: tuple[np.ndarray, np.ndarray] | None = None,
) -> str:
    """The contact state of the biped's foot under ``grf`` with actual torques ``torque``.

    A point foot: :func:`cone_contact_state`. A flat foot: the friction cone
    on the ground's force under it, then the centre of pressure (beyond the
    heel or toe: :data:`~gaitstop.protocols.FOOT_ROLL`); ``pressure`` is the
    foot's :meth:`~gaitstop.contact.foot_support.FootSupport.pressure_inequalities`
    when the caller has them (a plant, every step).
    """
    if not biped.is_flat_footed:
        return cone_contact_state(biped.friction_cone, grf)
    state = cone_contact_state(biped.friction_cone, biped.foot.ground_force(grf, biped.gravity))
    if state != HELD:
        return state
    G, h = pressure or biped.foot.pressure_inequalities(biped.gravity)
    inside = G @ biped.contact_wrench(grf, torque) <= h + 1e-9
    return HELD if np.all(inside) else FOOT_ROLL


def cone_contact_state(cone: FrictionCone, grf: np.ndarray, tolerance: float = 1e-9) -> str:
    """The contact state a pinned foot would be in under ``grf``: which face of the cone fails.

    Lift-off (F_N < 0) takes precedence over overload and slip.
    """
    tangential, normal = float(grf[0]), float(grf[1])
    if normal < -tolerance:
        return LIFT_OFF
    if normal > cone.f_max + tolerance:
        return OVERLOAD
    if abs(tangential) > cone.mu * normal + tolerance:
        return SLIP
    return HELD


class PinnedFootPlant:
    """RK4 simulation of the standing robot on a pinned foot with first-order actuators.

    Parameters
    ----------
    biped : StandingModel
        The simulated robot; its friction cone decides the contact state.
    actuators : ActuatorModel, optional
        Default: bandwidth 30 rad/s (eq. 117) and the biped's torque limits.
    max_step : float
        Longest RK4 step, s.
    """

    pinned = True

    def __init__(
        self, biped: StandingModel, actuators: ActuatorModel | None = None, max_step: float = 1e-3
    ):
        self.biped = biped
        self.actuators = actuators or default_actuators(biped)
        self.max_step = max_step
        self.contact = PointContactChain(biped.chain, biped.gravity)
        self._pressure = biped.foot.pressure_inequalities(biped.gravity)
        self.n = biped.n_links
        self._state: PlantMeasurement | None = None

    def _derivative(self, state: np.ndarray, command: np.ndarray) -> np.ndarray:
        n = self.n
        x, torque = state[: 2 * n], state[2 * n :]
        if self.actuators.ideal:
            acceleration, _ = self.contact.solve(x, command)
            return np.concatenate([x[n:], acceleration, np.zeros(self.biped.n_inputs)])
        acceleration, _ = self.contact.solve(x, torque)
        return np.concatenate([x[n:], acceleration, self.actuators.rate(torque, command)])

    def grf(self, x: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """GRF (F_T, F_N) from the contact solve at x with actual torques τ."""
        return self.contact.solve(x, torque)[1]

    def _measure(self, time: float, x: np.ndarray, torque: np.ndarray) -> PlantMeasurement:
        grf = self.grf(x, torque)
        contact = contact_state(self.biped, grf, torque, self._pressure)
        self._state = PlantMeasurement(time, x, torque, grf, contact)
        return self._state

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> PlantMeasurement:
        """The plant's state at t = 0."""
        return self._measure(0.0, np.array(x0, dtype=float), np.array(torque0, dtype=float))

    def step(self, command: np.ndarray, duration: float) -> PlantMeasurement:
        """Advance ``duration`` s under the (saturated, held) command."""
        if self._state is None:
            raise RuntimeError("PinnedFootPlant.step() before reset()")
        state = self._state
        command = self.actuators.saturate(command)
        y = np.concatenate([state.x, state.torque])
        substeps = max(1, int(np.ceil(duration / self.max_step - 1e-9)))
        h = duration / substeps
        for _ in range(substeps):
            k1 = self._derivative(y, command)
            k2 = self._derivative(y + 0.5 * h * k1, command)
            k3 = self._derivative(y + 0.5 * h * k2, command)
            k4 = self._derivative(y + h * k3, command)
            y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x = y[: 2 * self.n]
        torque = command.copy() if self.actuators.ideal else y[2 * self.n :]
        return self._measure(state.time + duration, x, torque)
