"""Gait termination study: RABBIT walks, is told to stop at 10 phases of a step, and stands.

For each built-in gait speed and each stop command at phase fraction
s = 0.05, 0.15, …, 0.95 of the walk's second step, :func:`gaitstop.walk_to_stop`
runs the walk and the stopping step (pinned walker) once and
:func:`~gaitstop.termination.mujoco_stop.stop_on_mujoco` replays them on the
MuJoCo walker once; then the standing part runs as :func:`gaitstop.terminate`
runs it with each standing controller ("mpc", the default; "switching", the
thesis's Algorithm 1): on the pinned foot
(:func:`~gaitstop.termination.terminate.stand_from`) and, from the MuJoCo
walker's hand-over, on MuJoCo's free foot
(:func:`~gaitstop.termination.terminate.stand_on_mujoco`: ``terminate(...,
plant="mujoco")``'s sequence and success rule), and the MPC without its start
plan on the pinned foot. Writes ``scripts/results/terminate.csv`` (one row per
run) and ``terminate.md``.

Usage: python scripts/terminate_study.py [--speeds 0.4 0.6 0.8 0.9] [--phases 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np

import gaitstop
from gaitstop.errors import GaitstopError
from gaitstop.studies.results import results_directory, write_keeping_discussion
from gaitstop.termination.mujoco_stop import MujocoStop, stop_on_mujoco
from gaitstop.termination.result import StopRecord, TerminationResult
from gaitstop.termination.stopping_step import StoppingPlanner
from gaitstop.termination.terminate import stand_from, stand_on_mujoco
from gaitstop.walking import load_gait, load_walker, simulate_step
from gaitstop.walking.hzd.gait import SPEED_TOLERANCE

RESULTS = results_directory(__file__)
CONTROLLERS = ("mpc", "switching")
STRAIGHT_START = "mpc, straight start"
"""The MPC without the standing plan (its first reference a straight line to x*), pinned only."""
PLANTS = ("pinned", "mujoco")
STANDING_DURATION = 10.0
"""s of standing at most; a run ends once ‖x − x*‖ < 1e-2."""
FIELDS = (
    "speed",
    "phase",
    "stop_at",
    "controller",
    "plant",
    "success",
    "outcome",
    "extra_steps",
    "slower_steps",
    "stop_phase",
    "stopping_duration",
    "time_to_standstill",
    "min_cone_margin",
    "min_impulse_margin",
    "touchdown_impulse_T",
    "touchdown_impulse_N",
    "stance_impulse_N",
    "mismatch_angle",
    "mismatch_velocity",
    "capture_offset",
    "solve_time",
    "standing_plan_found",
    "standing_plan_solve_time",
    "standing_rehearsal",
    "iterations",
    "rejected_solve_time",
    "max_slip_mm",
    "mujoco_walk_slip_mm",
    "mujoco_landing_slip_mm",
    "mujoco_landing_ratio",
    "mujoco_feet_apart_mm",
    "mujoco_stance_foot_stayed",
    "standing_time",
    "error",
    "wall_time",
)
"""``wall_time``: the walk to the stop (shared by a stop command's five runs; on MuJoCo with the
replay there) plus this run's standing part, s."""


@cache
def _planner() -> StoppingPlanner:
    """One stopping planner per worker process (building it compiles the NLP)."""
    return StoppingPlanner(load_walker("rabbit5"), gaitstop.load_biped("rabbit5"))


def stop_time(speed: float, phase: float) -> float:
    """The time of phase fraction ``phase`` in the walk's second step, s from the walk's start.

    The walk starts on the gait's fixed point, so every step is the same; the
    phase is located on the simulated samples by linear interpolation.
    """
    walker = load_walker("rabbit5")
    gait = load_gait(speed)
    step = simulate_step(gait.controller(walker), gait.fixed_point)
    n = walker.n_links
    phases = np.array([gait.constraints.phase_fraction(x[:n]) for x in step.states])
    return float(step.duration + np.interp(phase, phases, step.times))


