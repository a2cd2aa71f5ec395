"""The recoverability oracle: trajectory optimisation to x* and a tracker of its plans."""

from gaitstop.control.plan import Plan
from gaitstop.oracle.collocation import (
    RECOVERABLE,
    STATUSES,
    UNKNOWN,
    UNRECOVERABLE,
    OracleSettings,
    OracleVerdict,
    RecoverabilityOracle,
    recoverability,
    status_of,
)
from gaitstop.oracle.tracking import OracleController, PlanTracker

__all__ = [
    "RECOVERABLE",
    "STATUSES",
    "UNKNOWN",
    "UNRECOVERABLE",
    "OracleController",
    "OracleSettings",
    "OracleVerdict",
    "Plan",
    "PlanTracker",
    "RecoverabilityOracle",
    "recoverability",
    "status_of",
]
