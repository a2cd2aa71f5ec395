"""Read a URDF into a validated kinematic tree posed at a posture.

yourdfpy reads the values (inertias, origins, axes, limits, visuals) and
Pinocchio places every link and joint at the posture (its forward
kinematics); what is checked here is the structure, with the offending name
in every error: one root, no link with two parents, known joint types,
finite numbers, physical inertias. The spec's latitude loads: an ``<axis>``
on a fixed joint, massless links, point masses.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import yourdfpy

from gaitstop.errors import (
    ChainStructureError,
    ClosedLoopError,
    InertiaError,
    NotUrdfError,
    UnsupportedJointError,
)

SUPPORTED_JOINT_TYPES = ("revolute", "continuous", "fixed")
KNOWN_JOINT_TYPES = SUPPORTED_JOINT_TYPES + ("prismatic", "planar", "floating")
XACRO_NAMESPACE = "{http://www.ros.org/wiki/xacro}"
INERTIA_TOLERANCE = 1e-12
"""Eigenvalues of a link's inertia tensor down to −tolerance count as zero (point masses)."""
DEFAULT_RGBA = (0.6, 0.6, 0.65, 1.0)


@dataclass(frozen=True)
class LinkInertia:
    """A link's inertia in the root frame of the tree at the posture.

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
    """One ``<visual>`` (or ``<collision>``) of a link: its geometry and pose in the link's frame.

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
    """A joint of the tree, posed at the posture in the root frame.

    Attributes
    ----------
    name, joint_type, parent, child : str
    origin : numpy.ndarray
        The joint's position, shape (3,).
    axis : numpy.ndarray
        Unit axis in the root frame, shape (3,).
    effort_limit : float
        N m (inf when the URDF gives none or zero).
    lower, upper : float
        Position limits, rad (∓inf when none, e.g. continuous joints).
    velocity_limit : float
        rad/s (inf when none).
    posture : float
        The joint's value at the posture the tree is posed at.
    """

    name: str
    joint_type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    effort_limit: float
    lower: float = -np.inf
    upper: float = np.inf
    velocity_limit: float = np.inf
    posture: float = 0.0
    mimic: str = ""
    """The joint this one follows (a URDF ``<mimic>``), or empty."""


@dataclass(frozen=True)
class KinematicTree:
    """A URDF's links and joints, validated, at a posture.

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
    joints : dict of str to TreeJoint
        Every joint by name.
    link_rotations : dict of str to numpy.ndarray
        Each link frame's orientation in the root frame.
    visuals : dict of str to list of LinkVisual
        Each link's visual geometry.
    collisions : dict of str to list of LinkVisual
        Each link's collision geometry (the foot's gives its sole).
    """

    name: str
    root: str
    links: dict[str, LinkInertia]
    link_origins: dict[str, np.ndarray]
    joints: dict[str, TreeJoint]
    link_rotations: dict[str, np.ndarray]
    visuals: dict[str, list[LinkVisual]]
    collisions: dict[str, list[LinkVisual]]


def parse_urdf(
    text: str,
    source: str,
    posture: Mapping[str, float] | None = None,
    up_axis: np.ndarray | None = None,
) -> KinematicTree:
    """Parse URDF text into a validated :class:`KinematicTree` at a posture.

    Parameters
    ----------
    text : str
        The URDF document.
    source : str
        Where it came from, for error messages.
    posture : mapping of str to float, optional
        Joint values the tree is posed at (rad, or m for prismatic joints);
        unnamed joints are at zero.
    up_axis : numpy.ndarray, optional
        The root frame's vertical direction, shape (3,); the tree is turned so
        that it becomes +z. Default +z.

    Returns
    -------
    KinematicTree

    Raises
    ------
    NotUrdfError
        The text is not XML with a ``<robot>`` root, is xacro source, names an
        unknown link, has a duplicate name or a malformed or non-finite number.
    ClosedLoopError
        A link is the child of two joints, or the links do not form one tree.
    InertiaError
        A link has a negative or non-finite mass or an inertia tensor with a
        negative eigenvalue.
    ChainStructureError
        The posture names a joint the robot does not have, or a fixed joint.
    """
    root_element = _checked_document(text, source)
    robot = _read_values(root_element, source)
    pin_model = _pinocchio_model(root_element, source)
    configuration = _posture_configuration(pin_model, posture or {})
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, configuration)
    turn = _turn_upright(up_axis)

    def pose(frame_name: str, kind: pin.FrameType) -> tuple[np.ndarray, np.ndarray]:
        placement = data.oMf[pin_model.getFrameId(frame_name, kind)]
        return turn @ placement.translation, turn @ placement.rotation

    link_poses = {link.name: pose(link.name, pin.BODY) for link in robot.links}
    root = _root_link(robot)
    joints = {}
    for joint in robot.joints:
        kind = pin.FIXED_JOINT if joint.type == "fixed" else pin.JOINT
        position, rotation = pose(joint.name, kind)
        local_axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, float)
        if joint.type != "fixed" and not np.linalg.norm(local_axis) > 0.0:
            raise NotUrdfError(source, f"joint {joint.name!r} has a zero axis")
        norm = np.linalg.norm(local_axis)
        limit = joint.limit
        lower, upper = _limit(limit, "lower", -np.inf), _limit(limit, "upper", np.inf)
        if joint.type in ("revolute", "prismatic") and lower > upper:
            raise NotUrdfError(
                source,
                f"joint {joint.name!r} has its lower limit {lower:g} above its upper {upper:g}",
            )
        joints[joint.name] = TreeJoint(
            name=joint.name,
            joint_type=joint.type,
            parent=joint.parent,
            child=joint.child,
            origin=position,
            axis=rotation @ (local_axis / norm if norm > 0.0 else np.array([1.0, 0.0, 0.0])),
            effort_limit=_limit(limit, "effort", np.inf, positive=True),
            lower=-np.inf if joint.type == "continuous" else _limit(limit, "lower", -np.inf),
            upper=np.inf if joint.type == "continuous" else _limit(limit, "upper", np.inf),
            velocity_limit=_limit(limit, "velocity", np.inf, positive=True),
            posture=float((posture or {}).get(joint.name, 0.0)),
            mimic="" if getattr(joint, "mimic", None) is None else str(joint.mimic.joint),
        )
    materials = {m.name: m for m in robot.materials}
    links, visuals, collisions = {}, {}, {}
    for link in robot.links:
        position, rotation = link_poses[link.name]
        links[link.name] = _link_inertia(link, position, rotation)
        visuals[link.name] = _link_geometry(link.visuals, materials)
        collisions[link.name] = _link_geometry(link.collisions, materials)
    return KinematicTree(
        name=robot.name,
        root=root,
        links=links,
        link_origins={name: pose_[0] for name, pose_ in link_poses.items()},
        joints=joints,
        link_rotations={name: pose_[1] for name, pose_ in link_poses.items()},
        visuals=visuals,
        collisions=collisions,
    )


