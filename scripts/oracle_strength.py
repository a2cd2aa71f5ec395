"""How much stronger is the oracle? Its verdicts again on states the committed sweep missed.

The results folder's ``sweep_<robot>.csv`` (the committed one, or under
``gaitstop reproduce`` the one its sweep just wrote) holds the oracle's verdict on every
nominal post-impact state. This asks today's oracle (default settings) again
about the first ``--per-level`` states of each level that verdict left
without a plan, into ``oracle_strength_<robot>.csv`` (resumable, on Dask),
and writes ``oracle_strength_<robot>.md``: per level, how many now have a
verified plan, how many stay unknown and why, and how the controllers of the
committed sweep did on the states that moved (the rates' denominator grows
by those).

Usage: python scripts/oracle_strength.py [--robot rabbit] [--per-level 8] [--workers 2]
"""

from __future__ import annotations

import argparse
from collections import Counter

from gaitstop.studies.results import results_directory
from gaitstop.sweep import ORACLE, SweepCase, nominal_start, read_table, run_sweep

RESULTS = results_directory(__file__)


def missed_states(rows: list[dict], per_level: int) -> list[tuple[float, int]]:
    """(level, index) of the first ``per_level`` feasible states per level with no plan."""
    missed: dict[float, list[int]] = {}
    for row in rows:
        if (
            row["controller"] == ORACLE
            and nominal_start(row)
            and row["feasibility"] == "feasible"
            and row["success"] != "True"
        ):
            missed.setdefault(float(row["level"]), []).append(int(row["index"]))
    return [
        (level, index) for level in sorted(missed) for index in sorted(missed[level])[:per_level]
    ]


def _reason(note: str) -> str:
    """The outcomes of a verdict's attempts, counted: 'iteration limit ×3, tracking … ×1'."""
    inside = note.partition("(")[2].rpartition(")")[0]
    counts = Counter(part.strip() for part in inside.split(", ") if part.strip())
    return ", ".join(f"{outcome} ×{count}" for outcome, count in counts.most_common())


def extrapolation(committed: list[dict], rows: list[dict], success: set, controllers) -> list[str]:
    """Markdown: each controller's basin rate on the committed and on the extrapolated denominator.

    Per level: the committed oracle's recoverable states R with the
    controller's successes S on them; the U states it left unknown, of which
    the sample found the share f recoverable, with the controller recovering
    the share g of those. Extrapolated: (S + g f U) / (R + f U).
    """
    nominal = [
        r
        for r in committed
        if r["controller"] == ORACLE and nominal_start(r) and r["feasibility"] == "feasible"
    ]
    lines = [
        "What the sample means for the committed basin rates, extrapolated per level (each"
        " level's unknown states assumed like its sample; a handful of states each, so a"
        " rough figure):",
        "",
        "| level (rad/s) | committed: recoverable / unknown | sample: share found | "
        + " | ".join(f"{c}: committed → extrapolated" for c in controllers)
        + " |",
        "|---|---|---|" + "---|" * len(controllers),
    ]
    for level in sorted({float(r["level"]) for r in rows}):
        at = [r for r in nominal if float(r["level"]) == level]
        recoverable = [int(r["index"]) for r in at if r["success"] == "True"]
        unknown = len(at) - len(recoverable)
        sample = [r for r in rows if float(r["level"]) == level]
        new = [int(r["index"]) for r in sample if r["outcome"] == "recoverable"]
        share = len(new) / max(len(sample), 1)
        cells = []
        for c in controllers:
            held = sum((c, level, i) in success for i in recoverable)
            kept = sum((c, level, i) in success for i in new) / max(len(new), 1)
            before = held / max(len(recoverable), 1)
            after = (held + kept * share * unknown) / max(len(recoverable) + share * unknown, 1)
            cells.append(f"{100 * before:.0f}% → {100 * after:.0f}%")
        lines.append(
            f"| {level:g} | {len(recoverable)} / {unknown} | {len(new)}/{len(sample)} | "
            + " | ".join(cells)
            + " |"
        )
    return lines


