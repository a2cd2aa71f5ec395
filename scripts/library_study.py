"""The recovery library on RABBIT: built, then the MPC from its nearest plan on unseen states.

Builds the robot's libraries as ``gaitstop library build`` does (the oracle's
plans inside the MPC's own cone from post-impact states of seed 1 and the
standard pushes both ways, and inside the light level's cone from the states
that missed, timed), then sweeps the MPC from the straight line (``mpc``),
graded from the nearest library plan (``mpc-library``) and graded from the
oracle's plans from the very state (``mpc-oracle``, solved at reset: the bound
of a library refined on line) over the first ``--states`` post-impact states
of each level of seed 0 — the committed RABBIT sweep's states, none of them
in the library. Rates are over the states the committed sweep's oracle
verified recoverable (its ``oracle-verdict`` rows), and over every state.
Writes ``library_rabbit.md`` and ``library_rabbit.csv`` (resumable).

Usage: python scripts/library_study.py [--library-states 40] [--states 30] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import Counter

from gaitstop.model.loader import load_biped
from gaitstop.oracle.library import (
    LIBRARIES_VARIABLE,
    build_graded_library,
    library_path,
    light_plan_settings,
)
from gaitstop.studies.results import results_directory
from gaitstop.sweep import ORACLE, nominal_start, read_table, run_sweep, sweep_cases
from gaitstop.sweep.states import LIBRARY_PUSHES, library_states

RESULTS = results_directory(__file__)
ROBOT = "rabbit"
LEVELS = (0.25, 0.5, 1.0, 1.5, 2.0)
CONTROLLERS = ("mpc", "mpc-library", "mpc-oracle")
DURATION = 10.0
LIBRARY_SEED = 1


def build(states_per_level: int, workers: int, levels=LEVELS) -> tuple:
    """Build the study's libraries (both levels) and keep them where the study's controllers
    look; the robust one, the light one and their wall time."""
    biped = load_biped(ROBOT)
    states = library_states(biped, levels, states_per_level, seed=LIBRARY_SEED)
    started = time.perf_counter()
    library, light = build_graded_library(biped, states, workers=workers)
    wall = time.perf_counter() - started
    library.save(library_path(biped))
    light.save(library_path(biped, light_plan_settings(biped)))
    return library, light, wall


def oracle_recoverable() -> set:
    """(level, index) of the committed sweep's states with a verified oracle plan."""
    rows = read_table(RESULTS / f"sweep_{ROBOT}.csv")
    return {
        (float(row["level"]), int(row["index"]))
        for row in rows
        if row["controller"] == ORACLE and nominal_start(row) and row["outcome"] == "recoverable"
    }


def table(rows: list[dict], recoverable: set, levels=LEVELS) -> list[str]:
    """Per level: successes among the oracle's recoverable states and among all."""
    lines = [
        "| level (rad/s) | oracle recoverable | "
        + " | ".join(f"{name} (of recoverable)" for name in CONTROLLERS)
        + " | "
        + " | ".join(f"{name} (of all)" for name in CONTROLLERS)
        + " |",
        "|---|---|" + "---|" * (2 * len(CONTROLLERS)),
    ]
    for level in (*levels, None):
        mine = [row for row in rows if level is None or float(row["level"]) == level]
        states = {(float(row["level"]), int(row["index"])) for row in mine}
        denominator = states & recoverable
        cells = []
        for scope in (denominator, states):
            for name in CONTROLLERS:
                won = sum(
                    1
                    for row in mine
                    if row["controller"] == name
                    and row["success"] == "True"
                    and (float(row["level"]), int(row["index"])) in scope
                )
                cells.append(f"{won}/{len(scope)}")
        label = "all" if level is None else f"{level:g}"
        lines.append(f"| {label} | {len(denominator)} | " + " | ".join(cells) + " |")
    return lines


