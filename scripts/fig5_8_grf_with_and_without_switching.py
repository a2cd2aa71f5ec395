"""Thesis Fig. 5.8: the GRF with and without the switching controller.

Reproduces Fig. 5.8's comparison on RABBIT from the ``hard`` scenario (the
thesis used its §5.4 state; with gaitstop's RABBIT parameters K_B alone keeps
the GRF inside the cone there, so that state shows no difference, see
``gaitstop.recovery.scenarios``). Both runs keep the foot pinned after a contact loss
(``stop_on_contact_loss=False``) so the K_B-only force path can be drawn.

Writes scripts/results/figures/fig5_8_grf.png and scripts/results/fig5_8.md.
Usage: python scripts/fig5_8_grf_with_and_without_switching.py [--duration 3]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import gaitstop
from gaitstop.control.balancing import BalancingController
from gaitstop.studies.results import results_directory
from gaitstop.viz.figures import plot_grf_path

RESULTS = results_directory(__file__)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    arguments = parser.parse_args()
    warnings.simplefilter("ignore")
    rabbit = gaitstop.load_biped("rabbit")
    balancing = BalancingController(rabbit)
    x0 = gaitstop.scenario_state("hard", rabbit)
    runs = {}
    for label, controller in (
        ("with switching (Algorithm 1)", "switching"),
        ("K_B only (without switching)", "balancing"),
    ):
        runs[label] = gaitstop.stabilize(
            rabbit,
            x0,
            controller=controller,
            duration=arguments.duration,
            stop_on_contact_loss=False,
            balancing=balancing,
        )
    figure = plot_grf_path(runs, rabbit.friction_cone, RESULTS / "figures" / "fig5_8_grf.png")
    lines = [
        "# Thesis Fig. 5.8 on the hard scenario",
        "",
        "Command: `python scripts/fig5_8_grf_with_and_without_switching.py "
        f"--duration {arguments.duration}`",
        "",
        "| run | steps outside the cone | min cone margin (N) | max abs(F_T/F_N) |",
        "|---|---:|---:|---:|",
    ]
    for label, result in runs.items():
        ratio = np.max(np.abs(result.grf[:, 0] / result.grf[:, 1]))
        lines.append(
            f"| {label} | {int(np.sum(result.cone_margin < 0))} | "
            f"{np.min(result.cone_margin):.2f} | {ratio:.3f} |"
        )
    lines += ["", f"![Fig. 5.8](figures/{figure.name})", ""]
    (RESULTS / "fig5_8.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
