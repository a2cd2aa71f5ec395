"""MJCF of the planar walker: two physical legs on sphere feet, floating at the torso.

An independent plant for walking (thesis §3.7): the same
:class:`~gaitstop.walking.model.walker_chain.WalkerChain` written to MJCF in code,
floating in the sagittal plane with nothing pinned. The model is fixed while
the legs swap roles each step, so it is rooted at the torso, which both legs
hang from the same way:

- root ``torso``: slides ``torso_x``, ``torso_z`` (the hip point, world x
  forward and z up) and hinge ``torso_angle`` about −y (the torso's absolute
  angle φ_k, counter-clockwise, 0 upright as at zero configuration);
- physical leg ℓ ∈ {0, 1}: bodies ``leg{ℓ}_link{j}``, j = 1 … k from the hip
  down, on hinges ``leg{ℓ}_joint{j}`` about −y whose angle is the body's
  absolute angle minus its parent's (ψ, counter-clockwise); the last body
  carries the sphere ``leg{ℓ}_foot`` centred on the walker's foot point.

Both legs take the swing leg's geometry (bodies k + 1 … n − 1 of the chain);
:func:`~gaitstop.walking.model.walker_chain.reduce_to_walker` has checked that the
stance leg mirrors it. qpos = qvel = (torso_x, torso_z, torso_angle, leg 0's
ψ from the hip down, leg 1's ψ from the hip down), n + 2 entries.

With physical leg s as the stance leg the walker's coordinates q (n,) map
linearly onto the angles qpos[2:] = A_s q (:meth:`MujocoWalker.angle_map`):
the torso angle is φ_k = Σ_{i ≤ k} ε_i q_i; the stance leg's joint j is
−ε_{k−j+1} q_{k−j+1} (walked from the foot up, the other way round), the
swing leg's ε_{k+j} q_{k+j}. Velocities map by the same A_s, the walker's
torques u onto the motors by A_s⁻ᵀ B, and the two labellings are related by
the walker's relabelling: A_{1−s} R = A_s. The walker's state is read from
the angles alone; the feet's positions only from the slides.

The ground contact is :mod:`gaitstop.sim.mujoco_plant`'s: elliptic cone,
``impratio`` 10, 30 no-slip iterations, ``solimp`` 0.99 0.999 0.0005, μ the
walker's cone's, sphere radius 5 mm; but ``solref`` defaults to
:data:`WALKING_SOLREF` (0.0002 s, 5), the standing plant's stiffness with its
velocity removed in one physics step (the standing plant's critically damped
0.001 s, 1 makes a landing foot rebound: see :mod:`gaitstop.walking.
mujoco_walker`). Only the feet touch
the ground (not each other); the links have no geometry. The motors are plain
(torque = ctrl), the walking controllers commanding torques directly.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.protocols import TIME_RESOLUTION
from gaitstop.sim.mjcf import CONTACT_SOLREF, mjcf_numbers, mjcf_plane_point, mjcf_root
from gaitstop.walking.model.walker_chain import WalkerChain

LEGS = (0, 1)
"""The physical legs; leg 0 is the stance leg of the walker's labelling at the start."""
SLIDE_X, SLIDE_Z = 0, 1
"""qpos and qvel entries of the hip's slides (then the torso's hinge, ANGLES[0])."""
STANDING_SOLREF = tuple(float(value) for value in CONTACT_SOLREF.split())
"""The standing plant's contact time constant (s) and damping ratio (0.001 s, 1)."""
WALKING_SOLREF = (2.0 * TIME_RESOLUTION, 0.001 / (2.0 * TIME_RESOLUTION))
"""The walking default (0.2 ms, 5): the standing plant's stiffness, its velocity removed in 0.1 ms.

MuJoCo's contact follows ÿ = −b ẏ − k y with b = 2/τ and k = 1/(τ ζ)²: τ at
MuJoCo's floor of two physics steps makes b Δt = 1, so a landing foot's
contact-point velocity is removed in one physics step, as by the rigid
impact map, and ζ = 5 keeps k = 1e6 s⁻² of the standing plant's (0.001 s, 1).
"""
ANGLES = slice(2, None)
"""qpos and qvel entries of the n hinge angles (torso, then each leg from the hip down)."""


