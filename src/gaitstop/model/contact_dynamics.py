"""The chain on a floating base with the foot as a point contact.

An independent route to the ground reaction force: instead of pinning the
foot with a revolute pivot, link 0 rides on a free-flyer joint and the foot is
held by a 3-D point contact solved by Pinocchio's ``constraintDynamics``. The
contact force it returns is the GRF. A flat-footed chain's ankle (its
actuated pivot) turns link 0 against the foot: its torque is a moment on the
free-flyer.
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
        self.actuated_pivot = chain.ankle is not None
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
        self._q = pin.neutral(self.model)
        self._v = np.zeros(self.model.nv)

    def floating_state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The floating model's (q, v) for the standing state x, foot at the origin at rest.

        Link 0's orientation is the rotation by q0 about −y: the unit quaternion
        (x, y, z, w) = (0, −sin(q0/2), 0, cos(q0/2)).
        """
        n = self.n_links
        q, v = self._q, self._v
        half = 0.5 * float(x[0])
        q[4], q[6] = -np.sin(half), np.cos(half)
        q[7:] = x[1:n]
        v[4] = -x[n]
        v[6:] = x[n + 1 :]
        return q, v

    def solve(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint accelerations q̈ (n,) and GRF (F_T, F_N) with the foot held by the contact.

        ``u``: the joints' torques, the ankle's first on a flat-footed chain.
        """
        q, v = self.floating_state(x)
        tau = np.zeros(self.model.nv)
        if self.actuated_pivot:
            tau[3:6] = u[0] * SAGITTAL_AXIS
            tau[6:] = u[1:]
        else:
            tau[6:] = u
        acceleration = pin.constraintDynamics(
            self.model, self.data, q, v, tau, self.contacts, self.contact_datas, self.settings
        )
        pivot_acceleration = acceleration[3:6] @ SAGITTAL_AXIS
        force = self.data.lambda_c[[0, 2]].copy()
        return np.concatenate([[pivot_acceleration], acceleration[6:]]), force
