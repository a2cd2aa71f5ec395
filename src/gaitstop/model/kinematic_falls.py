"""The falls a configuration alone shows: toppled, a ground strike, a joint past its range.

The plants call a run fallen at the first sample where one of these holds
(beside the contact's own falls, which need the GRF); the self-graded MPC
(:mod:`gaitstop.control.graded_mpc`) asks the same of every node of a plan,
so "the plan predicts a fall" means what the plants would call one.
"""

from __future__ import annotations

import numpy as np

from gaitstop.model.ground_clearance import link_outline
from gaitstop.model.joint_limits import joint_ranges, limit_violation
from gaitstop.model.standing_model import StandingModel

TOPPLED, GROUND_STRIKE, JOINT_LIMIT = "toppled", "ground strike", "joint limit"
LIMIT_TOLERANCE = 1e-9
"""rad a joint may pass its range by (rounding), as in
:func:`~gaitstop.model.joint_limits.limit_violation`."""


class KinematicFalls:
    """The kinematic fall checks of one chain (its outline and joint ranges made once).

    Parameters
    ----------
    biped : StandingModel
    """

    def __init__(self, biped: StandingModel):
        self.outline = link_outline(biped.chain)
        self.ranges = joint_ranges(biped)
        self.x_star = biped.equilibrium
        self.n = biped.n_links

    def _toppled(self, angle):
        """Whether link 0's angle(s) lie more than 90 degrees from upright, whatever the turn."""
        offset = np.asarray(angle) - self.x_star[0]
        return np.abs((offset + np.pi) % (2.0 * np.pi) - np.pi) > 0.5 * np.pi

    def fall(self, q: np.ndarray) -> tuple[str, str] | None:
        """The fall configuration q shows, or None.

        Parameters
        ----------
        q : numpy.ndarray
            (n,) the chain's angles, as the plants report them.

        Returns
        -------
        tuple of (str, str) or None
            The cause (:data:`TOPPLED`, :data:`GROUND_STRIKE` or :data:`JOINT_LIMIT`, checked
            in that order) and what shows it, e.g. ``"knee 0.004 m below the ground"``.
        """
        q = np.asarray(q, dtype=float)
        if self._toppled(q[0]):
            return TOPPLED, "link 0 more than 90 degrees from upright"
        lowest, part = self.outline.lowest(q)
        if lowest < 0.0:
            return GROUND_STRIKE, f"{part} {-lowest:.3f} m below the ground"
        if violation := limit_violation(self.ranges, q, LIMIT_TOLERANCE):
            joint, angle = violation
            return JOINT_LIMIT, (
                f"{joint.label} at {angle:.3f} rad, beyond its range"
                f" [{joint.minimum:.3g}, {joint.maximum:.3g}] rad"
            )
        return None

    def first_fall(self, configurations: np.ndarray) -> tuple[int, str, str] | None:
        """The first of (K, n) configurations that shows a fall: (its index, cause, what), or
        None."""
        q = np.asarray(configurations, dtype=float).reshape(-1, self.n)
        toppled = self._toppled(q[:, 0])
        struck = np.min(self.outline.heights(q), axis=-1, initial=np.inf) < 0.0
        beyond = np.zeros(q.shape[0], dtype=bool)
        for joint in self.ranges:
            angle = q[:, joint.index] + joint.offset
            beyond |= (angle < joint.minimum - LIMIT_TOLERANCE) | (
                angle > joint.maximum + LIMIT_TOLERANCE
            )
        falling = np.flatnonzero(toppled | struck | beyond)
        if falling.size == 0:
            return None
        index = int(falling[0])
        return index, *self.fall(q[index])
