"""The legged robots of example-robot-data, each with the one call that loads it.

``EXAMPLE_ROBOTS`` maps an example-robot-data name to the keyword arguments of
:func:`gaitstop.load_biped` its URDF needs: at most the foot frames, a posture
name from its SRDF, the contact and, for ``human``, its up axis. Quadrupeds
stand on their hind pair (the front legs locked at the posture, merged into
the body); the humanoids whose foot frame is a sole stand on flat feet.
"""

from __future__ import annotations

from pathlib import Path

from gaitstop.errors import NotUrdfError
from gaitstop.model.catalogue import example_robot_data_file
from gaitstop.model.loader import load_biped
from gaitstop.model.standing_model import StandingModel

EXAMPLE_ROBOTS: dict[str, dict] = {
    "bolt": {"posture": "standing"},
    "talos": {
        "foot_frame": "left_sole_link",
        "swing_foot_frame": "right_sole_link",
        "posture": "half_sitting",
        "contact": "flat",
    },
    "romeo": {"posture": "half_sitting", "contact": "flat"},
    "icub": {
        "foot_frame": "l_sole",
        "swing_foot_frame": "r_sole",
        "posture": "half_sitting",
        "contact": "flat",
    },
    "g1": {
        "foot_frame": "left_ankle_roll_link",
        "swing_foot_frame": "right_ankle_roll_link",
        "contact": "flat",
    },
    "alexander": {
        "foot_frame": "LEFT_FOOT",
        "swing_foot_frame": "RIGHT_FOOT",
        "posture": "default",
        "contact": "flat",
    },
    # its SRDF's half_sitting bends the knees to 0.873 rad, beyond the URDF's 0.7 rad limit;
    # its feet have no geometry and its foot frames sit at the ankles: point feet
    "simple_humanoid": {"foot_frame": "l_ankle", "swing_foot_frame": "r_ankle"},
    # its foot frames sit at the ankles (the ankle joints lie on the foot point): point feet
    "human": {"foot_frame": "left_foot", "swing_foot_frame": "right_foot", "up_axis": "y"},
    "solo8": {"foot_frame": "HL_FOOT", "swing_foot_frame": "HR_FOOT", "posture": "standing"},
    "solo12": {"foot_frame": "HL_FOOT", "swing_foot_frame": "HR_FOOT", "posture": "standing"},
    "a1": {"foot_frame": "RL_foot", "swing_foot_frame": "RR_foot", "posture": "standing"},
    "go1": {"foot_frame": "RL_foot", "swing_foot_frame": "RR_foot", "posture": "standing"},
    "go2": {"foot_frame": "RL_foot", "swing_foot_frame": "RR_foot", "posture": "standing"},
    "anymal": {"foot_frame": "LH_FOOT", "swing_foot_frame": "RH_FOOT", "posture": "standing"},
    "anymal_c": {"foot_frame": "LH_FOOT", "swing_foot_frame": "RH_FOOT", "posture": "standing"},
    "hyq": {"foot_frame": "lh_foot", "swing_foot_frame": "rh_foot", "posture": "standing"},
    "double_pendulum": {},
}
"""example-robot-data name → keyword arguments of :func:`gaitstop.load_biped`."""

QUADRUPEDS = ("solo8", "solo12", "a1", "go1", "go2", "anymal", "anymal_c", "hyq")
HUMANOIDS = ("talos", "romeo", "icub", "g1", "alexander", "simple_humanoid", "human")
FLAT_FEET = tuple(name for name in HUMANOIDS if EXAMPLE_ROBOTS[name].get("contact") == "flat")
"""The humanoids standing on flat feet (the others, and every other robot, stand on point
or ball feet, or, the double pendulum, on a pivot)."""


URDF_FILES = {
    "bolt": "bolt_description/robots/bolt.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "icub": "icub_description/robots/icub.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "alexander": "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
    "simple_humanoid": "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "human": "human_description/robots/human.urdf",
    "solo8": "solo_description/robots/solo.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "a1": "a1_description/urdf/a1.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
}
"""Each catalogued robot's URDF inside example-robot-data's ``robots/`` folder (the files
its Python loaders use; the data package is read directly, without them)."""
ROBOTS_FOLDER = "cmeel.prefix/share/example-robot-data/robots"


def example_robot_urdf(name: str) -> Path:
    """The URDF file example-robot-data installs for catalogued robot ``name`` (no network).

    Raises
    ------
    NotUrdfError
        The name is not in the catalogue, or example-robot-data lacks the file.
    """
    if name not in URDF_FILES:
        raise NotUrdfError(name, f"not in gaitstop's catalogue {sorted(URDF_FILES)}")
    path = example_robot_data_file(f"{ROBOTS_FOLDER}/{URDF_FILES[name]}")
    if not path.is_file():
        raise NotUrdfError(str(path), "example-robot-data does not ship this file")
    return path


def load_example_robot(name: str, **options) -> StandingModel:
    """:func:`gaitstop.load_biped` on an example-robot-data robot with its catalogue call.

    ``options`` override or add to the catalogue's keyword arguments.
    """
    if name not in EXAMPLE_ROBOTS:
        raise NotUrdfError(name, f"not in gaitstop's catalogue {sorted(EXAMPLE_ROBOTS)}")
    return load_biped(example_robot_urdf(name), **{**EXAMPLE_ROBOTS[name], **options})
