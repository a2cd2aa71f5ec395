"""Thesis §5.4, Lemma 4 (eq. 119): ψ = min V on the circle C1 around (0, m g).

For RABBIT, R̂ = 84.67 N, F_max = 700 N: checks that C1 lies inside the
friction triangle and computes ψ with the correct P (AᵀP + PA = −Q) and with
the thesis's eq. 118 P, against the thesis's ψ = 0.57.

Writes scripts/results/lemma4.md. Usage: python scripts/lemma4_psi.py [--starts 12]
"""

from __future__ import annotations

import argparse

import numpy as np

import gaitstop
from gaitstop.analysis import lemma4
from gaitstop.control.balancing import BalancingController
from gaitstop.control.lyapunov import output_dynamics_matrix, thesis_lyapunov_matrix
from gaitstop.studies.results import results_directory

RESULTS = results_directory(__file__)
RADIUS = 84.67


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=12, help="seeded IPOPT starts")
    starts = parser.parse_args().starts
    rabbit = gaitstop.load_biped("rabbit")
    controller = BalancingController(rabbit)
    thesis_p = thesis_lyapunov_matrix(output_dynamics_matrix(2, 120.0, 74.0, 15.0), np.eye(6))
    correct = lemma4(controller, RADIUS, starts=starts)
    thesis = lemma4(controller, RADIUS, P=thesis_p, starts=starts)
    command = "python scripts/lemma4_psi.py" + (f" --starts {starts}" if starts != 12 else "")
    lines = [
        "# Lemma 4 on RABBIT",
        "",
        f"Command: `{command}`",
        "",
        f"C1: centre (0, {rabbit.total_mass * rabbit.gravity:.1f}) N, radius {RADIUS} N; inside "
        f"the triangle (F_max = 700 N): {correct.circle_inside_triangle}, clearance "
        f"{correct.clearance:.2f} N.",
        "",
        f"| P | ψ (gaitstop, IPOPT, {starts} seeded starts) | thesis ψ |",
        "|---|---:|---:|",
        f"| correct, AᵀP + PA = −I | {correct.psi:.4f} | |",
        f"| thesis eq. 118, AP + PAᵀ = −I | {thesis.psi:.4f} | 0.57 |",
        "",
        "gaitstop's RABBIT inertias are RABBIT's published ones (the thesis's are",
        "unpublished), so ψ cannot match exactly; with eq. 118's P, V is not a Lyapunov",
        "function of the output dynamics, so its ψ certifies nothing.",
    ]
    (RESULTS / "lemma4.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
