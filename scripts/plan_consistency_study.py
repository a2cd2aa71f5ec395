"""How far the MPC's plan is from its own cone: the plan a run uses, that plan converged, and
the GRF the run keeps.

The MPC plans its recovery with the cone as relaxed log barriers and runs
every command through the safety filter, which keeps the next GRF inside the
cone. This measures, on every nominal post-impact state the committed
RABBIT sweep's oracle found a plan for (zero initial torque, pinned foot):

- the plan after :data:`SPAN` s of the run (its start-up iterations and a
  few replans): the lowest row of the true cone (no uncertainty margin,
  with F_max), per unit weight, over its nodes 1 … in the first
  :data:`AHEAD` s, where the plan's own commands could have moved the GRF;
- the same after :data:`REFINE` more iterations from that plan
  (``MPCController.refined_plan``): whether the plan leaves the cone
  because the real-time iteration has not converged, or because its
  problem prefers to;
- the GRF the run actually kept over those :data:`SPAN` s (the filter's
  doing), the same rows;

for each barrier variant of :data:`~gaitstop.studies.barrier_variants.BARRIERS`
(ρ 100 and 1000 recentred at x*, and 1000 banded there). Writes
``plan_consistency_rabbit.md`` and ``.csv``.

Usage: python scripts/plan_consistency_study.py [--workers 2] [--limit N]
"""

from __future__ import annotations

import functools

import numpy as np

from gaitstop.control.margins import uncertainty_margins
from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.barrier_variants import BARRIERS, barrier_weights
from gaitstop.studies.results import (
    results_directory,
    run_cases,
    study_parser,
    write_study,
)
from gaitstop.sweep import evenly_spaced, read_table
from gaitstop.sweep.stages import oracle_plan_states
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
ROBOT = "rabbit"
SPAN = 0.02
AHEAD = 0.1
REFINE = 100
LEAVES = 0.05
"""A plan 'leaves the cone' where a row is below −this (per unit weight: 5 % of m g)."""


@functools.cache
def _setup(barrier: str):
    """The robot, the MPC with this barrier, and the true cone's rows, once per worker."""
    biped = load_biped(ROBOT)
    controller = make_controller(biped, "mpc", weights=barrier_weights(biped, barrier))
    G, h = uncertainty_margins(biped, 0.0, 0.0).contact_inequalities(biped)
    return biped, controller, G, h


def _lowest_row(biped, G, h, forces: np.ndarray) -> float:
    """The lowest true-cone row per unit weight over GRFs (F_T, F_N)."""
    return float(np.min((h - np.asarray(forces) @ G.T) / (biped.total_mass * biped.gravity)))


def _plan_forces(biped, states: np.ndarray) -> np.ndarray:
    """The GRF at each plan state (q, q̇, τ)."""
    n = biped.n_links
    return np.array([biped.grf(z[: 2 * n], z[2 * n :]) for z in states])


def run_case(case: tuple[str, tuple[float, int]]) -> dict:
    """One state and barrier: the lowest cone rows of the plan, the refined plan and the run."""
    barrier, state = case
    biped, controller, G, h = _setup(barrier)
    x0 = post_impact_state(biped, *state)
    result = simulate(biped, controller, x0, duration=SPAN, initial_torque=np.zeros(2))
    plan = controller.plan
    ahead = (plan.times > plan.times[0]) & (plan.times <= plan.times[0] + AHEAD + 1e-9)
    refined, _ = controller.refined_plan(REFINE)
    return {
        "barrier": barrier,
        "level": state[0],
        "index": state[1],
        "planned": _lowest_row(biped, G, h, _plan_forces(biped, plan.xs[ahead])),
        "refined": _lowest_row(biped, G, h, _plan_forces(biped, refined[ahead])),
        "run": _lowest_row(biped, G, h, result.grf),
    }


def report(rows: list[dict], command: str, wall: float) -> str:
    """Markdown: per barrier, the rows' quantiles and the share of plans leaving the cone."""
    lines = [
        "# The MPC's plan against its own cone (RABBIT)",
        "",
        f"Command: `{command}` ({len(rows)} runs in {wall:.0f} s of wall time on this shared "
        "2-core machine). See the script's docstring for the protocol.",
        "",
        f"Lowest row of the true cone per unit weight (m g) over the plan's nodes in the first "
        f"{AHEAD:g} s ahead, {SPAN:g} s into the run; below 0 is outside the cone. Median "
        f"[p10, min] over the states; 'leaves' counts rows below −{LEAVES:g}.",
        "",
        "| cone barrier ρ, shape at x* | states | plan as used | leaves | plan after "
        f"{REFINE} more iterations | leaves | the run's GRF (first {SPAN:g} s) |",
        "|---|---|---|---|---|---|---|",
    ]

    def spread(values: np.ndarray) -> str:
        return f"{np.median(values):.3f} [{np.percentile(values, 10):.3f}, {np.min(values):.3f}]"

    for barrier in BARRIERS:
        mine = [r for r in rows if r["barrier"] == barrier]
        if not mine:
            continue
        planned, refined, run = (
            np.array([r[k] for r in mine]) for k in ("planned", "refined", "run")
        )
        lines.append(
            f"| {barrier} | {len(mine)} | {spread(planned)} | {int(np.sum(planned < -LEAVES))} "
            f"| {spread(refined)} | {int(np.sum(refined < -LEAVES))} | {spread(run)} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    arguments = study_parser(__doc__).parse_args()
    states = evenly_spaced(
        oracle_plan_states(read_table(RESULTS / f"sweep_{ROBOT}.csv")), arguments.limit
    )
    cases = [(barrier, state) for barrier in BARRIERS for state in states]
    rows, wall = run_cases(run_case, cases, arguments.workers, chunksize=4)
    write_study(
        __file__,
        arguments,
        f"plan_consistency_{ROBOT}",
        rows,
        lambda command: report(rows, command, wall),
    )


if __name__ == "__main__":
    main()
