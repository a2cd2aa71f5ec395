"""Recovery sweeps of a built-in robot: success per velocity level, oracle, robustness, MuJoCo.

Stages, all into one resumable table ``scripts/results/sweep_<robot>.csv``:

1. nominal: every controller on ``--states`` seeded post-impact states per
   velocity level (pinned foot, zero initial torque), and the recoverability
   oracle's verdict on each state;
2. robustness: every perturbation of the issue (mass/inertia ±5/10/20 %,
   noise 1e-3/1e-2, delay 1/5 periods, μ 0.25, measured latency, a 20 rad/s
   actuator) on the first ``--robust-states`` oracle-recoverable states of
   each of the two lowest levels;
3. MuJoCo: every nominal success rerun on the independent MuJoCo plant;
4. slice: every controller on the 9 × 9 grid of (q̇0, q̇1) ∈ [−L, L]² at the
   box's centre, L = ``--slice-level`` (the success map);
5. torque: every controller from the first ``--torque-states`` states of
   each level with the actuators already at K_B's first command (a walking
   controller hands over whatever torque it had; notes §8).

Then ``sweep_<robot>.md`` and its figures. A rerun skips finished cases.

Usage: python scripts/sweep_study.py --robot rabbit [--states 60] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import time

from gaitstop.studies.results import results_directory
from gaitstop.sweep import (
    ORACLE,
    PERTURBATIONS,
    SweepCase,
    read_table,
    run_sweep,
    sweep_cases,
)
from gaitstop.sweep.report import write_report
from gaitstop.sweep.states import SLICE_SIDE

RESULTS = results_directory(__file__)
LEVELS = (0.25, 0.5, 1.0, 1.5, 2.0)
CONTROLLERS = ("mpc", "balancing", "switching")
ROBUSTNESS = tuple(name for name in PERTURBATIONS if name != "nominal")


def _recoverable(rows, level: float, count: int) -> list[int]:
    indices = [
        int(r["index"])
        for r in rows
        if r["controller"] == ORACLE and float(r["level"]) == level and r["success"] == "True"
    ]
    return sorted(indices)[:count]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="rabbit")
    parser.add_argument("--states", type=int, default=60)
    parser.add_argument("--robust-states", type=int, default=12)
    parser.add_argument("--levels", default=",".join(f"{v:g}" for v in LEVELS))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--slice-level", type=float, default=1.0)
    parser.add_argument("--torque-states", type=int, default=20)
    parser.add_argument("--stages", default="nominal,oracle,robustness,mujoco,slice,torque")
    arguments = parser.parse_args()
    levels = [float(v) for v in arguments.levels.split(",")]
    stages = arguments.stages.split(",")
    table = RESULTS / f"sweep_{arguments.robot}.csv"
    options = {"workers": arguments.workers}

    walls_file = table.with_name(f"{table.stem}_walls.json")
    walls = json.loads(walls_file.read_text()) if walls_file.is_file() else {}

    def stage(name, cases):
        started = time.perf_counter()
        print(f"{name}: {len(cases)} cases", flush=True)
        before = len(read_table(table))
        run_sweep(cases, table, **options)
        ran = len(read_table(table)) - before
        if ran:
            entry = walls.get(name, {"ran": 0, "wall_s": 0.0})
            walls[name] = {
                "cases": len(cases),
                "ran": entry["ran"] + ran,
                "wall_s": entry["wall_s"] + time.perf_counter() - started,
            }
            walls_file.write_text(json.dumps(walls, indent=2))

    def finished() -> list[dict]:
        rows = {}
        for row in read_table(table):
            if row["outcome"] != "error" or row["key"] not in rows:
                rows[row["key"]] = row
        return list(rows.values())

    if "nominal" in stages:
        stage("nominal", sweep_cases(arguments.robot, CONTROLLERS, levels, arguments.states))
    if "oracle" in stages:
        stage("oracle", sweep_cases(arguments.robot, [ORACLE], levels, arguments.states))
    rows = finished()
    if "robustness" in stages:
        robust = [
            SweepCase(arguments.robot, controller, level, index, perturbation=perturbation)
            for level in sorted(levels)[:2]
            for index in _recoverable(rows, level, arguments.robust_states)
            for controller in CONTROLLERS
            for perturbation in ("nominal", *ROBUSTNESS)
        ]
        stage("robustness", robust)
    if "mujoco" in stages:
        successes = [r for r in rows if r["success"] == "True" and r["controller"] != ORACLE]
        mujoco = [
            SweepCase(
                arguments.robot,
                r["controller"],
                float(r["level"]),
                int(r["index"]),
                perturbation=r["perturbation"],
                plant="mujoco",
            )
            for r in successes
            if r["plant"] == "pinned" and r["perturbation"] == "nominal" and r["family"] == "box"
        ]
        stage("mujoco", mujoco)
    if "slice" in stages:
        side = SLICE_SIDE**2
        grid = sweep_cases(
            arguments.robot, CONTROLLERS, [arguments.slice_level], side, family="slice"
        )
        stage("slice", grid)
    if "torque" in stages:
        torque = sweep_cases(
            arguments.robot,
            CONTROLLERS,
            levels,
            arguments.torque_states,
            initial_torques=["balancing"],
        )
        stage("torque", torque)
    wall_lines = [
        f"- stage {name}: {entry['cases']} cases; {entry['ran']} runs over its invocations took "
        f"{entry['wall_s']:.0f} s of wall time"
        for name, entry in walls.items()
    ]
    rows = finished()
    busy = sum(float(r["wall_s"]) for r in rows if r["wall_s"])
    wall_lines.append(
        f"- the table's {len(rows)} cases took {busy:.0f} s of worker time in all "
        "(sum of per-case wall times, over every invocation)"
    )
    report = write_report(
        rows,
        RESULTS / f"sweep_{arguments.robot}.md",
        title=f"Recovery sweep: {arguments.robot}",
        preamble=[
            f"Produced by `python scripts/sweep_study.py --robot {arguments.robot} "
            f"--states {arguments.states} --robust-states {arguments.robust_states}` on a "
            f"Dask LocalCluster ({arguments.workers or os.cpu_count()} workers) of this 2-core "
            "shared machine; each run simulates up to 30 s (ending once ‖x − x*‖ < 1e-2).",
            "Success: converged (‖x − x*‖ < 1e-2), the GRF inside the cone at every control "
            "instant (pinned foot) and, in MuJoCo, slip under 1 mm. Post-impact states: "
            "`gaitstop.sweep.states` (seeded, zero initial torque). A state whose GRF is "
            "already outside the cone at t = 0, or that is blocked, is counted apart.",
            "",
            *wall_lines,
        ],
    )
    print(f"report: {report}")


if __name__ == "__main__":
    main()
