"""The thesis's §5.4 figures for a :class:`~gaitstop.sim.result.SimulationResult`.

- :func:`plot_joints` — joint angles and velocities (Fig. 5.7);
- :func:`plot_grf_path` — the GRF in the (F_T, F_N) plane with the friction
  triangle and F_max (Fig. 5.8);
- :func:`plot_torques` — commanded and actual joint torques with their
  limits (Fig. 5.9);
- :func:`plot_lyapunov` — V(t) with the active controller shaded (Fig. 5.5), or
  the MPC's plan cost at each replan (:func:`lyapunov_series`);
- :func:`standard_figures` — the four at once.

The time plots have a second panel on the first :data:`TRANSIENT_SPAN` s
(where the switching happens), the background coloured by the active
controller (:data:`MODE_COLOURS`) and a tick at every switch. Legends sit
outside the axes. Every function draws on a headless backend and writes a PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from gaitstop.contact.friction_cone import FrictionCone  # noqa: E402

MODE_COLOURS = {
    "K_B": "#4c72b0",
    "K_G": "#dd8452",
    "K_D": "#c44e52",
    "MPC": "#1f9bb4",
    "filter": "#8172b3",
    "plan": "#937860",
}
PHASE_COLOURS = {"walk": "#7f7f7f", "stop step": "#bcbd22"}
"""Colours of a termination run's phases before the standing controller takes over."""
MODE_NAMES = {
    "K_B": "K_B balancing",
    "K_G": "K_G GRF QP",
    "K_D": "K_D DDP",
    "MPC": "MPC",
    "filter": "safety filter",
    "plan": "MPC start-up plan",
}
TRANSIENT_SPAN = 0.5
"""s at the start of a run shown again in a panel of its own."""
SHADE_ALPHA = 0.15


def save_figure(figure, path: Path) -> Path:
    """Write ``figure`` to ``path`` (a PNG, its directory created) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def mode_spans(t: np.ndarray, mode: np.ndarray) -> list[tuple[float, float, str]]:
    """The run cut into (start time, end time, controller) spans of one active controller."""
    changes = np.flatnonzero(mode[1:] != mode[:-1]) + 1
    edges = np.concatenate([[0], changes, [t.size - 1]])
    return [(float(t[a]), float(t[b]), str(mode[a])) for a, b in zip(edges[:-1], edges[1:])]


def shade_modes(
    axes, t: np.ndarray, mode: np.ndarray, colours: dict[str, str] = MODE_COLOURS
) -> None:
    """Colour the background by the active controller (``colours``) and tick every switch."""
    spans = mode_spans(t, mode)
    for start, end, name in spans:
        axes.axvspan(start, end, color=colours.get(name, "grey"), alpha=SHADE_ALPHA, lw=0)
    for start, _, _ in spans[1:]:
        axes.axvline(start, color="k", linewidth=0.4, alpha=0.5)


def mode_handles(modes) -> list[Patch]:
    """Legend entries for the controllers that were active."""
    shown = [name for name in MODE_COLOURS if name in set(map(str, modes))]
    return [
        Patch(color=MODE_COLOURS[name], alpha=0.35, label=f"{MODE_NAMES[name]} active")
        for name in shown
    ]


def _time_figure(rows: int, height: float):
    """A figure of ``rows`` rows: the whole run (left) and its first TRANSIENT_SPAN s (right)."""
    figure, axes = plt.subplots(
        rows,
        2,
        figsize=(11, height),
        squeeze=False,
        sharey="row",
        width_ratios=[3, 1.4],
        layout="constrained",
    )
    return figure, axes


def _finish_time_axes(axes, result) -> None:
    """Shade both columns, set the transient column's window and the time labels."""
    span = min(TRANSIENT_SPAN, float(result.t[-1]))
    for row in axes:
        for panel in row:
            shade_modes(panel, result.t, result.mode)
        row[1].set_xlim(result.t[0], result.t[0] + span)
    axes[0, 0].set_title("whole run")
    axes[0, 1].set_title(f"first {span:g} s (switching)")
    for panel in axes[-1]:
        panel.set_xlabel("time (s)")


def _finish_time_figure(figure, axes, result, title: str, path: Path, ncol: int, extra=()):
    """One legend below the panels (the whole-run panel's lines, ``extra``, the controllers)."""
    handles = axes[0, 0].get_legend_handles_labels()[0] + list(extra)
    figure.legend(
        handles=handles + mode_handles(result.mode),
        loc="outside lower center",
        ncol=ncol,
        fontsize=8,
    )
    figure.suptitle(title)
    return save_figure(figure, path)


