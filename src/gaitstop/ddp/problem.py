"""The optimal control problem DDP solves (eq. 40-41).

``x_{i+1} = F(x_i, u_i)``, ``J = Φ(x_N) + Σ_{i<N} L(x_i, u_i)``, subject to
per-node constraints on the controls (see :mod:`gaitstop.ddp.constraints`).
Derivatives are asked for along a whole trajectory at once, so that a model
may vectorise them over the nodes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


class Dynamics(Protocol):
    """Discrete dynamics ``x⁺ = F(x, u)`` with first derivatives."""

    state_dimension: int
    control_dimension: int
    time_step: float

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The next state."""

    def derivatives(self, xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``F_x`` (N, nx, nx) and ``F_u`` (N, nx, nu) at every node of a trajectory.

        A model may also define ``second_derivatives(xs, us)`` returning
        ``F_xx`` (N, nx, nx, nx), ``F_ux`` (N, nx, nu, nx) and ``F_uu``
        (N, nx, nu, nu), first index the state component; the solver then
        runs full DDP.
        """


@dataclass(frozen=True)
class CostDerivatives:
    """Gradients and Hessians of a running cost along a trajectory, node-first arrays."""

    lx: np.ndarray
    lu: np.ndarray
    lxx: np.ndarray
    luu: np.ndarray
    lux: np.ndarray


class Cost(Protocol):
    """Running cost ``L(x, u)``."""

    def value(self, x: np.ndarray, u: np.ndarray) -> float:
        """L at one node."""

    def derivatives(self, xs: np.ndarray, us: np.ndarray) -> CostDerivatives:
        """Derivatives at every node."""


class TerminalCost(Protocol):
    """Terminal cost ``Φ(x)``."""

    def value(self, x: np.ndarray) -> float:
        """Φ at the final state."""

    def derivatives(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``Φ_x`` (nx,) and ``Φ_xx`` (nx, nx)."""


@dataclass
class ShootingProblem:
    """Dynamics, costs, horizon, initial state and constraints of one DDP problem.

    Attributes
    ----------
    dynamics : Dynamics
    running_cost : Cost
    terminal_cost : TerminalCost
    x0 : numpy.ndarray
    horizon : int
        Number of control intervals N.
    constraints : sequence
        :class:`~gaitstop.ddp.constraints.ControlBounds`,
        :class:`~gaitstop.ddp.constraints.ControlConstraint` and
        :class:`~gaitstop.ddp.constraints.StateConstraint` objects.
    name : str
    """

    dynamics: Dynamics
    running_cost: Cost
    terminal_cost: TerminalCost
    x0: np.ndarray
    horizon: int
    constraints: Sequence = field(default_factory=tuple)
    name: str = "problem"

    def rollout(self, us: np.ndarray) -> np.ndarray:
        """States (N+1, nx) from ``x0`` under the open-loop controls ``us`` (N, nu)."""
        xs = np.empty((self.horizon + 1, self.x0.size))
        xs[0] = self.x0
        for i in range(self.horizon):
            xs[i + 1] = self.dynamics.step(xs[i], us[i])
        return xs

    def cost(self, xs: np.ndarray, us: np.ndarray) -> float:
        """Total cost J of a trajectory."""
        running = sum(self.running_cost.value(x, u) for x, u in zip(xs[:-1], us))
        return float(running + self.terminal_cost.value(xs[-1]))
