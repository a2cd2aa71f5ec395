"""The GRF controller K_G: a proxsuite QP per control step (thesis §5.2.2-5.3).

    minimise   ½ ‖u − u_B‖²
    subject to the predicted GRF inside the friction pyramid with a margin,
               F_N ≤ F_max, |u| ≤ u_max,
               V̇ ≤ β V                      (eq. 111 as a bound on V's growth)

The GRF at the next control instant is affine in the command: with
first-order actuators the torque moves a fraction ``ρ = 1 − e^{−aT}`` of the
way to the command, ``τ⁺ = τ̂ + ρ (u − τ̂)``, and ``F⁺ = A(x⁺) τ⁺ + b(x⁺)`` at
the predicted state x⁺ (notes §3, 5). Keeping F⁺ inside the tightened cone
whenever F is near its boundary makes the closed-loop vector field point
into S there (Nagumo, eq. 79). With ideal actuators the GRF at the current
instant is constrained too. The workspace is created once and updated every
step; an empty feasible set is detected exactly beforehand
(:func:`gaitstop.contact.admissible_set.polytope`), since proxsuite spends its
iteration limit on infeasible problems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite

from gaitstop.contact.admissible_set import polytope
from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel

INFINITY = 1e20


@dataclass(frozen=True)
class ConePrediction:
    """The affine map from command to next-instant GRF: ``F⁺ = M u + c``."""

    M: np.ndarray
    c: np.ndarray
    now_matrix: np.ndarray | None
    now_offset: np.ndarray | None

    def satisfies(self, command: np.ndarray, G: np.ndarray, h: np.ndarray) -> bool:
        """Whether the predicted GRF(s) under ``command`` satisfy ``G F ≤ h``."""
        inside = bool(np.all(G @ (self.M @ command + self.c) <= h))
        if self.now_matrix is not None:
            inside = inside and bool(np.all(G @ (self.now_matrix @ command + self.now_offset) <= h))
        return inside


def predict_grf(
    biped: StandingModel, actuators: ActuatorModel, x: np.ndarray, torque: np.ndarray, period: float
) -> ConePrediction:
    """Affine prediction of the contact wrench one period ahead (and now, for ideal actuators).

    The wrench is the GRF, and on a flat foot the ankle's torque after it
    (:meth:`~gaitstop.model.standing_model.StandingModel.contact_wrench`).
    """
    blend = actuators.blend(period)
    x_next = x + period * biped.dynamics(x, torque)
    A, b = biped.wrench_affine(x_next)
    prediction_c = A @ ((1.0 - blend) * torque) + b
    if actuators.ideal:
        now_A, now_b = biped.wrench_affine(x)
        return ConePrediction(blend * A, prediction_c, now_A, now_b)
    return ConePrediction(blend * A, prediction_c, None, None)


def tightened_cone(cone: FrictionCone, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """``(G, h)`` of the cone with every face moved inwards by ``margin`` N."""
    G, h = cone.inequalities()
    return G, h - margin * np.linalg.norm(G, axis=1)


@dataclass(frozen=True)
class GRFSolution:
    """K_G's command, or None when the QP is infeasible."""

    torque: np.ndarray | None
    predicted_grf: np.ndarray | None
    status: str


class GRFController:
    """K_G with a reusable proxsuite workspace.

    Parameters
    ----------
    biped : StandingModel
    actuators : ActuatorModel
    period : float
        Control period, s.
    margin : float
        Distance (N) by which the predicted GRF must stay inside each face.
    """

    def __init__(
        self, biped: StandingModel, actuators: ActuatorModel, period: float, margin: float
    ):
        self.biped, self.actuators, self.period, self.margin = biped, actuators, period, margin
        self.blend = actuators.blend(period)
        self.G, self.h = tightened_cone(biped.friction_cone, margin)
        m = biped.n_inputs
        faces = self.G.shape[0] * (2 if actuators.ideal else 1)
        self.n_rows = faces + 1 + m
        self.identity = np.eye(m)
        self.limits = biped.torque_limits
        self.reset()

    def reset(self) -> None:
        """A fresh QP workspace: no warm start or proximal state from an earlier run."""
        self.qp = proxsuite.proxqp.dense.QP(self.identity.shape[0], 0, self.n_rows)
        self.qp.settings.eps_abs = 1e-9
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.max_iter = 200
        self.initialised = False

    def rows(self, prediction: ConePrediction, torque, lyapunov_rate, lyapunov, growth):
        """``(C, upper)`` of every inequality ``C u ≤ upper`` of the QP."""
        blend = self.blend
        offset, gain = lyapunov_rate
        rows = [self.G @ prediction.M]
        upper = [self.h - self.G @ prediction.c]
        if prediction.now_matrix is not None:
            rows.append(self.G @ prediction.now_matrix)
            upper.append(self.h - self.G @ prediction.now_offset)
        rows.append((blend * gain)[None])
        upper.append([growth * lyapunov - offset - gain @ ((1.0 - blend) * torque)])
        return np.vstack(rows), np.concatenate(upper)

    def solve(
        self,
        prediction: ConePrediction,
        torque: np.ndarray,
        balancing_torque: np.ndarray,
        lyapunov_rate: tuple[float, np.ndarray],
        lyapunov: float,
        growth: float,
    ) -> GRFSolution:
        """The admissible command closest to K_B's, with V̇ ≤ growth · V.

        Parameters
        ----------
        prediction : ConePrediction
            The GRF's affine dependence on the command (:func:`predict_grf`).
        torque : numpy.ndarray
            Estimated actual torque τ̂.
        balancing_torque : numpy.ndarray
            u_B.
        lyapunov_rate : tuple
            ``(a, b)`` with ``V̇ = a + b·τ``.
        lyapunov : float
            V now.
        growth : float
            β, the allowed rate of growth of V (negative: a required decay).
        """
        cone_rows, cone_upper = self.rows(prediction, torque, lyapunov_rate, lyapunov, growth)
        C = np.vstack([cone_rows, self.identity])
        finite = np.where(np.isfinite(self.limits), self.limits, INFINITY)
        upper = np.minimum(np.concatenate([cone_upper, finite]), INFINITY)
        lower = np.concatenate([-INFINITY * np.ones(cone_rows.shape[0]), -finite])
        if polytope(np.vstack([C, -self.identity]), np.concatenate([upper, finite])).is_empty:
            return GRFSolution(None, None, "infeasible")
        H, g = self.identity, -balancing_torque
        if self.initialised:
            self.qp.update(H, g, None, None, C, lower, upper)
        else:
            self.qp.init(H, g, None, None, C, lower, upper)
            self.initialised = True
        self.qp.solve()
        status = self.qp.results.info.status
        if status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            return GRFSolution(None, None, str(status).rsplit(".", 1)[-1])
        u = self.qp.results.x.copy()
        if np.any(C @ u > upper + 1e-6) or np.any(C @ u < lower - 1e-6):
            return GRFSolution(None, None, "inaccurate")
        return GRFSolution(u, prediction.M @ u + prediction.c, "solved")
