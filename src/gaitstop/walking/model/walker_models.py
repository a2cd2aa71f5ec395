"""Pinocchio models of a :class:`WalkerChain`: pinned, planar-floating and free-flyer.

All three share the chain's bodies and joints; they differ in how the stance
body is attached to the world:

- ``pinned``: a revolute joint at the stance foot, coordinate q[0] (single support);
- ``planar``: the stance foot slides in the plane (x, z) first, then the same
  revolute joint: the extended coordinates (p_x, p_z, q) of Westervelt et al.
  used by the impact map;
- ``free_flyer``: a 3-D free-flyer at the stance foot, for Pinocchio's
  contact and impulse dynamics (an independent route to the GRF and the impact).

Body frames are aligned with the plane frame (x forward, z up) at zero
configuration; frames ``stance_foot``, ``swing_foot`` and ``hip`` mark the feet
and the hip point.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pinocchio as pin

from gaitstop.errors import SettingError
from gaitstop.model.planar_chain import SAGITTAL_AXIS
from gaitstop.walking.model.walker_chain import WalkerChain

Base = Literal["pinned", "planar", "free_flyer"]


def _point(plane: np.ndarray) -> np.ndarray:
    return np.array([plane[0], 0.0, plane[1]])


def build_walker_model(chain: WalkerChain, gravity: float, base: Base = "pinned") -> pin.Model:
    """Pinocchio model of the walker with the stance foot attached as ``base`` says.

    Parameters
    ----------
    chain : WalkerChain
    gravity : float
        m/s², along −z.
    base : {"pinned", "planar", "free_flyer"}

    Returns
    -------
    pinocchio.Model
        Joint ``i + 1 + offset`` turns body i (offset 2 for "planar", whose
        first two joints are the massless x and z slides); for "free_flyer" the
        free-flyer carries body 0.
    """
    model = pin.Model()
    model.name = f"{chain.name}_{base}"
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    parent = 0
    if base == "planar":
        parent = model.addJoint(parent, pin.JointModelPX(), pin.SE3.Identity(), "stance_foot_x")
        parent = model.addJoint(parent, pin.JointModelPZ(), pin.SE3.Identity(), "stance_foot_z")
    elif base not in ("pinned", "free_flyer"):
        raise SettingError("base", base, "one of pinned, planar, free_flyer")
    for index in range(chain.n_links):
        offset = chain.joint_points[index] - (chain.joint_points[index - 1] if index else 0.0)
        placement = pin.SE3(np.eye(3), _point(offset))
        if index == 0 and base == "free_flyer":
            joint = pin.JointModelFreeFlyer()
        else:
            joint = pin.JointModelRevoluteUnaligned(chain.joint_directions[index] * SAGITTAL_AXIS)
        name = "stance_angle" if index == 0 else chain.joint_names[index - 1]
        parent = model.addJoint(parent, joint, placement, name)
        lever = _point(chain.coms[index] - chain.joint_points[index])
        model.appendBodyToJoint(
            parent,
            pin.Inertia(chain.masses[index], lever, chain.inertias[index] * np.eye(3)),
            pin.SE3.Identity(),
        )
        model.addFrame(
            pin.Frame(chain.body_names[index], parent, pin.SE3.Identity(), pin.FrameType.BODY)
        )
        if index == 0:
            stance_joint = parent
        if index == chain.torso:
            model.addFrame(pin.Frame("hip", parent, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    swing = pin.SE3(np.eye(3), _point(chain.swing_foot_point - chain.joint_points[-1]))
    model.addFrame(pin.Frame("stance_foot", stance_joint, pin.SE3.Identity(), pin.OP_FRAME))
    model.addFrame(pin.Frame("swing_foot", parent, swing, pin.FrameType.OP_FRAME))
    limits = np.concatenate([[0.0], chain.torque_limits])
    model.effortLimit = np.concatenate([np.zeros(model.nv - chain.n_links), limits])
    return model
