"""Reduce a URDF kinematic tree to the standing model's planar chain (notes §2).

The steps are separate functions: choose the feet, find the sagittal axis,
lock the joints that leave the sagittal plane, group rigidly connected links,
re-root the tree at the stance foot, and merge the swing leg into the stance
leg (masses add, inertias add about the common axis).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import (
    AsymmetricLegsError,
    ChainStructureError,
    FootFrameError,
    InertiaError,
    JointAxisError,
)
from gaitstop.model.planar_chain import PlanarChain
from gaitstop.model.urdf_tree import KinematicTree, LinkInertia, TreeJoint, check_supported_joint

VERTICAL = np.array([0.0, 0.0, 1.0])
AXIS_TOLERANCE = 1e-6
LENGTH_TOLERANCE = 1e-6
FOOT_KEYWORD = "foot"


@dataclass(frozen=True)
class FeetChoice:
    """The stance foot link and, for a biped, the swing foot link."""

    stance: str
    swing: str | None


def choose_feet(
    tree: KinematicTree, foot_frame: str | None, swing_foot_frame: str | None
) -> FeetChoice:
    """Pick the stance and swing foot links, given or by name (``*foot*``).

    With no foot named and none found, the tree's root is the foot (a chain
    rooted at its pivot, like a pendulum).

    Raises
    ------
    FootFrameError
        A named frame is not a link of the tree, or auto-detection is ambiguous.
    """
    links = sorted(tree.links)
    for frame in (foot_frame, swing_foot_frame):
        if frame is not None and frame not in tree.links:
            raise FootFrameError(frame, links, "no link of that name")
    candidates = sorted(link for link in links if FOOT_KEYWORD in link.lower())
    if foot_frame is None:
        if swing_foot_frame is not None:
            raise FootFrameError(None, candidates, "a swing foot needs a stance foot_frame")
        if not candidates:
            return FeetChoice(stance=tree.root, swing=None)
        if len(candidates) > 2:
            raise FootFrameError(None, candidates, "more than two foot links; pass foot_frame")
        return FeetChoice(
            stance=candidates[0], swing=candidates[1] if len(candidates) == 2 else None
        )
    if swing_foot_frame is None:
        others = [link for link in candidates if link != foot_frame]
        if len(others) > 1:
            raise FootFrameError(None, others, "ambiguous swing foot; pass swing_foot_frame")
        swing_foot_frame = others[0] if others else None
    if swing_foot_frame == foot_frame:
        raise FootFrameError(
            swing_foot_frame, candidates, "stance and swing foot are the same link"
        )
    return FeetChoice(stance=foot_frame, swing=swing_foot_frame)


def _is_movable(joint: TreeJoint) -> bool:
    return joint.joint_type in ("revolute", "continuous")


def sagittal_axis(tree: KinematicTree, stance_foot: str, locked: set[str]) -> np.ndarray:
    """World axis of the movable joint nearest the stance foot: the sagittal axis.

    Raises
    ------
    JointAxisError
        That axis is not horizontal (the sagittal plane must be vertical).
    ChainStructureError
        The tree has no movable joint.
    """
    neighbours: dict[str, list[tuple[str, TreeJoint]]] = {}
    for joint in tree.joints.values():
        neighbours.setdefault(joint.parent, []).append((joint.child, joint))
        neighbours.setdefault(joint.child, []).append((joint.parent, joint))
    frontier, seen = [stance_foot], {stance_foot}
    while frontier:
        following = []
        for link in frontier:
            for other, joint in sorted(neighbours.get(link, []), key=lambda item: item[1].name):
                if other in seen:
                    continue
                if _is_movable(joint) and joint.name not in locked:
                    if abs(joint.axis @ VERTICAL) > AXIS_TOLERANCE:
                        raise JointAxisError(
                            joint.name, joint.axis, "sagittal axis is not horizontal"
                        )
                    return joint.axis
                seen.add(other)
                following.append(other)
        frontier = following
    raise ChainStructureError("no movable joint in the robot description")


def joints_to_lock(
    tree: KinematicTree, axis: np.ndarray, locked_joints: Sequence[str] | None
) -> set[str]:
    """The joints held at zero: given, or every revolute joint perpendicular to ``axis``.

    Raises
    ------
    ChainStructureError
        A given joint name is unknown.
    JointAxisError
        An unlocked movable joint is not parallel to the sagittal axis.
    UnsupportedJointError
        An unlocked joint is prismatic, planar or floating.
    """
    if locked_joints is not None:
        unknown = sorted(set(locked_joints) - set(tree.joints))
        if unknown:
            raise ChainStructureError("unknown joints in locked_joints", unknown)
        locked = set(locked_joints)
    else:
        locked = {
            joint.name
            for joint in tree.joints.values()
            if _is_movable(joint) and abs(joint.axis @ axis) < AXIS_TOLERANCE
        }
    for joint in tree.joints.values():
        if joint.name in locked:
            continue
        check_supported_joint(joint)
        if _is_movable(joint) and np.linalg.norm(np.cross(joint.axis, axis)) > AXIS_TOLERANCE:
            detail = (
                "not parallel to the sagittal axis after locking"
                if locked_joints is not None
                else "neither parallel nor perpendicular to the sagittal axis"
            )
            raise JointAxisError(joint.name, joint.axis, detail)
    return locked


def rigid_groups(tree: KinematicTree, locked: set[str]) -> dict[str, str]:
    """Map each link to the representative of its rigid group (fixed or locked joints)."""
    representative = {link: link for link in tree.links}

    def find(link: str) -> str:
        while representative[link] != link:
            representative[link] = representative[representative[link]]
            link = representative[link]
        return link

    for joint in tree.joints.values():
        if not _is_movable(joint) or joint.name in locked:
            representative[find(joint.child)] = find(joint.parent)
    return {link: find(link) for link in tree.links}


def _group_path(
    edges: dict[str, list[tuple[str, TreeJoint]]], start: str, goal: str | None
) -> tuple[list[str], list[TreeJoint]]:
    """Groups and joints from ``start`` to ``goal``; with no goal, the unbranched chain."""
    groups, joints = [start], []
    if goal is None:
        previous = None
        while True:
            onward = [(g, j) for g, j in edges.get(groups[-1], []) if g != previous]
            if not onward:
                return groups, joints
            if len(onward) > 1:
                raise ChainStructureError(
                    "the chain branches; name foot_frame and swing_foot_frame for a biped",
                    sorted(j.name for _, j in onward),
                )
            previous = groups[-1]
            groups.append(onward[0][0])
            joints.append(onward[0][1])
    parents: dict[str, tuple[str, TreeJoint] | None] = {start: None}
    frontier = [start]
    while frontier and goal not in parents:
        following = []
        for group in frontier:
            for other, joint in edges.get(group, []):
                if other not in parents:
                    parents[other] = (group, joint)
                    following.append(other)
        frontier = following
    node = goal
    back_groups, back_joints = [goal], []
    while parents[node] is not None:
        node, joint = parents[node]
        back_groups.append(node)
        back_joints.append(joint)
    return back_groups[::-1], back_joints[::-1]


def _plane_rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def reduce_to_planar_chain(
    tree: KinematicTree,
    foot_frame: str | None = None,
    swing_foot_frame: str | None = None,
    locked_joints: Sequence[str] | None = None,
) -> PlanarChain:
    """Reduce a kinematic tree to the planar chain standing on the stance foot.

    Parameters
    ----------
    tree : KinematicTree
        The robot at its zero configuration.
    foot_frame, swing_foot_frame : str, optional
        Stance and swing foot links; detected by name (``*foot*``) when omitted.
    locked_joints : sequence of str, optional
        Joints held at zero; by default every joint perpendicular to the
        sagittal axis (those that leave the sagittal plane, e.g. hip abduction).

    Returns
    -------
    PlanarChain
        The chain, with the swing leg (if any) merged into the stance leg.

    Raises
    ------
    FootFrameError, JointAxisError, UnsupportedJointError, ChainStructureError,
    AsymmetricLegsError, InertiaError
    """
    feet = choose_feet(tree, foot_frame, swing_foot_frame)
    explicit = set(locked_joints or ())
    axis = sagittal_axis(tree, feet.stance, explicit)
    locked = joints_to_lock(tree, axis, locked_joints)
    group_of = rigid_groups(tree, locked)

    edges: dict[str, list[tuple[str, TreeJoint]]] = {}
    movable = [j for j in tree.joints.values() if _is_movable(j) and j.name not in locked]
    for joint in movable:
        parent, child = group_of[joint.parent], group_of[joint.child]
        edges.setdefault(parent, []).append((child, joint))
        edges.setdefault(child, []).append((parent, joint))

    stance_group = group_of[feet.stance]
    foot_point = tree.link_origins[feet.stance]
    pivot_joints = [
        joint
        for _, joint in edges.get(stance_group, [])
        if np.linalg.norm(joint.origin - foot_point) < LENGTH_TOLERANCE
    ]
    pinned_on_joint = feet.stance == tree.root and feet.swing is None or bool(pivot_joints)
    if feet.swing is not None and pinned_on_joint:
        raise ChainStructureError("a foot fixed at a joint cannot have a swing leg", [feet.stance])

    groups, path_joints = _group_path(
        edges, stance_group, group_of[feet.swing] if feet.swing else None
    )
    if pinned_on_joint:
        if len(edges.get(stance_group, [])) != 1:
            raise ChainStructureError(
                "the foot link must carry exactly one movable joint (the pivot)",
                sorted(j.name for _, j in edges.get(stance_group, [])),
            )
        pivot_joint = path_joints[0]
        pivot = pivot_joint.origin
        groups, path_joints = groups[1:], path_joints[1:]
    else:
        pivot_joint = None
        pivot = foot_point

    on_path = {j.name for j in path_joints} | ({pivot_joint.name} if pivot_joint else set())
    off_path = sorted({j.name for j in movable} - on_path)
    if off_path:
        raise ChainStructureError("movable joints on neither leg; lock them", off_path)

    if feet.swing is None:
        stance_groups, swing_groups = groups, [[] for _ in groups]
        chain_joints, swing_joints = path_joints, [None] * len(path_joints)
        shift = np.zeros(3)
    else:
        if len(groups) % 2 == 0:
            raise ChainStructureError(
                "the legs have different numbers of sagittal joints", [j.name for j in path_joints]
            )
        top = len(groups) // 2
        stance_groups = groups[: top + 1]
        swing_groups = [[groups[-1 - k]] for k in range(top)] + [[]]
        chain_joints = path_joints[:top]
        swing_joints = [path_joints[-1 - k] for k in range(top)]
        shift = foot_point - tree.link_origins[feet.swing]

    n_links = len(stance_groups)
    if n_links < 2:
        raise ChainStructureError(f"a standing chain needs at least two links, found {n_links}")

    horizontal = np.cross(VERTICAL, axis)
    horizontal /= np.linalg.norm(horizontal)

    def plane(point: np.ndarray) -> np.ndarray:
        offset = point - pivot
        return np.array([offset @ horizontal, offset @ VERTICAL])

    for stance_joint, swing_joint in zip(chain_joints, swing_joints):
        if swing_joint is None:
            continue
        offset = np.linalg.norm(plane(swing_joint.origin + shift) - plane(stance_joint.origin))
        if offset > LENGTH_TOLERANCE:
            raise AsymmetricLegsError(stance_joint.name, swing_joint.name, float(offset))

    joint_points = [np.zeros(2)] + [plane(joint.origin) for joint in chain_joints]
    if np.linalg.norm(joint_points[1]) < LENGTH_TOLERANCE:
        raise ChainStructureError("joint 1 coincides with the foot", [chain_joints[0].name])
    reference_angle = float(np.arctan2(joint_points[1][1], joint_points[1][0]))
    to_link_frame = _plane_rotation(-reference_angle)

    members_of: dict[str, list[str]] = {}
    for link, group in group_of.items():
        members_of.setdefault(group, []).append(link)
    path_set = set(groups) | ({stance_group} if pinned_on_joint else set())
    lateral_shift = shift - (shift @ axis) * axis
    members = [
        _chain_link_members(index, group, swing_groups, members_of, path_set, lateral_shift)
        for index, group in enumerate(stance_groups)
    ]
    masses, coms, inertias, names = [], [], [], []
    for index, group in enumerate(stance_groups):
        parts: list[tuple[LinkInertia, np.ndarray]] = [
            (tree.links[link], offset) for link, offset in members[index]
        ]
        name = max(members_of[group], key=lambda link: tree.links[link].mass)
        mass = sum(part.mass for part, _ in parts)
        if mass <= 0.0:
            raise InertiaError(name, f"chain link {index} has non-positive mass {mass}")
        com = sum(part.mass * (part.com + offset) for part, offset in parts) / mass
        inertia = 0.0
        for part, offset in parts:
            lever = part.com + offset - com
            lever -= (lever @ axis) * axis
            inertia += axis @ part.rotational_inertia @ axis + part.mass * lever @ lever
        if inertia <= 0.0:
            raise InertiaError(name, f"chain link {index} has non-positive axial inertia")
        masses.append(mass)
        coms.append(to_link_frame @ (plane(com) - joint_points[index]))
        inertias.append(inertia)
        names.append(name)

    visuals = _chain_visuals(tree, members, axis, horizontal, pivot, joint_points, reference_angle)
    joint_positions = np.zeros((n_links, 2))
    for index in range(1, n_links):
        joint_positions[index] = to_link_frame @ (joint_points[index] - joint_points[index - 1])
    torque_limits = np.array(
        [
            joint.effort_limit + (swing.effort_limit if swing is not None else 0.0)
            for joint, swing in zip(chain_joints, swing_joints)
        ]
    )
    return PlanarChain(
        name=tree.name,
        link_names=tuple(names),
        joint_positions=joint_positions,
        masses=np.array(masses),
        coms=np.array(coms),
        inertias=np.array(inertias),
        torque_limits=torque_limits,
        reference_angle=reference_angle,
        joint_names=tuple(joint.name for joint in chain_joints),
        visuals=visuals,
    )


def _chain_link_members(index, group, swing_groups, members_of, path_set, lateral_shift):
    """URDF links making up chain link ``index``, each with the offset that places it.

    Stance links stay; merged swing links move onto the stance leg in the
    sagittal plane (keeping their lateral offset); the top link also carries
    every rigid group off the stance-swing path.
    """
    members = [(link, np.zeros(3)) for link in members_of[group]]
    members += [(link, lateral_shift) for g in swing_groups[index] for link in members_of[g]]
    if index == len(swing_groups) - 1:
        members += [
            (link, np.zeros(3)) for g in members_of if g not in path_set for link in members_of[g]
        ]
    return members


def _chain_visuals(tree, members, axis, horizontal, pivot, joint_points, reference_angle) -> tuple:
    """Each chain link's visuals with their poses in the link's frame (at zero configuration).

    The canonical frame has x horizontal, y = −(sagittal axis), z up, origin at the
    pivot; a chain link's frame is turned by the reference angle about −y.
    """
    basis = np.column_stack([horizontal, -axis, VERTICAL])
    c, s = np.cos(reference_angle), np.sin(reference_angle)
    frame_rotation = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    result = []
    for index, link_members in enumerate(members):
        frame = np.eye(4)
        frame[:3, :3] = frame_rotation
        frame[:3, 3] = [joint_points[index][0], 0.0, joint_points[index][1]]
        inverse = np.linalg.inv(frame)
        pairs = []
        for link, offset in link_members:
            pose = np.eye(4)
            pose[:3, :3] = basis.T @ tree.link_rotations[link]
            pose[:3, 3] = basis.T @ (tree.link_origins[link] + offset - pivot)
            for visual in tree.visuals[link]:
                pairs.append((visual, inverse @ pose @ visual.origin))
        result.append(tuple(pairs))
    return tuple(result)
