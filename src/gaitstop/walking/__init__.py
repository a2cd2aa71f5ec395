"""Walking: the single-support walker, its impact map, HZD control and periodic gaits.

The walking half of gait termination (thesis §3.7): a planar point-foot
walker (RABBIT's five links built in) pinned at its stance foot, the
impact of its swing foot, Bézier virtual constraints enforced by an HZD
controller, periodic gaits optimised over the hybrid zero dynamics and
checked by the Poincaré return map; and an independent MuJoCo walker, both
feet free on a friction plane, to walk the gaits without the pin.
"""

from gaitstop.walking.hzd.controller import HZDController, HZDGains
from gaitstop.walking.hzd.gait import Gait, builtin_gaits, load_gait
from gaitstop.walking.hzd.gait_check import GaitCheck, check_gait
from gaitstop.walking.hzd.gait_optimisation import GaitSolution, GaitSpec, optimise_gait
from gaitstop.walking.hzd.hybrid_simulation import StepResult, simulate_step, simulate_walk
from gaitstop.walking.hzd.poincare import ReturnMap
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.model.impact import ImpactMap, ImpactResult
from gaitstop.walking.model.push import WalkingPush
from gaitstop.walking.model.walker import Walker, load_walker
from gaitstop.walking.mujoco.closed_loop import MujocoStep, MujocoWalk, simulate_walk_mujoco
from gaitstop.walking.mujoco.walker import MujocoWalker

__all__ = [
    "Gait",
    "GaitCheck",
    "GaitSolution",
    "GaitSpec",
    "HZDController",
    "HZDGains",
    "ImpactMap",
    "ImpactResult",
    "MujocoStep",
    "MujocoWalk",
    "MujocoWalker",
    "ReturnMap",
    "StepResult",
    "VirtualConstraints",
    "Walker",
    "WalkingPush",
    "builtin_gaits",
    "check_gait",
    "load_gait",
    "load_walker",
    "optimise_gait",
    "simulate_step",
    "simulate_walk",
    "simulate_walk_mujoco",
]
