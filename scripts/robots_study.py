"""Every legged robot of example-robot-data: how it loads, its chain, and a standard push.

For each robot of :data:`gaitstop.model.example_robots.EXAMPLE_ROBOTS`: the one call
that loads it, the reduced chain (links, mass, kept and locked joints), and
the outcome of the default controller (:func:`gaitstop.default_controller`:
``mpc-graded`` on a point foot, ``mpc`` on a flat one), of the single-level
``mpc``, of ``mpc-oracle`` (the MPC started from the oracle's plan from the
very state, at its level: not real time, the bound a recovery library refined
on line could reach) and of the thesis's switching controller (point feet only: the
humanoids with a sole frame stand on flat feet,
:data:`~gaitstop.model.example_robots.FLAT_FEET`) from the standard push (x*
with the top joint turning so that the centre of mass moves at 0.1 m/s per
metre of its height, the actuators holding u*), on the pinned foot and on
the MuJoCo plant, 10 s each; then each robot's push family
(:data:`gaitstop.sweep.states.PUSH_LEVELS`, forward and backward) under the
default controller on both plants. Runs go through
``gaitstop.sweep.run_sweep`` (a Dask LocalCluster) into the resumable table
``scripts/results/robots.csv``, with both of the recoverability oracle's
transcriptions asked about each push of a point-footed robot (a plan from
either makes it recoverable); the report is ``scripts/results/robots.md``.

Usage: python scripts/robots_study.py [--workers 2] [--robots bolt,solo8] [--push-levels 0.1,0.2]
       [--report robots]
"""

from __future__ import annotations

import argparse
import time

from gaitstop.errors import GaitstopError
from gaitstop.model.example_robots import (
    EXAMPLE_ROBOTS,
    FLAT_FEET,
    HUMANOIDS,
    load_example_robot,
)
from gaitstop.recovery.factory import FLAT_FOOT_CONTROLLERS, POINT_FOOT_DEFAULT, default_for_foot
from gaitstop.recovery.stabilize import check_initial_state
from gaitstop.studies.results import results_directory
from gaitstop.sweep import SweepCase, run_sweep
from gaitstop.sweep.cases import EXAMPLE_ROBOT_PREFIX, ORACLES
from gaitstop.sweep.states import PUSH_DIRECTIONS, PUSH_LEVELS, standard_push

RESULTS = results_directory(__file__)
PUSH = 0.1
"""m/s of centre of mass speed per metre of its height."""
DURATION = 10.0
CONTROLLERS = (POINT_FOOT_DEFAULT, "mpc", "mpc-oracle", "switching")
"""The controllers a point-footed robot runs from the standard push."""
STARTED = "mpc-oracle"
"""The MPC from the oracle's start plan: what a library of the robot's plans could give."""
HUMANOID_GOAL = ("talos", "icub", "romeo", "g1", "simple_humanoid")
"""The humanoids of issue 23's goal (≥ 4 of 5 recover the push in both plants)."""
PLANTS = ("pinned", "mujoco")
PLANT_NAMES = {"pinned": "pinned", "mujoco": "MuJoCo"}


def default_of(name: str) -> str:
    """The default controller of robot ``name``: the one its goals and push family measure."""
    return default_for_foot(name in FLAT_FEET)


def cases(robots: list[str], push_levels: tuple[float, ...] = PUSH_LEVELS) -> list[SweepCase]:
    """Every robot × controller × plant from the standard push (actuators holding), the
    default controller on both plants from each push of its family (``push_levels``, forward
    and backward), and the recoverability oracle's verdict on each push."""
    family = [(level, index) for level in push_levels for index in range(len(PUSH_DIRECTIONS))]
    pushes = sorted({(PUSH, 0), *family})
    runs = [
        SweepCase(
            EXAMPLE_ROBOT_PREFIX + name,
            controller,
            PUSH,
            0,
            "push",
            plant=plant,
            initial_torque="hold",
        )
        for name in robots
        for controller in controllers(name)
        for plant in PLANTS
    ]
    runs += [
        SweepCase(
            EXAMPLE_ROBOT_PREFIX + name,
            default_of(name),
            level,
            index,
            "push",
            plant=plant,
            initial_torque="hold",
        )
        for name in robots
        for level, index in family
        for plant in PLANTS
        if (level, index) != (PUSH, 0)
    ]
    verdicts = [
        SweepCase(EXAMPLE_ROBOT_PREFIX + name, oracle, level, index, "push", initial_torque="hold")
        for name in robots
        if name not in FLAT_FEET  # the oracle's model has a point foot
        for level, index in pushes
        for oracle in ORACLES
    ]
    return runs + verdicts


