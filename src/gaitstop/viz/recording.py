"""A meshcat window that records instead of serving, and the offline page it writes.

:class:`RecordingWindow` stands in for meshcat's server connection: it keeps
the packed commands, and :meth:`RecordingWindow.html` writes them into
``recording_page.html`` with meshcat's viewer script inlined, so the file
opens from disk with no server and no network. The page adds an overlay (the
simulated time, active controller, cone margin and ‖x − x*‖ of the frame on
screen, the colour legend, camera presets, replay) and a timeline bar
coloured by the active controller with a tick at every switch (click to jump).
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from string import Template

import meshcat
import umsgpack

PAGE = Path(__file__).with_name("recording_page.html")


class RecordingWindow:
    """A meshcat window that records commands instead of sending them to a server."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        """Keep the command, packed as meshcat's viewer expects it."""
        self.commands.append(umsgpack.packb(command.lower()))

    def html(
        self,
        timeline: dict,
        cameras: dict[str, list[float]],
        colours: dict[str, str],
        caption: dict[str, str],
    ) -> str:
        """A self-contained page: meshcat's viewer, every recorded command, the overlay.

        Parameters
        ----------
        timeline : dict
            From :meth:`~gaitstop.viz.scene.RecoveryScene.animate`: per
            animation frame the simulated time, controller, cone margin and
            ‖x − x*‖, and the frame rate and slow-motion span.
        cameras : dict
            Preset name → camera position in meshcat's camera frame.
        colours : dict
            Controller name → CSS colour, for the legend and the timeline.
        caption : dict
            ``title``, ``weight_length`` (the weight's arrow as a multiple of
            the robot's height) and ``cap_text`` (the F_max cap's legend, or "").
        """
        script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
        legend = "".join(
            f'<span style="color:{colour}">&#9679;</span> {mode} '
            for mode, colour in colours.items()
        )
        buttons = " ".join(
            f'<button id="gaitstop-camera-{name}">{name}</button>' for name in cameras
        )
        return Template(PAGE.read_text()).substitute(
            title=caption["title"],
            weight_length=caption["weight_length"],
            cap_text=caption["cap_text"],
            legend=legend,
            camera_buttons=buttons,
            script=script,
            commands=",\n".join(f'"{base64.b64encode(c).decode()}"' for c in self.commands),
            timeline=json.dumps(timeline),
            cameras=json.dumps(cameras),
            colours=json.dumps(colours),
        )
