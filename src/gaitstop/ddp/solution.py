"""What :meth:`gaitstop.ddp.Problem.solve` returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.ddp.inequalities import RelaxedBarrier
from gaitstop.ddp.result import DDPResult, Status


@dataclass(frozen=True)
class Solution:
    """A solve of a posed problem, judged on the problem as posed.

    Attributes
    ----------
    solver : str
        "python" or "compiled".
    result : DDPResult
        The solver's own record. Its ``costs`` are those of the problem the
        solver minimised: with a barrier, the posed cost plus the barrier's;
        its ``constraint_violation`` is the solver's own (the compiled iLQR
        reports none): read this object's instead.
    cost : float
        J of the posed problem (without any barrier) at the final ``(xs, us)``.
    constraint_violation : float
        Largest violation of the posed constraints at the final trajectory:
        the control bounds, the rows (eq. 57 for state inequalities) and the
        original ``h(x) ≥ 0`` at every state; 0 when all hold.
    barrier : RelaxedBarrier or None
        The barrier the constraint rows were replaced by, if any.
    """

    solver: str
    result: DDPResult
    cost: float
    constraint_violation: float
    barrier: RelaxedBarrier | None = None

    @property
    def xs(self) -> np.ndarray:
        """States (N+1, nx)."""
        return self.result.xs

    @property
    def us(self) -> np.ndarray:
        """Controls (N, nu)."""
        return self.result.us

    @property
    def status(self) -> Status:
        """How the solve ended."""
        return self.result.status

    @property
    def converged(self) -> bool:
        """Whether the solver met its convergence criteria."""
        return self.result.converged

    @property
    def iterations(self) -> int:
        """Iterations the solver ran."""
        return self.result.iterations

    @property
    def iteration_times(self) -> list:
        """Wall time of each iteration, s."""
        return self.result.iteration_times
