"""Both legs and the torso of a walker as plane points, through walking and standing.

A :class:`Skeleton` holds, per sample of a run, the points (forward, up) in
the world of each *physical* leg from its foot to the hip, and of the torso
from the hip to its top. Walking samples come from the walker's kinematics
(Pinocchio, pinned at the stance foot, moved to the stance foot's world
position; the legs swap roles at every impact), standing samples from the
legs-together chain (both legs on the same points). The viewer and the
termination figures draw from it, so angles read off it mean the same thing
in every phase whatever the two models' coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitstop.viz.stick_figure import chain_points

PLANE = slice(0, 3, 2)


@dataclass(frozen=True)
class Skeleton:
    """Plane points of both legs and the torso at each sample.

    Attributes
    ----------
    first_leg, second_leg : numpy.ndarray
        (N, k + 1, 2): the URDF's first leg (its ``stance_*`` links) and the
        other one, from the foot to the hip, m.
    torso : numpy.ndarray
        (N, 2, 2): hip, then the torso's top, m.
    """

    first_leg: np.ndarray
    second_leg: np.ndarray
    torso: np.ndarray

    def __len__(self) -> int:
        return self.torso.shape[0]

    def concatenate(self, other: Skeleton) -> Skeleton:
        """This skeleton's samples followed by ``other``'s."""
        return Skeleton(
            np.concatenate([self.first_leg, other.first_leg]),
            np.concatenate([self.second_leg, other.second_leg]),
            np.concatenate([self.torso, other.torso]),
        )

    def shin_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Each leg's lowest segment from the vertical (rad, positive leaning forward)."""
        return tuple(
            _from_vertical(leg[:, 1] - leg[:, 0]) for leg in (self.first_leg, self.second_leg)
        )

    def knee_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Each leg's bend at its first joint above the foot (rad, 0 = straight)."""
        return tuple(
            _from_vertical(leg[:, 2] - leg[:, 1]) - _from_vertical(leg[:, 1] - leg[:, 0])
            for leg in (self.first_leg, self.second_leg)
        )

    def torso_angle(self) -> np.ndarray:
        """The torso from the vertical (rad, positive leaning forward)."""
        return _from_vertical(self.torso[:, 1] - self.torso[:, 0])

    def hip(self) -> np.ndarray:
        """(N, 2) the hip point, m."""
        return self.torso[:, 0]


def _from_vertical(segment: np.ndarray) -> np.ndarray:
    return np.arctan2(segment[..., 0], segment[..., 1])


def walker_skeleton(
    walker, states: np.ndarray, stance_foot_x: np.ndarray, stance_is_first_leg: np.ndarray
) -> Skeleton:
    """The skeleton of walking samples: the walker at ``states`` on its stance foot.

    Parameters
    ----------
    walker : gaitstop.walking.Walker
    states : numpy.ndarray
        (N, 2n) walker states, each in its own step's stance-leg frame.
    stance_foot_x : numpy.ndarray
        (N,) the stance foot's forward world position, m.
    stance_is_first_leg : numpy.ndarray
        (N,) bool: the URDF's first leg is the stance leg at that sample.
    """
    chain, model = walker.chain, walker.pin_model
    data = model.createData()
    k, n = chain.joints_per_leg, chain.n_links
    swing_foot = model.getFrameId("swing_foot")
    top = 2.0 * (chain.coms[chain.torso] - chain.joint_points[chain.torso])
    top_local = np.array([top[0], 0.0, top[1]])
    count = states.shape[0]
    stance_leg, swing_leg = np.empty((count, k + 1, 2)), np.empty((count, k + 1, 2))
    torso = np.empty((count, 2, 2))
    for sample, state in enumerate(states):
        pin.framesForwardKinematics(model, data, state[:n])
        joints = np.array([data.oMi[j].translation[PLANE] for j in range(1, n + 1)])
        offset = np.array([stance_foot_x[sample], 0.0])
        stance_leg[sample] = joints[: k + 1] + offset
        swing_leg[sample] = (
            np.vstack([data.oMf[swing_foot].translation[PLANE], joints[k + 1 :][::-1]]) + offset
        )
        torso[sample] = [
            joints[k] + offset,
            data.oMi[k + 1].act(top_local)[PLANE] + offset,
        ]
    first = np.where(stance_is_first_leg[:, None, None], stance_leg, swing_leg)
    second = np.where(stance_is_first_leg[:, None, None], swing_leg, stance_leg)
    return Skeleton(first, second, torso)


def standing_skeleton(biped, states: np.ndarray, foot_x: float) -> Skeleton:
    """The skeleton of standing samples: both legs on the legs-together chain.

    ``biped`` is the standing model of a walker (links: the legs' bodies from
    the foot, then the torso), ``states`` (N, 2m) its states, ``foot_x`` the
    feet's forward world position, m.
    """
    m = biped.n_links
    legs, torso = [], []
    for state in states:
        points = chain_points(biped, state[:m]) + np.array([foot_x, 0.0])
        legs.append(points[:m])
        torso.append(points[m - 1 :])
    legs = np.array(legs)
    return Skeleton(legs, legs.copy(), np.array(torso))
