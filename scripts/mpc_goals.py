"""Issue 10's goals for the MPC against the committed measurements: met or missed, by how much.

Reads the committed results (nothing is simulated): the sweeps
``sweep_<robot>.csv`` (basin against the oracle, robustness, MuJoCo,
settling), ``bench_stabilize.json`` (control step times) and
``bench_kd.json`` (K_D activation times). Each goal is a line with the
measured figure, the verdict and the shortfall; the analysis behind each
miss (what was tried and what would close it) follows the table.

Writes scripts/results/mpc_goals.md.
Usage: python scripts/mpc_goals.py
"""

from __future__ import annotations

import json
import statistics

from gaitstop.studies.results import results_directory
from gaitstop.sweep import ORACLE, nominal_start, read_table
from gaitstop.sweep.report import pinned_successes_on_mujoco

RESULTS = results_directory(__file__)
LEVELS = ("0.25", "0.5", "1.0", "1.5", "2.0")
ROBOTS = ("rabbit", "acrobot", "chain4")
ROBUSTNESS_GOALS = ("mass-10", "mass+10", "delay-5", "mu-0.25", "noise-1e-3", "latency-measured")
ANALYSIS = """## Why the misses, and what would close them

- **The basin since the ground-strike check.** The sweeps are rerun with
  runs that put a joint below the ground counted as falls and the MPC's
  planner keeping every joint above it (barrier rows). Before, the basin
  goal looked met on RABBIT (96-100%) because a recovery could fold the
  chain through the floor; now 77 of the MPC's 300 nominal RABBIT runs still
  end in a ground strike (the barriers are not hard constraints: from the
  straight-line start the plan folds the chain and the one-iteration
  replans follow it), and on chain4 most runs slip. What would close it:
  hard clearance in the plan (an oracle-like start plan, as the gait
  termination uses, or constraint rows the iLQR keeps).
- **The denominator is short.** These basin rates count the states the
  sweep's oracle (its quick search) found a plan for. Today's oracle, with
  the sampled-plan check and the thorough second search, finds plans for
  14 of 40 of the RABBIT states that one left unknown, and the MPC
  recovers 1 of those 14: extrapolated per level, the MPC's RABBIT basin is
  far below the figures above (`oracle_strength_rabbit.md`); the sweeps'
  oracle stage rerun with it is what would replace them.
- **What bounds the basin** (`basin_bounds_rabbit.md`, 12 of the MPC's
  misses on oracle-recoverable states, one limitation lifted at a time):
  more iterations per replan (2 → 3 of 12), a converged short-horizon plan
  (3) or a longer horizon (2) barely help; the nearest of a 91-plan library
  as the start plan gives 4; the oracle's plan from the very state, inside
  the MPC's own cone and clearance, 5 (and such a plan exists for 9). The
  same plan usable only 0.05 s into the run gives 4, 0.2 s in 2: what would
  close the basin is a start plan from the actual state within about 50 ms
  (the oracle takes seconds per state), or a library dense enough near the
  basin's edge to be that plan.
- **MuJoCo (RABBIT).** 9 of the 107 pinned successes fail in MuJoCo: 6 by
  ground strike, 2 by lift-off, 1 stalls (the 5 mm sphere foot rolls and the
  plan, made for the pinned point, passes close to the ground and the cone).
- **Other robots.** The acrobot and chain4 run with RABBIT's weights, grid
  and start-up; their misses (the acrobot's by F_N > F_max, chain4's by
  slip) and their weak robustness ask for per-robot weights, time scales
  and margins, which is issue 11. Their mu-0.25 rows are a 0.6 → 0.25
  friction error, far beyond the 0.05 the margins allow for.
- **Worst control step; K_B + K_G.** One step in three replans (one
  iteration, 0.5-0.7 ms with the rest of the step on this machine); the
  medians stay under 200 µs, but the maxima (1.2-6.7 ms) and p99.9
  (0.8-2.1 ms) are replans hit by load spikes of a shared 2-core virtual
  machine: bench_stabilize.md records the conditions, and the same script
  measured 0.63-0.95 ms worst steps (one-iteration replans every 5 ms) and a
  63-69 µs K_B + K_G median on a quieter hour. A hard 1 ms bound needs the
  iteration split over periods (or a real-time machine).
- **K_D in `"switching"`.** The compiled K_D meets its goal over 30 sweep
  states (bench_kd.md); the Python K_D, still the default because the
  committed sweeps measure the switching controller with it, does not.
"""


