"""Cone margins sized from the model's uncertainty, not fixed in newtons.

A controller predicts the GRF with its own model; the plant's differs. Two
numbers describe how far the prediction can be off:

- the **friction ratio** ``ρ = F_T / F_N``: on a friction face
  ``F_T − μ F_N = F_N (ρ − μ)``, so an error Δρ in the ratio is what moves the
  GRF across that face (a common scaling of F, as a uniform mass error gives,
  does not);
- the **normal force** F_N, relative to the weight ``m g``: what moves it
  across the lift-off face ``F_N ≥ 0`` and the cap ``F_N ≤ F_max``.

:func:`uncertainty_margins` samples states around x* (configuration within
±0.15 rad, velocities within ±0.5 rad/s) and torques around the holding
torques (±20 % of the torque scale: the limit, or m g ℓ if smaller), keeps
the samples whose nominal GRF is inside the cone, and evaluates the GRF again
on plants whose links' masses and inertias are each scaled by
``1 ± mass_uncertainty`` (random sign patterns).
The planned cone is then ``|F_T| ≤ μ_c F_N``, ``F_N ≥ ν m g``,
``F_N ≤ F_max − ν m g`` with

    μ_c = μ − friction_uncertainty − q(|Δρ|),   ν = q(|ΔF_N| / (m g)),

q the ``quantile`` of the samples. The ground's friction is itself uncertain
(``friction_uncertainty``: the sweeps' μ 0.25 under a controller told 0.3 is
0.05).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import SettingError
from gaitstop.model.perturbation import Perturbation
from gaitstop.model.standing_model import StandingModel

CONFIGURATION_SPREAD = 0.15
VELOCITY_SPREAD = 0.5
TORQUE_SPREAD = 0.2


@dataclass(frozen=True)
class ConeMargins:
    """The cone a controller plans with, and how it was sized.

    Attributes
    ----------
    friction_coefficient : float
        μ_c, the tightened coefficient.
    normal_floor : float
        ν m g, N: the least normal force planned (and the distance kept below F_max).
    ratio_error, normal_error : float
        q(|Δρ|) and ν from the samples.
    samples : int
        Sampled (state, torque, plant) triples.
    pressure_error : float
        On a flat foot, q(|Δp|) of the centre of pressure (m): the planned
        support is the footprint shortened by it at the heel and the toe.
    """

    friction_coefficient: float
    normal_floor: float
    ratio_error: float
    normal_error: float
    samples: int
    pressure_error: float = 0.0

    def inequalities(self, cone: FrictionCone) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` of the tightened cone as ``G F ≤ h`` (same rows as ``cone``'s)."""
        mu = self.friction_coefficient
        rows = [[0.0, -1.0], [1.0, -mu], [-1.0, -mu]]
        bounds = [-self.normal_floor, 0.0, 0.0]
        if np.isfinite(cone.f_max):
            rows.append([0.0, 1.0])
            bounds.append(cone.f_max - self.normal_floor)
        return np.array(rows), np.array(bounds)

    def contact_inequalities(self, biped: StandingModel) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` on the contact wrench (:meth:`StandingModel.contact_wrench`), tightened.

        A point foot: :meth:`inequalities`. A flat foot: the tightened cone on
        the ground force, and the centre of pressure kept ``pressure_error``
        inside the heel and the toe.
        """
        cone = self.inequalities(biped.friction_cone)
        if not biped.is_flat_footed:
            return cone
        foot = biped.foot
        support = dataclasses.replace(
            foot,
            heel=max(foot.heel - self.pressure_error, 0.0),
            toe=max(foot.toe - self.pressure_error, 0.0),
        )
        return support.wrench_inequalities(cone, biped.gravity)


def _check_fraction(name: str, value: float, upper: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and 0.0 <= value < upper):
        raise SettingError(name, value, f"must be in [0, {upper})")
    return value


def uncertainty_margins(
    biped: StandingModel,
    mass_uncertainty: float = 0.1,
    friction_uncertainty: float = 0.05,
    quantile: float = 0.95,
    samples: int = 200,
    seed: int = 0,
) -> ConeMargins:
    """Size the planned cone from the model's uncertainty (see the module docstring).

    Parameters
    ----------
    biped : StandingModel
    mass_uncertainty : float
        Relative error of every link's mass and inertia (0.1: ±10 %).
    friction_uncertainty : float
        Absolute error of μ.
    quantile : float
        Of the sampled errors, in (0, 1].
    samples : int
        States sampled (each against 8 perturbed plants).
    seed : int

    Raises
    ------
    SettingError
        A negative uncertainty, a quantile outside (0, 1], or a friction
        uncertainty that leaves no cone.
    """
    mass_uncertainty = _check_fraction("mass_uncertainty", mass_uncertainty, 1.0)
    mu = biped.friction_cone.mu
    friction_uncertainty = _check_fraction("friction_uncertainty", friction_uncertainty, mu)
    if not 0.0 < quantile <= 1.0:
        raise SettingError("quantile", quantile, "must be in (0, 1]")
    if mass_uncertainty == 0.0:
        return ConeMargins(mu - friction_uncertainty, 0.0, 0.0, 0.0, 0)
    rng = np.random.default_rng(seed)
    n = biped.n_links
    plants = []
    for _ in range(8):
        signs = rng.choice([-1.0, 1.0], size=(2, n))
        scales = 1.0 + mass_uncertainty * signs
        plants.append(
            Perturbation(mass_scale=tuple(scales[0]), inertia_scale=tuple(scales[1])).plant_model(
                biped
            )
        )
    weight = biped.total_mass * biped.gravity
    x_star, u_star = biped.equilibrium, biped.equilibrium_input
    torque_scale = biped.torque_scale
    ratio_errors, normal_errors, pressure_errors = [], [], []
    for _ in range(samples):
        x = x_star.copy()
        x[:n] += rng.uniform(-CONFIGURATION_SPREAD, CONFIGURATION_SPREAD, n)
        x[n:] = rng.uniform(-VELOCITY_SPREAD, VELOCITY_SPREAD, n)
        torque = u_star + TORQUE_SPREAD * torque_scale * rng.uniform(-1.0, 1.0, biped.n_inputs)
        force = biped.grf(x, torque)
        if not biped.friction_cone.contains(force) or force[1] <= 0.0:
            continue
        for plant in plants:
            other = plant.grf(x, torque)
            if other[1] > 0.0:
                ratio_errors.append(abs(other[0] / other[1] - force[0] / force[1]))
            if biped.is_flat_footed:  # the ankle's torque is torque[0]
                foot, g = biped.foot, biped.gravity
                pressure_errors.append(
                    abs(
                        foot.centre_of_pressure(other, torque[0], g)
                        - foot.centre_of_pressure(force, torque[0], g)
                    )
                )
            normal_errors.append(abs(other[1] - force[1]) / weight)
    if not normal_errors:
        return ConeMargins(mu - friction_uncertainty, 0.0, 0.0, 0.0, 0)
    ratio_error = float(np.quantile(ratio_errors, quantile)) if ratio_errors else 0.0
    normal_error = float(np.quantile(normal_errors, quantile))
    coefficient = mu - friction_uncertainty - ratio_error
    if coefficient <= 0.0:
        raise SettingError(
            "friction_uncertainty",
            friction_uncertainty,
            f"with the model's ratio error {ratio_error:.3g} it leaves no cone of μ = {mu}",
        )
    pressure_errors = [error for error in pressure_errors if np.isfinite(error)]
    pressure_error = float(np.quantile(pressure_errors, quantile)) if pressure_errors else 0.0
    return ConeMargins(
        coefficient,
        normal_error * weight,
        ratio_error,
        normal_error,
        len(normal_errors),
        pressure_error,
    )
