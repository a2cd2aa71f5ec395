"""K_D activation times over many post-impact states: Python constrained DDP vs compiled iLQR.

The switching controller (Algorithm 1) runs from the first ``--states``
seeded post-impact RABBIT states of each ``--levels`` level (the sweeps'
states, zero initial torque) for ``--duration`` s, once with each K_D solver
(``SwitchingSettings(ddp_solver="python" | "compiled")``), in this process,
one after the other. Every K_D activation's iterations and wall time are
collected; the table gives the median, 90th percentile and maximum per
solver, and the runs' outcomes. Goal (issue 10): activation ≤ 5 ms median.

Writes scripts/results/bench_kd.md and .json.
Usage: python scripts/bench_kd.py [--states 10] [--levels 0.25,0.5,1] [--duration 2]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections import Counter

import numpy as np

import gaitstop
from gaitstop.studies.results import results_directory
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
SOLVERS = ("python", "compiled")
GOAL_MS = 5.0


def activations(solver: str, states: list, duration: float) -> dict:
    """Every K_D activation of the switching controller with ``solver`` over ``states``."""
    rabbit = gaitstop.load_biped("rabbit")
    controller = gaitstop.make_controller(rabbit, "switching", ddp_solver=solver)
    times, iterations, outcomes = [], [], Counter()
    for x0 in states:
        result = gaitstop.simulate(rabbit, controller, x0, duration=duration)
        outcomes[result.outcome] += 1
        for activation in result.log.ddp_activations:
            times.append(1e3 * activation.solve_time)
            iterations.append(activation.iterations)
    return {"times_ms": times, "iterations": iterations, "outcomes": dict(outcomes)}


def summary(record: dict) -> dict:
    """Median, p90 and max of the activation times and iterations."""
    times, iterations = np.array(record["times_ms"]), np.array(record["iterations"])
    if times.size == 0:
        return {"activations": 0}
    return {
        "activations": int(times.size),
        "median_ms": float(np.median(times)),
        "p90_ms": float(np.percentile(times, 90)),
        "max_ms": float(times.max()),
        "median_iterations": float(np.median(iterations)),
        "ms_per_iteration": float(np.sum(times) / max(np.sum(iterations), 1)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10)
    parser.add_argument("--levels", default="0.25,0.5,1")
    parser.add_argument("--duration", type=float, default=2.0)
    arguments = parser.parse_args()
    levels = [float(v) for v in arguments.levels.split(",")]
    rabbit = gaitstop.load_biped("rabbit")
    states = [
        post_impact_state(rabbit, level, index)
        for level in levels
        for index in range(arguments.states)
    ]
    started = time.perf_counter()
    records = {solver: activations(solver, states, arguments.duration) for solver in SOLVERS}
    wall = time.perf_counter() - started
    summaries = {solver: summary(records[solver]) for solver in SOLVERS}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_kd.json").write_text(
        json.dumps({"summaries": summaries, "records": records}, indent=1)
    )
    lines = [
        "# bench_kd: K_D activation times, Python DDP against the compiled iLQR",
        "",
        f"Command: `python scripts/bench_kd.py --states {arguments.states} --levels "
        f"{arguments.levels} --duration {arguments.duration}`; {len(states)} post-impact RABBIT "
        f"states (the sweeps' seeded states), each run {arguments.duration} s with each solver; "
        f"{platform.machine()}, Python {platform.python_version()}, {wall:.0f} s in all. "
        "Wall time per activation, in this process, on a shared 2-core machine.",
        "",
        "| K_D solver | activations | median (ms) | p90 (ms) | max (ms) | median iterations "
        "| ms per iteration | run outcomes |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for solver in SOLVERS:
        s, outcomes = summaries[solver], records[solver]["outcomes"]
        if not s["activations"]:
            lines.append(f"| {solver} | 0 | – | – | – | – | – | {outcomes} |")
            continue
        lines.append(
            f"| {solver} | {s['activations']} | {s['median_ms']:.2f} | {s['p90_ms']:.2f} "
            f"| {s['max_ms']:.2f} | {s['median_iterations']:.0f} | {s['ms_per_iteration']:.3f} "
            f"| {outcomes} |"
        )
    lines += ["", "## Goal", ""]
    for solver in SOLVERS:
        s = summaries[solver]
        if s["activations"]:
            verdict = "met" if s["median_ms"] <= GOAL_MS else "missed"
            lines.append(
                f"- {solver}: median activation {s['median_ms']:.2f} ms against ≤ {GOAL_MS:g} ms:"
                f" {verdict} ({s['median_ms'] / GOAL_MS:.2f}× the goal)."
            )
    lines += [
        "",
        "The two solvers solve the same problem (eq. 112-123) but not identically: the Python "
        "DDP keeps the cone as hard rows (eq. 57, box QP), the compiled iLQR as relaxed "
        "barriers, so the runs (and the number of activations) can differ; the outcomes "
        "column shows how.",
    ]
    (RESULTS / "bench_kd.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
