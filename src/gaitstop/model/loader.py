"""``load_biped``: any URDF biped or planar chain to a :class:`StandingModel`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import NotUrdfError
from gaitstop.model.reduction import reduce_to_planar_chain
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.urdf_tree import parse_urdf
from gaitstop.robots import StandingOptions, builtin_robot, builtin_robots


def _read_source(source: str | Path) -> tuple[str, str, StandingOptions]:
    """URDF text, a label for messages, and default options for ``source``."""
    if isinstance(source, Path):
        if not source.is_file():
            raise NotUrdfError(str(source), "no such file")
        return source.read_text(), str(source), StandingOptions()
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
    if path.is_file():
        return path.read_text(), str(path), StandingOptions()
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
    """
    text, label, defaults = _read_source(source)
    tree = parse_urdf(text, label)
    chain = reduce_to_planar_chain(tree, foot_frame, swing_foot_frame, locked_joints)
    cone = FrictionCone(
        mu=defaults.friction_coefficient if friction_coefficient is None else friction_coefficient,
        f_max=defaults.max_normal_force if max_normal_force is None else max_normal_force,
    )
    return StandingModel(chain, defaults.gravity if gravity is None else gravity, cone)
