"""``gaitstop reproduce``: run every scripted experiment and collect one report.

The experiments are gaitstop's scripts (the checkout's ``scripts/``, shipped
in the wheel as package data; one per thesis figure or table). This runs
them in turn, showing progress, with ``$GAITSTOP_RESULTS`` pointing at the
report's directory (so the committed ``scripts/results/`` stay as they are;
``{out}`` in a script's arguments is that directory too),
and joins their Markdown into ``report.md`` beside their figures.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from gaitstop.errors import GaitstopError
from gaitstop.model.catalogue import data_directory

SCRIPTS = data_directory("scripts")
EXPERIMENTS = (
    ("Thesis Fig. 3.3: blocked regions", "fig3_3_blocked_regions.py", [], "fig3_3.md"),
    ("Thesis §3.5: LARC", "larc_rank.py", [], "larc.md"),
    ("Thesis Lemma 4: ψ", "lemma4_psi.py", [], "lemma4.md"),
    ("Thesis §5.4: scenario convergence", "scenario_convergence.py", [], "scenarios.md"),
    (
        "Thesis Fig. 5.8: GRF with and without switching",
        "fig5_8_grf_with_and_without_switching.py",
        [],
        "fig5_8.md",
    ),
    (
        "Thesis §5.4 and Table 5.1: compute cost",
        "bench_stabilize.py",
        ["--repeats", "1", "--ddp-horizon", "200"],
        "bench_stabilize.md",
    ),
    (
        "Thesis §4.4, Figs. 4.3-4.5: constrained DDP",
        "bench_ddp.py",
        ["--repeats", "1"],
        "bench_ddp.md",
    ),
    (
        "Recovery sweep (RABBIT, 12 states per level; the committed one has 60)",
        "sweep_study.py",
        ["--robot", "rabbit", "--states", "12", "--robust-states", "3"],
        "sweep_rabbit.md",
    ),
    ("Sweep throughput on Dask", "bench_sweep.py", ["--repeats", "1"], "bench_sweep.md"),
    ("K_D activation times, Python and compiled", "bench_kd.py", [], "bench_kd.md"),
    ("Every legged robot of example-robot-data", "robots_study.py", [], "robots.md"),
    (
        "RABBIT's walking gaits (HZD, Poincaré check)",
        "optimise_gaits.py",
        ["--gaits", "{out}/gaits"],
        "gaits.md",
    ),
    ("Walk, stop, stand (gait termination)", "terminate_study.py", [], "terminate.md"),
    (
        "Standing-model call times",
        "bench_model.py",
        ["--blocks", "10", "--calls", "100"],
        "bench_model.md",
    ),
)
QUICK_ARGUMENTS = {
    "bench_stabilize.py": ["--duration", "2", "--repeats", "1", "--ddp-horizon", "100"],
    "bench_ddp.py": ["--repeats", "1", "--problems", "pendulum"],
    "fig5_8_grf_with_and_without_switching.py": ["--duration", "1"],
    "fig3_3_blocked_regions.py": ["--points", "21"],
    "larc_rank.py": ["--states", "20"],
    "sweep_study.py": [
        "--robot",
        "rabbit",
        "--states",
        "2",
        "--levels",
        "0.25,1",
        "--robust-states",
        "1",
        "--stages",
        "nominal,oracle,robustness,mujoco",
    ],
    "bench_sweep.py": ["--states", "2", "--repeats", "1"],
    "bench_kd.py": ["--states", "2", "--levels", "0.5", "--duration", "1"],
    "robots_study.py": ["--robots", "bolt,double_pendulum"],
    "optimise_gaits.py": ["--speeds", "0.6", "--gaits", "{out}/gaits"],
    "terminate_study.py": ["--speeds", "0.4", "--phases", "1", "--workers", "1"],
}


def reproduce(directory: Path, quick: bool = False) -> Path:
    """Run the experiments and write ``directory/report.md``; returns its path.

    Raises
    ------
    GaitstopError
        The scripts are not there (an installed package without its checkout),
        or one of them failed.
    """
    if not SCRIPTS.is_dir():
        raise GaitstopError(f"the experiment scripts are not in {SCRIPTS}; run from a checkout")
    directory = directory.resolve()
    directory.mkdir(parents=True, exist_ok=True)
    environment = {**os.environ, "GAITSTOP_RESULTS": str(directory)}
    sections = ["# gaitstop: the thesis's experiments reproduced", ""]
    for index, (title, script, arguments, result) in enumerate(EXPERIMENTS, start=1):
        if quick:
            arguments = QUICK_ARGUMENTS.get(script, arguments)
        print(f"[{index}/{len(EXPERIMENTS)}] {title} ({script}) ...", flush=True)
        started = time.perf_counter()
        completed = subprocess.run(
            [sys.executable, str(SCRIPTS / script), *(a.format(out=directory) for a in arguments)],
            capture_output=True,
            text=True,
            env=environment,
        )
        elapsed = time.perf_counter() - started
        if completed.returncode != 0:
            raise GaitstopError(f"{script} failed: {completed.stderr.strip().splitlines()[-1:]}")
        print(f"      done in {elapsed:.0f} s", flush=True)
        sections += [f"## {title}", "", (directory / result).read_text(), ""]
    report = directory / "report.md"
    report.write_text("\n".join(sections))
    return report
