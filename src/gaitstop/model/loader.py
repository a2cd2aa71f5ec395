"""``load_biped``: any URDF biped or planar chain to a :class:`StandingModel`."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from numbers import Real
from pathlib import Path

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import NotUrdfError, SettingError
from gaitstop.model.catalogue import StandingOptions, builtin_robot, builtin_robots
from gaitstop.model.flat_foot import stand_on_flat_foot
from gaitstop.model.foot_geometry import given_footprint, sole_extent
from gaitstop.model.joint_selection import ReductionWarning, choose_feet, select_joints
from gaitstop.model.posture import parse_up_axis, resolve_posture
from gaitstop.model.posture_search import clear_posture_offsets, offset_chain, posture_problems
from gaitstop.model.reduction import foot_links, reduce_to_planar_chain
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.urdf_tree import KinematicTree, parse_urdf
from gaitstop.model.xacro_source import expand_xacro, is_xacro, xacro_arguments

ENCODING_DECLARATION = re.compile(rb"""^\s*<\?xml[^>]*encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")
OPTIONS_ELEMENT = "gaitstop"
CONTACTS = ("point", "flat")
"""What a chain may stand on (``load_biped(contact=…)``)."""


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


@dataclasses.dataclass(frozen=True)
class _Source:
    """A URDF's text, a label for messages, its file (if any) and default options."""

    text: str
    label: str
    path: Path | None
    options: StandingOptions


PACKAGE_MARKER = "package.xml"
"""The file that marks a ROS package's root folder."""


ROS_PACKAGE_PATH = "ROS_PACKAGE_PATH"
"""The environment variable whose folders (``:``-separated) hold ROS packages."""


def package_folders(package_dirs: Sequence[str | Path] | None) -> tuple[Path, ...]:
    """The folders ``package://`` meshes are looked for in, beyond the URDF's own.

    ``package_dirs`` (each an existing folder, checked), then the folders of
    ``$ROS_PACKAGE_PATH`` that exist: as Pinocchio's loaders take them, a
    folder holding packages (``<folder>/<name>/…``) or a package itself.

    Raises
    ------
    SettingError
        ``package_dirs`` is text (not a list) or names a folder that is not there.
    """
    if isinstance(package_dirs, (str, Path)):
        raise SettingError("package_dirs", str(package_dirs), "a list of folders")
    folders = []
    for folder in package_dirs or ():
        if not isinstance(folder, (str, Path)) or not Path(folder).is_dir():
            raise SettingError("package_dirs", folder, "each an existing folder")
        folders.append(Path(folder).resolve())
    for entry in os.environ.get(ROS_PACKAGE_PATH, "").split(os.pathsep):
        if entry and Path(entry).is_dir():
            folders.append(Path(entry).resolve())
    return tuple(dict.fromkeys(folders))


def mesh_roots(urdf: Path | None) -> tuple[Path, ...]:
    """The folders a URDF's meshes may come from: its own folder, then its package's.

    The first is the URDF's folder (relative mesh paths start there); the
    second the nearest folder above it holding a ``package.xml`` (up to three
    levels), else, in the usual ``robot/urdf/x.urdf`` + ``robot/meshes/``
    layout (a folder named urdf, robots or xacro), the one above; none for
    URDF text. A mesh path anywhere else (absolute, ``file://``, ``../`` out
    of the package) is refused by the viewer, which says so: a page shared
    with others must not carry a file the user did not mean to give away.
    """
    if urdf is None:
        return ()
    folder = Path(urdf).resolve().parent
    for candidate in (folder, *list(folder.parents)[:3]):
        if (candidate / PACKAGE_MARKER).is_file():
            return (folder, candidate)
    if folder.name in ("urdf", "robots", "xacro"):
        return (folder, folder.parent)
    return (folder,)


def read_source(source: str | Path) -> _Source:
    if isinstance(source, Path):
        return _Source(read_urdf_file(source), str(source), source, StandingOptions())
    if not isinstance(source, str):
        raise NotUrdfError(
            repr(source), f"expected a robot name, path or URDF text, got {type(source).__name__}"
        )
    if source.lstrip().startswith("<"):
        return _Source(source, "<URDF string>", None, StandingOptions())
    if source in builtin_robots():
        robot = builtin_robot(source)
        return _Source(
            read_urdf_file(robot.urdf), str(robot.urdf), robot.urdf, robot.standing_options()
        )
    path = Path(source)
    if _is_file(path):
        return _Source(read_urdf_file(path), str(path)[:200], path, StandingOptions())
    raise NotUrdfError(
        source[:200], f"neither a built-in robot {sorted(builtin_robots())} nor an existing file"
    )


