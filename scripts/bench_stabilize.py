"""Benchmark the controllers' compute cost per control step, wall time, and K_D against a peer.

Measures, in one process, on the built-in RABBIT (compiled K_B), from the
"hard" and "thesis" scenarios, each run ``--duration`` s simulated (10 s):

- per controller (``"mpc"``, the single-level MPC; ``"switching"``, the
  thesis's Algorithm 1, with K_D on the Python constrained DDP (its default)
  and again with ``ddp_solver="compiled"`` (K_D on the compiled iLQR, the cone
  as barriers), labelled "switching (compiled K_D)"; ``"balancing"``, K_B
  alone; ``"mpc-graded"``, the self-graded MPC and stabilize()'s default on
  a point foot, whose light level plans beside the robust one until it
  takes over or the robust level is kept), instant latency, and ``"mpc"``
  again with ``latency="measured"`` (each command applied after its own
  compute time): the outcome and the
  compute time of a control step (median, p99, p99.9, max); for mpc the
  planner's replans, each ``MPCSettings.iterations`` iLQR iterations (a replan
  at each of the first ``MPCSettings.startup_iterations`` = 10 control periods,
  the start-up, then one every ``replan_period`` = 3 ms): the median and max over all of a run's
  replans and the median of the 10 start-up ones; for both switching runs the
  K_D activation median (iterations and ms) and the K_B + K_G step median;
  all against the goals (step median ≤ 200 µs, worst ≤ 1 ms, K_D activation
  ≤ 5 ms median, per K_D solver, K_B + K_G step ≤ 100 µs median);
- from the switching runs with the Python K_D (as before the MPC): wall time,
  activation counts, each K_D activation's iterations and time (beside the
  thesis's Table 5.1), and the median and p99 step time by active controller
  (K_B, K_G, K_D);
- the first K_D subproblem of the hard scenario solved again by gaitstop's DDP
  and by crocoddyl's box-FDDP (torque bounds only: it cannot take the cone);
- K_D alone to the equilibrium (N = 800, as in the thesis) against the
  switching run: total compute time.

The machine is shared: the load average and the other Python jobs running
(a sweep_study.py sweep and its worker count, other scripts) are recorded at
the start, after each controller run and at the end, and the markdown says so.

Writes scripts/results/bench_stabilize.md and .json.
Usage: python scripts/bench_stabilize.py [--duration 10] [--repeats 5] [--ddp-horizon 800]
(under a minute on a loaded 2-core machine). Needs the benchmark extras for the
crocoddyl peer, pip install -e ".[bench]"; without them that row is left out.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np

import gaitstop  # noqa: E402
from gaitstop.control.balancing import BalancingController  # noqa: E402
from gaitstop.control.mpc import MPCSettings  # noqa: E402
from gaitstop.control.robot_ddp import ConeRows, fallback_problem  # noqa: E402
from gaitstop.control.supervisor import SwitchingSettings  # noqa: E402
from gaitstop.ddp import ConstrainedDDP, SolverOptions  # noqa: E402
from gaitstop.model.actuator import ActuatorModel  # noqa: E402
from gaitstop.model.standing_model import StandingModel  # noqa: E402
from gaitstop.sim.result import StabilizeResult  # noqa: E402
from gaitstop.studies.results import results_directory  # noqa: E402

RESULTS = results_directory(__file__)
PERIOD = 1e-3
THESIS_TABLE_5_1 = "iterations 14, 15, 18, 10, 9; times 0.65, 0.32, 0.59, 0.31, 0.25 s"
SCENARIOS = ("hard", "thesis")
COMPILED_KD = "switching (compiled K_D)"
RUNS = (
    ("mpc", "mpc", 0.0, {}),
    ("mpc", "mpc", "measured", {}),
    ("mpc-graded", "mpc-graded", 0.0, {}),
    ("switching", "switching", 0.0, {}),
    (COMPILED_KD, "switching", 0.0, {"ddp_solver": "compiled"}),
    ("balancing", "balancing", 0.0, {}),
)
"""(label, controller, latency, settings) of each run of a scenario: mpc also with its
compute time applied, switching also with K_D on the compiled iLQR."""
KD_SOLVERS = {"switching": "Python constrained DDP", COMPILED_KD: "compiled iLQR"}
"""The K_D solver of each switching run, by label."""
STARTUP = MPCSettings().startup_iterations
"""Control periods at the start of an mpc run with a replan each (the start-up)."""
REPLAN_STEPS = round(MPCSettings().replan_period / PERIOD)
ITERATIONS = MPCSettings().iterations
"""Control periods between the mpc's replans after the start-up."""
LATENCY_LABELS = {0.0: "instant", "measured": "simulated"}
GOALS = {
    "step_median_us": 200.0,
    "step_worst_us": 1000.0,
    "kd_median_ms": 5.0,
    "kbkg_median_us": 100.0,
}
"""The compute-time goals: control step median and worst, K_D activation, K_B + K_G step."""


