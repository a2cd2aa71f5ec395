"""gaitstop: bring a walking point-feet biped to a safe standstill."""

from gaitstop.contact import FrictionCone, admissible_set, is_blocked
from gaitstop.model import StandingModel, load_biped

__all__ = ["FrictionCone", "StandingModel", "admissible_set", "is_blocked", "load_biped"]
__version__ = "0.1.0"