def declared_options(text: str, defaults: StandingOptions) -> StandingOptions:
    """The ``<gaitstop gravity=… friction_coefficient=… max_normal_force=…/>`` of a URDF.

    A URDF does not hold these physical options; gaitstop's built-in URDFs
    carry them in this element (other readers ignore it), so a built-in
    robot loaded by path is the same robot as by name. Attributes it does not
    give keep ``defaults``.
    """
    try:
        element = ET.fromstring(text).find(OPTIONS_ELEMENT)
    except ET.ParseError:
        return defaults  # parse_urdf names the XML error
    if element is None:
        return defaults
    values = {}
    for field in dataclasses.fields(StandingOptions):
        if field.name in element.attrib:
            given = element.get(field.name)
            try:
                number = float(given)
            except ValueError as error:
                raise NotUrdfError(
                    "<gaitstop>", f"{field.name}={given!r} is not a number"
                ) from error
            # only F_max may be infinite (no bound); gravity and μ must be finite
            infinite = field.name == "max_normal_force"
            values[field.name] = _positive(field.name, number, "", infinite=infinite)
    return dataclasses.replace(defaults, **values)


def load_biped(
    source: str | Path,
    *,
    foot_frame: str | None = None,
    swing_foot_frame: str | None = None,
    locked_joints: Sequence[str] | None = None,
    keep_joints: Sequence[str] | None = None,
    posture: str | Mapping[str, float] | None = None,
    srdf: str | Path | None = None,
    up_axis: str | Sequence[float] | None = None,
    gravity: float | None = None,
    friction_coefficient: float | None = None,
    max_normal_force: float | None = None,
    xacro_args: Mapping[str, str | float] | None = None,
    package_dirs: Sequence[str | Path] | None = None,
    contact: str = "point",
    footprint: tuple[float, float] | None = None,
) -> StandingModel:
    """Load a standing model from a built-in name, a URDF or xacro path, or their text.

    A chain rooted at its foot (a ``*foot*`` link carrying the pivot joint, or
    a root link with a single joint) loads as it is. A biped tree is re-rooted
    at the stance foot and its two legs merged (identical configuration, GRF
    shared); the joints parallel to the sagittal axis on the path between the
    feet are kept, every other joint is locked at the posture, and
    ``model.reduction`` says which and why.

    Parameters
    ----------
    source : str or pathlib.Path
        "rabbit", "acrobot", "chain4", "rabbit5", "bolt", a path, or URDF text;
        a ``*.xacro`` file (or text in xacro's namespace) is expanded first.
    foot_frame, swing_foot_frame : str, optional
        Stance and swing foot links; by default the links named ``*foot*`` or
        ``*sole*`` (leaves preferred; the first in alphabetical order stands).
    locked_joints : sequence of str, optional
        Joints locked in addition to the automatic ones.
    keep_joints : sequence of str, optional
        Exactly the joints to keep (both legs' joints for a biped, and for a
        humanoid a waist or torso pitch joint: a chain link above the merged
        legs; Talos with ``torso_2_joint`` stands on 5 links).
    posture : str or mapping of str to float, optional
        The posture the chain stands in: an SRDF group state (e.g.
        "half_sitting") or joint values in rad; unnamed joints at zero. The
        equilibrium is this posture turned about the foot until the centre of
        mass is above it; its holding torques are the default initial torques.
    srdf : str or pathlib.Path, optional
        The SRDF holding ``posture``; by default the ``*.srdf`` beside the URDF
        or in a sibling ``srdf`` folder.
    up_axis : str or sequence of float, optional
        The URDF root frame's up direction ("z", "-y", … or a vector); default +z.
    gravity : float, optional
        m/s²; default from the URDF's ``<gaitstop>`` element or the built-in
        robot's YAML, else 9.81.
    friction_coefficient : float, optional
        μ; default as for gravity, else 0.6.
    max_normal_force : float, optional
        F_max in N; default as for gravity, else unbounded.
    xacro_args : mapping of str to str or float, optional
        A xacro source's arguments (``name:=value`` on xacro's command line).
    package_dirs : sequence of str or pathlib.Path, optional
        Folders holding the packages of ``package://`` meshes (as Pinocchio's
        loaders take them; ``$ROS_PACKAGE_PATH``'s are added). The viewer
        reads meshes from these, the URDF's folder and its package only, and
        warns of any it could not find.
    contact : {"point", "flat"}
        What the chain stands on. "point": it pivots on the foot point (the
        sole frame), its foot link part of link 0. "flat": the foot lies flat,
        its footprint read from its URDF geometry (``model.chain.sole``), and
        the chain pivots on the ankle (the first kept joint, now actuated;
        :func:`~gaitstop.model.flat_foot.stand_on_flat_foot`).
    footprint : tuple of float, optional
        ``(back, front)``, m: how far the stance foot's sole reaches behind and
        ahead of the foot point along the chain's +x, for a foot whose URDF
        geometry does not give it (or gives it wrong).

    Returns
    -------
    StandingModel

    Raises
    ------
    gaitstop.errors.RobotDescriptionError
        With the offending joint, link or frame named (see :mod:`gaitstop.errors`).
    gaitstop.errors.XacroError
        A xacro source did not expand (a missing argument, an unknown macro).
    gaitstop.errors.FootGeometryError
        ``contact="flat"`` for a foot without a footprint or an ankle above it.
    gaitstop.errors.SettingError
        ``gravity``, ``friction_coefficient`` or ``max_normal_force`` not a number > 0;
        ``xacro_args`` for a source that is not xacro; an unknown ``contact``.
    """
    if contact not in CONTACTS:
        raise SettingError("contact", contact, f"one of {CONTACTS}")
    if footprint is not None:
        given_footprint(footprint)  # refused before anything is read
    gravity = _positive("gravity", gravity, "m/s²")
    friction_coefficient = _positive("friction_coefficient", friction_coefficient, "")
    max_normal_force = _positive("max_normal_force", max_normal_force, "N", infinite=True)
    arguments = xacro_arguments(xacro_args)
    packages = package_folders(package_dirs)
    given = read_source(source)
    if is_xacro(given.text, given.path):
        label = given.label if given.path is not None else "<xacro string>"
        expanded = expand_xacro(given.text, label, given.path, arguments)
        given = dataclasses.replace(given, text=expanded)
    elif arguments:
        raise SettingError(
            "xacro_args", arguments, f"only for a xacro source; {given.label} is URDF"
        )
    defaults = declared_options(given.text, given.options)
    joint_values = resolve_posture(posture, None if srdf is None else Path(srdf), given.path)
    up = parse_up_axis(up_axis)
    nominal = parse_urdf(given.text, given.label, None, up)
    if isinstance(posture, str):  # an SRDF state may name joints of a sibling model
        joint_values = {name: v for name, v in joint_values.items() if name in nominal.joints}
    feet = choose_feet(nominal, foot_frame, swing_foot_frame)
    selection = select_joints(
        nominal,
        feet,
        _names("locked_joints", locked_joints) or (),
        _names("keep_joints", keep_joints),
    )
    planar, zeroed = selection.planar_posture(joint_values)
    tree = parse_urdf(given.text, given.label, planar, up) if planar else nominal
    cone = FrictionCone(
        mu=defaults.friction_coefficient if friction_coefficient is None else friction_coefficient,
        f_max=defaults.max_normal_force if max_normal_force is None else max_normal_force,
    )
    chain = reduce_to_planar_chain(tree, feet, selection, zeroed)
    roots = mesh_roots(given.path) + packages
    if footprint is None:
        links = foot_links(tree, feet, selection)
        sole = sole_extent(tree, links, roots, chain.reduction.sagittal_axis, feet.stance)
    else:
        sole = given_footprint(footprint)
    chain = dataclasses.replace(chain, mesh_roots=roots, sole=sole)
    if contact == "flat":
        chain = stand_on_flat_foot(chain)
    model = StandingModel(chain, defaults.gravity if gravity is None else gravity, cone)
    return _standing_posture(model)


