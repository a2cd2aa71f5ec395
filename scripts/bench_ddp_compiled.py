"""Time the compiled iLQR against the Python DDP and peers on the thesis's §4.4 problems.

The problems (inverted pendulum, car with one and with three obstacles) are
posed through the public gaitstop.ddp.Problem (gaitstop.ddp.chapter4), from
the same seeded initial controls as scripts/bench_ddp.py (0.01·N(0,1), seed
0). In one process, per problem:

- the Python DDP (box variant) on the hand-built reference problem
  (gaitstop.ddp.benchmark_problems) and on the posed Problem, checked
  iterate by iterate against each other;
- the barrier form (every constraint row a relaxed barrier cost, the bounds
  kept: what the compiled iLQR can hold) on the Python DDP and on the
  compiled iLQR, checked iterate by iterate against each other;
- crocoddyl box-FDDP (control bounds only) and mim-solvers CSQP (the same
  eq. 57 rows), as scripts/bench_ddp.py calls them.

Per-iteration time: the median over the iterations (and, for the compiled
iLQR, over --repeats solves) of one iteration's wall time; the Python and
the peers' solves run once. A last check lifts the control bounds (N ≤ 60) to
show that the compiled iLQR and the Python DDP part only where a bound binds.
Time to J*: the solver's time until its first iterate that keeps every posed
constraint (violation ≤ 1e-6) at a posed cost J ≤ J* = 1.01 × the Python
reference's final cost.

Writes scripts/results/bench_ddp_compiled.md and .json.

Usage: python scripts/bench_ddp_compiled.py [--repeats 5] [--problems pendulum,car1,car3]
       [--horizon N] [--peers crocoddyl,csqp | none] [--peer-iterations 200]
Needs the benchmark extras for the peers: pip install -e ".[bench]".
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import importlib.metadata
import importlib.util
import json
import platform
import time
import warnings

import numpy as np

import gaitstop.ddp.peers as ddp_peers
from gaitstop.ddp import (
    ConstrainedDDP,
    ControlBounds,
    RelaxedBarrier,
    benchmark_problems,
    chapter4,
)
from gaitstop.studies.results import results_directory

RESULTS = results_directory(__file__)
PROBLEMS = {
    "pendulum": (benchmark_problems.inverted_pendulum, chapter4.inverted_pendulum),
    "car1": (benchmark_problems.car_one_obstacle, chapter4.car_one_obstacle),
    "car3": (benchmark_problems.car_three_obstacles, chapter4.car_three_obstacles),
}
BARRIERS = {
    "pendulum": RelaxedBarrier(weight=1e-3, relaxation=1e-5),
    "car1": RelaxedBarrier(weight=1e-5, relaxation=1e-5),
    "car3": RelaxedBarrier(weight=1e-5, relaxation=1e-6),
}
"""Per problem, the barrier of the lowest posed cost among those tried (see the notes)."""
TARGET_FACTOR = 1.01
FEASIBLE = 1e-6
AGREEMENT = 1e-9
"""Relative cost difference below which two solvers' iterates count as equal."""
PEERS = {
    "crocoddyl": ("crocoddyl box-FDDP (bounds only)", ddp_peers.solve_crocoddyl_box_fddp),
    "csqp": ("mim-solvers CSQP", ddp_peers.solve_csqp),
}
PEER_CALLBACKS = {"crocoddyl": "crocoddyl", "csqp": "mim_solvers"}


def _row(solver, solution, per_iteration, solve_time, to_target, status, costs=None):
    return {
        "solver": solver,
        "iterations": solution.iterations,
        "cost": float(solution.cost),
        "violation": float(solution.constraint_violation),
        "per_iteration_ms": 1e3 * float(per_iteration),
        "solve_s": float(solve_time),
        "to_target_s": None if to_target is None else float(to_target),
        "status": status,
        "costs": costs,
    }


def _timed(solve, repeats):
    """``(last result, median wall time, per-iteration times over all repeats, median trace)``."""
    walls, iteration_times, result = [], [], None
    for _ in range(repeats):
        started = time.perf_counter()
        result = solve()
        walls.append(time.perf_counter() - started)
        iteration_times.append(np.asarray(result.iteration_times))
    trace = np.median(np.array(iteration_times), axis=0)
    return result, float(np.median(walls)), np.concatenate(iteration_times), trace


