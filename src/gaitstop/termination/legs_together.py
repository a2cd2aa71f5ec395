"""The walker with its legs together is the standing chain (thesis §3.3.1).

After the stopping touchdown both feet are at one point and, with the legs in
identical configurations, the 2k + 1 walker bodies move as the k + 1 links of
the legs-together standing model (:func:`gaitstop.load_biped`): each leg body
is merged with its mirror, the torso stays. In the walker's coordinates the
legs are identical when the relabelling leaves the state unchanged,
``R q = q`` and ``R q̇ = q̇``: stance joint j and its mirror n − j satisfy
``q[j] = −(ε_{n−j}/ε_j) q[n−j]`` (RABBIT: swing knee = stance knee, swing hip
= stance hip).

On that set the walker's velocity is ``q̇_w = E q̇_s`` for the standing
velocity q̇_s, with the constant embedding E (n × (k + 1)); so the standing
inertia is ``Eᵀ M_w E``, and the standing torques are the generalised forces
``Eᵀ B u_w`` (a merged joint gets the sum of the two legs' torques).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.errors import StateError, WalkerStructureError
from gaitstop.model.standing_model import StandingModel
from gaitstop.walking.hzd.hybrid_simulation import StepResult
from gaitstop.walking.model.walker import Walker


@dataclass(frozen=True)
class LegMismatch:
    """How far the legs are from identical: stance joint j against its mirror (R q)[j].

    Attributes
    ----------
    angles : numpy.ndarray
        ``q[j] − (R q)[j]`` for the stance-leg joints j = 1..k, rad.
    velocities : numpy.ndarray
        ``q̇[j] − (R q̇)[j]``, rad/s.
    """

    angles: np.ndarray
    velocities: np.ndarray

    @property
    def max_angle(self) -> float:
        """max |Δq|, rad."""
        return float(np.max(np.abs(self.angles)))

    @property
    def max_velocity(self) -> float:
        """max |Δq̇|, rad/s."""
        return float(np.max(np.abs(self.velocities)))


class LegsTogether:
    """The map between the walker's identical-legs states and the standing model's states.

    Parameters
    ----------
    walker : Walker
    biped : StandingModel
        The same robot with its legs together; its joints are the walker's
        stance-leg joints (same URDF names).

    Attributes
    ----------
    embedding : numpy.ndarray
        E (n × (k + 1)): the walker velocity of the standing velocity q̇_s on
        the identical-legs set, ``q̇_w = E q̇_s``.
    stance_joints : numpy.ndarray
        The walker coordinate behind each standing joint 1..k.
    configuration_matrix, configuration_offset : numpy.ndarray
        T ((k + 1) × n) and o: the standing configuration of an identical-legs
        walker configuration is ``o + T q`` (q0 turned to the standing
        model's reference, each stance joint signed as the standing model
        counts it).

    Raises
    ------
    WalkerStructureError
        The standing model's joints are not the walker's stance-leg joints.
    """

    def __init__(self, walker: Walker, biped: StandingModel):
        chain = walker.chain
        legs = chain.joints_per_leg
        names = list(chain.joint_names)
        standing = biped.chain
        if biped.n_links != legs + 1 or any(name not in names for name in standing.joint_names):
            raise WalkerStructureError(
                f"the standing model's joints {list(standing.joint_names)} are not the "
                f"{legs} stance-leg joints of the walker",
                names,
            )
        self.walker = walker
        self.biped = biped
        self.stance_joints = np.array([names.index(name) + 1 for name in standing.joint_names])
        if np.any(self.stance_joints > legs):
            raise WalkerStructureError(
                "the standing model's joints must be the walker's stance-leg joints",
                standing.joint_names,
            )
        n = walker.n_links
        signs = np.ones(legs) if standing.joint_signs is None else standing.joint_signs
        signs = np.asarray(signs, dtype=float)
        postures = np.zeros(legs) if standing.joint_postures is None else standing.joint_postures
        postures = np.asarray(postures, dtype=float)
        reference = float(standing.reference_angle)
        directions = chain.joint_directions
        embedding = np.zeros((n, legs + 1))
        embedding[0, 0] = 1.0
        for k, joint in enumerate(self.stance_joints, start=1):
            mirror = chain.mirror_joint(joint)
            embedding[joint, k] = signs[k - 1]
            embedding[mirror, k] = -directions[joint] / directions[mirror] * signs[k - 1]
        self.embedding = embedding
        self.configuration_matrix = np.zeros((legs + 1, n))
        self.configuration_matrix[0, 0] = 1.0
        self.configuration_matrix[np.arange(1, legs + 1), self.stance_joints] = signs
        self.configuration_offset = np.concatenate([[reference], -signs * postures])

    def mismatch(self, x: np.ndarray) -> LegMismatch:
        """The legs' difference at the walker state ``x`` (2n,)."""
        walker = self.walker
        x = walker.check_state(x)
        n, joints = walker.n_links, self.stance_joints
        difference = x - walker.relabel(x)
        return LegMismatch(angles=difference[joints], velocities=difference[n + joints])

    def to_standing(self, x: np.ndarray) -> np.ndarray:
        """The standing state of the walker state ``x``, momentum-consistent.

        The configuration is the legs' average, ``q̄ = (q + R q)/2`` (the
        identical-legs posture nearest to both legs; exact when they are
        identical). The velocity is the projection of q̇ onto the identical
        legs in the walker's kinetic-energy metric at q̄,
        ``q̇_s = (Eᵀ M E)⁻¹ Eᵀ M q̇``: it keeps the generalised momenta of the
        standing coordinates, so the angular momentum about the feet
        (conjugate to q0), and loses the least kinetic energy, as a plastic
        impact that locks the legs together would.

        Parameters
        ----------
        x : numpy.ndarray
            Walker state (2n,), both feet at the stance foot.

        Returns
        -------
        numpy.ndarray
            Standing state (2(k + 1),).
        """
        walker = self.walker
        x = walker.check_state(x)
        n = walker.n_links
        average = 0.5 * (x + walker.relabel(x))
        q = average[:n]
        mass = walker.mass_matrix(q)
        embedding = self.embedding
        velocity = np.linalg.solve(embedding.T @ mass @ embedding, embedding.T @ mass @ x[n:])
        configuration = self.configuration_offset + self.configuration_matrix @ q
        return np.concatenate([configuration, velocity])

    def to_walker(self, x_standing: np.ndarray) -> np.ndarray:
        """The walker state with identical legs of the standing state ``x_standing``."""
        x_standing = self.biped.check_state(x_standing, "x_standing")
        links = self.biped.n_links
        angles = x_standing[:links] - self.configuration_offset
        return np.concatenate([self.embedding @ angles, self.embedding @ x_standing[links:]])

    def handover(self, stopping: StepResult) -> tuple[np.ndarray, np.ndarray]:
        """The standing state at t_g⁺ and the torques carried over, after a simulated
        stopping step (its touchdown state and last torques)."""
        return self.to_standing(stopping.impact.state), self.torque_to_standing(
            stopping.torques[-1]
        )

    def torque_to_standing(self, torque: np.ndarray) -> np.ndarray:
        """The standing joint torques (k,) of the walker's torques u_w (n − 1,): ``Eᵀ B u_w``."""
        torque = np.asarray(torque, dtype=float)
        if torque.shape != (self.walker.n_inputs,) or not np.all(np.isfinite(torque)):
            raise StateError("torque", f"expected {self.walker.n_inputs} finite torques")
        return (self.embedding.T @ (self.walker.actuation @ torque))[1:]
