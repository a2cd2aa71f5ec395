"""The MPC's terminal cost: the LQR cost-to-go of the running cost's own expansion at x*."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import running_cost, standing_rows, terminal_factor
from gaitstop.model.actuator import default_actuators


@pytest.fixture(scope="module", params=["acrobot", "rabbit"])
def planner_pieces(request, models):
    biped = models[request.param]
    settings = MPCSettings.for_robot(biped)
    pieces = standing_rows(
        biped, default_actuators(biped), uncertainty_margins(biped), settings.weights
    )
    return (
        pieces,
        # the terminal LQR prices the recentred barriers (banded ones have no curvature at x*)
        dataclasses.replace(settings.weights, terminal_barriers=True, banded_barriers=False),
        float(settings.intervals[-1]),
    )


def _cost_to_go(pieces, weights, h):
    factor = terminal_factor(pieces, h, weights)
    return factor @ factor.T


def _value_hessian(function, point, step=1e-4):
    """Central second differences of a scalar function's values."""
    size = point.size
    hessian = np.zeros((size, size))
    basis = np.eye(size) * step
    for i in range(size):
        for j in range(i, size):
            corners = [
                function(point + si * basis[i] + sj * basis[j])
                for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1))
            ]
            hessian[i, j] = hessian[j, i] = (corners[0] - corners[1] - corners[2] + corners[3]) / (
                4 * step**2
            )
    return hessian


def test_the_terminal_lqr_prices_the_running_cost_as_its_values_do(planner_pieces):
    # The cost-to-go solves the Riccati equation of the stage cost h·L whose
    # second derivatives are taken here from L's values alone (finite
    # differences of the running cost with its barriers), not from the
    # Gauss-Newton Hessian the planner builds.
    pieces, weights, h = planner_pieces
    (cost, _, _), _, _ = running_cost(pieces, weights)
    value = ca.Function("L", [pieces.z, pieces.u], [cost])
    nz = pieces.z.numel()
    point = np.concatenate([pieces.z_star, pieces.u_star])
    hessian = _value_hessian(lambda w: float(value(w[:nz], w[nz:])), point)
    Q, S, R = hessian[:nz, :nz], hessian[:nz, nz:], hessian[nz:, nz:]
    Q += np.diag(np.r_[np.zeros(nz - pieces.u.numel()), np.full(pieces.u.numel(), 1e-6)])
    jacobians = ca.Function(
        "AB",
        [pieces.z, pieces.u, pieces.interval],
        [ca.jacobian(pieces.next_state, pieces.z), ca.jacobian(pieces.next_state, pieces.u)],
    )
    A, B = (np.array(J) for J in jacobians(pieces.z_star, pieces.u_star, h))
    P = _cost_to_go(pieces, weights, h)
    coupling = A.T @ P @ B + h * S
    riccati = h * Q + A.T @ P @ A - coupling @ np.linalg.solve(h * R + B.T @ P @ B, coupling.T)
    assert np.linalg.norm(riccati - P) < 1e-3 * np.linalg.norm(P)


def test_pricing_the_barriers_raises_the_cost_to_go_in_every_direction(planner_pieces):
    pieces, weights, h = planner_pieces
    with_barriers = _cost_to_go(pieces, weights, h)
    quadratic = _cost_to_go(pieces, dataclasses.replace(weights, terminal_barriers=False), h)
    difference = np.linalg.eigvalsh(
        0.5 * (with_barriers - quadratic + (with_barriers - quadratic).T)
    )
    assert difference.min() > -1e-6 * np.abs(with_barriers).max()
    # the actuators' torque τ, free in the quadratic weights, is priced by the cone
    torque = slice(pieces.z.numel() - pieces.u.numel(), None)
    assert np.all(np.diag(with_barriers)[torque] > 10.0 * np.diag(quadratic)[torque])


def test_banded_barriers_leave_x_star_to_the_quadratic_weights(planner_pieces):
    # Every row of RABBIT's and the acrobot's plans has room at x*, so banded
    # barriers add nothing there: the running cost's Hessian at (z*, u*) is the
    # residuals' weights alone, while the recentred barriers add their curvature.
    pieces, weights, _ = planner_pieces
    point = (pieces.z_star, pieces.u_star)

    def hessian_at_target(chosen):
        (_, gradient, hessian), _, _ = running_cost(pieces, chosen)
        blocks = ca.Function("H", [pieces.z, pieces.u], [*gradient, hessian[0][0], hessian[1][1]])
        return [np.array(block) for block in blocks(*point)]

    gz, gu, hzz, huu = hessian_at_target(dataclasses.replace(weights, banded_barriers=True))
    m = pieces.u.numel()
    chain = pieces.z.numel() - m  # (q, q̇): the actual torques have no weight
    quadratic = pieces.running_weights
    np.testing.assert_allclose(np.r_[gz.ravel(), gu.ravel()], 0.0, atol=1e-9)
    np.testing.assert_allclose(hzz, np.diag(np.r_[quadratic[:chain], np.zeros(m)]), atol=1e-9)
    np.testing.assert_allclose(huu, np.diag(quadratic[-m:] / pieces.scale**2), rtol=1e-9)
    _, _, recentred_zz, _ = hessian_at_target(weights)  # the fixture's: recentred
    assert np.trace(recentred_zz) > np.trace(hzz) * 1.01
