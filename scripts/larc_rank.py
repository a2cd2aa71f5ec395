"""Thesis §3.5 (eq. 37): the Lie algebra rank condition on a grid of states around x*.

Evaluates rank{ad_f^i g_j : i ≤ k} for k = 1, 2, 3 on RABBIT, on a seeded
grid of states near the equilibrium (configurations within ±0.3 rad, half of
them with q̇ = 0), reports where the rank is below 2n = 6, and times the
construction and the evaluation. (The thesis stopped at k = 2 for speed.)

Writes scripts/results/larc.md. Usage: python scripts/larc_rank.py [--states 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import gaitstop
from gaitstop.analysis.larc import standing_distribution
from gaitstop.studies.results import results_directory

RESULTS = results_directory(__file__)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=200)
    arguments = parser.parse_args()
    rabbit = gaitstop.load_biped("rabbit")
    rng = np.random.default_rng(0)
    half = arguments.states // 2
    configurations = rabbit.equilibrium[:3] + rng.uniform(-0.3, 0.3, (arguments.states, 3))
    velocities = np.vstack([np.zeros((half, 3)), rng.uniform(-2, 2, (arguments.states - half, 3))])
    states = np.hstack([configurations, velocities])
    summary = {}
    lines = [
        "# LARC on RABBIT around x*",
        "",
        f"Command: `python scripts/larc_rank.py --states {arguments.states}`",
        "",
        "| order k | fields | build (s) | per state (ms) | full rank at q̇ = 0 | "
        "full rank at q̇ ≠ 0 | smallest singular value, q̇ ≠ 0 (median) |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for order in (1, 2, 3):
        started = time.perf_counter()
        distribution = standing_distribution(rabbit, order)
        build = time.perf_counter() - started
        started = time.perf_counter()
        results = [distribution.evaluate(x) for x in states]
        per_state = (time.perf_counter() - started) / len(states)
        full = np.array([r.full_rank for r in results])
        summary[order] = (full[:half].mean(), full[half:].mean())
        smallest = np.array(
            [r.singular_values[min(5, r.singular_values.size - 1)] for r in results]
        )
        lines.append(
            f"| {order} | {len(distribution.field_names)} | {build:.2f} | {1e3 * per_state:.2f} | "
            f"{full[:half].sum()}/{half} | {full[half:].sum()}/{arguments.states - half} | "
            f"{np.median(smallest[half:]):.2e} |"
        )
    lines += [
        "",
        "(Smallest singular value: the 6th, or the last one when there are fewer fields.)",
        "",
    ]
    for order, (at_rest, moving) in summary.items():
        lines.append(
            f"- k = {order}: full rank at {at_rest:.0%} of the states with q̇ = 0 and "
            f"{moving:.0%} of those with q̇ ≠ 0."
        )
    lines += [
        "",
        "The thesis (k ≤ 2) says the rank drops only at q̇ = 0; the k = 3 row shows",
        "whether the third bracket restores it there.",
    ]
    (RESULTS / "larc.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
