"""Planner routes on the same OCP: does one replan keep the constraints at its nodes, and how fast?

Issue 22 asks for a plan whose constraints hold at every node, the route chosen
by measuring on the MPC's own recovery problem. From warm starts the MPC itself
meets (RABBIT post-impact states, the MPC run for a while, then its reference
at the next replan), one replan of each route:

- ``ilqr``: today's planner, one compiled iLQR iteration with relaxed barriers;
- ``sqp-rti μ=…``: one SQP step with every row hard (L1 slacks),
  :class:`gaitstop.control.sqp_rti.RealTimeSQP`, over proxsuite's sparse QP.

Per route: the replan's wall time (median over repeats), the share of plans
with a row below zero at a node (the tightened cone with F_max, joint limits,
clearance), the lowest row, the largest dynamics defect and the QP's
iterations. Writes ``planner_routes.md`` and ``planner_routes.csv``.

Usage: python scripts/planner_routes.py [--per-level 4] [--repeats 3]
"""

from __future__ import annotations

import argparse
import csv
import time
from collections import Counter

import casadi as ca
import numpy as np

from gaitstop.control.mpc_problem import standing_rows, terminal_factor
from gaitstop.control.sqp_rti import RealTimeSQP, SQPSettings
from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.studies.results import results_directory
from gaitstop.sweep.states import post_impact_state

RESULTS = results_directory(__file__)
LEVELS = (0.5, 1.0, 1.5)
CAPTURE_TIMES = (0.05, 0.2, 0.5)
PROXIMALS = (1.0, 100.0)
CROSSING = -1e-3
"""A row below this (per unit weight, rad or height fraction) counts as crossed."""


def warm_starts(biped, mpc, per_level: int):
    """(state label, t, z, xs, us) the MPC would replan from, along its own runs."""
    for level in LEVELS:
        for index in range(per_level):
            x0 = post_impact_state(biped, level, index)
            for capture in CAPTURE_TIMES:
                result = simulate(biped, mpc, x0, duration=capture)
                if result.outcome != "timeout":
                    break
                t = float(result.t[-1])
                z = np.concatenate([result.x[-1] + mpc._turns, mpc.torque])
                xs, us, _ = mpc._reference(t, z)
                yield f"{level:g}/{index}", t, z, xs.copy(), us.copy()


def row_kinds(pieces) -> list[str]:
    """The kind of every constraint row, in the planner's order."""
    return (
        ["cone"] * pieces.cone_rows.numel()
        + ["joint limit"] * pieces.limit_rows.numel()
        + ["clearance"] * pieces.clearance_rows.numel()
    )


def measure(name, replan, start: tuple, linearise, repeats: int, kinds: list[str]) -> dict:
    """Time ``replan(*start)`` (median of ``repeats``) and read its plan's rows and defects."""
    walls = []
    for _ in range(repeats):
        started = time.perf_counter()
        xs, us, iterations = replan(*start)
        walls.append(time.perf_counter() - started)
    linear = linearise(xs, us)
    finite = np.all(np.isfinite(linear.rows))
    return {
        "route": name,
        "wall_ms": 1e3 * float(np.median(walls)),
        "min_row": float(linear.rows.min()) if finite else -np.inf,
        "lowest_kind": kinds[int(np.argmin(linear.rows.min(axis=0)))] if finite else "",
        "lowest_node": 1 + int(np.argmin(linear.rows.min(axis=1))) if finite else -1,
        "defect": float(np.abs(linear.next_states - xs[1:]).max()) if finite else np.inf,
        "iterations": iterations,
    }


QP_SOLVERS = {
    "hpipm": lambda N, nz, nu, nc: {
        "N": N,
        "nx": [nz] * (N + 1),
        "nu": [nu] * N + [0],
        "ng": [0] + [nc] * N,
        "hpipm": {"iter_max": 100},
    },
    "daqp": lambda N, nz, nu, nc: {},
}
"""CasADi's QP plugins timed on the same hard-row QP (HPIPM told the stage structure)."""


