"""The MPC's control step with the planner inline and beside the loop (simulated).

The same RABBIT post-impact states are run by the single-level MPC
(``"mpc"``) and the default self-graded one (``"mpc-graded"``), each with
``planning="inline"`` (each replan inside the step that asks for it) and
``planning="simulated"`` (the planner beside the loop: a plan usable its
measured compute time after its measurement; the step's own time excludes
it), in this process, alternating. Reported: the loop's step time (median,
p99, p99.9 over every step of every run), the replan's compute time (the
commanding level's), and the outcomes. Issue 22's goal:
step median ≤ 100 µs, p99.9 ≤ 1 ms with the planner asynchronous. Writes
``bench_async.md`` and ``bench_async.json``.

Usage: python scripts/bench_async.py [--states 8] [--duration 5]
"""

from __future__ import annotations

import argparse
import json
import os
from collections import Counter

import numpy as np

from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import results_directory
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
MODES = ("inline", "simulated")
CONTROLLERS = ("mpc", "mpc-graded")
LEVELS = (0.25, 0.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=8, help="per level")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    arguments = parser.parse_args()
    biped = load_biped("rabbit")
    runs = [(name, mode) for name in CONTROLLERS for mode in MODES]
    controllers = {run: make_controller(biped, run[0], planning=run[1]) for run in runs}
    steps = {run: [] for run in runs}
    replans = {run: [] for run in runs}
    outcomes = {run: Counter() for run in runs}
    for level in LEVELS:
        for index in range(arguments.states):
            x0 = post_impact_state(biped, level, index)
            for run, controller in controllers.items():
                result = simulate(
                    biped, controller, x0, duration=arguments.duration, stop_on_convergence=True
                )
                steps[run].extend(result.step_times.tolist())
                replans[run].extend(a.solve_time for a in controller.log.ddp_activations)
                outcomes[run][result.outcome] += 1
    summary = {
        f"{name}, {mode}": {
            "steps": len(steps[(name, mode)]),
            "step_median_us": 1e6 * float(np.median(steps[(name, mode)])),
            "step_p99_ms": 1e3 * float(np.percentile(steps[(name, mode)], 99)),
            "step_p999_ms": 1e3 * float(np.percentile(steps[(name, mode)], 99.9)),
            "replan_median_ms": 1e3 * float(np.median(replans[(name, mode)])),
            "outcomes": dict(outcomes[(name, mode)]),
        }
        for name, mode in runs
    }
    (RESULTS / "bench_async.json").write_text(json.dumps(summary, indent=2))
    states = len(LEVELS) * arguments.states
    lines = [
        "# The MPC's control step, planner inline and beside the loop (scripts/bench_async.py)",
        "",
        f"Command: `python scripts/bench_async.py --states {arguments.states} "
        f"--duration {arguments.duration:g}`",
        "",
        f"{states} RABBIT post-impact states (levels {', '.join(f'{v:g}' for v in LEVELS)} rad/s, "
        f"first {arguments.states} each), {arguments.duration:g} s simulated or until "
        f"convergence, each run by both controllers in both planning modes in one process, "
        "alternating; "
        f"{os.cpu_count()} cores, shared machine. Step: the loop's own compute per 1 ms "
        "period (with `simulated` the replan is not the loop's). Goal (issue 22): median "
        "≤ 100 µs, p99.9 ≤ 1 ms.",
        "",
        "| controller, planning | steps | step median (µs) | step p99 (ms) | step p99.9 (ms) | "
        "replan median (ms) | outcomes |",
        "|---|---|---|---|---|---|---|",
    ]
    for run, row in summary.items():
        outcome = ", ".join(f"{k} {v}" for k, v in sorted(row["outcomes"].items()))
        lines.append(
            f"| {run} | {row['steps']} | {row['step_median_us']:.0f} | {row['step_p99_ms']:.2f} "
            f"| {row['step_p999_ms']:.2f} | {row['replan_median_ms']:.2f} | {outcome} |"
        )
    (RESULTS / "bench_async.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
