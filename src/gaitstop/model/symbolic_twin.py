"""The symbolic twin: the planar chain's dynamics in CasADi (notes §4).

Built from the parameters read out of the Pinocchio model (joint placements,
masses, centres of mass, axial inertias, gravity), not from a YAML, so that it
is an independent computation of the same robot. Pinocchio gives first
derivatives only; the twin's expressions can be differentiated to any order,
which the balancing controller's Lie derivatives need.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin


def _rotation(angle: ca.SX) -> ca.SX:
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


class SymbolicTwin:
    """CasADi expressions and compiled functions of a standing chain's dynamics.

    Parameters
    ----------
    pin_model : pinocchio.Model
        A fixed-base planar chain as built by
        :func:`gaitstop.model.planar_chain.build_fixed_base_model`.
    actuated_pivot : bool
        Whether the pivot is driven too (a flat foot's ankle): u has n
        entries, the pivot's first; else n − 1.

    Attributes
    ----------
    q, v, u : casadi.SX
        Symbols of the configuration (n), velocity (n) and torques (n − 1, or n).
    D : casadi.SX
        Inertia matrix D(q) (eq. 4).
    n : casadi.SX
        Nonlinear effects H(q, q̇) + G(q).
    com : casadi.SX
        Centre of mass (horizontal, vertical) relative to the foot.
    conjugate_momentum : casadi.SX
        σ = D[0, :] q̇, the angular momentum about the foot (notes §4).
    acceleration : casadi.SX
        q̈ = D⁻¹(B u − n).
    grf : casadi.SX
        (F_T, F_N) = m c̈ − m g (eq. 26).
    functions : dict of str to casadi.Function
        The above compiled: ``mass_matrix(q)``, ``nonlinear_effects(q, v)``,
        ``com(q)``, ``conjugate_momentum(q, v)``, ``acceleration(q, v, u)``,
        ``grf(q, v, u)``.
    """

    def __init__(self, pin_model: pin.Model, actuated_pivot: bool = False):
        n_links = pin_model.njoints - 1
        self.q = ca.SX.sym("q", n_links)
        self.v = ca.SX.sym("v", n_links)
        self.u = ca.SX.sym("u", n_links if actuated_pivot else n_links - 1)
        gravity = -float(pin_model.gravity.linear[2])

        joint = ca.SX.zeros(2)
        angle = ca.SX(0)
        kinetic = ca.SX(0)
        potential = ca.SX(0)
        weighted_com = ca.SX.zeros(2)
        total_mass = 0.0
        for index in range(n_links):
            placement = pin_model.jointPlacements[index + 1].translation
            joint = joint + ca.mtimes(_rotation(angle), ca.DM([placement[0], placement[2]]))
            angle = angle + self.q[index]
            inertia = pin_model.inertias[index + 1]
            lever = inertia.lever
            centre = joint + ca.mtimes(_rotation(angle), ca.DM([lever[0], lever[2]]))
            centre_velocity = ca.jtimes(centre, self.q, self.v)
            angular_velocity = ca.sum1(self.v[: index + 1])
            kinetic += 0.5 * inertia.mass * ca.sumsqr(centre_velocity)
            kinetic += 0.5 * float(inertia.inertia[1, 1]) * angular_velocity**2
            potential += inertia.mass * gravity * centre[1]
            weighted_com += inertia.mass * centre
            total_mass += inertia.mass

        momentum = ca.gradient(kinetic, self.v)
        self.D = ca.jacobian(momentum, self.v)
        self.n = (
            ca.mtimes(ca.jacobian(momentum, self.q), self.v)
            - ca.gradient(kinetic, self.q)
            + ca.gradient(potential, self.q)
        )
        self.com = weighted_com / total_mass
        self.conjugate_momentum = ca.mtimes(self.D[0, :], self.v)
        torques = self.u if actuated_pivot else ca.vertcat(ca.SX(0), self.u)
        self.acceleration = ca.solve(self.D, torques - self.n)
        com_velocity = ca.jtimes(self.com, self.q, self.v)
        com_acceleration = ca.jtimes(com_velocity, self.q, self.v) + ca.mtimes(
            ca.jacobian(self.com, self.q), self.acceleration
        )
        self.grf = total_mass * com_acceleration + ca.DM([0.0, total_mass * gravity])

        q, v, u = self.q, self.v, self.u
        self.functions = {
            "mass_matrix": ca.Function("mass_matrix", [q], [self.D]),
            "nonlinear_effects": ca.Function("nonlinear_effects", [q, v], [self.n]),
            "com": ca.Function("com", [q], [self.com]),
            "conjugate_momentum": ca.Function(
                "conjugate_momentum", [q, v], [self.conjugate_momentum]
            ),
            "acceleration": ca.Function("acceleration", [q, v, u], [self.acceleration]),
            "grf": ca.Function("grf", [q, v, u], [self.grf]),
        }

    def evaluate(self, name: str, *arguments: np.ndarray) -> np.ndarray:
        """Evaluate compiled function ``name`` numerically and return a numpy array."""
        return np.array(self.functions[name](*arguments)).squeeze()
