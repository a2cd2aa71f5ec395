"""What bounds the MPC's basin? Its misses on recoverable states, each limitation lifted in turn.

The states: every nominal RABBIT state the committed sweep's oracle found a
plan for and the committed MPC did not recover (``sweep_rabbit.csv``), and
every state today's stronger oracle found a plan for that the committed
oracle had not (``oracle_strength_rabbit.csv``): the MPC's misses on the
basin's denominator, taken from the committed tables, none chosen by hand.
Each state is run (pinned foot, zero initial torque, 10 s or until
convergence) with one limitation of the default MPC lifted at a time:

- ``3 iterations``: three iLQR iterations per replan instead of one;
- ``converged``: 30 iterations per replan every 20 ms with the simulation
  waiting for them (not real time: the bound of a converged short-horizon plan);
- ``converged, 1.2 s``: the same over a 1.2 s horizon (the default grid and
  12 × 40 ms more);
- ``library``: the start plan the nearest of the cached library's plans
  (``gaitstop library build``; skipped without one);
- ``true-cone plan``: the start plan the oracle's own plan from the very state
  (default settings: the true cone with its 5 N margin; solved at reset, not
  real time);
- ``MPC-cone plan``: the start plan the oracle's plan inside the MPC's own
  tightened cone (its start-plan settings, :func:`mpc_plan_settings`, with
  the thorough second search), also solved at reset.

- ``MPC-cone plan from d s``: that plan usable only d s into the run
  (``MPCController.start_plan_time``: an asynchronous planner that took d s;
  until then the default MPC from the straight line): the latency budget of
  a start plan computed on line.

The last column says for how many states that plan exists at all: whether
the MPC's margins (sized for ±10 % mass and μ − 0.05) admit a recovery.
Writes ``basin_bounds_rabbit.md`` and ``.csv``.

Usage: python scripts/basin_bounds.py [--workers 2] [--limit N]
(N states of each group, spread over the levels)
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from gaitstop.control.mpc import MPCSettings, planner_grid
from gaitstop.model.loader import load_biped
from gaitstop.oracle.collocation import THOROUGH_SEARCH, recoverability
from gaitstop.oracle.library import cached_library, mpc_plan_settings
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import results_directory
from gaitstop.sweep import ORACLE, evenly_spaced, nominal_start, read_table
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
ROBOT = "rabbit"
DURATION = 10.0
CONVERGED = dict(iterations=30, replan_period=0.02, startup_iterations=1)
SETTINGS = {
    "default": {},
    "3 iterations": dict(iterations=3),
    "converged": CONVERGED,
    "converged, 1.2 s": dict(intervals=planner_grid() + (0.04,) * 12, **CONVERGED),
}
DELAYS = (0.05, 0.2)
STARTS = (
    "library",
    "true-cone plan",
    "MPC-cone plan",
    *(f"MPC-cone plan from {delay:g} s" for delay in DELAYS),
)
MPC_CONE = "a plan in the MPC's cone exists"
COLUMNS = (*SETTINGS, *STARTS)


def hard_states() -> tuple[list[tuple[float, int]], list[tuple[float, int]]]:
    """The committed MPC's misses on the committed oracle's plans, and the newly found states."""
    committed = [r for r in read_table(RESULTS / f"sweep_{ROBOT}.csv") if nominal_start(r)]
    won = {
        (float(r["level"]), int(r["index"]))
        for r in committed
        if r["controller"] == "mpc" and r["plant"] == "pinned" and r["success"] == "True"
    }
    missed = sorted(
        (float(r["level"]), int(r["index"]))
        for r in committed
        if r["controller"] == ORACLE and r["success"] == "True"
    )
    found = sorted(
        (float(r["level"]), int(r["index"]))
        for r in read_table(RESULTS / f"oracle_strength_{ROBOT}.csv")
        if r["outcome"] == "recoverable"
    )
    return [s for s in missed if s not in won], [s for s in found if s not in won]


def _outcome(result) -> str:
    return "ok" if result.success else (result.fall_cause or result.outcome)


@functools.cache
def _biped():
    """The robot, once per worker process (its oracles and controllers built once)."""
    return load_biped(ROBOT)


def run_state(state: tuple[float, int]) -> dict:
    """Every column's outcome from one state, and whether the MPC's cone admits a plan."""
    started = time.perf_counter()
    biped = _biped()
    x0 = post_impact_state(biped, *state)
    base = MPCSettings.for_robot(biped)
    row = {"level": state[0], "index": state[1]}

    def run(settings=base, start_plan=None, start_plan_time: float = 0.0) -> str:
        fields = {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}
        controller = make_controller(biped, "mpc", **fields)
        controller.start_plan, controller.start_plan_time = start_plan, start_plan_time
        return _outcome(
            simulate(biped, controller, x0, duration=DURATION, stop_on_convergence=True)
        )

    for name, changes in SETTINGS.items():
        row[name] = run(dataclasses.replace(base, **changes))
    library = cached_library(biped)
    row["library"] = run(start_plan=library.nearest(x0)[0]) if library else "no library"
    inside = dataclasses.replace(mpc_plan_settings(biped), escalation=THOROUGH_SEARCH)
    for column, settings in (("true-cone plan", None), ("MPC-cone plan", inside)):
        verdict = recoverability(biped, x0, settings=settings)
        row[column] = run(start_plan=verdict.plan) if verdict.plan else "no plan"
    for delay in DELAYS:
        row[f"MPC-cone plan from {delay:g} s"] = (
            run(start_plan=verdict.plan, start_plan_time=delay) if verdict.plan else "no plan"
        )
    row[MPC_CONE] = verdict.status
    row["wall_s"] = round(time.perf_counter() - started, 1)
    return row


def report(groups: dict, rows: dict, command: str, wall: float) -> str:
    """The Markdown table: successes per column and group, and the MPC-cone verdicts."""
    library = cached_library(load_biped(ROBOT))
    lines = [
        "# What bounds the MPC's basin (scripts/basin_bounds.py)",
        "",
        f"Command: `{command}`; {len(rows)} states, {wall:.0f} s wall on a shared 2-core"
        " machine. See the script's docstring for the states and columns; the library"
        f" column uses the cached library ({len(library) if library else 0} plans).",
        "",
        "| states | count | " + " | ".join(COLUMNS) + f" | {MPC_CONE} |",
        "|---|---|" + "---|" * (len(COLUMNS) + 1),
    ]
    for label, states in groups.items():
        mine = [rows[s] for s in states]
        cells = [f"{sum(r[c] == 'ok' for r in mine)}/{len(mine)}" for c in COLUMNS]
        inside = sum(r[MPC_CONE] == "recoverable" for r in mine)
        lines.append(
            f"| {label} | {len(mine)} | " + " | ".join(cells) + f" | {inside}/{len(mine)} |"
        )
    lines += ["", "Outcomes per column (all states):", ""]
    for column in COLUMNS:
        counts = Counter(r[column] for r in rows.values())
        lines.append(f"- {column}: " + ", ".join(f"{k} {v}" for k, v in counts.most_common()))
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--limit", type=int, default=None)
    arguments = parser.parse_args()
    missed, found = (evenly_spaced(group, arguments.limit) for group in hard_states())
    groups = {
        "committed oracle's plans, MPC missed": missed,
        "found by today's oracle only": found,
    }
    states = missed + found
    print(f"{len(states)} states", flush=True)
    started = time.perf_counter()
    rows = {}
    with (
        ProcessPoolExecutor(arguments.workers) as pool,
        open(RESULTS / f"basin_bounds_{ROBOT}.csv", "w", newline="") as stream,
    ):
        writer = csv.DictWriter(stream, fieldnames=["level", "index", *COLUMNS, MPC_CONE, "wall_s"])
        writer.writeheader()
        for row in pool.map(run_state, states):
            rows[row["level"], row["index"]] = row
            writer.writerow(row)
            stream.flush()
            print(f"{len(rows)}/{len(states)} {row}", flush=True)
    wall = time.perf_counter() - started
    command = f"python scripts/basin_bounds.py --workers {arguments.workers}" + (
        f" --limit {arguments.limit}" if arguments.limit else ""
    )
    path = RESULTS / f"basin_bounds_{ROBOT}.md"
    path.write_text(report(groups, rows, command, wall))
    print(f"report: {path}")


if __name__ == "__main__":
    main()
