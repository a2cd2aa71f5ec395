"""Thesis Fig. 3.3: blocked regions of the velocity space (U(x) = ∅).

For RABBIT at the thesis's configuration q = (−0.69, 0.87, −0.69) and at a
configuration near upright, classifies a grid of velocities (q̇0, q̇1, q̇2)
as blocked or not (torque limits ±200 N m, F_max = 700 N), draws slices at
fixed q̇2 and a 3-D scatter, and prints the blocked fraction; does the same
for the 2-link chain on a (q̇0, q̇1) grid. Note: q0 = −0.69 is not near
upright, despite the thesis's text: link 0 points 40° below the horizontal.

Writes scripts/results/figures/fig3_3_*.png and scripts/results/fig3_3.md.
Usage: python scripts/fig3_3_blocked_regions.py [--points 41] [--speed 8]
"""

from __future__ import annotations

import argparse
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gaitstop  # noqa: E402
from gaitstop.analysis import blocked_regions  # noqa: E402
from gaitstop.studies.results import results_directory  # noqa: E402
from gaitstop.viz.stick_figure import draw_configuration  # noqa: E402

RESULTS = results_directory(__file__)


def grid(points: int, speed: float, dimension: int) -> tuple[np.ndarray, np.ndarray]:
    axis = np.linspace(-speed, speed, points)
    mesh = np.meshgrid(*([axis] * dimension), indexing="ij")
    return axis, np.stack([m.ravel() for m in mesh], axis=1)


def limits_text(model) -> str:
    """What "blocked" means for this model, written into the figure."""
    cone = model.friction_cone
    cap = f"0 ≤ F_N ≤ {cone.f_max:g} N" if np.isfinite(cone.f_max) else "F_N ≥ 0"
    return (
        f"red: U(x) = ∅, no torque within ±{model.torque_limits.max():g} N m keeps the GRF in"
        f" the cone (μ = {cone.mu:g}, {cap}) at the next instant; white: admissible torques exist"
    )


def draw_rabbit(model, label, q, blocked, axis, path):
    points = axis.size
    cube = blocked.reshape(points, points, points)
    figure = plt.figure(figsize=(16, 4.4), layout="constrained")
    draw_configuration(figure.add_subplot(1, 5, 1), model, q, f"RABBIT at q ({label})")
    for index, k in enumerate([0, points // 2, points - 1]):
        axes = figure.add_subplot(1, 5, index + 2)
        axes.imshow(
            cube[:, :, k].T,
            origin="lower",
            extent=[axis[0], axis[-1], axis[0], axis[-1]],
            cmap="Reds",
            vmin=0,
            vmax=1,
        )
        axes.set_title(f"slice q̇2 = {axis[k]:.1f} rad/s")
        axes.set_xlabel("q̇0 (rad/s)")
        axes.set_ylabel("q̇1 (rad/s)")
    axes = figure.add_subplot(1, 5, 5, projection="3d")
    _, velocities = grid(points, axis[-1], 3)
    chosen = velocities[blocked]
    if chosen.size:
        step = max(1, chosen.shape[0] // 4000)
        axes.scatter(*chosen[::step].T, s=2, c="r", alpha=0.3)
    axes.set_xlabel("q̇0")
    axes.set_ylabel("q̇1")
    axes.set_zlabel("q̇2", labelpad=-2)
    axes.set_title("blocked velocities")
    figure.suptitle(
        f"Thesis Fig. 3.3: RABBIT at q = {np.round(q, 3).tolist()} rad ({label}), velocities"
        f" in ±{axis[-1]:g} rad/s: blocked {blocked.mean():.1%}\n{limits_text(model)}",
        fontsize=10,
    )
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=41)
    parser.add_argument("--speed", type=float, default=8.0)
    arguments = parser.parse_args()
    (RESULTS / "figures").mkdir(parents=True, exist_ok=True)
    rabbit = gaitstop.load_biped("rabbit")
    configurations = {
        "thesis configuration": np.array([-0.69, 0.87, -0.69]),
        "near upright": rabbit.equilibrium[:3] + np.array([0.1, -0.1, 0.1]),
    }
    axis, velocities = grid(arguments.points, arguments.speed, 3)
    lines = [
        "# Thesis Fig. 3.3: blocked regions",
        "",
        f"Command: `python scripts/fig3_3_blocked_regions.py --points {arguments.points} "
        f"--speed {arguments.speed}`",
        "",
        "| robot | configuration q | grid | blocked fraction | time (s) |",
        "|---|---|---|---:|---:|",
    ]
    for index, (label, q) in enumerate(configurations.items()):
        started = time.perf_counter()
        blocked = blocked_regions(rabbit, q, velocities)
        elapsed = time.perf_counter() - started
        name = f"fig3_3_rabbit_{index}.png"
        draw_rabbit(rabbit, label, q, blocked, axis, RESULTS / "figures" / name)
        lines.append(
            f"| rabbit | {np.round(q, 3).tolist()} ({label}) | {arguments.points}³ in "
            f"±{arguments.speed} rad/s | {blocked.mean():.2%} | {elapsed:.2f} |"
        )
        lines.append("")
        lines.append(f"![{label}](figures/{name})")
        lines.append("")
    acrobot = gaitstop.load_biped("acrobot")
    axis2, velocities2 = grid(arguments.points, arguments.speed, 2)
    q = acrobot.equilibrium[:2] + np.array([0.1, -0.2])
    started = time.perf_counter()
    blocked = blocked_regions(acrobot, q, velocities2)
    elapsed = time.perf_counter() - started
    figure, (drawing, axes) = plt.subplots(1, 2, figsize=(10, 4.8), layout="constrained")
    draw_configuration(drawing, acrobot, q, "2-link chain at q")
    axes.imshow(
        blocked.reshape(arguments.points, arguments.points).T,
        origin="lower",
        extent=[axis2[0], axis2[-1], axis2[0], axis2[-1]],
        cmap="Reds",
        vmin=0,
        vmax=1,
    )
    axes.set_xlabel("q̇0 (rad/s)")
    axes.set_ylabel("q̇1 (rad/s)")
    axes.set_title(f"blocked {blocked.mean():.1%} of ±{arguments.speed:g} rad/s")
    figure.suptitle(
        f"2-link chain at q = {np.round(q, 3).tolist()} rad\n{limits_text(acrobot)}", fontsize=9
    )
    figure.savefig(RESULTS / "figures" / "fig3_3_acrobot.png", dpi=100)
    plt.close(figure)
    lines += [
        f"| acrobot | {np.round(q, 3).tolist()} | {arguments.points}² in ±{arguments.speed} "
        f"rad/s | {blocked.mean():.2%} | {elapsed:.2f} |",
        "",
        "![acrobot](figures/fig3_3_acrobot.png)",
        "",
        "The thesis's configuration has q0 = −0.69 rad: link 0 points 40° below the",
        "horizontal, not near upright as the text says.",
    ]
    (RESULTS / "fig3_3.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
