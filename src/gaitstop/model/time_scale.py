"""A standing robot's own time scale, to carry gains tuned on RABBIT to any robot.

The controllers' default gains were tuned on RABBIT. An inverted pendulum of
height ℓ has the time scale T = √(ℓ/g); two robots with the same shape but
different sizes behave alike when time is measured in T. So a rate (a pole,
1/s) is multiplied by λ = T_RABBIT / T and a duration divided by it. On
RABBIT λ is exactly 1 (the reference value below is RABBIT's own, bit for
bit, which a test checks), so its gains are the tuned ones unchanged.
"""

from __future__ import annotations

import math

from gaitstop.model.actuator import THESIS_BANDWIDTH
from gaitstop.model.standing_model import StandingModel

REFERENCE_TIME_SCALE = float.fromhex("0x1.11b32fa83e028p-2")
"""RABBIT's √(ℓ/g), s: ℓ = 0.700125 m centre-of-mass height at x*, g = 9.8 m/s²."""


def time_scale(biped: StandingModel) -> float:
    """T = √(ℓ/g), s, with ℓ the centre of mass height at the upright equilibrium."""
    return math.sqrt(biped.com_height / biped.gravity)


def speed_ratio(biped: StandingModel) -> float:
    """λ = T_RABBIT / T: how much faster the robot's own dynamics are than RABBIT's."""
    return REFERENCE_TIME_SCALE / time_scale(biped)


def planning_ratio(biped: StandingModel, actuator_bandwidth: float = THESIS_BANDWIDTH) -> float:
    """min(λ, a / a_RABBIT): how much faster than RABBIT's the slower of the robot's two
    time scales is, its body's √(ℓ/g) and its actuators' 1/a.

    A plan must see both through: a horizon carried by λ alone shrinks on a small robot
    below what its actuators (as slow as RABBIT's by default) need to move the torque.
    Ideal actuators (a = ∞) leave λ.
    """
    return min(speed_ratio(biped), actuator_bandwidth / THESIS_BANDWIDTH)