def causes(rows: list[dict]) -> list[str]:
    """Outcomes of each controller's runs, with the fall causes."""
    lines = ["| controller | outcomes |", "|---|---|"]
    for name in CONTROLLERS:
        counts = Counter(
            row["outcome"] + (f" ({row['fall_cause']})" if row["fall_cause"] else "")
            for row in rows
            if row["controller"] == name
        )
        lines.append(f"| {name} | {', '.join(f'{k} {v}' for k, v in sorted(counts.items()))} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library-states", type=int, default=40, help="per level, seed 1")
    parser.add_argument("--states", type=int, default=30, help="sweep states per level, seed 0")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--levels", default=",".join(f"{v:g}" for v in LEVELS), help="rad/s")
    arguments = parser.parse_args()
    levels = tuple(float(v) for v in arguments.levels.split(","))
    sweep_table = RESULTS / f"sweep_{ROBOT}.csv"
    if not sweep_table.is_file():
        raise SystemExit(f"no sweep table {sweep_table}: run scripts/sweep_study.py first")
    # the study's library lives apart (its workers inherit the variable), removed at the end:
    # the user's cached library of the robot is neither used nor replaced
    with tempfile.TemporaryDirectory(prefix="gaitstop-library-study-") as folder:
        os.environ[LIBRARIES_VARIABLE] = folder
        study(arguments, levels)


def study(arguments: argparse.Namespace, levels: tuple) -> None:
    """Build the library, sweep the controllers, write the report."""
    library, light, build_wall = build(arguments.library_states, arguments.workers, levels)
    cases = sweep_cases(ROBOT, CONTROLLERS, levels, arguments.states)
    started = time.perf_counter()
    rows = run_sweep(
        cases, RESULTS / f"library_{ROBOT}.csv", workers=arguments.workers, duration=DURATION
    )
    sweep_wall = time.perf_counter() - started
    recoverable = oracle_recoverable()
    lines = [
        f"# The recovery library on {ROBOT} (scripts/library_study.py)",
        "",
        f"Command: `python scripts/library_study.py --library-states "
        f"{arguments.library_states} --states {arguments.states} --workers {arguments.workers}"
        + (f" --levels {arguments.levels}" if levels != LEVELS else "")
        + "`",
        "",
        f"Library: {len(library)} verified plans from {library.tried} post-impact states "
        f"(levels {', '.join(f'{level:g}' for level in levels)} rad/s, "
        f"{arguments.library_states} each, seed {LIBRARY_SEED}, and standard pushes at "
        f"{', '.join(f'{speed:g}' for speed in LIBRARY_PUSHES)} m/s per metre; the oracle "
        f"inside the MPC's own cone), and {len(light)} light-level plans from the "
        f"{light.tried} states it missed (inside the light cone, "
        "`gaitstop.control.graded_mpc`), built in "
        f"{build_wall:.0f} s on {arguments.workers} workers. Sweep: the "
        f"first {arguments.states} states of each level of seed 0 (the committed sweep's, none "
        f"in the library), {DURATION:g} s simulated per run, zero initial torque, pinned foot; "
        f"{len(rows)} runs in {sweep_wall:.0f} s on {arguments.workers} workers (this "
        "invocation). `mpc` starts from the straight line; `mpc-library` and `mpc-oracle` are "
        "graded: a run is at the robust level (the MPC's own margins) from a plan inside "
        "the robust cone, else at the light level — `mpc-library` by the nearest plan of "
        "the two libraries (its first replan keeps the cheaper of that plan and the "
        "straight line), `mpc-oracle` by the oracle asked from the very state at reset, "
        "inside the robust cone and then the light one (not real time: the bound a "
        "library refined on line from the actual state could reach). The "
        "denominator is the committed sweep's oracle verdicts (`sweep_rabbit.csv`).",
        "",
        *table(rows, recoverable, levels),
        "",
        "Outcomes of every run:",
        "",
        *causes(rows),
    ]
    (RESULTS / f"library_{ROBOT}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
