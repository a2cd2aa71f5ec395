"""Where the scripted experiments write their results: one rule for every script.

A script writes beside itself, in ``scripts/results/`` (the committed
results), unless ``$GAITSTOP_RESULTS`` names another directory;
``gaitstop reproduce`` sets it, so a rerun never overwrites what is committed.
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

RESULTS_VARIABLE = "GAITSTOP_RESULTS"
"""The environment variable that moves every script's results elsewhere."""


def results_directory(script: str | Path) -> Path:
    """The directory ``script``'s results go to (created if missing).

    Parameters
    ----------
    script : str or pathlib.Path
        The script's own path (its ``__file__``).

    Returns
    -------
    pathlib.Path
        ``$GAITSTOP_RESULTS`` if set, else ``results/`` beside the script.
    """
    directory = Path(os.environ.get(RESULTS_VARIABLE, Path(script).resolve().parent / "results"))
    directory.mkdir(parents=True, exist_ok=True)
    return directory


DISCUSSION = "<!-- discussion: kept when the report is rewritten -->"
"""The line of a results file below which its discussion, written by hand, is kept."""


def write_keeping_discussion(path: Path, report: str) -> Path:
    """Write ``report`` to ``path``, keeping the discussion below :data:`DISCUSSION` of the
    file it replaces (a rerun rewrites the figures, not what was said of them).

    Parameters
    ----------
    path : pathlib.Path
    report : str
        The generated report (without the marker).

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    discussion = ""
    if path.exists() and DISCUSSION in path.read_text():
        discussion = path.read_text().split(DISCUSSION, 1)[1]
    path.write_text(report.rstrip("\n") + "\n\n" + DISCUSSION + discussion.rstrip("\n") + "\n")
    return path


def write_rows(path: Path, rows: list[dict]) -> Path:
    """A study's rows as a CSV table (the first row's keys its columns), and its path."""
    with open(path, "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def study_parser(doc: str) -> argparse.ArgumentParser:
    """A study's command line: its docstring's first line, ``--workers`` (2) and ``--limit``
    (a quick subset of its states; all by default)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--limit", type=int, default=None)
    return parser


def study_command(script: str, arguments: argparse.Namespace) -> str:
    """The command a study's report names: ``python scripts/<script> --workers W`` and its
    ``--limit`` when given (``script`` the study's ``__file__`` or file name)."""
    command = f"python scripts/{Path(script).name} --workers {arguments.workers}"
    return command + (f" --limit {arguments.limit}" if arguments.limit else "")


def write_study(
    script: str | Path,
    arguments: argparse.Namespace,
    stem: str,
    rows: list[dict],
    report: Callable[[str], str],
) -> Path:
    """A study's results: its rows as ``<stem>.csv`` and ``report(command)`` as ``<stem>.md``
    (its discussion kept), in the script's results directory; prints and returns the report's
    path. ``command`` is :func:`study_command`'s."""
    directory = results_directory(script)
    write_rows(directory / f"{stem}.csv", rows)
    path = write_keeping_discussion(
        directory / f"{stem}.md", report(study_command(script, arguments))
    )
    print(f"report: {path}")
    return path


def run_cases(
    run_case: Callable, cases: Sequence, workers: int, chunksize: int = 4
) -> tuple[list, float]:
    """Every case through ``run_case`` in ``workers`` processes, in order: (rows, wall s)."""
    started = time.perf_counter()
    with ProcessPoolExecutor(workers) as pool:
        rows = list(pool.map(run_case, cases, chunksize=chunksize))
    return rows, time.perf_counter() - started
