"""The planar point-foot chain and its Pinocchio models.

A :class:`PlanarChain` is the standing model's parameter set (thesis §3.2,
notes §2): links 0..n-1 from the foot up, each with its mass, centre of mass
and inertia about the sagittal axis, and the position of the next joint, all
in the link's own frame. Plane coordinates are (horizontal, vertical); every
angle is positive counter-clockwise, so in 3-D the joints turn about −y and the
plane is x-z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitstop.contact.foot_support import FootSupport
from gaitstop.model.foot_geometry import SoleExtent
from gaitstop.model.reduction_report import ReductionReport

SAGITTAL_AXIS = np.array([0.0, -1.0, 0.0])
"""Pinocchio joint axis that turns +x towards +z: a positive, counter-clockwise angle."""


@dataclass(frozen=True)
class Ankle:
    """The actuated joint a flat-footed chain pivots on (its foot flat on the ground).

    Attributes
    ----------
    name : str
        The source joint.
    torque_limit : float
        N m (both legs' ankles together; inf: none).
    foot_angle : float
        θ_f, the angle the foot's frame keeps from the horizontal while flat
        (rad): the ankle's angle is ``q0 − θ_f``.
    lower, upper : float
        Bounds of the ankle's angle ``q0 − θ_f``, rad (∓inf: none).
    velocity_limit : float
        Bound of |q̇0|, rad/s (inf: none).
    """

    name: str
    torque_limit: float
    foot_angle: float
    lower: float = -np.inf
    upper: float = np.inf
    velocity_limit: float = np.inf


@dataclass(frozen=True)
class PlanarChain:
    """Parameters of an n-link planar chain pivoting on a point foot.

    Attributes
    ----------
    name : str
        The robot's name.
    link_names : tuple of str
        One name per link, from the foot up.
    joint_positions : numpy.ndarray
        Shape (n, 2). Row i > 0 is joint i in link i−1's frame; row 0 (the foot
        pivot, in the world) is zero.
    masses : numpy.ndarray
        Shape (n,), kg.
    coms : numpy.ndarray
        Shape (n, 2), each link's centre of mass in its own frame, m.
    inertias : numpy.ndarray
        Shape (n,), inertia about the sagittal axis through the centre of mass, kg m².
    torque_limits : numpy.ndarray
        Shape (n−1,), symmetric bounds of the actuated joints, N m (inf: none).
    reference_angle : float
        q0 of the source description's zero configuration (rad): the angle of
        link 0 from the horizontal when every joint of the source is at zero.
    joint_names : tuple of str
        Names of the source joints behind joints 1..n−1.
    visuals : tuple
        Per link, the source's visual geometry as ``(LinkVisual, pose)`` pairs,
        the pose (4×4) in the link's frame (both legs of a biped, each at its own
        lateral offset); empty when the source has none.
    mesh_roots : tuple of pathlib.Path
        Folders the visuals' mesh files may be read from: the source's own
        package folder (:func:`~gaitstop.model.loader.mesh_roots`); a mesh
        outside them is not drawn (nor embedded in a shared page).
    joint_signs : numpy.ndarray or None
        Shape (n−1,): σ_k with q_k = σ_k (θ_k − θ_k⁰), θ_k the source joint's
        angle and θ_k⁰ its posture value (None: +1).
    joint_postures : numpy.ndarray or None
        Shape (n−1,): θ_k⁰, the source joints' values at the chain's zero (None: 0).
    position_limits : numpy.ndarray or None
        Shape (n−1, 2): bounds of q_1..q_{n−1} in the chain's angles, rad
        (both legs' limits intersected; None: unbounded).
    velocity_limits : numpy.ndarray or None
        Shape (n−1,): bounds of |q̇_k|, rad/s (None: unbounded).
    reduction : ReductionReport or None
        What the reduction kept, locked and merged (None for a chain built by hand).
    sole : SoleExtent or None
        The stance foot's footprint read from its URDF geometry, from the foot
        point (None: no geometry, or a chain built by hand).
    foot : FootSupport or None
        A flat foot the chain stands on, at its ankle (None: the chain pivots
        on a point foot).
    ankle : Ankle or None
        The actuated pivot of a flat-footed chain (None for a point foot).
    """

    name: str
    link_names: tuple[str, ...]
    joint_positions: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    torque_limits: np.ndarray
    reference_angle: float
    joint_names: tuple[str, ...]
    visuals: tuple = ()
    mesh_roots: tuple = ()
    joint_signs: np.ndarray | None = None
    joint_postures: np.ndarray | None = None
    position_limits: np.ndarray | None = None
    velocity_limits: np.ndarray | None = None
    reduction: ReductionReport | None = None
    sole: SoleExtent | None = None
    foot: FootSupport | None = None
    ankle: Ankle | None = None

    @property
    def n_links(self) -> int:
        """Number of links n (and of joints, the foot pivot included)."""
        return len(self.link_names)


def plane_rotation(angle: float) -> np.ndarray:
    """2×2 rotation of sagittal-plane coordinates (x, z) by ``angle``: +x towards +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _spatial_inertia(mass: float, com: np.ndarray, inertia: float) -> pin.Inertia:
    lever = np.array([com[0], 0.0, com[1]])
    return pin.Inertia(mass, lever, inertia * np.eye(3))


def _translation(point: np.ndarray) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([point[0], 0.0, point[1]]))