def _first_reaching(costs, trace, target):
    """Cumulative iteration time at the first iterate with cost ≤ target (None if none)."""
    reached = [k for k in range(1, len(costs)) if costs[k] <= target]
    return float(np.sum(trace[: reached[0]])) if reached else None


def agreement(first, second):
    """``(iterations compared, max relative cost difference, first iteration above AGREEMENT)``."""
    n = min(len(first), len(second))
    a, b = np.asarray(first[:n]), np.asarray(second[:n])
    difference = np.abs(a - b) / np.maximum(np.abs(a), 1e-300)
    above = np.flatnonzero(difference > AGREEMENT)
    return n - 1, float(np.max(difference)), None if above.size == 0 else int(above[0])


def compiled_time_to_target(problem, barrier_problem, controls, trace, target):
    """Cumulative compiled iteration time until an iterate meets J* with every constraint kept.

    The compiled solve is deterministic, so iterate k is the solve stopped after k iterations.
    """
    solver = barrier_problem.compiled_solver()
    for k in range(1, len(trace) + 1):
        result = solver.solve(problem.x0, controls, max_iterations=k)
        if meets(problem, result.xs, result.us, target):
            return float(np.sum(trace[:k]))
        if result.iterations < k:
            break
    return None


def meets(problem, xs, us, target):
    """Whether ``(xs, us)`` reaches J ≤ target with every posed constraint kept (cost first)."""
    shooting = problem.shooting_problem()
    if shooting.cost(xs, us) > target:
        return False
    return ConstrainedDDP(shooting).violation(xs, us) <= FEASIBLE


def peer_row(key, name, function, reference, problem, controls, target, max_iterations):
    """One peer solve, with its iterates recorded: cost, violation, time to J*."""
    base = importlib.import_module(PEER_CALLBACKS[key]).CallbackAbstract
    recorder = ddp_peers.iteration_recorder(base)
    started = time.perf_counter()
    us, iterations, converged = function(
        reference, controls, max_iterations=max_iterations, callbacks=[recorder]
    )
    solve_time = time.perf_counter() - started
    stamps = np.array([started] + [stamp for stamp, _ in recorder.iterations])
    to_target = None
    for stamp, iterate in recorder.iterations:
        if meets(problem, reference.rollout(iterate), iterate, target):
            to_target = stamp - started
            break
    final = problem.judge(name, _Iterate(reference, us, int(iterations)))
    status = "converged" if converged else "not converged"
    return _row(name, final, np.median(np.diff(stamps)), solve_time, to_target, status)


class _Iterate:
    """A peer's controls as the record :meth:`gaitstop.ddp.Problem.judge` reads."""

    def __init__(self, reference, us, iterations=0):
        self.us = np.asarray(us)
        self.xs = reference.rollout(self.us)
        self.iterations = iterations


def unbounded_agreement(reference, barrier, horizon=60):
    """:func:`agreement` of the compiled iLQR and the Python DDP with the control bounds lifted."""
    short = dataclasses.replace(
        reference,
        horizon=min(horizon, reference.horizon),
        constraints=tuple(c for c in reference.constraints if not isinstance(c, ControlBounds)),
    )
    problem = chapter4.posed(short)
    controls = benchmark_problems.initial_controls(short, seed=0)
    python = problem.solve("python", controls, barrier=barrier)
    compiled = problem.solve("compiled", controls, barrier=barrier)
    return agreement(compiled.result.costs, python.result.costs)


