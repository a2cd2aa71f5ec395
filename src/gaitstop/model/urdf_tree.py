"""Read a URDF into a validated kinematic tree posed at its zero configuration.

Only what the planar reduction needs is kept: each link's inertia in the root
frame, each joint's type, world origin and world axis, with every joint at
zero. Structural problems are reported here with the offending name.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import ClosedLoopError, InertiaError, NotUrdfError, UnsupportedJointError

SUPPORTED_JOINT_TYPES = ("revolute", "continuous", "fixed")
KNOWN_JOINT_TYPES = SUPPORTED_JOINT_TYPES + ("prismatic", "planar", "floating")


@dataclass(frozen=True)
class LinkInertia:
    """A link's inertia in the root frame of the tree at zero configuration.

    Attributes
    ----------
    mass : float
        Mass in kg.
    com : numpy.ndarray
        Centre of mass in the root frame, m, shape (3,).
    rotational_inertia : numpy.ndarray
        Inertia tensor about the centre of mass, in root-frame axes, kg m², shape (3, 3).
    """

    mass: float
    com: np.ndarray
    rotational_inertia: np.ndarray


@dataclass(frozen=True)
class LinkVisual:
    """One ``<visual>`` of a link: its geometry and its pose in the link's frame.

    Attributes
    ----------
    kind : str
        "box", "cylinder", "sphere" or "mesh".
    size : tuple of float
        Box (x, y, z); cylinder (radius, length); sphere (radius,); mesh scale (x, y, z).
    filename : str
        Mesh file name as written in the URDF ("" for primitives).
    origin : numpy.ndarray
        4×4 pose in the link frame.
    rgba : tuple of float
    """

    kind: str
    size: tuple
    filename: str
    origin: np.ndarray
    rgba: tuple


@dataclass(frozen=True)
class TreeJoint:
    """A joint of the tree, posed at zero configuration in the root frame."""

    name: str
    joint_type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    effort_limit: float


@dataclass(frozen=True)
class KinematicTree:
    """A URDF's links and joints, validated, at zero configuration.

    Attributes
    ----------
    name : str
        The robot's name.
    root : str
        The root link.
    links : dict of str to LinkInertia
        Every link (massless links have mass 0).
    link_origins : dict of str to numpy.ndarray
        Each link frame's origin in the root frame.
    link_rotations : dict of str to numpy.ndarray
        Each link frame's orientation in the root frame.
    visuals : dict of str to list of LinkVisual
        Each link's visual geometry.
    joints : dict of str to TreeJoint
        Every joint by name.
    """

    name: str
    root: str
    links: dict[str, LinkInertia]
    link_origins: dict[str, np.ndarray]
    joints: dict[str, TreeJoint]
    link_rotations: dict[str, np.ndarray]
    visuals: dict[str, list[LinkVisual]]


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw to a rotation matrix, ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _floats(element: ET.Element | None, attribute: str, default: str, where: str) -> np.ndarray:
    text = default if element is None else element.get(attribute, default)
    try:
        return np.array([float(v) for v in text.split()])
    except ValueError as error:
        raise NotUrdfError(where, f"attribute {attribute}={text!r} is not numeric") from error


def _origin(element: ET.Element | None, where: str) -> tuple[np.ndarray, np.ndarray]:
    xyz = _floats(element, "xyz", "0 0 0", where)
    rpy = _floats(element, "rpy", "0 0 0", where)
    if xyz.shape != (3,) or rpy.shape != (3,):
        raise NotUrdfError(where, "origin needs three xyz and three rpy values")
    return xyz, rotation_from_rpy(*rpy)


def _read_inertial(link: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia tensor of a link, in the link's own frame."""
    name = link.get("name", "")
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    mass_element = inertial.find("mass")
    mass = float(_floats(mass_element, "value", "0", name)[0])
    xyz, rotation = _origin(inertial.find("origin"), name)
    tensor = inertial.find("inertia")
    values = {
        key: float(_floats(tensor, key, "0", name)[0])
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    }
    inertia = np.array(
        [
            [values["ixx"], values["ixy"], values["ixz"]],
            [values["ixy"], values["iyy"], values["iyz"]],
            [values["ixz"], values["iyz"], values["izz"]],
        ]
    )
    if not np.isfinite(mass) or mass < 0.0:
        raise InertiaError(name, f"mass {mass} is negative or not finite")
    if mass > 0.0 and np.linalg.eigvalsh(inertia).min() <= 0.0:
        raise InertiaError(name, "rotational inertia is not positive definite")
    return mass, xyz, rotation @ inertia @ rotation.T


