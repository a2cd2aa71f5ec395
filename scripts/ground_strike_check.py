"""How many committed sweep successes put some part of the robot through the floor?

The plants know no contact but the foot's, so the simulation ends a run as a
fall ("ground strike") when any part of the chain is below the ground: since
this check's second version, the whole outline
(:func:`~gaitstop.model.ground_clearance.link_outline`: joints, the tip and the
URDF visuals' boxes, spheres and cylinders above link 0), where the first
watched the joints only. This reruns every nominal success of the committed
RABBIT sweep (pinned foot, zero initial torque) of the given controllers with
today's check and says, per controller and level, how many still succeed, how
many now end in a strike of a shape or the tip (the outline's addition) and
how many fail otherwise (the MPC's clearance rows are that outline too since,
which changes its plans, and a closed-loop run can flip with the CPU's
rounding: counted apart, not blamed on the check). Writes scripts/results/ground_strike.md
and ground_strike.csv.

Usage: python scripts/ground_strike_check.py [--controllers mpc,switching] [--workers 2]
       [--limit N]  (the first N successes of each controller: a quick check)
"""

from __future__ import annotations

import argparse
import csv
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from gaitstop.model.loader import load_biped
from gaitstop.recovery.stabilize import stabilize
from gaitstop.studies.results import results_directory
from gaitstop.sweep import nominal_start, read_table
from gaitstop.sweep.runner import RUN_DURATION
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
COMMITTED = Path(__file__).resolve().parent / "results" / "sweep_rabbit.csv"
STRIKE = "below the ground (ground strike)"


def rerun(case: tuple[str, float, int]) -> dict:
    """One committed success rerun: its outcome and, for a strike, the part below the ground."""
    controller, level, index = case
    biped = load_biped("rabbit")
    result = stabilize(
        biped,
        post_impact_state(biped, level, index),
        controller=controller,
        duration=RUN_DURATION,
        stop_on_convergence=True,
    )
    struck = next((e for e in result.events if STRIKE in e), "")
    part = struck.partition(": ")[2].rpartition(" m below")[0].rsplit(" ", 1)[0]
    return {
        "controller": controller,
        "level": level,
        "index": index,
        "success": result.success,
        "outcome": result.outcome,
        "fall_cause": result.fall_cause or "",
        "struck": part,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", default="mpc,switching")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--limit", type=int, default=None)
    arguments = parser.parse_args()
    controllers = arguments.controllers.split(",")
    successes = [
        (row["controller"], float(row["level"]), int(row["index"]))
        for row in read_table(COMMITTED)
        if row["controller"] in controllers
        and nominal_start(row)
        and row["plant"] == "pinned"
        and row["success"] == "True"
    ]
    cases = [
        case
        for controller in controllers
        for case in [c for c in successes if c[0] == controller][: arguments.limit]
    ]
    started = time.perf_counter()
    with ProcessPoolExecutor(arguments.workers) as pool:
        rows = list(pool.map(rerun, cases))
    elapsed = time.perf_counter() - started
    with open(RESULTS / "ground_strike.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        "# Committed RABBIT sweep successes that put a part of the robot through the floor",
        "",
        f"Command: `python scripts/ground_strike_check.py --controllers {arguments.controllers}"
        f" --workers {arguments.workers}"
        + (f" --limit {arguments.limit}" if arguments.limit else "")
        + f"` ({len(rows)} runs, {elapsed / 60:.0f} min). See the"
        " script's docstring: every nominal pinned-foot success of `sweep_rabbit.csv`, rerun"
        " with the outline check (joints, tip, the visuals' shapes above link 0).",
        "",
        "| controller | level (rad/s) | committed successes | still successes"
        " | strikes of a joint | strikes of a shape or the tip | other failures |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for controller in controllers:
        for level in sorted({level for _, level, _ in cases}):
            mine = [r for r in rows if r["controller"] == controller and r["level"] == level]
            joint = sum(r["struck"].startswith("joint") for r in mine)
            shape = sum(bool(r["struck"]) and not r["struck"].startswith("joint") for r in mine)
            won = sum(r["success"] for r in mine)
            lines.append(
                f"| {controller} | {level:g} | {len(mine)} | {won} | {joint} | {shape}"
                f" | {len(mine) - won - joint - shape} |"
            )
    parts = sorted({r["struck"] for r in rows if r["struck"]})
    lines += ["", "Parts that struck: " + (", ".join(parts) if parts else "none") + "."]
    (RESULTS / "ground_strike.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
