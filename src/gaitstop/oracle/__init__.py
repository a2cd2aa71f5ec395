"""The recoverability oracle: trajectory optimisation to x* and a tracker of its plans."""

from gaitstop.control.plan import Plan
from gaitstop.oracle.collocation import (
    OracleSettings,
    OracleVerdict,
    RecoverabilityOracle,
    recoverability,
)
from gaitstop.oracle.tracking import OracleController, PlanTracker

__all__ = [
    "OracleController",
    "OracleSettings",
    "OracleVerdict",
    "Plan",
    "PlanTracker",
    "RecoverabilityOracle",
    "recoverability",
]
