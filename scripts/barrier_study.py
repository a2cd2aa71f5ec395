"""The cone barrier's stiffness and shape against the basin, on robots beside RABBIT.

The MPC's plan keeps the cone and the torque limits through relaxed log
barriers of weight ρ (``PlannerWeights.barrier``; per unit weight, the same
rule for every robot), recentred at x* or banded there
(``PlannerWeights.banded_barriers``). RABBIT's study of them is
``margins_rabbit.md`` and ``plan_consistency_rabbit.md``; this runs the MPC
with each barrier of
:data:`~gaitstop.studies.barrier_variants.BARRIERS` from the seeded post-impact states of the sweeps
(``gaitstop.sweep.states``, :data:`STATES` per velocity level, zero initial
torque, pinned foot, up to 30 s) of each robot in :data:`ROBOTS`, and counts
the recoveries, their settling time and the falls by cause. Writes ``barrier_study.md`` and
``.csv``.

Usage: python scripts/barrier_study.py [--workers 2] [--limit N] (N states per robot, spread
over the levels)
"""

from __future__ import annotations

import functools
from collections import Counter

import numpy as np

from gaitstop.contact.admissible_set import initial_feasibility
from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.barrier_variants import BARRIERS, barrier_weights
from gaitstop.studies.results import (
    run_cases,
    study_parser,
    write_study,
)
from gaitstop.sweep import evenly_spaced
from gaitstop.sweep.stages import LEVELS
from gaitstop.sweep.states import post_impact_state

ROBOTS = ("chain4", "acrobot")
STATES = 20
DURATION = 30.0


@functools.cache
def _controller(robot: str, barrier: str):
    """The robot and its MPC with this barrier (the robot's own other weights), per worker."""
    biped = load_biped(robot)
    return biped, make_controller(biped, "mpc", weights=barrier_weights(biped, barrier))


def run_case(case: tuple[str, str, tuple[float, int]]) -> dict:
    """One robot, barrier and state: the run's outcome."""
    robot, barrier, state = case
    biped, controller = _controller(robot, barrier)
    x0, torque0 = post_impact_state(biped, *state), np.zeros(biped.n_inputs)
    row = {"robot": robot, "barrier": barrier, "level": state[0], "index": state[1]}
    if initial_feasibility(biped, x0, torque0) != "feasible":
        return {**row, "success": False, "outcome": "infeasible at t = 0", "settle_s": ""}
    result = simulate(
        biped, controller, x0, duration=DURATION, initial_torque=torque0, stop_on_convergence=True
    )
    outcome = "ok" if result.success else (result.fall_cause or result.outcome)
    settle = result.settling_time if result.success else None
    return {
        **row,
        "success": bool(result.success),
        "outcome": outcome,
        "settle_s": "" if settle is None else round(settle, 3),
    }


def report(rows: list[dict], command: str, wall: float) -> str:
    """Markdown: per robot and barrier, the recoveries, their settling and the falls by cause."""
    lines = [
        "# The cone barrier's stiffness and shape against the basin: chain4 and the acrobot",
        "",
        f"Command: `{command}` ({len(rows)} runs in {wall:.0f} s of wall time on this shared "
        "2-core machine). See the script's docstring for the protocol.",
        "",
        "| robot | cone barrier ρ, shape at x* | feasible states | recovered | "
        "settles (median, s) | falls by cause |",
        "|---|---|---|---|---|---|",
    ]
    for robot in ROBOTS:
        for barrier in BARRIERS:
            mine = [r for r in rows if r["robot"] == robot and r["barrier"] == barrier]
            feasible = [r for r in mine if r["outcome"] != "infeasible at t = 0"]
            if not mine:
                continue
            won = sum(r["success"] for r in feasible)
            causes = Counter(r["outcome"] for r in feasible if not r["success"])
            falls = ", ".join(f"{k} {v}" for k, v in causes.most_common()) or "none"
            settles = [r["settle_s"] for r in feasible if r["success"]]
            settle = f"{np.median(settles):.2f}" if settles else "-"
            lines.append(f"| {robot} | {barrier} | {len(feasible)} | {won} | {settle} | {falls} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    arguments = study_parser(__doc__).parse_args()
    states = evenly_spaced(
        [(level, index) for level in LEVELS for index in range(STATES)], arguments.limit
    )
    cases = [(r, b, s) for r in ROBOTS for b in BARRIERS for s in states]
    rows, wall = run_cases(run_case, cases, arguments.workers, chunksize=2)
    write_study(
        __file__, arguments, "barrier_study", rows, lambda command: report(rows, command, wall)
    )


if __name__ == "__main__":
    main()
