"""The recovery in meshcat: a live browser view, or one self-contained HTML file.

The scene: the robot's links from its URDF visuals (primitives and meshes,
each fixed in its chain link's frame; cylinders between the joints where the
URDF has none), the ground and its grid, the friction cone at the foot drawn
up to F_max with a cap there, the GRF as an arrow at the foot (the weight is
:data:`WEIGHT_ARROW_LENGTH` × the robot's height), and a marker above the
robot coloured by the active controller. Cone and arrow sit just behind the
robot, seen from the camera. The camera frames the robot from a preset
(:data:`CAMERA_PRESETS`). The run is a meshcat animation that plays at once,
the first :data:`~gaitstop.viz.playback.SLOW_MOTION_SPAN` of simulated time slowed
:data:`~gaitstop.viz.playback.SLOW_MOTION_FACTOR` times (where the switching happens);
:mod:`gaitstop.viz.recording` writes it into an offline page with an overlay
and a timeline of the switches.
"""

from __future__ import annotations

from pathlib import Path

import meshcat
import meshcat.animation as animation
import meshcat.geometry as geometry
import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.standing_model import state_error
from gaitstop.robots import example_robot_data_file
from gaitstop.viz.figures import MODE_COLOURS
from gaitstop.viz.meshcat_nodes import (
    Y_TO_Z,
    rotation_y,
    segment_transform,
    set_scale,
    set_visible,
    translation,
)
from gaitstop.viz.playback import FRAMES_PER_SECOND, frame_times
from gaitstop.viz.recording import RecordingWindow
from gaitstop.viz.stick_figure import chain_points

CAMERA_PRESETS = ("side", "front", "oblique")
DEFAULT_CAMERA = "side"
CAMERA_TARGET_FRACTION = 0.5
"""The camera looks at this fraction of the standing robot's height above the foot."""
WEIGHT_ARROW_LENGTH = 0.6
"""The robot's weight is drawn as an arrow this fraction of its height (behind it)."""
ARROWHEAD_FRACTION = 0.06
"""Length of the GRF arrow's head, as a fraction of the robot's height."""


