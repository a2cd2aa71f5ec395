"""Sweep throughput: wall time of one small sweep on 1 and on 2 Dask workers, and serially.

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
    (RESULTS / "bench_sweep.json").write_text(
        json.dumps({"cases": len(cases), "walls_s": walls, "medians_s": medians}, indent=2)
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
    ]
    (RESULTS / "bench_sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
