"""``load_biped``: any URDF biped or planar chain to a :class:`StandingModel`."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from numbers import Real
from pathlib import Path

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import NotUrdfError, SettingError
from gaitstop.model.reduction import reduce_to_planar_chain
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.urdf_tree import parse_urdf
from gaitstop.robots import StandingOptions, builtin_robot, builtin_robots

ENCODING_DECLARATION = re.compile(rb"""^\s*<\?xml[^>]*encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")


def read_urdf_file(path: Path) -> str:
    """The text of a URDF file, decoded as its XML declaration says (UTF-8 by default).

    Raises
    ------
    NotUrdfError
        The path is missing, a directory, unreadable, binary, or not text in
        its declared encoding; the message names the file.
    """
    label = str(path)[:200]
    try:
        if path.is_dir():
            raise NotUrdfError(label, "is a directory, not a URDF file")
        if not path.is_file():
            raise NotUrdfError(label, "no such file")
        data = path.read_bytes()
    except OSError as error:
        raise NotUrdfError(label, f"cannot be read ({error.strerror or error})") from error
    if b"\x00" in data:
        raise NotUrdfError(label, "is a binary file, not URDF text")
    declared = ENCODING_DECLARATION.match(data)
    encoding = declared.group(1).decode() if declared else "utf-8"
    try:
        return data.decode(encoding)
    except LookupError as error:
        raise NotUrdfError(label, f"declares an unknown encoding {encoding!r}") from error
    except UnicodeDecodeError as error:
        raise NotUrdfError(
            label, f"is not {encoding} text (byte {error.start}: {data[error.start]:#04x})"
        ) from error


def _is_file(path: Path) -> bool:
    try:
        return path.is_file() or path.is_dir()
    except OSError:
        return True  # let read_urdf_file name the problem (e.g. a name too long)


def _read_source(source: str | Path) -> tuple[str, str, StandingOptions]:
    """URDF text, a label for messages, and default options for ``source``."""
    if isinstance(source, Path):
        return read_urdf_file(source), str(source), StandingOptions()
    if not isinstance(source, str):
        raise NotUrdfError(
            repr(source), f"expected a robot name, path or URDF text, got {type(source).__name__}"
        )
    if source.lstrip().startswith("<"):
        return source, "<URDF string>", StandingOptions()
    if source in builtin_robots():
        robot = builtin_robot(source)
        return robot.urdf.read_text(), str(robot.urdf), robot.standing_options()
    path = Path(source)
    if _is_file(path):
        return read_urdf_file(path), str(path)[:200], StandingOptions()
    raise NotUrdfError(
        source[:200], f"neither a built-in robot {sorted(builtin_robots())} nor an existing file"
    )


def load_biped(
    source: str | Path,
    *,
    foot_frame: str | None = None,
    swing_foot_frame: str | None = None,
    locked_joints: Sequence[str] | None = None,
    gravity: float | None = None,
    friction_coefficient: float | None = None,
    max_normal_force: float | None = None,
) -> StandingModel:
    """Load a standing model from a built-in name, a URDF path or a URDF string.

    A chain rooted at its foot (a ``*foot*`` link carrying the pivot joint, or
    a root link with a single joint) loads as it is. A biped tree is re-rooted
    at the stance foot, its two legs merged (identical configuration, GRF
    shared), and the joints that leave the sagittal plane locked at zero.

    Parameters
    ----------
    source : str or pathlib.Path
        "rabbit", "acrobot", "chain4", "rabbit5", "bolt", a path, or URDF text.
    foot_frame, swing_foot_frame : str, optional
        Stance and swing foot links; by default the links named ``*foot*``
        (the first in alphabetical order stands).
    locked_joints : sequence of str, optional
        Joints held at zero; default: those perpendicular to the sagittal axis.
    gravity : float, optional
        m/s²; default from the built-in robot's YAML, else 9.81.
    friction_coefficient : float, optional
        μ; default from the built-in robot's YAML, else 0.6.
    max_normal_force : float, optional
        F_max in N; default from the built-in robot's YAML, else unbounded.

    Returns
    -------
    StandingModel

    Raises
    ------
    gaitstop.errors.RobotDescriptionError
        With the offending joint, link or frame named (see :mod:`gaitstop.errors`).
    gaitstop.errors.SettingError
        ``gravity``, ``friction_coefficient`` or ``max_normal_force`` not a number > 0.
    """
    gravity = _positive("gravity", gravity, "m/s²")
    friction_coefficient = _positive("friction_coefficient", friction_coefficient, "")
    max_normal_force = _positive("max_normal_force", max_normal_force, "N", infinite=True)
    text, label, defaults = _read_source(source)
    tree = parse_urdf(text, label)
    chain = reduce_to_planar_chain(tree, foot_frame, swing_foot_frame, locked_joints)
    cone = FrictionCone(
        mu=defaults.friction_coefficient if friction_coefficient is None else friction_coefficient,
        f_max=defaults.max_normal_force if max_normal_force is None else max_normal_force,
    )
    return StandingModel(chain, defaults.gravity if gravity is None else gravity, cone)


def _positive(name: str, value, unit: str, infinite: bool = False) -> float | None:
    """``value`` as a float (None passes), or :class:`SettingError` unless a real number > 0."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, Real):
        raise SettingError(name, value, f"a number > 0 {unit}".rstrip())
    value = float(value)
    if not (value > 0.0 and (math.isfinite(value) or (infinite and value == math.inf))):
        allowed = "a number > 0" + (" (inf for none)" if infinite else ", finite")
        raise SettingError(name, value, f"{allowed} {unit}".rstrip())
    return value