def build_fixed_base_model(chain: PlanarChain, gravity: float) -> pin.Model:
    """Pinocchio model of the chain with the foot pinned at the world origin.

    Joint 1 (Pinocchio numbering) is the pivot q0, measured from the
    horizontal (unactuated on a point foot, the ankle on a flat one); joints
    2..n are the relative angles q1..q_{n−1}. A frame ``foot`` marks the pivot.

    Parameters
    ----------
    chain : PlanarChain
    gravity : float
        Magnitude of gravity, m/s², acting along −z.

    Returns
    -------
    pinocchio.Model
    """
    model = pin.Model()
    model.name = chain.name
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    parent = 0
    for index in range(chain.n_links):
        placement = _translation(chain.joint_positions[index])
        joint_name = "q0_pivot" if index == 0 else chain.joint_names[index - 1]
        parent = model.addJoint(
            parent, pin.JointModelRevoluteUnaligned(SAGITTAL_AXIS), placement, joint_name
        )
        model.appendBodyToJoint(
            parent,
            _spatial_inertia(chain.masses[index], chain.coms[index], chain.inertias[index]),
            pin.SE3.Identity(),
        )
        model.addFrame(
            pin.Frame(chain.link_names[index], parent, pin.SE3.Identity(), pin.FrameType.BODY)
        )
    model.addFrame(pin.Frame("foot", 1, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    pivot_limit = 0.0 if chain.ankle is None else chain.ankle.torque_limit
    model.effortLimit = np.concatenate([[pivot_limit], chain.torque_limits])
    return model


def build_floating_base_model(chain: PlanarChain, gravity: float) -> pin.Model:
    """Pinocchio model of the same chain with link 0 on a free-flyer joint.

    The free-flyer's frame is link 0's frame, whose origin is the foot. This is
    the independent model used for contact dynamics (the foot as a point
    contact) rather than a pinned pivot.

    Parameters
    ----------
    chain : PlanarChain
    gravity : float
        Magnitude of gravity, m/s², acting along −z.

    Returns
    -------
    pinocchio.Model
    """
    model = pin.Model()
    model.name = chain.name + "_floating"
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(
        parent,
        _spatial_inertia(chain.masses[0], chain.coms[0], chain.inertias[0]),
        pin.SE3.Identity(),
    )
    for index in range(1, chain.n_links):
        parent = model.addJoint(
            parent,
            pin.JointModelRevoluteUnaligned(SAGITTAL_AXIS),
            _translation(chain.joint_positions[index]),
            chain.joint_names[index - 1],
        )
        model.appendBodyToJoint(
            parent,
            _spatial_inertia(chain.masses[index], chain.coms[index], chain.inertias[index]),
            pin.SE3.Identity(),
        )
    return model