def run_problem(key, repeats, horizon, peer_names, peer_iterations):
    make_reference, make_posed = PROBLEMS[key]
    reference = make_reference() if horizon is None else make_reference(horizon)
    problem = make_posed(reference.horizon)
    barrier = BARRIERS[key]
    barrier_problem = problem.barrier_form(barrier)
    controls = benchmark_problems.initial_controls(reference, seed=0)
    rows, checks = [], {}

    result, wall, times, trace = _timed(lambda: ConstrainedDDP(reference).solve(controls), 1)
    hand_built = problem.judge("python", result)
    target = TARGET_FACTOR * hand_built.cost
    to_target = _first_reaching(result.costs, trace, target)
    rows.append(
        _row(
            "Python DDP, hand-built",
            hand_built,
            np.median(times),
            wall,
            to_target,
            result.status.value,
            result.costs,
        )
    )
    python_per_iteration = np.median(times)
    print(f"  hand-built: {result.iterations} it, J = {hand_built.cost:.5g}", flush=True)

    solution, wall, times, trace = _timed(lambda: problem.solve("python", controls), 1)
    to_target = _first_reaching(solution.result.costs, trace, target)
    rows.append(
        _row(
            "Python DDP, posed Problem",
            solution,
            np.median(times),
            wall,
            to_target,
            solution.status.value,
        )
    )
    checks["posed vs hand-built (Python)"] = agreement(solution.result.costs, result.costs)
    print(f"  posed: {solution.iterations} it, J = {solution.cost:.5g}", flush=True)

    python_barrier, wall, times, _ = _timed(
        lambda: problem.solve("python", controls, barrier=barrier), 1
    )
    rows.append(
        _row(
            "Python DDP, barrier form",
            python_barrier,
            np.median(times),
            wall,
            None,
            python_barrier.status.value,
        )
    )
    barrier_per_iteration = np.median(times)
    print(f"  Python barrier: {python_barrier.iterations} it", flush=True)

    started = time.perf_counter()
    barrier_problem.compiled_solver()
    build = time.perf_counter() - started
    compiled, wall, times, trace = _timed(
        lambda: problem.solve("compiled", controls, barrier=barrier), repeats
    )
    to_target = compiled_time_to_target(problem, barrier_problem, controls, trace, target)
    rows.append(
        _row(
            "compiled iLQR, barrier form",
            compiled,
            np.median(times),
            wall,
            to_target,
            compiled.status.value,
        )
    )
    compiled_per_iteration = np.median(times)
    checks["compiled vs Python (barrier form)"] = agreement(
        compiled.result.costs, python_barrier.result.costs
    )
    print(f"  compiled: {compiled.iterations} it, J = {compiled.cost:.5g}", flush=True)

    for name in peer_names:
        label, function = PEERS[name]
        rows.append(
            peer_row(name, label, function, reference, problem, controls, target, peer_iterations)
        )
        print(f"  {label}: {rows[-1]['iterations']} it, J = {rows[-1]['cost']:.5g}", flush=True)

    checks["compiled vs Python (barrier form, bounds lifted, N ≤ 60)"] = unbounded_agreement(
        reference, barrier
    )
    return {
        "name": reference.name,
        "horizon": reference.horizon,
        "barrier": {"weight": barrier.weight, "relaxation": barrier.relaxation},
        "target": target,
        "build_s": build,
        "rows": rows,
        "checks": checks,
        "ratio": python_per_iteration / compiled_per_iteration,
        "ratio_barrier_form": barrier_per_iteration / compiled_per_iteration,
    }


def _seconds(value):
    return "not reached" if value is None else f"{value:.3f}"


def goals(summary, peer_names):
    """The issue's two timing goals on one problem, with amounts."""
    compiled = next(r for r in summary["rows"] if r["solver"].startswith("compiled"))
    lines = [
        f"per iteration {summary['ratio']:.0f}× faster than the Python DDP on the hand-built"
        f" problem ({summary['ratio_barrier_form']:.0f}× on the same barrier form) against"
        " ≥ 10×: "
        + ("met" if summary["ratio"] >= 10 else f"missed by {10 / summary['ratio']:.1f}×")
    ]
    for name in peer_names:
        peer = next(r for r in summary["rows"] if r["solver"] == PEERS[name][0])
        ours, theirs = compiled["to_target_s"], peer["to_target_s"]
        if ours is None:
            gap = 100 * (compiled["cost"] / summary["target"] - 1)
            verdict = (
                f"missed: the compiled iLQR stops at J = {compiled['cost']:.5g}, {gap:.1f}% above"
                f" J* (peer: {_seconds(theirs)}"
                + ("" if theirs is not None else f", J = {peer['cost']:.4g} after its whole solve")
                + ")"
            )
        elif theirs is None:
            verdict = (
                f"met: the peer never reaches J* with the constraints kept (its whole solve"
                f" {peer['solve_s']:.2f} s, J = {peer['cost']:.4g}, violation"
                f" {peer['violation']:.1e}); compiled {ours:.3f} s"
            )
        else:
            verdict = (
                f"{'met' if ours < theirs else 'missed'}: {ours:.3f} s against {theirs:.3f} s"
                f" ({theirs / ours:.0f}×)"
            )
        lines.append(f"time to J* against {peer['solver']}: {verdict}")
    return lines


