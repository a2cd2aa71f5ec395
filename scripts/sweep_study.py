"""Recovery sweeps of a built-in robot: success per velocity level, oracle, robustness, MuJoCo.

Runs the staged protocol of :mod:`gaitstop.sweep.stages` (nominal, oracle,
robustness, MuJoCo, slice, torque, knife edge) into one resumable table
``scripts/results/sweep_<robot>.csv``, then writes ``sweep_<robot>.md`` and
its figures. A rerun skips finished cases.

Usage: python scripts/sweep_study.py --robot rabbit [--states 60] [--workers 2]
"""

from __future__ import annotations

import argparse
import os

from gaitstop.studies.results import results_directory
from gaitstop.sweep.report import write_report
from gaitstop.sweep.stages import (
    CONTROLLERS,
    LEVELS,
    STAGES,
    SweepProtocol,
    run_stages,
    wall_lines,
)

RESULTS = results_directory(__file__)


def _command(parser: argparse.ArgumentParser, arguments: argparse.Namespace) -> str:
    """The command line: robot, states and robust states always, other options if not default."""
    always = ("robot", "states", "robust_states")
    words = ["python scripts/sweep_study.py"]
    for name, value in vars(arguments).items():
        if name == "workers":  # where it ran, not what it measured
            continue
        if name in always or value != parser.get_default(name):
            words.append(f"--{name.replace('_', '-')} {value}")
    return " ".join(words)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="rabbit")
    parser.add_argument("--states", type=int, default=60)
    parser.add_argument("--robust-states", type=int, default=12)
    parser.add_argument("--levels", default=",".join(f"{v:g}" for v in LEVELS))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--slice-level", type=float, default=1.0)
    parser.add_argument("--torque-states", type=int, default=20)
    parser.add_argument("--knife-states", type=int, default=4)
    parser.add_argument("--stages", default=",".join(STAGES))
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    arguments = parser.parse_args()
    protocol = SweepProtocol(
        arguments.robot,
        states=arguments.states,
        robust_states=arguments.robust_states,
        levels=tuple(float(v) for v in arguments.levels.split(",")),
        slice_level=arguments.slice_level,
        torque_states=arguments.torque_states,
        knife_states=arguments.knife_states,
        controllers=tuple(arguments.controllers.split(",")),
    )
    table = RESULTS / f"sweep_{arguments.robot}.csv"
    rows = run_stages(
        protocol, table, tuple(arguments.stages.split(",")), workers=arguments.workers
    )
    report = write_report(
        rows,
        RESULTS / f"sweep_{arguments.robot}.md",
        title=f"Recovery sweep: {arguments.robot}",
        preamble=[
            f"Produced by `{_command(parser, arguments)}` on a "
            f"Dask LocalCluster ({arguments.workers or os.cpu_count()} workers) of this 2-core "
            "shared machine; each run simulates up to 30 s (ending once ‖x − x*‖ < 1e-2).",
            "Success: converged (‖x − x*‖ < 1e-2), the GRF inside the cone at every control "
            "instant (pinned foot) and, in MuJoCo, slip under 1 mm. Post-impact states: "
            "`gaitstop.sweep.states` (seeded, zero initial torque). A state whose GRF is "
            "already outside the cone at t = 0, or that is blocked, is counted apart.",
            "",
            *wall_lines(table),
        ],
    )
    print(f"report: {report}")


if __name__ == "__main__":
    main()
