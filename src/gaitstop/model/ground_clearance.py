"""How high the standing chain's joints are: the plants know no contact but the foot's.

:func:`clearance_expressions` gives, as CasADi expressions of the
configuration, the height of every joint above the foot and of the chain's
tip, each as a fraction of the tip's upright height. A plan keeps them above
a clearance; the simulation ends a run as a fall ("ground strike") when a
joint is below the ground (:meth:`~gaitstop.model.standing_model.StandingModel.joint_heights`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitstop.model.standing_model import StandingModel


def _heights(offsets: list[np.ndarray], q, sin, cos) -> list:
    """Heights above the foot of the end of each link (joint i + 1, then the tip)."""
    angle, height, heights = 0.0, 0.0, []
    for i, offset in enumerate(offsets):
        angle = angle + q[i]
        height = height + sin(angle) * offset[0] + cos(angle) * offset[1]
        heights.append(height)
    return heights


def clearance_expressions(biped: StandingModel, q) -> ca.SX | ca.MX:
    """(n,) heights of joints 1..n−1 and of the tip above the foot, / the upright tip height.

    ``q`` is a CasADi SX or MX vector of the chain's angles (link 0 from the
    horizontal, then the joints).
    """
    chain = biped.chain
    offsets = [chain.joint_positions[i + 1] for i in range(chain.n_links - 1)]
    offsets.append(2.0 * chain.coms[-1])
    upright = _heights(offsets, biped.equilibrium[: chain.n_links], np.sin, np.cos)[-1]
    return ca.vertcat(*_heights(offsets, q, ca.sin, ca.cos)) / upright
