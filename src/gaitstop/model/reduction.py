"""Reduce a URDF kinematic tree to the standing model's planar chain (notes §2).

The steps are separate functions: choose the feet and the joints to keep
(:mod:`gaitstop.model.joint_selection`), group rigidly connected links,
re-root the tree at the stance foot, and merge the swing leg into the stance
leg (masses add, inertias add about the common axis). The tree is posed at
its posture, which becomes the chain's zero configuration.
"""

from __future__ import annotations

import warnings

import numpy as np

from gaitstop.errors import AsymmetricLegsError, ChainStructureError, InertiaError, PostureError
from gaitstop.model.joint_selection import (
    VERTICAL,
    FeetChoice,
    JointSelection,
    ReductionWarning,
    is_movable,
    kept_axis,
    tree_path,
)
from gaitstop.model.planar_chain import PlanarChain, plane_rotation
from gaitstop.model.reduction_report import ReductionReport
from gaitstop.model.urdf_tree import KinematicTree, LinkInertia, TreeJoint, check_supported_joint

LENGTH_TOLERANCE = 1e-4
"""m: joints this close are at the same place (CAD exports differ by microns)."""


def rigid_groups(tree: KinematicTree, locked: set[str]) -> dict[str, str]:
    """Map each link to the representative of its rigid group (fixed or locked joints)."""
    representative = {link: link for link in tree.links}

    def find(link: str) -> str:
        while representative[link] != link:
            representative[link] = representative[representative[link]]
            link = representative[link]
        return link

    for joint in tree.joints.values():
        if not is_movable(joint) or joint.name in locked:
            representative[find(joint.child)] = find(joint.parent)
    return {link: find(link) for link in tree.links}


def foot_links(tree: KinematicTree, feet: FeetChoice, selection: JointSelection) -> list[str]:
    """The links rigidly joined to the stance foot (through fixed or locked joints)."""
    group_of = rigid_groups(tree, set(selection.locked))
    return sorted(link for link, group in group_of.items() if group == group_of[feet.stance])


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
                    "the chain branches; name foot_frame and swing_foot_frame for a biped"
                    " (--foot-frame, --swing-foot-frame)",
                    sorted(j.name for _, j in onward),
                )
            previous = groups[-1]
            groups.append(onward[0][0])
            joints.append(onward[0][1])
    return tree_path(edges, start, goal)


