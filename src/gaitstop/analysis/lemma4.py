"""Lemma 4 (thesis §5.4, eq. 119): ψ, the minimum of V over states whose GRF lies on C1.

C1 is the circle of radius R̂ about (0, m g) in the (F_T, F_N) plane. Under
K_B the GRF is a function of the extended state X; if ``V(X) < ψ`` the GRF
stays inside C1, hence inside the friction triangle when C1 is. ψ is found by
IPOPT from several seeded starts on ``min V(X) s.t. ‖F_B(X) − (0, mg)‖² = R̂²``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.control.balancing import BalancingController


@dataclass(frozen=True)
class Lemma4Result:
    """ψ and where it is attained.

    Attributes
    ----------
    psi : float
    minimiser : numpy.ndarray
        The extended state X attaining it.
    circle_inside_triangle : bool
        Whether C1 lies inside the cone cut at F_max.
    clearance : float
        Distance (N) from C1 to the triangle's boundary (negative: it crosses).
    """

    psi: float
    minimiser: np.ndarray
    circle_inside_triangle: bool
    clearance: float


def balancing_grf(controller: BalancingController) -> ca.SX:
    """The GRF under K_B as an expression of the extended state X."""
    twin = controller.twin
    q, v = twin.q, twin.v
    accelerations = controller.expressions["joint_accelerations"]
    com = twin.com
    com_rate = ca.jtimes(com, q, v)
    com_acceleration = ca.jtimes(com_rate, q, v) + ca.mtimes(ca.jacobian(com, q), accelerations)
    model = controller.biped
    return model.total_mass * com_acceleration + ca.DM([0.0, model.total_mass * model.gravity])


def circle_clearance(cone: FrictionCone, centre_force: float, radius: float) -> float:
    """Distance from the circle C1 to the friction triangle's boundary (positive: inside)."""
    return cone.margin(np.array([0.0, centre_force])) - radius


def lemma4(
    controller: BalancingController,
    radius: float,
    P: np.ndarray | None = None,
    starts: int = 12,
    seed: int = 0,
) -> Lemma4Result:
    """ψ = min V on C1 (eq. 119) for the Lyapunov matrix P (default: the controller's).

    Parameters
    ----------
    controller : BalancingController
    radius : float
        R̂ of C1, N.
    P : numpy.ndarray, optional
        Lyapunov matrix (e.g. the thesis's eq. 118) instead of the controller's.
    starts : int
        Seeded random starts of IPOPT.
    seed : int
    """
    model = controller.biped
    X = controller.symbols["X"]
    eta = ca.vertcat(
        controller.expressions["y"], controller.expressions["y1"], controller.expressions["y2"]
    )
    P = controller.lyapunov.P if P is None else P
    V = ca.mtimes([eta.T, ca.DM(P), eta])
    weight = model.total_mass * model.gravity
    force = balancing_grf(controller)
    on_circle = ca.sumsqr(force - ca.DM([0.0, weight])) - radius**2
    solver = ca.nlpsol(
        "lemma4",
        "ipopt",
        {"x": X, "f": V, "g": on_circle},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "max_iter": 500}},
    )
    rng = np.random.default_rng(seed)
    rest = np.concatenate([model.equilibrium, np.zeros(controller.n_extension)])
    best_value, best_point = np.inf, rest
    for _ in range(starts):
        start = rest + np.concatenate(
            [
                0.2 * rng.standard_normal(model.n_links),
                rng.standard_normal(model.n_links),
                rng.standard_normal(controller.n_extension),
            ]
        )
        solution = solver(x0=start, lbg=0.0, ubg=0.0)
        if not solver.stats()["success"]:
            continue
        value = float(solution["f"])
        if value < best_value:
            best_value, best_point = value, np.array(solution["x"]).ravel()
    clearance = circle_clearance(model.friction_cone, weight, radius)
    return Lemma4Result(best_value, best_point, clearance > 0.0, clearance)