def write_report(robot: str, committed: list[dict], rows: list[dict], command: str) -> str:
    """The Markdown report of the rerun verdicts against the committed sweep."""
    controllers = sorted(
        {r["controller"] for r in committed if r["controller"] != ORACLE and r["plant"] == "pinned"}
    )
    success = {
        (r["controller"], float(r["level"]), int(r["index"]))
        for r in committed
        if r["success"] == "True" and r["plant"] == "pinned" and nominal_start(r)
    }
    recovered = {(level, index) for controller, level, index in success if controller != ORACLE}
    wall = sum(float(r["wall_s"] or 0.0) for r in rows)
    lines = [
        f"# Oracle strength: {robot}",
        "",
        f"Command: `{command}`; {len(rows)} states, {wall:.0f} s of oracle time in all"
        " (sum of per-state wall times on a shared 2-core machine).",
        "",
        f"The states of `sweep_{robot}.csv` the committed oracle found no plan for (the"
        " first of each level), asked again with today's default `OracleSettings`:"
        " the first search (Hermite–Simpson on 60 intervals graded 6:1, 3 starts, 150"
        " iterations), then, when it finds nothing, the thorough one"
        " (`THOROUGH_SEARCH`: 150 intervals graded 3:1, 4 starts up to 5 s, 300"
        " iterations). In both a plan whose GRF, sampled at the control period, leaves"
        " the cone between the nodes, or whose tracking slips, is solved again 3× and 8×"
        ' the margin inside the cone. "Unknown" is no verified plan: not a proof.',
        "",
        "| level (rad/s) | asked | plan found now (by the thorough search) | still unknown "
        "| proved unrecoverable | recovered by a committed controller "
        f"| {' / '.join(controllers)} on the new plans |",
        "|---|---|---|---|---|---|---|",
    ]
    for level in sorted({float(r["level"]) for r in rows}):
        at = [r for r in rows if float(r["level"]) == level]
        found = [r for r in at if r["outcome"] == "recoverable"]
        proved = [r for r in at if r["outcome"] == "unrecoverable"]
        witnessed = [r for r in at if (level, int(r["index"])) in recovered]
        per_controller = " / ".join(
            f"{sum((c, level, int(r['index'])) in success for r in found)}/{len(found)}"
            for c in controllers
        )
        thorough = sum("thorough" in r["note"] for r in found)
        lines.append(
            f"| {level:g} | {len(at)} | {len(found)} ({thorough}) "
            f"| {len(at) - len(found) - len(proved)} "
            f"| {len(proved)} | {len(witnessed)} | {per_controller} |"
        )
    lines += ["", "Why the rest stay unknown (outcome of each attempt, all states):", ""]
    unknown = Counter()
    for row in rows:
        if row["outcome"] == "unknown":
            unknown.update({_reason(row["note"]): 1})
    lines += [
        f"- {count} state{'s' if count > 1 else ''}: {reason}"
        for reason, count in unknown.most_common()
    ]
    lines += ["", *extrapolation(committed, rows, success, controllers)]
    found = sum(r["outcome"] == "recoverable" for r in rows)
    missed = sum(r["controller"] == ORACLE and r["success"] != "True" for r in committed)
    lines += [
        "",
        f"In all {found} of {len(rows)} asked ({100.0 * found / max(len(rows), 1):.0f}%) now have"
        f" a verified plan; the committed sweep's oracle missed {missed} states in all, so its"
        " rates' denominators are short by about that share of them.",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="rabbit")
    parser.add_argument("--per-level", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args()
    table = RESULTS / f"sweep_{arguments.robot}.csv"
    committed = read_table(table)
    if not committed:
        raise SystemExit(f"no sweep table {table}: run scripts/sweep_study.py first")
    cases = [
        SweepCase(arguments.robot, ORACLE, level, index)
        for level, index in missed_states(committed, arguments.per_level)
    ]
    print(f"{len(cases)} states the committed oracle missed", flush=True)
    rows = run_sweep(
        cases, RESULTS / f"oracle_strength_{arguments.robot}.csv", workers=arguments.workers
    )
    command = (
        f"python scripts/oracle_strength.py --robot {arguments.robot} "
        f"--per-level {arguments.per_level} --workers {arguments.workers}"
    )
    report = RESULTS / f"oracle_strength_{arguments.robot}.md"
    report.write_text(write_report(arguments.robot, committed, rows, command))
    print(f"report: {report}")


if __name__ == "__main__":
    main()
