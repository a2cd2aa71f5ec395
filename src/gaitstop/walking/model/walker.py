"""The walker in single support: pinned at the stance foot, on Pinocchio (thesis §3.7.1).

``x = (q, q̇)``, ``q`` as in :mod:`gaitstop.walking.model.walker_chain`: q[0] the
absolute angle of the stance tibia (counter-clockwise, x forward and z up),
q[1:] the URDF joint angles, stance leg from the foot up then swing leg from
the hip down. ``M(q) q̈ + h(q, q̇) = B u`` with ``B = [0; I]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import StateError, WalkerStructureError
from gaitstop.model.joint_selection import choose_feet, select_joints
from gaitstop.model.loader import declared_options, read_source, standing_model_from_tree
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.urdf_tree import KinematicTree, parse_urdf
from gaitstop.walking.model.walker_chain import WalkerChain, reduce_to_walker
from gaitstop.walking.model.walker_models import build_walker_model

PLANE = slice(0, 3, 2)
"""Rows of a 3-D vector holding the plane coordinates (forward x, up z)."""
LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Walker:
    """A planar point-foot walker in single support on its stance foot.

    Parameters
    ----------
    chain : WalkerChain
    gravity : float
        m/s².
    friction_cone : FrictionCone
        The ground contact's friction pyramid (μ, F_max).
    tree : KinematicTree
        The parsed description the chain was reduced from (its standing model
        is built from it: :meth:`standing_model`).

    Attributes
    ----------
    chain : WalkerChain
    pin_model : pinocchio.Model
        Pinned at the stance foot, joint i + 1 the coordinate q[i].
    n_links : int
        n = 2k + 1 links, and as many coordinates (the stance foot pinned).
    n_inputs : int
        n − 1.
    total_mass, gravity : float
    friction_cone : FrictionCone
    torque_limits : numpy.ndarray
        Shape (n − 1,), N m.
    actuation : numpy.ndarray
        B = [0; I], shape (n, n − 1).
    relabelling : numpy.ndarray
        R (n × n): the coordinates with the legs' roles swapped are R q (R² = I).
    phase_coefficients : numpy.ndarray
        c (n,): the phase variable θ = c q (see :meth:`phase`).
    """

    def __init__(
        self,
        chain: WalkerChain,
        gravity: float,
        friction_cone: FrictionCone,
        tree: KinematicTree,
    ):
        self.chain = chain
        self.tree = tree
        self.gravity = float(gravity)
        self.friction_cone = friction_cone
        self.pin_model = build_walker_model(chain, self.gravity, "pinned")
        self._data = self.pin_model.createData()
        self.n_links = chain.n_links
        self.n_inputs = chain.n_links - 1
        self.total_mass = float(np.sum(chain.masses))
        self.torque_limits = chain.torque_limits.copy()
        self.actuation = np.vstack([np.zeros(self.n_inputs), np.eye(self.n_inputs)])
        self.relabelling = relabelling_matrix(chain)
        self.phase_coefficients = phase_coefficients(chain)
        self._swing_foot = self.pin_model.getFrameId("swing_foot")
        self._hip = self.pin_model.getFrameId("hip")
        self._tau = np.zeros(self.n_links)
        self._gravity_vector = self.pin_model.gravity.linear[PLANE].copy()

    @property
    def name(self) -> str:
        """The robot's name."""
        return self.chain.name

    def standing_model(self) -> StandingModel:
        """The legs-together standing model of this walker, from its own parsed description.

        What ``gaitstop.load_biped(source)`` gives for the walker's URDF (feet
        found by name, the legs merged), with the walker's gravity and cone,
        and without reading or parsing the URDF again.
        """
        return standing_model_from_tree(self.tree, self.gravity, self.friction_cone)

    def check_state(self, x: np.ndarray, name: str = "x") -> np.ndarray:
        """``x`` as a float array of shape (2n,), or :class:`StateError`."""
        x = np.asarray(x, dtype=float)
        if x.shape != (2 * self.n_links,):
            raise StateError(name, f"expected shape ({2 * self.n_links},), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise StateError(name, "non-finite entries")
        return x

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), symmetric (n × n), from Pinocchio's CRBA."""
        upper = pin.crba(self.pin_model, self._data, q)
        return np.triu(upper) + np.triu(upper, 1).T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h(q, q̇) = C(q, q̇) q̇ + G(q), shape (n,)."""
        return pin.nonLinearEffects(self.pin_model, self._data, q, v).copy()

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray, hip_force: np.ndarray | None = None
    ) -> np.ndarray:
        """q̈ = M⁻¹ (B u + J_hipᵀ F − h) by Pinocchio's ABA (F: a push on the hip, N)."""
        self._tau[1:] = u
        if hip_force is None:
            return pin.aba(self.pin_model, self._data, q, v, self._tau).copy()
        tau = self._tau + self.hip_jacobian(q).T @ hip_force
        return pin.aba(self.pin_model, self._data, q, v, tau).copy()

    def dynamics(
        self, x: np.ndarray, u: np.ndarray, hip_force: np.ndarray | None = None
    ) -> np.ndarray:
        """ẋ = (q̇, q̈) in single support (``hip_force``: a push on the hip, (F_x, F_z) N)."""
        n = self.n_links
        return np.concatenate([x[n:], self.acceleration(x[:n], x[n:], u, hip_force)])

    def phase(self, q: np.ndarray) -> float:
        """The phase variable θ = c q, rad, increasing as the walker moves forward.

        θ = −Σ_j w_j φ_j over the stance leg's bodies, φ_j their absolute angles
        and w_j their lengths over the leg's: the length-weighted lean of the
        stance leg from its zero-configuration posture, positive with the hip
        ahead of the foot. For RABBIT (tibia and femur both 0.4 m, legs straight
        at zero) it is exactly the angle of the line stance foot → hip from the
        vertical.
        """
        return float(self.phase_coefficients @ q)

    def body_angles(self, q: np.ndarray) -> np.ndarray:
        """Absolute angles φ (n,) of the bodies from their zero-configuration posture, rad.

        Counter-clockwise positive; φ_i = q[0] + Σ_{j ≤ i} ε_j q[j].
        """
        return np.cumsum(self.chain.joint_directions * np.asarray(q, dtype=float))

    def swing_foot_position(self, q: np.ndarray) -> np.ndarray:
        """The swing foot (forward, up) relative to the stance foot, m."""
        pin.framesForwardKinematics(self.pin_model, self._data, q)
        return self._data.oMf[self._swing_foot].translation[PLANE].copy()

    def swing_foot_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂p_swing/∂q, shape (2, n)."""
        jacobian = pin.computeFrameJacobian(
            self.pin_model, self._data, q, self._swing_foot, LOCAL_WORLD_ALIGNED
        )
        return jacobian[PLANE].copy()

    def swing_foot_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The swing foot's velocity (forward, up), m/s."""
        return self.swing_foot_jacobian(q) @ v

    def hip_position(self, q: np.ndarray) -> np.ndarray:
        """The hip point (forward, up) relative to the stance foot, m."""
        pin.framesForwardKinematics(self.pin_model, self._data, q)
        return self._data.oMf[self._hip].translation[PLANE].copy()

    def hip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂p_hip/∂q, shape (2, n)."""
        jacobian = pin.computeFrameJacobian(
            self.pin_model, self._data, q, self._hip, LOCAL_WORLD_ALIGNED
        )
        return jacobian[PLANE].copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass (forward, up) relative to the stance foot, m."""
        return pin.centerOfMass(self.pin_model, self._data, q)[PLANE].copy()

    def grf(self, x: np.ndarray, u: np.ndarray, hip_force: np.ndarray | None = None) -> np.ndarray:
        """Stance-foot GRF (F_T, F_N) = m (c̈ − g) − F in single support (eq. 26), N.

        Newton's law on the whole body: besides gravity the pin is the only
        external force but a push F on the hip (``hip_force``), so this is the
        pin's constraint force.
        """
        n = self.n_links
        q, v = x[:n], x[n:]
        a = self.acceleration(q, v, u, hip_force)
        pin.centerOfMass(self.pin_model, self._data, q, v, a)
        force = self.total_mass * (self._data.acom[0][PLANE] - self._gravity_vector)
        return force if hip_force is None else force - hip_force

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy, J."""
        n = self.n_links
        kinetic = pin.computeKineticEnergy(self.pin_model, self._data, x[:n], x[n:])
        potential = pin.computePotentialEnergy(self.pin_model, self._data, x[:n])
        return float(kinetic + potential)

    def angular_momentum(self, x: np.ndarray, point: np.ndarray) -> float:
        """Angular momentum about a plane point (counter-clockwise positive), kg m²/s.

        From Pinocchio's centroidal momentum: L_point = L_com + (c − point) × m ċ.
        """
        n = self.n_links
        momentum = pin.computeCentroidalMomentum(self.pin_model, self._data, x[:n], x[n:])
        lever = self._data.com[0][PLANE] - np.asarray(point, dtype=float)
        linear = momentum.linear[PLANE]
        about_com = -momentum.angular[1]
        return float(about_com + lever[0] * linear[1] - lever[1] * linear[0])

    def relabel(self, x: np.ndarray) -> np.ndarray:
        """The state with the legs' roles swapped, ``(R q, R q̇)`` (an involution)."""
        n = self.n_links
        return np.concatenate([self.relabelling @ x[:n], self.relabelling @ x[n:]])


