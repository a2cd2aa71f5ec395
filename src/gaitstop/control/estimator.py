"""A state estimator for noisy measurements: an extended Kalman filter on the standing model.

The controller measures the whole state ``y = x + v`` with white noise of
standard deviation σ (``Perturbation.sensor_noise``). Between measurements
the state is predicted through the standing model over one control period
with the torques the actuators are estimated to apply,
``x⁻ = x̂ + T f(x̂, τ̂)`` with the velocity updated first (semi-implicit
Euler), and the covariance through its Jacobian ``F = I + T ∂f/∂x``
(Pinocchio's analytic ABA derivatives). The process noise is the model error
a controller is sized for, from physics: an angular acceleration error of
``uncertainty × g / ℓ`` on every joint over one period (ℓ the centre of
mass height), integrated into the angles; the same rule for every robot.
"""

from __future__ import annotations

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.time_scale import time_scale


class StateEstimator:
    """EKF of ``x = (q, q̇)`` from full-state measurements with noise σ.

    Parameters
    ----------
    biped : StandingModel
    period : float
        s between measurements.
    measurement_noise : float
        σ of the measurement noise (rad and rad/s), > 0.
    model_uncertainty : float
        Relative acceleration error of the model (the process noise).

    Attributes
    ----------
    estimate : numpy.ndarray
        x̂ after the last update.
    covariance : numpy.ndarray
        P, its error covariance.
    """

    def __init__(
        self,
        biped: StandingModel,
        period: float,
        measurement_noise: float,
        model_uncertainty: float = 0.1,
    ):
        if not (np.isfinite(measurement_noise) and measurement_noise > 0.0):
            raise SettingError("measurement_noise", measurement_noise, "must be finite and > 0")
        if not (np.isfinite(model_uncertainty) and model_uncertainty >= 0.0):
            raise SettingError("model_uncertainty", model_uncertainty, "must be finite and >= 0")
        self.biped, self.period = biped, float(period)
        n = biped.n_links
        size = 2 * n
        self.identity = np.eye(size)
        self.measurement_covariance = measurement_noise**2 * self.identity
        # g / ℓ = 1 / T_s²: the gravitational angular acceleration of the chain, rad/s².
        acceleration = model_uncertainty / time_scale(biped) ** 2
        T = self.period
        # An acceleration error a held over T: velocity error a T, angle error a T² / 2.
        block = acceleration**2 * np.array([[0.25 * T**4, 0.5 * T**3], [0.5 * T**3, T**2]])
        self.process_covariance = np.kron(block, np.eye(n)) + 1e-12 * np.eye(size)
        self.estimate = biped.equilibrium.copy()
        self.covariance = self.measurement_covariance.copy()

    def reset(self, measurement: np.ndarray) -> np.ndarray:
        """Start from the first measurement, with the measurement's covariance."""
        self.estimate = np.asarray(measurement, dtype=float).copy()
        self.covariance = self.measurement_covariance.copy()
        return self.estimate

    def predict(self, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(x⁻, P⁻)``: one period through the model with the actual torques ``torque``."""
        n, T = self.biped.n_links, self.period
        x = self.estimate
        rate = self.biped.dynamics(x, torque)
        predicted = x.copy()
        predicted[n:] = x[n:] + T * rate[n:]
        predicted[:n] = x[:n] + T * predicted[n:]
        jacobian = self.biped.dynamics_derivatives(x, torque).state
        F = self.identity + T * jacobian
        F[:n] += T * T * jacobian[n:]  # angles take the updated velocity
        return predicted, F @ self.covariance @ F.T + self.process_covariance

    def update(self, measurement: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """x̂ after one period with ``torque`` and the new ``measurement``."""
        predicted, covariance = self.predict(torque)
        innovation = covariance + self.measurement_covariance
        gain = np.linalg.solve(innovation, covariance).T
        self.estimate = predicted + gain @ (np.asarray(measurement, dtype=float) - predicted)
        rest = self.identity - gain
        # Joseph form: symmetric and positive definite in floating point.
        self.covariance = rest @ covariance @ rest.T + gain @ self.measurement_covariance @ gain.T
        return self.estimate
