"""How high the standing chain is: the plants know no contact but the foot's.

:func:`clearance_expressions` gives, as CasADi expressions of the
configuration, the height of every joint above the foot and of the chain's
tip, each as a fraction of the tip's upright height: a plan keeps them above
a clearance. :func:`link_outline` gives what of the chain can strike the
ground — the joints, the tip and the primitive shapes of the links' URDF
visuals above link 0 — and the simulation ends a run as a fall ("ground
strike") when any of it is below the ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.model.planar_chain import PlanarChain
from gaitstop.model.standing_model import StandingModel

RIM_SMOOTHING = 1e-4
"""ε of the plans' cylinder-rim rows: their reach is at most 1 % of the radius too deep."""
TIP = "the chain's tip"
"""The outline's name of the tip: twice the last link's centre of mass from its joint."""


def clearance_expressions(biped: StandingModel, q) -> ca.SX | ca.MX:
    """Heights above the foot of the chain's outline, / the upright tip height.

    One row per point of :func:`link_outline` (joints 1..n−1 and the tip
    first): the point's height less its reach, a cylinder rim's
    ``r √(1 − w_z² + ε)`` with ε = :data:`RIM_SMOOTHING` (differentiable where
    the rim is level, and never above the exact reach), so a plan that keeps
    these rows keeps the simulation's check. ``q`` is a CasADi SX or MX
    vector of the chain's angles (link 0 from the horizontal, then the joints).
    """
    outline = link_outline(biped.chain)
    angles = [q[0]]
    for i in range(1, biped.n_links):
        angles.append(angles[-1] + q[i])
    joints = _link_origin_heights(
        outline.joint_offsets, angles, ca.sin, ca.cos, outline.pivot_height
    )
    rows = []
    for link, (a, b), radius, axis in zip(
        outline.links, outline.points, outline.radii, outline.axes
    ):
        sin, cos = ca.sin(angles[link]), ca.cos(angles[link])
        reach = radius
        if np.any(axis):
            vertical = sin * axis[0] + cos * axis[2]
            reach = radius * ca.sqrt(1.0 - vertical**2 + RIM_SMOOTHING)
        rows.append(joints[link] + sin * a + cos * b - reach)
    upright = outline.heights(biped.equilibrium[: biped.n_links])[outline.names.index(TIP)]
    return ca.vertcat(*rows) / upright


@dataclass(frozen=True)
class LinkOutline:
    """What of the chain can strike the ground: points of its links, each with a reach.

    A point sits in its link's frame, in the sagittal plane (``a`` along the
    link's x, ``b`` along its z: at the world angle θ of the link its height
    above the link's joint is ``sin θ a + cos θ b``). Its reach below that
    height is ``radius`` for a sphere, ``radius √(1 − w_z²)`` for the rim of a
    cylinder's end (w the cylinder's axis in the world), 0 for a corner.

    Attributes
    ----------
    joint_offsets : numpy.ndarray
        (n, 2) joint i in link i − 1's frame (the chain's ``joint_positions``).
    links : numpy.ndarray
        (K,) index of each point's link.
    points : numpy.ndarray
        (K, 2) ``(a, b)`` in the link's frame, m.
    radii : numpy.ndarray
        (K,) sphere or cylinder radius, m (0: a point).
    axes : numpy.ndarray
        (K, 3) a cylinder's axis in the link's frame (zero for spheres and points).
    names : tuple of str
        (K,) what each point is, for the fall's message.
    pivot_height : float
        The pivot above the ground, m: 0 on a point foot, a flat foot's ankle height.
    """

    joint_offsets: np.ndarray
    links: np.ndarray
    points: np.ndarray
    radii: np.ndarray
    axes: np.ndarray
    names: tuple[str, ...]
    pivot_height: float = 0.0

    def heights(self, q: np.ndarray) -> np.ndarray:
        """(..., K) the lowest height above the ground each point reaches at configurations
        q (..., n), m."""
        q = np.asarray(q, dtype=float)
        angles = np.cumsum(q, axis=-1)
        per_link = _link_origin_heights(
            self.joint_offsets, np.moveaxis(angles, -1, 0), np.sin, np.cos, self.pivot_height
        )
        joint_heights = np.stack(np.broadcast_arrays(*per_link), axis=-1)
        theta = angles[..., self.links]
        sin, cos = np.sin(theta), np.cos(theta)
        centre = joint_heights[..., self.links] + sin * self.points[:, 0] + cos * self.points[:, 1]
        vertical = sin * self.axes[:, 0] + cos * self.axes[:, 2]
        reach = np.where(
            np.any(self.axes != 0.0, axis=1),
            self.radii * np.sqrt(np.clip(1.0 - vertical**2, 0.0, 1.0)),
            self.radii,
        )
        return centre - reach

    def lowest(self, q: np.ndarray) -> tuple[float, str]:
        """The lowest height any point reaches at q (m), and which point it is."""
        heights = self.heights(q)
        index = int(np.argmin(heights))
        return float(heights[index]), self.names[index]


