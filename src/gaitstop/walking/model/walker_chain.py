"""A URDF walker reduced to the planar chain pinned at its stance foot (thesis §3.7.1).

A walker is a torso with two identical legs ending in point feet. Cut at its
sagittal joints, the tree is one serial chain of rigid bodies from the stance
foot to the swing foot: stance leg from the foot up (tibia, femur, …), the
torso, swing leg from the hip down. With ``k`` sagittal joints per leg there
are ``n = 2k + 1`` bodies and ``n`` coordinates (notes §2 signs):

- ``q[0]``: absolute angle of the stance-foot body (the stance tibia), positive
  counter-clockwise in the sagittal plane (x forward, z up), zero where it is in
  the URDF's zero configuration (RABBIT: the leg vertical);
- ``q[1:]``: the URDF's own joint angles, stance leg from the foot up, then
  swing leg from the hip down (RABBIT: stance knee, stance hip, swing hip,
  swing knee), unactuated first, ``B = [0; I]``.

Joints off the path between the feet, and path joints not about the sagittal
axis, are locked at zero and their links merged into the body they hang on
(cut at the 2k kept joints, the tree falls into exactly the n bodies).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.errors import AsymmetricLegsError, InertiaError, WalkerStructureError
from gaitstop.model.joint_selection import VERTICAL, FeetChoice, JointSelection, tree_path
from gaitstop.model.reduction import rigid_groups
from gaitstop.model.urdf_tree import KinematicTree, TreeJoint, check_supported_joint

LENGTH_TOLERANCE = 1e-4
"""m: points this close are the same point (as in the standing reduction)."""
MASS_TOLERANCE = 1e-6
"""Relative tolerance on the mass, centre of mass and inertia of mirrored leg bodies."""


@dataclass(frozen=True)
class WalkerChain:
    """Parameters of a planar walker pinned at its stance foot, at zero configuration.

    Plane points are (forward, up) in m, relative to the stance foot, with every
    coordinate at zero.

    Attributes
    ----------
    name : str
    body_names : tuple of str
        n bodies along the chain: stance leg from the foot, torso, swing leg to
        the foot (each named after its heaviest URDF link).
    joint_names : tuple of str
        n − 1 URDF joints behind q[1:], in chain order.
    joint_points : numpy.ndarray
        Shape (n, 2): where body i hangs on body i − 1 (row 0: the stance foot).
    joint_directions : numpy.ndarray
        Shape (n,): ε_i = ±1, body i turns by ε_i q[i] counter-clockwise relative
        to body i − 1 (ε_0 = 1: q[0] is the stance body's absolute angle).
    masses : numpy.ndarray
        Shape (n,), kg.
    coms : numpy.ndarray
        Shape (n, 2), each body's centre of mass.
    inertias : numpy.ndarray
        Shape (n,), about the sagittal axis through the centre of mass, kg m².
    torque_limits : numpy.ndarray
        Shape (n − 1,), N m (inf: none).
    swing_foot_point : numpy.ndarray
        Shape (2,): the swing foot (the stance foot's mirror: zero for RABBIT).
    sagittal_axis : numpy.ndarray
        Shape (3,): the URDF axis the kept joints turn about; positive angles
        turn forward towards up.
    stance_foot, swing_foot : str
        The URDF's foot links.
    """

    name: str
    body_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    joint_points: np.ndarray
    joint_directions: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    torque_limits: np.ndarray
    swing_foot_point: np.ndarray
    sagittal_axis: np.ndarray
    stance_foot: str
    swing_foot: str

    @property
    def n_links(self) -> int:
        """n, the number of links (bodies) and of coordinates."""
        return len(self.body_names)

    @property
    def joints_per_leg(self) -> int:
        """k, the sagittal joints of one leg (hip included)."""
        return (self.n_links - 1) // 2

    @property
    def torso(self) -> int:
        """Index of the torso body (the middle of the chain)."""
        return self.joints_per_leg

    def mirror_body(self, index: int) -> int:
        """The body that mirrors body ``index`` on the other leg (n − 1 − index)."""
        return self.n_links - 1 - index

    def mirror_joint(self, index: int) -> int:
        """The joint that mirrors joint ``index`` ≥ 1 (between bodies index − 1 and index)."""
        return self.n_links - index


def reduce_to_walker(
    tree: KinematicTree, feet: FeetChoice, selection: JointSelection
) -> WalkerChain:
    """The walker chain from a URDF tree at zero configuration.

    Parameters
    ----------
    tree : KinematicTree
    feet : FeetChoice
        Both feet; ``feet.swing`` must not be None.
    selection : JointSelection
        The kept sagittal joints (on the path between the feet) and the locked ones.

    Returns
    -------
    WalkerChain

    Raises
    ------
    WalkerStructureError
        One foot only, legs with different numbers of sagittal joints, a foot
        at a joint, or mirrored bodies with different inertia.
    AsymmetricLegsError
        Mirrored joints at different places in the sagittal plane.
    InertiaError
        A body without mass or axial inertia.
    UnsupportedJointError
        A kept joint that is not revolute.
    """
    if feet.swing is None:
        raise WalkerStructureError("a walker needs two foot links", [feet.stance])
    axis = np.asarray(selection.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    group_of = rigid_groups(tree, set(selection.locked))
    edges: dict[str, list[tuple[str, TreeJoint]]] = {}
    for name in selection.kept:
        joint = tree.joints[name]
        check_supported_joint(joint)
        parent, child = group_of[joint.parent], group_of[joint.child]
        edges.setdefault(parent, []).append((child, joint))
        edges.setdefault(child, []).append((parent, joint))
    groups, path = tree_path(edges, group_of[feet.stance], group_of[feet.swing])
    if len(groups) < 3 or len(groups) % 2 == 0:
        raise WalkerStructureError(
            "the legs need the same number (≥ 1) of sagittal joints; kept on the path",
            [joint.name for joint in path],
        )
    forward = np.cross(VERTICAL, axis)
    forward /= np.linalg.norm(forward)
    foot = tree.link_origins[feet.stance]

    def plane(point: np.ndarray) -> np.ndarray:
        return np.array([(point - foot) @ forward, (point - foot) @ VERTICAL])

    joint_points = np.vstack([np.zeros(2)] + [plane(joint.origin) for joint in path])
    swing_foot_point = plane(tree.link_origins[feet.swing])
    ends = ((feet.stance, joint_points[1]), (feet.swing, joint_points[-1] - swing_foot_point))
    for end, point in ends:
        if np.linalg.norm(point) < LENGTH_TOLERANCE:
            raise WalkerStructureError("a foot is at a sagittal joint (a foot is a point)", [end])
    directions = [1.0] + [
        _direction(joint, axis, group_of[joint.parent] == groups[index])
        for index, joint in enumerate(path)
    ]
    members: dict[str, list[str]] = {}
    for link, group in group_of.items():
        members.setdefault(group, []).append(link)
    bodies = [_body_inertia(tree, members[group], axis, plane) for group in groups]
    chain = WalkerChain(
        name=tree.name,
        body_names=tuple(max(members[g], key=lambda link: tree.links[link].mass) for g in groups),
        joint_names=tuple(joint.name for joint in path),
        joint_points=joint_points,
        joint_directions=np.array(directions),
        masses=np.array([body[0] for body in bodies]),
        coms=np.array([body[1] for body in bodies]),
        inertias=np.array([body[2] for body in bodies]),
        torque_limits=np.array([joint.effort_limit for joint in path]),
        swing_foot_point=swing_foot_point,
        sagittal_axis=axis,
        stance_foot=feet.stance,
        swing_foot=feet.swing,
    )
    _check_identical_legs(chain)
    return chain


def _direction(joint: TreeJoint, axis: np.ndarray, parent_is_lower: bool) -> float:
    """ε: +1 when the joint's positive angle turns the upper body counter-clockwise."""
    along = 1.0 if joint.axis @ axis > 0.0 else -1.0
    return along if parent_is_lower else -along


def _body_inertia(tree, links, axis, plane) -> tuple[float, np.ndarray, float]:
    """Mass, plane centre of mass and axial inertia of rigidly joined URDF links."""
    parts = [tree.links[link] for link in links]
    name = max(links, key=lambda link: tree.links[link].mass)
    mass = sum(part.mass for part in parts)
    if mass <= 0.0:
        raise InertiaError(name, f"walker body has non-positive mass {mass}")
    com = sum(part.mass * part.com for part in parts) / mass
    inertia = 0.0
    for part in parts:
        lever = part.com - com
        lever = lever - (lever @ axis) * axis
        inertia += axis @ part.rotational_inertia @ axis + part.mass * lever @ lever
    if inertia <= 0.0:
        raise InertiaError(name, "walker body has non-positive axial inertia")
    return mass, plane(com), float(inertia)


def _check_identical_legs(chain: WalkerChain) -> None:
    """Mirrored joints coincide and mirrored bodies weigh the same at zero configuration.

    The relabelling at impact (the swing leg becomes the stance leg) needs it.
    """
    for joint in range(1, chain.joints_per_leg + 1):
        mirror = chain.mirror_joint(joint)
        offset = float(np.linalg.norm(chain.joint_points[joint] - chain.joint_points[mirror]))
        if offset > LENGTH_TOLERANCE:
            raise AsymmetricLegsError(
                chain.joint_names[joint - 1], chain.joint_names[mirror - 1], offset
            )
    if np.linalg.norm(chain.swing_foot_point) > LENGTH_TOLERANCE:
        raise AsymmetricLegsError(
            chain.stance_foot, chain.swing_foot, float(np.linalg.norm(chain.swing_foot_point))
        )
    for body in range(chain.joints_per_leg):
        mirror = chain.mirror_body(body)
        pairs = (
            (chain.masses[body], chain.masses[mirror]),
            (chain.inertias[body], chain.inertias[mirror]),
        )
        same = all(abs(a - b) <= MASS_TOLERANCE * max(abs(a), 1.0) for a, b in pairs)
        same = same and np.linalg.norm(chain.coms[body] - chain.coms[mirror]) <= LENGTH_TOLERANCE
        if not same:
            raise WalkerStructureError(
                "mirrored leg bodies differ in mass, centre of mass or inertia",
                [chain.body_names[body], chain.body_names[mirror]],
            )
