"""Constrained differential dynamic programming (thesis Chapter 4).

A generic solver: problems are discrete dynamics, costs and constraints with
their derivatives; nothing here imports robot code. :class:`Problem` is the
public way to pose one in CasADi expressions and solve it with the Python or
the compiled solver; the other classes are the solver's own layer.
"""

from gaitstop.ddp.constraints import ControlBounds, ControlConstraint, StateConstraint
from gaitstop.ddp.inequalities import ControlInequality, RelaxedBarrier, StateInequality
from gaitstop.ddp.posed_problem import Problem
from gaitstop.ddp.problem import Cost, Dynamics, ShootingProblem, TerminalCost
from gaitstop.ddp.result import DDPResult, Status
from gaitstop.ddp.solution import Solution
from gaitstop.ddp.solver import ConstrainedDDP, SolverOptions

__all__ = [
    "ConstrainedDDP",
    "ControlBounds",
    "ControlConstraint",
    "ControlInequality",
    "Cost",
    "DDPResult",
    "Dynamics",
    "Problem",
    "RelaxedBarrier",
    "ShootingProblem",
    "Solution",
    "SolverOptions",
    "StateConstraint",
    "StateInequality",
    "Status",
    "TerminalCost",
]