def walker_mjcf(
    chain: WalkerChain,
    gravity: float,
    friction_coefficient: float,
    foot_radius: float,
    physics_step: float,
    solref: tuple[float, float],
) -> str:
    """MJCF text of the walker floating at the torso, two sphere feet on the ground plane.

    Parameters
    ----------
    chain : WalkerChain
        Masses, centres of mass, inertias and joint points at zero configuration.
    gravity : float
        m/s², along −z.
    friction_coefficient : float
        Coulomb μ of the feet on the ground.
    foot_radius : float
        Radius of the foot spheres, m; each centred on its foot point.
    physics_step : float
        MuJoCo's time step, s.
    solref : tuple of float
        The contact's time constant (s) and damping ratio.

    Returns
    -------
    str
        The model; qpos as in the module docstring, one motor per leg hinge
        (``leg{ℓ}_motor{j}``, leg 0 first).
    """
    legs, torso = chain.joints_per_leg, chain.torso
    root, contact = mjcf_root(
        f"{chain.name}_walker", physics_step, gravity, friction_coefficient, mjcf_numbers(*solref)
    )
    world = ET.SubElement(root, "worldbody")
    ground = {
        "name": "ground",
        "type": "plane",
        "size": "0 0 1",
        "contype": "0",
        "conaffinity": "1",
    }
    ET.SubElement(world, "geom", **ground, **contact)
    hip = chain.joint_points[torso]
    body = ET.SubElement(world, "body", name="torso", pos="0 0 0")
    for name, kind, axis in (
        ("torso_x", "slide", "1 0 0"),
        ("torso_z", "slide", "0 0 1"),
        ("torso_angle", "hinge", "0 -1 0"),
    ):
        ET.SubElement(body, "joint", name=name, type=kind, axis=axis)
    _inertial(body, chain, torso, hip)
    for leg in LEGS:
        parent, parent_point = body, hip
        for depth in range(1, legs + 1):
            index = torso + depth
            point = chain.joint_points[index]
            position = mjcf_plane_point(point - parent_point)
            link = ET.SubElement(parent, "body", name=f"leg{leg}_link{depth}", pos=position)
            ET.SubElement(link, "joint", name=f"leg{leg}_joint{depth}", type="hinge", axis="0 -1 0")
            _inertial(link, chain, index, point)
            parent, parent_point = link, point
        ET.SubElement(
            parent,
            "geom",
            name=f"leg{leg}_foot",
            type="sphere",
            size=repr(float(foot_radius)),
            pos=mjcf_plane_point(chain.swing_foot_point - parent_point),
            contype="1",
            conaffinity="0",
            **contact,
        )
    actuator = ET.SubElement(root, "actuator")
    for leg in LEGS:
        for depth in range(1, legs + 1):
            ET.SubElement(
                actuator, "motor", name=f"leg{leg}_motor{depth}", joint=f"leg{leg}_joint{depth}"
            )
    return ET.tostring(root, encoding="unicode")


def _inertial(body: ET.Element, chain: WalkerChain, index: int, origin: np.ndarray) -> None:
    inertia = float(chain.inertias[index])
    ET.SubElement(
        body,
        "inertial",
        pos=mjcf_plane_point(chain.coms[index] - origin),
        mass=repr(float(chain.masses[index])),
        diaginertia=mjcf_numbers(inertia, inertia, inertia),
    )


def angle_map(chain: WalkerChain, stance_leg: int) -> np.ndarray:
    """A_s (n × n): MuJoCo's hinge angles qpos[2:] = A_s q with physical leg s in stance.

    Raises
    ------
    SettingError
        ``stance_leg`` is not 0 or 1.
    """
    stance_leg = check_leg(stance_leg)
    n, legs, torso = chain.n_links, chain.joints_per_leg, chain.torso
    directions = chain.joint_directions
    mapping = np.zeros((n, n))
    mapping[0, : torso + 1] = directions[: torso + 1]
    stance_rows = 1 + legs * stance_leg
    swing_rows = 1 + legs * (1 - stance_leg)
    for depth in range(1, legs + 1):
        stance_joint, swing_joint = torso - depth + 1, torso + depth
        mapping[stance_rows + depth - 1, stance_joint] = -directions[stance_joint]
        mapping[swing_rows + depth - 1, swing_joint] = directions[swing_joint]
    return mapping


def check_leg(leg: int) -> int:
    """``leg`` as an int if it is a physical leg (0 or 1), else :class:`SettingError`."""
    if leg not in LEGS:
        raise SettingError("stance_leg", leg, "0 or 1")
    return int(leg)
