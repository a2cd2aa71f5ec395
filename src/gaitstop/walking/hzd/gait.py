"""A periodic walking gait: its virtual constraints, fixed point and measured properties.

Gaits are JSON files, the built-in ones in the checkout's ``robots/gaits/``
(shipped as ``gaitstop/data/robots/gaits/``), named ``<robot>_<speed>.json``
with the target speed in m/s to one decimal (``rabbit5_0.6.json``);
``scripts/optimise_gaits.py`` regenerates them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitstop.errors import GaitFileError
from gaitstop.model.catalogue import data_directory
from gaitstop.walking.hzd.controller import HZDController, HZDGains
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.model.walker import Walker

FORMAT = "gaitstop-gait-1"


@dataclass(frozen=True)
class Gait:
    """A periodic gait of a walker under its HZD controller.

    Attributes
    ----------
    robot : str
    coordinates : tuple of str
        Names of q[1:] (the URDF joints), to check a gait against a walker.
    target_speed : float
        m/s, what the optimiser was asked for.
    constraints : VirtualConstraints
    gains : HZDGains
    fixed_point : numpy.ndarray
        x⁺*, the post-impact state of the periodic orbit (2n,).
    properties : dict
        Measured on the closed loop (see :func:`gaitstop.walking.hzd.gait_check.check_gait`):
        speed, step length and duration, torques, cone margins, eigenvalues, …
    """

    robot: str
    coordinates: tuple[str, ...]
    target_speed: float
    constraints: VirtualConstraints
    gains: HZDGains
    fixed_point: np.ndarray
    properties: dict = field(default_factory=dict)

    def controller(self, walker: Walker) -> HZDController:
        """The HZD controller of this gait on ``walker``.

        Raises
        ------
        GaitFileError
            The gait was made for a walker with other joints.
        """
        if tuple(walker.chain.joint_names) != self.coordinates:
            raise GaitFileError(
                self.robot,
                f"gait for joints {list(self.coordinates)}, walker has "
                f"{list(walker.chain.joint_names)}",
            )
        return HZDController(walker, self.constraints, self.gains)

    def to_json(self) -> dict:
        """The gait as a JSON-ready dict."""
        return {
            "format": FORMAT,
            "robot": self.robot,
            "coordinates": list(self.coordinates),
            "target_speed": self.target_speed,
            "bezier_coefficients": self.constraints.coefficients.tolist(),
            "theta_plus": self.constraints.theta_plus,
            "theta_minus": self.constraints.theta_minus,
            "phase_coefficients": self.constraints.phase_coefficients.tolist(),
            "gains": {"proportional": self.gains.proportional, "derivative": self.gains.derivative},
            "fixed_point": self.fixed_point.tolist(),
            "properties": self.properties,
        }

    @classmethod
    def from_json(cls, document: dict, source: str = "<dict>") -> Gait:
        """The gait of a dict written by :meth:`to_json`.

        Raises
        ------
        GaitFileError
            Another format, or a field missing.
        """
        if document.get("format") != FORMAT:
            raise GaitFileError(source, f"format {document.get('format')!r}, expected {FORMAT!r}")
        try:
            constraints = VirtualConstraints(
                coefficients=np.array(document["bezier_coefficients"], dtype=float),
                theta_plus=float(document["theta_plus"]),
                theta_minus=float(document["theta_minus"]),
                phase_coefficients=np.array(document["phase_coefficients"], dtype=float),
            )
            return cls(
                robot=document["robot"],
                coordinates=tuple(document["coordinates"]),
                target_speed=float(document["target_speed"]),
                constraints=constraints,
                gains=HZDGains(**document["gains"]),
                fixed_point=np.array(document["fixed_point"], dtype=float),
                properties=dict(document.get("properties", {})),
            )
        except KeyError as error:
            raise GaitFileError(source, f"missing field {error}") from error

    def to_text(self) -> str:
        """The gait file's text (JSON)."""
        return json.dumps(self.to_json(), indent=1) + "\n"

    def save(self, path: Path) -> None:
        """Write the gait as JSON."""
        path.write_text(self.to_text())

    @classmethod
    def load(cls, path: Path) -> Gait:
        """Read a gait file.

        Raises
        ------
        GaitFileError
            Missing, not JSON, or not a gait.
        """
        try:
            document = json.loads(Path(path).read_text())
        except OSError as error:
            raise GaitFileError(str(path), f"cannot be read ({error.strerror or error})") from error
        except json.JSONDecodeError as error:
            raise GaitFileError(str(path), f"not JSON ({error})") from error
        return cls.from_json(document, str(path))


def gait_directory() -> Path:
    """Where the built-in gaits are."""
    return data_directory("robots") / "gaits"


def gait_file_name(robot: str, speed: float) -> str:
    """``<robot>_<speed>.json``, the speed in m/s to one decimal."""
    return f"{robot}_{speed:.1f}.json"


def builtin_gaits(robot: str = "rabbit5") -> dict[float, Path]:
    """The built-in gait files of ``robot`` by target speed (m/s)."""
    prefix = f"{robot}_"
    return {
        float(path.stem[len(prefix) :]): path
        for path in sorted(gait_directory().glob(f"{prefix}*.json"))
    }


SPEED_TOLERANCE = 1e-6
"""m/s: a requested speed names a built-in gait when this close to its target (no rounding)."""


def load_gait(speed: float, robot: str = "rabbit5") -> Gait:
    """The built-in gait of ``robot`` at target ``speed`` (m/s).

    Raises
    ------
    GaitFileError
        No such gait; the message lists the speeds there are.
    """
    gaits = builtin_gaits(robot)
    for target, path in gaits.items():
        if abs(target - speed) < SPEED_TOLERANCE:
            return Gait.load(path)
    raise GaitFileError(
        str(gait_directory() / gait_file_name(robot, speed)),
        f"no built-in gait; speeds available for {robot!r}: {sorted(gaits)}",
    )
