"""Benchmark gaitstop's constrained DDP on the thesis's §4.4 problems against peers.

Reproduces thesis §4.4 (Figures 4.3-4.5): the inverted pendulum with ω < 1,
the 2D car with one obstacle, and the car with three obstacles, exactly as
specified there (gaitstop.ddp.benchmark_problems states the readings). In one
process, on the same problem objects, from the same seeded initial controls
(0.01 · N(0, 1), seeds 0 … starts − 1; seed 0 is the single seeded run):

- gaitstop, box variant (the thesis's method; iLQR, bound-following feedback),
- gaitstop, polytope variant (proxsuite node QP),
- gaitstop, box variant with Tassa's feedback rule (none along clamped controls),
- crocoddyl box-FDDP (control bounds only: the no-state-constraint baseline),
- mim-solvers CSQP with the same rows,
- CasADi + IPOPT, multiple shooting, from the same start and warm-started
  from gaitstop's solution (a local-optimality check).

Then, from seed 0, gaitstop's box variant under each reading of eq. 57's α
(gaitstop.ddp.constraints.ALPHA_READINGS), under the hard constraint
h(x_{i+1}) ≥ 0, and with the other knobs the thesis leaves open (initial
controls, regularisation, second-order terms, stopping rule), each against
the best feasible cost known for its problem (IPOPT from several starts).

Writes scripts/results/bench_ddp.md and .json, and the figures
scripts/results/figures/fig4_3_pendulum.png, fig4_4_car_one_obstacle.png,
fig4_5_car_three_obstacles.png.

Usage: python scripts/bench_ddp.py [--repeats 1] [--starts 20]
[--problems pendulum,car1,car3] [--peers crocoddyl,csqp,ipopt]
Needs the benchmark extras: pip install -e ".[bench]".
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib.util
import json
import platform
import time
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gaitstop.ddp.peers as ddp_peers  # noqa: E402
from gaitstop.ddp import ConstrainedDDP, SolverOptions, StateConstraint  # noqa: E402
from gaitstop.ddp.benchmark_problems import (  # noqa: E402
    car_one_obstacle,
    car_three_obstacles,
    initial_controls,
    inverted_pendulum,
    seeded_starts,
    with_alpha_reading,
)
from gaitstop.ddp.constraints import ALPHA_READINGS  # noqa: E402
from gaitstop.studies.results import results_directory  # noqa: E402

RESULTS = results_directory(__file__)
FIGURES = RESULTS / "figures"
PROBLEMS = {
    "pendulum": (inverted_pendulum, "fig4_3_pendulum.png", "Fig. 4.3"),
    "car1": (car_one_obstacle, "fig4_4_car_one_obstacle.png", "Fig. 4.4"),
    "car3": (car_three_obstacles, "fig4_5_car_three_obstacles.png", "Fig. 4.5"),
}
THESIS = {
    "pendulum": "proposed 16 / 10.11; CDDP 8 / 10.92; IPDDP ~60 / 9.72",
    "car1": "proposed 25 / 1.067; CDDP 45 / 1.086",
    "car3": "proposed 22 / 0.0761; IPDDP 160 / 0.0615",
}
THESIS_PROPOSED = {"pendulum": (16, 10.11), "car1": (25, 1.067), "car3": (22, 0.0761)}
THESIS_CAR3_FINAL = np.array([3.25, 3.15, np.pi / 2.0, 0.41])
"""The final state the thesis reports for its three-obstacle car (§4.4.2.2)."""
GAITSTOP = {
    "gaitstop box": SolverOptions(variant="box"),
    "gaitstop polytope": SolverOptions(variant="polytope"),
    "gaitstop box, Tassa feedback": SolverOptions(variant="box", bound_feedback=False),
}
KNOBS = {
    "initial controls 0.1·N(0,1)": (SolverOptions(), 0.1),
    "regularisation on V'_xx (Tassa's)": (SolverOptions(regularisation="state"), 0.01),
    "full DDP (F_xx terms)": (SolverOptions(second_order=True), 0.01),
    "line search ½, ¼, …": (SolverOptions(line_search_steps=tuple(0.5 ** np.arange(11.0))), 0.01),
}
"""The knobs besides α, each on the box variant under the default reading: options, start scale."""
COARSE_STOP = 1e-4
"""A looser cost-change stopping rule, read off the default run's own history."""
STEADY = 1e-3
""""Steady value" (the thesis's words for its iteration count): within this of the final cost."""
FEASIBLE = 1e-6
"""Largest violation counted as feasible."""
CSQP_ITERATIONS = 100
"""CSQP's iteration cap: at 500 it converged on neither car, ~0.3 s an iteration."""