def relabelling_matrix(chain: WalkerChain) -> np.ndarray:
    """R with q_swapped = R q: the swing leg's bodies become the stance leg's.

    The new stance body is the old swing foot body, at absolute angle
    q[0] + Σ ε_i q[i]; new joint i is old joint n − i traversed the other way:
    q'[i] = −(ε_{n−i} / ε_i) q[n − i].
    """
    n, directions = chain.n_links, chain.joint_directions
    relabelling = np.zeros((n, n))
    relabelling[0, 0] = 1.0
    relabelling[0, 1:] = directions[1:]
    for joint in range(1, n):
        mirror = chain.mirror_joint(joint)
        relabelling[joint, mirror] = -directions[mirror] / directions[joint]
    return relabelling


def phase_coefficients(chain: WalkerChain) -> np.ndarray:
    """c with θ = c q: minus the length-weighted mean absolute angle of the stance leg.

    Body j of the stance leg (j < k) has absolute angle φ_j = q[0] + Σ_{i ≤ j} ε_i q[i]
    and length ℓ_j (joint j to joint j + 1); θ = −Σ_j (ℓ_j / Σ ℓ) φ_j.
    """
    legs = chain.joints_per_leg
    lengths = np.linalg.norm(np.diff(chain.joint_points[: legs + 1], axis=0), axis=1)
    weights = lengths / lengths.sum()
    coefficients = np.zeros(chain.n_links)
    coefficients[0] = -1.0
    for joint in range(1, legs):
        coefficients[joint] = -chain.joint_directions[joint] * weights[joint:].sum()
    return coefficients


