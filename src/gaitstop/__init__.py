"""gaitstop: bring a walking point-feet biped to a safe standstill."""

from gaitstop.contact import FrictionCone, admissible_set, is_blocked
from gaitstop.control.balancing import BalancingGains
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import PlannerWeights
from gaitstop.control.supervisor import SwitchingSettings
from gaitstop.errors import GaitstopError
from gaitstop.model import StandingModel, load_biped
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.example_robots import load_example_robot
from gaitstop.model.joint_selection import ReductionWarning
from gaitstop.model.perturbation import Perturbation
from gaitstop.protocols import Controller, Plant, PlantMeasurement
from gaitstop.recovery.factory import default_controller, make_controller
from gaitstop.recovery.scenarios import scenario_state
from gaitstop.recovery.stabilize import stabilize
from gaitstop.sim.mujoco_plant import MujocoPlant
from gaitstop.sim.plant import PinnedFootPlant
from gaitstop.sim.result import StabilizeResult
from gaitstop.sim.simulate import simulate
from gaitstop.termination.result import StopRecord, TerminationResult
from gaitstop.termination.terminate import terminate, walk_to_stop

__all__ = [
    "ActuatorModel",
    "BalancingGains",
    "Controller",
    "FrictionCone",
    "GaitstopError",
    "MPCSettings",
    "MujocoPlant",
    "Perturbation",
    "PinnedFootPlant",
    "PlannerWeights",
    "Plant",
    "PlantMeasurement",
    "ReductionWarning",
    "StabilizeResult",
    "StandingModel",
    "StopRecord",
    "SwitchingSettings",
    "TerminationResult",
    "admissible_set",
    "default_controller",
    "is_blocked",
    "load_biped",
    "load_example_robot",
    "make_controller",
    "scenario_state",
    "simulate",
    "stabilize",
    "terminate",
    "walk_to_stop",
]
__version__ = "0.1.0"
