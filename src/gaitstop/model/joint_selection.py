"""Which joints of a URDF tree the standing chain keeps (notes §2).

The feet are chosen (given, or the links named ``*foot*``/``*sole*``), the
path between them (or, for one foot, the whole tree) is where the chain's
joints can come from, and the sagittal axis is the horizontal direction
shared by most of the movable joints on it. Every joint on the path parallel
to that axis is kept; the others, and every joint off the path (arms, head,
the other legs of a quadruped), are locked at the posture. Each locked joint
carries its reason, for the reduction report.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import ChainStructureError, FootFrameError, JointAxisError
from gaitstop.model.urdf_tree import KinematicTree, TreeJoint

VERTICAL = np.array([0.0, 0.0, 1.0])
AXIS_TOLERANCE = 1e-4
"""Axes within this (rad) of parallel or perpendicular are taken as such."""
NEARLY_PERPENDICULAR = np.sin(np.radians(5.0))
"""|cos| of the angle to the sagittal axis below which a joint is locked (with a warning
above AXIS_TOLERANCE): CAD exports tilt roll axes by a degree or so."""
LENGTH_TOLERANCE = 1e-6
FOOT_KEYWORDS = ("foot", "sole")
GIVEN = "given in locked_joints"
NOT_KEPT = "not in keep_joints"
PERPENDICULAR = "perpendicular to the sagittal axis"
AT_THE_FOOT = "at the foot point (the foot is a point)"
OFF_THE_LEGS = "off the path between the feet"
REVOLUTE = ("revolute", "continuous")


class ReductionWarning(UserWarning):
    """A joint was locked that a user may have meant to keep."""


@dataclass(frozen=True)
class FeetChoice:
    """The stance foot link and, for a biped, the swing foot link."""

    stance: str
    swing: str | None


@dataclass(frozen=True)
class JointSelection:
    """The sagittal axis, the joints kept and the joints locked with their reasons."""

    axis: np.ndarray
    kept: tuple[str, ...]
    locked: dict[str, str]

    def planar_posture(
        self, posture: dict[str, float]
    ) -> tuple[dict[str, float], dict[str, float]]:
        """The posture with the path's out-of-plane joints at zero, and the values zeroed.

        Joints locked as perpendicular to the sagittal axis or at the foot would
        tilt the kept joints out of the sagittal plane (a hip abduction splays
        the legs); the reduction keeps the legs in the plane.
        """
        out_of_plane = {
            name
            for name, reason in self.locked.items()
            if reason in (PERPENDICULAR, AT_THE_FOOT) and posture.get(name, 0.0) != 0.0
        }
        planar = {name: value for name, value in posture.items() if name not in out_of_plane}
        return planar, {name: posture[name] for name in sorted(out_of_plane)}


def is_movable(joint: TreeJoint) -> bool:
    """Whether the joint moves (anything but fixed)."""
    return joint.joint_type != "fixed"


def choose_feet(
    tree: KinematicTree, foot_frame: str | None, swing_foot_frame: str | None
) -> FeetChoice:
    """Pick the stance and swing foot links, given or by name (``*foot*``, ``*sole*``).

    When more than two links match, only the leaves among them are
    candidates. With no foot named and none found, the tree's root is the
    foot (a chain rooted at its pivot, like a pendulum).

    Raises
    ------
    FootFrameError
        A named frame is not a link of the tree, or auto-detection is ambiguous.
    """
    links = sorted(tree.links)
    for frame in (foot_frame, swing_foot_frame):
        if frame is not None and frame not in tree.links:
            raise FootFrameError(frame, links, "no link of that name")
    candidates = sorted(
        link for link in links if any(word in link.lower() for word in FOOT_KEYWORDS)
    )
    if len(candidates) > 2:
        parents = {joint.parent for joint in tree.joints.values()}
        leaves = [link for link in candidates if link not in parents]
        candidates = leaves if len(leaves) >= 2 else candidates
    if foot_frame is None:
        if swing_foot_frame is not None:
            raise FootFrameError(
                None, candidates, "a swing foot needs a stance foot_frame (--foot-frame)"
            )
        if not candidates:
            return FeetChoice(stance=tree.root, swing=None)
        if len(candidates) > 2:
            raise FootFrameError(
                None,
                candidates,
                "more than two foot links; pass foot_frame and swing_foot_frame (--foot-frame,"
                " --swing-foot-frame)",
            )
        return FeetChoice(
            stance=candidates[0], swing=candidates[1] if len(candidates) == 2 else None
        )
    if swing_foot_frame is None:
        others = [link for link in candidates if link != foot_frame]
        if len(others) > 1:
            raise FootFrameError(
                None, others, "ambiguous swing foot; pass swing_foot_frame (--swing-foot-frame)"
            )
        swing_foot_frame = others[0] if others else None
    if swing_foot_frame == foot_frame:
        raise FootFrameError(
            swing_foot_frame, candidates, "stance and swing foot are the same link"
        )
    return FeetChoice(stance=foot_frame, swing=swing_foot_frame)


def tree_path(
    neighbours: dict[str, list[tuple[str, TreeJoint]]], start: str, goal: str
) -> tuple[list[str], list[TreeJoint]]:
    """Nodes and joints on the path ``start → goal`` of a tree given as node → (node, joint)."""
    came_from: dict[str, tuple[str, TreeJoint] | None] = {start: None}
    frontier = [start]
    while frontier and goal not in came_from:
        frontier_next = []
        for node in frontier:
            for other, joint in neighbours.get(node, []):
                if other not in came_from:
                    came_from[other] = (node, joint)
                    frontier_next.append(other)
        frontier = frontier_next
    nodes, joints, node = [goal], [], goal
    while came_from[node] is not None:
        node, joint = came_from[node]
        nodes.append(node)
        joints.append(joint)
    return nodes[::-1], joints[::-1]


def path_between(tree: KinematicTree, start: str, goal: str) -> list[TreeJoint]:
    """The joints (fixed ones included) on the tree's path from link ``start`` to ``goal``."""
    neighbours: dict[str, list[tuple[str, TreeJoint]]] = {}
    for joint in tree.joints.values():
        neighbours.setdefault(joint.parent, []).append((joint.child, joint))
        neighbours.setdefault(joint.child, []).append((joint.parent, joint))
    return tree_path(neighbours, start, goal)[1]


