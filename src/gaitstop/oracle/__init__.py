"""The recoverability oracle: trajectory optimisation to x* and a tracker of its plans."""

from gaitstop.oracle.collocation import (
    OracleSettings,
    OracleVerdict,
    Plan,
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
