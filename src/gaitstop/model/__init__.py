"""The standing model: URDF loading, planar reduction, Pinocchio and the symbolic twin."""

from gaitstop.model.loader import load_biped
from gaitstop.model.planar_chain import PlanarChain
from gaitstop.model.standing_model import DynamicsDerivatives, StandingModel

__all__ = ["DynamicsDerivatives", "PlanarChain", "StandingModel", "load_biped"]
