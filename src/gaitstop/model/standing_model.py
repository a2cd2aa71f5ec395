"""The standing model: an n-link chain pivoting on the stance foot (thesis §3.2).

``x = (q, q̇)`` with ``q0`` the absolute angle of link 0 from the horizontal
and ``q1..q_{n-1}`` relative joint angles. On a point foot the pivot is
unactuated: ``u`` are the n−1 joint torques, ``B = [0; I]``. On a flat foot
the chain pivots on the ankle, which is actuated: ``u = (τ_ankle, τ_1, …)``,
``B = I``, the ankle's torque bounded by the centre of pressure
(:class:`~gaitstop.contact.foot_support.FootSupport`). Pinocchio supplies the
rigid-body algorithms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitstop.contact.foot_support import FootSupport
from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import SettingError, StateError
from gaitstop.model.planar_chain import PlanarChain, build_fixed_base_model

PLANE = slice(0, 3, 2)
"""Rows of a 3-D vector that hold the plane coordinates (horizontal x, vertical z)."""


def state_error(x: np.ndarray, x_star: np.ndarray) -> np.ndarray:
    """``x − x*`` with every angle difference wrapped into [−π, π) (states along the last axis).

    The joints are revolute: q and q + 2π are the same posture.
    """
    n = x_star.shape[-1] // 2
    error = np.asarray(x, dtype=float) - x_star
    error[..., :n] = (error[..., :n] + np.pi) % (2.0 * np.pi) - np.pi
    return error


@dataclass(frozen=True)
class DynamicsDerivatives:
    """Jacobians of ``ẋ = f(x, u)``: ``state`` (2n × 2n) and ``input`` (2n × m)."""

    state: np.ndarray
    input: np.ndarray


def _numbers(values, name: str) -> np.ndarray:
    """``values`` as a float array: numbers only (a string of them is refused, not parsed)."""
    if isinstance(values, (str, bytes)):
        raise StateError(name, f"expected numbers, got the text {values[:40]!r}")
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError) as error:
        raise StateError(name, f"expected numbers ({error})") from None


def require_model(biped, name: str = "biped") -> StandingModel:
    """Return ``biped`` if it is a :class:`StandingModel`, else raise :class:`SettingError`.

    A robot's name or a path is not a model: the message says how to load one.
    """
    if not isinstance(biped, StandingModel):
        raise SettingError(
            name,
            biped if isinstance(biped, str) else type(biped).__name__,
            "a StandingModel; load one with gaitstop.load_biped()",
        )
    return biped


class StandingModel:
    """A biped in double support, as a planar chain on Pinocchio (point or flat feet).

    Parameters
    ----------
    chain : PlanarChain
        The chain's parameters.
    gravity : float
        Magnitude of gravity, m/s².
    friction_cone : FrictionCone
        The contact's friction pyramid and normal-force bound.

    Attributes
    ----------
    chain : PlanarChain
    pin_model : pinocchio.Model
        Fixed-base model, joint 1 the foot pivot (the ankle on a flat foot).
    n_links : int
    n_inputs : int
        m, the actuated joints: n − 1 on a point foot, n on a flat foot.
    foot : FootSupport
        What the chain stands on (a point foot: zero extent).
    actuated : slice
        The joints u drives, as a slice of the n joints (1: on a point foot).
    total_mass : float
    gravity : float
    friction_cone : FrictionCone
    torque_limits : numpy.ndarray
        Shape (m,), N m (the ankle's first on a flat foot).
    equilibrium : numpy.ndarray
        The upright equilibrium x* (relative joints at zero, CoM above the foot).
    equilibrium_input : numpy.ndarray
        The torques u* holding x* (gravity compensation; zero when every
        link's centre of mass lies on its axis).
    cache : dict
        Objects built from this model and kept with it, so that they live and
        die with it (the recoverability oracles of :func:`gaitstop.oracle.oracle_for`).
    """

    def __init__(self, chain: PlanarChain, gravity: float, friction_cone: FrictionCone):
        self.chain = chain
        self.gravity = float(gravity)
        self.friction_cone = friction_cone
        self.pin_model = build_fixed_base_model(chain, self.gravity)
        self._data = self.pin_model.createData()
        self.cache: dict = {}
        self.n_links = chain.n_links
        self.foot = chain.foot if chain.foot is not None else FootSupport()
        self.actuated = slice(0 if chain.ankle is not None else 1, self.n_links)
        self.n_inputs = self.n_links - self.actuated.start
        self.total_mass = float(np.sum(chain.masses))
        self.torque_limits = self.pin_model.effortLimit[self.actuated].copy()
        self._tau = np.zeros(self.n_links)
        self._zero_torque = np.zeros(self.n_links)
        self._state_jacobian_template = np.zeros((2 * self.n_links, 2 * self.n_links))
        self._state_jacobian_template[: self.n_links, self.n_links :] = np.eye(self.n_links)
        self._gravity_vector = self.pin_model.gravity.linear.copy()[PLANE]
        self.equilibrium = self._upright_equilibrium()
        self.equilibrium_input = pin.computeGeneralizedGravity(
            self.pin_model, self._data, self.equilibrium[: self.n_links]
        )[self.actuated].copy()

    def __getstate__(self) -> dict:
        """The model without its cache (a copy sent to a worker builds its own)."""
        return {**self.__dict__, "cache": {}}

    @property
    def name(self) -> str:
        """The robot's name."""
        return self.chain.name

    @property
    def reduction(self):
        """What the URDF reduction kept, locked and merged (a ``ReductionReport``, or None)."""
        return self.chain.reduction

    @property
    def position_limits(self) -> np.ndarray:
        """Bounds of the actuated joints' angles q1..q_{n−1}, shape (n−1, 2), rad (±inf: none)."""
        if self.chain.position_limits is None:
            return np.tile([-np.inf, np.inf], (self.n_links - 1, 1))
        return self.chain.position_limits

    @property
    def velocity_limits(self) -> np.ndarray:
        """Bounds of the joint speeds q̇1 … q̇_{n−1} in absolute value, (n−1,), rad/s (inf: none)."""
        if self.chain.velocity_limits is None:
            return np.full(self.n_links - 1, np.inf)
        return self.chain.velocity_limits

    @property
    def com_height(self) -> float:
        """ℓ, the centre of mass height above the foot at the upright equilibrium x*, m."""
        return float(self.com(self.equilibrium[: self.n_links])[1])

    @property
    def torque_scale(self) -> np.ndarray:
        """Per actuated joint, the smaller of its torque limit and the weight torque m g ℓ.

        ℓ is the centre of mass height at x*. The scale torques are measured
        in where a number is needed (the planner's command cost, the torques
        sampled for the cone margins): a URDF's limit when it is a real one,
        m g ℓ when the limit is absent or a placeholder far beyond anything
        the robot can use (example-robot-data's Bolt and Solo give 1000 N m
        for a 1-2 kg robot).
        """
        return np.minimum(self.torque_limits, self.total_mass * self.gravity * self.com_height)

    @property
    def default_initial_torque(self) -> np.ndarray:
        """The actuators' torques at the start of a run unless given: u* when it matters.

        The holding torques u* when they exceed 1e-9 of the chain's weight
        torque m g ℓ (ℓ the centre of mass height at x*), else zero: a robot
        whose links' centres of mass are off their axes (Solo12, Bolt) starts
        held, and one whose u* is rounding noise starts from exactly zero.
        """
        scale = self.total_mass * self.gravity * self.com_height
        if np.max(np.abs(self.equilibrium_input), initial=0.0) > 1e-9 * scale:
            return self.equilibrium_input.copy()
        return np.zeros(self.n_inputs)

    def _upright_equilibrium(self) -> np.ndarray:
        q = np.zeros(self.n_links)
        com_in_link0 = self.com(q)
        q[0] = np.pi / 2 - np.arctan2(com_in_link0[1], com_in_link0[0])
        return np.concatenate([q, np.zeros(self.n_links)])

    def check_state(self, x: np.ndarray, name: str = "x") -> np.ndarray:
        """Return ``x`` as a float array of shape (2n,), or raise :class:`StateError`."""
        x = _numbers(x, name)
        if x.shape != (2 * self.n_links,):
            raise StateError(name, f"expected shape ({2 * self.n_links},), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise StateError(
                name, f"non-finite entries at {np.flatnonzero(~np.isfinite(x)).tolist()}"
            )
        return x

    def turns(self, x0: np.ndarray) -> np.ndarray:
        """Whole turns that bring the angles of x0 within π of the equilibrium's.

        The joints are revolute, so q and q + 2π are the same posture. A
        controller adds these (multiples of 2π on the angles, zero on the
        velocities) to every state of a run it measures, so it compares with
        x* as if the run had started near it, while the state stays
        continuous (a wrap at every sample would make the state jump when a
        joint passes half a turn).
        """
        n = self.n_links
        offset = np.zeros(2 * n)
        whole = np.round((np.asarray(x0[:n], dtype=float) - self.equilibrium[:n]) / (2.0 * np.pi))
        offset[:n] = -2.0 * np.pi * whole
        return offset

    def check_input(self, u: np.ndarray, name: str = "u") -> np.ndarray:
        """Return ``u`` as a float array of shape (m,), or raise :class:`StateError`."""
        u = _numbers(u, name)
        if u.shape != (self.n_inputs,):
            raise StateError(name, f"expected shape ({self.n_inputs},), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise StateError(name, "non-finite entries")
        return u

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix D(q) (eq. 4), from Pinocchio's CRBA, symmetric (n × n)."""
        upper = pin.crba(self.pin_model, self._data, q)
        return np.triu(upper) + np.triu(upper, 1).T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity terms H(q, q̇) + G(q) (eq. 4)."""
        return pin.nonLinearEffects(self.pin_model, self._data, q, v).copy()

    def dynamics(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State derivative ẋ = f(x) + g(x) u (eq. 5)."""
        n = self.n_links
        try:
            tau = self._tau
            tau[self.actuated] = u
            acceleration = pin.aba(self.pin_model, self._data, x[:n], x[n:], tau)
        except Exception:
            self._refuse(x, u)
            raise
        return np.concatenate((x[n:], acceleration))

    def _refuse(self, x, u=None) -> None:
        """Raise the typed error naming a bad ``x`` or ``u`` (a kernel failed on them)."""
        self.check_state(x)
        if u is not None:
            self.check_input(u)

    def dynamics_derivatives(self, x: np.ndarray, u: np.ndarray) -> DynamicsDerivatives:
        """∂ẋ/∂x and ∂ẋ/∂u from Pinocchio's analytic ABA derivatives."""
        n = self.n_links
        tau = self._tau
        tau[self.actuated] = u
        ddq_dq, ddq_dv, ddq_dtau = pin.computeABADerivatives(
            self.pin_model, self._data, x[:n], x[n:], tau
        )
        state = self._state_jacobian_template.copy()
        state[n:, :n] = ddq_dq
        state[n:, n:] = ddq_dv
        control = np.zeros((2 * n, self.n_inputs))
        control[n:] = ddq_dtau[:, self.actuated]
        return DynamicsDerivatives(state=state, input=control)

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass in plane coordinates (horizontal, vertical) relative to the foot."""
        return pin.centerOfMass(self.pin_model, self._data, q)[PLANE]

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂c/∂q of the centre of mass in plane coordinates, shape (2, n)."""
        return pin.jacobianCenterOfMass(self.pin_model, self._data, q)[PLANE].copy()

    def grf(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Ground reaction force (F_T, F_N) = m (c̈ − g) (eq. 26), from the momentum rate."""
        n = self.n_links
        try:
            q, v = x[:n], x[n:]
            tau = self._tau
            tau[self.actuated] = u
            a = pin.aba(self.pin_model, self._data, q, v, tau)
        except Exception:  # name the bad argument (the good path pays nothing for the check)
            self._refuse(x, u)
            raise
        pin.centerOfMass(self.pin_model, self._data, q, v, a)
        return self.total_mass * (self._data.acom[0][PLANE] - self._gravity_vector)

    def grf_affine(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with (F_T, F_N) = A u + b at state x (notes §3).

        Returns
        -------
        A : numpy.ndarray
            Shape (2, m): ``m J_c D⁻¹ B``.
        b : numpy.ndarray
            Shape (2,): the GRF with zero torque.
        """
        n = self.n_links
        try:
            q, v = x[:n], x[n:]
            a = pin.aba(self.pin_model, self._data, q, v, self._zero_torque)
        except Exception:
            self._refuse(x)
            raise
        pin.centerOfMass(self.pin_model, self._data, q, v, a)
        b = self.total_mass * (self._data.acom[0][PLANE] - self._gravity_vector)
        jacobian = pin.jacobianCenterOfMass(self.pin_model, self._data, q)[PLANE]
        inverse = pin.computeMinverse(self.pin_model, self._data, q)
        return self.total_mass * (jacobian @ inverse[:, self.actuated]), b

    def joint_heights(self, q: np.ndarray) -> np.ndarray:
        """Height of every joint above the ground, m; the pivot's is 0 (a flat foot's ankle: d)."""
        pin.forwardKinematics(self.pin_model, self._data, q)
        heights = np.array([placement.translation[2] for placement in self._data.oMi[1:]])
        return heights + self.foot.ankle_height

    @property
    def is_flat_footed(self) -> bool:
        """Whether the chain stands on a flat foot, pivoting on its actuated ankle."""
        return self.chain.ankle is not None

    def wrench_affine(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with the contact wrench ``w = A u + b`` at x (:meth:`grf_affine`, and
        on a flat foot the ankle's torque u[0] as a last row)."""
        A, b = self.grf_affine(x)
        if not self.is_flat_footed:
            return A, b
        return np.vstack([A, np.eye(1, self.n_inputs)]), np.r_[b, 0.0]

    def contact_wrench(self, grf: np.ndarray, u: np.ndarray) -> np.ndarray:
        """w, what the contact must carry: (F_T, F_N), and on a flat foot τ_ankle = u[0] after."""
        if not self.is_flat_footed:
            return np.asarray(grf, dtype=float)
        return np.array([grf[0], grf[1], u[0]], dtype=float)

    def contact_inequalities(
        self, cone: FrictionCone | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` with the contact kept as ``G w ≤ h`` on w of :meth:`contact_wrench`.

        A point foot: the friction cone. A flat foot: the sagittal contact
        wrench cone (:meth:`FootSupport.wrench_inequalities`), the friction
        rows first, then the pressure at the toe and at the heel.
        """
        cone = cone or self.friction_cone
        if not self.is_flat_footed:
            return cone.inequalities()
        return self.foot.wrench_inequalities(cone, self.gravity)

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy, J."""
        n = self.n_links
        kinetic = pin.computeKineticEnergy(self.pin_model, self._data, x[:n], x[n:])
        potential = pin.computePotentialEnergy(self.pin_model, self._data, x[:n])
        return float(kinetic + potential)

    def summary(self) -> str:
        """A short human-readable description of the model."""
        x_star = self.equilibrium
        force = self.grf(x_star, self.equilibrium_input)
        lines = [
            f"{self.name}: {self.n_links}-link standing chain, total mass {self.total_mass:.4g} kg,"
            f" g = {self.gravity} m/s²",
            "links (foot up): "
            + ", ".join(
                f"{name} {mass:.4g} kg"
                for name, mass in zip(self.chain.link_names, self.chain.masses)
            ),
            f"friction: mu = {self.friction_cone.mu}, F_max = {self.friction_cone.f_max} N;"
            f" torque limits {self.torque_limits.tolist()} N m",
            "upright equilibrium q* = " + np.array2string(x_star[: self.n_links], precision=4),
            "joint limits (chain angles) "
            + ", ".join(
                f"q{k + 1} [{low:.3g}, {high:.3g}] rad |q̇| ≤ {speed:.3g} rad/s"
                for k, ((low, high), speed) in enumerate(
                    zip(self.position_limits, self.velocity_limits)
                )
            ),
            "holding torques u* = " + np.array2string(self.equilibrium_input, precision=4) + " N m",
            f"equilibrium GRF (F_T, F_N) = ({force[0]:.4g}, {force[1]:.4g}) N",
        ]
        sole, ankle = self.chain.sole, self.chain.ankle
        if ankle is not None:
            lines.append(
                f"contact: {self.foot.describe()}; the chain pivots on the ankle {ankle.name!r},"
                f" actuated (±{ankle.torque_limit:.4g} N m)"
            )
        elif sole is not None:
            lines.append(
                f"stance foot's footprint: {sole.back:.3g} m behind and {sole.front:.3g} m ahead"
                f" of the foot point ({sole.source}); the chain pivots on the foot point"
            )
        if self.reduction is not None:
            lines.append(self.reduction.summary())
        return "\n".join(lines)
