"""The thesis's §5.4 figures for a :class:`~gaitstop.stabilize.StabilizeResult`.

- :func:`plot_joints` — joint angles and velocities (Fig. 5.7);
- :func:`plot_grf_path` — the GRF in the (F_T, F_N) plane with the friction
  triangle and F_max (Fig. 5.8);
- :func:`plot_torques` — commanded and actual joint torques (Fig. 5.9);
- :func:`plot_lyapunov` — V(t) with the active controller shaded (Fig. 5.5).

Every function draws on a headless backend and writes a PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gaitstop.contact.friction_cone import FrictionCone  # noqa: E402

MODE_COLOURS = {
    "K_B": "#4c72b0",
    "K_G": "#dd8452",
    "K_D": "#c44e52",
    "MPC": "#55a868",
    "filter": "#8172b3",
    "plan": "#937860",
}


def _save(figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_joints(result, path: Path) -> Path:
    """Joint angles and velocities against time (Fig. 5.7)."""
    n = result.x.shape[1] // 2
    figure, (angles, velocities) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(n):
        angles.plot(result.t, result.x[:, i], label=f"q{i}")
        angles.axhline(result.equilibrium[i], color="grey", linewidth=0.6, linestyle=":")
        velocities.plot(result.t, result.x[:, n + i], label=f"q̇{i}")
    angles.set_ylabel("angle (rad)")
    velocities.set_ylabel("velocity (rad/s)")
    velocities.set_xlabel("time (s)")
    angles.legend(ncol=n, fontsize=8)
    velocities.legend(ncol=n, fontsize=8)
    angles.set_title("Joint angles and velocities (thesis Fig. 5.7)")
    return _save(figure, path)


def draw_friction_triangle(axes, cone: FrictionCone, f_max: float) -> None:
    """The cone |F_T| ≤ μ F_N cut at F_max, in the (F_T, F_N) plane."""
    top = f_max
    axes.fill(
        [0.0, cone.mu * top, -cone.mu * top],
        [0.0, top, top],
        color="#55a868",
        alpha=0.12,
        label=f"friction cone (μ = {cone.mu}), F_N ≤ {top:.0f} N",
    )
    axes.plot([0.0, cone.mu * top, -cone.mu * top, 0.0], [0.0, top, top, 0.0], color="#55a868")


def plot_grf_path(results: dict, cone: FrictionCone, path: Path) -> Path:
    """GRF paths in the (F_T, F_N) plane, one panel per labelled result (Fig. 5.8)."""
    figure, panels = plt.subplots(1, len(results), figsize=(5.5 * len(results), 5), squeeze=False)
    for axes, (label, result) in zip(panels[0], results.items()):
        f_max = cone.f_max if np.isfinite(cone.f_max) else 1.2 * np.max(result.grf[:, 1])
        draw_friction_triangle(axes, cone, f_max)
        outside = result.cone_margin < 0.0
        axes.plot(result.grf[:, 0], result.grf[:, 1], color="k", linewidth=1.0, label="GRF")
        if outside.any():
            axes.plot(
                result.grf[outside, 0],
                result.grf[outside, 1],
                "r.",
                markersize=3,
                label=f"outside the cone ({int(outside.sum())} steps)",
            )
        axes.plot(*result.grf[0], "o", color="#4c72b0", label="start")
        axes.set_xlabel("F_T (N)")
        axes.set_ylabel("F_N (N)")
        axes.set_title(label)
        axes.legend(fontsize=8, loc="lower right")
        span = max(np.max(np.abs(result.grf[:, 0])), cone.mu * np.median(result.grf[:, 1])) * 1.6
        axes.set_xlim(-span, span)
        axes.set_ylim(0.0, max(np.max(result.grf[:, 1]) * 1.15, 1.0))
    figure.suptitle("Ground reaction force (thesis Fig. 5.8)")
    return _save(figure, path)


def plot_torques(result, path: Path) -> Path:
    """Commanded and actual joint torques against time (Fig. 5.9)."""
    figure, axes = plt.subplots(figsize=(8, 4))
    for j in range(result.command.shape[1]):
        line = axes.plot(result.t, result.torque[:, j], label=f"τ{j + 1} actual")[0]
        axes.plot(
            result.t,
            result.command[:, j],
            color=line.get_color(),
            linestyle="--",
            linewidth=0.8,
            label=f"u{j + 1} commanded",
        )
    axes.set_xlabel("time (s)")
    axes.set_ylabel("torque (N m)")
    axes.legend(fontsize=8, ncol=2)
    axes.set_title("Joint torques (thesis Fig. 5.9)")
    return _save(figure, path)


def plot_lyapunov(result, path: Path) -> Path:
    """V(t) on a log scale with the active controller shaded (Fig. 5.5)."""
    figure, axes = plt.subplots(figsize=(8, 4))
    axes.semilogy(result.t, np.maximum(result.lyapunov, 1e-12), color="k", linewidth=1.0)
    changes = np.flatnonzero(result.mode[1:] != result.mode[:-1]) + 1
    edges = np.concatenate([[0], changes, [result.t.size - 1]])
    shown = set()
    for start, end in zip(edges[:-1], edges[1:]):
        mode = result.mode[start]
        axes.axvspan(
            result.t[start],
            result.t[end],
            color=MODE_COLOURS[mode],
            alpha=0.18,
            label=None if mode in shown else mode,
        )
        shown.add(mode)
    for t, value in result.log.balancing_starts:
        axes.plot(t, value, "v", color="k", markersize=4)
    axes.set_xlabel("time (s)")
    axes.set_ylabel("V = ηᵀPη")
    axes.legend(fontsize=8)
    axes.set_title("Lyapunov function and active controller (thesis Fig. 5.5); ▼ V(t_2i)")
    return _save(figure, path)
