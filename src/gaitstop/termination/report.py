"""The files of a gait-termination run: summary, time series, figures and the animation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gaitstop.viz.figures import standard_figures
from gaitstop.viz.scene_parts import DEFAULT_CAMERA
from gaitstop.viz.termination_figures import termination_figures
from gaitstop.viz.termination_scene import write_termination_html
from gaitstop.viz.termination_track import termination_track


def termination_summary(result) -> dict:
    """What a termination run did, as JSON-ready numbers."""
    standstill = result.time_to_standstill
    return {
        "robot": result.walker.name,
        "speed_m_per_s": result.speed,
        "outcome": result.outcome,
        "success": result.success,
        "stop_command_s": result.stop_command_time,
        "touchdown_s": result.touchdown_time,
        "extra_steps": result.extra_steps,
        "time_to_standstill_s": standstill,
        "min_cone_margin_N": result.min_cone_margin,
        "min_impulse_margin_N_s": result.min_impulse_margin,
        "leg_mismatch_rad": result.leg_mismatch.max_angle,
        "leg_mismatch_rad_per_s": result.leg_mismatch.max_velocity,
        "stopping_step_solve_s": result.plan.solve_time,
        "standing_outcome": result.standing.outcome,
        "mujoco_walk": _mujoco_walk_summary(result.mujoco_stop),
        "events": [
            {"time_s": time, "kind": kind, "detail": detail} for time, kind, detail in result.events
        ],
    }


def _mujoco_walk_summary(on_mujoco) -> dict | None:
    """The MuJoCo walk's slips and landing, None on the pinned plant."""
    if on_mujoco is None:
        return None
    return {
        "walk_slip_mm": 1e3 * float(on_mujoco.max_slip),
        "landing_slip_mm": 1e3 * float(on_mujoco.touchdown_slip),
        "landing_friction_ratio": float(on_mujoco.max_touchdown_ratio),
        "feet_apart_mm": 1e3 * float(on_mujoco.feet_apart),
        "stance_foot_stayed": bool(on_mujoco.stance_foot_stayed),
        "within_slip_bound": on_mujoco.within_slip_bound,
    }


def write_termination_series(result, path: Path) -> Path:
    """One CSV row per sample of the whole run: time, phase, both legs, torso, GRF, margin."""
    track = termination_track(result)
    skeleton = track.skeleton
    first_shin, second_shin = skeleton.shin_angles()
    first_knee, second_knee = skeleton.knee_angles()
    columns = {
        "t": track.time,
        "foot_x": track.foot_x,
        "hip_x": skeleton.hip()[:, 0],
        "hip_z": skeleton.hip()[:, 1],
        "first_shin": first_shin,
        "second_shin": second_shin,
        "first_knee": first_knee,
        "second_knee": second_knee,
        "torso": skeleton.torso_angle(),
        "F_T": track.grf[:, 0],
        "F_N": track.grf[:, 1],
        "cone_margin": track.cone_margin,
        "standing_error": track.standing_error,
    }
    numbers = np.column_stack(list(columns.values()))
    with open(path, "w") as stream:
        stream.write(",".join(columns) + ",mode\n")
        for row, mode in zip(numbers, track.mode):
            stream.write(",".join(f"{value:.9g}" for value in row) + f",{mode}\n")
    return Path(path)


def write_termination_report(result, directory: Path, camera: str = DEFAULT_CAMERA) -> list[Path]:
    """Write every file of a termination run into ``directory``; returns their paths.

    ``summary.json``, ``time_series.csv``, the three termination figures
    (``termination_joints.png``, ``termination_grf.png``, ``phase_portrait.png``),
    the standing part's four standard figures under ``standing/``, and
    ``animation.html`` (first view ``camera``).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    summary = directory / "summary.json"
    summary.write_text(json.dumps(termination_summary(result), indent=2))
    track = termination_track(result)
    biped = result.biped
    return [
        summary,
        write_termination_series(result, directory / "time_series.csv"),
        *termination_figures(track, result, directory),
        *standard_figures(result.standing, biped.friction_cone, biped.name, directory / "standing"),
        write_termination_html(result, directory / "animation.html", camera),
    ]
