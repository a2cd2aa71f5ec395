"""RABBIT's stop table: its build, its size, the lookup's time, and the stops it answers.

Builds the walker's stop table (:func:`gaitstop.termination.stop_table.build_stop_table`:
every built-in gait or the ``--speeds``, ``--points`` times per step, the stopping step and the
standing plan solved at each) on ``--workers`` Dask processes into a scratch
folder (the user's cache is left alone), and measures:

- the build's wall time and the table's size (its pickled file);
- per gait, the tabulated stops that are usable (a stopping step and a
  standing plan from its hand-over) and where in the step they lie;
- the lookup that answers a stop command (:meth:`StopTable.next_stop`),
  timed over 100 000 commands at random times of a step: median and p99.9;
- ``terminate(..., table=...)`` for ``--commands`` stop commands spread over
  the walk's second step of every gait (one at a seeded random time in each
  of as many equal parts) (pinned walker, the
  MPC standing up to 10 s): answered from the table or not (with no usable
  stop in this step or at the next step's first, the walker solves as
  without a table), upright or not, the extra steps, the delay from the
  command to the table's stop, the cone margin over the whole run.

Writes ``stop_table_rabbit5.md`` and ``.csv``.

Usage: python scripts/stop_table_study.py [--workers 2] [--points 20] [--commands 10]
[--speeds 0.4 0.6 0.8] (default: every built-in gait)
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from functools import cache
from pathlib import Path

import numpy as np

import gaitstop
from gaitstop.errors import GaitstopError
from gaitstop.studies.results import results_directory
from gaitstop.sweep import stratified_fractions
from gaitstop.termination.stop_table import StopTable, build_stop_table
from gaitstop.walking import load_gait, load_walker

RESULTS = results_directory(__file__)
WALKER = "rabbit5"
LOOKUPS = 100_000
STANDING_DURATION = 10.0


@cache
def _table(path: str) -> StopTable:
    return StopTable.load(Path(path))


def run_command(job: tuple[str, float, float]) -> dict:
    """One stop command answered from the table, the robot standing with the MPC."""
    path, speed, fraction = job
    duration = load_gait(speed, WALKER).properties["step_duration"]
    stop_at = duration * (1.0 + fraction)
    row = {"speed": speed, "fraction": fraction, "stop_at": round(stop_at, 4)}
    started = time.perf_counter()
    try:
        result = gaitstop.terminate(
            WALKER,
            speed,
            stop_at,
            table=_table(path),
            standing_duration=STANDING_DURATION,
            stop_on_convergence=True,
        )
    except GaitstopError as error:
        row.update(outcome=f"{type(error).__name__}: {error}"[:120], upright=False)
        return row | {"wall_s": round(time.perf_counter() - started, 1)}
    stops = [t for t, kind, _ in result.events if kind == "table stop"]
    row.update(
        outcome=result.outcome,
        upright=bool(result.success),
        from_table=bool(stops),
        extra_steps=result.extra_steps,
        delay_s=round(stops[0] - stop_at, 4) if stops else np.nan,
        min_cone_margin_N=round(float(np.min(result.cone_margin)), 2),
        wall_s=round(time.perf_counter() - started, 1),
    )
    return row


def lookup_times(table: StopTable) -> np.ndarray:
    """Seconds of each of LOOKUPS lookups at random times into random gaits' steps."""
    rng = np.random.default_rng(0)
    speeds = table.speeds()
    longest = max(entry.elapsed for entry in table.entries)
    times = np.empty(LOOKUPS)
    for index in range(LOOKUPS):
        speed, elapsed = speeds[rng.integers(len(speeds))], rng.uniform(0.0, longest)
        started = time.perf_counter()
        table.next_stop(speed, elapsed)
        times[index] = time.perf_counter() - started
    return times


