"""A chain standing on a flat foot: the foot on the ground, the ankle its actuated pivot.

The URDF reduction gives a chain whose link 0 is the foot, pivoting on the
foot point (the sole frame): a point foot. On a flat foot that link does not
move; the foot lies level on the ground and the chain above it pivots on the
ankle, which is actuated, its torque bounded by the centre of pressure
staying between heel and toe (:class:`~gaitstop.contact.foot_support.FootSupport`).
This turns the one into the other: link 0 becomes the foot's support (its
mass, centre of mass and the ankle's height above the sole), the chain
starts at the ankle, and joint 1's limits become the ankle's.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitstop.contact.foot_support import FootSupport
from gaitstop.errors import FootGeometryError
from gaitstop.model.foot_geometry import SoleExtent
from gaitstop.model.planar_chain import Ankle, PlanarChain, plane_rotation

ANKLE_INSIDE = 1e-6
"""m: the ankle's projection may lie this far outside the footprint (rounding)."""


def stand_on_flat_foot(chain: PlanarChain, sole: SoleExtent | None = None) -> PlanarChain:
    """The chain standing on its link 0 laid flat, pivoting on the ankle (joint 1).

    Parameters
    ----------
    chain : PlanarChain
        A point-foot chain whose link 0 is the foot, from the foot point to the ankle.
    sole : SoleExtent, optional
        The footprint from the foot point (default: the chain's own, read from
        its URDF).

    Returns
    -------
    PlanarChain
        n − 1 links from the shank up, with ``foot`` and ``ankle`` set.

    Raises
    ------
    FootGeometryError
        No footprint, too few links to keep one above the ankle, the ankle not
        above the sole, a footprint shorter than the ankle is high (link 0 is
        not a foot), or the ankle's projection outside the footprint.
    """
    foot_name = chain.link_names[0]
    sole = sole or chain.sole
    if sole is None:
        raise FootGeometryError(
            foot_name,
            "its URDF gives no collision or visual geometry to read the footprint from;"
            " give it: load_biped(..., footprint=(back, front))",
        )
    if chain.n_links < 3:
        raise FootGeometryError(
            foot_name, f"a {chain.n_links}-link chain leaves fewer than two links above the ankle"
        )
    foot_angle = chain.reference_angle - sole.tilt
    turn = plane_rotation(foot_angle)
    ankle_x, ankle_height = turn @ chain.joint_positions[1]
    if ankle_height <= 0.0:
        raise FootGeometryError(
            foot_name, f"the ankle is {ankle_height:.3g} m above the sole with the foot level"
        )
    if sole.length < ankle_height:
        raise FootGeometryError(
            foot_name,
            f"its footprint ({sole.length:.3g} m heel to toe) is shorter than the ankle's height"
            f" above it ({ankle_height:.3g} m): link 0 is not a foot lying flat (a ball foot, or"
            f" a locked ankle; joint 1 is {chain.joint_names[0]!r})",
        )
    heel, toe = sole.back + ankle_x, sole.front - ankle_x
    if min(heel, toe) < -ANKLE_INSIDE:
        raise FootGeometryError(
            foot_name,
            f"the ankle's projection lies outside the footprint (heel {heel:.3g} m,"
            f" toe {toe:.3g} m)",
        )
    foot_com = turn @ chain.coms[0]
    foot = FootSupport(
        heel=max(heel, 0.0),
        toe=max(toe, 0.0),
        ankle_height=float(ankle_height),
        mass=float(chain.masses[0]),
        com_forward=float(foot_com[0] - ankle_x),
        source=sole.source,
    )
    limits = chain.position_limits
    speeds = chain.velocity_limits
    ankle = Ankle(
        name=chain.joint_names[0],
        torque_limit=float(chain.torque_limits[0]),
        foot_angle=float(foot_angle),
        lower=-np.inf if limits is None else float(limits[0, 0]),
        upper=np.inf if limits is None else float(limits[0, 1]),
        velocity_limit=np.inf if speeds is None else float(speeds[0]),
    )
    joint_positions = chain.joint_positions[1:].copy()
    joint_positions[0] = 0.0

    def rest(values):
        return None if values is None else values[1:]

    return dataclasses.replace(
        chain,
        link_names=chain.link_names[1:],
        joint_positions=joint_positions,
        masses=chain.masses[1:],
        coms=chain.coms[1:],
        inertias=chain.inertias[1:],
        torque_limits=chain.torque_limits[1:],
        joint_names=chain.joint_names[1:],
        visuals=chain.visuals[1:],
        joint_signs=rest(chain.joint_signs),
        joint_postures=rest(chain.joint_postures),
        position_limits=rest(chain.position_limits),
        velocity_limits=rest(chain.velocity_limits),
        foot=foot,
        ankle=ankle,
    )