def cpu_clock() -> dict | None:
    """The machine's busy CPU time and this process's own, s, and the wall clock, now.

    Returns
    -------
    dict or None
        ``busy_s`` (user, nice, system, irq and softirq time of all cores,
        from /proc/stat), ``own_s`` (this process's user and system time,
        all threads) and ``wall_s``; None where /proc/stat cannot be read.
    """
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    except OSError:
        return None
    user, nice, system, _, _, irq, softirq = (int(v) for v in fields[:7])
    times = os.times()
    return {
        "busy_s": (user + nice + system + irq + softirq) / os.sysconf("SC_CLK_TCK"),
        "own_s": times.user + times.system,
        "wall_s": time.perf_counter(),
    }


def other_load(start: dict | None, end: dict | None) -> float | None:
    """Cores kept busy by other processes between two :func:`cpu_clock` readings, on average."""
    if start is None or end is None or end["wall_s"] <= start["wall_s"]:
        return None
    others = (end["busy_s"] - start["busy_s"]) - (end["own_s"] - start["own_s"])
    return max(others, 0.0) / (end["wall_s"] - start["wall_s"])


def concurrent_jobs() -> dict:
    """Other Python jobs running beside this benchmark, from /proc.

    Returns
    -------
    dict
        ``sweep_workers``: the ``--workers`` of each running
        ``scripts/sweep_study.py`` (1 when not given); ``others``: the script
        name of every other Python process (``"worker"`` for a
        multiprocessing worker). Both empty where /proc cannot be read.
    """
    jobs = {"sweep_workers": [], "others": []}
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            arguments = (entry / "cmdline").read_bytes().decode(errors="replace").split("\0")
        except OSError:
            continue
        if entry.name == str(os.getpid()) or not Path(arguments[0]).name.startswith("python"):
            continue
        scripts = [Path(a).name for a in arguments[1:] if a.endswith(".py")]
        if scripts and scripts[0] == "sweep_study.py":
            value = arguments[arguments.index("--workers") + 1] if "--workers" in arguments else "1"
            jobs["sweep_workers"].append(int(value) if value.isdigit() else 1)
        elif scripts:
            jobs["others"].append(scripts[0])
        elif any("spawn_main" in a for a in arguments):
            jobs["others"].append("worker")
    return jobs


def step_statistics(result: StabilizeResult) -> dict:
    """Median and p99 compute time (µs) per control step, by active controller.

    Parameters
    ----------
    result : StabilizeResult
        A run of the switching controller (modes K_B, K_G, K_D).

    Returns
    -------
    dict
        ``{mode: {"steps", "median_us", "p99_us"}}`` for each mode that was active.
    """
    rows = {}
    for mode in ("K_B", "K_G", "K_D"):
        times = result.step_times[result.mode[: result.step_times.size] == mode]
        if times.size:
            rows[mode] = {
                "steps": int(times.size),
                "median_us": float(1e6 * np.median(times)),
                "p99_us": float(1e6 * np.percentile(times, 99)),
            }
    return rows


def step_distribution(times: np.ndarray) -> dict:
    """Median, p99, p99.9 and maximum of control-step compute times, µs, and where the maximum is.

    Parameters
    ----------
    times : numpy.ndarray
        Compute time of each control step, s.

    Returns
    -------
    dict
        ``steps``, ``median_us``, ``p99_us``, ``p999_us``, ``max_us``,
        ``max_step_index``.
    """
    us = 1e6 * np.asarray(times, dtype=float)
    return {
        "steps": int(us.size),
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "p999_us": float(np.percentile(us, 99.9)),
        "max_us": float(np.max(us)),
        "max_step_index": int(np.argmax(us)),
    }


def planner_statistics(result: StabilizeResult) -> dict:
    """The MPC's replans (``MPCSettings.iterations`` iLQR iterations each), all and the start-up's.

    Parameters
    ----------
    result : StabilizeResult
        A run of the ``"mpc"`` controller.

    Returns
    -------
    dict
        Number and iteration counts of the replans; median and max time (ms)
        of all of them and which one was the slowest; the median time (ms) of
        the first ``STARTUP`` (the start-up period's) and of the later ones;
        median compute time (µs) of the control steps that replanned and of
        the others; whether the worst step replanned, and the worst step
        after the start-up.
    """
    activations = result.log.ddp_activations
    times = 1e3 * np.array([a.solve_time for a in activations])
    startup, later = times[:STARTUP], times[STARTUP:]
    steps = result.step_times
    replanned = np.rint(np.array([a.time for a in activations]) / PERIOD).astype(int)
    replanned = replanned[replanned < steps.size]
    others = np.setdiff1d(np.arange(steps.size), replanned)
    return {
        "replans": len(activations),
        "replan_iterations": sorted({int(a.iterations) for a in activations}),
        "replan_median_ms": float(np.median(times)) if times.size else None,
        "replan_max_ms": float(np.max(times)) if times.size else None,
        "replan_max_index": int(np.argmax(times)) if times.size else None,
        "startup_replans": int(startup.size),
        "startup_median_ms": float(np.median(startup)) if startup.size else None,
        "after_startup_median_ms": float(np.median(later)) if later.size else None,
        "replan_step_median_us": float(1e6 * np.median(steps[replanned])),
        "other_step_median_us": float(1e6 * np.median(steps[others])) if others.size else None,
        "max_step_replanned": bool(np.argmax(steps) in set(replanned.tolist())),
        "max_after_startup_step_us": (
            float(1e6 * np.max(steps[STARTUP:])) if steps.size > STARTUP else None
        ),
    }


