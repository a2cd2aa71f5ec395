"""``gaitstop reproduce``: run every scripted experiment and collect one report.

The experiments are gaitstop's scripts (the checkout's ``scripts/``, shipped
in the wheel as package data; one per thesis figure or table). This runs
them, showing progress, with ``$GAITSTOP_RESULTS`` pointing at the
report's directory (so the committed ``scripts/results/`` stay as they are;
``{out}`` in a script's arguments is that directory too),
and joins their Markdown into ``report.md`` beside their figures. ``jobs``
experiments run at once, each started only after the experiments whose
results it reads (:attr:`Experiment.needs`) have finished.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from gaitstop.errors import GaitstopError, SettingError
from gaitstop.model.catalogue import data_directory
from gaitstop.numbers import is_whole
from gaitstop.studies.results import RESULTS_VARIABLE

SCRIPTS = data_directory("scripts")


@dataclass(frozen=True)
class Experiment:
    """One scripted experiment and the committed result it writes.

    Attributes
    ----------
    title : str
        The report's heading for it.
    script : str
        File name in ``scripts/``.
    arguments : tuple of str
        The arguments of the committed result's command (its "Command:" line).
    result : str
        The Markdown file it writes in the results directory.
    quick : tuple of str or None
        Arguments of a short version (``--quick``); None runs ``arguments``.
    needs : tuple of str
        Names of the experiments whose results it reads (run first).
    """

    title: str
    script: str
    arguments: tuple[str, ...]
    result: str
    quick: tuple[str, ...] | None = None
    needs: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The result's name without ``.md`` (what ``--only`` selects)."""
        return self.result.removesuffix(".md")


GRADED_SWEEP = ("--controllers", "mpc,balancing,switching,mpc-graded")
"""The sweep's controllers with the self-graded MPC beside today's MPC."""


def _sweep(
    robot: str, states: int, robust_states: int, *quick: str, more: tuple[str, ...] = ()
) -> Experiment:
    """A robot's staged sweep (``more``: arguments beyond its size); its quick form runs one
    state's nominal and oracle stages (``quick``: more arguments of it)."""
    return Experiment(
        f"Recovery sweep ({robot}, {states} states per level)",
        "sweep_study.py",
        ("--robot", robot, "--states", str(states), "--robust-states", str(robust_states), *more),
        f"sweep_{robot}.md",
        (
            *("--robot", robot, "--states", "1", "--levels", "0.25", "--robust-states", "1"),
            *("--stages", "nominal,oracle", "--workers", "1", *quick),
        ),
    )


