"""Sensor noise with and without the state estimator: how many of the MPC's recoveries are kept.

From the committed sweep of ``--robot`` (``sweep_<robot>.csv``), the first ``--states``
states of each level that the MPC recovers nominally are run again with
Gaussian noise σ on the measured state (1e-3 and 1e-2 rad, rad/s): the MPC
planning from the raw measurement (``mpc``), and from the extended Kalman
filter's estimate (``mpc + EKF``, ``MPCSettings(measurement_noise=σ)``).
Issue 22's goal: ≥ 90 % of the nominal successes kept. Writes
``estimator_<robot>.md`` and ``estimator_<robot>.csv``.

Usage: python scripts/estimator_study.py [--robot rabbit] [--states 12] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import time
from concurrent.futures import ProcessPoolExecutor

from gaitstop.model.loader import load_biped
from gaitstop.model.perturbation import Perturbation
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import results_directory
from gaitstop.sweep import nominal_start, read_table
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
LEVELS = (0.25, 0.5, 1.0)
NOISES = (1e-3, 1e-2)
CONTROLLERS = ("mpc", "mpc + EKF")
DURATION = 10.0
_CACHE: dict = {}


def nominal_successes(robot: str, per_level: int) -> list[tuple[float, int]]:
    """(level, index) of the first ``per_level`` nominal MPC successes of each level."""
    rows = read_table(RESULTS / f"sweep_{robot}.csv")
    chosen: dict[float, list[int]] = {level: [] for level in LEVELS}
    for row in rows:
        level = float(row["level"])
        if (
            level in chosen
            and row["controller"] == "mpc"
            and nominal_start(row)
            and row["plant"] == "pinned"
            and row["success"] == "True"
        ):
            chosen[level].append(int(row["index"]))
    return [(level, index) for level in LEVELS for index in sorted(chosen[level])[:per_level]]


def run(case: tuple) -> dict:
    """One noisy run: (robot, level, index, σ, controller name) → its row."""
    robot, level, index, noise, name = case
    if "biped" not in _CACHE:
        _CACHE["biped"] = load_biped(robot)
    biped = _CACHE["biped"]
    key = (name, noise)
    if key not in _CACHE:
        settings = {"measurement_noise": noise} if name == "mpc + EKF" else {}
        _CACHE[key] = make_controller(biped, "mpc", **settings)
    x0 = post_impact_state(biped, level, index)
    result = simulate(
        biped,
        _CACHE[key],
        x0,
        duration=DURATION,
        perturbation=Perturbation(sensor_noise=noise, seed=index),
        stop_on_convergence=True,
    )
    return {
        "level": level,
        "index": index,
        "noise": noise,
        "controller": name,
        "outcome": result.outcome,
        "fall_cause": result.fall_cause or "",
        "success": result.success,
        "settling_s": result.settling_time,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="rabbit", help="a robot with a committed sweep")
    parser.add_argument("--states", type=int, default=12, help="nominal successes per level")
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args()
    robot = arguments.robot
    table = RESULTS / f"sweep_{robot}.csv"
    if not table.is_file():
        raise SystemExit(f"no sweep table {table}: run scripts/sweep_study.py first")
    states = nominal_successes(robot, arguments.states)
    if not states:
        raise SystemExit(f"{table} has no nominal MPC success at levels {LEVELS}")
    cases = [
        (robot, *state, noise, name) for state in states for noise in NOISES for name in CONTROLLERS
    ]
    started = time.perf_counter()
    with ProcessPoolExecutor(arguments.workers) as pool:
        rows = list(pool.map(run, cases))
    wall = time.perf_counter() - started
    with open(RESULTS / f"estimator_{robot}.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        f"# Sensor noise and the state estimator on {robot} (scripts/estimator_study.py)",
        "",
        f"Command: `python scripts/estimator_study.py --robot {robot} --states "
        f"{arguments.states} --workers {arguments.workers}`",
        "",
        f"{len(states)} states the MPC recovers nominally in the committed sweep (the first "
        f"{arguments.states} of each of the levels {', '.join(f'{v:g}' for v in LEVELS)} "
        f"rad/s), each run with Gaussian noise σ on the measured state (seeded by the "
        f"state), {DURATION:g} s simulated, pinned foot; {len(rows)} runs in {wall:.0f} s "
        f"on {arguments.workers} processes. `mpc + EKF` plans from the extended Kalman "
        "filter's estimate (its process noise from the model error the MPC is sized for). "
        "Goal (issue 22): ≥ 90 % of the nominal successes kept.",
        "",
        "| σ | controller | kept | share | falls by cause |",
        "|---|---|---|---|---|",
    ]
    for noise in NOISES:
        for name in CONTROLLERS:
            mine = [row for row in rows if row["noise"] == noise and row["controller"] == name]
            kept = sum(row["success"] for row in mine)
            falls: dict[str, int] = {}
            for row in mine:
                if not row["success"]:
                    cause = row["fall_cause"] or row["outcome"]
                    falls[cause] = falls.get(cause, 0) + 1
            causes = ", ".join(f"{cause} {count}" for cause, count in sorted(falls.items()))
            lines.append(
                f"| {noise:g} | {name} | {kept}/{len(mine)} | {kept / len(mine):.0%} | "
                f"{causes or 'none'} |"
            )
    (RESULTS / f"estimator_{robot}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
