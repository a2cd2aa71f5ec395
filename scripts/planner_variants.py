"""MPC planner variants on the whole basin, each state run with nudged twins: rates, not flips.

A change to the planner flips about one outcome in ten in both directions
(issue 22's knife edge), so one run per state cannot tell two planners apart.
Here every state the committed oracles found a plan for (``sweep_rabbit.csv``
and ``oracle_strength_rabbit.csv``: the basin's denominator, none chosen by
hand) is run from its post-impact state and from ``--nudges`` twins moved by
:data:`gaitstop.sweep.states.NUDGE` (1e-6, a seeded direction per twin),
with every variant of :data:`VARIANTS` (pinned foot, zero initial torque,
10 s or until convergence). Per variant and level: the share of runs
recovered, the states recovered from every twin (robust), from some (knife
edge) and from none; paired over runs, where the variant wins and loses
against the default; fall causes; the median replan time.

Writes ``planner_variants_rabbit.md`` and ``.csv``.

Usage: python scripts/planner_variants.py [--workers 2] [--nudges 2] [--limit N]
(N states spread over the levels)
"""

from __future__ import annotations

import argparse
import csv
import functools
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import results_directory
from gaitstop.sweep import evenly_spaced, read_table
from gaitstop.sweep.states import NUDGE, post_impact_state

RESULTS = results_directory(__file__)
ROBOT = "rabbit"
DURATION = 10.0
DEFAULT = "two iterations (default)"
VARIANTS = {
    DEFAULT: {},
    "one iteration": {"iterations": 1},
}
"""Each variant's MPCSettings fields (the rest are the robot's defaults)."""


def basin_states() -> list[tuple[float, int]]:
    """Every nominal state a committed oracle found a plan for, sorted."""
    found = {
        (float(r["level"]), int(r["index"]))
        for name in (f"sweep_{ROBOT}.csv", f"oracle_strength_{ROBOT}.csv")
        for r in read_table(RESULTS / name)
        if r["controller"] == "oracle-verdict"
        and r["family"] == "box"
        and r["perturbation"] == "nominal"
        and r["initial_torque"] == "zero"
        and r["outcome"] == "recoverable"
    }
    return sorted(found)


def twin(x0: np.ndarray, state: tuple[float, int], nudge: int) -> np.ndarray:
    """The state itself (nudge 0), or moved by NUDGE along a direction seeded by the twin."""
    if nudge == 0:
        return x0
    rng = np.random.default_rng((int(round(1e3 * state[0])), state[1], nudge))
    direction = rng.standard_normal(x0.size)
    return x0 + NUDGE * direction / np.linalg.norm(direction)


@functools.cache
def _controllers() -> tuple:
    """The robot and one controller per variant, once per worker (reset per run)."""
    biped = load_biped(ROBOT)
    controllers = {name: make_controller(biped, "mpc", **f) for name, f in VARIANTS.items()}
    return biped, controllers


def run_state(job: tuple[tuple[float, int], int]) -> list[dict]:
    """Every variant's outcome from one state's twins."""
    state, nudges = job
    biped, controllers = _controllers()
    x0 = post_impact_state(biped, *state)
    rows = []
    for nudge in range(nudges + 1):
        start = twin(x0, state, nudge)
        for name, controller in controllers.items():
            started = time.perf_counter()
            result = simulate(biped, controller, start, duration=DURATION, stop_on_convergence=True)
            replans = [a.solve_time for a in controller.log.ddp_activations]
            rows.append(
                {
                    "level": state[0],
                    "index": state[1],
                    "nudge": nudge,
                    "variant": name,
                    "success": bool(result.success),
                    "outcome": "ok" if result.success else (result.fall_cause or result.outcome),
                    "end_s": round(float(result.t[-1]), 3),
                    "replan_ms": round(1e3 * float(np.median(replans)), 3),
                    "wall_s": round(time.perf_counter() - started, 2),
                }
            )
    return rows