def switching_statistics(result: StabilizeResult) -> dict:
    """K_D activation times and the K_B + K_G step median of a switching run.

    Parameters
    ----------
    result : StabilizeResult
        A run of the ``"switching"`` controller.

    Returns
    -------
    dict
        Number, iterations, times (ms), median iterations and median and max
        time (ms) of K_D activations (None without one); number and median
        compute time (µs) of K_B and K_G steps.
    """
    kd = 1e3 * np.array([a.solve_time for a in result.log.ddp_activations])
    iterations = [int(a.iterations) for a in result.log.ddp_activations]
    modes = result.mode[: result.step_times.size]
    kbkg = result.step_times[np.isin(modes, ("K_B", "K_G"))]
    return {
        "kd_activations": int(kd.size),
        "kd_iterations": iterations,
        "kd_times_ms": kd.tolist(),
        "kd_median_iterations": float(np.median(iterations)) if iterations else None,
        "kd_median_ms": float(np.median(kd)) if kd.size else None,
        "kd_max_ms": float(np.max(kd)) if kd.size else None,
        "kbkg_steps": int(kbkg.size),
        "kbkg_median_us": float(1e6 * np.median(kbkg)) if kbkg.size else None,
    }


def run_controller(
    model: StandingModel,
    balancing: BalancingController,
    scenario: str,
    label: str,
    controller: str,
    latency: float | str,
    settings: dict,
    duration: float,
) -> tuple[dict, StabilizeResult]:
    """One run of a named controller from a named scenario, and its compute-time row.

    Parameters
    ----------
    model : StandingModel
    balancing : BalancingController
        A built K_B, shared by the switching and balancing controllers.
    scenario : str
        A name for :func:`gaitstop.scenario_state`.
    label : str
        The run's name in the tables (the controller, or e.g. "switching (compiled K_D)").
    controller : str
        ``"mpc"``, ``"mpc-graded"``, ``"switching"`` or ``"balancing"``.
    latency : float or "measured"
        As :func:`gaitstop.simulate` takes it.
    settings : dict
        Settings for :func:`gaitstop.make_controller` (e.g. ``ddp_solver``).
    duration : float
        Simulated time, s.

    Returns
    -------
    tuple of (dict, StabilizeResult)
        The row (outcome, wall time, step distribution, and the planner's or
        the switching controller's statistics) and the run itself.
    """
    options = {} if controller == "mpc" else {"balancing": balancing}
    agent = gaitstop.make_controller(model, controller, period=PERIOD, **options, **settings)
    x0 = gaitstop.scenario_state(scenario, model)
    result = gaitstop.simulate(model, agent, x0, duration=duration, period=PERIOD, latency=latency)
    row = {
        "scenario": scenario,
        "label": label,
        "controller": controller,
        "settings": settings,
        "latency": LATENCY_LABELS[latency],
        "outcome": result.outcome,
        "fall_cause": result.fall_cause,
        "simulated_s": float(result.t[-1]),
        "wall_s": result.wall_time,
        **step_distribution(result.step_times),
    }
    row["max_step_mode"] = str(result.mode[row["max_step_index"]])
    if controller == "mpc":
        row["planner"] = planner_statistics(result)
    if controller == "switching":
        row["switching"] = switching_statistics(result)
        row["switching"]["kd_solver"] = KD_SOLVERS[label]
    return row, result


def scenario_row(name: str, result: StabilizeResult) -> dict:
    """The switching run's summary for the sections kept from before the MPC.

    Parameters
    ----------
    name : str
        The scenario.
    result : StabilizeResult
        The switching controller's run of it, instant latency.

    Returns
    -------
    dict
        Outcome, wall time, cone margin, activations, K_D iterations and
        times, and the step statistics by active controller.
    """
    return {
        "scenario": name,
        "outcome": result.outcome,
        "wall_s": result.wall_time,
        "simulated_s": float(result.t[-1]),
        "min_cone_margin_N": float(np.min(result.cone_margin)),
        "activations": result.log.activations,
        "ddp": [(a.iterations, a.solve_time) for a in result.log.ddp_activations],
        "steps": step_statistics(result),
        "final_error": result.final_error,
    }


