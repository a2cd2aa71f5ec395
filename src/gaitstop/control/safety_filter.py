"""The safety filter: K_G's QP as the last step of every command.

    minimise   ½ ‖u − u_p‖² + w s
    subject to G (M u + c) − s ‖G_j‖ ≤ h,   s ≥ 0,   |u| ≤ u_max

with ``F⁺ = M u + c`` the GRF predicted at the next control instant through
the actuator lag (:func:`~gaitstop.control.grf_qp.predict_grf`) and
``(G, h)`` the tightened cone. The slack s, priced linearly (an exact
penalty: s = 0 whenever the cone can be met and w exceeds the multipliers),
keeps the QP feasible: when no command can keep F⁺ inside, the filter
returns the command that leaves it least. A command that already keeps F⁺
inside is the QP's solution and is returned as it is without solving.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite

from gaitstop.control.grf_qp import INFINITY, predict_grf
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel

SLACK_PRICE = 1e4
"""w, per newton of slack (far above the multipliers of ½‖u − u_p‖² at N m scale)."""
SLACK_CURVATURE = 1e-8
"""Keeps the QP's Hessian definite in the slack."""


@dataclass(frozen=True)
class FilteredCommand:
    """The filter's output.

    Attributes
    ----------
    command : numpy.ndarray
    changed : bool
        Whether the planner's command was modified.
    slack : float
        N by which the predicted GRF leaves the tightened cone (0 when it can be kept).
    status : str
        "inside", "solved", or proxsuite's status when it failed (then the
        planner's command clipped to the limits is returned).
    """

    command: np.ndarray
    changed: bool
    slack: float
    status: str


class SafetyFilter:
    """The closest command to the planner's that keeps the next GRF in a tightened cone.

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
    period : float
        Control period, s.
    cone : tuple of numpy.ndarray
        ``(G, h)`` of the tightened cone.
    """

    def __init__(
        self,
        biped: StandingModel,
        actuators: ActuatorModel,
        period: float,
        cone: tuple[np.ndarray, np.ndarray],
    ):
        self.biped, self.actuators, self.period = biped, actuators, period
        self.G, self.h = cone
        m = biped.n_inputs
        self.m = m
        self.faces = self.G.shape[0] * (2 if actuators.ideal else 1)
        self.reset()
        self.H = np.diag(np.r_[np.ones(m), SLACK_CURVATURE])
        limits = np.where(np.isfinite(actuators.torque_limits), actuators.torque_limits, INFINITY)
        self.limits = limits
        self.norms = np.linalg.norm(self.G, axis=1)
        # the QP's rows [G M, −‖G_j‖ s; slack ≥ 0; |u| ≤ u_max]: all but G M made here once
        faces = self.faces
        self._constraints = np.zeros((faces + 1 + m, m + 1))
        self._constraints[:faces, m] = -np.tile(self.norms, faces // self.G.shape[0])
        self._constraints[faces, m] = 1.0
        self._constraints[faces + 1 :, :m] = np.eye(m)
        self._lower = np.concatenate([np.full(faces, -INFINITY), [0.0], -limits])
        self._upper = np.concatenate([np.zeros(faces), [INFINITY], limits])

    def reset(self) -> None:
        """A fresh QP workspace: no warm start or proximal state from an earlier run."""
        self.qp = proxsuite.proxqp.dense.QP(self.m + 1, 0, self.faces + 1 + self.m)
        self.qp.settings.eps_abs = 1e-9
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.max_iter = 200
        self.initialised = False

    def filter(self, x: np.ndarray, torque: np.ndarray, command: np.ndarray) -> FilteredCommand:
        """Filter the planner's ``command`` at state ``x``, estimated actual torques ``torque``."""
        command = self.actuators.saturate(command)
        prediction = predict_grf(self.biped, self.actuators, x, torque, self.period)
        rows, upper = self.G @ prediction.M, self.h - self.G @ prediction.c
        if prediction.now_matrix is not None:
            rows = np.vstack([rows, self.G @ prediction.now_matrix])
            upper = np.concatenate([upper, self.h - self.G @ prediction.now_offset])
        if np.all(rows @ command <= upper):
            return FilteredCommand(command, False, 0.0, "inside")
        m, faces = self.m, self.faces
        C, lower, upper_all = self._constraints, self._lower, self._upper
        C[:faces, :m] = rows
        upper_all[:faces] = upper
        g = np.r_[-command, SLACK_PRICE]
        if self.initialised:
            self.qp.update(self.H, g, None, None, C, lower, upper_all)
        else:
            self.qp.init(self.H, g, None, None, C, lower, upper_all)
            self.initialised = True
        self.qp.solve()
        status = self.qp.results.info.status
        if status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            return FilteredCommand(command, False, np.nan, str(status).rsplit(".", 1)[-1])
        solution = self.qp.results.x
        filtered = np.clip(solution[:m], -self.limits, self.limits)
        return FilteredCommand(filtered, True, max(float(solution[m]), 0.0), "solved")
