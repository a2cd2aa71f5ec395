"""gaitstop: bring a walking point-feet biped to a safe standstill."""

from gaitstop.contact import FrictionCone, admissible_set, is_blocked
from gaitstop.control.balancing import BalancingGains
from gaitstop.control.factory import make_controller
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import PlannerWeights
from gaitstop.control.protocol import Controller
from gaitstop.control.supervisor import SwitchingSettings
from gaitstop.example_robots import load_example_robot
from gaitstop.model import StandingModel, load_biped
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.joint_selection import ReductionWarning
from gaitstop.scenarios import scenario_state
from gaitstop.sim.mujoco_plant import MujocoPlant
from gaitstop.sim.perturbation import Perturbation
from gaitstop.sim.plant import PinnedFootPlant, Plant, PlantMeasurement
from gaitstop.sim.result import StabilizeResult
from gaitstop.sim.simulate import simulate
from gaitstop.stabilize import stabilize
from gaitstop.termination import terminate, walk_to_stop
from gaitstop.termination_result import StopRecord, TerminationResult

__all__ = [
    "ActuatorModel",
    "BalancingGains",
    "Controller",
    "FrictionCone",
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
