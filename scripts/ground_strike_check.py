"""How many committed sweep successes pass a joint through the floor (the ground-strike check).

The plants know no contact but the foot's, so before the simulation checked
the joints' heights a recovery could fold the chain through the ground and
still count as a success. This reruns a sample of the committed RABBIT sweep's
nominal cases (the first ``--states`` states of every level, pinned foot,
zero initial torque) with the check, and compares each case's success with
the committed row's. Writes scripts/results/ground_strike.md and
ground_strike.csv (the rerun's table).

Usage: python scripts/ground_strike_check.py [--states 12] [--controllers mpc,switching]
       [--workers 2]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gaitstop.studies.results import results_directory
from gaitstop.sweep import read_table, run_sweep, sweep_cases

RESULTS = results_directory(__file__)
COMMITTED = Path(__file__).resolve().parent / "results" / "sweep_rabbit.csv"
LEVELS = (0.25, 0.5, 1.0, 1.5, 2.0)


def _true(value) -> bool:
    """A table's success cell (a bool, or its text as read back from the CSV)."""
    return str(value) == "True"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=12)
    parser.add_argument("--controllers", default="mpc,switching")
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args()
    controllers = arguments.controllers.split(",")
    cases = sweep_cases("rabbit", controllers, LEVELS, arguments.states)
    started = time.perf_counter()
    rows = run_sweep(cases, RESULTS / "ground_strike.csv", workers=arguments.workers)
    elapsed = time.perf_counter() - started
    committed = {row["key"]: row for row in read_table(COMMITTED)}
    lines = [
        "# Committed RABBIT sweep successes that pass a joint through the floor",
        "",
        f"Command: `python scripts/ground_strike_check.py --states {arguments.states} "
        f"--controllers {arguments.controllers} --workers {arguments.workers}` "
        f"({len(rows)} runs, {elapsed / 60:.0f} min).",
        "",
        "Each case is a committed nominal case of `sweep_rabbit.csv` (pinned foot, zero",
        "initial torque), rerun with the simulation's ground-strike check: a run falls",
        '("ground strike") the moment a joint of the chain is below the ground.',
        "",
        "| controller | level (rad/s) | cases | committed successes | successes with the check"
        " | ground strikes |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    totals = {}
    for controller in controllers:
        for level in LEVELS:
            chosen = [
                r for r in rows if r["controller"] == controller and float(r["level"]) == level
            ]
            before = sum(_true(committed[r["key"]]["success"]) for r in chosen)
            after = sum(_true(r["success"]) for r in chosen)
            strikes = sum(r["fall_cause"] == "ground strike" for r in chosen)
            lines.append(
                f"| {controller} | {level:g} | {len(chosen)} | {before} | {after} | {strikes} |"
            )
            total = totals.setdefault(controller, [0, 0, 0])
            total[0] += len(chosen)
            total[1] += before
            total[2] += after
    lines += ["", "## Findings", ""]
    for controller, (count, before, after) in totals.items():
        lines.append(
            f"- {controller}: {before}/{count} successes in the committed table, {after}/{count}"
            f" with the ground-strike check ({before - after} of the committed successes went"
            " through the floor)."
        )
    lines += [
        "",
        "The committed sweep tables (`sweep_*.md`, `robots.md`, `terminal_cost.md`) were",
        "measured before the check: a controller's rates there count such recoveries and",
        "are overstated by the share above until they are rerun.",
    ]
    (RESULTS / "ground_strike.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