def run_case(case: tuple[float, float, float]) -> list[dict]:
    """The walk and stopping step of one stop command, then every standing controller and plant.

    One :func:`gaitstop.walk_to_stop` and one MuJoCo replay serve the stop
    command's five runs (:func:`stand_from` on the pinned foot,
    :func:`stand_on_mujoco` on MuJoCo, which also applies the MuJoCo walk's slip
    bound to ``success``). A typed gaitstop error is recorded as the outcome of
    every run it stops.
    """
    speed, phase, stop_at = case
    planner = _planner()
    rows = []
    started = time.perf_counter()
    try:
        record = gaitstop.walk_to_stop(planner.walker, speed, stop_at, planner=planner)
    except GaitstopError as error:
        wall = time.perf_counter() - started
        for plant in PLANTS:
            for controller in CONTROLLERS:
                row = _failed_row(speed, phase, stop_at, controller, plant, type(error).__name__)
                row.update(error=str(error), wall_time=wall)
                rows.append(row)
        return rows
    walking_wall = time.perf_counter() - started
    runs = [(controller, "pinned", record) for controller in CONTROLLERS]
    runs.append((STRAIGHT_START, "pinned", replace(record, standing_check=None)))
    started = time.perf_counter()
    try:
        on_mujoco = stop_on_mujoco(record)
    except GaitstopError as error:
        on_mujoco = error
    mujoco_wall = time.perf_counter() - started
    if isinstance(on_mujoco, MujocoStop):
        runs += [(controller, "mujoco", record) for controller in CONTROLLERS]
    for label, plant, start in runs:
        controller = label.split(",")[0]
        started = time.perf_counter()
        try:
            if plant == "mujoco":
                result = stand_on_mujoco(start, on_mujoco, controller, STANDING_DURATION)
            else:
                result = stand_from(start, controller, plant, STANDING_DURATION)
        except GaitstopError as error:
            outcome = f"{type(error).__name__}: {error}"[:160]
            row = _failed_row(speed, phase, stop_at, label, plant, outcome)
            row["wall_time"] = walking_wall + time.perf_counter() - started
            if plant == "mujoco":
                row.update(_mujoco_fields(on_mujoco))
            rows.append(row)
            continue
        row = _row(result, speed, phase, stop_at, label, plant)
        row["wall_time"] = walking_wall + time.perf_counter() - started
        if plant == "mujoco":
            row.update(_mujoco_fields(result.mujoco_stop))
            row["wall_time"] += mujoco_wall
        rows.append(row)
    if not isinstance(on_mujoco, MujocoStop):
        for controller in CONTROLLERS:
            outcome = f"fell while walking on MuJoCo: {on_mujoco}"
            row = _failed_row(speed, phase, stop_at, controller, "mujoco", outcome)
            row.update(_walk_fields(record, phase), wall_time=walking_wall + mujoco_wall)
            rows.append(row)
    return rows


def _failed_row(speed, phase, stop_at, controller, plant, outcome: str) -> dict:
    """A row with only the run's identity and its failure filled in."""
    row = dict.fromkeys(FIELDS, "")
    row.update(speed=speed, phase=phase, stop_at=stop_at, controller=controller, plant=plant)
    row.update(success=False, outcome=outcome)
    return row


def _mujoco_fields(on_mujoco: MujocoStop) -> dict:
    """The MuJoCo walk's columns of a row."""
    return {
        "mujoco_walk_slip_mm": 1e3 * on_mujoco.max_slip,
        "mujoco_landing_slip_mm": 1e3 * on_mujoco.touchdown_slip,
        "mujoco_landing_ratio": on_mujoco.max_touchdown_ratio,
        "mujoco_feet_apart_mm": 1e3 * on_mujoco.feet_apart,
        "mujoco_stance_foot_stayed": on_mujoco.stance_foot_stayed,
    }


def _walk_fields(record: StopRecord, phase: float) -> dict:
    """The columns of the walk and the stopping step (pinned walker): the same for a stop's runs."""
    touchdown = record.impacts[-1][1]
    stop_index = int(np.argmax(record.phase == "stop step"))
    walking_speed = record.step_gaits[0].target_speed
    slower = [g for g in record.step_gaits if g.target_speed < walking_speed - SPEED_TOLERANCE]
    standing_plan = record.standing_plan
    check = record.standing_check
    rehearsal = check.rehearsal if check is not None else None
    return dict(
        extra_steps=record.extra_steps,
        slower_steps=len(slower),
        stop_phase=phase if record.extra_steps == 0 else 0.0,
        stopping_duration=record.touchdown_time - record.time[stop_index],
        min_impulse_margin=record.min_impulse_margin,
        touchdown_impulse_T=touchdown.total_impulse[0],
        touchdown_impulse_N=touchdown.total_impulse[1],
        stance_impulse_N=touchdown.stance_impulse[1],
        mismatch_angle=record.leg_mismatch.max_angle,
        mismatch_velocity=record.leg_mismatch.max_velocity,
        capture_offset=record.plan.capture_offset,
        solve_time=record.plan.solve_time,
        standing_plan_found=bool(standing_plan and standing_plan.recoverable),
        standing_plan_solve_time=check.solve_time if check else "",
        standing_rehearsal=rehearsal.outcome if rehearsal else "",
        iterations=record.plan.iterations,
        rejected_solve_time=sum(plan.solve_time for plan in record.rejected_plans),
    )


