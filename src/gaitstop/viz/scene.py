"""The recovery in meshcat: a live browser view, or one self-contained HTML file.

The scene: the robot's links from its URDF visuals (primitives and meshes,
each fixed in its chain link's frame; cylinders between the joints where the
URDF has none), the ground, the friction cone at
the foot, the GRF as an arrow at the foot (its length proportional to the
force), and a marker above the robot coloured by the active controller
(K_B blue, K_G orange, K_D red). The run is a meshcat animation that plays
at once, the first :data:`SLOW_MOTION_SPAN` of simulated time slowed
:data:`SLOW_MOTION_FACTOR` times (where the switching happens), with the
viewer's own controls and time slider. The HTML page adds an overlay: the
simulated time, the active controller, the cone margin and ‖x − x*‖ of the
frame on screen, and the colour legend.

:class:`RecordingWindow` stands in for meshcat's server connection: it keeps
the packed commands, and :meth:`RecordingWindow.html` writes them into a page
with meshcat's viewer script inlined, so the file opens from disk with no
server and no network.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import meshcat
import meshcat.animation as animation
import meshcat.geometry as geometry
import numpy as np
import umsgpack

from gaitstop.model.standing_model import state_error
from gaitstop.robots import example_robot_data_file
from gaitstop.viz.figures import MODE_COLOURS
from gaitstop.viz.stick_figure import chain_points

FRAMES_PER_SECOND = 30
SLOW_MOTION_SPAN = 1.0
"""s of simulated time at the start of a run played slowed down."""
SLOW_MOTION_FACTOR = 4.0
"""How many times slower than real time the slow-motion span plays."""
WEIGHT_ARROW_LENGTH = 0.6
ARROWHEAD_FRACTION = 0.06
"""Length of the GRF arrow's head, as a fraction of the robot's height."""
"""The robot's weight is drawn as an arrow this fraction of its height (in front of it)."""


class RecordingWindow:
    """A meshcat window that records commands instead of sending them to a server."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        """Keep the command, packed as meshcat's viewer expects it."""
        self.commands.append(umsgpack.packb(command.lower()))

    def html(self, timeline: dict | None = None) -> str:
        """A self-contained page: meshcat's viewer, every recorded command, and the overlay.

        ``timeline`` (from :meth:`RecoveryScene.animate`) holds per animation
        frame the simulated time, controller, cone margin and ‖x − x*‖.
        """
        script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
        payload = ",\n".join(f'"{base64.b64encode(c).decode()}"' for c in self.commands)
        legend = "".join(
            f'<span style="color:{colour}">&#9679;</span> {mode} '
            for mode, colour in MODE_COLOURS.items()
        )
        return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>gaitstop: standing recovery</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; }}
#gaitstop-overlay {{ position: absolute; top: 8px; left: 8px; padding: 6px 10px;
  font: 13px/1.5 monospace; background: rgba(255,255,255,0.85); border-radius: 4px; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="gaitstop-overlay"><div id="gaitstop-readout">t = 0.000 s</div>
