"""The MPC's uncertainty margins: the basin they cost against the robustness they buy.

The MPC plans, and its safety filter holds, a cone tightened for the model's
uncertainty (``MPCSettings.mass_uncertainty``, ``friction_uncertainty``;
:func:`gaitstop.control.margins.uncertainty_margins`): by default ±10 % mass
and inertia and an error of 0.05 in μ, which on RABBIT (μ 0.3) plans with
μ_c 0.23 and F_N at least 33 N. The oracle, the basin's denominator, plans in
the true cone with 5 N of margin. This runs the MPC with each margin setting
of :data:`VARIANTS`, and the graded MPCs (:mod:`gaitstop.control.graded_mpc`):
``mpc-oracle``, the robust level when the oracle finds a plan inside its cone
at reset, else the light one; ``mpc-graded``, the robust level until its plan
shows a fall that the light level's plan, computed beside it, avoids), on

- the basin: every nominal post-impact state the committed sweep's oracle
  found a plan for (``sweep_rabbit.csv``), pinned foot, zero initial torque;
- the robustness states of that sweep (the first 12 oracle-recoverable states
  of its two lowest levels) under the perturbations of :data:`PERTURBED`
  (the plant's μ 0.25, ±10 % mass and inertia), each counted against the
  variant's own nominal successes ("kept"), as the sweep counts it.

10 s simulated per run or until convergence. Writes ``margins_rabbit.md`` and
``.csv``.

Usage: python scripts/margin_study.py [--workers 2] [--limit N] [--rerun TEXT ...] (N basin
states spread over the levels; ``--rerun`` runs only the variants whose name contains one
of the TEXTs and keeps the committed table's rows of the others)
"""

from __future__ import annotations

import argparse
import csv
import functools
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from gaitstop.contact.admissible_set import initial_feasibility
from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import PlannerWeights
from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import (
    results_directory,
    study_command,
    write_keeping_discussion,
    write_rows,
)
from gaitstop.sweep import evenly_spaced, read_table
from gaitstop.sweep.cases import PERTURBATIONS
from gaitstop.sweep.stages import LEVELS, ROBUST_LEVELS, oracle_plan_states, oracle_recoverable
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
ROBOT = "rabbit"
DURATION = 10.0
ROBUST_STATES = 12
RECENTRED = PlannerWeights(banded_barriers=False)
"""Stop 39's barriers: recentred at x*, their curvature there on every row."""
VARIANTS = {
    "mpc, 0.1 / 0.05 (default)": ("mpc", {}),
    "mpc, 0.02 / 0.05": ("mpc", {"mass_uncertainty": 0.02}),
    "mpc, kinematic rows' barrier ρ 1000": (
        "mpc",
        {"weights": PlannerWeights(clearance_barrier=1000.0)},
    ),
    "mpc, recentred, 0.1 / 0.05 (stop 39's default)": ("mpc", {"weights": RECENTRED}),
    "mpc, recentred, 0.02 / 0.05": ("mpc", {"weights": RECENTRED, "mass_uncertainty": 0.02}),
    "mpc, recentred, 0.1 / 0.02": (
        "mpc",
        {"weights": RECENTRED, "friction_uncertainty": 0.02},
    ),
    "mpc, recentred, 0.02 / 0.02 (the light level)": (
        "mpc",
        {"weights": RECENTRED, "mass_uncertainty": 0.02, "friction_uncertainty": 0.02},
    ),
    "graded, recentred: mpc-oracle": ("mpc-oracle", {"weights": RECENTRED}),
    "graded on line, recentred: mpc-graded": ("mpc-graded", {"weights": RECENTRED}),
    "mpc, recentred, cone barrier ρ 100 (stop 38's default)": (
        "mpc",
        {"weights": PlannerWeights(barrier=100.0, banded_barriers=False)},
    ),
    "graded on line, recentred, cone barrier ρ 100": (
        "mpc-graded",
        {"weights": PlannerWeights(barrier=100.0, banded_barriers=False)},
    ),
}
"""Each variant's controller and settings: its mass / μ uncertainty in its name, the
barriers banded at x* (today's default, ``PlannerWeights.banded_barriers``) unless named
recentred (stop 39's), the cone rows' barrier ρ 1000 unless named 100 (stop 38's), the
kinematic rows' (joint ranges, ground clearance) ρ 100 unless named, RABBIT's own weights
otherwise."""
PERTURBED = ("mu-0.25", "mass-10", "mass+10")


