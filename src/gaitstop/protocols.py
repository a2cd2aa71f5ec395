"""The two sides of a closed loop: what a controller and a plant promise each other.

:func:`gaitstop.simulate`, the sweeps and the studies run any controller
against any plant through these protocols; controllers, plants and results
import them from here, so none of them imports another.

Controllers
-----------
A controller is an object with

- ``reset(x0, torque0)``: start a run at state ``x0 = (q, q̇)`` with the
  actuators' actual torques ``torque0`` (its own memories, its log, any
  offline planning);
- ``command(t, x) -> torque``: the joint torque command (n − 1,) for the
  measured state ``x`` at time ``t``, held for one control period;
- ``mode``: the name of the controller active at the last command
  (``"K_B"``, ``"K_G"``, ``"K_D"``, ``"plan"`` …);
- ``lyapunov``: V = ηᵀPη at the last command (``nan`` where undefined);
- ``log``: a :class:`ControllerLog` of its
  switches, K_B phase starts, activations and DDP solves.

The controller never reads the plant: it sees only the measured state, and
keeps its own estimate of the actuators' torque.

Plants
------
A plant is the simulated robot the controller acts on (the pinned foot,
:class:`~gaitstop.sim.plant.PinnedFootPlant`; MuJoCo,
:class:`~gaitstop.sim.mujoco_plant.MujocoPlant`). It has

- ``biped``: the :class:`~gaitstop.model.standing_model.StandingModel` it
  simulates (possibly a perturbed copy of the controller's);
- ``pinned``: whether the foot is held whatever the force (then a contact
  state other than "held" says where the foot would have slipped or lifted);
- ``reset(x0, torque0) -> PlantMeasurement``: start at x0 with actual
  torques torque0;
- ``step(command, duration) -> PlantMeasurement``: hold ``command`` for
  ``duration`` s (a multiple of :data:`TIME_RESOLUTION`) and report the
  state reached.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from gaitstop.model.standing_model import StandingModel

BALANCING, GRF, DDP = "K_B", "K_G", "K_D"
MODES = (BALANCING, GRF, DDP)


@runtime_checkable
class Controller(Protocol):
    """A feedback controller of a standing biped (see the module docstring)."""

    mode: str
    lyapunov: float
    log: object

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0."""

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The torque command (n − 1,) for the measured state x at time t, N m.

        A controller whose planner runs beside the control loop and is only
        simulated inside this call reports the seconds it spent on it as
        ``planner_time`` (optional): the loop's own compute time, which
        ``latency="measured"`` charges, is the rest.
        """


@dataclass
class Switch:
    """A change of controller."""

    time: float
    source: str
    target: str
    reason: str


@dataclass
class DDPActivation:
    """One K_D solve."""

    time: float
    iterations: int
    solve_time: float
    status: str
    cost: float


@dataclass
class ControllerLog:
    """A controller's record of a run: its switches, K_B phase starts, activations and DDP solves.

    What Theorem 4 and the user need to see of a run.
    """

    switches: list = field(default_factory=list)
    balancing_starts: list = field(default_factory=list)
    ddp_activations: list = field(default_factory=list)
    activations: dict = field(default_factory=lambda: {mode: 0 for mode in MODES})

    def lyapunov_at_balancing_starts(self) -> np.ndarray:
        """V(t_2i), i = 0, 1, …"""
        return np.array([v for _, v in self.balancing_starts])

    def theorem4_holds(self) -> bool:
        """Whether V(t_2i+2) < V(t_2i) at every balancing-phase start (eq. 88)."""
        values = self.lyapunov_at_balancing_starts()
        return bool(np.all(np.diff(values) < 0.0)) if values.size > 1 else True


TIME_RESOLUTION = 1e-4
"""s: every plant honours step durations that are multiples of this."""

HELD, SLIP, LIFT_OFF, OVERLOAD = "held", "slip", "lift-off", "overload"
FOOT_ROLL = "foot roll"
"""A flat foot's centre of pressure at its heel or toe: the foot would roll about that edge."""


@dataclass
class PlantMeasurement:
    """What a plant reports at one instant.

    Attributes
    ----------
    time : float
        s since the reset.
    x : numpy.ndarray
        Standing state (q, q̇), 2n; q0 the absolute angle of link 0.
    torque : numpy.ndarray
        Actual joint torques τ (n − 1,), N m.
    grf : numpy.ndarray
        Ground reaction force (F_T, F_N), N.
    contact : str
        ``"held"`` (foot still, GRF in the cone), ``"slip"``, ``"lift-off"``
        or ``"overload"`` (F_N above F_max).
    slip : float
        Horizontal drift of the contact point since the reset, m (rolling
        removed; 0 for a pinned foot).
    """

    time: float
    x: np.ndarray
    torque: np.ndarray
    grf: np.ndarray
    contact: str = HELD
    slip: float = 0.0


@runtime_checkable
class Plant(Protocol):
    """A simulated standing biped (see the module docstring)."""

    biped: StandingModel
    pinned: bool

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> PlantMeasurement:
        """Start at x0 with actual torques torque0."""

    def step(self, command: np.ndarray, duration: float) -> PlantMeasurement:
        """Hold ``command`` for ``duration`` s and report the state reached."""
