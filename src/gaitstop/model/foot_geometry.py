"""The foot's footprint on the ground, read from its URDF geometry (issue 23).

A flat foot stands on the part of its sole that touches the ground. Its
extent along the sagittal direction is read from the foot's collision
geometry (its visuals when it has none): boxes, cylinders, meshes (their
vertices) and contact spheres (the point below each centre), posed at the
posture. The footprint is what lies within :data:`FOOTPRINT_HEIGHT` of the
lowest point; its ends, measured from the foot point along the walking
direction, are the heel and the toe.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.joint_selection import VERTICAL
from gaitstop.model.mesh_files import resolve_mesh
from gaitstop.model.urdf_tree import KinematicTree, LinkVisual

COLLADA_UP = {
    "X_UP": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    "Y_UP": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "Z_UP": np.eye(3),
}
"""The turn that takes a COLLADA file's declared up axis to +z, as mesh viewers apply it
(trimesh reads the vertices as written)."""
FOOTPRINT_HEIGHT = 0.005
"""m above the foot's lowest point that still counts as touching the ground."""
CIRCLE_POINTS = 16


class FootGeometryWarning(UserWarning):
    """A part of the foot's geometry could not be read (its mesh is missing or unreadable)."""


@dataclass(frozen=True)
class SoleExtent:
    """The footprint's ends along the walking direction, from the foot point.

    Attributes
    ----------
    back : float
        How far the footprint reaches behind the foot point, m (≥ 0): along the
        chain's −x (the chain faces +x, the horizontal ``up × sagittal axis``;
        whether that is the robot's forward depends on its URDF's axes).
    front : float
        How far it reaches ahead, along the chain's +x, m (≥ 0).
    source : str
        The links and the kind of geometry it was read from.
    tilt : float
        The sole's normal from the vertical at the posture, in the chain's
        plane (rad, counter-clockwise from +x towards +z): the turn that
        would level the foot is −tilt.
    """

    back: float
    front: float
    source: str
    tilt: float = 0.0

    @property
    def length(self) -> float:
        """Back to front, m."""
        return self.back + self.front


def given_footprint(footprint) -> SoleExtent:
    """A footprint given as ``(back, front)`` in m, or :class:`SettingError`."""
    try:
        back, front = (float(value) for value in footprint)
    except (TypeError, ValueError):
        raise SettingError("footprint", footprint, "(back, front) in m") from None
    if not (np.isfinite([back, front]).all() and back >= 0.0 and front >= 0.0):
        raise SettingError("footprint", footprint, "(back, front), each finite and >= 0 m")
    return SoleExtent(back, front, "given")


def _collada_up(path) -> np.ndarray:
    """The turn to +z of a ``.dae`` file's ``<up_axis>`` (identity for other formats)."""
    if path.suffix.lower() != ".dae":
        return np.eye(3)
    with open(path, errors="replace") as file:
        found = re.search(r"<up_axis>\s*([XYZ]_UP)\s*</up_axis>", file.read(8192))
    return COLLADA_UP[found.group(1)] if found else np.eye(3)


def _local_points(element: LinkVisual, roots: tuple) -> np.ndarray | None:
    """Points of one geometry element in its link's frame (None: a mesh that cannot be read)."""
    if element.kind == "box":
        half = np.asarray(element.size) / 2.0
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        points = corners * half
    elif element.kind == "cylinder":
        radius, length = element.size
        angles = np.linspace(0.0, 2.0 * np.pi, CIRCLE_POINTS, endpoint=False)
        ring = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])
        points = np.vstack([np.column_stack([ring, np.full(len(ring), z)]) for z in (-1, 1)])
        points[:, 2] *= length / 2.0
    elif element.kind == "sphere":
        points = np.zeros((1, 3))  # the contact point lies below the centre (see below)
    else:
        path = resolve_mesh(element.filename, roots)
        if path is None:
            return None
        import trimesh

        try:
            mesh = trimesh.load(str(path), force="mesh", process=False)
        except Exception:  # a mesh trimesh cannot parse is a gap in the foot, said by the caller
            return None
        points = np.asarray(mesh.vertices, dtype=float) @ _collada_up(path).T
        points = points * np.asarray(element.size)
    homogeneous = np.column_stack([points, np.ones(len(points))])
    return (element.origin @ homogeneous.T).T[:, :3]


def sole_normal(tree: KinematicTree, foot: str) -> np.ndarray:
    """The sole's normal: the foot frame's z axis, unless it is more than 45° from vertical.

    At a posture posed from the root (a half-sitting humanoid) the foot need
    not be level; its own frame says which way its sole faces (a sole frame's
    z is its normal by the ROS convention). A foot frame turned further than
    45° is not a sole frame, and the vertical is used.
    """
    normal = tree.link_rotations[foot][:, 2]
    return normal if normal @ VERTICAL > np.cos(np.pi / 4) else VERTICAL


def sole_extent(
    tree: KinematicTree,
    links: Sequence[str],
    roots: tuple,
    sagittal_axis: np.ndarray,
    foot: str,
) -> SoleExtent | None:
    """The footprint of the foot made of ``links`` (None when they have no geometry).

    Heights are measured along the sole's normal (:func:`sole_normal`) and
    lengths along the chain's horizontal in the sole's plane,
    ``normal × sagittal axis``, from the foot frame's origin.

    Parameters
    ----------
    tree : KinematicTree
        The robot at its posture.
    links : sequence of str
        The links rigidly joined to the foot below the ankle.
    roots : tuple of pathlib.Path
        Folders the meshes may be read from (:func:`~gaitstop.model.loader.mesh_roots`).
    sagittal_axis : numpy.ndarray
        The chain's joint axis, a unit vector, shape (3,).
    foot : str
        The foot frame (the stance foot link).
    """
    normal = sole_normal(tree, foot)
    horizontal = np.cross(normal, sagittal_axis)
    horizontal /= np.linalg.norm(horizontal)
    level = np.cross(VERTICAL, sagittal_axis)
    level /= np.linalg.norm(level)
    tilt = float(np.arctan2(-(normal @ level), normal @ VERTICAL))
    foot_point = tree.link_origins[foot]
    kinds = ("collision", "visual")
    for kind in kinds:
        geometry = {
            link: (tree.collisions if kind == "collision" else tree.visuals)[link] for link in links
        }
        if any(geometry.values()):
            break
    else:
        return None
    points, unread = [], []
    for link, elements in geometry.items():
        rotation, origin = tree.link_rotations[link], tree.link_origins[link]
        for element in elements:
            local = _local_points(element, roots)
            if local is None:
                unread.append(element.filename)
                continue
            world = local @ rotation.T + origin
            if element.kind == "sphere":
                world = world - element.size[0] * normal
            points.append(world)
    if unread:
        warnings.warn(
            f"the foot's {kind} meshes {unread} could not be read: its footprint is taken"
            " from the rest",
            FootGeometryWarning,
            stacklevel=3,
        )
    if not points:
        return None
    cloud = np.vstack(points)
    heights = cloud @ normal
    touching = cloud[heights <= heights.min() + FOOTPRINT_HEIGHT]
    along = (touching - foot_point) @ horizontal
    kinds_read = sorted({element.kind for elements in geometry.values() for element in elements})
    return SoleExtent(
        back=float(max(0.0, -along.min())),
        front=float(max(0.0, along.max())),
        source=f"{kind} {'/'.join(kinds_read)} of {', '.join(sorted(links))}",
        tilt=tilt,
    )