def controllers(name: str) -> tuple[str, ...]:
    """The controllers run on robot ``name``: the thesis's switching one needs a point foot."""
    return FLAT_FOOT_CONTROLLERS if name in FLAT_FEET else CONTROLLERS


def family_table(rows: list[dict], robots: list[str]) -> tuple[list[str], list[str]]:
    """Markdown of each robot's push family, and the robots meeting its goal (≥ 90 % of the
    pushes the oracle recovers, on both plants; a flat-footed robot has no oracle: of the
    pushes feasible at t = 0)."""
    lines = [
        "| robot | default controller | pushes | feasible at t = 0 | oracle: plan found | pinned"
        " | both plants | both plants, of the oracle's |",
        "|---|---|---|---|---|---|---|---|",
    ]
    met = []
    for name in robots:
        mine = [r for r in rows if r["robot"] == EXAMPLE_ROBOT_PREFIX + name]
        runs = {
            (r["level"], r["index"], r["plant"]): r
            for r in mine
            if r["controller"] == default_of(name)
        }
        pushes = sorted(
            {(level, index) for level, index, _ in runs}, key=lambda key: (float(key[0]), key[1])
        )
        feasible = [k for k in pushes if runs[(*k, "pinned")]["feasibility"] == "feasible"]
        pinned = [k for k in feasible if runs[(*k, "pinned")]["success"] == "True"]
        both = [k for k in pinned if runs[(*k, "mujoco")]["success"] == "True"]
        if name in FLAT_FEET:
            planned, oracle = feasible, "n/a (point-foot oracle)"
        else:
            found = {
                (r["level"], r["index"])
                for r in mine
                if r["controller"] in ORACLES and r["success"] == "True"
            }
            planned = [k for k in feasible if k in found]
            oracle = str(len(planned))
        kept = [k for k in planned if k in both]
        share = len(kept) / len(planned) if planned else float("nan")
        if planned and share >= 0.9:
            met.append(name)
        lines.append(
            f"| {name} | `{default_of(name)}` | {len(pushes)} | {len(feasible)} | {oracle}"
            f" | {len(pinned)} |"
            f" {len(both)} | {len(kept)}/{len(planned)}"
            + (f" ({100 * share:.0f} %)" if planned else "")
            + " |"
        )
    return lines, met


def _call(name: str) -> str:
    options = ", ".join(f"{key}={value!r}" for key, value in EXAMPLE_ROBOTS[name].items())
    return f"`load_example_robot({name!r})`" + (
        f" → `load_biped(urdf, {options})`" if options else ""
    )


def _outcome(row: dict) -> str:
    if row["outcome"] == "infeasible":
        return f"infeasible at t = 0 ({row['feasibility']})"
    if row["success"] == "True":
        return f"✓ {float(row['settling_s']):.2f} s"
    cause = f" ({row['fall_cause']})" if row["fall_cause"] else ""
    slip = f", slip {float(row['max_slip_mm']):.1f} mm" if row["plant"] == "mujoco" else ""
    return f"✗ {row['outcome']}{cause} at {float(row['end_s']):.2f} s{slip}"


