"""Blocked regions, the LARC and Lemma 4 against independent computations."""

import casadi as ca
import numpy as np
import pytest

from gaitstop.analysis import blocked_regions, larc, lemma4
from gaitstop.analysis.blocked import grf_offset_quadratic_form
from gaitstop.analysis.larc import BracketDistribution, lie_bracket
from gaitstop.analysis.lemma4 import balancing_grf
from gaitstop.contact import is_blocked
from gaitstop.control.balancing import BalancingController
from helpers import finite_difference_jacobian


@pytest.mark.parametrize("name", ["acrobot", "rabbit"])
def test_blocked_regions_match_pointwise_classification_and_sampling(models, name):
    model = models[name]
    n = model.n_links
    q = model.equilibrium[:n] + 0.1
    rng = np.random.default_rng(80)
    velocities = rng.uniform(-8.0, 8.0, size=(300, n))
    blocked = blocked_regions(model, q, velocities)
    assert 0 < blocked.sum() < blocked.size
    for v, verdict in zip(velocities, blocked):
        assert verdict == is_blocked(model, np.concatenate([q, v]))
    torques = rng.uniform(-1.0, 1.0, size=(2000, model.n_inputs)) * model.torque_limits
    for v in velocities[blocked][:10]:
        x = np.concatenate([q, v])
        assert not any(model.friction_cone.contains(model.grf(x, u)) for u in torques)


def test_grf_offset_is_exactly_quadratic_in_velocity(models):
    model = models["rabbit"]
    q = np.array([1.2, 0.4, -0.3])
    b0, M = grf_offset_quadratic_form(model, q)
    rng = np.random.default_rng(81)
    for v in rng.standard_normal((5, 3)) * 3.0:
        expected = model.grf_affine(np.concatenate([q, v]))[1]
        np.testing.assert_allclose(b0 + np.einsum("i,kij,j->k", v, M, v), expected, atol=1e-9)


def test_lie_bracket_matches_finite_differences():
    x = ca.SX.sym("x", 3)
    X = ca.vertcat(ca.sin(x[1]), x[0] * x[2], x[2] ** 2)
    Y = ca.vertcat(x[2], ca.cos(x[0]), x[0] * x[1])
    bracket = ca.Function("b", [x], [lie_bracket(X, Y, x)])
    fX = ca.Function("X", [x], [X])
    fY = ca.Function("Y", [x], [Y])
    point = np.array([0.3, -0.7, 1.1])
    DX = finite_difference_jacobian(lambda p: np.array(fX(p)).ravel(), point)
    DY = finite_difference_jacobian(lambda p: np.array(fY(p)).ravel(), point)
    expected = DY @ np.array(fX(point)).ravel() - DX @ np.array(fY(point)).ravel()
    np.testing.assert_allclose(np.array(bracket(point)).ravel(), expected, atol=1e-8)


def test_larc_of_a_controllable_linear_system_is_its_kalman_rank():
    rng = np.random.default_rng(82)
    A = rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 1))
    x = ca.SX.sym("x", 4)
    distribution = BracketDistribution(x, ca.mtimes(ca.DM(A), x), ca.DM(B), order=3)
    result = distribution.evaluate(rng.standard_normal(4))
    kalman = np.linalg.matrix_rank(np.hstack([np.linalg.matrix_power(A, i) @ B for i in range(4)]))
    assert result.rank == kalman == 4 and result.full_rank
    uncontrollable = BracketDistribution(
        x,
        ca.mtimes(ca.DM(np.diag([1.0, 2.0, 3.0, 4.0])), x),
        ca.DM([[1.0], [1.0], [0.0], [0.0]]),
        order=3,
    )
    assert uncontrollable.evaluate(np.ones(4)).rank == 2


def test_larc_rank_drops_where_known():
    """ȧ = b, ḃ = a u: g = (0, a), [f, g] = (−a, b); rank 2, 1 at a = 0, 0 at the origin."""
    state = ca.SX.sym("s", 2)
    drift = ca.vertcat(state[1], 0)
    inputs = ca.vertcat(0, state[0])
    distribution = BracketDistribution(state, drift, inputs, order=1)
    assert distribution.evaluate(np.array([1.0, 0.3])).rank == 2
    assert distribution.evaluate(np.array([0.0, 0.3])).rank == 1
    assert distribution.evaluate(np.array([0.0, 0.0])).rank == 0


def test_rabbit_larc_order_two_drops_only_at_rest(models):
    rabbit = models["rabbit"]
    q = rabbit.equilibrium[:3] + np.array([0.1, -0.2, 0.15])
    assert larc(rabbit, np.concatenate([q, [0.4, -0.3, 0.2]]), order=2).full_rank
    assert larc(rabbit, np.concatenate([q, np.zeros(3)]), order=2).rank == 5


def test_lemma4_psi_is_the_sampled_minimum_on_the_circle(models):
    rabbit = models["rabbit"]
    controller = BalancingController(rabbit)
    radius = 84.67
    result = lemma4(controller, radius, starts=12)
    assert result.psi <= lemma4(controller, radius, starts=4).psi
    assert result.circle_inside_triangle and result.clearance > 0
    force = ca.Function("F", [controller.symbols["X"]], [balancing_grf(controller)])
    weight = rabbit.total_mass * rabbit.gravity
    rest = np.concatenate([rabbit.equilibrium, np.zeros(1)])
    rng = np.random.default_rng(83)
    sampled = []
    for _ in range(300):
        direction = rng.standard_normal(7)
        low, high = 0.0, 1.0
        while (
            np.linalg.norm(np.array(force(rest + high * direction)).ravel() - [0, weight]) < radius
        ):
            high *= 2.0
        for _ in range(50):
            middle = 0.5 * (low + high)
            inside = (
                np.linalg.norm(np.array(force(rest + middle * direction)).ravel() - [0, weight])
                < radius
            )
            low, high = (middle, high) if inside else (low, middle)
        point = rest + high * direction
        sampled.append(controller.step(point[:6], point[6:]).lyapunov)
    assert 0.0 < result.psi <= min(sampled) + 1e-6
    on_circle = np.array(force(result.minimiser)).ravel() - [0, weight]
    assert np.linalg.norm(on_circle) == pytest.approx(radius, rel=1e-6)
