"""Constrained differential dynamic programming (thesis Chapter 4).

A generic solver: problems are discrete dynamics, costs and constraints with
their derivatives; nothing here imports robot code.
"""

from gaitstop.ddp.constraints import ControlBounds, ControlConstraint, StateConstraint
from gaitstop.ddp.problem import Cost, Dynamics, ShootingProblem, TerminalCost
from gaitstop.ddp.result import DDPResult, Status
from gaitstop.ddp.solver import ConstrainedDDP, SolverOptions

__all__ = [
    "ConstrainedDDP",
    "ControlBounds",
    "ControlConstraint",
    "Cost",
    "DDPResult",
    "Dynamics",
    "ShootingProblem",
    "SolverOptions",
    "StateConstraint",
    "Status",
    "TerminalCost",
]