def _parallel(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.linalg.norm(np.cross(a, b)) <= AXIS_TOLERANCE)


def _perpendicular(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(abs(a @ b) <= AXIS_TOLERANCE)


def sagittal_axis(joints: Sequence[TreeJoint]) -> np.ndarray:
    """The horizontal direction most of ``joints`` turn about (ties: the one nearest the foot).

    Raises
    ------
    JointAxisError
        No joint has a horizontal axis (the sagittal plane must be vertical).
    ChainStructureError
        There is no movable joint.
    """
    if not joints:
        raise ChainStructureError("no movable joint in the robot description")
    horizontal = [joint for joint in joints if _perpendicular(joint.axis, VERTICAL)]
    if not horizontal:
        raise JointAxisError(
            joints[0].name,
            joints[0].axis,
            "sagittal axis is not horizontal: if the URDF's up is not +z, name it with"
            " up_axis (e.g. up_axis='y', the CLI's --up-axis y)",
        )
    counts = [sum(_parallel(j.axis, other.axis) for other in horizontal) for j in horizontal]
    return horizontal[int(np.argmax(counts))].axis


def select_joints(
    tree: KinematicTree,
    feet: FeetChoice,
    locked_joints: Sequence[str] = (),
    keep_joints: Sequence[str] | None = None,
) -> JointSelection:
    """The sagittal axis and the locked joints of the standing chain.

    Parameters
    ----------
    tree : KinematicTree
    feet : FeetChoice
    locked_joints : sequence of str
        Joints locked in addition to the automatic ones.
    keep_joints : sequence of str, optional
        Exactly the joints to keep (the automatic choice is skipped). For a
        biped, joints off the legs' path are kept too when they chain up from
        the hips (a waist or torso pitch joint): links of the chain above the
        merged legs (checked by the reduction).

    Raises
    ------
    ChainStructureError
        A named joint is unknown, or a joint in keep_joints is fixed or off the path.
    JointAxisError
        A joint on the path is neither parallel nor perpendicular to the
        sagittal axis and not locked, or kept joints are not parallel.
    """
    named = list(locked_joints) + list(keep_joints or ())
    unknown = sorted(set(named) - set(tree.joints))
    if unknown:
        raise ChainStructureError("unknown joints in locked_joints or keep_joints", unknown)
    movable = [joint for joint in tree.joints.values() if is_movable(joint)]
    if feet.swing is not None:
        path = [j for j in path_between(tree, feet.stance, feet.swing) if is_movable(j)]
    else:
        path = movable
    path_names = {joint.name for joint in path}
    locked = {name: GIVEN for name in locked_joints}
    upper = set(keep_joints or ()) - path_names if feet.swing is not None else set()
    locked.update(
        {j.name: OFF_THE_LEGS for j in movable if j.name not in path_names | set(locked) | upper}
    )
    if keep_joints is not None:
        fixed = sorted(set(keep_joints) - {joint.name for joint in movable})
        if fixed:
            raise ChainStructureError("keep_joints names fixed joints", fixed)
        stray = sorted(set(keep_joints) - path_names - upper)
        if stray:
            raise ChainStructureError("keep_joints names joints off the legs' path", stray)
        kept = [tree.joints[name] for name in keep_joints]
        axis = kept_axis(kept)
        locked.update({j.name: NOT_KEPT for j in path if j.name not in set(keep_joints)})
        return JointSelection(axis=axis, kept=tuple(keep_joints), locked=locked)
    if feet.swing is not None:
        feet_points = [tree.link_origins[feet.stance], tree.link_origins[feet.swing]]
        for joint in path:
            near = min(np.linalg.norm(joint.origin - point) for point in feet_points)
            if joint.name not in locked and near < LENGTH_TOLERANCE:
                locked[joint.name] = AT_THE_FOOT
    candidates = [joint for joint in path if joint.name not in locked]
    axis = sagittal_axis([joint for joint in candidates if joint.joint_type in REVOLUTE])
    kept = []
    for joint in candidates:
        if _parallel(joint.axis, axis):
            kept.append(joint.name)
            continue
        if (
            abs(joint.axis @ axis) > AXIS_TOLERANCE
            and abs(joint.axis @ axis) < NEARLY_PERPENDICULAR
        ):
            warnings.warn(
                f"joint {joint.name!r} is {np.degrees(np.arccos(abs(joint.axis @ axis))):.2f}°"
                " from the sagittal axis: locked as perpendicular to it",
                ReductionWarning,
                stacklevel=3,
            )
        elif not _perpendicular(joint.axis, axis):
            raise JointAxisError(
                joint.name,
                joint.axis,
                "neither parallel nor perpendicular to the sagittal axis; lock or keep it"
                " explicitly (locked_joints, keep_joints; --locked-joints, --keep-joints)",
            )
        locked[joint.name] = PERPENDICULAR
        if feet.swing is None:
            motion = (
                "is prismatic: slides along" if joint.joint_type == "prismatic" else "turns about"
            )
            warnings.warn(
                f"joint {joint.name!r} of the chain {motion} {np.round(joint.axis, 6).tolist()},"
                f" perpendicular to the sagittal axis {np.round(axis, 6).tolist()}: locked at"
                " its posture; name it in locked_joints to silence this, or check its axis",
                ReductionWarning,
                stacklevel=3,
            )
    return JointSelection(axis=axis, kept=tuple(kept), locked=locked)


def kept_axis(kept: Sequence[TreeJoint]) -> np.ndarray:
    """The common axis of the kept joints.

    Raises
    ------
    JointAxisError
        The kept joints are not parallel, or their axis is not horizontal.
    """
    axis = sagittal_axis(kept)
    for joint in kept:
        if not _parallel(joint.axis, axis):
            raise JointAxisError(joint.name, joint.axis, "kept joints are not parallel")
    return axis