def robust_states(rows: list[dict], basin: list[tuple[float, int]]) -> list[tuple[float, int]]:
    """The sweep's robustness states (its own rule) that are in ``basin``."""
    return [
        (level, index)
        for level in sorted(LEVELS)[:ROBUST_LEVELS]
        for index in oracle_recoverable(rows, level, ROBUST_STATES)
        if (level, index) in basin
    ]


@functools.cache
def _controller(variant: str):
    """The robot and one variant's controller, once per worker (reset per run)."""
    biped = load_biped(ROBOT)
    name, settings = VARIANTS[variant]
    return biped, make_controller(biped, name, **settings)


def run_case(case: tuple[str, tuple[float, int], str]) -> dict:
    """One run: a variant, a state and a perturbation's outcome."""
    variant, state, name = case
    biped, controller = _controller(variant)
    perturbation, latency = PERTURBATIONS[name]
    x0, torque0 = post_impact_state(biped, *state), np.zeros(biped.n_inputs)
    row = {
        "variant": variant,
        "level": state[0],
        "index": state[1],
        "perturbation": name,
    }
    started = time.perf_counter()
    if initial_feasibility(perturbation.plant_model(biped), x0, torque0) != "feasible":
        row.update(
            success=False, outcome="infeasible at t = 0", margin_level="", wall_s=0.0, settle_s=""
        )
        return row
    result = simulate(
        biped,
        controller,
        x0,
        duration=DURATION,
        perturbation=perturbation,
        latency=latency,
        initial_torque=torque0,
        stop_on_convergence=True,
    )
    outcome = "ok" if result.success else (result.fall_cause or result.outcome)
    wall = round(time.perf_counter() - started, 2)
    level = getattr(controller, "level", "")
    settle = result.settling_time if result.success else None
    row.update(
        success=bool(result.success),
        outcome=outcome,
        margin_level=level,
        wall_s=wall,
        settle_s="" if settle is None else round(settle, 3),
    )
    return row


def _share(count: int, total: int) -> str:
    return f"{count}/{total} ({100 * count / total:.0f} %)" if total else "-"


