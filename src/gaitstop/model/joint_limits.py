"""The standing chain's joint ranges, as its URDF gives them: what no plan or run may pass.

A revolute joint's ``<limit lower upper>`` is its range; only a ``continuous``
joint (±inf here) turns freely. A range of ±π is a range too: on a planar
chain a joint at ±π has folded its link back onto its neighbour, and beyond
it the link would pass through it (RABBIT's torso through its legs). The
plants end a run that passes a limit (fall cause "joint limit"), the MPC's
plan keeps every finite limit as a row, and the oracle's plans keep them as
bounds, so a recovery is one the robot can make.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.model.standing_model import StandingModel


@dataclass(frozen=True)
class JointRange:
    """One joint's range in the chain's angles: ``minimum ≤ offset + q[index] ≤ maximum``.

    Attributes
    ----------
    name : str
        The joint's name in the URDF.
    index : int
        Its angle's index in q (0: link 0's, which only a flat foot's ankle bounds).
    offset : float
        Added to q[index] before the bounds apply (minus the level foot's angle
        for an ankle, else 0), rad.
    minimum, maximum : float
        The range (the URDF limit's ``lower`` and ``upper``), rad (±inf: none).
    """

    name: str
    index: int
    offset: float
    minimum: float
    maximum: float

    @property
    def label(self) -> str:
        """How a message names it: "joint q<k> (<name>)", or "the ankle (<name>)"."""
        if self.index == 0:
            return f"the ankle ({self.name})"
        return f"joint q{self.index} ({self.name})"

    def angle(self, q: np.ndarray) -> float:
        """The joint's angle at configuration q, rad."""
        return float(q[self.index]) + self.offset


def joint_ranges(biped: StandingModel) -> list[JointRange]:
    """Every joint range of the chain: a flat foot's ankle first, then q1 … q_{n−1}."""
    ranges = []
    ankle = biped.chain.ankle
    if ankle is not None:
        ranges.append(JointRange(ankle.name, 0, -ankle.foot_angle, ankle.lower, ankle.upper))
    for k, (name, (lower, upper)) in enumerate(
        zip(biped.chain.joint_names, biped.position_limits), start=1
    ):
        ranges.append(JointRange(name, k, 0.0, float(lower), float(upper)))
    return ranges


def limit_violation(
    ranges: list[JointRange], q: np.ndarray, tolerance: float = 1e-9
) -> tuple[JointRange, float] | None:
    """The first joint of configuration q more than ``tolerance`` beyond its range.

    Parameters
    ----------
    ranges : list of JointRange
        The chain's :func:`joint_ranges` (made once, where a run checks every sample).
    q : numpy.ndarray
        (n,) the chain's angles.
    tolerance : float
        rad a joint may pass its range by (rounding).

    Returns
    -------
    tuple of (JointRange, float) or None
        The joint's range and its angle, or None when every joint is within.
    """
    for joint in ranges:
        angle = joint.angle(q)
        if not joint.minimum - tolerance <= angle <= joint.maximum + tolerance:
            return joint, angle
    return None


def angle_bounds(biped: StandingModel) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on the chain's angles q from :func:`joint_ranges`: (lower, upper), each (n,), rad.

    What an optimiser's variable bounds take; ±inf where no range bounds an angle.
    """
    lower = np.full(biped.n_links, -np.inf)
    upper = np.full(biped.n_links, np.inf)
    for joint in joint_ranges(biped):
        lower[joint.index] = joint.minimum - joint.offset
        upper[joint.index] = joint.maximum - joint.offset
    return lower, upper
