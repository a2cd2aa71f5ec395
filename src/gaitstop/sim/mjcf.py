"""MJCF and contact settings shared by both MuJoCo plants.

The standing chain (:class:`~gaitstop.sim.mujoco_plant.MujocoPlant`) and the
walker (:class:`~gaitstop.walking.mujoco.walker.MujocoWalker`) are written to
MJCF in code with the same contact: MuJoCo's soft contact made as hard as the
0.1 ms step allows (elliptic cone, ``impratio`` 10, 30 no-slip iterations,
:data:`CONTACT_SOLREF`, :data:`CONTACT_SOLIMP`), the same lift-off rule and the
same checks of the settings.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from gaitstop.errors import OptionalDependencyError, SettingError
from gaitstop.protocols import TIME_RESOLUTION

LIFT_CLEARANCE = 1e-4
"""m: height of the sphere above the ground beyond which the foot has lifted off.

While the foot slides, MuJoCo's convex contact model pushes the sphere off the
ground at up to μ times the sliding speed: the contact drops out for single
physics steps at heights of 0.1-17 µm (measured on rabbit, acrobot and chain4
sliding at up to 0.4 m/s), and the foot has not left the ground. Below this
height a foot without contact force is "held" or "slip" by its sliding speed.
"""
CONTACT_SOLREF = "0.001 1"
CONTACT_SOLIMP = "0.99 0.999 0.0005"


def import_mujoco():
    """The ``mujoco`` module, or :class:`OptionalDependencyError` naming the extra."""
    try:
        import mujoco
    except ImportError as error:
        raise OptionalDependencyError("mujoco", "mujoco", "MujocoPlant") from error
    return mujoco


def contact_settings(
    cone, friction_coefficient: float | None, foot_radius: float, physics_step: float
) -> float:
    """The contact's μ (the cone's unless given), or :class:`SettingError` for bad settings.

    The physics step must divide the control resolution; μ and the foot's
    radius must be positive.
    """
    substeps = TIME_RESOLUTION / physics_step
    if not (physics_step > 0.0 and abs(substeps - round(substeps)) < 1e-6):
        raise SettingError("physics_step", physics_step, f"must divide {TIME_RESOLUTION} s")
    mu = cone.mu if friction_coefficient is None else friction_coefficient
    if not (mu > 0.0 and foot_radius > 0.0):
        raise SettingError(
            "friction_coefficient, foot_radius", (mu, foot_radius), "must be positive"
        )
    return float(mu)


def mjcf_root(
    name: str, physics_step: float, gravity: float, friction_coefficient: float, solref: str
) -> tuple[ET.Element, dict[str, str]]:
    """An MJCF ``<mujoco>`` root with the compiler and solver options, and the contact's geom
    attributes (friction μ, the hard-contact ``solref`` given, :data:`CONTACT_SOLIMP`).

    Elliptic cone, ``impratio`` 10, 30 no-slip iterations, gravity along −z.
    """
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false")
    ET.SubElement(
        root,
        "option",
        timestep=repr(float(physics_step)),
        gravity=mjcf_numbers(0.0, 0.0, -gravity),
        cone="elliptic",
        impratio="10",
        noslip_iterations="30",
    )
    contact = {
        "friction": mjcf_numbers(friction_coefficient, 0.0, 0.0),
        "condim": "3",
        "solref": solref,
        "solimp": CONTACT_SOLIMP,
    }
    return root, contact


def mjcf_numbers(*values: float) -> str:
    """Numbers as an MJCF attribute value (space-separated, exact reprs)."""
    return " ".join(repr(float(value)) for value in values)


def mjcf_plane_point(point: np.ndarray) -> str:
    """A sagittal-plane point (forward, up) as an MJCF position (y = 0)."""
    return mjcf_numbers(point[0], 0.0, point[1])