class RecoveryScene:
    """Builds the scene of a standing model on a meshcat visualizer and animates a run."""

    def __init__(self, visualizer: meshcat.Visualizer, model):
        self.vis, self.model = visualizer, model
        self.root = visualizer["gaitstop"]
        rest = chain_points(model, model.equilibrium[: model.n_links])
        longest = float(np.max(np.linalg.norm(np.diff(rest, axis=0), axis=1)))
        self.radius = 0.08 * max(longest, 0.05)
        self._build()

    def _build(self) -> None:
        vis, model = self.root, self.model
        rest = chain_points(model, model.equilibrium[: model.n_links])
        height = float(rest[-1, 1])
        vis["ground"].set_object(
            geometry.Box([4.0 * height, 2.0 * height, 0.01 * height]),
            geometry.MeshLambertMaterial(color=0xB0B0B0),
        )
        vis["ground"].set_transform(translation([0.0, 0.0, -0.006 * height]))
        self.arrow_offset = 0.15 * height  # behind the robot, seen from the camera
        self.newtons_per_metre = model.total_mass * model.gravity / (WEIGHT_ARROW_LENGTH * height)
        self._draw_cone()
        drawn = self._draw_visuals() if any(model.chain.visuals) else False
        if not drawn:
            self._draw_segments(rest)
        arrow = geometry.MeshLambertMaterial(color=0xE0202A, opacity=0.85, transparent=True)
        vis["grf"].set_object(geometry.Cylinder(1.0, radius=0.6 * self.radius), arrow)
        self.head_length = ARROWHEAD_FRACTION * height
        vis["grf_head"].set_object(
            geometry.Cylinder(1.0, radiusTop=0.0, radiusBottom=1.8 * self.radius), arrow
        )
        for mode, colour in MODE_COLOURS.items():
            vis[f"mode/{mode}"].set_object(
                geometry.Sphere(2.0 * self.radius),
                geometry.MeshLambertMaterial(color=int(colour[1:], 16)),
            )
        self.vis["/Axes"].set_property("visible", False)
        self.vis["/Grid"].set_property("visible", False)
        self._draw_grid(height)
        self.height = height
        # meshcat's camera orbits about (and looks at) the world origin: the scene is
        # lowered so that the origin is the middle of the standing robot.
        vis.set_transform(translation([0.0, 0.0, -CAMERA_TARGET_FRACTION * height]))
        self.set_camera(DEFAULT_CAMERA)
        weight = np.array([0.0, model.total_mass * model.gravity])
        self.pose(model.equilibrium[: model.n_links], weight, "K_B", vis)

    def _draw_grid(self, height: float) -> None:
        """Grid lines on the ground, 0.25 × height apart (the scale of the robot)."""
        spacing, count = 0.25 * height, 8
        ends = count * spacing
        lines = []
        for k in range(-count, count + 1):
            lines += [[k * spacing, -ends, 0.0], [k * spacing, ends, 0.0]]
            lines += [[-ends, k * spacing, 0.0], [ends, k * spacing, 0.0]]
        self.root["grid"].set_object(
            geometry.LineSegments(
                geometry.PointsGeometry(np.array(lines).T),
                geometry.LineBasicMaterial(color=0x7A7A7A),
            )
        )

    def _draw_cone(self) -> None:
        """The friction cone at the foot, in the arrow's scale: up to F_max, capped there.

        With no F_max the cone is drawn up to twice the weight, without a cap.
        """
        cone = self.model.friction_cone
        capped = bool(np.isfinite(cone.f_max))
        top = cone.f_max if capped else 2.0 * self.model.total_mass * self.model.gravity
        cone_height = top / self.newtons_per_metre
        self.root["cone"].set_object(
            geometry.Cylinder(cone_height, radiusTop=cone.mu * cone_height, radiusBottom=0.0),
            geometry.MeshLambertMaterial(color=0x55A868, opacity=0.2, transparent=True),
        )
        pose = Y_TO_Z.copy()
        pose[:3, 3] = [0.0, self.arrow_offset, 0.5 * cone_height]
        self.root["cone"].set_transform(pose)
        if capped:
            self.root["cone_cap"].set_object(
                geometry.Cylinder(0.004 * cone_height, radius=cone.mu * cone_height),
                geometry.MeshLambertMaterial(color=0xC44E52, opacity=0.35, transparent=True),
            )
            pose = Y_TO_Z.copy()
            pose[:3, 3] = [0.0, self.arrow_offset, cone_height]
            self.root["cone_cap"].set_transform(pose)

    def set_camera(self, preset: str) -> None:
        """Frame the robot from one of :data:`CAMERA_PRESETS` (side, front, oblique)."""
        if preset not in CAMERA_PRESETS:
            raise SettingError("camera", preset, f"one of {', '.join(CAMERA_PRESETS)}")
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", camera_position(preset, self.height)
        )

    def _draw_visuals(self) -> bool:
        """The source's visuals, each fixed in its chain link's frame; False if none drew."""
        count = 0
        for i, pairs in enumerate(self.model.chain.visuals):
            for k, (visual, pose) in enumerate(pairs):
                shape = _visual_geometry(visual)
                if shape is None:
                    continue
                if visual.kind == "cylinder":
                    pose = pose @ Y_TO_Z
                elif visual.kind == "mesh":
                    pose = pose @ np.diag([*visual.size, 1.0])
                red, green, blue, alpha = visual.rgba
                colour = (int(255 * red) << 16) + (int(255 * green) << 8) + int(255 * blue)
                material = geometry.MeshLambertMaterial(
                    color=colour, opacity=float(alpha), transparent=bool(alpha < 1.0)
                )
                node = self.root[f"robot/link{i}/visual{k}"]
                node.set_object(shape, material)
                node.set_transform(pose)
                count += 1
        return count > 0

    def _draw_segments(self, rest: np.ndarray) -> None:
        """Cylinders from each joint to the next (when the source has no visuals)."""
        for i in range(self.model.n_links):
            length = float(np.linalg.norm(rest[i + 1] - rest[i]))
            node = self.root[f"robot/link{i}/segment"]
            node.set_object(
                geometry.Cylinder(length, radius=self.radius),
                geometry.MeshLambertMaterial(color=0x303A4A),
            )
            along = self._link_frame_point(i, rest)
            node.set_transform(segment_transform(np.zeros(2), along))

    def _link_frame_point(self, i: int, rest: np.ndarray) -> np.ndarray:
        """The end of link i's segment in link i's own frame."""
        angle = float(np.sum(self.model.equilibrium[: i + 1]))
        c, s = np.cos(angle), np.sin(angle)
        offset = rest[i + 1] - rest[i]
        return np.array([c * offset[0] + s * offset[1], -s * offset[0] + c * offset[1]])

    def pose(self, q, grf, mode, target) -> None:
        """Pose links, GRF arrow and mode marker on ``target`` (a visualizer or a frame)."""
        points = chain_points(self.model, q)
        angles = np.cumsum(q)
        for i in range(self.model.n_links):
            frame = rotation_y(-float(angles[i]))
            frame[:3, 3] = [points[i, 0], 0.0, points[i, 1]]
            target[f"robot/link{i}"].set_transform(frame)
        tip = np.asarray(grf, dtype=float) / self.newtons_per_metre
        length = max(float(np.linalg.norm(tip)), 1e-3)
        head = min(self.head_length, 0.5 * length)
        neck = tip * (1.0 - head / length)
        for name, start, end, size in (
            ("grf", np.zeros(2), neck, length - head),
            ("grf_head", neck, tip, head),
        ):
            pose = segment_transform(start, end)
            pose[1, 3] = self.arrow_offset
            target[name].set_transform(pose)
            set_scale(target[name], [1.0, max(size, 1e-3), 1.0])
        marker = translation([points[-1, 0], 0.0, points[-1, 1] + 4.0 * self.radius])
        for name in MODE_COLOURS:
            target[f"mode/{name}"].set_transform(marker)
            set_visible(target[f"mode/{name}"], name == mode)

    def animate(self, result, frames_per_second: int = FRAMES_PER_SECOND) -> dict:
        """Send the whole run as a meshcat animation that plays at once; return its timeline.

        The frames' simulated times are :func:`~gaitstop.viz.playback.frame_times`:
        the first second slowed down.
        """
        clip = animation.Animation(default_framerate=frames_per_second)
        n = self.model.n_links
        self.pose(result.x[0, :n], result.grf[0], str(result.mode[0]), self.root)
        times, window = frame_times(float(result.t[-1]), frames_per_second)
        indices = np.searchsorted(result.t, times).clip(0, result.t.size - 1)
        for frame, k in enumerate(indices):
            with clip.at_frame(self.root, frame) as target:
                self.pose(result.x[k, :n], result.grf[k], str(result.mode[k]), target)
        self.vis.set_animation(clip, play=True, repetitions=1)
        errors = np.linalg.norm(state_error(result.x[indices], result.equilibrium), axis=1)
        return {
            "fps": frames_per_second,
            "time": np.round(result.t[indices], 4).tolist(),
            "mode": [str(m) for m in result.mode[indices]],
            "margin": np.round(result.cone_margin[indices], 2).tolist(),
            "error": np.round(errors, 4).tolist(),
            **window,
        }


