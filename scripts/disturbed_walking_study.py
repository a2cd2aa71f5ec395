"""Disturbed walks: RABBIT pushed on the hip while walking, then told to stop.

For each push (``--impulses`` N s, forward and backward, a force pulse of
:data:`PUSH_DURATION` s on the hip, :class:`gaitstop.walking.WalkingPush`) at
``--phases`` seeded random times in the walk's second step of the
``--speed`` gait (pinned walker):

- **walking on**: the walker keeps walking without a stop for
  :data:`STEPS_AFTER` steps after the push (the HZD controller, each step's
  constraints started at its own post-impact state, as ``terminate`` walks):
  it survives when no step fails and its GRF stays strictly inside the cone at
  every sample and every impact's impulse is admissible;
- **stop**: the same walk told to stop :data:`COMMAND_DELAY` steps after the
  push's step begins (``terminate(..., push=...)``; the stopping step and the
  standing plan are solved at the command, the MPC stands up to 10 s):
  success is ``TerminationResult.success`` (upright, every instant and impact
  in the cone).

The goal (issue 24): ≥ 90 % upright for pushes up to the size the walker itself
survives without a stop. Writes ``disturbed_walking_rabbit5.md`` and ``.csv``.

Usage: python scripts/disturbed_walking_study.py [--impulses 2 4 6 8] [--phases 4]
[--speed 0.6] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import time
from concurrent.futures import ProcessPoolExecutor
from functools import cache

import numpy as np

import gaitstop
from gaitstop.errors import GaitstopError
from gaitstop.studies.results import results_directory
from gaitstop.sweep import stratified_fractions
from gaitstop.walking import HZDController, ImpactMap, WalkingPush, load_walker, simulate_step
from gaitstop.walking.hzd.gait_family import gait_at

RESULTS = results_directory(__file__)
WALKER = "rabbit5"
PUSH_DURATION = 0.1
STEPS_AFTER = 6
COMMAND_DELAY = 2.5
"""Steps from the start of the pushed step (the second) to the stop command."""
STANDING_DURATION = 10.0


@cache
def _walker():
    return load_walker(WALKER)


def push_of(speed: float, impulse: float, fraction: float) -> tuple[WalkingPush, float]:
    """The push at ``fraction`` of the second step, and the step's duration."""
    duration = gait_at(_walker(), speed).properties["step_duration"]
    return WalkingPush(duration * (1.0 + fraction), impulse, PUSH_DURATION), duration


def walks_on(speed: float, push: WalkingPush, steps: int) -> tuple[bool, str, float]:
    """Whether the walker walks ``steps`` steps past the push's: (survived, why not, margin N)."""
    walker = _walker()
    gait = gait_at(walker, speed)
    impact_map, mu = ImpactMap(walker), walker.friction_cone.mu
    x, start, margin = gait.fixed_point.copy(), 0.0, np.inf
    total = int(np.ceil(push.end / gait.properties["step_duration"])) + steps
    for _ in range(total):
        controller = HZDController(walker, gait.constraints.started_at(x), gait.gains)
        try:
            step = simulate_step(controller, x, impact_map=impact_map, push=push, start=start)
        except GaitstopError as error:
            return False, f"step failed: {error}"[:80], margin
        forces = np.array(
            [
                walker.grf(state, torque, step.hip_force(index))
                for index, (state, torque) in enumerate(zip(step.states, step.torques))
            ]
        )
        margin = min(margin, float(np.min(mu * forces[:, 1] - np.abs(forces[:, 0]))))
        if margin <= 0.0:
            return False, "left the cone", margin
        if not step.impact.is_admissible(mu):
            return False, "impact outside the cone", margin
        start += step.duration
        x = step.impact.state
    return True, "", margin


def run_case(job: tuple[float, float, float]) -> dict:
    """One push: walking on without a stop, and the stop command after it."""
    speed, impulse, fraction = job
    push, duration = push_of(speed, impulse, fraction)
    survived, why, margin = walks_on(speed, push, STEPS_AFTER)
    row = {
        "speed": speed,
        "impulse_Ns": impulse,
        "fraction": round(fraction, 4),
        "push_at_s": round(push.time, 4),
        "walks_on": survived,
        "walk_failure": why,
        "walk_margin_N": round(margin, 2),
    }
    stop_at = duration * (1.0 + COMMAND_DELAY)
    started = time.perf_counter()
    try:
        result = gaitstop.terminate(
            WALKER,
            speed,
            stop_at,
            push=push,
            standing_duration=STANDING_DURATION,
            stop_on_convergence=True,
        )
        row.update(
            outcome=result.outcome,
            upright=bool(result.success),
            extra_steps=result.extra_steps,
            min_cone_margin_N=round(float(result.min_cone_margin), 2),
        )
    except GaitstopError as error:
        row.update(outcome=f"{type(error).__name__}: {error}"[:100], upright=False)
    return row | {"wall_s": round(time.perf_counter() - started, 1)}


