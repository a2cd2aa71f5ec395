"""The recovery in meshcat: a live browser view, or one self-contained HTML file.

The scene: the robot's links from its URDF visuals (primitives and meshes,
each fixed in its chain link's frame; cylinders between the joints where the
URDF has none), the ground and its grid, the friction cone and GRF arrow at
the foot and a marker above the robot coloured by the active controller
(:mod:`gaitstop.viz.scene_parts`). The camera frames the robot from a preset.
The run is a meshcat animation that plays at once, the first
:data:`~gaitstop.viz.playback.SLOW_MOTION_SPAN` of simulated time slowed
:data:`~gaitstop.viz.playback.SLOW_MOTION_FACTOR` times (where the switching
happens); :mod:`gaitstop.viz.recording` writes it into an offline page with
an overlay and a timeline of the switches.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import meshcat
import meshcat.animation as animation
import meshcat.geometry as geometry
import numpy as np

from gaitstop.model.mesh_files import resolve_mesh
from gaitstop.model.standing_model import state_error
from gaitstop.viz.figures import MODE_COLOURS
from gaitstop.viz.meshcat_nodes import Y_TO_Z, rotation_y, segment_transform, translation
from gaitstop.viz.playback import FRAMES_PER_SECOND, frame_times
from gaitstop.viz.recording import RecordingWindow
from gaitstop.viz.scene_parts import (
    CAMERA_TARGET_FRACTION,
    DEFAULT_CAMERA,
    ContactGlyphs,
    ModeMarker,
    draw_ground,
    hide_meshcat_helpers,
    set_camera,
    write_page,
)
from gaitstop.viz.stick_figure import chain_points


class RecoveryScene:
    """Builds the scene of a standing model on a meshcat visualizer and animates a run."""

    def __init__(self, visualizer: meshcat.Visualizer, biped):
        self.vis, self.biped = visualizer, biped
        self.root = visualizer["gaitstop"]
        rest = chain_points(biped, biped.equilibrium[: biped.n_links])
        longest = float(np.max(np.linalg.norm(np.diff(rest, axis=0), axis=1)))
        self.radius = 0.08 * max(longest, 0.05)
        self._build()

    def _build(self) -> None:
        vis, model = self.root, self.biped
        rest = chain_points(model, model.equilibrium[: model.n_links])
        height = float(rest[-1, 1])
        self.height = height
        draw_ground(vis, -2.0 * height, 2.0 * height, height)
        weight = model.total_mass * model.gravity
        self.contact = ContactGlyphs(
            vis, model.friction_cone, weight, height, self.radius, behind=0.15 * height
        )
        drawn = self._draw_visuals() if any(model.chain.visuals) else False
        if not drawn:
            self._draw_segments(rest)
        if model.is_flat_footed:
            self._draw_flat_foot()
        self.marker = ModeMarker(vis, MODE_COLOURS, 2.0 * self.radius)
        hide_meshcat_helpers(self.vis)
        vis.set_transform(translation([0.0, 0.0, -CAMERA_TARGET_FRACTION * height]))
        self.set_camera(DEFAULT_CAMERA)
        self.pose(model.equilibrium[: model.n_links], np.array([0.0, weight]), "K_B", vis)

    def set_camera(self, preset: str) -> None:
        """Frame the robot from one of the presets (side, front, oblique)."""
        set_camera(self.vis, preset, self.height)

    def _draw_visuals(self) -> bool:
        """The source's visuals, each fixed in its chain link's frame; False if none drew."""
        count, refused = 0, []
        chain = self.biped.chain
        for i, pairs in enumerate(chain.visuals):
            for k, (visual, pose) in enumerate(pairs):
                shape = _visual_geometry(visual, chain.mesh_roots)
                if shape is None:
                    if visual.kind == "mesh":
                        refused.append(visual.filename)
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
        if refused:
            folders = ", ".join(str(root) for root in chain.mesh_roots) or "none (URDF text)"
            warnings.warn(
                f"{len(refused)} mesh(es) not drawn: missing, of an unknown format, or outside"
                f" the robot's folders ({folders}): {', '.join(sorted(set(refused))[:5])}",
                stacklevel=3,
            )
        return count > 0

    def _draw_flat_foot(self) -> None:
        """A flat foot as a box on the ground from heel to toe, up to the ankle (it stays put)."""
        foot = self.biped.foot
        height = max(foot.ankle_height, 0.01)
        node = self.root["robot/foot"]
        node.set_object(
            geometry.Box([foot.length, 0.5 * foot.length, height]),
            geometry.MeshLambertMaterial(color=0x303A4A),
        )
        node.set_transform(translation([0.5 * (foot.toe - foot.heel), 0.0, 0.5 * height]))

    def _draw_segments(self, rest: np.ndarray) -> None:
        """Cylinders from each joint to the next (when the source has no visuals)."""
        for i in range(self.biped.n_links):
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
        angle = float(np.sum(self.biped.equilibrium[: i + 1]))
        c, s = np.cos(angle), np.sin(angle)
        offset = rest[i + 1] - rest[i]
        return np.array([c * offset[0] + s * offset[1], -s * offset[0] + c * offset[1]])

    def pose(self, q, grf, mode, target) -> None:
        """Pose links, GRF arrow and mode marker on ``target`` (a visualizer or a frame)."""
        points = chain_points(self.biped, q)
        angles = np.cumsum(q)
        for i in range(self.biped.n_links):
            frame = rotation_y(-float(angles[i]))
            frame[:3, 3] = [points[i, 0], 0.0, points[i, 1]]
            target[f"robot/link{i}"].set_transform(frame)
        self.contact.pose(target, 0.0, grf)
        self.marker.pose(target, points[-1] + np.array([0.0, 4.0 * self.radius]), mode)

    def animate(self, result, frames_per_second: int = FRAMES_PER_SECOND) -> dict:
        """Send the whole run as a meshcat animation that plays at once; return its timeline.

        The frames' simulated times are :func:`~gaitstop.viz.playback.frame_times`:
        the first second slowed down.
        """
        clip = animation.Animation(default_framerate=frames_per_second)
        n = self.biped.n_links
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


def _visual_geometry(visual, roots: tuple = ()):
    """The meshcat geometry of a URDF visual, or None (a mesh unreadable or outside ``roots``)."""
    if visual.kind == "box":
        return geometry.Box(list(visual.size))
    if visual.kind == "cylinder":
        radius, length = visual.size
        return geometry.Cylinder(length, radius=radius)
    if visual.kind == "sphere":
        return geometry.Sphere(visual.size[0])
    path = resolve_mesh(visual.filename, roots)
    if path is None:
        return None
    loaders = {
        ".stl": geometry.StlMeshGeometry,
        ".obj": geometry.ObjMeshGeometry,
        ".dae": geometry.DaeMeshGeometry,
    }
    loader = loaders.get(path.suffix.lower())
    return None if loader is None else loader.from_file(str(path))


def write_animation_html(result, biped, path: Path, camera: str = DEFAULT_CAMERA) -> Path:
    """The run as a self-contained HTML animation (no server, no network).

    Parameters
    ----------
    result : SimulationResult
    biped : StandingModel
    path : pathlib.Path
    camera : str
        The first view, one of :data:`~gaitstop.viz.scene_parts.CAMERA_PRESETS` (the
        page switches between them).
    """
    window = RecordingWindow()
    scene = RecoveryScene(meshcat.Visualizer(window=window), biped)
    scene.set_camera(camera)
    timeline = scene.animate(result)
    title = f"{biped.name} standing recovery"
    return write_page(window, path, timeline, scene.height, scene.contact, MODE_COLOURS, title)
