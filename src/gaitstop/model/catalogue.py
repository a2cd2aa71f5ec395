"""Built-in robots: their URDF files and standing options (robots/*.yaml).

The checkout's top-level ``urdf/``, ``robots/`` and ``scripts/`` are shipped
in the wheel as ``gaitstop/data/{urdf,robots,scripts}`` (pyproject's
package-dir); :func:`data_directory` finds them there, or in the checkout when
gaitstop runs from its source tree (an editable install).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path

import yaml

from gaitstop.errors import NotUrdfError

DATA_FOLDERS = ("urdf", "robots", "scripts")


def data_directory(kind: str) -> Path:
    """The folder of gaitstop's ``kind`` data ("urdf", "robots" or "scripts").

    The installed package's ``gaitstop/data/<kind>`` (a regular wheel), else the
    source checkout's top-level ``<kind>/``.
    """
    if kind not in DATA_FOLDERS:
        raise ValueError(f"unknown data folder {kind!r}; one of {DATA_FOLDERS}")
    packaged = Path(str(resources.files("gaitstop"))) / "data" / kind
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[3] / kind


BOLT_URDF = "cmeel.prefix/share/example-robot-data/robots/bolt_description/robots/bolt.urdf"


@dataclass(frozen=True)
class StandingOptions:
    """Physical options of a standing robot that a URDF does not hold."""

    gravity: float = 9.81
    friction_coefficient: float = 0.6
    max_normal_force: float = float("inf")


@dataclass(frozen=True)
class BuiltinRobot:
    """A robot shipped with gaitstop: where its URDF is and its standing options."""

    name: str
    urdf: Path
    parameters: Path

    def standing_options(self) -> StandingOptions:
        """Read the ``standing`` block of the robot's YAML."""
        block = yaml.safe_load(self.parameters.read_text())["standing"]
        return StandingOptions(**{key: float(value) for key, value in block.items()})


def example_robot_data_file(relative: str) -> Path:
    """Locate a file shipped by the example-robot-data package (no network)."""
    return Path(metadata.distribution("example-robot-data").locate_file(relative))


def builtin_robots() -> dict[str, BuiltinRobot]:
    """The built-in robots by name."""
    urdf, parameters = data_directory("urdf"), data_directory("robots")
    chain = {
        name: BuiltinRobot(name, urdf / f"{name}.urdf", parameters / f"{name}.yaml")
        for name in ("acrobot", "chain4", "rabbit")
    }
    chain["rabbit5"] = BuiltinRobot("rabbit5", urdf / "rabbit5.urdf", parameters / "rabbit.yaml")
    chain["bolt"] = BuiltinRobot(
        "bolt", example_robot_data_file(BOLT_URDF), parameters / "bolt.yaml"
    )
    return chain


def builtin_robot(name: str) -> BuiltinRobot:
    """The built-in robot ``name``, or :class:`NotUrdfError` listing the known names."""
    robots = builtin_robots()
    if name not in robots:
        raise NotUrdfError(name, f"unknown robot name; built-in robots are {sorted(robots)}")
    robot = robots[name]
    if not robot.urdf.is_file():
        raise NotUrdfError(str(robot.urdf), "built-in URDF missing; run scripts/build_urdf.py")
    return robot