def describe(name: str) -> dict:
    """What loading robot ``name`` gives (in this process)."""
    start = time.perf_counter()
    biped = load_example_robot(name)
    load_s = time.perf_counter() - start
    report = biped.reduction
    x0 = standard_push(biped, PUSH)
    try:
        check_initial_state(biped, x0, biped.default_initial_torque)
        start_state = "feasible"
    except GaitstopError as error:
        start_state = str(error).split(": ", 1)[-1][:120]
    return {
        "biped": biped,
        "load_s": load_s,
        "kept": ", ".join(stance for stance, _ in report.kept),
        "locked": len(report.locked),
        "zeroed": ", ".join(report.posture_zeroed) or "–",
        "push": x0[-1],
        "start": start_state,
    }


def write_report(
    rows: list[dict],
    robots: list[str],
    wall_s: float,
    command: str,
    push_levels: tuple[float, ...] = PUSH_LEVELS,
) -> str:
    by_case = {
        (r["robot"][len(EXAMPLE_ROBOT_PREFIX) :], r["controller"], r["plant"]): r
        for r in rows
        if float(r["level"]) == PUSH and r["index"] == "0"
    }
    family, family_met = family_table(rows, robots)
    worker_s = sum(float(row["wall_s"] or 0.0) for row in rows)
    lines = [
        f"# {'Every legged robot' if set(robots) == set(EXAMPLE_ROBOTS) else 'Legged robots'}"
        " of example-robot-data",
        "",
        f"Produced by `{command}` (Dask LocalCluster"
        f" on this 2-core shared machine): {len(rows)} cases (runs of up to {DURATION:g} s"
        f" simulated, and oracle verdicts) took {worker_s:.0f} s of worker time (sum of per-case"
        f" wall times; this invocation {wall_s:.0f} s of wall time).",
        "",
        f"Push: x* with the top joint turning so the centre of mass moves at {PUSH} m/s per"
        " metre of its height; the actuators start at the holding torques u*. Success:"
        " ‖x − x*‖ < 1e-2 with the GRF in the cone at every instant (pinned foot), and slip"
        " under 1 mm in MuJoCo. Gains: each robot's own (K_B poles carried by its time scale"
        " √(ℓ/g), the MPC horizon by the slower of √(ℓ/g) and the actuators' 1/a; MPC cone"
        " margins from its own uncertainty). Quadrupeds stand"
        " on their hind pair, the front legs locked at the posture.",
        "",
        "A start that `gaitstop.stabilize` refuses (column x0: below the ground, outside the"
        " joint limits) counts as not recovered even where the sweep, which simulates it"
        " anyway, converged.",
        "",
        "| robot | call | chain: links, mass | kept joints (stance leg) | locked | posture"
        " zeroed | feet | x0 | oracle | "
        + " | ".join(f"{c} {PLANT_NAMES[p]}" for c in CONTROLLERS for p in PLANTS)
        + " |",
        "|---" * (9 + len(CONTROLLERS) * len(PLANTS)) + "|",
    ]
    small_feet, recovered, failures, planned, started = [], [], [], [], []
    humanoids_recovered, humanoids_failed = [], []
    for name in robots:
        info = describe(name)
        biped = info["biped"]
        feet = "flat" if biped.is_flat_footed else "point"
        cells = [
            _outcome(by_case[(name, c, p)]) if c in controllers(name) else "n/a (point feet)"
            for c in CONTROLLERS
            for p in PLANTS
        ]
        verdicts = [by_case[(name, o, "pinned")] for o in ORACLES if (name, o, "pinned") in by_case]
        found = any(verdict["success"] == "True" for verdict in verdicts)
        plan = (
            "n/a (point feet)"
            if not verdicts
            else "plan found"
            if found
            else verdicts[0]["outcome"]
        )
        lines.append(
            f"| {name} | {_call(name)} | {biped.n_links}, {biped.total_mass:.3g} kg |"
            f" {info['kept']} | {info['locked']} | {info['zeroed']} | {feet} |"
            f" {info['start']} | {plan} | " + " | ".join(cells) + " |"
        )
        ok = info["start"] == "feasible" and all(
            by_case[(name, default_of(name), p)]["success"] == "True" for p in PLANTS
        )
        if name in HUMANOID_GOAL:
            (humanoids_recovered if ok else humanoids_failed).append(name)
        if name not in HUMANOIDS:
            small_feet.append(name)
            (recovered if ok else failures).append(name)
            if not ok and info["start"] == "feasible" and found:
                planned.append(name)
            if info["start"] == "feasible" and all(
                by_case[(name, STARTED, p)]["success"] == "True" for p in PLANTS
            ):
                started.append(name)
    share = len(recovered) / max(len(small_feet), 1)
    goals = [f"- All load: {len(robots)}/{len(robots)} (met)."]
    if small_feet:
        goals += [
            f"- Point or small feet recovering the push with the default controller in both"
            f" plants: {len(recovered)}/{len(small_feet)} ({100 * share:.0f} %; goal ≥ 90 %:"
            f" {'met' if share >= 0.9 else 'missed'})."
            + (f" Not recovered: {', '.join(failures)}." if failures else ""),
            f"- Of those not recovered from a feasible start, the oracle found a recovery"
            f" (tracked in the pinned plant) for {len(planned)}: {', '.join(planned) or 'none'}"
            " — there the controller, not the push, is what fails.",
            f"- Started from the oracle's plan at reset (`{STARTED}`, not real time: what a"
            f" library of the robot's plans refined on line could reach): {len(started)}/"
            f"{len(small_feet)} in both plants"
            + (
                f" (not: {', '.join(n for n in small_feet if n not in started)})."
                if len(started) < len(small_feet)
                else "."
            ),
        ]
    if set(HUMANOID_GOAL) <= set(robots):
        goals.append(
            f"- Humanoids ({', '.join(HUMANOID_GOAL)}) recovering the push in both plants:"
            f" {len(humanoids_recovered)}/{len(HUMANOID_GOAL)} (goal ≥ 4:"
            f" {'met' if len(humanoids_recovered) >= 4 else 'missed'})."
            + (f" Not recovered: {', '.join(humanoids_failed)}." if humanoids_failed else "")
        )
    lines += [
        "",
        "## Goals",
        "",
        *goals,
        f"- Push family, ≥ 90 % of the pushes the oracle recovers (a flat-footed robot: of the"
        f" pushes feasible at t = 0) recovered in both plants by the default controller:"
        f" {len(family_met)} of {len(robots)} robots ({', '.join(family_met) or 'none'}).",
        "",
        "## Push family",
        "",
        f"Each robot's pushes at {', '.join(f'{v:g}' for v in push_levels)} m/s"
        " per metre of height, forward and backward, actuators holding u*, the default controller"
        " on both plants; the oracle's verdict on each (pinned foot, either transcription;"
        " the oracle has no flat foot yet).",
        "",
        *family,
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--robots", default=",".join(EXAMPLE_ROBOTS), help="comma-separated")
    parser.add_argument(
        "--push-levels",
        default=",".join(f"{v:g}" for v in PUSH_LEVELS),
        help="the push family's speeds, m/s per metre of height, comma-separated",
    )
    parser.add_argument(
        "--report",
        default="robots",
        help="results file stem: <report>.csv (the resumable table) and <report>.md",
    )
    arguments = parser.parse_args()
    robots = [name for name in arguments.robots.split(",") if name]
    push_levels = tuple(float(v) for v in arguments.push_levels.split(",") if v)
    start = time.perf_counter()
    rows = run_sweep(
        cases(robots, push_levels),
        RESULTS / f"{arguments.report}.csv",
        workers=arguments.workers,
        duration=DURATION,
    )
    wall = time.perf_counter() - start
    command = f"python scripts/robots_study.py --workers {arguments.workers}"
    for name in ("robots", "push_levels", "report"):
        if getattr(arguments, name) != parser.get_default(name):
            command += f" --{name.replace('_', '-')} {getattr(arguments, name)}"
    report = write_report(rows, robots, wall, command, push_levels)
    (RESULTS / f"{arguments.report}.md").write_text(report)
    print(report)


if __name__ == "__main__":
    main()