def _share(count: int, total: int) -> str:
    return f"{count}/{total} ({100.0 * count / total:.0f}%)" if total else "0/0"


def report(rows: list[dict], command: str, wall: float, nudges: int) -> str:
    """The Markdown tables: rates per level, robust and knife-edge states, paired changes."""
    levels = sorted({r["level"] for r in rows})
    outcome = {(r["variant"], r["level"], r["index"], r["nudge"]): r["success"] for r in rows}
    states = sorted({(r["level"], r["index"]) for r in rows})
    lines = [
        "# MPC planner variants on the basin, with nudged twins (scripts/planner_variants.py)",
        "",
        f"Command: `{command}`; {len(states)} oracle-recoverable RABBIT states, each from"
        f" itself and {nudges} twins {NUDGE:g} away, {len(rows)} runs, {wall:.0f} s wall on"
        " a shared 2-core machine. See the script's docstring.",
        "",
        "## Runs recovered, by level",
        "",
        "| variant | " + " | ".join(f"{level:g} rad/s" for level in levels) + " | all |",
        "|---|" + "---|" * (len(levels) + 1),
    ]
    for name in VARIANTS:
        mine = [r for r in rows if r["variant"] == name]
        cells = []
        for level in [*levels, None]:
            chosen = [r for r in mine if level is None or r["level"] == level]
            cells.append(_share(sum(r["success"] for r in chosen), len(chosen)))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## States: recovered from every twin, from some (knife edge), from none",
        "",
        "| variant | every twin | some twins | none | paired runs won / lost against the"
        " default | fall causes | replan median (ms) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in VARIANTS:
        per_state = [
            sum(outcome[name, level, index, k] for k in range(nudges + 1))
            for level, index in states
        ]
        mine = [r for r in rows if r["variant"] == name]
        keys = [key[1:] for key in outcome if key[0] == name]
        won = sum(outcome[(name, *key)] and not outcome[(DEFAULT, *key)] for key in keys)
        lost = sum(outcome[(DEFAULT, *key)] and not outcome[(name, *key)] for key in keys)
        causes = Counter(r["outcome"] for r in mine if not r["success"])
        lines.append(
            f"| {name} | {sum(s == nudges + 1 for s in per_state)} "
            f"| {sum(0 < s <= nudges for s in per_state)} | {sum(s == 0 for s in per_state)} "
            f"| {won} / {lost} | "
            + (", ".join(f"{k} {v}" for k, v in causes.most_common()) or "none")
            + f" | {np.median([r['replan_ms'] for r in mine]):.2f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--nudges", type=int, default=2)
    parser.add_argument("--limit", type=int, default=None)
    arguments = parser.parse_args()
    states = evenly_spaced(basin_states(), arguments.limit)
    print(f"{len(states)} states, {arguments.nudges} twins each", flush=True)
    started = time.perf_counter()
    rows: list[dict] = []
    with (
        ProcessPoolExecutor(arguments.workers) as pool,
        open(RESULTS / f"planner_variants_{ROBOT}.csv", "w", newline="") as stream,
    ):
        writer = None
        jobs = [(state, arguments.nudges) for state in states]
        for state_rows in pool.map(run_state, jobs):
            writer = writer or csv.DictWriter(stream, fieldnames=list(state_rows[0]))
            if not rows:
                writer.writeheader()
            writer.writerows(state_rows)
            stream.flush()
            rows += state_rows
            print(f"{len(rows)} runs", flush=True)
    wall = time.perf_counter() - started
    command = f"python scripts/planner_variants.py --workers {arguments.workers}"
    command += f" --nudges {arguments.nudges}"
    command += f" --limit {arguments.limit}" if arguments.limit else ""
    path = RESULTS / f"planner_variants_{ROBOT}.md"
    path.write_text(report(rows, command, wall, arguments.nudges))
    print(f"report: {path}")


if __name__ == "__main__":
    main()
