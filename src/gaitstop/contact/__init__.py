"""Contact constraints: the friction cone and the admissible torques U(x)."""

from gaitstop.contact.admissible_set import AdmissibleSet, admissible_set, is_blocked
from gaitstop.contact.friction_cone import FrictionCone

__all__ = ["AdmissibleSet", "FrictionCone", "admissible_set", "is_blocked"]