def _gaitstop(options):
    def run(problem, controls):
        result = ConstrainedDDP(problem, options).solve(controls)
        return result.us, result.iterations, result.converged, result

    return run


def _peer(function):
    def run(problem, controls):
        us, iterations, converged = function(problem, controls)
        return us, iterations, converged, None

    return run


def measure(problem, name, run, controls, repeats=1):
    """Run a solver ``repeats`` times; report its last solution and median wall time."""
    times, outcome = [], None
    for _ in range(repeats):
        started = time.perf_counter()
        outcome = run(problem, controls)
        times.append(time.perf_counter() - started)
    us, iterations, converged, result = outcome
    xs = problem.rollout(us)
    checker = ConstrainedDDP(problem)
    violation = float(checker.violation(xs, us))
    return {
        "solver": name,
        "iterations": iterations,
        "cost": float(problem.cost(xs, us)),
        "violation": violation,
        "feasible": violation <= FEASIBLE,
        "median_time_s": float(np.median(times)),
        "converged": bool(converged),
        "us": us,
        "xs": xs,
        "costs": None if result is None else list(result.costs),
        "status": "" if result is None else result.status.value,
    }


PEERS = {
    "crocoddyl": ("crocoddyl box-FDDP (bounds only)", ddp_peers.solve_crocoddyl_box_fddp),
    "csqp": (
        f"mim-solvers CSQP (≤ {CSQP_ITERATIONS} it.)",
        functools.partial(ddp_peers.solve_csqp, max_iterations=CSQP_ITERATIONS),
    ),
    "ipopt": ("IPOPT (same start)", ddp_peers.solve_ipopt),
}
"""The peers by --peers name: their row label and solve function."""


def check_peers(names: list[str]) -> None:
    """Exit with one line if a peer is unknown or its package is not installed."""
    needed = {"crocoddyl": "crocoddyl", "csqp": "mim_solvers"}
    for name in names:
        if name not in PEERS:
            raise SystemExit(f"bench_ddp.py: unknown peer {name!r}; choose from {list(PEERS)}")
        module = needed.get(name)
        if module and importlib.util.find_spec(module) is None:
            raise SystemExit(
                f"bench_ddp.py: peer {name!r} needs {module} (pip install -e '.[bench]',"
                " which make bench does), or leave it out with --peers"
            )


def _solvers(peer_names):
    """Every solver of the comparison: label -> run function."""
    solvers = {name: _gaitstop(options) for name, options in GAITSTOP.items()}
    for name in PEERS:
        if name in peer_names or name == "ipopt":  # IPOPT is the reference
            label, function = PEERS[name]
            solvers[label] = _peer(function)
    return solvers


def polish(problem, controls):
    """IPOPT warm-started from ``controls``: the local optimum nearest them."""
    return measure(problem, "IPOPT (warm start)", _peer(ddp_peers.solve_ipopt), controls)


def best_feasible(rows):
    """The feasible row of least cost (None if none is feasible)."""
    feasible = [r for r in rows if r["feasible"]]
    return min(feasible, key=lambda r: r["cost"]) if feasible else None


