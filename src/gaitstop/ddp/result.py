"""What a DDP solve returns."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class Status(enum.Enum):
    """How a solve ended. A numerical failure is a status, never an exception."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "max iterations"
    DIVERGED = "diverged"
    INFEASIBLE_START = "infeasible start"


@dataclass
class DDPResult:
    """Outcome of :meth:`gaitstop.ddp.ConstrainedDDP.solve`.

    Attributes
    ----------
    status : Status
    iterations : int
        Accepted-or-attempted iterations (backward + forward passes).
    costs : list of float
        Cost of the initial rollout, then after every iteration.
    constraint_violation : float
        Largest violation over the nodes of the problem's constraints, in
        their own units (0 when all hold).
    iteration_times : list of float
        Wall time of each iteration, s.
    xs : numpy.ndarray
        States (N+1, nx).
    us : numpy.ndarray
        Controls (N, nu).
    feedforward : numpy.ndarray
        The policy's k_i (N, nu).
    feedback : numpy.ndarray
        The policy's K_i (N, nu, nx): ``u = u_i + k_i + K_i (x − x_i)``
        (with the final k applied, ``u_i`` already includes k_i).
    message : str
        A human-readable reason for the status.
    """

    status: Status
    iterations: int
    costs: list
    constraint_violation: float
    iteration_times: list
    xs: np.ndarray
    us: np.ndarray
    feedforward: np.ndarray
    feedback: np.ndarray
    message: str = ""

    @property
    def cost(self) -> float:
        """Final cost."""
        return self.costs[-1]

    @property
    def converged(self) -> bool:
        """Whether the solver met its convergence criteria."""
        return self.status is Status.CONVERGED

    def control(self, i: int, x: np.ndarray) -> np.ndarray:
        """The feedback policy's control at node ``i`` for state ``x``."""
        return self.us[i] + self.feedback[i] @ (x - self.xs[i])
