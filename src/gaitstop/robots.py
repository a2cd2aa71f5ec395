"""Built-in robots: their URDF files and standing options (robots/*.yaml)."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import yaml

from gaitstop.errors import NotUrdfError

REPOSITORY = Path(__file__).resolve().parents[2]
URDF_DIRECTORY = REPOSITORY / "urdf"
ROBOTS_DIRECTORY = REPOSITORY / "robots"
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
    chain = {
        name: BuiltinRobot(name, URDF_DIRECTORY / f"{name}.urdf", ROBOTS_DIRECTORY / f"{name}.yaml")
        for name in ("acrobot", "chain4", "rabbit")
    }
    chain["rabbit5"] = BuiltinRobot(
        "rabbit5", URDF_DIRECTORY / "rabbit5.urdf", ROBOTS_DIRECTORY / "rabbit.yaml"
    )
    chain["bolt"] = BuiltinRobot(
        "bolt", example_robot_data_file(BOLT_URDF), ROBOTS_DIRECTORY / "bolt.yaml"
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