def _coordinate_names(result, n: int) -> list[str]:
    model = getattr(result, "biped", None)
    if model is None or len(model.chain.joint_names) != n - 1:
        return [f"q{i}" for i in range(n)]
    return ["q0 (link 0 angle)"] + [
        f"q{k} ({name})" for k, name in enumerate(model.chain.joint_names, start=1)
    ]


def plot_joints(result, path: Path) -> Path:
    """Joint angles and velocities against time, equilibrium dotted (Fig. 5.7)."""
    n = result.x.shape[1] // 2
    names = _coordinate_names(result, n)
    figure, axes = _time_figure(2, 6.5)
    for panel_angles, panel_velocities in zip(axes[0], axes[1]):
        for i in range(n):
            line = panel_angles.plot(result.t, result.x[:, i], label=names[i])[0]
            panel_angles.axhline(
                result.equilibrium[i], color=line.get_color(), linewidth=0.7, linestyle=":"
            )
            panel_velocities.plot(result.t, result.x[:, n + i], color=line.get_color())
    axes[0, 0].set_ylabel("angle (rad)")
    axes[1, 0].set_ylabel("velocity (rad/s)")
    _finish_time_axes(axes, result)
    equilibrium = plt.Line2D([], [], color="grey", linestyle=":", label="upright equilibrium")
    title = "Joint angles and velocities (thesis Fig. 5.7)"
    return _finish_time_figure(figure, axes, result, title, path, ncol=4, extra=[equilibrium])


def draw_friction_triangle(axes, cone: FrictionCone, f_max: float, capped: bool) -> None:
    """The cone ‖F_T‖ ≤ μ F_N in the (F_T, F_N) plane, cut at F_max when ``capped``."""
    top = f_max
    label = f"friction cone |F_T| ≤ {cone.mu:g} F_N"
    axes.fill(
        [0.0, cone.mu * top, -cone.mu * top],
        [0.0, top, top],
        color="#55a868",
        alpha=0.12,
        label=label,
    )
    axes.plot([-cone.mu * top, 0.0, cone.mu * top], [top, 0.0, top], color="#55a868")
    if capped:
        axes.plot(
            [-cone.mu * top, cone.mu * top],
            [top, top],
            color="#c44e52",
            linestyle="--",
            label=f"F_max = {top:.0f} N",
        )


def plot_grf_path(results: dict, cone: FrictionCone, path: Path) -> Path:
    """GRF paths in the (F_T, F_N) plane, coloured by controller, one panel each (Fig. 5.8)."""
    figure, panels = plt.subplots(
        1, len(results), figsize=(5.5 * len(results), 6), squeeze=False, layout="constrained"
    )
    handles: dict[str, object] = {}
    for axes, (label, result) in zip(panels[0], results.items()):
        capped = bool(np.isfinite(cone.f_max))
        f_max = cone.f_max if capped else 1.2 * np.max(result.grf[:, 1])
        draw_friction_triangle(axes, cone, f_max, capped)
        points = result.grf[:, None, :]
        segments = np.concatenate([points[:-1], points[1:]], axis=1)
        colours = [MODE_COLOURS.get(str(m), "k") for m in result.mode[:-1]]
        axes.add_collection(LineCollection(segments, colors=colours, linewidths=1.4))
        outside = result.cone_margin < 0.0
        if outside.any():
            axes.plot(
                result.grf[outside, 0],
                result.grf[outside, 1],
                "r.",
                markersize=3,
                label=f"outside the cone ({int(outside.sum())} steps)",
            )
        axes.plot(*result.grf[0], "o", color="k", markersize=7, label="start")
        axes.plot(*result.grf[-1], "s", color="k", markerfacecolor="white", label="end")
        axes.set_xlabel("F_T (N)")
        axes.set_ylabel("F_N (N)")
        axes.set_title(label)
        span = max(np.max(np.abs(result.grf[:, 0])), cone.mu * np.median(result.grf[:, 1])) * 1.6
        axes.set_xlim(-span, span)
        axes.set_ylim(0.0, max(np.max(result.grf[:, 1]), f_max if capped else 0.0) * 1.08)
        for handle, text in zip(*axes.get_legend_handles_labels()):
            handles.setdefault(text, handle)
        for patch in mode_handles(result.mode):
            handles.setdefault(patch.get_label(), patch)
    figure.legend(handles=list(handles.values()), loc="outside lower center", ncol=3, fontsize=8)
    figure.suptitle("Ground reaction force by active controller\n(thesis Fig. 5.8)")
    return save_figure(figure, path)


