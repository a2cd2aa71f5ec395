"""Files of one recovery: figures (PNG), time series (CSV) and the summary (JSON)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gaitstop.viz.figures import standard_figures
from gaitstop.viz.scene import write_animation_html
from gaitstop.viz.scene_parts import DEFAULT_CAMERA


def summary_dict(result, biped) -> dict:
    """The run's summary as plain data."""
    settle = result.settling_time
    return {
        "robot": biped.name,
        "x0": result.x[0].tolist(),
        "outcome": result.outcome,
        "success": result.success,
        "simulated_s": float(result.t[-1]),
        "wall_s": result.wall_time,
        "final_error": result.final_error,
        "settling_time_s": settle,
        "min_cone_margin_N": float(np.min(result.cone_margin)),
        "activations": result.log.activations,
        "switches": [
            {"time": s.time, "from": s.source, "to": s.target, "reason": s.reason}
            for s in result.log.switches
        ],
        "lyapunov_at_balancing_starts": result.log.lyapunov_at_balancing_starts().tolist(),
        "theorem4_holds": result.log.theorem4_holds(),
        "ddp_activations": [
            {
                "time": a.time,
                "iterations": a.iterations,
                "solve_time_s": a.solve_time,
                "status": a.status,
            }
            for a in result.log.ddp_activations
        ],
        "step_time_us": {
            "median": float(1e6 * np.median(result.step_times)),
            "p99": float(1e6 * np.percentile(result.step_times, 99)),
        },
        "events": result.events,
    }


def write_time_series(result, path: Path) -> Path:
    """CSV with one row per control instant."""
    n = result.x.shape[1] // 2
    m = result.command.shape[1]
    header = (
        ["t"]
        + [f"q{i}" for i in range(n)]
        + [f"dq{i}" for i in range(n)]
        + [f"u{j + 1}" for j in range(m)]
        + [f"tau{j + 1}" for j in range(m)]
        + ["F_T", "F_N", "V", "cone_margin", "mode"]
    )
    numbers = np.column_stack(
        [
            result.t,
            result.x,
            result.command,
            result.torque,
            result.grf,
            result.lyapunov,
            result.cone_margin,
        ]
    )
    with open(path, "w") as stream:
        stream.write(",".join(header) + "\n")
        for row, mode in zip(numbers, result.mode):
            stream.write(",".join(f"{value:.9g}" for value in row) + f",{mode}\n")
    return path


def write_report(result, biped, directory: Path, camera: str = DEFAULT_CAMERA) -> list[Path]:
    """Write every file of a run into ``directory``; returns their paths.

    ``camera`` is the animation's first view (one of
    :data:`~gaitstop.viz.scene.CAMERA_PRESETS`).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    summary = directory / "summary.json"
    summary.write_text(json.dumps(summary_dict(result, biped), indent=2))
    return [
        summary,
        write_time_series(result, directory / "time_series.csv"),
        *standard_figures(result, biped.friction_cone, biped.name, directory),
        write_animation_html(result, biped, directory / "animation.html", camera),
    ]