def ddp_subproblem(model: StandingModel, result: StabilizeResult) -> tuple:
    """The first K_D problem of a switching run, rebuilt from the logged state.

    Parameters
    ----------
    model : StandingModel
    result : StabilizeResult
        A switching run with at least one K_D activation.

    Returns
    -------
    tuple of (problem, numpy.ndarray)
        The DDP problem and the actual torques at its start.
    """
    first = result.log.ddp_activations[0]
    k = int(np.argmin(np.abs(result.t - first.time)))
    x, torque = result.x[k], result.torque[k]
    balancing = BalancingController(model)
    u_b = balancing.step(x, np.zeros(1)).torque
    settings = SwitchingSettings()
    target = x + settings.ddp_horizon * PERIOD * model.dynamics(x, u_b)
    actuators = ActuatorModel(30.0, model.torque_limits)
    return fallback_problem(
        model,
        actuators,
        PERIOD,
        np.concatenate([x, torque]),
        target,
        settings.ddp_horizon,
        ConeRows(model, settings.ddp_margin),
        settings.ddp_alpha,
        settings.ddp_control_weight,
    ), torque


def compare_ddp(problem, torque: np.ndarray, repeats: int) -> list:
    """Solve one K_D subproblem with gaitstop's DDP and crocoddyl's box-FDDP.

    Parameters
    ----------
    problem
        From :func:`ddp_subproblem`.
    torque : numpy.ndarray
        The initial guess, held over the horizon.
    repeats : int
        Solves per solver; the median time is reported.

    Returns
    -------
    list of dict
        Per solver: iterations, cost, max cone violation, median time (ms).
        The crocoddyl row is left out when crocoddyl is not installed.
    """
    import gaitstop.ddp.peers as ddp_peers

    try:
        import crocoddyl  # noqa: F401
    except ImportError:
        crocoddyl_available = False
    else:
        crocoddyl_available = True
    initial = np.tile(torque, (problem.horizon, 1))
    solvers = [
        (
            "gaitstop DDP (box, cone rows)",
            lambda: ConstrainedDDP(problem, SolverOptions(max_iterations=30)).solve(initial),
        )
    ]
    if crocoddyl_available:
        solvers.append(
            (
                "crocoddyl box-FDDP (bounds only)",
                lambda: ddp_peers.solve_crocoddyl_box_fddp(problem, initial, 30),
            )
        )
    rows = []
    for name, solve in solvers:
        times = []
        for _ in range(repeats):
            started = time.perf_counter()
            outcome = solve()
            times.append(time.perf_counter() - started)
        us = outcome.us if hasattr(outcome, "us") else outcome[0]
        iterations = outcome.iterations if hasattr(outcome, "iterations") else outcome[1]
        xs = problem.rollout(us)
        violation = ConstrainedDDP(problem).violation(xs, us)
        rows.append(
            {
                "solver": name,
                "iterations": iterations,
                "cost": float(problem.cost(xs, us)),
                "violation": float(violation),
                "median_ms": float(1e3 * np.median(times)),
            }
        )
    return rows


