"""gaitstop: bring a walking point-feet biped to a safe standstill."""

from gaitstop.contact import FrictionCone, admissible_set, is_blocked
from gaitstop.model import StandingModel, load_biped
from gaitstop.scenarios import scenario_state
from gaitstop.stabilize import StabilizeResult, stabilize

__all__ = [
    "FrictionCone",
    "StabilizeResult",
    "StandingModel",
    "admissible_set",
    "is_blocked",
    "load_biped",
    "scenario_state",
    "stabilize",
]
__version__ = "0.1.0"