def camera_position(preset: str, height: float) -> list[float]:
    """A preset's camera position in meshcat's camera frame (y up; x, −z the world's x, y).

    The camera looks at the world origin, which the scene puts at
    :data:`CAMERA_TARGET_FRACTION` of the robot's height. ``side`` looks along
    the sagittal axis (the plane of motion face on), ``front`` along the
    walking direction, ``oblique`` from 40° off the side and above.
    Distances scale with the robot's height.
    """
    distance = 1.25 * height
    if preset == "side":
        position = [0.0, 0.1 * height, distance]
    elif preset == "front":
        position = [distance, 0.1 * height, 0.0]
    else:
        angle = np.radians(40.0)
        position = [distance * np.sin(angle), 0.5 * height, distance * np.cos(angle)]
    return [float(p) for p in position]


def resolve_mesh(filename: str) -> Path | None:
    """A mesh file on disk: absolute, ``file://`` or example-robot-data's ``package://``."""
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    if filename.startswith("package://example-robot-data/"):
        relative = filename[len("package://example-robot-data/") :]
        path = example_robot_data_file(f"cmeel.prefix/share/example-robot-data/{relative}")
    else:
        path = Path(filename)
    return path if path.is_file() else None


def _visual_geometry(visual):
    """The meshcat geometry of a URDF visual, or None (an unreadable mesh)."""
    if visual.kind == "box":
        return geometry.Box(list(visual.size))
    if visual.kind == "cylinder":
        radius, length = visual.size
        return geometry.Cylinder(length, radius=radius)
    if visual.kind == "sphere":
        return geometry.Sphere(visual.size[0])
    path = resolve_mesh(visual.filename)
    if path is None:
        return None
    loaders = {
        ".stl": geometry.StlMeshGeometry,
        ".obj": geometry.ObjMeshGeometry,
        ".dae": geometry.DaeMeshGeometry,
    }
    loader = loaders.get(path.suffix.lower())
    return None if loader is None else loader.from_file(str(path))


def write_animation_html(result, model, path: Path, camera: str = DEFAULT_CAMERA) -> Path:
    """The run as a self-contained HTML animation (no server, no network).

    Parameters
    ----------
    result : SimulationResult
    model : StandingModel
    path : pathlib.Path
    camera : str
        The first view, one of :data:`CAMERA_PRESETS` (the page switches between them).
    """
    window = RecordingWindow()
    scene = RecoveryScene(meshcat.Visualizer(window=window), model)
    scene.set_camera(camera)
    timeline = scene.animate(result)
    cameras = {preset: camera_position(preset, scene.height) for preset in CAMERA_PRESETS}
    f_max = model.friction_cone.f_max
    caption = {
        "title": f"{model.name} standing recovery",
        "weight_length": f"{WEIGHT_ARROW_LENGTH:g}",
        "cap_text": f", red disc: F_max = {f_max:g} N" if np.isfinite(f_max) else "",
    }
    path = Path(path)
    path.write_text(window.html(timeline, cameras, MODE_COLOURS, caption))
    return path
