"""A gait-termination run in meshcat: two legs walking, the stopping step, the standing recovery.

The scene draws each physical leg as cylinders from its foot to the hip (the
URDF's first leg dark, the other one light, side by side across the plane),
the torso, the friction cone (to F_max, capped) and the GRF arrow at the
stance foot, and a marker above the hip coloured by what is active (walking,
stopping step, then the standing controller). The scene follows the hip
forward, so the camera keeps the robot framed. The animation plays at once,
slowed :data:`~gaitstop.viz.playback.SLOW_MOTION_FACTOR` times from just
before the stop command to just after the touchdown. The page
(:mod:`gaitstop.viz.recording`) reads out time, phase or controller and cone
margin, and its timeline has a tick at each switch and a dashed mark at
each impact.
"""

from __future__ import annotations

from pathlib import Path

import meshcat
import meshcat.animation as animation
import meshcat.geometry as geometry
import numpy as np

from gaitstop.errors import SettingError
from gaitstop.viz.figures import MODE_COLOURS, PHASE_COLOURS
from gaitstop.viz.meshcat_nodes import (
    Y_TO_Z,
    segment_transform,
    set_scale,
    set_visible,
    translation,
)
from gaitstop.viz.playback import FRAMES_PER_SECOND, SLOW_MOTION_FACTOR, frame_times
from gaitstop.viz.recording import RecordingWindow
from gaitstop.viz.scene import (
    ARROWHEAD_FRACTION,
    CAMERA_PRESETS,
    CAMERA_TARGET_FRACTION,
    DEFAULT_CAMERA,
    WEIGHT_ARROW_LENGTH,
    camera_position,
)
from gaitstop.viz.termination_track import TerminationTrack, termination_track

LEG_COLOURS = (0x303A4A, 0xB8A27A)
"""The URDF's first leg (its ``stance_*`` links), and the other one."""
SLOW_BEFORE_STOP = 0.2
"""s of simulated time before the stop command already played slowed."""
SLOW_AFTER_TOUCHDOWN = 0.6
"""s after the stopping touchdown still played slowed."""
MARKER_COLOURS = {**PHASE_COLOURS, **MODE_COLOURS}


