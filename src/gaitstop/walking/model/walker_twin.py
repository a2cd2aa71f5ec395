"""The walker's symbolic twin: its Lagrangian dynamics in CasADi.

Built from the parameters read out of the pinned Pinocchio model (joint
placements and axes, masses, centres of mass, axial inertias, frames,
gravity), not from the URDF, so that it is an independent computation of the
same robot. The extended coordinates ``q_e = (p_x, p_z, q)`` add the stance
foot's position; the pinned model is ``p = 0``. The gait optimiser uses the
twin's exact derivatives.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from gaitstop.model.planar_chain import SAGITTAL_AXIS


def _rotation(angle: ca.SX) -> ca.SX:
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def _plane(vector: np.ndarray) -> ca.DM:
    return ca.DM([vector[0], vector[2]])


class WalkerTwin:
    """CasADi expressions and functions of a walker's single-support and impact dynamics.

    Parameters
    ----------
    pin_model : pinocchio.Model
        The pinned walker model (:func:`build_walker_model` with ``base="pinned"``):
        a serial chain of revolute joints about ±(0, −1, 0).

    Attributes
    ----------
    q, v : casadi.SX
        Configuration and velocity (n).
    functions : dict of str to casadi.Function
        ``mass_matrix(q)`` (n × n), ``nonlinear_effects(q, v)`` (n),
        ``extended_mass_matrix(q)`` (n + 2), ``swing_foot(q)`` (2),
        ``swing_foot_jacobian(q)`` (2 × (n + 2), extended), ``com(q)`` (2),
        ``com_acceleration(q, v, a)`` (2), ``hip(q)`` (2).
    total_mass, gravity : float
    """

    def __init__(self, pin_model: pin.Model):
        n = pin_model.njoints - 1
        self.q = ca.SX.sym("q", n)
        self.v = ca.SX.sym("v", n)
        acceleration = ca.SX.sym("a", n)
        foot = ca.SX.sym("p", 2)
        foot_velocity = ca.SX.sym("pdot", 2)
        self.gravity = -float(pin_model.gravity.linear[2])
        q_e = ca.vertcat(foot, self.q)
        v_e = ca.vertcat(foot_velocity, self.v)

        origins, angles = [], []
        origin, angle = foot, ca.SX(0)
        for joint in range(1, n + 1):
            origin = origin + ca.mtimes(
                _rotation(angle), _plane(pin_model.jointPlacements[joint].translation)
            )
            direction = float(pin_model.joints[joint].extract().axis @ SAGITTAL_AXIS)
            angle = angle + direction * self.q[joint - 1]
            origins.append(origin)
            angles.append(angle)

        kinetic, potential = ca.SX(0), ca.SX(0)
        weighted_com = ca.SX.zeros(2)
        self.total_mass = 0.0
        for joint in range(1, n + 1):
            inertia = pin_model.inertias[joint]
            centre = origins[joint - 1] + ca.mtimes(
                _rotation(angles[joint - 1]), _plane(inertia.lever)
            )
            centre_velocity = ca.jtimes(centre, q_e, v_e)
            turn_rate = ca.jtimes(angles[joint - 1], q_e, v_e)
            kinetic += 0.5 * inertia.mass * ca.sumsqr(centre_velocity)
            kinetic += 0.5 * float(inertia.inertia[1, 1]) * turn_rate**2
            potential += inertia.mass * self.gravity * centre[1]
            weighted_com += inertia.mass * centre
            self.total_mass += inertia.mass

        def frame_point(name: str) -> ca.SX:
            frame = pin_model.frames[pin_model.getFrameId(name)]
            return origins[frame.parentJoint - 1] + ca.mtimes(
                _rotation(angles[frame.parentJoint - 1]), _plane(frame.placement.translation)
            )

        base = ca.vertcat(foot, foot_velocity)

        def pin_foot(expression: ca.SX) -> ca.SX:
            return ca.substitute(expression, base, ca.DM.zeros(4))

        extended_mass = ca.hessian(kinetic, v_e)[0]
        kinetic_pinned = pin_foot(kinetic)
        potential_pinned = pin_foot(potential)
        momentum = ca.gradient(kinetic_pinned, self.v)
        nonlinear = (
            ca.mtimes(ca.jacobian(momentum, self.q), self.v)
            - ca.gradient(kinetic_pinned, self.q)
            + ca.gradient(potential_pinned, self.q)
        )
        swing = frame_point("swing_foot")
        com = weighted_com / self.total_mass
        com_pinned = pin_foot(com)
        com_velocity = ca.jtimes(com_pinned, self.q, self.v)
        com_acceleration = ca.jtimes(com_velocity, self.q, self.v) + ca.jtimes(
            com_pinned, self.q, acceleration
        )
        q, v = self.q, self.v
        self.functions = {
            "mass_matrix": ca.Function("mass_matrix", [q], [pin_foot(extended_mass)[2:, 2:]]),
            "nonlinear_effects": ca.Function("nonlinear_effects", [q, v], [nonlinear]),
            "extended_mass_matrix": ca.Function(
                "extended_mass_matrix", [q], [pin_foot(extended_mass)]
            ),
            "swing_foot": ca.Function("swing_foot", [q], [pin_foot(swing)]),
            "swing_foot_jacobian": ca.Function(
                "swing_foot_jacobian", [q], [pin_foot(ca.jacobian(swing, q_e))]
            ),
            "com": ca.Function("com", [q], [com_pinned]),
            "com_acceleration": ca.Function(
                "com_acceleration", [q, v, acceleration], [com_acceleration]
            ),
            "hip": ca.Function("hip", [q], [pin_foot(frame_point("hip"))]),
        }

    def evaluate(self, name: str, *arguments: np.ndarray) -> np.ndarray:
        """Evaluate function ``name`` numerically, as a numpy array."""
        return np.array(self.functions[name](*arguments))