EXPERIMENTS = (
    Experiment(
        "Thesis Fig. 3.3: blocked regions",
        "fig3_3_blocked_regions.py",
        ("--points", "41", "--speed", "8.0"),
        "fig3_3.md",
        ("--points", "21"),
    ),
    Experiment(
        "Thesis §3.5: LARC", "larc_rank.py", ("--states", "200"), "larc.md", ("--states", "20")
    ),
    Experiment("Thesis Lemma 4: ψ", "lemma4_psi.py", (), "lemma4.md", ("--starts", "2")),
    Experiment(
        "Thesis §5.4: scenario convergence",
        "scenario_convergence.py",
        (),
        "scenarios.md",
        ("--duration", "0.1"),
    ),
    Experiment(
        "Thesis Fig. 5.8: GRF with and without switching",
        "fig5_8_grf_with_and_without_switching.py",
        ("--duration", "3.0"),
        "fig5_8.md",
        ("--duration", "1"),
    ),
    Experiment(
        "Thesis §5.4 and Table 5.1: compute cost",
        "bench_stabilize.py",
        ("--duration", "10", "--repeats", "5", "--ddp-horizon", "800"),
        "bench_stabilize.md",
        ("--duration", "2", "--repeats", "1", "--ddp-horizon", "100"),
    ),
    Experiment(
        "Thesis §4.4, Figs. 4.3-4.5: constrained DDP",
        "bench_ddp.py",
        ("--repeats", "1", "--starts", "20"),
        "bench_ddp.md",
        ("--repeats", "1", "--starts", "1", "--problems", "pendulum", "--peers", "ipopt"),
    ),
    Experiment(
        "Thesis §4.4: the compiled iLQR against the Python DDP and peers",
        "bench_ddp_compiled.py",
        ("--repeats", "5"),
        "bench_ddp_compiled.md",
        ("--repeats", "1", "--problems", "pendulum", "--horizon", "60", "--peers", "none"),
    ),
    # the longest quick runs start early, so that two jobs finish together
    Experiment(
        "RABBIT's walking gaits (HZD, Poincaré check)",
        "optimise_gaits.py",
        ("--speeds", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8", "0.9"),
        "gaits.md",
        ("--speeds", "0.6", "--gaits", "{out}/gaits"),
    ),
    Experiment(
        "Walking in MuJoCo",
        "walking_mujoco_study.py",
        ("--steps", "10"),
        "walking_mujoco.md",
        ("--steps", "2"),
    ),
    Experiment(
        "Walk, stop, stand (gait termination)",
        "terminate_study.py",
        ("--speeds", "0.4", "0.6", "0.8", "0.9", "--phases", "10", "--workers", "2"),
        "terminate.md",
        ("--speeds", "0.4", "--phases", "1", "--workers", "1"),
    ),
    _sweep("rabbit", 40, 12, more=GRADED_SWEEP),
    Experiment(
        "The oracle again on the states the sweep's oracle missed",
        "oracle_strength.py",
        ("--robot", "rabbit", "--per-level", "8", "--workers", "2"),
        "oracle_strength_rabbit.md",
        ("--robot", "rabbit", "--per-level", "1", "--workers", "1"),
        needs=("sweep_rabbit",),
    ),
    Experiment(
        "The recovery library: the MPC from its nearest plan on unseen states",
        "library_study.py",
        ("--library-states", "40", "--states", "30", "--workers", "2"),
        "library_rabbit.md",
        ("--library-states", "1", "--states", "1", "--workers", "1", "--levels", "0.25"),
        needs=("sweep_rabbit",),
    ),
    Experiment(
        "The MPC's control step, planner inline and beside the loop",
        "bench_async.py",
        ("--states", "8", "--duration", "5"),
        "bench_async.md",
        ("--states", "1", "--duration", "1"),
    ),
    Experiment(
        "Planner routes on the MPC's OCP: constraints kept at the nodes, replan time",
        "planner_routes.py",
        ("--per-level", "4", "--repeats", "3"),
        "planner_routes.md",
        ("--per-level", "1", "--repeats", "1"),
    ),
    _sweep("acrobot", 20, 4, more=GRADED_SWEEP),
    # the quick form without the MPC: its first build at n = 4 alone takes ~2 min (issue 22's
    # cold-build goal); the full one without the slice and torque stages (the oracle's ~100 s a
    # chain4 state leaves them no time)
    _sweep(
        "chain4",
        10,
        4,
        "--controllers",
        "balancing,switching",
        more=("--stages", "nominal,oracle,robustness,mujoco,knife-edge", *GRADED_SWEEP),
    ),
    *(
        Experiment(
            f"Sensor noise with and without the state estimator ({robot})",
            "estimator_study.py",
            ("--robot", robot, "--states", "12", "--workers", "2"),
            f"estimator_{robot}.md",
            ("--robot", robot, "--states", "1", "--workers", "1"),
            needs=(f"sweep_{robot}",),
        )
        for robot in ("rabbit", "acrobot")
    ),
    Experiment(
        "The oracle again on the acrobot's states the sweep's oracle missed",
        "oracle_strength.py",
        ("--robot", "acrobot", "--per-level", "8", "--workers", "2"),
        "oracle_strength_acrobot.md",
        ("--robot", "acrobot", "--per-level", "1", "--workers", "1"),
        needs=("sweep_acrobot",),
    ),
    Experiment(
        "Sweep throughput on Dask",
        "bench_sweep.py",
        ("--states", "8", "--repeats", "3"),
        "bench_sweep.md",
        ("--states", "1", "--repeats", "1"),
    ),
    Experiment(
        "K_D activation times, Python and compiled",
        "bench_kd.py",
        ("--states", "10", "--levels", "0.25,0.5,1", "--duration", "2.0"),
        "bench_kd.md",
        ("--states", "2", "--levels", "0.5", "--duration", "1"),
    ),
    Experiment(
        "Every legged robot of example-robot-data",
        "robots_study.py",
        ("--workers", "2"),
        "robots.md",
        ("--robots", "bolt", "--workers", "1", "--push-levels", "0.1"),
    ),
    Experiment(
        "The terminal LQR: what its stage cost prices",
        "terminal_cost_study.py",
        ("--rabbit-states", "10"),
        "terminal_cost.md",
        ("--rabbit-states", "0", "--robots", "double_pendulum"),
    ),
    Experiment(
        "Ground strikes: does a recovered run go through the floor?",
        "ground_strike_check.py",
        ("--controllers", "mpc", "--workers", "1"),
        "ground_strike.md",
        ("--controllers", "mpc", "--workers", "1", "--limit", "1"),
    ),
    Experiment(
        "What bounds the MPC's basin: its misses, one limitation lifted at a time",
        "basin_bounds.py",
        ("--workers", "2", "--limit", "6"),
        "basin_bounds_rabbit.md",
        ("--workers", "1", "--limit", "1"),
        needs=("sweep_rabbit", "oracle_strength_rabbit"),
    ),
    Experiment(
        "MPC planner variants on the whole basin, each state with nudged twins",
        "planner_variants.py",
        ("--workers", "2", "--nudges", "2"),
        "planner_variants_rabbit.md",
        ("--workers", "1", "--nudges", "0", "--limit", "1"),
        needs=("sweep_rabbit", "oracle_strength_rabbit"),
    ),
    Experiment(
        "The MPC's uncertainty margins: the basin they cost, the robustness they buy",
        "margin_study.py",
        ("--workers", "2"),
        "margins_rabbit.md",
        ("--workers", "1", "--limit", "1"),
        needs=("sweep_rabbit",),
    ),
    Experiment(
        "The MPC's plan against its own cone: as used, converged, and the GRF the run keeps",
        "plan_consistency_study.py",
        ("--workers", "2"),
        "plan_consistency_rabbit.md",
        ("--workers", "1", "--limit", "1"),
        needs=("sweep_rabbit",),
    ),
    Experiment(
        "When the self-graded MPC leaves the robust level: the falls its plans predict",
        "fall_evidence_study.py",
        ("--workers", "2"),
        "fall_evidence_rabbit.md",
        ("--workers", "1", "--limit", "1"),
    ),
    Experiment(
        "The cone barrier's stiffness and shape against the basin: chain4 and the acrobot",
        "barrier_study.py",
        ("--workers", "2"),
        "barrier_study.md",
        ("--workers", "1", "--limit", "1"),
    ),
    Experiment(
        "RABBIT's stop table: build, size, lookup time, the stops it answers",
        "stop_table_study.py",
        ("--workers", "2", "--points", "20", "--commands", "10", "--speeds", "0.4", "0.6", "0.8"),
        "stop_table_rabbit5.md",
        ("--workers", "1", "--points", "1", "--commands", "1", "--speeds", "0.6"),
    ),
    Experiment(
        "Disturbed walks: pushed while walking, then told to stop",
        "disturbed_walking_study.py",
        ("--impulses", "2", "4", "6", "8", "--phases", "4", "--speed", "0.6", "--workers", "2"),
        "disturbed_walking_rabbit5.md",
        ("--impulses", "2", "--phases", "1", "--speed", "0.6", "--workers", "1"),
    ),
    Experiment(
        "Standing-model call times",
        "bench_model.py",
        ("--blocks", "30", "--calls", "200"),
        "bench_model.md",
        ("--blocks", "10", "--calls", "100"),
    ),
    Experiment(
        "The MPC's goals, measured",
        "mpc_goals.py",
        (),
        "mpc_goals.md",
        needs=("sweep_rabbit", "sweep_acrobot", "sweep_chain4", "bench_stabilize", "bench_kd"),
    ),
)
"""Every experiment whose result is committed in ``scripts/results/``, in the order they start
(each after its :attr:`~Experiment.needs`)."""


def experiment_names() -> list[str]:
    """The names ``--only`` accepts, in running order."""
    return [experiment.name for experiment in EXPERIMENTS]


def reproduce(
    directory: Path, quick: bool = False, only: list[str] | None = None, jobs: int = 1
) -> Path:
    """Run the experiments and write ``directory/report.md``; returns its path.

    Parameters
    ----------
    directory : pathlib.Path
        Where the results, figures and the report go (``$GAITSTOP_RESULTS``).
    quick : bool
        Run each experiment's short version (a smoke check of the pipeline,
        not the committed figures).
    only : list of str, optional
        Names (see :func:`experiment_names`) of the experiments to run; all by default.
        An experiment's needs that are not chosen are read from ``directory`` as they are.
    jobs : int
        Experiments run at once (≥ 1). Above 1 the benchmarks share the machine
        with other experiments, so their timings are not comparable with a
        serial run's.

    Raises
    ------
    SettingError
        ``only`` names an experiment there is not, or ``jobs`` < 1.
    GaitstopError
        The scripts are not there (an installed package without its checkout),
        or some failed: every experiment runs (one whose needs failed is
        marked failed without running), the report marks the failed ones,
        and the error names each with its last line of stderr.
    """
    names = experiment_names()
    unknown = sorted(set(only or ()) - set(names))
    if unknown:
        raise SettingError("only", unknown, f"no experiment named so; choose from {names}")
    if not (is_whole(jobs) and jobs >= 1):
        raise SettingError("jobs", jobs, "a whole number of experiments at once, at least 1")
    if not SCRIPTS.is_dir():
        raise GaitstopError(f"the experiment scripts are not in {SCRIPTS}; run from a checkout")
    chosen = [e for e in EXPERIMENTS if only is None or e.name in only]
    directory = directory.resolve()
    directory.mkdir(parents=True, exist_ok=True)
    environment = {**os.environ, RESULTS_VARIABLE: str(directory)}
    outcomes = _run_all(chosen, directory, quick, jobs, environment)
    sections = ["# gaitstop: the thesis's experiments reproduced", ""]
    failures: list[str] = []
    for experiment in chosen:
        failure = outcomes[experiment.name]
        sections += [f"## {experiment.title}", ""]
        if failure is None:
            sections += [(directory / experiment.result).read_text(), ""]
        else:
            failures.append(f"{experiment.script}: {failure}")
            sections += [f"Failed: `{failure}`", ""]
    report = directory / "report.md"
    report.write_text("\n".join(sections))
    if failures:
        raise GaitstopError(
            f"{len(failures)} of {len(chosen)} experiments failed (report: {report}): "
            + "; ".join(failures)
        )
    return report


def _run_all(
    chosen: list[Experiment], directory: Path, quick: bool, jobs: int, environment: dict
) -> dict[str, str | None]:
    """Run the chosen experiments, ``jobs`` at once, each after its chosen needs.

    Returns each experiment's failure (the last line of its stderr, or the need that
    failed) or None, by name.
    """
    outcomes: dict[str, str | None] = {}
    waiting = list(chosen)
    running: dict[Future, Experiment] = {}
    chosen_names = {experiment.name for experiment in chosen}
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        while waiting or running:
            for experiment in list(waiting):
                needs = [name for name in experiment.needs if name in chosen_names]
                if any(name not in outcomes for name in needs) or len(running) >= jobs:
                    continue
                waiting.remove(experiment)
                failed = [name for name in needs if outcomes[name] is not None]
                position = f"[{chosen.index(experiment) + 1}/{len(chosen)}]"
                if failed:
                    outcomes[experiment.name] = f"needs {', '.join(failed)}, which failed"
                    print(f"{position} {experiment.title}: {outcomes[experiment.name]}", flush=True)
                    continue
                print(f"{position} {experiment.title} ({experiment.script}) ...", flush=True)
                running[pool.submit(_run_one, experiment, directory, quick, environment)] = (
                    experiment
                )
            if not running:
                continue
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                experiment = running.pop(future)
                failure, elapsed = future.result()
                outcomes[experiment.name] = failure
                verdict = (
                    f"FAILED after {elapsed:.0f} s: {failure}"
                    if failure
                    else (f"done in {elapsed:.0f} s")
                )
                print(f"      {experiment.name}: {verdict}", flush=True)
    return outcomes


def _run_one(
    experiment: Experiment, directory: Path, quick: bool, environment: dict
) -> tuple[str | None, float]:
    """Run one experiment's script; returns (its failure or None, wall seconds)."""
    arguments = experiment.quick if quick and experiment.quick is not None else experiment.arguments
    started = time.perf_counter()
    completed = subprocess.run(
        [
            sys.executable,
            str(SCRIPTS / experiment.script),
            *(argument.format(out=directory) for argument in arguments),
        ],
        capture_output=True,
        text=True,
        env=environment,
    )
    elapsed = time.perf_counter() - started
    if completed.returncode == 0:
        return None, elapsed
    return (completed.stderr.strip().splitlines() or ["(no message)"])[-1], elapsed