def _standing_posture(model: StandingModel) -> StandingModel:
    """The model, its posture moved (and said) if standing upright in it puts a part below the
    ground or a joint at its range's end (:mod:`gaitstop.model.posture_search`)."""
    problems = posture_problems(model)
    if not problems:
        return model
    offsets = clear_posture_offsets(model)
    if offsets is None or not np.any(offsets):
        return model  # right, or no posture puts it right: the initial-state check names it
    chain = model.chain
    moved = {name: float(value) for name, value in zip(chain.joint_names, offsets) if value}
    report = dataclasses.replace(chain.reduction, posture_adjusted=moved)
    chain = dataclasses.replace(offset_chain(chain, offsets), reduction=report)
    warnings.warn(
        f"{model.name}: standing upright in its posture {' and '.join(problems)};"
        " the posture is moved by "
        + ", ".join(f"{name} {value:+.3f} rad" for name, value in moved.items())
        + " (model.reduction.posture_adjusted)",
        ReductionWarning,
        stacklevel=3,
    )
    return StandingModel(chain, model.gravity, model.friction_cone)


def standing_model_from_tree(
    tree: KinematicTree, gravity: float, friction_cone: FrictionCone
) -> StandingModel:
    """The standing model of an already parsed robot, as :func:`load_biped` makes it by default.

    The feet are found by name, the automatic joint selection applies and
    the posture is the URDF's zero: what ``load_biped(source)`` gives with no
    options, without reading or parsing the description again (a walker's
    legs-together model, :meth:`gaitstop.walking.Walker.standing_model`).

    Parameters
    ----------
    tree : KinematicTree
        From :func:`~gaitstop.model.urdf_tree.parse_urdf`.
    gravity : float
        m/s².
    friction_cone : FrictionCone

    Returns
    -------
    StandingModel
    """
    feet = choose_feet(tree, None, None)
    selection = select_joints(tree, feet, (), None)
    return StandingModel(reduce_to_planar_chain(tree, feet, selection, {}), gravity, friction_cone)


def _names(name: str, joints: Sequence[str] | None) -> list[str] | None:
    if joints is None:
        return None
    if isinstance(joints, str) or not all(isinstance(joint, str) for joint in joints):
        raise SettingError(name, joints, "a list of joint names")
    return list(joints)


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
