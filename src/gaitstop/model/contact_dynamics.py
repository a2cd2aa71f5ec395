"""The chain on a floating base with the foot as a point contact.

An independent route to the ground reaction force: instead of pinning the
foot with a revolute pivot, link 0 rides on a free-flyer joint and the foot is
held by a 3-D point contact solved by Pinocchio's ``constraintDynamics``. The
contact force it returns is the GRF.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gaitstop.model.planar_chain import SAGITTAL_AXIS, PlanarChain, build_floating_base_model


class PointContactChain:
    """Contact dynamics of a planar chain whose foot is a point contact.

    Parameters
    ----------
    chain : PlanarChain
    gravity : float
        m/s².
    """

    def __init__(self, chain: PlanarChain, gravity: float):
        self.model = build_floating_base_model(chain, gravity)
        self.data = self.model.createData()
        self.n_links = chain.n_links
        contact = pin.RigidConstraintModel(
            pin.ContactType.CONTACT_3D,
            self.model,
            1,
            pin.SE3.Identity(),
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        self.contacts = pin.StdVec_RigidConstraintModel()
        self.contacts.append(contact)
        self.contact_datas = pin.StdVec_RigidConstraintData()
        self.contact_datas.append(contact.createData())
        pin.initConstraintDynamics(self.model, self.data, self.contacts, self.contact_datas)
        self.settings = pin.ProximalSettings(1e-12, 0.0, 1)

    def floating_state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The floating model's (q, v) for the standing state x, foot at the origin at rest."""
        n = self.n_links
        rotation = pin.Quaternion(pin.AngleAxis(float(x[0]), SAGITTAL_AXIS))
        q = np.concatenate([np.zeros(3), rotation.coeffs(), x[1:n]])
        v = np.concatenate([np.zeros(3), x[n] * SAGITTAL_AXIS, x[n + 1 :]])
        return q, v

    def solve(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint accelerations q̈ (n,) and GRF (F_T, F_N) with the foot held by the contact."""
        q, v = self.floating_state(x)
        tau = np.concatenate([np.zeros(6), u])
        acceleration = pin.constraintDynamics(
            self.model, self.data, q, v, tau, self.contacts, self.contact_datas, self.settings
        )
        pivot_acceleration = acceleration[3:6] @ SAGITTAL_AXIS
        force = self.data.lambda_c[[0, 2]].copy()
        return np.concatenate([[pivot_acceleration], acceleration[6:]]), force