def _checked_document(text: str, source: str) -> ET.Element:
    """The ``<robot>`` element, after the structural checks that name their culprit."""
    try:
        root_element = ET.fromstring(text)
    except ET.ParseError as error:
        raise NotUrdfError(source, f"XML parse error: {error}") from error
    if root_element.tag != "robot":
        raise NotUrdfError(source, f"root element is <{root_element.tag}>, not <robot>")
    if any(element.tag.startswith(XACRO_NAMESPACE) for element in root_element.iter()):
        raise NotUrdfError(
            source, "is xacro source: expand it first (xacro robot.urdf.xacro > robot.urdf)"
        )
    root_element.set("name", root_element.get("name") or "robot")
    link_names = [link.get("name") for link in root_element.findall("link")]
    if not link_names:
        raise NotUrdfError(source, "no <link> elements")
    joint_elements = root_element.findall("joint")
    joint_names = [joint.get("name", "") for joint in joint_elements]
    for kind, names in (("link", link_names), ("joint", joint_names)):
        duplicate = next((name for name in names if names.count(name) > 1), None)
        if duplicate is not None:
            raise NotUrdfError(source, f"{kind} name {duplicate!r} is used twice")
    parent_of: dict[str, str] = {}
    for joint in joint_elements:
        name = joint.get("name", "")
        joint_type = joint.get("type", "")
        if joint_type not in KNOWN_JOINT_TYPES:
            raise NotUrdfError(source, f"joint {name!r} has unknown type {joint_type!r}")
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise NotUrdfError(source, f"joint {name!r} lacks <parent> or <child>")
        for link_name in (parent.get("link"), child.get("link")):
            if link_name not in link_names:
                raise NotUrdfError(source, f"joint {name!r} names unknown link {link_name!r}")
        child_name = child.get("link")
        if child_name in parent_of:
            raise ClosedLoopError(
                child_name, f"child of both {parent_of[child_name]!r} and {name!r}"
            )
        parent_of[child_name] = name
    roots = [link for link in link_names if link not in parent_of]
    if len(roots) != 1:
        culprit = roots[0] if roots else link_names[0]
        raise ClosedLoopError(culprit, f"expected one root link, found {roots}")
    children: dict[str, list[str]] = {}
    for joint in joint_elements:
        children.setdefault(joint.find("parent").get("link"), []).append(
            joint.find("child").get("link")
        )
    reached, frontier = {roots[0]}, [roots[0]]
    while frontier:
        frontier = [child for link in frontier for child in children.get(link, [])]
        reached.update(frontier)
    unreachable = sorted(set(link_names) - reached)
    if unreachable:
        raise ClosedLoopError(unreachable[0], "link is part of a cycle, unreachable from the root")
    return root_element


