"""What every gaitstop scene shares: cone and GRF arrow at the foot, marker, cameras, page.

- :class:`ContactGlyphs` — the friction cone (drawn up to F_max, capped there)
  and the GRF arrow at a foot, in one scale: the robot's weight is an arrow
  :data:`WEIGHT_ARROW_LENGTH` × the robot's height, shorter when the cone's
  top would otherwise rise above :data:`CONE_TOP_FRACTION` of it. Both sit just behind the
  robot, seen from the side camera.
- :class:`ModeMarker` — a sphere coloured by what is active.
- :func:`set_camera` / :func:`camera_position` — the side, front and oblique
  presets. meshcat's camera orbits about (and looks at) the world origin, so a
  scene lowers its root to put the origin :data:`CAMERA_TARGET_FRACTION` up
  the robot.
- :func:`write_page` — a recording written as the offline page.
"""

from __future__ import annotations

from pathlib import Path

import meshcat
import meshcat.geometry as geometry
import numpy as np

from gaitstop.errors import SettingError
from gaitstop.viz.meshcat_nodes import (
    Y_TO_Z,
    segment_transform,
    set_scale,
    set_visible,
    translation,
)
from gaitstop.viz.recording import RecordingWindow

CAMERA_PRESETS = ("side", "front", "oblique")
DEFAULT_CAMERA = "side"
CAMERA_TARGET_FRACTION = 0.5
"""The camera looks at this fraction of the standing robot's height above the foot."""
WEIGHT_ARROW_LENGTH = 0.6
"""The robot's weight is drawn as an arrow this fraction of its height (behind it)..."""
CONE_TOP_FRACTION = 0.9
"""... or shorter, so that the cone's top (F_max, or 2 m g) is at most this fraction of
the robot's height above the foot: the camera frames the robot, and the F_max disc with it."""
ARROWHEAD_FRACTION = 0.06
"""Length of the GRF arrow's head, as a fraction of the robot's height."""
ARROW_COLOUR = 0xE0202A


class ContactGlyphs:
    """The friction cone and the GRF arrow at a foot, drawn on ``root``.

    Parameters
    ----------
    root : meshcat.Visualizer
        The scene's root node.
    cone : FrictionCone
    weight : float
        The robot's weight, N.
    height : float
        The robot's standing height, m.
    radius : float
        The arrow shaft's radius scale, m.
    behind : float
        How far behind the plane of motion (+y, away from the side camera), m.
    """

    def __init__(self, root, cone, weight: float, height: float, radius: float, behind: float):
        self.behind, self.cone = behind, cone
        capped = bool(np.isfinite(cone.f_max))
        top = cone.f_max if capped else 2.0 * weight
        self.weight_length = min(WEIGHT_ARROW_LENGTH, CONE_TOP_FRACTION * weight / top)
        """The weight's arrow as a fraction of the robot's height."""
        self.newtons_per_metre = weight / (self.weight_length * height)
        self.head_length = ARROWHEAD_FRACTION * height
        self.cone_height = top / self.newtons_per_metre
        rim = cone.mu * self.cone_height
        root["cone/surface"].set_object(
            geometry.Cylinder(self.cone_height, radiusTop=rim, radiusBottom=0.0),
            geometry.MeshLambertMaterial(color=0x55A868, opacity=0.2, transparent=True),
        )
        root["cone/surface"].set_transform(_vertical(0.5 * self.cone_height))
        if capped:
            root["cone/cap"].set_object(
                geometry.Cylinder(0.004 * self.cone_height, radius=rim),
                geometry.MeshLambertMaterial(color=0xC44E52, opacity=0.35, transparent=True),
            )
            root["cone/cap"].set_transform(_vertical(self.cone_height))
        arrow = geometry.MeshLambertMaterial(color=ARROW_COLOUR, opacity=0.85, transparent=True)
        root["grf"].set_object(geometry.Cylinder(1.0, radius=0.6 * radius), arrow)
        root["grf_head"].set_object(
            geometry.Cylinder(1.0, radiusTop=0.0, radiusBottom=1.8 * radius), arrow
        )

    def pose(self, target, foot_x: float, grf: np.ndarray) -> None:
        """Put the cone at the foot (forward position ``foot_x``) and the arrow of ``grf``."""
        target["cone"].set_transform(translation([foot_x, self.behind, 0.0]))
        foot = np.array([foot_x, 0.0])
        force = np.asarray(grf, dtype=float) / self.newtons_per_metre
        length = max(float(np.linalg.norm(force)), 1e-3)
        head = min(self.head_length, 0.5 * length)
        neck = foot + force * (1.0 - head / length)
        for name, start, end in (("grf", foot, neck), ("grf_head", neck, foot + force)):
            place_segment(target[name], start, end, self.behind)