def report(summaries, command, wall, peer_names, repeats, peer_iterations):
    versions = ", ".join(
        f"{package} {_version(package)}" for package in ("casadi", "crocoddyl", "mim-solvers")
    )
    lines = [
        "# bench_ddp_compiled: the compiled iLQR on the thesis's §4.4 problems",
        "",
        f"Command: `{command}`",
        "",
        f"{wall:.0f} s wall in all (compiled builds included, see each problem); {versions};",
        f"{platform.machine()}, Python {platform.python_version()}, a shared 2-core machine.",
        "Every solver runs in this process from the same seeded initial controls",
        "(0.01·N(0,1), seed 0). The problems are posed through `gaitstop.ddp.Problem`",
        "(`gaitstop.ddp.chapter4`). Per iteration: median wall time of one iteration over",
        f"the iterations (of {repeats} solves for the compiled iLQR, one for the others).",
        "J*: 1.01 × the hand-built Python solve's final cost;",
        "time to J*: until the first iterate that keeps every posed constraint (max",
        "violation ≤ 1e-6) at a posed cost ≤ J*. Costs and violations are of the posed",
        "problem (a barrier's own cost left out). The compiled iLQR cannot hold rows: it",
        "solves the barrier form (each eq. 57 row a relaxed barrier ρ Σ β(c), the control",
        "bounds kept by clipping in every rollout). The peers stop after",
        f"{peer_iterations} iterations at most.",
        "",
    ]
    for summary in summaries.values():
        barrier = summary["barrier"]
        lines += [
            f"## {summary['name']} (N = {summary['horizon']})",
            "",
            f"Barrier ρ = {barrier['weight']:g}, δ = {barrier['relaxation']:g}; J* ="
            f" {summary['target']:.5g}; compiled build {summary['build_s']:.1f} s.",
            "",
            "| solver | iterations | final J | max violation | per iteration (ms) "
            "| solve (s) | time to J* (s) | status |",
            "|---|---:|---:|---:|---:|---:|---:|---|",
        ]
        for r in summary["rows"]:
            lines.append(
                f"| {r['solver']} | {r['iterations']} | {r['cost']:.5g} | {r['violation']:.1e} "
                f"| {r['per_iteration_ms']:.3f} | {r['solve_s']:.3f} | "
                f"{_seconds(r['to_target_s'])} | {r['status']} |"
            )
        lines += ["", "Iterate by iterate (relative difference of the cost after each iteration):"]
        for label, (compared, largest, first) in summary["checks"].items():
            lines.append(
                f"- {label}: {compared} iterations compared, largest {largest:.1e}; "
                + (
                    f"all ≤ {AGREEMENT:g}"
                    if first is None
                    else f"above {AGREEMENT:g} from iteration {first} on"
                )
            )
        lines += ["", "Goals: " + "; ".join(goals(summary, peer_names)) + ".", ""]
    lines += notes()
    return "\n".join(lines) + "\n"


def _version(package):
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "(not installed)"