<div>{legend}</div><div>red arrow: GRF (length: weight = {WEIGHT_ARROW_LENGTH:g} × height);
green: friction cone</div><div id="gaitstop-speed"></div></div>
<script>{script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var gaitstopCommands = [
{payload}
];
for (const encoded of gaitstopCommands) {{
  const bytes = Uint8Array.from(atob(encoded), c => c.charCodeAt(0));
  viewer.handle_command_bytearray(bytes);
}}
var gaitstopTimeline = {json.dumps(timeline or {})};
function gaitstopReadout() {{
  var line = gaitstopTimeline;
  if (line.time && line.time.length) {{
    var playback = (viewer.animator && viewer.animator.mixer) ? viewer.animator.mixer.time : 0;
    var k = Math.min(Math.max(Math.round(playback * line.fps), 0), line.time.length - 1);
    document.getElementById("gaitstop-readout").textContent =
      "t = " + line.time[k].toFixed(3) + " s   " + line.mode[k] +
      "   cone margin " + line.margin[k].toFixed(1) + " N   |x - x*| " + line.error[k].toFixed(3);
    document.getElementById("gaitstop-speed").textContent = playback < line.slow_until ?
      "slow motion: " + line.slow_factor + "x slower" : "real time";
  }}
  requestAnimationFrame(gaitstopReadout);
}}
gaitstopReadout();
</script>
</body>
</html>
"""


def _rotation_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array(
        [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
"""Rotation taking a meshcat cylinder's axis (y) to the vertical (z)."""


def segment_transform(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Pose of a y-axis cylinder spanning the plane points ``start → end`` (x-z plane)."""
    direction = end - start
    transform = _rotation_y(np.arctan2(direction[0], direction[1])) @ Y_TO_Z
    centre = 0.5 * (start + end)
    transform[:3, 3] = [centre[0], 0.0, centre[1]]
    return transform


class RecoveryScene:
    """Builds the scene of a standing model on a meshcat visualizer and animates a run."""

    def __init__(self, visualizer: meshcat.Visualizer, model):
        self.vis, self.model = visualizer, model
        rest = chain_points(model, model.equilibrium[: model.n_links])
        longest = float(np.max(np.linalg.norm(np.diff(rest, axis=0), axis=1)))
        self.radius = 0.08 * max(longest, 0.05)
        self._build()

    def _build(self) -> None:
        vis, model = self.vis, self.model
        rest = chain_points(model, model.equilibrium[: model.n_links])
        height = float(rest[-1, 1])
        vis["ground"].set_object(
            geometry.Box([4.0 * height, 2.0 * height, 0.01 * height]),
            geometry.MeshLambertMaterial(color=0xB0B0B0),
        )
        vis["ground"].set_transform(_translation([0.0, 0.0, -0.005 * height]))
        cone_height = 0.6 * height
        mu = model.friction_cone.mu
        vis["cone"].set_object(
            geometry.Cylinder(cone_height, radiusTop=mu * cone_height, radiusBottom=0.0),
            geometry.MeshLambertMaterial(color=0x55A868, opacity=0.25, transparent=True),
        )
        cone_pose = Y_TO_Z.copy()
        cone_pose[:3, 3] = [0.0, 0.0, 0.5 * cone_height]
        vis["cone"].set_transform(cone_pose)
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
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        self.arrow_offset = 0.15 * height  # behind the robot, seen from the camera
        self.newtons_per_metre = model.total_mass * model.gravity / (WEIGHT_ARROW_LENGTH * height)
        vis["/Cameras/default"].set_transform(_translation([0.0, 0.0, 0.5 * height]))
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.0, 0.15 * height, 1.6 * height]
        )
        weight = np.array([0.0, model.total_mass * model.gravity])
        self.pose(model.equilibrium[: model.n_links], weight, "K_B", vis)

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
                node = self.vis[f"robot/link{i}/visual{k}"]
                node.set_object(shape, material)
                node.set_transform(pose)
                count += 1
        return count > 0

    def _draw_segments(self, rest: np.ndarray) -> None:
        """Cylinders from each joint to the next (when the source has no visuals)."""
        for i in range(self.model.n_links):
            length = float(np.linalg.norm(rest[i + 1] - rest[i]))
            node = self.vis[f"robot/link{i}/segment"]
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
            frame = _rotation_y(-float(angles[i]))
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
            _set_scale(target[name], [1.0, max(size, 1e-3), 1.0])
        marker = _translation([points[-1, 0], 0.0, points[-1, 1] + 4.0 * self.radius])
        for name in MODE_COLOURS:
            target[f"mode/{name}"].set_transform(marker)
            _set_visible(target[f"mode/{name}"], name == mode)

    def animate(self, result, frames_per_second: int = FRAMES_PER_SECOND) -> dict:
        """Send the whole run as a meshcat animation that plays at once; return its timeline.

        Frame f shows the simulated time ``simulated_time(f / fps)``: the first
        :data:`SLOW_MOTION_SPAN` s slowed :data:`SLOW_MOTION_FACTOR` times.
        """
        clip = animation.Animation(default_framerate=frames_per_second)
        n = self.model.n_links
        self.pose(result.x[0, :n], result.grf[0], str(result.mode[0]), self.vis)
        slow_until = SLOW_MOTION_SPAN * SLOW_MOTION_FACTOR
        playback = np.arange(0.0, slow_until + result.t[-1], 1.0 / frames_per_second)
        times = simulated_time(playback)
        times = times[times <= result.t[-1]]
        indices = np.searchsorted(result.t, times).clip(0, result.t.size - 1)
        for frame, k in enumerate(indices):
            with clip.at_frame(self.vis, frame) as target:
                self.pose(result.x[k, :n], result.grf[k], str(result.mode[k]), target)
        self.vis.set_animation(clip, play=True, repetitions=1)
        errors = np.linalg.norm(state_error(result.x[indices], result.equilibrium), axis=1)
        return {
            "fps": frames_per_second,
            "time": np.round(result.t[indices], 4).tolist(),
            "mode": [str(m) for m in result.mode[indices]],
            "margin": np.round(result.cone_margin[indices], 2).tolist(),
            "error": np.round(errors, 4).tolist(),
            "slow_until": slow_until,
            "slow_factor": SLOW_MOTION_FACTOR,
        }


def simulated_time(playback: np.ndarray) -> np.ndarray:
    """The simulated time shown at each playback time (s): slow first, then real time."""
    slow_until = SLOW_MOTION_SPAN * SLOW_MOTION_FACTOR
    playback = np.asarray(playback, dtype=float)
    return np.where(
        playback < slow_until,
        playback / SLOW_MOTION_FACTOR,
        SLOW_MOTION_SPAN + (playback - slow_until),
    )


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


def _translation(position) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, 3] = position
    return transform


def _set_scale(target, scale) -> None:
    if isinstance(target, animation.AnimationFrameVisualizer):
        target.set_property("scale", "vector3", list(scale))
    else:
        target.set_property("scale", list(scale))


def _set_visible(target, visible: bool) -> None:
    if isinstance(target, animation.AnimationFrameVisualizer):
        target.set_property("visible", "boolean", bool(visible))
    else:
        target.set_property("visible", bool(visible))


def write_animation_html(result, model, path: Path) -> Path:
    """The run as a self-contained HTML animation (no server, no network)."""
    window = RecordingWindow()
    scene = RecoveryScene(meshcat.Visualizer(window=window), model)
    timeline = scene.animate(result)
    path = Path(path)
    path.write_text(window.html(timeline))
    return path