def _row(result: TerminationResult, speed, phase, stop_at, controller, plant) -> dict:
    """The table row of one run (its ``success`` the library's rule, MuJoCo's walk included)."""
    row = dict.fromkeys(FIELDS, "")
    row.update(
        speed=speed,
        phase=phase,
        stop_at=stop_at,
        controller=controller,
        plant=plant,
        success=result.success,
        outcome=result.outcome,
        time_to_standstill=result.time_to_standstill,
        min_cone_margin=result.min_cone_margin,
        max_slip_mm=1e3 * result.standing.max_slip,
        standing_time=float(result.standing.t[-1]),
    )
    row.update(_walk_fields(result, phase))
    return row


def _read(path: Path) -> list[dict]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def _rate(rows: list[dict]) -> str:
    wins = sum(r["success"] == "True" for r in rows)
    return f"{wins}/{len(rows)} ({100.0 * wins / len(rows):.0f} %)" if rows else "–"


def _median(rows: list[dict], field: str, scale: float = 1.0) -> str:
    values = [float(r[field]) * scale for r in rows if r[field] not in ("", "None")]
    return f"{np.median(values):.3g}" if values else "–"


def _maximum(rows: list[dict], field: str) -> str:
    values = [float(r[field]) for r in rows if r[field] not in ("", "None")]
    return f"{max(values):.3g}" if values else "–"


def _minimum(rows: list[dict], field: str) -> str:
    values = [float(r[field]) for r in rows if r[field] not in ("", "None")]
    return f"{min(values):.3g}" if values else "–"


