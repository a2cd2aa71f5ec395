"""A standing posture clear of the ground: the nearest joint angles that lift every point.

A robot stood on one pair of its legs in its URDF's own posture can have a
knee or a shin on the floor (example-robot-data's A1 and Go1 on their hind
legs: the lower leg lies level, the knee 2-15 mm below the ground). The
posture is then moved by the smallest joint offsets Δ (in ‖Δ‖) that put
every point of the chain's outline a clearance above the ground at
the upright equilibrium (the posture turned about the foot until the centre
of mass is above it), within the joint limits; :func:`offset_chain` makes
that posture the chain's zero.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import minimize

from gaitstop.model.ground_clearance import TIP, link_outline
from gaitstop.model.planar_chain import PlanarChain, plane_rotation
from gaitstop.model.standing_model import StandingModel

STANDING_CLEARANCE = 0.06
"""Fraction of the upright tip height every point of the outline keeps at x*: the MPC's
ground clearance (5 %) and its barrier's band (1 %), so that x* is not inside the barrier."""


def _frame_rotation(angle: float) -> np.ndarray:
    """4×4 rotation of a link frame by ``angle`` about the sagittal axis (+x towards +z)."""
    c, s = np.cos(angle), np.sin(angle)
    turn = np.eye(4)
    turn[:3, :3] = [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]
    return turn


def offset_chain(chain: PlanarChain, offsets: np.ndarray) -> PlanarChain:
    """The same robot with its zero configuration at joint angles ``offsets`` (rad).

    The chain at q' is the original at q = q' + (0, offsets): each link's
    geometry (its centre of mass, the next joint, its visuals) turns in its
    frame by the sum of the offsets up to it; joint limits and the source
    joints' values at zero move with the offsets.
    """
    offsets = np.asarray(offsets, dtype=float)
    turns = np.concatenate([[0.0], np.cumsum(offsets)])
    joint_positions = chain.joint_positions.copy()
    coms = chain.coms.copy()
    for link in range(chain.n_links):
        rotation = plane_rotation(turns[link])
        coms[link] = rotation @ chain.coms[link]
        if link + 1 < chain.n_links:
            joint_positions[link + 1] = rotation @ chain.joint_positions[link + 1]
    visuals = tuple(
        tuple((visual, _frame_rotation(turns[link]) @ pose) for visual, pose in pairs)
        for link, pairs in enumerate(chain.visuals)
    )
    signs = np.ones(chain.n_links - 1) if chain.joint_signs is None else chain.joint_signs
    postures = np.zeros(chain.n_links - 1) if chain.joint_postures is None else chain.joint_postures
    limits = None if chain.position_limits is None else chain.position_limits - offsets[:, None]
    return dataclasses.replace(
        chain,
        joint_positions=joint_positions,
        coms=coms,
        visuals=visuals,
        joint_postures=postures + signs * offsets,
        position_limits=limits,
    )


def clear_posture_offsets(model: StandingModel, clearance: float = STANDING_CLEARANCE):
    """The smallest joint offsets that lift an upright outline that is below the ground.

    Only a posture with some point below the ground is moved (a humanoid's
    ankle a few centimetres above its sole stays as it is); it is moved until
    every point is ``clearance`` above the ground.

    Parameters
    ----------
    model : StandingModel
    clearance : float
        Fraction of the upright tip height.

    Returns
    -------
    numpy.ndarray or None
        (n−1,) offsets in rad: zeros when nothing is below the ground, None
        when no posture within the joint limits clears it.
    """
    outline = link_outline(model.chain)
    n = model.n_links
    tip = outline.names.index(TIP)

    def upright(offsets: np.ndarray) -> np.ndarray:
        q = np.concatenate([[0.0], offsets])
        com = model.com(q)
        q[0] = np.pi / 2 - np.arctan2(com[1], com[0])
        return q

    def margins(offsets: np.ndarray) -> np.ndarray:  # / the tip's upright height there
        heights = outline.heights(upright(offsets))
        return heights / heights[tip] - clearance

    start = np.zeros(n - 1)
    if np.all(outline.heights(model.equilibrium[:n]) >= 0.0):
        return start  # nothing below the ground: the posture stands as given
    limits = model.position_limits
    bounds = [(max(lo, -np.pi / 2), min(hi, np.pi / 2)) for lo, hi in limits]
    found = minimize(
        lambda offsets: float(offsets @ offsets),
        start,
        jac=lambda offsets: 2.0 * offsets,
        bounds=bounds,
        constraints=[{"type": "ineq", "fun": margins}],
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 200},
    )
    if not (found.success and np.all(margins(found.x) >= -1e-9)):
        return None
    return found.x