def notes():
    return [
        "## Notes",
        "",
        "- **Where the routes coincide.** The posed Problem's Python route and the",
        "  hand-built reference solve one problem with one solver; their derivatives agree",
        "  to rounding (CasADi against hand-written numpy), and where the iterates part it",
        "  is rounding amplified by the line search and the active set, not a different",
        "  formulation. The compiled iLQR and the Python DDP on the barrier form agree",
        "  while no control bound binds in the Python DDP's box QP (the compiled",
        "  iteration only clips): with the bounds lifted they agree to rounding throughout.",
        "- **Compiled build.** The time to generate and compile the iteration's C (-O2),",
        "  or to load it from gaitstop's disk cache when this problem was built before.",
        "  Cold builds on this machine with this code: pendulum 112 s, car with one",
        "  obstacle 202 s, car with three obstacles 45 s (its barrier here) to 78 s",
        "  (ρ, δ = 1e-5, 1e-5); loaded from the cache, 1-2 s.",
        "- **What the barrier costs.** The rows as a relaxed barrier are a different",
        "  problem: kept here (violation 0), but the barrier's pull moves the optimum and",
        "  the stopping rule reads the barrier's merit, so the final J differs from the",
        "  hard-constrained solve's. Barriers tried (one run each with this code, on the",
        "  Python route of the barrier form; posed J and iterations for ρ, δ):",
        "  pendulum 1e-3, 1e-5: 10.045, 14; 1e-3, 1e-4: 10.051, 15; 1e-4, 1e-5: 10.239, 20;",
        "  1e-5, 1e-5: 10.237, 15 (1e-4, 1e-3 and 1e-5, 1e-3 break ω < 1 by 0.02-0.26);",
        "  car, one obstacle 1e-5, 1e-5: 1.0457, 98; 1e-4, 1e-5: 1.0474, 112; 1e-3, 1e-4:",
        "  1.0815, 117; car, three obstacles 1e-5, 1e-5: 0.2338, 169; 1e-4, 1e-5: 0.2398,",
        "  65; 1e-3, 1e-4: 1.205, 118. On that car the compiled iLQR's path parts from the",
        "  Python DDP's (a bound binds), so its barrier was chosen on the compiled route:",
        "  1e-5, 1e-5: 0.2386, 121; 3e-5, 1e-5: 0.2366, 121; 1e-5, 1e-6: 0.2344, 170;",
        "  3e-6, 1e-5: 0.2402, 155 (violation 2e-5); 1e-4, 1e-6: 0.2397, 80. The one of",
        "  lowest J is kept for each problem.",
        "- **The peers' time.** crocoddyl's and CSQP's solvers are C++, but here they call",
        "  gaitstop's numpy models node by node through Python (gaitstop.ddp.peers), as in",
        "  scripts/bench_ddp.py: their per-iteration time is mostly those calls. The",
        "  compiled iLQR evaluates its models inside generated C.",
        "",
    ]


def main():
    started = time.perf_counter()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="compiled solves timed")
    parser.add_argument("--problems", default=",".join(PROBLEMS))
    parser.add_argument("--horizon", type=int, default=None, help="N for every problem")
    parser.add_argument("--peers", default=",".join(PEERS), help="peers, or none")
    parser.add_argument("--peer-iterations", type=int, default=200, help="peers' iteration cap")
    arguments = parser.parse_args()
    peer_names = [name for name in arguments.peers.split(",") if name and name != "none"]
    for name in peer_names:
        if name not in PEERS:
            raise SystemExit(f"bench_ddp_compiled.py: unknown peer {name!r}; choose from {PEERS}")
        if importlib.util.find_spec(PEER_CALLBACKS[name]) is None:
            raise SystemExit(
                f"bench_ddp_compiled.py: peer {name!r} needs {PEER_CALLBACKS[name]}"
                " (pip install -e '.[bench]'), or leave it out with --peers none"
            )
    warnings.simplefilter("ignore")
    command = " ".join(
        ["python scripts/bench_ddp_compiled.py", "--repeats", str(arguments.repeats)]
        + ([] if arguments.problems == ",".join(PROBLEMS) else ["--problems", arguments.problems])
        + ([] if arguments.horizon is None else ["--horizon", str(arguments.horizon)])
        + ([] if arguments.peers == ",".join(PEERS) else ["--peers", arguments.peers])
        + (
            []
            if arguments.peer_iterations == 200
            else ["--peer-iterations", str(arguments.peer_iterations)]
        )
    )
    summaries = {}
    for key in arguments.problems.split(","):
        print(key, flush=True)
        summaries[key] = run_problem(
            key, arguments.repeats, arguments.horizon, peer_names, arguments.peer_iterations
        )
    wall = time.perf_counter() - started
    for summary in summaries.values():
        for row in summary["rows"]:
            row.pop("costs")
    (RESULTS / "bench_ddp_compiled.json").write_text(
        json.dumps({"command": command, "wall_s": wall, "problems": summaries}, indent=2)
    )
    text = report(
        summaries, command, wall, peer_names, arguments.repeats, arguments.peer_iterations
    )
    (RESULTS / "bench_ddp_compiled.md").write_text(text)
    print(f"wrote {RESULTS / 'bench_ddp_compiled.md'} ({wall:.0f} s)")


if __name__ == "__main__":
    main()