def _torque_limits(result, count: int) -> np.ndarray | None:
    model = getattr(result, "biped", None)
    if model is None or model.torque_limits.size != count:
        return None
    return model.torque_limits


def plot_torques(result, path: Path) -> Path:
    """Commanded and actual joint torques against time, with the limits (Fig. 5.9)."""
    count = result.command.shape[1]
    limits = _torque_limits(result, count)
    names = _coordinate_names(result, count + 1)[1:]
    figure, axes = _time_figure(1, 4.8)
    for panel in axes[0]:
        for j in range(count):
            line = panel.plot(result.t, result.torque[:, j], label=f"τ{j + 1} actual, {names[j]}")
            panel.plot(
                result.t,
                result.command[:, j],
                color=line[0].get_color(),
                linestyle="--",
                linewidth=0.8,
                label=f"u{j + 1} commanded",
            )
        if limits is not None:
            for limit in np.unique(limits):
                for sign in (1.0, -1.0):
                    panel.axhline(
                        sign * limit,
                        color="#c44e52",
                        linewidth=1.0,
                        linestyle="-.",
                        label=f"torque limit ±{limit:g} N m" if sign > 0 else None,
                    )
    axes[0, 0].set_ylabel("torque (N m)")
    _finish_time_axes(axes, result)
    return _finish_time_figure(figure, axes, result, "Joint torques (thesis Fig. 5.9)", path, 3)


def lyapunov_series(result) -> tuple[np.ndarray, np.ndarray, str]:
    """What the Lyapunov figure draws: times, values and their name.

    V = ηᵀPη at every sample when the controller has it (the switching
    controller), else the planner's cost J over its horizon at each replan
    (the MPC has no V; its plan's cost is its cost-to-go).
    """
    if not np.all(np.isnan(result.lyapunov)):
        return np.asarray(result.t), np.asarray(result.lyapunov), "V = ηᵀPη"
    plans = [a for a in result.log.ddp_activations if np.isfinite(a.cost)]
    return (
        np.array([a.time for a in plans]),
        np.array([a.cost for a in plans]),
        "plan cost J over the horizon (at each replan)",
    )


def plot_lyapunov(result, path: Path) -> Path:
    """V(t) on a log scale with the active controller shaded (Fig. 5.5).

    A run without V (the MPC's) shows its plan's cost at every replan
    (:func:`lyapunov_series`).
    """
    times, values, name = lyapunov_series(result)
    figure, axes = _time_figure(1, 4.5)
    for panel in axes[0]:
        panel.semilogy(
            times,
            np.maximum(values, 1e-12),
            color="k",
            linewidth=1.0,
            drawstyle="default" if name.startswith("V") else "steps-post",
            label=name,
        )
        for t, value in result.log.balancing_starts:
            panel.plot(t, value, "v", color="k", markersize=4)
    if result.log.balancing_starts:
        axes[0, 0].plot([], [], "v", color="k", markersize=4, label="V(t_2i): K_B phase starts")
    axes[0, 0].set_ylabel(name.split(" (")[0])
    _finish_time_axes(axes, result)
    title = "Lyapunov function and active controller (thesis Fig. 5.5)"
    if not name.startswith("V"):
        title = "Planner's cost-to-go and active controller (an MPC run has no V)"
    return _finish_time_figure(figure, axes, result, title, path, 4)


def standard_figures(result, cone: FrictionCone, label: str, directory: Path) -> list[Path]:
    """The four figures of a run: ``joints.png``, ``grf.png``, ``torques.png``, ``lyapunov.png``.

    Parameters
    ----------
    result : SimulationResult
        The run; its ``biped`` (when set) names the joints and gives the torque limits.
    cone : FrictionCone
        The friction cone and F_max drawn in the GRF figure.
    label : str
        The GRF panel's title (the robot's name).
    directory : pathlib.Path
        Where the PNGs go (created if missing).
    """
    directory = Path(directory)
    return [
        plot_joints(result, directory / "joints.png"),
        plot_grf_path({label: result}, cone, directory / "grf.png"),
        plot_torques(result, directory / "torques.png"),
        plot_lyapunov(result, directory / "lyapunov.png"),
    ]
