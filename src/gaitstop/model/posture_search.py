"""A standing posture clear of the ground and of the joints' stops: the nearest that is.

A robot stood on one pair of its legs in its URDF's own posture can have a
knee or a shin on the floor (example-robot-data's A1 and Go1 on their hind
legs: the lower leg lies level, the knee 2-15 mm below the ground), or a
joint at the end of its range (the straight knees of simple_humanoid and
human, whose ranges end at 0: the first command of any recovery that
straightens them further passed the range, a fall at t = 0). The posture is
then moved by the smallest joint offsets Δ (in ‖Δ‖) that put every point of
the chain's outline a clearance above the ground (or, when none was below
it, keep them above it) and every joint :data:`STANDING_RANGE_MARGIN` inside
its range at the upright equilibrium (the posture turned about the foot
until the centre of mass is above it); :func:`offset_chain` makes that
posture the chain's zero.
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


STANDING_RANGE_MARGIN = 0.05
"""rad every joint keeps inside its range at x* (at most a quarter of the range's width):
five times the band of the MPC's barrier on the joint ranges (``clearance_relaxation``), so
that x* is well outside it."""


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


def range_bounds(model: StandingModel, margin: float = STANDING_RANGE_MARGIN) -> np.ndarray:
    """(n−1, 2) the joint offsets that keep each joint ``margin`` rad inside its range (at
    most a quarter of the range's width in), rad; ±inf where a joint has no range."""
    limits = model.position_limits
    inside = np.minimum(margin, 0.25 * (limits[:, 1] - limits[:, 0]))
    return np.column_stack([limits[:, 0] + inside, limits[:, 1] - inside])


def _below_ground(model: StandingModel) -> bool:
    """Whether a point of the chain's outline is below the ground at x*."""
    heights = link_outline(model.chain).heights(model.equilibrium[: model.n_links])
    return bool(np.any(heights < 0.0))


def posture_problems(model: StandingModel) -> list[str]:
    """What standing upright in the posture does wrong: a part below the ground, joints
    within :data:`STANDING_RANGE_MARGIN` of a range's end; empty when nothing."""
    problems = []
    if _below_ground(model):
        problems.append("puts part of it below the ground")
    bounds = range_bounds(model)
    ends = [
        name
        for name, (low, high) in zip(model.chain.joint_names, bounds)
        if not low - 1e-9 <= 0.0 <= high + 1e-9
    ]
    if ends:
        problems.append(
            f"holds {', '.join(ends)} within {STANDING_RANGE_MARGIN} rad of a range's end"
        )
    return problems


def clear_posture_offsets(model: StandingModel, clearance: float = STANDING_CLEARANCE):
    """The smallest joint offsets that lift an upright outline below the ground and take
    every joint off its range's ends (:func:`posture_problems`).

    A posture with nothing wrong stays as it is (a humanoid's ankle a few
    centimetres above its sole). One with a part below the ground is moved
    until every point is ``clearance`` above it; one with a joint at an end,
    until every joint is :data:`STANDING_RANGE_MARGIN` inside, no point going
    below the ground.

    Parameters
    ----------
    model : StandingModel
    clearance : float
        Fraction of the upright tip height.

    Returns
    -------
    numpy.ndarray or None
        (n−1,) offsets in rad: zeros when nothing is wrong, None when no
        posture within the joint limits puts it right.
    """
    outline = link_outline(model.chain)
    n = model.n_links
    tip = outline.names.index(TIP)

    def upright(offsets: np.ndarray) -> np.ndarray:
        q = np.concatenate([[0.0], offsets])
        com = model.com(q)
        q[0] = np.pi / 2 - np.arctan2(com[1], com[0])
        return q

    floor = clearance if _below_ground(model) else 0.0

    def margins(offsets: np.ndarray) -> np.ndarray:  # / the tip's upright height there
        heights = outline.heights(upright(offsets))
        return heights / heights[tip] - floor

    start = np.zeros(n - 1)
    if not posture_problems(model):
        return start  # the posture stands as given
    bounds = [(max(lo, -np.pi / 2), min(hi, np.pi / 2)) for lo, hi in range_bounds(model)]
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