def run_problem(key, repeats, starts, peer_names):
    """Seeded multi-start of every solver; seed 0 (timed ``repeats`` times) is the main table."""
    make, figure, thesis_figure = PROBLEMS[key]
    problem = make()
    solvers = _solvers(peer_names)
    runs = {name: [] for name in solvers}
    for seed, controls in enumerate(seeded_starts(problem, starts)):
        for name, run in solvers.items():
            row = measure(problem, name, run, controls, repeats if seed == 0 else 1)
            runs[name].append({**row, "seed": seed})
        summary = ", ".join(f"{runs[n][-1]['cost']:.4g}" for n in solvers)
        print(f"  seed {seed}: J = {summary}", flush=True)
    main = [rows[0] for rows in runs.values()]
    main.append(
        {**polish(problem, runs["gaitstop box"][0]["us"]), "solver": "IPOPT (from gaitstop box)"}
    )
    draw(key, problem, main, FIGURES / figure, thesis_figure)
    return problem, main, runs


def draw(key, problem, rows, path, thesis_figure):
    """The thesis's figure: trajectories (a) and cost against iteration (b).

    The pendulum's ω is drawn against time (node i × h); the car's paths with
    their start, goal and obstacles. Legends sit below the panels.
    """
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 5.2), layout="constrained")
    time = np.arange(problem.horizon + 1) * problem.dynamics.time_step
    for row in rows:
        xs = row["xs"]
        if key == "pendulum":
            left.plot(time, xs[:, 1], label=row["solver"], linewidth=1.2)
        else:
            left.plot(xs[:, 0], xs[:, 1], label=row["solver"], linewidth=1.2)
        if row["costs"]:
            right.semilogy(row["costs"], label=row["solver"], linewidth=1.2)
    if key == "pendulum":
        left.axhline(1.0, color="k", linestyle="--", linewidth=0.8, label="constraint ω < 1")
        left.set_xlabel(f"time (s); h = {problem.dynamics.time_step:g} s")
        left.set_ylabel("ω (rad/s)")
    else:
        for index, constraint in enumerate(
            c for c in problem.constraints if isinstance(c, StateConstraint)
        ):
            centre, radius = _circle(constraint)
            left.add_patch(
                plt.Circle(
                    centre,
                    radius,
                    color="grey",
                    alpha=0.5,
                    label="obstacle" if index == 0 else None,
                )
            )
        goal = problem.terminal_cost.target
        left.plot(*problem.x0[:2], "o", color="k", markersize=7, label="start")
        left.plot(*goal[:2], "*", color="gold", markeredgecolor="k", markersize=14, label="goal")
        left.set_aspect("equal")
        left.set_xlabel("x (m)")
        left.set_ylabel("y (m)")
    left.set_title(f"{problem.name}: trajectories")
    right.set_xlabel("iteration")
    right.set_ylabel("cost J")
    right.set_title("cost against iteration (gaitstop's variants)")
    left.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    right.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    figure.suptitle(f"Thesis {thesis_figure} reproduced by gaitstop")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _circle(constraint):
    """Centre and radius of an obstacle constraint, read back from h at probe points."""
    h0 = constraint.function(np.zeros(4))[0]
    gradient = constraint.state_jacobian(np.zeros(4))[0]
    centre = -gradient[:2] / 2.0
    radius = float(np.sqrt(centre @ centre - h0))
    return tuple(centre), radius


def hard_constraint(problem):
    """The problem with h(x_{i+1}) ≥ 0 itself at every node (the difference reading, α = 1)."""
    constraints = tuple(
        dataclasses.replace(c, reading="difference", alpha=1.0)
        if isinstance(c, StateConstraint)
        else c
        for c in problem.constraints
    )
    return dataclasses.replace(problem, constraints=constraints)


def steady_iteration(costs, tolerance=STEADY):
    """First iteration whose cost is within ``tolerance`` (relative) of the final one."""
    final = costs[-1]
    return next(i for i, cost in enumerate(costs) if abs(cost - final) <= tolerance * abs(final))