class ModeMarker:
    """A sphere, one per colour, of which only the active one shows."""

    def __init__(self, root, colours: dict[str, str], radius: float):
        self.names = tuple(colours)
        for name, colour in colours.items():
            root[f"mode/{name}"].set_object(
                geometry.Sphere(radius), geometry.MeshLambertMaterial(color=int(colour[1:], 16))
            )

    def pose(self, target, point: np.ndarray, mode: str) -> None:
        """Show ``mode``'s sphere at the plane point ``point``."""
        marker = translation([point[0], 0.0, point[1]])
        for name in self.names:
            target[f"mode/{name}"].set_transform(marker)
            set_visible(target[f"mode/{name}"], name == mode)


def place_segment(node, start: np.ndarray, end: np.ndarray, lateral: float) -> None:
    """Stretch a unit-length y-axis cylinder from ``start`` to ``end`` at depth ``lateral``."""
    pose = segment_transform(start, end)
    pose[1, 3] = lateral
    node.set_transform(pose)
    set_scale(node, [1.0, max(float(np.linalg.norm(end - start)), 1e-3), 1.0])


def draw_ground(root, start: float, end: float, height: float) -> None:
    """A ground slab from ``start`` to ``end`` (forward, m) with a grid at 0.25 × height."""
    root["ground"].set_object(
        geometry.Box([end - start, 2.0 * height, 0.01 * height]),
        geometry.MeshLambertMaterial(color=0xB0B0B0),
    )
    root["ground"].set_transform(translation([0.5 * (start + end), 0.0, -0.006 * height]))
    spacing = 0.25 * height
    lines = []
    for x in np.arange(np.ceil(start / spacing), np.floor(end / spacing) + 1) * spacing:
        lines += [[x, -height, 0.0], [x, height, 0.0]]
    for y in np.arange(-4, 5) * spacing:
        lines += [[start, y, 0.0], [end, y, 0.0]]
    root["grid"].set_object(
        geometry.LineSegments(
            geometry.PointsGeometry(np.array(lines).T),
            geometry.LineBasicMaterial(color=0x7A7A7A),
        )
    )


def camera_position(preset: str, height: float) -> list[float]:
    """A preset's camera position in meshcat's camera frame (y up; x, −z the world's x, y).

    The camera looks at the world origin, which a scene puts at
    :data:`CAMERA_TARGET_FRACTION` of the robot's height. ``side`` looks along
    the sagittal axis (the plane of motion face on), ``front`` along the
    walking direction, ``oblique`` from 40° off the side and above.
    Distances scale with the robot's height.

    Raises
    ------
    SettingError
        ``preset`` is not one of :data:`CAMERA_PRESETS`.
    """
    if preset not in CAMERA_PRESETS:
        raise SettingError("camera", preset, f"one of {', '.join(CAMERA_PRESETS)}")
    distance = 1.25 * height
    if preset == "side":
        position = [0.0, 0.1 * height, distance]
    elif preset == "front":
        position = [distance, 0.1 * height, 0.0]
    else:
        angle = np.radians(40.0)
        position = [distance * np.sin(angle), 0.5 * height, distance * np.cos(angle)]
    return [float(p) for p in position]


def set_camera(visualizer: meshcat.Visualizer, preset: str, height: float) -> None:
    """Frame a robot of ``height`` (m) from one of :data:`CAMERA_PRESETS`."""
    visualizer["/Cameras/default/rotated/<object>"].set_property(
        "position", camera_position(preset, height)
    )


def hide_meshcat_helpers(visualizer: meshcat.Visualizer) -> None:
    """Hide meshcat's own axes and grid (the scenes draw a ground of their own)."""
    visualizer["/Axes"].set_property("visible", False)
    visualizer["/Grid"].set_property("visible", False)


def write_page(
    window: RecordingWindow,
    path: Path,
    timeline: dict,
    height: float,
    contact: ContactGlyphs,
    colours: dict[str, str],
    title: str,
) -> Path:
    """Write the recorded scene as the offline page at ``path``, with every camera preset."""
    cameras = {preset: camera_position(preset, height) for preset in CAMERA_PRESETS}
    f_max = contact.cone.f_max
    caption = {
        "title": title,
        "weight_length": f"{contact.weight_length:.2g}",
        "cap_text": f", red disc: F_max = {f_max:g} N" if np.isfinite(f_max) else "",
    }
    path = Path(path)
    path.write_text(window.html(timeline, cameras, colours, caption))
    return path


def _vertical(height: float) -> np.ndarray:
    """Pose of a y-axis cylinder made vertical, centred ``height`` above the origin."""
    pose = Y_TO_Z.copy()
    pose[2, 3] = height
    return pose