def parse_urdf(text: str, source: str) -> KinematicTree:
    """Parse URDF text into a validated :class:`KinematicTree` at zero configuration.

    Parameters
    ----------
    text : str
        The URDF document.
    source : str
        Where it came from, for error messages.

    Returns
    -------
    KinematicTree

    Raises
    ------
    NotUrdfError
        The text is not XML with a ``<robot>`` root, or has malformed numbers.
    ClosedLoopError
        A link is the child of two joints, or the links do not form one tree.
    UnsupportedJointError
        A joint is not revolute, continuous or fixed.
    InertiaError
        A link has a negative mass or a non-positive-definite inertia.
    """
    try:
        root_element = ET.fromstring(text)
    except ET.ParseError as error:
        raise NotUrdfError(source, f"XML parse error: {error}") from error
    if root_element.tag != "robot":
        raise NotUrdfError(source, f"root element is <{root_element.tag}>, not <robot>")

    if root_element.find("{http://www.ros.org/wiki/xacro}macro") is not None or any(
        element.tag.startswith("{http://www.ros.org/wiki/xacro}") for element in root_element
    ):
        raise NotUrdfError(
            source, "is xacro source: expand it first (xacro robot.urdf.xacro > robot.urdf)"
        )
    link_list = root_element.findall("link")
    link_elements = {link.get("name"): link for link in link_list}
    if not link_elements:
        raise NotUrdfError(source, "no <link> elements")
    if len(link_elements) < len(link_list):
        names = [link.get("name") for link in link_list]
        duplicate = next(name for name in names if names.count(name) > 1)
        raise NotUrdfError(source, f"link name {duplicate!r} is used twice")
    joint_elements = root_element.findall("joint")
    joint_names = [joint.get("name", "") for joint in joint_elements]
    if len(set(joint_names)) < len(joint_names):
        duplicate = next(name for name in joint_names if joint_names.count(name) > 1)
        raise NotUrdfError(source, f"joint name {duplicate!r} is used twice")

    parent_of: dict[str, str] = {}
    for joint in joint_elements:
        name = joint.get("name", "")
        joint_type = joint.get("type", "")
        if joint_type not in KNOWN_JOINT_TYPES:
            raise NotUrdfError(source, f"joint {name!r} has unknown type {joint_type!r}")
        parent = joint.find("parent")
        child = joint.find("child")
        if parent is None or child is None:
            raise NotUrdfError(source, f"joint {name!r} lacks <parent> or <child>")
        child_name = child.get("link")
        for link_name in (parent.get("link"), child_name):
            if link_name not in link_elements:
                raise NotUrdfError(source, f"joint {name!r} names unknown link {link_name!r}")
        if child_name in parent_of:
            raise ClosedLoopError(
                child_name, f"child of both {parent_of[child_name]!r} and {name!r}"
            )
        parent_of[child_name] = name

    roots = [link for link in link_elements if link not in parent_of]
    if len(roots) != 1:
        culprit = roots[0] if roots else next(iter(link_elements))
        raise ClosedLoopError(culprit, f"expected one root link, found {roots}")
    root = roots[0]

    by_parent: dict[str, list[ET.Element]] = {}
    for joint in joint_elements:
        by_parent.setdefault(joint.find("parent").get("link"), []).append(joint)

    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {root: (np.zeros(3), np.eye(3))}
    joints: dict[str, TreeJoint] = {}
    stack = [root]
    while stack:
        parent_name = stack.pop()
        parent_position, parent_rotation = poses[parent_name]
        for joint in by_parent.get(parent_name, []):
            name = joint.get("name", "")
            child_name = joint.find("child").get("link")
            xyz, rotation = _origin(joint.find("origin"), name)
            position = parent_position + parent_rotation @ xyz
            orientation = parent_rotation @ rotation
            axis = _floats(joint.find("axis"), "xyz", "1 0 0", name)
            if axis.shape != (3,) or np.linalg.norm(axis) == 0.0:
                raise NotUrdfError(source, f"joint {name!r} has an invalid axis")
            limit = joint.find("limit")
            effort = float(_floats(limit, "effort", "0", name)[0]) if limit is not None else 0.0
            joints[name] = TreeJoint(
                name=name,
                joint_type=joint.get("type"),
                parent=parent_name,
                child=child_name,
                origin=position,
                axis=orientation @ axis / np.linalg.norm(axis),
                effort_limit=effort if effort > 0.0 else np.inf,
            )
            poses[child_name] = (position, orientation)
            stack.append(child_name)

    unreachable = sorted(set(link_elements) - set(poses))
    if unreachable:
        raise ClosedLoopError(unreachable[0], "link is part of a cycle, unreachable from the root")

    links = {}
    for name, element in link_elements.items():
        mass, com_local, inertia_local = _read_inertial(element)
        position, rotation = poses[name]
        links[name] = LinkInertia(
            mass=mass,
            com=position + rotation @ com_local,
            rotational_inertia=rotation @ inertia_local @ rotation.T,
        )
    return KinematicTree(
        name=root_element.get("name", "robot"),
        root=root,
        links=links,
        link_origins={name: pose[0] for name, pose in poses.items()},
        joints=joints,
        link_rotations={name: pose[1] for name, pose in poses.items()},
        visuals={name: _read_visuals(element) for name, element in link_elements.items()},
    )


def _read_visuals(link: ET.Element) -> list[LinkVisual]:
    """The link's ``<visual>`` elements (unknown geometry is skipped)."""
    name = link.get("name", "")
    visuals = []
    for visual in link.findall("visual"):
        geometry = visual.find("geometry")
        if geometry is None or len(geometry) == 0:
            continue
        shape = geometry[0]
        xyz, rotation = _origin(visual.find("origin"), name)
        origin = np.eye(4)
        origin[:3, :3], origin[:3, 3] = rotation, xyz
        color = visual.find("material/color")
        rgba = (
            tuple(_floats(color, "rgba", "0.6 0.6 0.65 1", name))
            if color is not None
            else (0.6, 0.6, 0.65, 1.0)
        )
        if shape.tag == "box":
            size = tuple(_floats(shape, "size", "0.1 0.1 0.1", name))
        elif shape.tag == "cylinder":
            size = (float(shape.get("radius", 0.05)), float(shape.get("length", 0.1)))
        elif shape.tag == "sphere":
            size = (float(shape.get("radius", 0.05)),)
        elif shape.tag == "mesh":
            size = tuple(_floats(shape, "scale", "1 1 1", name))
        else:
            continue
        visuals.append(LinkVisual(shape.tag, size, shape.get("filename", ""), origin, rgba))
    return visuals


def check_supported_joint(joint: TreeJoint) -> None:
    """Raise :class:`UnsupportedJointError` unless ``joint`` is revolute, continuous or fixed."""
    if joint.joint_type not in SUPPORTED_JOINT_TYPES:
        raise UnsupportedJointError(joint.name, joint.joint_type)
