"""Figures of a gait-termination run: joints through the phases, GRF by phase, phase portrait.

All three read a :class:`~gaitstop.viz.termination_track.TerminationTrack`,
so the angles are those of the physical legs and torso in every phase:

- :func:`plot_termination_joints` — each leg's shin angle and knee bend, and
  the torso, from the walk through the stopping step to standing; background
  by phase and standing controller; the stop command, impacts and hand-over
  marked;
- :func:`plot_termination_grf` — the GRF in the (F_T, F_N) plane coloured by
  phase, with the friction cone, F_max and each impact's impulse direction;
- :func:`plot_phase_portrait` — the hip's angle about the stance foot θ
  against θ̇: the gait's limit cycle, the stopping step, the standing recovery.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from gaitstop.viz.figures import (  # noqa: E402
    MODE_COLOURS,
    PHASE_COLOURS,
    draw_friction_triangle,
    mode_handles,
    save_figure,
    shade_modes,
)

STANDING_COLOUR = "#1f9bb4"
LEG_LINE_COLOURS = ("#303a4a", "#b8860b")
"""The URDF's first leg and the other one (as in the viewer)."""


def _phase_of(mode: np.ndarray) -> np.ndarray:
    """Each sample's phase: "walk", "stop step" or "standing"."""
    return np.array([m if m in PHASE_COLOURS else "standing" for m in map(str, mode)])


def _mark_events(axes, result) -> None:
    axes.axvline(result.stop_command_time, color="k", linestyle="--", linewidth=1.0)
    axes.axvline(result.touchdown_time, color="k", linestyle="-", linewidth=1.0)
    for time, kind, _ in result.events:
        if kind == "impact":
            axes.axvline(time, color="k", linestyle=":", linewidth=0.8)


def _event_handles() -> list:
    return [
        plt.Line2D([], [], color="k", linestyle="--", label="stop command t_c"),
        plt.Line2D([], [], color="k", linestyle=":", label="walking impact"),
        plt.Line2D([], [], color="k", linestyle="-", label="touchdown t_g, hand-over"),
    ]


def _phase_handles() -> list:
    return [
        Patch(color=colour, alpha=0.35, label=f"{name} phase")
        for name, colour in PHASE_COLOURS.items()
    ]


def plot_termination_joints(track, result, path: Path) -> Path:
    """Shin angles, knee bends (both legs) and the torso angle through the three phases."""
    skeleton = track.skeleton
    figure, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True, layout="constrained")
    panels = [
        ("shin from vertical (rad)", skeleton.shin_angles()),
        ("knee bend (rad)", skeleton.knee_angles()),
    ]
    for panel, (label, (first, second)) in zip(axes, panels):
        panel.plot(track.time, first, color=LEG_LINE_COLOURS[0], label="first leg (stance_*)")
        panel.plot(track.time, second, color=LEG_LINE_COLOURS[1], label="second leg (swing_*)")
        panel.set_ylabel(label)
    axes[2].plot(track.time, skeleton.torso_angle(), color="#5a6b82", label="torso")
    axes[2].set_ylabel("torso from vertical (rad)")
    for panel in axes:
        shade_modes(panel, track.time, track.mode, colours={**PHASE_COLOURS, **MODE_COLOURS})
        _mark_events(panel, result)
    axes[2].set_xlabel("time from the walk's start (s)")
    handles = axes[0].get_legend_handles_labels()[0] + axes[2].get_legend_handles_labels()[0]
    figure.legend(
        handles=handles + _event_handles() + _phase_handles() + mode_handles(track.mode),
        loc="outside lower center",
        ncol=4,
        fontsize=8,
    )
    figure.suptitle(f"{result.walker.name}: walk, stopping step, standing recovery")
    return save_figure(figure, path)