def report(table, build_wall, size, lookups, rows, command, workers) -> str:
    lines = [
        "# RABBIT's stop table (scripts/stop_table_study.py)",
        "",
        f"Command: `{command}`. Built on {workers} Dask processes of a shared 2-core machine.",
        "",
        f"- build: {len(table.entries)} stops ({len(table.speeds())} gaits) in {build_wall:.0f} s"
        " of wall time (issue 24's goal: ≤ 15 min per walker on 2 cores)",
        f"- size: {size / 1e6:.2f} MB as pickled",
        f"- the lookup answering a stop command: median {1e6 * np.median(lookups):.1f} µs,"
        f" p99 {1e6 * np.quantile(lookups, 0.99):.1f} µs,"
        f" p99.9 {1e6 * np.quantile(lookups, 0.999):.1f} µs over {LOOKUPS} lookups"
        " (goal: the first command within 1 ms)",
        "",
        "## Usable stops by gait (a stopping step and a standing plan from its hand-over)",
        "",
        "| gait (m/s) | usable of tabulated | usable times into the step (s) | phase s of those |",
        "|---|---|---|---|",
    ]
    for speed in table.speeds():
        mine = [e for e in table.entries if abs(e.speed - speed) < 1e-9]
        usable = [e for e in mine if e.usable]
        times = ", ".join(f"{e.elapsed:.3f}" for e in usable) or "none"
        phases = ", ".join(f"{e.phase:.2f}" for e in usable) or "none"
        lines.append(f"| {speed:g} | {len(usable)}/{len(mine)} | {times} | {phases} |")
    lines += [
        "",
        "## Stop commands answered from the table (terminate, the MPC standing)",
        "",
        "| gait (m/s) | commands | answered from the table | upright | extra steps (median,"
        " max) | delay to the stop (median, max s) | lowest cone margin (N) |",
        "|---|---|---|---|---|---|---|",
    ]
    for speed in table.speeds():
        mine = [r for r in rows if abs(r["speed"] - speed) < 1e-9]
        done = [r for r in mine if "extra_steps" in r]
        extra = [r["extra_steps"] for r in done] or [np.nan]
        delay = [r["delay_s"] for r in done if r["from_table"]] or [np.nan]
        tabled = sum(r.get("from_table", False) for r in mine)
        margin = min((r["min_cone_margin_N"] for r in done), default=np.nan)
        lines.append(
            f"| {speed:g} | {len(mine)} | {tabled}/{len(mine)} "
            f"| {sum(r['upright'] for r in mine)}/{len(mine)} "
            f"| {np.median(extra):g}, {max(extra):g} | {np.median(delay):.3f}, {max(delay):.3f} "
            f"| {margin:.1f} |"
        )
    failed = [r for r in rows if not r["upright"]]
    lines += ["", "Not upright: " + ("none" if not failed else "")]
    lines += [
        f"- {r['speed']:g} m/s at {r['fraction']:.2f} of step 2: {r['outcome']}" for r in failed
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--points", type=int, default=20)
    parser.add_argument("--commands", type=int, default=10)
    parser.add_argument(
        "--speeds", type=float, nargs="+", default=None, help="default: every built-in gait"
    )
    arguments = parser.parse_args()
    walker = load_walker(WALKER)
    with tempfile.TemporaryDirectory() as scratch:
        started = time.perf_counter()
        table = build_stop_table(
            walker, arguments.speeds, points=arguments.points, workers=arguments.workers
        )
        build_wall = time.perf_counter() - started
        path = table.save(Path(scratch) / "stop_table.pkl")
        size = path.stat().st_size
        lookups = lookup_times(table)
        fractions = stratified_fractions(arguments.commands, seed=1)
        jobs = [(str(path), s, float(f)) for s in table.speeds() for f in fractions]
        with ProcessPoolExecutor(arguments.workers) as pool:
            rows = list(pool.map(run_command, jobs))
    with open(RESULTS / f"stop_table_{WALKER}.csv", "w", newline="") as stream:
        fields = sorted({key for row in rows for key in row})
        writer = csv.DictWriter(stream, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    command = (
        f"python scripts/stop_table_study.py --workers {arguments.workers}"
        f" --points {arguments.points} --commands {arguments.commands}"
    )
    if arguments.speeds:
        command += " --speeds " + " ".join(f"{speed:g}" for speed in arguments.speeds)
    text = report(table, build_wall, size, lookups, rows, command, arguments.workers)
    (RESULTS / f"stop_table_{WALKER}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