def stage_wise_qp(sqp: RealTimeSQP, linear, z, xs, us) -> dict:
    """The replan's QP with every row hard, variables ``(x0, u0, x1, u1, …, xN)`` and rows
    ``(dynamics 0, dynamics 1, rows of node 1, …, rows of node N)``, as HPIPM reads them."""
    N, nz, nu, nc = sqp.horizon, sqp.nz, sqp.nu, sqp.nc
    size = (N + 1) * nz + N * nu

    def x(k):
        return k * (nz + nu) + np.arange(nz)

    def u(k):
        return k * (nz + nu) + nz + np.arange(nu)

    mu, h = sqp.settings.proximal, sqp.intervals
    H, g = np.zeros((size, size)), np.zeros(size)
    for k in range(N):
        H[x(k), x(k)] = h[k] * sqp.state_weight + mu
        H[u(k), u(k)] = h[k] * sqp.command_weight + mu
        g[x(k)] = h[k] * sqp.state_weight * (xs[k] - sqp.z_star)
        g[u(k)] = h[k] * sqp.command_weight * (us[k] - sqp.u_star)
    H[np.ix_(x(N), x(N))] = sqp.terminal + mu * np.eye(nz)
    g[x(N)] = sqp.terminal @ (xs[N] - sqp.z_star)
    blocks, lower, upper = [], [], []
    for k in range(N):
        dynamics = np.zeros((nz, size))
        dynamics[:, x(k)], dynamics[:, u(k)] = linear.A[k], linear.B[k]
        dynamics[:, x(k + 1)] = -np.eye(nz)
        gap = xs[k + 1] - linear.next_states[k]
        blocks.append(dynamics)
        lower.append(gap)
        upper.append(gap)
        if k >= 1:
            rows = np.zeros((nc, size))
            rows[:, x(k)] = linear.row_jacobians[k - 1]
            blocks.append(rows)
            lower.append(-linear.rows[k - 1])
            upper.append(np.full(nc, np.inf))
    rows = np.zeros((nc, size))
    rows[:, x(N)] = linear.row_jacobians[N - 1]
    blocks.append(rows)
    lower.append(-linear.rows[N - 1])
    upper.append(np.full(nc, np.inf))
    lbx, ubx = np.full(size, -np.inf), np.full(size, np.inf)
    lbx[x(0)] = ubx[x(0)] = z - xs[0]
    for k in range(N):
        lbx[u(k)], ubx[u(k)] = -sqp.limits - us[k], sqp.limits - us[k]
    A = np.vstack(blocks)
    return {
        "h": ca.sparsify(ca.DM(H)),
        "g": g,
        "a": ca.sparsify(ca.DM(A)),
        "lba": np.concatenate(lower),
        "uba": np.concatenate(upper),
        "lbx": lbx,
        "ubx": ubx,
    }


def time_qp_solvers(sqp: RealTimeSQP, linear, start: tuple, repeats: int) -> list[dict]:
    """Each CasADi QP plugin on the same stage-wise QP: wall time and success."""
    qp = stage_wise_qp(sqp, linear, *start)
    structure = {"h": qp["h"].sparsity(), "a": qp["a"].sparsity()}
    dims = (sqp.horizon, sqp.nz, sqp.nu, sqp.nc)
    samples = []
    for name, options in QP_SOLVERS.items():
        solver = ca.conic(name, name, structure, {**options(*dims), "error_on_fail": False})
        walls = []
        for _ in range(repeats):
            started = time.perf_counter()
            solver(**qp)
            walls.append(time.perf_counter() - started)
        samples.append(
            {
                "solver": name,
                "wall_ms": 1e3 * float(np.median(walls)),
                "success": bool(solver.stats().get("success", False)),
            }
        )
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-level", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    biped = load_biped("rabbit")
    mpc = make_controller(biped, "mpc")
    pieces = standing_rows(biped, mpc.actuators, mpc.margins, mpc.settings.weights)
    factor = terminal_factor(pieces, mpc.intervals[-1], mpc.settings.weights)
    planners = {
        mu: RealTimeSQP(pieces, factor, mpc.intervals, SQPSettings(proximal=mu)) for mu in PROXIMALS
    }
    linearise = planners[PROXIMALS[0]].linearise
    kinds = row_kinds(pieces)

    def ilqr(z, xs, us):
        gains = np.tile(mpc.lqr_gain, (len(us), 1, 1))
        plan = mpc._improve(z, (xs, us, gains), mpc.parameters)
        return plan[0], plan[1], mpc.settings.iterations

    def sqp_step(sqp):
        def step(z, xs, us):
            sqp.reset()
            result = sqp.iterate(z, xs, us)
            return result.xs, result.us, sqp.qp.results.info.iter

        return step

    routes = {"ilqr": ilqr, **{f"sqp-rti μ={mu:g}": sqp_step(p) for mu, p in planners.items()}}
    rows, qp_rows = [], []
    for label, t, z, xs, us in warm_starts(biped, mpc, arguments.per_level):
        samples = [
            measure(name, route, (z, xs, us), linearise, arguments.repeats, kinds)
            for name, route in routes.items()
        ]
        for sample in samples:
            rows.append({"state": label, "t": round(t, 3), **sample})
        linear = planners[PROXIMALS[-1]].linearise(xs, us)
        for sample in time_qp_solvers(
            planners[PROXIMALS[-1]], linear, (z, xs, us), arguments.repeats
        ):
            qp_rows.append({"state": label, "t": round(t, 3), **sample})
        print(
            label, t, *(f"{s['route']}: {s['wall_ms']:.1f} ms {s['min_row']:.3g}" for s in samples)
        )
    write(rows, qp_rows, arguments)