def coarse_stop(costs, tolerance=COARSE_STOP):
    """Iteration and cost where the rule "stop when an accepted step lowers J by < tolerance"
    ends the same run (a rejected step changes nothing and is not an accepted one)."""
    for i in range(1, len(costs)):
        if 0.0 < costs[i - 1] - costs[i] < tolerance:
            return i, costs[i]
    return len(costs) - 1, costs[-1]


def study(key, problem, main, runs):
    """The box variant from seed 0 under each reading of α, the hard constraint, and the knobs.

    Each configuration's best known cost is the least feasible one found for its
    problem: its own run, IPOPT warm-started from it, from the default reading's
    best solution and from crocoddyl's (state constraints ignored: the low-cost
    side), and (default reading) every multi-start run.
    """
    default = next(r for r in main if r["solver"] == "gaitstop box")
    unconstrained = [r["us"] for r in runs.get(PEERS["crocoddyl"][0], [])[:1]]
    pool = [r for rows in runs.values() for r in rows] + [main[-1]]
    best_default = best_feasible(pool + [polish(problem, us) for us in unconstrained])
    rows = []
    variants = {reading: with_alpha_reading(problem, reading) for reading in ALPHA_READINGS}
    variants["hard constraint h(x⁺) ≥ 0"] = hard_constraint(problem)
    for label, posed in variants.items():
        if label == "per_step":
            row = default
            best = best_default
        else:
            row = measure(
                posed, label, _gaitstop(GAITSTOP["gaitstop box"]), initial_controls(posed)
            )
            starts = [row["us"], best_default["us"], *unconstrained]
            warm = [polish(posed, us) for us in starts]
            best = best_feasible([row, *warm])
        rows.append(
            {
                **row,
                "configuration": f"α read {label}" if label in ALPHA_READINGS else label,
                "best": best,
            }
        )
        print(
            f"  {label}: {row['iterations']} it, J = {row['cost']:.5g}, best {best['cost']:.5g}",
            flush=True,
        )
    iterations, cost = coarse_stop(default["costs"])
    rows.append(
        {
            **default,
            "configuration": f"stop at ΔJ < {COARSE_STOP:g} (same run)",
            "iterations": iterations,
            "cost": cost,
            "costs": default["costs"][: iterations + 1],
            "converged": True,
            "status": "converged",
            "best": best_default,
        }
    )
    for label, (options, scale) in KNOBS.items():
        controls = initial_controls(problem, seed=0, scale=scale)
        row = measure(problem, label, _gaitstop(options), controls)
        rows.append({**row, "configuration": label, "best": best_default})
        print(f"  {label}: {row['iterations']} it, J = {row['cost']:.5g}", flush=True)
    for row in rows:
        row["gap_percent"] = 100.0 * (row["cost"] - row["best"]["cost"]) / abs(row["best"]["cost"])
    return rows


def study_table(rows):
    lines = [
        "| configuration | iterations | it. to 0.1% | final cost | best known (its problem) "
        "| gap | max violation | converged |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['configuration']} | {r['iterations']} | {steady_iteration(r['costs'])} | "
            f"{r['cost']:.5g} | {r['best']['cost']:.5g} | {r['gap_percent']:+.2f}% | "
            f"{r['violation']:.1e} | {'yes' if r['converged'] else 'no'} {r['status']} |"
        )
    return lines


