"""Sweep throughput: wall time of one small sweep on 1 and on 2 Dask workers, and serially.

Beside it, what a worker saves by keeping one controller per robot and resetting
it per case: the median time to build each product controller (compiled
functions already in the cache) against the median wall of one of its cases.

The same cases (RABBIT, K_B and the switching controller, post-impact states
at 0.5 rad/s, 3 s simulated each) run into fresh tables: in this process,
on a LocalCluster of one worker and of two. Each configuration is repeated
and the median reported; the speed-up is the 1-worker median over the
2-worker median, measured in the same process (the machine is shared).

Writes scripts/results/bench_sweep.md and .json.
Usage: python scripts/bench_sweep.py [--states 8] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from gaitstop.studies.results import results_directory
from gaitstop.sweep import run_sweep, sweep_cases

RESULTS = results_directory(__file__)
DURATION = 3.0


def timed(cases, **options) -> float:
    with tempfile.TemporaryDirectory() as directory:
        started = time.perf_counter()
        run_sweep(cases, Path(directory) / "t.csv", duration=DURATION, progress=False, **options)
        return time.perf_counter() - started


def build_share(names: list[str], states: int) -> dict:
    """Median build time and case wall of each controller on RABBIT at 0.5 rad/s."""
    from gaitstop.model.loader import load_biped
    from gaitstop.recovery.factory import make_controller
    from gaitstop.sim.simulate import simulate
    from gaitstop.sweep.states import post_impact_state

    biped = load_biped("rabbit")
    shares = {}
    for name in names:
        builds, cases = [], []
        for index in range(states):
            started = time.perf_counter()
            controller = make_controller(biped, name)
            builds.append(time.perf_counter() - started)
            started = time.perf_counter()
            x0 = post_impact_state(biped, 0.5, index)
            simulate(biped, controller, x0, duration=DURATION, stop_on_convergence=True)
            cases.append(time.perf_counter() - started)
        shares[name] = {"build_s": float(np.median(builds)), "case_s": float(np.median(cases))}
    return shares


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    cases = sweep_cases("rabbit", ["balancing", "switching"], [0.5], arguments.states)
    timed(cases[:2], serial=True)  # compile K_B's C functions into the cache first
    walls = {"serial": [], "1 worker": [], "2 workers": []}
    for _ in range(arguments.repeats):
        walls["serial"].append(timed(cases, serial=True))
        walls["1 worker"].append(timed(cases, workers=1))
        walls["2 workers"].append(timed(cases, workers=2))
    medians = {name: float(np.median(values)) for name, values in walls.items()}
    speedup = medians["1 worker"] / medians["2 workers"]
    shares = build_share(["switching", "mpc"], arguments.states)
    (RESULTS / "bench_sweep.json").write_text(
        json.dumps(
            {"cases": len(cases), "walls_s": walls, "medians_s": medians, "builds": shares},
            indent=2,
        )
    )
    lines = [
        "# Sweep throughput (scripts/bench_sweep.py)",
        "",
        f"Command: `python scripts/bench_sweep.py --states {arguments.states} "
        f"--repeats {arguments.repeats}`",
        "",
        f"{len(cases)} cases (RABBIT, K_B and switching, 0.5 rad/s, {DURATION:g} s simulated "
        f"each), {arguments.repeats} repeats, medians; {os.cpu_count()} cores, shared machine. "
        "Each Dask run includes starting and closing its LocalCluster and each worker's "
        "first model load.",
        "",
        "| configuration | median wall (s) | runs (s) |",
        "|---|---|---|",
        *(
            f"| {name} | {medians[name]:.1f} | {', '.join(f'{v:.1f}' for v in walls[name])} |"
            for name in walls
        ),
        "",
        f"Speed-up of 2 workers over 1: {speedup:.2f}x (ideal 2x on 2 free cores).",
        "",
        "## One controller per worker",
        "",
        f"Building a controller (its compiled functions in the cache) against one case "
        f"({arguments.states} RABBIT states at 0.5 rad/s, {DURATION:g} s simulated or until "
        "convergence), medians in this process. A sweep worker builds each controller once "
        "and resets it per case, so the build's share is saved on every case after the first.",
        "",
        "| controller | build (s) | case (s) | build / (build + case) |",
        "|---|---|---|---|",
        *(
            f"| {name} | {v['build_s']:.3f} | {v['case_s']:.2f} | "
            f"{v['build_s'] / (v['build_s'] + v['case_s']):.0%} |"
            for name, v in shares.items()
        ),
    ]
    (RESULTS / "bench_sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
