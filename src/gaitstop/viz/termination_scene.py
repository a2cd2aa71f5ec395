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

from gaitstop.viz.figures import MODE_COLOURS, PHASE_COLOURS
from gaitstop.viz.meshcat_nodes import translation
from gaitstop.viz.playback import FRAMES_PER_SECOND, SLOW_MOTION_FACTOR, frame_times
from gaitstop.viz.recording import RecordingWindow
from gaitstop.viz.scene_parts import (
    CAMERA_TARGET_FRACTION,
    DEFAULT_CAMERA,
    ContactGlyphs,
    ModeMarker,
    draw_ground,
    hide_meshcat_helpers,
    place_segment,
    set_camera,
    write_page,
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
    """Builds a termination run's scene on a meshcat visualizer and animates it.

    Parameters
    ----------
    visualizer : meshcat.Visualizer
    track : TerminationTrack
    cone : FrictionCone
        The ground's friction cone (μ, F_max).
    weight : float
        The robot's weight, N (the GRF arrow's scale).
    """

    def __init__(self, visualizer: meshcat.Visualizer, track: TerminationTrack, cone, weight):
        self.vis, self.track = visualizer, track
        self.root = visualizer["gaitstop"]
        skeleton = track.skeleton
        self.height = float(np.max(skeleton.torso[:, 1, 1]))
        segments = np.diff(skeleton.first_leg[0], axis=0)
        self.radius = 0.06 * float(np.max(np.linalg.norm(segments, axis=1)))
        self.lateral = 0.08 * self.height
        start = float(np.min(track.foot_x)) - self.height
        draw_ground(self.root, start, float(np.max(track.foot_x)) + self.height, self.height)
        for leg, colour in zip(("first_leg", "second_leg"), LEG_COLOURS):
            for j in range(skeleton.first_leg.shape[1] - 1):
                self.root[f"robot/{leg}/segment{j}"].set_object(
                    geometry.Cylinder(1.0, radius=self.radius),
                    geometry.MeshLambertMaterial(color=colour),
                )
        self.root["robot/torso"].set_object(
            geometry.Cylinder(1.0, radius=1.6 * self.radius),
            geometry.MeshLambertMaterial(color=0x5A6B82),
        )
        self.contact = ContactGlyphs(
            self.root, cone, weight, self.height, self.radius, behind=0.2 * self.height
        )
        self.marker = ModeMarker(self.root, MARKER_COLOURS, 2.0 * self.radius)
        hide_meshcat_helpers(self.vis)
        self.set_camera(DEFAULT_CAMERA)
        self.pose(0, self.root)

    def set_camera(self, preset: str) -> None:
        """Frame the robot from one of the presets (side, front, oblique)."""
        set_camera(self.vis, preset, self.height)

    def pose(self, k: int, target) -> None:
        """Pose sample ``k`` of the track on ``target`` (the scene's root or an animation frame).

        The root moves back by the hip's forward position, so the camera follows the robot.
        """
        track, skeleton = self.track, self.track.skeleton
        hip_x = float(skeleton.torso[k, 0, 0])
        target.set_transform(translation([-hip_x, 0.0, -CAMERA_TARGET_FRACTION * self.height]))
        for leg, side in (("first_leg", -1.0), ("second_leg", 1.0)):
            points = getattr(skeleton, leg)[k]
            for j in range(points.shape[0] - 1):
                node = target[f"robot/{leg}/segment{j}"]
                place_segment(node, points[j], points[j + 1], side * self.lateral)
        place_segment(target["robot/torso"], skeleton.torso[k, 0], skeleton.torso[k, 1], 0.0)
        self.contact.pose(target, float(track.foot_x[k]), track.grf[k])
        top = skeleton.torso[k, 1]
        self.marker.pose(target, top + np.array([0.0, 4.0 * self.radius]), str(track.mode[k]))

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
    result : gaitstop.termination.terminate.TerminationResult
    path : pathlib.Path
    camera : str
        The first view, one of :data:`~gaitstop.viz.scene_parts.CAMERA_PRESETS`.
    """
    window = RecordingWindow()
    walker = result.walker
    scene = TerminationScene(
        meshcat.Visualizer(window=window),
        termination_track(result),
        walker.friction_cone,
        walker.total_mass * walker.gravity,
    )
    scene.set_camera(camera)
    timeline = scene.animate(result.stop_command_time, result.touchdown_time)
    title = f"{walker.name}: walk, stop, stand"
    return write_page(window, path, timeline, scene.height, scene.contact, MARKER_COLOURS, title)