def write(rows: list[dict], qp_rows: list[dict], arguments) -> None:
    """The CSV of every replan and the summary per route."""
    with open(RESULTS / "planner_routes.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    routes = list(dict.fromkeys(row["route"] for row in rows))
    lines = [
        "# Planner routes on the MPC's OCP (scripts/planner_routes.py)",
        "",
        f"Command: `python scripts/planner_routes.py --per-level {arguments.per_level} "
        f"--repeats {arguments.repeats}`",
        "",
        f"Warm starts: RABBIT post-impact states (levels {', '.join(map(str, LEVELS))} rad/s, "
        f"first {arguments.per_level} of each), the default MPC run to "
        f"{', '.join(map(str, CAPTURE_TIMES))} s while it has not fallen, then its reference "
        f"at the next replan; {len(rows) // len(routes)} warm starts. One replan of each route "
        "from the same warm start; rows are those of nodes 1..N of the plan (the tightened cone "
        f"with F_max per unit weight, joint limits in rad, clearance per height); a row below "
        f"{CROSSING:g} counts as crossed. Wall time is the median of {arguments.repeats} "
        "repeats in one process on a shared 2-core machine.",
        "",
        "| route | replan median (ms) | replan p90 (ms) | plans crossing a row | lowest row "
        "(median) | crossed rows by kind | largest defect (median) | QP iterations (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for route in routes:
        mine = [row for row in rows if row["route"] == route]
        walls = np.array([row["wall_ms"] for row in mine])
        lowest = np.array([row["min_row"] for row in mine])
        defects = np.array([row["defect"] for row in mine])
        iterations = np.array([row["iterations"] for row in mine])
        crossing = int(np.sum(lowest < CROSSING))
        kinds = Counter(row["lowest_kind"] for row in mine if row["min_row"] < CROSSING)
        by_kind = ", ".join(f"{kind} {count}" for kind, count in sorted(kinds.items())) or "none"
        lines.append(
            f"| {route} | {np.median(walls):.2f} | {np.percentile(walls, 90):.2f} | "
            f"{crossing}/{len(mine)} | {np.median(lowest):.3g} | {by_kind} | "
            f"{np.median(defects):.3g} | "
            f"{np.median(iterations):.0f} |"
        )
    lines += [
        "",
        f"## The QP alone: CasADi's plugins on the same QP (hard rows, μ = {PROXIMALS[-1]:g})",
        "",
        "The QP of the sqp-rti replan without slacks, stage-wise (HPIPM is told the stage "
        "structure), from the same warm starts; one call each, median of the repeats.",
        "",
        "| QP solver | median (ms) | p90 (ms) | solved |",
        "|---|---|---|---|",
    ]
    for solver in QP_SOLVERS:
        mine = [row for row in qp_rows if row["solver"] == solver]
        walls = np.array([row["wall_ms"] for row in mine])
        solved = sum(row["success"] for row in mine)
        lines.append(
            f"| {solver} | {np.median(walls):.2f} | {np.percentile(walls, 90):.2f} | "
            f"{solved}/{len(mine)} |"
        )
    (RESULTS / "planner_routes.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