class TerminationScene:
    """Builds a termination run's scene on a meshcat visualizer and animates it."""

    def __init__(self, visualizer: meshcat.Visualizer, track: TerminationTrack, cone, weight):
        self.vis, self.track, self.cone, self.weight = visualizer, track, cone, float(weight)
        self.root = visualizer["gaitstop"]
        skeleton = track.skeleton
        self.height = float(np.max(skeleton.torso[:, 1, 1]))
        segments = np.diff(skeleton.first_leg[0], axis=0)
        self.radius = 0.06 * float(np.max(np.linalg.norm(segments, axis=1)))
        self.lateral = 0.08 * self.height
        self.arrow_offset = 0.2 * self.height
        self.newtons_per_metre = self.weight / (WEIGHT_ARROW_LENGTH * self.height)
        self._build()

    def _build(self) -> None:
        vis, track, height = self.root, self.track, self.height
        start, end = float(np.min(track.foot_x)) - height, float(np.max(track.foot_x)) + height
        ground = geometry.Box([end - start, 2.0 * height, 0.01 * height])
        vis["ground"].set_object(ground, geometry.MeshLambertMaterial(color=0xB0B0B0))
        vis["ground"].set_transform(translation([0.5 * (start + end), 0.0, -0.006 * height]))
        self._draw_grid(start, end)
        legs = track.skeleton.first_leg.shape[1] - 1
        for leg, colour in zip(("first_leg", "second_leg"), LEG_COLOURS):
            for j in range(legs):
                vis[f"robot/{leg}/segment{j}"].set_object(
                    geometry.Cylinder(1.0, radius=self.radius),
                    geometry.MeshLambertMaterial(color=colour),
                )
        vis["robot/torso"].set_object(
            geometry.Cylinder(1.0, radius=1.6 * self.radius),
            geometry.MeshLambertMaterial(color=0x5A6B82),
        )
        self._draw_cone()
        arrow = geometry.MeshLambertMaterial(color=0xE0202A, opacity=0.85, transparent=True)
        vis["grf"].set_object(geometry.Cylinder(1.0, radius=0.6 * self.radius), arrow)
        vis["grf_head"].set_object(
            geometry.Cylinder(1.0, radiusTop=0.0, radiusBottom=1.8 * self.radius), arrow
        )
        self.head_length = ARROWHEAD_FRACTION * height
        for mode, colour in MARKER_COLOURS.items():
            vis[f"mode/{mode}"].set_object(
                geometry.Sphere(2.0 * self.radius),
                geometry.MeshLambertMaterial(color=int(colour[1:], 16)),
            )
        self.vis["/Axes"].set_property("visible", False)
        self.vis["/Grid"].set_property("visible", False)
        self.set_camera(DEFAULT_CAMERA)
        self.pose(0, vis)

    def _draw_grid(self, start: float, end: float) -> None:
        spacing = 0.25 * self.height
        lines = []
        for x in np.arange(np.floor(start / spacing), np.ceil(end / spacing) + 1) * spacing:
            lines += [[x, -self.height, 0.0], [x, self.height, 0.0]]
        for y in np.arange(-4, 5) * spacing:
            lines += [[start, y, 0.0], [end, y, 0.0]]
        self.root["grid"].set_object(
            geometry.LineSegments(
                geometry.PointsGeometry(np.array(lines).T),
                geometry.LineBasicMaterial(color=0x7A7A7A),
            )
        )

    def _draw_cone(self) -> None:
        capped = bool(np.isfinite(self.cone.f_max))
        top = self.cone.f_max if capped else 2.0 * self.weight
        self.cone_height = top / self.newtons_per_metre
        mu = self.cone.mu
        self.root["cone/surface"].set_object(
            geometry.Cylinder(self.cone_height, radiusTop=mu * self.cone_height, radiusBottom=0.0),
            geometry.MeshLambertMaterial(color=0x55A868, opacity=0.2, transparent=True),
        )
        pose = Y_TO_Z.copy()
        pose[:3, 3] = [0.0, 0.0, 0.5 * self.cone_height]
        self.root["cone/surface"].set_transform(pose)
        if capped:
            self.root["cone/cap"].set_object(
                geometry.Cylinder(0.004 * self.cone_height, radius=mu * self.cone_height),
                geometry.MeshLambertMaterial(color=0xC44E52, opacity=0.35, transparent=True),
            )
            pose = Y_TO_Z.copy()
            pose[:3, 3] = [0.0, 0.0, self.cone_height]
            self.root["cone/cap"].set_transform(pose)

    def set_camera(self, preset: str) -> None:
        """Frame the robot from one of the presets (side, front, oblique)."""
        if preset not in CAMERA_PRESETS:
            raise SettingError("camera", preset, f"one of {', '.join(CAMERA_PRESETS)}")
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", camera_position(preset, self.height)
        )

    def pose(self, k: int, target) -> None:
        """Pose sample ``k`` of the track on ``target`` (the scene's root or an animation frame)."""
        track, skeleton = self.track, self.track.skeleton
        hip_x = float(skeleton.torso[k, 0, 0])
        target.set_transform(translation([-hip_x, 0.0, -CAMERA_TARGET_FRACTION * self.height]))
        for leg, side in (("first_leg", -1.0), ("second_leg", 1.0)):
            points = getattr(skeleton, leg)[k]
            for j in range(points.shape[0] - 1):
                self._place_segment(
                    target[f"robot/{leg}/segment{j}"], points[j], points[j + 1], side * self.lateral
                )
        self._place_segment(target["robot/torso"], skeleton.torso[k, 0], skeleton.torso[k, 1], 0.0)
        foot = np.array([track.foot_x[k], 0.0])
        target["cone"].set_transform(translation([foot[0], self.arrow_offset, 0.0]))
        tip = foot + track.grf[k] / self.newtons_per_metre
        length = max(float(np.linalg.norm(tip - foot)), 1e-3)
        head = min(self.head_length, 0.5 * length)
        neck = foot + (tip - foot) * (1.0 - head / length)
        for name, start, end in (("grf", foot, neck), ("grf_head", neck, tip)):
            self._place_segment(target[name], start, end, self.arrow_offset)
        top = skeleton.torso[k, 1]
        marker = translation([top[0], 0.0, top[1] + 4.0 * self.radius])
        for name in MARKER_COLOURS:
            target[f"mode/{name}"].set_transform(marker)
            set_visible(target[f"mode/{name}"], name == str(track.mode[k]))

    @staticmethod
    def _place_segment(node, start: np.ndarray, end: np.ndarray, lateral: float) -> None:
        pose = segment_transform(start, end)
        pose[1, 3] = lateral
        node.set_transform(pose)
        set_scale(node, [1.0, max(float(np.linalg.norm(end - start)), 1e-3), 1.0])

    def animate(
        self,
        stop_command_time: float,
        touchdown_time: float,
        frames_per_second: int = FRAMES_PER_SECOND,
    ) -> dict:
        """Send the run as an animation that plays at once; return the page's timeline."""
        track = self.track
        slow_start = max(stop_command_time - SLOW_BEFORE_STOP, 0.0)
        times, window = frame_times(
            float(track.time[-1]),
            frames_per_second,
            slow_start=slow_start,
            slow_span=touchdown_time + SLOW_AFTER_TOUCHDOWN - slow_start,
            factor=SLOW_MOTION_FACTOR,
        )
        indices = np.searchsorted(track.time, times).clip(0, track.time.size - 1)
        clip = animation.Animation(default_framerate=frames_per_second)
        for frame, k in enumerate(indices):
            with clip.at_frame(self.root, frame) as target:
                self.pose(int(k), target)
        self.vis.set_animation(clip, play=True, repetitions=1)
        frames_of_impacts = np.searchsorted(times, track.impact_times).clip(0, times.size - 1)
        errors = track.standing_error[indices]
        return {
            "fps": frames_per_second,
            "time": np.round(track.time[indices], 4).tolist(),
            "mode": [str(m) for m in track.mode[indices]],
            "margin": np.round(track.cone_margin[indices], 2).tolist(),
            "error": [None if np.isnan(e) else round(float(e), 4) for e in errors],
            "ticks": frames_of_impacts.tolist(),
            **window,
        }


def write_termination_html(result, path: Path, camera: str = DEFAULT_CAMERA) -> Path:
    """A termination run as a self-contained HTML animation (no server, no network).

    Parameters
    ----------
    result : gaitstop.termination.TerminationResult
    path : pathlib.Path
    camera : str
        The first view, one of :data:`~gaitstop.viz.scene.CAMERA_PRESETS`.
    """
    window = RecordingWindow()
    track = termination_track(result)
    walker = result.walker
    scene = TerminationScene(
        meshcat.Visualizer(window=window),
        track,
        walker.friction_cone,
        walker.total_mass * walker.gravity,
    )
    scene.set_camera(camera)
    timeline = scene.animate(result.stop_command_time, result.touchdown_time)
    cameras = {preset: camera_position(preset, scene.height) for preset in CAMERA_PRESETS}
    f_max = walker.friction_cone.f_max
    caption = {
        "title": f"{walker.name}: walk, stop, stand",
        "weight_length": f"{WEIGHT_ARROW_LENGTH:g}",
        "cap_text": f", red disc: F_max = {f_max:g} N" if np.isfinite(f_max) else "",
    }
    path = Path(path)
    path.write_text(window.html(timeline, cameras, MARKER_COLOURS, caption))
    return path
