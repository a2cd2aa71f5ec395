"""The planner's barrier variants the studies compare: ρ and the barriers' shape at x*.

The MPC keeps its cone and torque rows through relaxed log barriers of weight
ρ (``PlannerWeights.barrier``), recentred at x* (no slope there, their
curvature ρ/c°² on each row) or banded there (``banded_barriers``: flat
while a row keeps its value at x*). Each study that compares them names a
variant of :data:`BARRIERS` and gets the robot's own weights with it.
"""

from __future__ import annotations

from dataclasses import replace

from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import PlannerWeights
from gaitstop.model.standing_model import StandingModel

BARRIERS = {
    "100, recentred": {"barrier": 100.0, "banded_barriers": False},
    "1000, recentred": {"barrier": 1000.0, "banded_barriers": False},
    "1000, banded": {"barrier": 1000.0, "banded_barriers": True},
}
"""Barrier variants by name: the stop-38 default (ρ 100), the stop-39 one (ρ 1000), both
recentred, and today's banded."""


def barrier_weights(biped: StandingModel, name: str) -> PlannerWeights:
    """``biped``'s own planner weights (:meth:`MPCSettings.for_robot`) with barrier ``name``.

    Raises
    ------
    KeyError
        ``name`` is not a variant of :data:`BARRIERS`.
    """
    return replace(MPCSettings.for_robot(biped).weights, **BARRIERS[name])
