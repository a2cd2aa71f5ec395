"""Perturbations of a run: the plant differs from the controller's model, the sensors lie.

A :class:`Perturbation` changes what the controller does not know:

- the robot: per-link mass, inertia and centre-of-mass scaling of the plant's
  model (the controller keeps the nominal one);
- the ground: a friction coefficient lower (or higher) than the controller's;
- the actuators: a bandwidth other than the controller's model;
- the sensors: Gaussian noise on the measured state, and a measurement delay
  of whole control periods.

Compute latency (a command applied some time after its measurement) is a
property of the computer, not of the robot: it is
:func:`gaitstop.simulate`'s ``latency`` argument.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.model.standing_model import StandingModel
from gaitstop.numbers import is_real


def _scales(name: str, value, n_links: int) -> np.ndarray:
    scales = np.broadcast_to(np.asarray(value, dtype=float), (n_links,)).copy()
    if not np.all(np.isfinite(scales) & (scales > 0.0)):
        raise SettingError(name, value, "scales must be finite and > 0 (one, or one per link)")
    return scales


@dataclass(frozen=True)
class Perturbation:
    """How the plant and the sensors differ from the controller's model.

    Attributes
    ----------
    mass_scale, inertia_scale, com_scale : float or tuple of float
        Factors on each link's mass, rotational inertia about its centre of
        mass, and centre-of-mass position in the link's frame (one for all
        links, or one per link from the foot up).
    friction_coefficient : float or None
        μ of the plant's ground (None: the model's).
    friction_error : float
        How much lower the plant's μ is than the model's (a relative error, the same on
        every robot: 0.05 makes RABBIT's 0.3 a 0.25 and a 0.6 a 0.55); not with
        ``friction_coefficient``.
    actuator_bandwidth : float or None
        a of the plant's actuators ``a/(s + a)`` (None: the controller's).
    sensor_noise : float
        Standard deviation of the zero-mean Gaussian noise added to every
        component of the measured state (rad, rad/s).
    measurement_delay : int
        Control periods by which the measurement lags the plant.
    seed : int
        Seed of the noise.
    """

    mass_scale: float | tuple = 1.0
    inertia_scale: float | tuple = 1.0
    com_scale: float | tuple = 1.0
    friction_coefficient: float | None = None
    friction_error: float = 0.0
    actuator_bandwidth: float | None = None
    sensor_noise: float = 0.0
    measurement_delay: int = 0
    seed: int = 0

    def __post_init__(self):
        for name in ("mass_scale", "inertia_scale", "com_scale"):
            scale = getattr(self, name)
            many = isinstance(scale, (tuple, list, np.ndarray))
            values = tuple(np.ravel(scale)) if many else (scale,)
            if not all(is_real(value) and np.isfinite(value) and value > 0 for value in values):
                raise SettingError(name, scale, "a positive finite number, or one per link")
        for name in ("friction_coefficient", "actuator_bandwidth", "sensor_noise"):
            value = getattr(self, name)
            if value is not None and not is_real(value):
                raise SettingError(name, value, "a number")
        if not (is_real(self.friction_error) and np.isfinite(self.friction_error)):
            raise SettingError("friction_error", self.friction_error, "a finite number")
        if self.friction_error != 0.0 and self.friction_coefficient is not None:
            raise SettingError(
                "friction_error", self.friction_error, "either it or friction_coefficient, not both"
            )
        for name in ("measurement_delay", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise SettingError(name, value, "a whole number")
        if not (np.isfinite(self.sensor_noise) and self.sensor_noise >= 0.0):
            raise SettingError("sensor_noise", self.sensor_noise, "must be finite and >= 0")
        if int(self.measurement_delay) != self.measurement_delay or self.measurement_delay < 0:
            raise SettingError(
                "measurement_delay", self.measurement_delay, "a whole number of periods >= 0"
            )
        if self.actuator_bandwidth is not None and not self.actuator_bandwidth > 0.0:
            raise SettingError(
                "actuator_bandwidth", self.actuator_bandwidth, "must be > 0 rad/s (inf: ideal)"
            )

    @property
    def changes_model(self) -> bool:
        """Whether the plant's robot or ground differ from the controller's model."""
        scales = (self.mass_scale, self.inertia_scale, self.com_scale)
        friction = self.friction_coefficient is not None or self.friction_error != 0.0
        return friction or any(bool(np.any(np.asarray(scale) != 1.0)) for scale in scales)

    def plant_model(self, biped: StandingModel) -> StandingModel:
        """The robot the plant simulates: ``biped`` scaled, on the perturbed ground.

        Returns ``biped`` itself when nothing about the robot or ground changes.

        Raises
        ------
        SettingError
            ``friction_error`` leaves the ground no friction (μ ≤ 0).
        """
        if not self.changes_model:
            return biped
        n = biped.n_links
        chain = biped.chain
        coms = chain.coms * _scales("com_scale", self.com_scale, n)[:, None]
        scaled = dataclasses.replace(
            chain,
            masses=chain.masses * _scales("mass_scale", self.mass_scale, n),
            inertias=chain.inertias * _scales("inertia_scale", self.inertia_scale, n),
            coms=coms,
        )
        cone = biped.friction_cone
        if self.friction_coefficient is not None:
            cone = FrictionCone(float(self.friction_coefficient), cone.f_max)
        if self.friction_error != 0.0:
            mu = cone.mu - float(self.friction_error)
            if not mu > 0.0:
                raise SettingError(
                    "friction_error",
                    self.friction_error,
                    f"at most the model's μ {cone.mu:g} (it leaves the ground μ {mu:g})",
                )
            cone = FrictionCone(mu, cone.f_max)
        return StandingModel(scaled, biped.gravity, cone)

    def plant_actuators(self, actuators: ActuatorModel) -> ActuatorModel:
        """The plant's actuators: the controller's model with the perturbed bandwidth."""
        if self.actuator_bandwidth is None:
            return actuators
        return ActuatorModel(float(self.actuator_bandwidth), actuators.torque_limits)

    def measure(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The measured state: ``x`` plus the sensor noise."""
        if self.sensor_noise == 0.0:
            return x
        return x + self.sensor_noise * rng.standard_normal(x.shape)