def _rows(robot: str) -> list[dict]:
    return [r for r in read_table(RESULTS / f"sweep_{robot}.csv") if r["outcome"] != "error"]


def _nominal(rows: list[dict], controller: str) -> list[dict]:
    return [
        r
        for r in rows
        if r["controller"] == controller and r["plant"] == "pinned" and nominal_start(r)
    ]


def _recoverable(rows: list[dict]) -> set:
    return {(r["level"], r["index"]) for r in _nominal(rows, ORACLE) if r["success"] == "True"}


def _verdict(value: float, goal: float, unit: str, larger_is_better: bool = True) -> str:
    met = value >= goal if larger_is_better else value <= goal
    if met:
        return "met"
    gap = goal - value if larger_is_better else value - goal
    return f"missed by {gap:.2g} {unit}"


def _witnessed(rows: list[dict]) -> set:
    """The oracle's plans and every controller's nominal recoveries (each proves a state
    recoverable)."""
    recovered = {
        (r["level"], r["index"])
        for controller in {r["controller"] for r in rows} - {ORACLE}
        for r in _nominal(rows, controller)
        if r["success"] == "True"
    }
    return _recoverable(rows) | recovered


def _successes_on(rows: list[dict], controller: str, states: set, level: str) -> tuple[int, int]:
    runs = [
        r
        for r in _nominal(rows, controller)
        if (r["level"], r["index"]) in states and r["level"] == level
    ]
    return sum(r["success"] == "True" for r in runs), len(runs)


def _sizes(kind: str) -> str:
    """Per robot, the sweep's states per level (``"states"``: the oracle's verdicts at the
    lowest level) or the MPC's perturbed states at the lowest level (``"perturbed"``)."""
    words = []
    for robot in ROBOTS:
        rows = [r for r in _rows(robot) if r["level"] == LEVELS[0] and r["plant"] == "pinned"]
        if kind == "states":
            count = len({r["index"] for r in _nominal(rows, ORACLE)})
        else:
            perturbed = [r for r in rows if r["controller"] == "mpc"]
            count = len({r["index"] for r in perturbed if r["perturbation"] != "nominal"})
        words.append(f"{count} for {robot}")
    return ", ".join(words)


def basin_lines(robot: str) -> list[str]:
    """Success on the oracle-recoverable states per level, MPC beside switching, and on the
    witnessed recoverable ones."""
    rows = _rows(robot)
    recoverable, witnessed = _recoverable(rows), _witnessed(rows)
    lines = []
    for level in LEVELS:
        ok, n = _successes_on(rows, "mpc", recoverable, level)
        ok_s, n_s = _successes_on(rows, "switching", recoverable, level)
        ok_w, n_w = _successes_on(rows, "mpc", witnessed, level)
        if not n:
            continue
        rate = 100.0 * ok / n
        lines.append(
            f"| {robot} basin at {level} rad/s | ≥ 95% of oracle-recoverable | {ok}/{n} "
            f"({rate:.0f}%; switching {ok_s}/{n_s}; witnessed recoverable {ok_w}/{n_w}) "
            f"| {_verdict(rate, 95.0, 'points')} |"
        )
    return lines


def robustness_lines(robot: str) -> list[str]:
    """Share of the MPC's nominal successes kept under each goal perturbation."""
    rows = [r for r in _rows(robot) if r["controller"] == "mpc" and r["plant"] == "pinned"]
    perturbed = {(r["level"], r["index"]) for r in rows if r["perturbation"] != "nominal"}
    nominal = {
        (r["level"], r["index"])
        for r in rows
        if r["perturbation"] == "nominal"
        and r["success"] == "True"
        and (r["level"], r["index"]) in perturbed
    }
    lines = []
    for perturbation in ROBUSTNESS_GOALS:
        kept = [
            r
            for r in rows
            if r["perturbation"] == perturbation and (r["level"], r["index"]) in nominal
        ]
        if not kept:
            continue
        ok = sum(r["success"] == "True" for r in kept)
        rate = 100.0 * ok / len(kept)
        lines.append(
            f"| {robot} {perturbation} | ≥ 90% of nominal successes kept | {ok}/{len(kept)} "
            f"({rate:.1f}%) | {_verdict(rate, 90.0, 'points')} |"
        )
    return lines