def _link_origin_heights(offsets: np.ndarray, angles, sin, cos, pivot_height: float) -> list:
    """Height of each link's joint above the ground (link 0's the pivot) from the offsets.

    ``angles`` are the links' world angles; ``sin``, ``cos`` numpy's or CasADi's.
    """
    heights = [pivot_height]
    for i in range(1, len(angles)):
        offset = offsets[i]
        heights.append(
            heights[-1] + sin(angles[i - 1]) * offset[0] + cos(angles[i - 1]) * offset[1]
        )
    return heights


def _box_corners(size: tuple, pose: np.ndarray) -> list[np.ndarray]:
    half = 0.5 * np.asarray(size, dtype=float)
    corners = []
    for signs in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
        corners.append((pose @ np.append(signs * half, 1.0))[[0, 2]])
    return corners


def link_outline(chain: PlanarChain) -> LinkOutline:
    """The outline of a chain: its joints, the tip, and the primitive visuals above link 0.

    Joints 1..n−1 and the tip (twice the last link's centre of mass, as the
    plans' clearance rows take it) always; a link's boxes (corners), spheres
    and cylinders (both ends' rims) from its URDF visuals. Link 0 stands on
    the foot and is left out; meshes count by their link's joints and the tip
    only (their shape is not read).
    """
    links, points, radii, axes, names = [], [], [], [], []

    def add(link: int, point, radius: float, axis, name: str) -> None:
        links.append(link)
        points.append(np.asarray(point, dtype=float))
        radii.append(float(radius))
        axes.append(np.asarray(axis, dtype=float))
        names.append(name)

    n = chain.n_links
    for i in range(1, n):
        add(i, (0.0, 0.0), 0.0, np.zeros(3), f"joint {chain.joint_names[i - 1]!r}")
    add(n - 1, 2.0 * chain.coms[-1], 0.0, np.zeros(3), TIP)
    for i, pairs in enumerate(chain.visuals):
        if i == 0:
            continue
        name = f"link {chain.link_names[i]!r}"
        for visual, pose in pairs:
            if visual.kind == "box":
                for corner in _box_corners(visual.size, pose):
                    add(i, corner, 0.0, np.zeros(3), f"a box of {name}")
            elif visual.kind == "sphere":
                add(i, pose[[0, 2], 3], visual.size[0], np.zeros(3), f"a sphere of {name}")
            elif visual.kind == "cylinder":
                radius, length = visual.size[0], visual.size[1]
                axis = pose[:3, 2]
                for end in (-0.5, 0.5):
                    centre = pose[:3, 3] + end * length * axis
                    add(i, centre[[0, 2]], radius, axis, f"a cylinder of {name}")
    return LinkOutline(
        np.asarray(chain.joint_positions, dtype=float),
        np.array(links, dtype=int),
        np.array(points).reshape(-1, 2),
        np.array(radii),
        np.array(axes).reshape(-1, 3),
        tuple(names),
        0.0 if chain.foot is None else chain.foot.ankle_height,
    )