def ddp_alone(
    model: StandingModel, balancing: BalancingController, duration: float, horizon: int
) -> dict:
    """K_D alone: one DDP from the thesis scenario to x* over ``horizon`` steps, then K_B.

    Parameters
    ----------
    model : StandingModel
    balancing : BalancingController
    duration : float
        Simulated time, s.
    horizon : int
        N of the DDP (the thesis: 800).

    Returns
    -------
    dict
        Iterations, status and solve time of the DDP, and the run's outcome,
        wall time and minimum cone margin.
    """
    agent = gaitstop.make_controller(model, "ddp", balancing=balancing, horizon=horizon)
    x0 = gaitstop.scenario_state("thesis", model)
    result = gaitstop.simulate(model, agent, x0, duration=duration, period=PERIOD)
    activation = result.log.ddp_activations[0]
    return {
        "horizon": horizon,
        "iterations": activation.iterations,
        "status": activation.status,
        "solve_s": activation.solve_time,
        "per_iteration_s": activation.solve_time / max(activation.iterations, 1),
        "outcome": result.outcome,
        "wall_s": result.wall_time,
        "min_cone_margin_N": float(np.min(result.cone_margin)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--ddp-horizon", type=int, default=800)
    parser.add_argument("--note", default="", help="a line for the markdown's timing conditions")
    arguments = parser.parse_args()
    warnings.simplefilter("ignore")
    started = time.perf_counter()
    load_before = os.getloadavg()
    clock_before = cpu_clock()
    jobs = [concurrent_jobs()]
    model = gaitstop.load_biped("rabbit")
    balancing = BalancingController(model)
    summary = {"note": arguments.note, "controllers": []}
    results = {}
    for scenario in SCENARIOS:
        for label, controller, latency, settings in RUNS:
            row, result = run_controller(
                model, balancing, scenario, label, controller, latency, settings, arguments.duration
            )
            summary["controllers"].append(row)
            results[scenario, label, latency] = result
            jobs.append(concurrent_jobs())
            print(
                scenario,
                label,
                row["latency"],
                row["outcome"],
                f"median {row['median_us']:.0f} us, max {row['max_us']:.0f} us",
                flush=True,
            )
    clock_runs = cpu_clock()
    summary["scenarios"] = [
        scenario_row(name, results[name, "switching", 0.0]) for name in ("thesis", "hard")
    ]
    hard = results["hard", "switching", 0.0]
    if hard.log.ddp_activations:
        problem, torque = ddp_subproblem(model, hard)
        summary["ddp_subproblem"] = compare_ddp(problem, torque, arguments.repeats)
    else:
        summary["ddp_subproblem"] = []
    print(summary["ddp_subproblem"], flush=True)
    summary["ddp_alone"] = ddp_alone(model, balancing, arguments.duration, arguments.ddp_horizon)
    print(summary["ddp_alone"], flush=True)
    jobs.append(concurrent_jobs())
    summary["machine"] = {
        "machine": platform.machine(),
        "python": platform.python_version(),
        "cores": os.cpu_count(),
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "jobs_seen": jobs,
        "other_cores_controller_runs": other_load(clock_before, clock_runs),
        "other_cores_whole": other_load(clock_before, cpu_clock()),
        "benchmark_wall_s": time.perf_counter() - started,
    }
    write(summary, arguments)


def number(value: float) -> str:
    """A time for the tables: no decimals from 100 up, one from 10, two below."""
    if value >= 100:
        return f"{value:.0f}"
    if value >= 10:
        return f"{value:.1f}"
    return f"{value:.2f}"


def verdict(value: float | None, limit: float, unit: str) -> str:
    """Met or missed, with the measured value and by how much.

    Parameters
    ----------
    value : float or None
        The measurement (None: not measured).
    limit : float
        The goal, an upper bound, in the same unit.
    unit : str
        ``"µs"`` (printed without decimals) or ``"ms"``.

    Returns
    -------
    str
        E.g. ``"met: 126 µs, 74 µs under"`` or
        ``"missed: 1.78 ms, 0.78 ms over (1.8× the goal)"``.
    """
    if value is None:
        return "not measured"
    show = (lambda v: f"{v:.0f}") if unit == "µs" else number
    if value <= limit:
        return f"met: {show(value)} {unit}, {show(limit - value)} {unit} under"
    return (
        f"missed: {show(value)} {unit}, {show(value - limit)} {unit} over "
        f"({number(value / limit)}× the goal)"
    )


def find(rows: list, scenario: str, label: str, latency: str = "instant") -> dict:
    """The row of one (scenario, run label, latency)."""
    return next(
        r for r in rows if (r["scenario"], r["label"], r["latency"]) == (scenario, label, latency)
    )


def pooled_kd(rows: list, label: str) -> dict:
    """K_D activations of both scenarios' runs ``label``, pooled.

    Returns
    -------
    dict
        ``counts`` (activations per scenario), ``median_ms``,
        ``median_iterations`` and ``per_iteration_ms`` (median of time over
        iterations); None where there was no activation.
    """
    runs = [find(rows, scenario, label) for scenario in SCENARIOS]
    times = [t for r in runs for t in r["switching"]["kd_times_ms"]]
    iterations = [i for r in runs for i in r["switching"]["kd_iterations"]]
    return {
        "counts": {r["scenario"]: r["switching"]["kd_activations"] for r in runs},
        "median_ms": float(np.median(times)) if times else None,
        "median_iterations": float(np.median(iterations)) if iterations else None,
        "per_iteration_ms": (
            float(np.median([t / max(i, 1) for t, i in zip(times, iterations)])) if times else None
        ),
    }


def controller_section(summary: dict, arguments: argparse.Namespace) -> list:
    """Markdown of the per-controller runs and the compute-time goals."""
    rows = summary["controllers"]
    machine = summary["machine"]
    before = ", ".join(f"{v:.1f}" for v in machine["load_average_before"])
    after = ", ".join(f"{v:.1f}" for v in machine["load_average_after"])
    checks = machine["jobs_seen"]
    sweep = [w for check in checks for w in check["sweep_workers"]]
    others = sorted({name for check in checks for name in check["others"]})
    busiest = max(len(check["others"]) for check in checks)
    conditions = f"a shared {machine['cores']}-core box"
    if sweep:
        seen = sum(1 for check in checks if check["sweep_workers"])
        conditions += (
            f" that was also running a {max(sweep)}-worker sweep (scripts/sweep_study.py, seen "
            f"at {seen} of {len(checks)} checks)"
        )
    if others:
        seen = sum(1 for check in checks if check["others"])
        conditions += (" and" if sweep else " that was also running") + (
            f" up to {busiest} other Python processes ({', '.join(others)}; seen at {seen} of "
            f"{len(checks)} checks)"
        )
    runs_load = machine.get("other_cores_controller_runs")
    whole_load = machine.get("other_cores_whole")
    quiet = not sweep and not others and (runs_load is None or runs_load < 0.1)
    if sweep or others:
        conditions += " at the time"
    else:
        conditions += f" with no other Python process seen at any of the {len(checks)} checks"
    conditions += (
        " (Python processes checked at the start, after each controller run and at the end)"
    )
    if runs_load is not None:
        conditions += (
            f"; other processes of any kind kept {runs_load:.2f} of its {machine['cores']} cores "
            f"busy on average during the controller runs and {whole_load:.2f} over the whole "
            "benchmark (/proc/stat's busy time less this process's own)"
        )
    lines = [
        f"## Per controller ({arguments.duration:g} s simulated from the hard and thesis "
        "scenarios)",
        "",
        f"Timing conditions: {conditions}; load average, 1/5/15 min: {before} before, "
        f"{after} after. Absolute times {'may be' if quiet else 'are'} inflated, the tails "
        "(p99.9, max) most; "
        'medians are the figures to read. Latency "instant": each command is applied at its '
        'measurement instant; "simulated": after the controller\'s own compute time of that '
        'step (`latency="measured"`). "switching" solves K_D with the Python constrained DDP '
        '(the default), "switching (compiled K_D)" with the compiled iLQR '
        '(`ddp_solver="compiled"`, the cone as barriers).',
    ]
    if summary.get("note"):
        lines += ["", f"Note: {summary['note']}"]
    lines += [
        "",
        "| scenario | controller | latency | outcome | steps | median (µs) | p99 (µs) "
        "| p99.9 (µs) | max (µs) | wall (s) |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        outcome = r["outcome"] + (f" ({r['fall_cause']})" if r["fall_cause"] else "")
        lines.append(
            f"| {r['scenario']} | {r['label']} | {r['latency']} | {outcome} | {r['steps']} "
            f"| {number(r['median_us'])} | {number(r['p99_us'])} | {number(r['p999_us'])} "
            f"| {number(r['max_us'])} | {r['wall_s']:.2f} |"
        )
    lines += [
        "",
        f"The MPC's planner: every replan is {ITERATIONS} iLQR iteration(s), a replan at each "
        f"of the first {STARTUP} control periods (the start-up), then one every "
        f"{REPLAN_STEPS} ms; the "
        "median and max are over all of a run's replans, the start-up median over its first "
        f"{STARTUP}:",
        "",
        "| scenario | latency | replans (iterations) | replan median (ms) | replan max (ms) "
        f"| start-up median, first {STARTUP} (ms) | replanning step median (µs) "
        "| other step median (µs) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r["controller"] != "mpc":
            continue
        p = r["planner"]
        iterations = "/".join(str(i) for i in p["replan_iterations"])
        lines.append(
            f"| {r['scenario']} | {r['latency']} | {p['replans']} ({iterations}) "
            f"| {number(p['replan_median_ms'])} | {number(p['replan_max_ms'])} "
            f"| {number(p['startup_median_ms'])} "
            f"| {number(p['replan_step_median_us'])} | {number(p['other_step_median_us'])} |"
        )
    lines += [
        "",
        "The switching controller, by K_D solver:",
        "",
        "| scenario | controller | K_D solver | K_D activations (iterations) "
        "| K_D median iterations | K_D median (ms) | K_B + K_G steps "
        "| K_B + K_G step median (µs) |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r["controller"] != "switching":
            continue
        s = r["switching"]
        kd = "—" if s["kd_median_ms"] is None else number(s["kd_median_ms"])
        kd_iterations = (
            "—" if s["kd_median_iterations"] is None else f"{s['kd_median_iterations']:g}"
        )
        iterations = ", ".join(str(i) for i in s["kd_iterations"]) or "none"
        lines.append(
            f"| {r['scenario']} | {r['label']} | {s['kd_solver']} "
            f"| {s['kd_activations']} ({iterations}) | {kd_iterations} | {kd} "
            f"| {s['kbkg_steps']} | {number(s['kbkg_median_us'])} |"
        )
    lines += ["", "### Goals", ""]
    runs = [(label, LATENCY_LABELS[lat]) for label, _, lat, _ in RUNS]

    def per_run(key: str, limit: float, scale: float, unit: str) -> list:
        items = []
        for label, latency in runs:
            parts = []
            for scenario in SCENARIOS:
                r = find(rows, scenario, label, latency)
                parts.append(f"{scenario} {verdict(scale * r[key], limit, unit)}")
            items.append(f"  - {label}, {latency} latency: " + "; ".join(parts) + ".")
        return items

    lines.append(f"- Control step median ≤ {GOALS['step_median_us']:.0f} µs:")
    lines += per_run("median_us", GOALS["step_median_us"], 1.0, "µs")
    lines.append(f"- Worst control step ≤ {1e-3 * GOALS['step_worst_us']:g} ms (the maximum):")
    lines += per_run("max_us", 1e-3 * GOALS["step_worst_us"], 1e-3, "ms")
    worst = []
    for label, latency in runs:
        parts = []
        for scenario in SCENARIOS:
            r = find(rows, scenario, label, latency)
            part = f"{scenario} step {r['max_step_index']} (mode {r['max_step_mode']}"
            if r["controller"] == "mpc":
                p = r["planner"]
                part += (
                    f", {'a' if p['max_step_replanned'] else 'no'} replan), worst after the "
                    f"start-up {number(1e-3 * p['max_after_startup_step_us'])} ms, "
                    f"p99 {number(1e-3 * r['p99_us'])} ms"
                )
            else:
                part += ")"
            parts.append(part)
        worst.append(f"    - {label}, {latency} latency: " + "; ".join(parts) + ".")
    lines.append(
        f"  - Where the worst step is, and its mode: an mpc run replans ({ITERATIONS} iLQR "
        f"iteration(s)) at each of its first {STARTUP} steps (the start-up), then at every "
        f"{REPLAN_STEPS}th step "
        f"(the planner table's replanning step), the {REPLAN_STEPS - 1} between running only "
        "the policy and the safety filter; a switching K_D step solves the whole DDP at once "
        "(Python or compiled)."
    )
    lines += worst
    replans = "; ".join(
        f"{r['scenario']} {number(r['planner']['replan_median_ms'])} ms "
        f"(max {number(r['planner']['replan_max_ms'])} ms, start-up median "
        f"{number(r['planner']['startup_median_ms'])} ms)"
        for r in (find(rows, scenario, "mpc") for scenario in SCENARIOS)
    )
    lines.append(
        f"- K_D activation ≤ {GOALS['kd_median_ms']:g} ms median (the activations of both "
        "scenarios pooled, per K_D solver):"
    )
    for label, solver in KD_SOLVERS.items():
        kd = pooled_kd(rows, label)
        counts = ", ".join(f"{scenario} {n}" for scenario, n in kd["counts"].items())
        detail = f"activations {counts}"
        if kd["median_ms"] is not None:
            detail += (
                f"; median {kd['median_iterations']:g} iterations, "
                f"{number(kd['per_iteration_ms'])} ms per iteration"
            )
        lines.append(
            f"  - {solver} ({label}; {detail}): "
            f"{verdict(kd['median_ms'], GOALS['kd_median_ms'], 'ms')}."
        )
    lines.append(
        f"  - The MPC's planner replan, its counterpart ({ITERATIONS} iteration(s)), instant "
        f"latency: median {replans}."
    )
    limit = GOALS["kbkg_median_us"]
    lines.append(f"- K_B + K_G step ≤ {GOALS['kbkg_median_us']:.0f} µs median:")
    for label in KD_SOLVERS:
        medians = {s: find(rows, s, label)["switching"]["kbkg_median_us"] for s in SCENARIOS}
        kbkg = "; ".join(f"{s} {verdict(v, limit, 'µs')}" for s, v in medians.items())
        lines.append(f"  - {label}: {kbkg}.")
    lines.append("")
    return lines


def write(summary: dict, arguments: argparse.Namespace) -> None:
    """Write scripts/results/bench_stabilize.md and .json (or under $GAITSTOP_RESULTS)."""
    machine = summary["machine"]
    lines = [
        "# bench_stabilize: the controllers' compute cost",
        "",
        f"Command: `python scripts/bench_stabilize.py --duration {arguments.duration:g} "
        f"--repeats {arguments.repeats} --ddp-horizon {arguments.ddp_horizon}` "
        f"({machine['benchmark_wall_s'] / 60:.1f} min)",
        f"Machine: {machine['machine']}, {machine['cores']} cores (shared), Python "
        f"{machine['python']}; RABBIT, 1 kHz control, 30/(s+30) actuators, compiled K_B.",
        "",
    ]
    lines += controller_section(summary, arguments)
    lines += [
        f"## The switching controller: runs ({arguments.duration:g} s simulated)",
        "",
        "The switching runs of the table above with the Python K_D (instant latency), in the",
        "detail kept from before the MPC. Goals: K_B + K_G step ≤ 100 µs median; a K_D",
        "activation ≤ 5 ms median; 10 s simulated in ≤ 2 s of wall time.",
        "",
        "| scenario | outcome | wall time (s) | min cone margin (N) | activations "
        "| K_D iterations / ms |",
        "|---|---|---:|---:|---|---|",
    ]
    for row in summary["scenarios"]:
        ddp = ", ".join(f"{i}/{1e3 * t:.0f}" for i, t in row["ddp"]) or "none"
        lines.append(
            f"| {row['scenario']} | {row['outcome']} | {row['wall_s']:.2f} | "
            f"{row['min_cone_margin_N']:.2f} | {row['activations']} | {ddp} |"
        )
    lines += [
        "",
        f"Thesis Table 5.1 (its §5.4 run, MATLAB): {THESIS_TABLE_5_1}; GRF controllers",
        "active 11 times in [0.1, 0.3] s (K_G 6, K_D 5).",
        "",
        "## Compute time per control step (switching, Python K_D, by active controller)",
        "",
        "| scenario | controller | steps | median (µs) | p99 (µs) |",
        "|---|---|---:|---:|---:|",
    ]
    for row in summary["scenarios"]:
        for mode, stats in row["steps"].items():
            lines.append(
                f"| {row['scenario']} | {mode} | {stats['steps']} | {stats['median_us']:.1f} | "
                f"{stats['p99_us']:.1f} |"
            )
    lines += [
        "",
        "## The first K_D subproblem of the hard run, two solvers",
        "",
        "| solver | iterations | cost | max cone violation | median time (ms) |",
        "|---|---:|---:|---:|---:|",
    ]
    for row in summary["ddp_subproblem"]:
        lines.append(
            f"| {row['solver']} | {row['iterations']} | {row['cost']:.4g} | "
            f"{row['violation']:.1e} | {row['median_ms']:.1f} |"
        )
    solvers = {row["solver"].split()[0]: row["median_ms"] for row in summary["ddp_subproblem"]}
    if "crocoddyl" not in solvers:
        lines += ["", 'crocoddyl is not installed (pip install -e ".[bench]"): no peer row.']
    alone = summary["ddp_alone"]
    switching = next(r for r in summary["scenarios"] if r["scenario"] == "thesis")
    lines += [
        "",
        "## K_D alone to the equilibrium (thesis: N = 800, 72 s per iteration)",
        "",
        f"N = {alone['horizon']}: {alone['iterations']} iterations, status {alone['status']}, "
        f"{alone['solve_s']:.1f} s to solve ({alone['per_iteration_s']:.2f} s per iteration); "
        f"run outcome {alone['outcome']}, min cone margin {alone['min_cone_margin_N']:.2f} N. "
        f"The switching run of the same scenario: {switching['wall_s']:.2f} s of wall time in all.",
        "",
    ]
    hard = next(r for r in summary["scenarios"] if r["scenario"] == "hard")
    kb = hard["steps"].get("K_B", {}).get("median_us", float("nan"))
    kg = hard["steps"].get("K_G", {}).get("median_us", float("nan"))
    kg_steps = hard["steps"].get("K_G", {}).get("steps", 0)
    python_kd = pooled_kd(summary["controllers"], "switching")
    compiled_kd = pooled_kd(summary["controllers"], COMPILED_KD)
    kd = python_kd["median_ms"] if python_kd["median_ms"] is not None else float("nan")
    walls = ", ".join(f"{r['scenario']} {r['wall_s']:.2f} s" for r in summary["scenarios"])
    compiled_runs = [
        find(summary["controllers"], r["scenario"], COMPILED_KD) for r in summary["scenarios"]
    ]
    compiled_walls = ", ".join(f"{r['scenario']} {r['wall_s']:.2f} s" for r in compiled_runs)
    if compiled_kd["median_ms"] is None:
        compiled = 'With the compiled K_D (`ddp_solver="compiled"`) K_D never activated.'
    else:
        limit = GOALS["kd_median_ms"]
        compiled = (
            f'With K_D on the compiled iLQR (`ddp_solver="compiled"`, the cone as barriers) the '
            f"median activation is {number(compiled_kd['median_ms'])} ms (≤ 5 ms: "
            f"{'met' if compiled_kd['median_ms'] <= limit else 'missed'}; median "
            f"{compiled_kd['median_iterations']:g} iterations, "
            f"{number(compiled_kd['per_iteration_ms'])} ms per iteration)."
        )
    peer = (
        f"crocoddyl's C++ backward pass solves the same subproblem about "
        f"{solvers['gaitstop'] / solvers['crocoddyl']:.1f}x faster."
        if "crocoddyl" in solvers and "gaitstop" in solvers
        else "(crocoddyl not installed: no peer timing.)"
    )
    lines += [
        "## Goals of the switching controller",
        "",
        f"(The K_G row has only the hard run's {kg_steps} K_G steps; its median moved between "
        "250 and 530 µs",
        "across earlier reruns on this shared machine.)",
        "",
        f"- K_B step median {kb:.1f} µs (≤ 100: {'met' if kb <= 100 else 'missed'}); K_G step "
        f"median {kg:.1f} µs (K_B + K_G ≤ 100: {'met' if kg <= 100 else 'missed'}: a proxsuite "
        "solve plus the Lyapunov-rate and GRF-prediction evaluations from Python).",
        f"- K_D activation median {number(kd)} ms with the Python K_D (≤ 5 ms: "
        f"{'met' if kd <= 5 else 'missed'}; the thesis's were 250-650 ms): a pure-Python DDP of "
        "N = 30 with RK4 Jacobians chained through Pinocchio, "
        f"{number(python_kd['per_iteration_ms'] or float('nan'))} ms per iteration (median); "
        f"{peer} {compiled}",
        f"- {arguments.duration:g} s simulated in {walls} of wall time with the Python K_D, "
        f"{compiled_walls} with the compiled one (≤ 2 s: Python K_D "
        f"{'met' if max(r['wall_s'] for r in summary['scenarios']) <= 2 else 'missed'}, "
        f"compiled K_D {'met' if max(r['wall_s'] for r in compiled_runs) <= 2 else 'missed'}).",
        "",
    ]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_stabilize.json").write_text(json.dumps(summary, indent=2, default=str))
    (RESULTS / "bench_stabilize.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