def _read_values(root_element: ET.Element, source: str) -> yourdfpy.Robot:
    """yourdfpy's reading of the document's values, non-finite ones named."""
    document = io.BytesIO(ET.tostring(root_element, encoding="utf-8"))
    try:
        robot = yourdfpy.URDF.load(
            document, build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False
        ).robot
    except (ValueError, TypeError, AttributeError, KeyError) as error:
        raise NotUrdfError(source, f"malformed value ({error})") from error
    for joint in robot.joints:
        values = [joint.origin if joint.origin is not None else np.eye(4)]
        values.append(joint.axis if joint.axis is not None else np.zeros(3))
        if not all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in values):
            raise NotUrdfError(source, f"joint {joint.name!r} has a non-finite origin or axis")
        if np.asarray(values[0]).shape != (4, 4):
            raise NotUrdfError(source, f"joint {joint.name!r}: origin needs three xyz and rpy")
    return robot


def _pinocchio_model(root_element: ET.Element, source: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(ET.tostring(root_element, encoding="unicode"))
    except (RuntimeError, ValueError) as error:
        raise NotUrdfError(source, f"Pinocchio cannot read it ({error})") from error


def _posture_configuration(model: pin.Model, posture: Mapping[str, float]) -> np.ndarray:
    """Pinocchio's configuration vector for joint values (continuous joints as cos, sin)."""
    configuration = pin.neutral(model)
    for name, value in posture.items():
        if not model.existJointName(name):
            fixed = model.existFrame(name)
            raise ChainStructureError(
                "the posture names a fixed joint"
                if fixed
                else "the posture names an unknown joint",
                [name],
            )
        if not np.isfinite(value):
            raise ChainStructureError(f"the posture's value {value} is not finite", [name])
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            configuration[joint.idx_q : joint.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            configuration[joint.idx_q] = value
    return configuration


def _turn_upright(up_axis: np.ndarray | None) -> np.ndarray:
    """The rotation taking ``up_axis`` to +z (the shortest one)."""
    if up_axis is None:
        return np.eye(3)
    up = np.asarray(up_axis, dtype=float) / np.linalg.norm(up_axis)
    return pin.Quaternion.FromTwoVectors(up, np.array([0.0, 0.0, 1.0])).matrix()


def _root_link(robot: yourdfpy.Robot) -> str:
    children = {joint.child for joint in robot.joints}
    return next(link.name for link in robot.links if link.name not in children)


def _limit(limit, attribute: str, default: float, positive: bool = False) -> float:
    value = None if limit is None else getattr(limit, attribute)
    if value is None or (positive and value <= 0.0):
        return default
    return float(value)


def _link_inertia(link: yourdfpy.Link, position: np.ndarray, rotation: np.ndarray) -> LinkInertia:
    """The link's inertia in the root frame; a point mass is allowed, a negative one is not."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return LinkInertia(0.0, position.copy(), np.zeros((3, 3)))
    mass = float(inertial.mass)
    if not np.isfinite(mass) or mass < 0.0:
        raise InertiaError(link.name, f"mass {mass} is negative or not finite")
    local = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    tensor = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, float)
    if not (np.all(np.isfinite(local)) and np.all(np.isfinite(tensor))):
        raise InertiaError(link.name, "inertial origin or tensor is not finite")
    if mass > 0.0 and np.linalg.eigvalsh(tensor).min() < -INERTIA_TOLERANCE:
        raise InertiaError(link.name, "rotational inertia has a negative principal moment")
    frame_rotation = rotation @ local[:3, :3]
    return LinkInertia(
        mass=mass,
        com=position + rotation @ local[:3, 3],
        rotational_inertia=frame_rotation @ tensor @ frame_rotation.T,
    )


def _link_geometry(elements: list, materials: dict) -> list[LinkVisual]:
    """A link's ``<visual>`` or ``<collision>`` elements (geometry yourdfpy does not know is
    skipped; a collision has no material and gets the default colour)."""
    visuals = []
    for visual in elements:
        geometry = visual.geometry
        if geometry is None:
            continue
        origin = np.eye(4) if visual.origin is None else np.asarray(visual.origin, dtype=float)
        material = getattr(visual, "material", None)
        if material is not None and material.color is None and material.name in materials:
            material = materials[material.name]
        rgba = (
            tuple(float(v) for v in material.color.rgba)
            if material is not None and material.color is not None
            else DEFAULT_RGBA
        )
        if geometry.box is not None:
            shape = ("box", tuple(float(v) for v in geometry.box.size), "")
        elif geometry.cylinder is not None:
            shape = (
                "cylinder",
                (float(geometry.cylinder.radius), float(geometry.cylinder.length)),
                "",
            )
        elif geometry.sphere is not None:
            shape = ("sphere", (float(geometry.sphere.radius),), "")
        elif geometry.mesh is not None:
            scale = geometry.mesh.scale
            size = (
                (1.0, 1.0, 1.0) if scale is None else tuple(np.broadcast_to(scale, 3).astype(float))
            )
            shape = ("mesh", size, geometry.mesh.filename)
        else:
            continue
        visuals.append(LinkVisual(shape[0], shape[1], shape[2], origin, rgba))
    return visuals


def check_supported_joint(joint: TreeJoint) -> None:
    """Raise :class:`UnsupportedJointError` unless ``joint`` is revolute, continuous or fixed."""
    if joint.joint_type not in SUPPORTED_JOINT_TYPES:
        raise UnsupportedJointError(joint.name, joint.joint_type)