def report(
    rows: list[dict], command: str, wall: float, basin: int, ran: int, rerun: str = ""
) -> str:
    """Markdown: per variant, the basin rate and each perturbation's kept share (``ran``
    of the rows run by this invocation, in ``wall`` s; ``rerun`` its ``--rerun`` words)."""
    biped = load_biped(ROBOT)
    lines = [
        "# The MPC's uncertainty margins on RABBIT: basin against robustness",
        "",
        f"Command: `{command}` ({len(rows)} runs; the last invocation, with `--rerun "
        f"{rerun}`, ran {ran} of them in {wall:.0f} s of wall time on this shared 2-core "
        "machine, the others are the committed table's). See the script's docstring for the "
        "protocol."
        if ran < len(rows)
        else f"Command: `{command}` ({len(rows)} runs in {wall:.0f} s of wall time on this "
        "shared 2-core machine). See the script's docstring for the protocol.",
        "",
        f"Basin: the {basin} nominal states the committed sweep's oracle found a plan for "
        "(true cone, 5 N margin). Robustness: its robustness states under each "
        "perturbation, kept = recovered among the variant's own nominal successes.",
        "",
        "| controller, mass / μ uncertainty | planned μ_c, F_N floor (N) | basin (nominal) | "
        + " | ".join(f"{name}: kept" for name in PERTURBED)
        + " | settles (median, s) | nominal failures | runs at the light level |",
        "|---|---|---|" + "---|" * len(PERTURBED) + "---|---|---|",
    ]
    for variant, (name, settings) in VARIANTS.items():
        mine = [r for r in rows if r["variant"] == variant]
        nominal = [r for r in mine if r["perturbation"] == "nominal"]
        won = {(r["level"], r["index"]) for r in nominal if r["success"]}
        cells = []
        for perturbed in PERTURBED:
            kept = [
                r
                for r in mine
                if r["perturbation"] == perturbed and (r["level"], r["index"]) in won
            ]
            cells.append(_share(sum(r["success"] for r in kept), len(kept)))
        cone, light = "both levels'", str(sum(r["margin_level"] == "light" for r in mine))
        if name == "mpc":
            chosen = MPCSettings.for_robot(biped, **settings)
            margins = uncertainty_margins(
                biped, chosen.mass_uncertainty, chosen.friction_uncertainty
            )
            cone = f"{margins.friction_coefficient:.3f}, {margins.normal_floor:.1f}"
            light = "-"
        causes = Counter(r["outcome"] for r in nominal if not r["success"])
        settles = [r["settle_s"] for r in nominal if r["success"] and r["settle_s"] != ""]
        lines.append(
            f"| {variant} | {cone} | {_share(len(won), len(nominal))} | "
            + " | ".join(cells)
            + f" | {f'{np.median(settles):.2f}' if settles else '-'} | "
            + (", ".join(f"{k} {v}" for k, v in causes.most_common()) or "none")
            + f" | {light} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--limit", type=int, default=None)
    parser.add_argument(
        "--rerun",
        nargs="+",
        default=None,
        help="rerun only the variants whose name contains one of these texts (e.g. "
        "'barrier'), keeping the committed table's rows of the others",
    )
    arguments = parser.parse_args()
    table = read_table(RESULTS / f"sweep_{ROBOT}.csv")
    basin = evenly_spaced(oracle_plan_states(table), arguments.limit)
    chosen = [
        v for v in VARIANTS if arguments.rerun is None or any(t in v for t in arguments.rerun)
    ]
    if not chosen:
        parser.error(f"no variant's name contains {arguments.rerun!r}")
    kept = [] if arguments.rerun is None else committed_rows(set(VARIANTS) - set(chosen))
    cases = [
        (variant, state, name)
        for variant in chosen
        for state, name in [(s, "nominal") for s in basin]
        + [(s, p) for s in robust_states(table, basin) for p in PERTURBED]
    ]
    print(f"{len(cases)} runs", flush=True)
    started = time.perf_counter()
    rows: list[dict] = []
    with ProcessPoolExecutor(arguments.workers) as pool:
        for row in pool.map(run_case, cases, chunksize=4):
            rows.append(row)
            if len(rows) % 50 == 0:
                print(f"{len(rows)} runs", flush=True)
    wall = time.perf_counter() - started
    order = list(VARIANTS)
    rows = sorted(kept + rows, key=lambda row: order.index(row["variant"]))
    write_rows(RESULTS / f"margins_{ROBOT}.csv", rows)
    command = study_command(__file__, arguments)
    rerun = " ".join(f"'{t}'" for t in arguments.rerun or ())
    path = write_keeping_discussion(
        RESULTS / f"margins_{ROBOT}.md",
        report(rows, command, wall, len(basin), len(cases), rerun),
    )
    print(f"report: {path}")


def committed_rows(variants: set[str]) -> list[dict]:
    """The committed table's rows of ``variants``, typed as :func:`run_case` writes them."""
    rows = []
    with open(RESULTS / f"margins_{ROBOT}.csv", newline="") as stream:
        for row in csv.DictReader(stream):
            if row["variant"] in variants:
                row.update(
                    level=float(row["level"]),
                    index=int(row["index"]),
                    success=row["success"] == "True",
                    wall_s=float(row["wall_s"]),
                    settle_s=float(row["settle_s"]) if row.get("settle_s") else "",
                )
                rows.append(row)
    return rows


if __name__ == "__main__":
    main()
