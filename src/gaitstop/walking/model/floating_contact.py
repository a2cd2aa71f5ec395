"""The walker on a free-flyer, its feet as Pinocchio point contacts.

An independent route to the walker's contact forces: no pin at the stance
foot, but a 3-D point contact solved by Pinocchio's ``constraintDynamics``
(the single-support GRF) and ``impulseDynamics`` (the swing foot's impact).
The tests compare these with :meth:`Walker.grf` and :func:`impact_map`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gaitstop.walking.model.walker import PLANE, Walker
from gaitstop.walking.model.walker_models import build_walker_model


class FloatingWalker:
    """The walker on a free-flyer at the stance foot, with point contacts at the feet.

    Parameters
    ----------
    walker : Walker
    """

    def __init__(self, walker: Walker):
        self.walker = walker
        self.model = build_walker_model(walker.chain, walker.gravity, "free_flyer")
        self.settings = pin.ProximalSettings(1e-14, 0.0, 1)
        self._contacts = {
            frame: self._point_contact(frame) for frame in ("stance_foot", "swing_foot")
        }

    def _point_contact(self, frame: str):
        frame_id = self.model.getFrameId(frame)
        placement = self.model.frames[frame_id].placement
        contact = pin.RigidConstraintModel(
            pin.ContactType.CONTACT_3D,
            self.model,
            self.model.frames[frame_id].parentJoint,
            placement,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        models = pin.StdVec_RigidConstraintModel()
        models.append(contact)
        datas = pin.StdVec_RigidConstraintData()
        datas.append(contact.createData())
        data = self.model.createData()
        pin.initConstraintDynamics(self.model, data, models, datas)
        return models, datas, data

    def floating_state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The free-flyer (q, v) of the pinned state x, stance foot at rest at the origin.

        The stance body is turned by q[0] about the sagittal axis −y: the
        quaternion (x, y, z, w) = (0, −sin(q0/2), 0, cos(q0/2)).
        """
        n = self.walker.n_links
        half = 0.5 * float(x[0])
        q = np.concatenate([np.zeros(3), [0.0, -np.sin(half), 0.0, np.cos(half)], x[1:n]])
        v = np.zeros(self.model.nv)
        v[4] = -x[n]
        v[6:] = x[n + 1 :]
        return q, v

    def pinned_velocity(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`floating_state` for velocities: (q̇ (n,), stance-foot velocity (2,))."""
        rotation = pin.Quaternion(q[6], q[3], q[4], q[5]).matrix()
        return np.concatenate([[-v[4]], v[6:]]), (rotation @ v[:3])[PLANE]

    def stance_grf(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Single-support GRF (F_T, F_N) on the stance foot held by a point contact, N."""
        q, v = self.floating_state(x)
        models, datas, data = self._contacts["stance_foot"]
        tau = np.concatenate([np.zeros(6), u])
        pin.constraintDynamics(self.model, data, q, v, tau, models, datas, self.settings)
        return data.lambda_c[PLANE].copy()

    def swing_foot_impact(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pinocchio's impulse dynamics of a plastic swing-foot impact, stance foot free.

        Returns
        -------
        velocity : numpy.ndarray
            q̇⁺ (n,) in the pre-impact labelling.
        stance_foot_velocity : numpy.ndarray
            The old stance foot's velocity after the impact (2,), m/s.
        impulse : numpy.ndarray
            The impulse on the swing foot (F_T, F_N), N s.
        """
        q, v = self.floating_state(x)
        models, datas, data = self._contacts["swing_foot"]
        after = pin.impulseDynamics(self.model, data, q, v, models, datas, 0.0, self.settings)
        velocity, foot_velocity = self.pinned_velocity(q, after)
        return velocity, foot_velocity, data.impulse_c[PLANE].copy()
