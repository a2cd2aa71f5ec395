"""The controller protocol: what :func:`gaitstop.simulate` and the sweeps ask of a controller.

A controller is an object with

- ``reset(x0, torque0)``: start a run at state ``x0 = (q, q̇)`` with the
  actuators' actual torques ``torque0`` (its own memories, its log, any
  offline planning);
- ``command(t, x) -> torque``: the joint torque command (n − 1,) for the
  measured state ``x`` at time ``t``, held for one control period;
- ``mode``: the name of the controller active at the last command
  (``"K_B"``, ``"K_G"``, ``"K_D"``, ``"plan"`` …);
- ``lyapunov``: V = ηᵀPη at the last command (``nan`` where undefined);
- ``log``: a :class:`~gaitstop.control.supervisor.SupervisorLog` of its
  switches, K_B phase starts, activations and DDP solves.

The controller never reads the plant: it sees only the measured state, and
keeps its own estimate of the actuators' torque.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """A feedback controller of a standing biped (see the module docstring)."""

    mode: str
    lyapunov: float
    log: object

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0."""

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The torque command (n − 1,) for the measured state x at time t, N m."""