def load_walker(
    source: str | Path,
    *,
    foot_frame: str | None = None,
    swing_foot_frame: str | None = None,
    gravity: float | None = None,
    friction_coefficient: float | None = None,
) -> Walker:
    """Load the single-support walker from a built-in name ("rabbit5"), a URDF path or text.

    Parameters
    ----------
    source : str or pathlib.Path
    foot_frame, swing_foot_frame : str, optional
        The stance and swing foot links; by default the two links named
        ``*foot*`` or ``*sole*``.
    gravity : float, optional
        m/s²; default from the URDF's ``<gaitstop>`` element, else 9.81.
    friction_coefficient : float, optional
        μ; default as for gravity, else 0.6.

    Returns
    -------
    Walker

    Raises
    ------
    WalkerStructureError
        The robot has not two feet, or its legs are not identical.
    gaitstop.errors.RobotDescriptionError
        Any other problem of the description (see :func:`gaitstop.load_biped`).
    """
    given = read_source(source)
    options = declared_options(given.text, given.options)
    tree = parse_urdf(given.text, given.label)
    feet = choose_feet(tree, foot_frame, swing_foot_frame)
    if feet.swing is None:
        raise WalkerStructureError(
            f"{given.label} has one foot link; a walker needs two", [feet.stance]
        )
    chain = reduce_to_walker(tree, feet, select_joints(tree, feet))
    cone = FrictionCone(
        mu=options.friction_coefficient if friction_coefficient is None else friction_coefficient,
        f_max=options.max_normal_force,
    )
    return Walker(chain, options.gravity if gravity is None else gravity, cone, tree)