def multi_start_table(runs):
    lines = [
        "| solver | median J | min J | max J | iterations: median (min-max) | converged "
        "| feasible |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, rows in runs.items():
        costs = np.array([r["cost"] for r in rows])
        iterations = np.array([r["iterations"] for r in rows])
        converged = np.mean([r["converged"] for r in rows])
        feasible = np.mean([r["feasible"] for r in rows])
        lines.append(
            f"| {name} | {np.median(costs):.5g} | {costs.min():.5g} | {costs.max():.5g} | "
            f"{np.median(iterations):.0f} ({iterations.min()}-{iterations.max()}) | "
            f"{converged:.0%} | {feasible:.0%} |"
        )
    return lines


def goals(key, rows, hard_best):
    """Whether gaitstop's box variant (default reading, seed 0) met the issue's goals."""
    box = rows[0]
    thesis_iterations, thesis_cost = THESIS_PROPOSED[key]
    steady = steady_iteration(box["costs"])
    hard_gap = 100.0 * (box["cost"] - hard_best) / abs(hard_best)

    def verdict(met, amount):
        return "met" if met else f"missed by {amount}"

    return [
        f"iterations {box['iterations']} (steady to 0.1% at {steady}) vs thesis "
        f"{thesis_iterations}: "
        + verdict(box["iterations"] <= thesis_iterations, box["iterations"] - thesis_iterations),
        f"J {box['cost']:.5g} vs thesis {thesis_cost}: "
        + verdict(box["cost"] <= thesis_cost, f"{box['cost'] - thesis_cost:.4g}"),
        f"gap to the best known of the posed problem {box['gap_percent']:+.2f}%: "
        + verdict(box["gap_percent"] <= 2.0, f"{box['gap_percent'] - 2.0:.2f} points"),
        f"gap to the best known under h(x) ≥ 0 alone ({hard_best:.5g}) {hard_gap:+.2f}%: "
        + verdict(hard_gap <= 2.0, f"{hard_gap - 2.0:.2f} points"),
        f"violation {box['violation']:.1e}: " + verdict(box["feasible"], f"{box['violation']:.1e}"),
    ]


def _decay_distance(constraint, reading, x0, horizon):
    """Closest approach to an obstacle's centre that the decay of eq. 57 allows at step N."""
    h0 = float(constraint.function(x0)[0])
    centre, radius = _circle(constraint)
    distance0 = float(np.hypot(*(x0[:2] - np.array(centre))))
    shrink = (1.0 - constraint.alpha) ** horizon
    if reading == "normalised":  # g = (d² − r²) / 2d shrinks by the factor
        g = shrink * h0 / (2.0 * distance0)
        return g + np.sqrt(g**2 + radius**2)
    return float(np.sqrt(shrink * h0 + radius**2))


def notes(study_rows) -> list[str]:
    """Why goals are missed, computed where a number can say it."""
    problem = car_three_obstacles()
    barrier = problem.constraints[1]
    centre, radius = _circle(barrier)
    h0 = float(barrier.function(problem.x0)[0])
    bound = (1.0 - barrier.alpha) ** problem.horizon * h0
    step_distance = _decay_distance(barrier, "per_step", problem.x0, problem.horizon)
    normalised_distance = _decay_distance(barrier, "normalised", problem.x0, problem.horizon)
    target_distance = float(np.hypot(*(problem.terminal_cost.target[:2] - np.array(centre))))
    thesis_distance = float(np.hypot(*(THESIS_CAR3_FINAL[:2] - np.array(centre))))
    thesis_h = thesis_distance**2 - radius**2
    pendulum = {r["configuration"]: r for r in study_rows.get("pendulum", [])}
    per_second = pendulum.get("α read per_second")
    lines = [
        "## Notes: where the goals are missed, and why",
        "",
        "- **Readings of α.** Eq. 56 is continuous (ḣ + α h ≥ 0) and eq. 57 is written with",
        "  the dynamics f, which in Chapter 4 is the discrete map (eq. 40). *per_step* (the",
        "  default) reads ḣ as the linearised one-step change and α as a rate per step;",
        "  *per_second* as a rate per second (α·Δt per step); *difference* takes the exact",
        "  one-step change h(x⁺) − h(x) (the discrete-time barrier function); *normalised*",
        "  puts the rate on h/‖∇h‖, the first-order distance to the boundary (α from the",
        "  constraint's gradient). A smaller α per step is a smaller feasible set, so",
        "  *per_second* (and any per-horizon scaling, smaller still) can only cost more:",
    ]
    if per_second is not None:
        lines.append(
            f"  on the pendulum it ends at J = {per_second['cost']:.4g} against the thesis's "
            "10.11, which rules it out."
        )
    else:
        lines.append("  on the pendulum it ends far above the thesis's 10.11.")
    lines += [
        "  The letter of eq. 57 with the discrete f (∂h/∂x · x⁺ + α h ≥ 0) is not",
        "  invariant to where the origin is; on the pendulum it reads ω⁺ ≤ α (1 − ω), i.e.",
        "  ω ≤ 0.09, and the swing-up of π rad cannot be done in the 25 s horizon: not",
        "  measured.",
        "- **The three-obstacle car's cost.** Under *per_step* and *difference*, h can",
        "  shrink by at most a factor (1 − α) per step: with the thesis's α = 0.01 for the",
        f"  obstacle at ({centre[0]:g}, {centre[1]:g}), from h(x0) = {h0:.2f} the bound",
        f"  after N = {problem.horizon} steps is h ≥ {bound:.2f}, a distance of at least",
        f"  {step_distance:.2f} m from its centre; *normalised* allows",
        f"  {normalised_distance:.2f} m. The target lies {target_distance:.2f} m from it, and",
        "  the thesis's own final state",
        f"  (3.25, 3.15) {thesis_distance:.2f} m (h = {thesis_h:.2f}): that state breaks the",
        "  per-step and difference readings: the thesis's run did not keep eq. 57 as these",
        "  readings pose it.",
    ]
    car3 = {r["configuration"]: r for r in study_rows.get("car3", [])}
    if car3:
        hard = next(r for label, r in car3.items() if label.startswith("hard"))["best"]["cost"]
        readings = ", ".join(
            f"{label.removeprefix('α read ')} {r['best']['cost']:.4g}"
            for label, r in car3.items()
            if label.startswith("α read")
        )
        bests = {label: r["best"]["cost"] for label, r in car3.items() if label.startswith("α")}
        per_step = bests["α read per_step"]
        loosest = min(bests.values())
        lines += [
            f"  Best known J by reading: {readings}; under h(x) ≥ 0 alone {hard:.4g}. The",
            f"  thesis's 0.0761 lies {100.0 * (0.0761 - hard) / hard:+.1f}% from the last;",
            f"  the best reading's best known ({loosest:.4g}) is "
            f"{100.0 * (per_step - loosest) / per_step:.1f}% below per_step's and",
            f"  {loosest / 0.0761:.2f} times the thesis's. The default stays per_step, the plain",
            "  discretisation of eq. 56: no reading with the thesis's α comes near its number.",
        ]
    lines += [
        "- **Iterations on the car problems.** The car's cost landscape is flat for the",
        "  first iterations from near-zero controls (the car is at rest and steering has no",
        "  effect at v = 0), and the stopping rule (ΔJ < 1e-7) lets the tail run long;",
        '  the column *it. to 0.1%* counts the iterations to the thesis\'s "steady value"',
    ]
    for key, rows in study_rows.items():
        if key != "pendulum":
            box = rows[0]
            lines.append(
                f"  ({key}: {box['iterations']} to stop, {steady_iteration(box['costs'])} to 0.1%"
                f" of the final J, thesis {THESIS_PROPOSED[key][0]})."
            )
    lines += [
        "- **Multi-start.** The car problems have many local optima: the spread of J",
        "  over the seeded starts is the spread of the local optima each solver falls into.",
        f"  CSQP is capped at {CSQP_ITERATIONS} iterations (at 500 it converged on neither",
        "  car); crocoddyl ignores the state constraints and is infeasible by design.",
        "- **Tassa's feedback rule** (no feedback along clamped controls, as the thesis):",
        "  with a state-dependent bound the model of the forward pass is wrong to first",
        "  order and DDP stalls.",
        "",
    ]
    return lines


def main():
    started = time.perf_counter()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="timed runs of seed 0")
    parser.add_argument("--starts", type=int, default=20, help="seeded starts per solver")
    parser.add_argument("--problems", default="pendulum,car1,car3")
    parser.add_argument("--peers", default=",".join(PEERS), help="peers to run beside gaitstop")
    arguments = parser.parse_args()
    peer_names = [name for name in arguments.peers.split(",") if name]
    check_peers(peer_names)
    warnings.simplefilter("ignore")
    command = (
        f"python scripts/bench_ddp.py --repeats {arguments.repeats} --starts {arguments.starts}"
        + (
            f" --problems {arguments.problems}"
            if arguments.problems != "pendulum,car1,car3"
            else ""
        )
        + (f" --peers {arguments.peers}" if set(peer_names) != set(PEERS) else "")
    )
    sections, summary, study_rows = [], {}, {}
    for key in arguments.problems.split(","):
        print(key, flush=True)
        problem, main_rows, runs = run_problem(key, arguments.repeats, arguments.starts, peer_names)
        study_rows[key] = study(key, problem, main_rows, runs)
        best = study_rows[key][0]["best"]["cost"]
        hard_best = next(
            r["best"]["cost"] for r in study_rows[key] if r["configuration"].startswith("hard")
        )
        for row in main_rows:
            row["gap_percent"] = 100.0 * (row["cost"] - best) / abs(best)
        keep = ("solver", "seed", "iterations", "cost", "violation", "converged", "status")
        summary[key] = {
            "single_run": [{k: r.get(k) for k in (*keep, "median_time_s")} for r in main_rows],
            "multi_start": {n: [{k: r[k] for k in keep} for r in rows] for n, rows in runs.items()},
            "readings_and_knobs": [
                {
                    "configuration": r["configuration"],
                    **{k: r[k] for k in keep[2:]},
                    "best_known": r["best"]["cost"],
                }
                for r in study_rows[key]
            ],
        }
        lines = [
            f"## {problem.name} (thesis {PROBLEMS[key][2]}; thesis: {THESIS[key]})",
            "",
            f"Seed 0. Best known feasible J of the posed problem: {best:.5g}.",
            "",
            "| solver | iterations | final cost | gap to best known | max violation "
            "| median time (s) | converged |",
            "|---|---:|---:|---:|---:|---:|---|",
        ]
        for r in main_rows:
            lines.append(
                f"| {r['solver']} | {r['iterations']} | {r['cost']:.5g} | "
                f"{r['gap_percent']:+.2f}% | {r['violation']:.1e} | "
                f"{r['median_time_s']:.3f} | {'yes' if r['converged'] else 'no'} {r['status']} |"
            )
        lines += ["", "Goals (gaitstop box): " + "; ".join(goals(key, study_rows[key], hard_best))]
        lines += ["", f"![{PROBLEMS[key][2]}](figures/{PROBLEMS[key][1]})", ""]
        lines += [f"### Multi-start: {arguments.starts} seeded starts", ""]
        lines += multi_start_table(runs) + [""]
        lines += [
            "### Readings of α and the other knobs (gaitstop box, seed 0)",
            "",
            "Best known: the least feasible J found for the configuration's problem (IPOPT",
            "warm-started from the run, from the default reading's best solution and from",
            "crocoddyl's, which ignores the state constraints).",
            "",
        ]
        lines += study_table(study_rows[key]) + [""]
        sections += lines
    wall = time.perf_counter() - started
    header = [
        "# bench_ddp: thesis §4.4 benchmarks",
        "",
        f"Command: `{command}`",
        f"Machine: {platform.machine()}, Python {platform.python_version()}; wall time "
        f"{wall:.0f} s. Every solver",
        "runs in this process on the same problem objects from the same seeded initial",
        f"controls (0.01·N(0,1), seeds 0-{arguments.starts - 1}; the single run is seed 0).",
        "Time: median wall time of the repeats. Violation: the largest violation of the",
        "posed rows (eq. 57), the bounds and the original h(x) ≥ 0; feasible: ≤ "
        f"{FEASIBLE:g}. Gap: to the best known feasible J of the posed problem.",
        "",
    ]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_ddp.json").write_text(json.dumps(summary, indent=2))
    (RESULTS / "bench_ddp.md").write_text("\n".join(header + sections + notes(study_rows)) + "\n")
    print(f"wall time {wall:.0f} s")


if __name__ == "__main__":
    main()
