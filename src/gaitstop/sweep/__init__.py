"""Recovery sweeps: controllers × post-impact states × perturbations × plants, on Dask."""

from gaitstop.contact.admissible_set import initial_feasibility
from gaitstop.sweep.cases import (
    PERTURBATIONS,
    SweepCase,
    evenly_spaced,
    nominal_start,
    stratified_fractions,
)
from gaitstop.sweep.runner import ORACLE, read_table, run_case, run_sweep, sweep_cases
from gaitstop.sweep.stages import SweepProtocol, run_stages
from gaitstop.sweep.states import post_impact_box, post_impact_state

__all__ = [
    "ORACLE",
    "PERTURBATIONS",
    "SweepCase",
    "SweepProtocol",
    "evenly_spaced",
    "stratified_fractions",
    "initial_feasibility",
    "nominal_start",
    "post_impact_box",
    "post_impact_state",
    "read_table",
    "run_case",
    "run_stages",
    "run_sweep",
    "sweep_cases",
]