def _share(rows: list[dict], key: str) -> str:
    hits = sum(bool(r[key]) for r in rows)
    return f"{hits}/{len(rows)}"


def report(rows: list[dict], command: str, wall: float, speed: float) -> str:
    """The Markdown report."""
    sizes = sorted({abs(r["impulse_Ns"]) for r in rows})
    lines = [
        "# Disturbed walks: pushed while walking, then told to stop"
        " (scripts/disturbed_walking_study.py)",
        "",
        f"Command: `{command}`; {len(rows)} pushes, {wall:.0f} s wall on a shared 2-core machine.",
        "",
        f"RABBIT (`{WALKER}`) walks its {speed:g} m/s gait on the pinned walker; a horizontal "
        f"force pulse of {PUSH_DURATION:g} s on the hip (impulse in N s; + forward) at a "
        "seeded random time in each equal part of the second step. *Walks on*: with no stop, "
        f"{STEPS_AFTER} more steps without a failed step, the GRF strictly inside the cone "
        "at every sample and every impact admissible. *Upright*: told to stop "
        f"{COMMAND_DELAY:g} steps after the pushed step began (the stop solved at the "
        "command: the stop table's stops lie on the undisturbed orbit), standing with the "
        "MPC; `TerminationResult.success`. See the script's docstring.",
        "",
        "| impulse (N s) | direction | walks on | upright after the stop | extra steps (median) |",
        "|---:|---|---:|---:|---:|",
    ]
    survived_sizes = {}
    for direction, sign in (("forward", 1.0), ("backward", -1.0)):
        for size in sizes:
            mine = [r for r in rows if r["impulse_Ns"] == sign * size]
            extra = [r["extra_steps"] for r in mine if "extra_steps" in r]
            median = f"{np.median(extra):g}" if extra else "–"
            lines.append(
                f"| {size:g} | {direction} | {_share(mine, 'walks_on')} | "
                f"{_share(mine, 'upright')} | {median} |"
            )
        walked = [
            size
            for size in sizes
            if all(r["walks_on"] for r in rows if r["impulse_Ns"] == sign * size)
        ]
        survived_sizes[direction] = max(walked, default=0.0)
    within = [
        r
        for r in rows
        if abs(r["impulse_Ns"]) <= survived_sizes["forward" if r["impulse_Ns"] > 0 else "backward"]
    ]
    upright = sum(r["upright"] for r in within)
    share = upright / len(within) if within else float("nan")
    verdict = "met" if within and share >= 0.9 else f"missed by {100 * (0.9 - share):.0f} points"
    lines += [
        "",
        "Largest push the walker survives at every phase without a stop: "
        f"{survived_sizes['forward']:g} N s forward, {survived_sizes['backward']:g} N s backward.",
        "",
        f"Goal (≥ 90 % upright for pushes up to that size): {upright}/{len(within)} "
        + (f"({100 * share:.0f} %): {verdict}." if within else "(no push survived): not measured."),
        "",
        "Not upright:",
    ]
    failed = [r for r in rows if not r["upright"]]
    lines += [
        f"- {r['impulse_Ns']:g} N s at {r['fraction']:.2f} of step 2: {r['outcome']}"
        for r in failed
    ] or ["- none"]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--impulses", type=float, nargs="+", default=[2.0, 4.0, 6.0, 8.0])
    parser.add_argument("--phases", type=int, default=4)
    parser.add_argument("--speed", type=float, default=0.6)
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args()
    fractions = stratified_fractions(arguments.phases, seed=2)
    jobs = [
        (arguments.speed, sign * size, float(fraction))
        for size in arguments.impulses
        for sign in (1.0, -1.0)
        for fraction in fractions
    ]
    started = time.perf_counter()
    with ProcessPoolExecutor(arguments.workers) as pool:
        rows = []
        for row in pool.map(run_case, jobs):
            rows.append(row)
            print(row, flush=True)
    wall = time.perf_counter() - started
    with open(RESULTS / f"disturbed_walking_{WALKER}.csv", "w", newline="") as stream:
        fields = sorted({key for row in rows for key in row})
        writer = csv.DictWriter(stream, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    command = (
        "python scripts/disturbed_walking_study.py --impulses "
        + " ".join(f"{size:g}" for size in arguments.impulses)
        + f" --phases {arguments.phases} --speed {arguments.speed:g}"
        + f" --workers {arguments.workers}"
    )
    text = report(rows, command, wall, arguments.speed)
    (RESULTS / f"disturbed_walking_{WALKER}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