def write_report(rows: list[dict], path: Path, command: str, workers: int) -> None:
    """terminate.md from the table; a discussion written below the marker is kept."""
    speeds = sorted({float(r["speed"]) for r in rows})
    lines = [
        "# Gait termination: RABBIT walks, is told to stop, and stands",
        "",
        f"Command: `{command}` ({len(rows)} runs from"
        f" {len({(r['speed'], r['phase']) for r in rows})} walks to a stop, on {workers} worker"
        " processes of this 2-core shared machine).",
        "",
        "Each run: the walk starts on the gait's fixed point (right after an impact); the stop"
        " command comes at phase fraction s of the walk's second step; the stopping step is"
        " planned at the command (CasADi + IPOPT over the zero dynamics of its own Bézier"
        " constraints, `gaitstop.termination.stopping_step`) and run by the HZD controller on the"
        " pinned walker, the touchdown by the two-feet impact map; the post-touchdown state is"
        " mapped onto the legs-together model (momentum-consistent) with the walking torques"
        " carried over, and the standing controller runs for at most"
        f" {STANDING_DURATION:g} s (ending once ‖x − x*‖ < 1e-2). `plant` pinned: the walk and"
        " the stopping step on the pinned walker, the standing part on Pinocchio's pinned foot."
        " `plant` mujoco, the whole sequence on MuJoCo: the same walk and stopping step (the"
        " same controllers, the plan made on the pinned walker) on the MuJoCo walker"
        " (`gaitstop.termination.mujoco_stop`: two sphere feet, Coulomb friction, the touchdown by"
        " MuJoCo's contact; from it the legs share the standing torques alike, held over a"
        " 10 ms window), then the standing part on MuJoCo's standing plant (sphere foot, notes"
        " §8) from the MuJoCo walker's state mapped onto the legs-together model.",
        " At the stop command the standing recovery is checked too, from the simulated"
        " stopping step's hand-over (`gaitstop.termination.standing_check`): the oracle's"
        " collocation (every joint above the ground, inside the MPC's own tightened cone by its"
        " barrier band) or, where it finds no plan, the MPC rehearsed from the straight line on"
        " the standing model; a stop is taken only when one of them stands up, else it is put"
        " off by a step. `mpc` starts from the oracle's plan when there is one, `mpc, straight"
        " start` (pinned only) from the straight line to x* as in the sweeps; the switching"
        " controller is the thesis's, unchanged. A walker still too fast to stop at the start"
        " of a step heads for a gait 0.2 m/s slower over one blended step, each step checked in"
        " the cone one step ahead (`gaitstop.termination.slowing`).",
        "",
        "Success: upright at the end (‖x − x*‖ < 1e-2), the GRF strictly inside the cone at"
        " every instant (walking, stopping step, standing) and at every impact (impulse inside"
        " the cone, no rebound; at the walking impacts the old stance foot lifts), and on MuJoCo"
        " a slip under 1 mm in the walk, at the stopping touchdown and in the standing part."
        " Cone margins: signed distance of the GRF to the boundary of the cone truncated at"
        " F_max = 700 N (N); impulse margins the same for the impulses"
        " (N s, no F_max): at the stopping touchdown the smaller of the total impulse's (the"
        " legs-together contact) and the landing foot's. Time to standstill: from the stop"
        " command t_c to ‖x − x*‖ < 1e-2 for good. Leg mismatch: stance joint minus its swing"
        " mirror at t_g⁻ (before the touchdown).",
        "",
        "## Success rate (goal: ≥ 90 %)",
        "",
        "| controller | plant | " + " | ".join(f"{s:g} m/s" for s in speeds) + " | all |",
        "|---|---|" + "---:|" * (len(speeds) + 1),
    ]
    for controller in (*CONTROLLERS, STRAIGHT_START):
        for plant in PLANTS:
            subset = [r for r in rows if r["controller"] == controller and r["plant"] == plant]
            if not subset:
                continue
            cells = [_rate([r for r in subset if float(r["speed"]) == s]) for s in speeds]
            lines.append(
                f"| {controller} | {plant} | " + " | ".join(cells) + f" | {_rate(subset)} |"
            )
    lines += [
        "",
        "## Per run (pinned; the whole sequence on MuJoCo in the last columns)",
        "",
        "| speed m/s | s | extra steps (slower gait) | stop from s | stopping step s | ξ cm |"
        " solve s (rejected) | standing plan s | max \\|Δq\\| rad | max \\|Δq̇\\| rad/s |"
        " impulse (F_T, F_N) N s |"
        " stance share F_N N s | mpc | mpc t_stand s | mpc min margin N | switching |"
        " switching min margin N | MuJoCo walk slip mm | MuJoCo landing slip mm (max \\|F_T/F_N\\|)"
        " | MuJoCo feet apart mm | mpc MuJoCo (slip mm) | switching MuJoCo (slip mm) |",
        "|" + "---:|" * 22,
    ]
    keyed = {(r["speed"], r["phase"], r["controller"], r["plant"]): r for r in rows}
    for speed, phase in sorted(
        {(r["speed"], r["phase"]) for r in rows}, key=lambda k: tuple(map(float, k))
    ):
        mpc = keyed.get((speed, phase, "mpc", "pinned"), {})
        switching = keyed.get((speed, phase, "switching", "pinned"), {})
        mpc_mujoco = keyed.get((speed, phase, "mpc", "mujoco"), {})
        switching_mujoco = keyed.get((speed, phase, "switching", "mujoco"), {})
        base = mpc or switching or mpc_mujoco or switching_mujoco
        if base.get("error"):
            lines.append(f"| {speed} | {phase} | {base['outcome']}: {base['error']} |" + " |" * 20)
            continue

        def verdict(row):
            if not row:
                return "–"
            return "✓" if row["success"] == "True" else row["outcome"]

        def mujoco(row):
            if not row:
                return "–"
            slip = f" ({float(row['max_slip_mm']):.2f})" if row["max_slip_mm"] else ""
            return ("✓" if row["success"] == "True" else row["outcome"]) + slip

        def standing_plan(row):
            if row.get("standing_plan_solve_time", "") in ("", "None"):
                return "–"
            found = "" if row["standing_plan_found"] == "True" else " (none)"
            rehearsal = row.get("standing_rehearsal", "")
            if rehearsal:
                found = f" (none; rehearsed: {'✓' if rehearsal == 'converged' else rehearsal})"
            return f"{float(row['standing_plan_solve_time']):.2g}{found}"

        def number(row, field, scale=1.0, digits=3):
            value = row.get(field, "")
            return f"{float(value) * scale:.{digits}g}" if value not in ("", "None") else "–"

        lines.append(
            f"| {float(speed):g} | {float(phase):.2f} | {base['extra_steps']}"
            f" ({base['slower_steps']}) |"
            f" {number(base, 'stop_phase', digits=2)} | {number(base, 'stopping_duration')} |"
            f" {number(base, 'capture_offset', 100.0, 2)} |"
            f" {number(base, 'solve_time', digits=2)}"
            f" ({number(base, 'rejected_solve_time', digits=2)}) |"
            f" {standing_plan(base)} |"
            f" {number(base, 'mismatch_angle', digits=2)} | {number(base, 'mismatch_velocity')} |"
            f" ({number(base, 'touchdown_impulse_T')}, {number(base, 'touchdown_impulse_N')}) |"
            f" {number(base, 'stance_impulse_N')} | {verdict(mpc)} |"
            f" {number(mpc, 'time_to_standstill')} | {number(mpc, 'min_cone_margin')} |"
            f" {verdict(switching)} | {number(switching, 'min_cone_margin')} |"
            f" {number(mpc_mujoco, 'mujoco_walk_slip_mm', digits=2)} |"
            f" {number(mpc_mujoco, 'mujoco_landing_slip_mm', digits=2)}"
            f" ({number(mpc_mujoco, 'mujoco_landing_ratio', digits=2)}) |"
            f" {number(mpc_mujoco, 'mujoco_feet_apart_mm', digits=2)} |"
            f" {mujoco(mpc_mujoco)} | {mujoco(switching_mujoco)} |"
        )
    pinned = [r for r in rows if r["plant"] == "pinned" and r["controller"] == "mpc"]
    lines += [
        "",
        "## Figures",
        "",
        f"- Stopping-NLP solve time (accepted plans): median {_median(pinned, 'solve_time')} s,"
        f" max {_maximum(pinned, 'solve_time')} s; a rejected (too-late) attempt adds the time"
        " in brackets above.",
        f"- Standing plan at the stop command: found for"
        f" {sum(r['standing_plan_found'] == 'True' for r in pinned)}/{len(pinned)} stops, solve"
        f" time median {_median(pinned, 'standing_plan_solve_time')} s, max"
        f" {_maximum(pinned, 'standing_plan_solve_time')} s (with the MPC's rehearsal from the"
        " straight line where the oracle found none:"
        f" {sum(bool(r.get('standing_rehearsal')) for r in pinned)} stops, standing up on"
        f" {sum(r.get('standing_rehearsal') == 'converged' for r in pinned)}; on the pinned"
        " plant a rehearsed stop's `mpc` run is its rehearsal).",
        f"- Leg mismatch at t_g⁻: max |Δq| ≤ {_maximum(pinned, 'mismatch_angle')} rad;"
        f" max |Δq̇| median {_median(pinned, 'mismatch_velocity')} rad/s.",
        f"- Time to standstill (MPC, pinned, successes): median"
        f" {_median([r for r in pinned if r['success'] == 'True'], 'time_to_standstill')} s.",
        f"- Minimum cone margin (MPC, pinned): {_minimum(pinned, 'min_cone_margin')} N;"
        f" minimum impulse margin {_minimum(pinned, 'min_impulse_margin')} N s.",
    ]
    lines += [
        "",
        "## Outcomes",
        "",
        "| controller | plant | outcome | runs |",
        "|---|---|---|---:|",
    ]
    for controller in (*CONTROLLERS, STRAIGHT_START):
        for plant in PLANTS:
            subset = [r for r in rows if r["controller"] == controller and r["plant"] == plant]
            for outcome in sorted({r["outcome"] for r in subset}):
                count = sum(r["outcome"] == outcome for r in subset)
                lines.append(f"| {controller} | {plant} | {outcome} | {count} |")
    write_keeping_discussion(path, "\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.4, 0.6, 0.8, 0.9])
    parser.add_argument("--phases", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--report-only", action="store_true", help="rewrite the .md from the CSV")
    arguments = parser.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    table = RESULTS / "terminate.csv"
    command = "python scripts/terminate_study.py " + " ".join(
        [f"--speeds {' '.join(f'{s:g}' for s in arguments.speeds)}"]
        + [f"--phases {arguments.phases}", f"--workers {arguments.workers}"]
    )
    if not arguments.report_only:
        phases = (np.arange(arguments.phases) + 0.5) / arguments.phases
        cases = [
            (speed, round(float(phase), 3), stop_time(speed, phase))
            for speed in arguments.speeds
            for phase in phases
        ]
        with ProcessPoolExecutor(arguments.workers) as pool, table.open("w", newline="") as out:
            writer = csv.DictWriter(out, FIELDS)
            writer.writeheader()
            for rows in pool.map(run_case, cases):
                for row in rows:
                    writer.writerow(row)
                    print(
                        f"{row['speed']} {row['phase']} {row['controller']} {row['plant']}:"
                        f" {row['outcome']} ({float(row['wall_time']):.1f} s)",
                        flush=True,
                    )
                out.flush()
    write_report(_read(table), RESULTS / "terminate.md", command, arguments.workers)


if __name__ == "__main__":
    main()