def plot_termination_grf(track, result, path: Path) -> Path:
    """The GRF in the (F_T, F_N) plane coloured by phase; impacts as impulse directions."""
    cone = result.walker.friction_cone
    capped = bool(np.isfinite(cone.f_max))
    f_max = cone.f_max if capped else 1.2 * float(np.max(track.grf[:, 1]))
    figure, axes = plt.subplots(figsize=(7, 6.5), layout="constrained")
    draw_friction_triangle(axes, cone, f_max, capped)
    phases = _phase_of(track.mode)
    colours = {**PHASE_COLOURS, "standing": STANDING_COLOUR}
    points = track.grf[:, None, :]
    segments = np.concatenate([points[:-1], points[1:]], axis=1)
    same = phases[1:] == phases[:-1]
    axes.add_collection(
        LineCollection(segments[same], colors=[colours[p] for p in phases[:-1][same]], lw=1.3)
    )
    for name, colour in colours.items():
        axes.plot([], [], color=colour, label=f"GRF, {name}")
    reach = 0.9 * f_max
    for index, (_, impact) in enumerate(result.impacts):
        impulse = getattr(impact, "total_impulse", impact.impulse)  # both feet at the stop
        direction = impulse / max(float(np.linalg.norm(impulse)), 1e-12)
        axes.plot(
            [0.0, reach * direction[0]],
            [0.0, reach * direction[1]],
            color="#c44e52",
            linestyle="-." if index < len(result.impacts) - 1 else "-",
            linewidth=1.0,
            label="impact impulse (direction)" if index == 0 else None,
        )
    axes.plot(*track.grf[0], "o", color="k", label="start")
    axes.plot(*track.grf[-1], "s", color="k", markerfacecolor="white", label="end")
    axes.set_xlabel("F_T (N)")
    axes.set_ylabel("F_N (N)")
    span = max(float(np.max(np.abs(track.grf[:, 0]))), cone.mu * f_max) * 1.15
    axes.set_xlim(-span, span)
    axes.set_ylim(0.0, max(float(np.max(track.grf[:, 1])), f_max) * 1.08)
    figure.legend(loc="outside lower center", ncol=3, fontsize=8)
    figure.suptitle("Ground reaction force through walk, stop and stand")
    return save_figure(figure, path)


def plot_phase_portrait(track, result, path: Path) -> Path:
    """θ (the hip about the stance foot, from vertical) against θ̇, by phase."""
    hip = track.skeleton.hip()
    theta = np.arctan2(hip[:, 0] - track.foot_x, hip[:, 1])
    jumps = np.flatnonzero(np.abs(np.diff(track.foot_x)) > 1e-9) + 1
    handover = int(np.argmin(track.walking)) if not track.walking.all() else theta.size
    pieces = np.split(np.arange(theta.size), np.union1d(jumps, [handover]))  # one model, one foot
    rate = np.zeros_like(theta)
    for piece in pieces:
        if piece.size > 1:
            rate[piece] = np.gradient(theta[piece], track.time[piece])
    phases = _phase_of(track.mode)
    colours = {**PHASE_COLOURS, "standing": STANDING_COLOUR}
    figure, axes = plt.subplots(figsize=(7.5, 6), layout="constrained")
    for piece in pieces:
        for name in colours:
            chosen = piece[phases[piece] == name]
            if chosen.size:
                axes.plot(theta[chosen], rate[chosen], color=colours[name], linewidth=1.2)
    for index in jumps:
        axes.plot(
            theta[index - 1 : index + 1],
            rate[index - 1 : index + 1],
            color="#c44e52",
            linestyle=":",
            linewidth=1.0,
        )
    for name, colour in colours.items():
        axes.plot([], [], color=colour, label=name)
    axes.plot([], [], color="#c44e52", linestyle=":", label="impact (new stance foot)")
    stop = int(np.searchsorted(track.time, result.stop_command_time))
    axes.plot(theta[stop], rate[stop], "v", color="k", markersize=8, label="stop command t_c")
    axes.plot(theta[-1], rate[-1], "s", color="k", markerfacecolor="white", label="end")
    axes.set_xlabel("θ: hip about the stance foot, from vertical (rad)")
    axes.set_ylabel("θ̇ (rad/s)")
    figure.legend(loc="outside lower center", ncol=3, fontsize=8)
    figure.suptitle("Phase portrait: the gait's cycle, the stopping step, standing")
    return save_figure(figure, path)


def termination_figures(track, result, directory: Path) -> list[Path]:
    """The three figures of a termination run in ``directory``."""
    directory = Path(directory)
    return [
        plot_termination_joints(track, result, directory / "termination_joints.png"),
        plot_termination_grf(track, result, directory / "termination_grf.png"),
        plot_phase_portrait(track, result, directory / "phase_portrait.png"),
    ]