def _upper_chain(
    edges: dict[str, list[tuple[str, TreeJoint]]], legs: list[str], upper: set[str]
) -> tuple[list[str], list[TreeJoint]]:
    """Groups and joints of the kept joints above the hips: an unbranched chain up from the
    legs' top group (the middle of the foot-to-foot path), e.g. a waist pitch joint.

    Raises
    ------
    ChainStructureError
        A kept joint off the legs that does not chain up from the hips, or a branching.
    """
    groups, joints, left = [legs[len(legs) // 2]], [], set(upper)
    seen = set(legs)
    while left:
        onward = [(g, j) for g, j in edges.get(groups[-1], []) if j.name in left and g not in seen]
        if len(onward) != 1:
            raise ChainStructureError(
                "kept joints off the legs must chain up from the hips, one after another"
                " (a waist, then a torso joint)",
                sorted(left),
            )
        group, joint = onward[0]
        groups.append(group)
        joints.append(joint)
        seen.add(group)
        left.discard(joint.name)
    return groups[1:], joints


def reduce_to_planar_chain(
    tree: KinematicTree,
    feet: FeetChoice,
    selection: JointSelection,
    posture_zeroed: dict[str, float] | None = None,
) -> PlanarChain:
    """Reduce a kinematic tree to the planar chain standing on the stance foot.

    Parameters
    ----------
    tree : KinematicTree
        The robot at its posture (the chain's zero configuration).
    feet : FeetChoice
        Stance and swing foot (:func:`~gaitstop.model.joint_selection.choose_feet`).
    selection : JointSelection
        The joints kept and locked (:func:`~gaitstop.model.joint_selection.select_joints`).
    posture_zeroed : dict of str to float, optional
        Posture values set to zero to keep the legs in the plane, for the report.

    Returns
    -------
    PlanarChain
        The chain, with the swing leg (if any) merged into the stance leg.

    Raises
    ------
    JointAxisError, UnsupportedJointError, ChainStructureError,
    AsymmetricLegsError, InertiaError
    """
    locked = selection.locked
    axis = (
        kept_axis([tree.joints[name] for name in selection.kept])
        if selection.kept
        else (selection.axis)
    )
    group_of = rigid_groups(tree, locked)

    edges: dict[str, list[tuple[str, TreeJoint]]] = {}
    movable = [j for j in tree.joints.values() if is_movable(j) and j.name not in locked]
    for joint in movable:
        check_supported_joint(joint)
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
    # A root foot without a swing leg is a stand whose one joint is the pivot, unless a
    # body is rigidly joined to it (a fixed, locked or unsupported joint above the foot):
    # then that body is link 0 and pivots on the foot point.
    foot_bodies = [
        link
        for link, group in group_of.items()
        if group == stance_group and link != feet.stance and tree.links[link].mass > 0.0
    ]
    stand = feet.stance == tree.root and feet.swing is None and not foot_bodies
    pinned_on_joint = stand or bool(pivot_joints)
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
    off_path = {j.name for j in movable} - on_path
    if off_path and feet.swing is None:
        raise ChainStructureError("movable joints on neither leg; lock them", sorted(off_path))

    coupled = [f"{j.name} mimics {j.mimic}" for j in path_joints if j.mimic]
    if coupled:
        raise ChainStructureError(
            "joints of the standing chain follow another through <mimic>, a coupling the"
            " chain cannot keep (remove the <mimic>, or lock the joint with locked_joints)",
            coupled,
        )
    upper_groups: list[str] = []
    if feet.swing is None:
        stance_groups, swing_groups = groups, [[] for _ in groups]
        chain_joints, swing_joints = path_joints, [None] * len(path_joints)
        shift = np.zeros(3)
    else:
        if len(groups) % 2 == 0:
            raise ChainStructureError(
                "the legs have different numbers of sagittal joints (a joint axis typo?); kept:",
                [f"{j.name} {np.round(j.axis, 4).tolist()}" for j in path_joints],
            )
        top = len(groups) // 2
        upper_groups, upper_joints = _upper_chain(edges, groups, off_path)
        stance_groups = groups[: top + 1] + upper_groups
        swing_groups = [[groups[-1 - k]] for k in range(top)] + [[]] * (1 + len(upper_groups))
        chain_joints = path_joints[:top] + upper_joints
        swing_joints = [path_joints[-1 - k] for k in range(top)] + [None] * len(upper_joints)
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
    to_link_frame = plane_rotation(-reference_angle)

    members_of: dict[str, list[str]] = {}
    for link, group in group_of.items():
        members_of.setdefault(group, []).append(link)
    path_set = set(groups) | set(upper_groups) | ({stance_group} if pinned_on_joint else set())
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
    signs = [
        _chain_sign(joint, axis, group_of[joint.parent] == stance_groups[k])
        for k, joint in enumerate(chain_joints)
    ]
    _check_postures([*chain_joints, *(swing for swing in swing_joints if swing is not None)])
    position_limits, velocity_limits = [], []
    for k, (joint, swing) in enumerate(zip(chain_joints, swing_joints)):
        bounds = _chain_interval(joint, signs[k])
        speed = joint.velocity_limit
        if swing is not None:
            swing_sign = _chain_sign(swing, axis, group_of[swing.parent] == groups[-1 - k])
            swing_bounds = _chain_interval(swing, swing_sign)
            bounds = (max(bounds[0], swing_bounds[0]), min(bounds[1], swing_bounds[1]))
            speed = min(speed, swing.velocity_limit)
        position_limits.append(bounds)
        velocity_limits.append(speed)
    report = ReductionReport(
        stance_foot=feet.stance,
        swing_foot=feet.swing,
        sagittal_axis=axis.copy(),
        kept=tuple(
            (joint.name, swing.name if swing is not None else None)
            for joint, swing in zip(chain_joints, swing_joints)
        ),
        locked=dict(locked),
        merged=tuple(tuple(sorted({link for link, _ in link_members})) for link_members in members),
        posture={j.name: j.posture for j in tree.joints.values() if j.posture != 0.0},
        posture_zeroed=dict(posture_zeroed or {}),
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
        joint_signs=np.array(signs),
        joint_postures=np.array([joint.posture for joint in chain_joints]),
        position_limits=np.array(position_limits).reshape(-1, 2),
        velocity_limits=np.array(velocity_limits),
        reduction=report,
    )


def _chain_sign(joint: TreeJoint, axis: np.ndarray, parent_is_lower: bool) -> float:
    """σ with q = σ (θ − θ_posture): +1 when the joint turns its upper link about +axis."""
    along = 1.0 if joint.axis @ axis > 0.0 else -1.0
    return along if parent_is_lower else -along


POSTURE_TOLERANCE = 1e-9
"""rad a posture may pass a joint's limit by (a limit written as the posture's value)."""


def _check_postures(joints: list[TreeJoint]) -> None:
    """Every kept joint's posture value (the chain's upright zero) within its limits.

    Raises
    ------
    PostureError
        A joint stands upright beyond one of its stops.
    """
    for joint in joints:
        if not _empty_range(joint) and not (
            joint.lower - POSTURE_TOLERANCE <= joint.posture <= joint.upper + POSTURE_TOLERANCE
        ):
            raise PostureError(joint.name, joint.posture, joint.lower, joint.upper)


def _chain_interval(joint: TreeJoint, sign: float) -> tuple[float, float]:
    """The joint's position limits as an interval of the chain angle.

    A kept revolute joint whose URDF range is empty (``lower == upper``, most
    often the ``lower="0" upper="0"`` a file writes as a placeholder, the URDF
    spec's defaults) could not move at all, so no chain could stand on it: it
    is read as no range, and said (a joint meant to stay put is a ``fixed``
    joint or one of ``locked_joints``).
    """
    if _empty_range(joint):
        warnings.warn(
            f"joint {joint.name!r} has an empty range (lower = upper = {joint.lower:g} rad):"
            " read as a placeholder, the joint is given no range; lock it (locked_joints)"
            " or give its range in the URDF",
            ReductionWarning,
            stacklevel=4,
        )
        return -np.inf, np.inf
    ends = sorted((sign * (joint.lower - joint.posture), sign * (joint.upper - joint.posture)))
    return float(ends[0]), float(ends[1])


def _empty_range(joint: TreeJoint) -> bool:
    """A revolute joint whose URDF range is a single angle (see :func:`_chain_interval`)."""
    return joint.joint_type == "revolute" and joint.lower == joint.upper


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
