"""The MPC's control step with the planner inline and beside the loop (simulated), on a quiet
machine and with a sweep loading the other core.

The same RABBIT post-impact states are run by the single-level MPC
(``"mpc"``) and the default self-graded one (``"mpc-graded"``), each with
``planning="inline"`` (each replan inside the step that asks for it) and
``planning="simulated"`` (the planner beside the loop: a plan usable its
measured compute time after its measurement; the step's own time excludes
it), in this process, alternating. The whole pass runs twice: with nothing
else of this benchmark running, then with one process beside it running
RABBIT sweep cases (:func:`gaitstop.sweep.run_case`, the MPC on post-impact
states, one after another) for the pass's whole length: issue 22's "while a
sweep loads the other core". Reported per pass: the loop's step time
(median, p99, p99.9 over every step of every run), the replan's compute
time (the commanding level's), and the outcomes. Issue 22's goal: step
median ≤ 100 µs, p99.9 ≤ 1 ms with the planner asynchronous. Writes
``bench_async.md`` and ``bench_async.json``.

Usage: python scripts/bench_async.py [--states 8] [--duration 5]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
from collections import Counter

import numpy as np

from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import results_directory
from gaitstop.sweep import run_case, sweep_cases
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
MODES = ("inline", "simulated")
CONTROLLERS = ("mpc", "mpc-graded")
LEVELS = (0.25, 0.5)
PASSES = ("alone", "beside a sweep")


def _sweep_load(stop) -> None:
    """RABBIT sweep cases one after another until ``stop`` is set (the other core's load)."""
    cases = sweep_cases("rabbit", ("mpc",), (0.5, 1.0, 2.0), 40)
    while not stop.is_set():
        for case in cases:
            if stop.is_set():
                return
            run_case(case)


def _pass(biped, controllers: dict, states: int, duration: float) -> dict:
    """Every state by every (controller, planning) run: step times, replans, outcomes."""
    steps = {run: [] for run in controllers}
    replans = {run: [] for run in controllers}
    outcomes = {run: Counter() for run in controllers}
    for level in LEVELS:
        for index in range(states):
            x0 = post_impact_state(biped, level, index)
            for run, controller in controllers.items():
                result = simulate(
                    biped, controller, x0, duration=duration, stop_on_convergence=True
                )
                steps[run].extend(result.step_times.tolist())
                replans[run].extend(a.solve_time for a in controller.log.ddp_activations)
                outcomes[run][result.outcome] += 1
    return {
        f"{name}, {mode}": {
            "steps": len(steps[(name, mode)]),
            "step_median_us": 1e6 * float(np.median(steps[(name, mode)])),
            "step_p99_ms": 1e3 * float(np.percentile(steps[(name, mode)], 99)),
            "step_p999_ms": 1e3 * float(np.percentile(steps[(name, mode)], 99.9)),
            "replan_median_ms": 1e3 * float(np.median(replans[(name, mode)])),
            "outcomes": dict(outcomes[(name, mode)]),
        }
        for name, mode in controllers
    }


def _loaded_pass(biped, controllers: dict, states: int, duration: float) -> dict:
    """:func:`_pass` with a process running sweep cases beside it throughout."""
    context = multiprocessing.get_context("spawn")
    stop = context.Event()
    load = context.Process(target=_sweep_load, args=(stop,), daemon=True)
    load.start()
    try:
        return _pass(biped, controllers, states, duration)
    finally:
        stop.set()
        load.join(timeout=60)
        if load.is_alive():
            load.terminate()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=8, help="per level")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    arguments = parser.parse_args()
    biped = load_biped("rabbit")
    runs = [(name, mode) for name in CONTROLLERS for mode in MODES]
    controllers = {run: make_controller(biped, run[0], planning=run[1]) for run in runs}
    summary = {
        PASSES[0]: _pass(biped, controllers, arguments.states, arguments.duration),
        PASSES[1]: _loaded_pass(biped, controllers, arguments.states, arguments.duration),
    }
    (RESULTS / "bench_async.json").write_text(json.dumps(summary, indent=2))
    states = len(LEVELS) * arguments.states
    lines = [
        "# The MPC's control step, planner inline and beside the loop (scripts/bench_async.py)",
        "",
        f"Command: `python scripts/bench_async.py --states {arguments.states} "
        f"--duration {arguments.duration:g}`",
        "",
        f"{states} RABBIT post-impact states (levels {', '.join(f'{v:g}' for v in LEVELS)} "
        f"rad/s, first {arguments.states} each), {arguments.duration:g} s simulated or until "
        "convergence, each run by both controllers in both planning modes in one process, "
        f"alternating; {os.cpu_count()} cores, shared machine. The pass runs twice: alone "
        "(nothing else of this benchmark's running), then beside one process running RABBIT "
        "sweep cases throughout. Step: the "
        "loop's own compute per 1 ms period (with `simulated` the replan is not the loop's). "
        "Goal (issue 22): median ≤ 100 µs, p99.9 ≤ 1 ms with the planner asynchronous while "
        "a sweep loads the other core.",
        "",
        "| machine | controller, planning | steps | step median (µs) | step p99 (ms) | "
        "step p99.9 (ms) | replan median (ms) | outcomes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for machine, rows in summary.items():
        for run, row in rows.items():
            outcome = ", ".join(f"{k} {v}" for k, v in sorted(row["outcomes"].items()))
            lines.append(
                f"| {machine} | {run} | {row['steps']} | {row['step_median_us']:.0f} | "
                f"{row['step_p99_ms']:.2f} | {row['step_p999_ms']:.2f} | "
                f"{row['replan_median_ms']:.2f} | {outcome} |"
            )
    (RESULTS / "bench_async.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