def mujoco_and_settling_lines(robot: str) -> list[str]:
    """MuJoCo slip on the pinned successes, and the median settling time."""
    rows = _rows(robot)
    mujoco = [r for r in pinned_successes_on_mujoco(rows) if r["controller"] == "mpc"]
    lines = []
    if mujoco:
        ok = sum(r["success"] == "True" for r in mujoco)
        lines.append(
            f"| {robot} MuJoCo | slip < 1 mm on every pinned success | {ok}/{len(mujoco)} "
            f"| {'met' if ok == len(mujoco) else f'missed by {len(mujoco) - ok} run(s)'} |"
        )
    settle = [float(r["settling_s"]) for r in _nominal(rows, "mpc") if r["settling_s"]]
    if settle:
        median = statistics.median(settle)
        lines.append(
            f"| {robot} settling | median ≤ 5 s | {median:.2f} s (n = {len(settle)}) "
            f"| {_verdict(median, 5.0, 's', larger_is_better=False)} |"
        )
    return lines


def timing_lines() -> list[str]:
    """Control step and K_D times from the benchmarks."""
    lines = []
    bench = RESULTS / "bench_stabilize.json"
    if bench.is_file():
        runs = json.loads(bench.read_text())["controllers"]
        mpc = [r for r in runs if r["label"] == "mpc"]
        median = max(r["median_us"] for r in mpc)
        lines.append(
            f"| control step median (mpc, worst scenario) | ≤ 200 µs | {median:.0f} µs "
            f"| {_verdict(median, 200.0, 'µs', larger_is_better=False)} |"
        )
        for latency in ("instant", "simulated"):
            worst = max(r["max_us"] for r in mpc if r["latency"] == latency) / 1e3
            lines.append(
                f"| control step worst (mpc, latency {latency}) | ≤ 1 ms | {worst:.2f} ms "
                f"| {_verdict(worst, 1.0, 'ms', larger_is_better=False)} |"
            )
        kbkg = [
            r["switching"]["kbkg_median_us"]
            for r in runs
            if r["label"] == "switching" and r.get("switching")
        ]
        if kbkg:
            lines.append(
                f"| K_B + K_G step median | ≤ 100 µs | {max(kbkg):.0f} µs "
                f"| {_verdict(max(kbkg), 100.0, 'µs', larger_is_better=False)} |"
            )
    kd = RESULTS / "bench_kd.json"
    if kd.is_file():
        summaries = json.loads(kd.read_text())["summaries"]
        for solver, figures in summaries.items():
            if figures.get("activations"):
                value = figures["median_ms"]
                verdict = _verdict(value, 5.0, "ms", larger_is_better=False)
                lines.append(
                    f"| K_D activation median ({solver}, {figures['activations']} activations) "
                    f"| ≤ 5 ms | {value:.2f} ms | {verdict} |"
                )
    return lines


def main() -> None:
    table = ["| goal | target | measured | verdict |", "|---|---|---|---|"]
    for robot in ROBOTS:
        table += basin_lines(robot)
    for robot in ROBOTS:
        table += robustness_lines(robot)
    for robot in ROBOTS:
        table += mujoco_and_settling_lines(robot)
    table += timing_lines()
    lines = [
        "# Issue 10's goals for the MPC, against the committed measurements",
        "",
        "Produced by `python scripts/mpc_goals.py` from `sweep_<robot>.csv`, "
        "`bench_stabilize.json` and `bench_kd.json` (see those files for how each was "
        "measured). Basin: success on the states the recoverability oracle finds a plan "
        f"for (states per level: {_sizes('states')}); witnessed recoverable: those and "
        "the states any controller recovered (each proves its state recoverable). "
        "Robustness: of the states the MPC recovers nominally among the perturbed ones "
        f"(per level of the two lowest: {_sizes('perturbed')}), how many it still recovers. "
        "The acrobot's and chain4's μ is 0.6, so their mu-0.25 row is a far larger error "
        "than RABBIT's 0.3 → 0.25.",
        "",
        *table,
        "",
        ANALYSIS,
    ]
    (RESULTS / "mpc_goals.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
