"""The compiled iLQR against the Python reference DDP, and its cost models."""

import casadi as ca
import numpy as np
import pytest

from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc_problem import PlannerWeights, standing_problem
from gaitstop.ddp import ConstrainedDDP, SolverOptions
from gaitstop.ddp.casadi_problem import (
    CasadiProblem,
    banded_barrier,
    gauss_newton_cost,
    relaxed_barrier,
)
from gaitstop.ddp.compiled_ilqr import CompiledILQR
from gaitstop.model.actuator import default_actuators

UNBOUNDED = np.full(1, np.inf)


def pendulum(horizon=40, time_step=0.05):
    """Swing-up of a damped pendulum with a barrier on its speed (bounds never active)."""
    z, u = ca.SX.sym("z", 2), ca.SX.sym("u", 1)
    field = ca.Function("f", [z, u], [ca.vertcat(z[1], -9.8 * ca.sin(z[0]) - 0.1 * z[1] + u[0])])
    k1 = field(z, u)
    k2 = field(z + time_step / 2 * k1, u)
    k3 = field(z + time_step / 2 * k2, u)
    k4 = field(z + time_step * k3, u)
    next_state = z + time_step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    target = ca.DM([np.pi, 0.0])
    running = gauss_newton_cost(
        [z, u],
        ca.vertcat(z - target, u),
        time_step * np.array([0.1, 0.01, 0.01]),
        rows=ca.vertcat(3.0 - z[1]),
        barrier_weight=1e-3,
        relaxation=0.5,
    )
    terminal = gauss_newton_cost([z], z - target, np.array([10.0, 1.0]))
    return CasadiProblem(
        z, u, next_state, running, terminal, horizon, -UNBOUNDED, UNBOUNDED, time_step=time_step
    )


@pytest.fixture(scope="module")
def pendulum_problem():
    return pendulum()


def test_compiled_iterates_equal_the_python_reference(pendulum_problem):
    x0, controls = np.zeros(2), np.zeros((pendulum_problem.horizon, 1))
    compiled = CompiledILQR(pendulum_problem).solve(x0, controls)
    reference = ConstrainedDDP(pendulum_problem.shooting_problem(x0)).solve(controls)
    assert compiled.status == reference.status
    assert compiled.iterations == reference.iterations
    np.testing.assert_allclose(compiled.costs, reference.costs, rtol=1e-10)
    np.testing.assert_allclose(compiled.us, reference.us, atol=1e-8)
    np.testing.assert_allclose(compiled.feedback, reference.feedback, atol=1e-7)


def test_generated_c_equals_the_casadi_virtual_machine(pendulum_problem):
    x0 = np.array([0.3, -0.5])
    xs = np.zeros((pendulum_problem.horizon + 1, 2))
    us = np.full((pendulum_problem.horizon, 1), 0.7)
    results = [
        CompiledILQR(pendulum_problem, compile=flag).iterate(x0, xs, us, None, 0.5)
        for flag in (True, False)
    ]
    for name in ("xs", "feedforward", "feedback"):
        np.testing.assert_allclose(
            getattr(results[0], name), getattr(results[1], name), rtol=1e-12, atol=1e-12
        )
    solvers = [CompiledILQR(pendulum_problem, compile=flag) for flag in (True, False)]
    passes = [solver.candidate(solver.iterate(x0, xs, us, None, 0.5), 3) for solver in solvers]
    np.testing.assert_allclose(passes[0][0], passes[1][0], rtol=1e-12, atol=1e-12)
    assert passes[0][2] == pytest.approx(passes[1][2], rel=1e-12)


def test_standing_problem_iterates_equal_the_reference(models):
    rabbit = models["rabbit"]
    actuators = default_actuators(rabbit)
    margins = uncertainty_margins(rabbit)
    problem = standing_problem(rabbit, actuators, margins, 8, 0.02, PlannerWeights())
    z0 = np.concatenate([rabbit.equilibrium, rabbit.equilibrium_input])
    z0[:3] += [0.03, -0.05, 0.04]
    controls = np.tile(rabbit.equilibrium_input, (8, 1))
    options = SolverOptions(max_iterations=4)
    compiled = CompiledILQR(problem, options).solve(z0, controls, parameters=np.array([0.02]))
    reference = ConstrainedDDP(problem.shooting_problem(z0, np.array([0.02])), options).solve(
        controls
    )
    assert np.all(np.abs(compiled.us) < actuators.torque_limits)
    np.testing.assert_allclose(compiled.costs, reference.costs, rtol=1e-9)
    np.testing.assert_allclose(compiled.xs, reference.xs, atol=1e-9)


def test_multiple_shooting_closes_the_defects_of_a_straight_line_guess(pendulum_problem):
    solver = CompiledILQR(pendulum_problem)
    N = pendulum_problem.horizon
    x0 = np.zeros(2)
    share = np.linspace(0.0, 1.0, N + 1)[:, None]
    xs, us = share * np.array([np.pi, 0.0]), np.zeros((N, 1))
    first = solver.iterate(x0, xs, us, None, 1.0, multiple_shooting=True)
    assert first.defect > 0.1
    accepted = solver.accept(first)
    assert accepted is not None
    accepted_xs, accepted_us, accepted_cost = first.candidates[accepted]
    assert np.isfinite(accepted_cost)
    step = solver.steps[accepted]
    following = solver.iterate(
        x0,
        accepted_xs,
        accepted_us,
        first.feedback,
        1.0,
        multiple_shooting=True,
    )
    assert following.defect <= (1.0 - step) * first.defect + 1e-9


def test_an_indefinite_control_hessian_is_reported():
    z, u = ca.SX.sym("z", 1), ca.SX.sym("u", 1)
    running = (
        -(u[0] ** 2),
        [ca.SX(0.0), -2 * u],
        [[ca.SX(0.0), ca.SX(0.0)], [ca.SX(0.0), ca.SX(-2.0)]],
    )
    terminal = gauss_newton_cost([z], z, np.ones(1))
    problem = CasadiProblem(z, u, z + u, running, terminal, 3, -UNBOUNDED, UNBOUNDED)
    solver = CompiledILQR(problem, compile=False)
    xs, us = np.zeros((4, 1)), np.zeros((3, 1))
    assert not solver.iterate(np.zeros(1), xs, us, None, 0.0).positive_definite
    assert solver.iterate(np.zeros(1), xs, us, None, 10.0).positive_definite


def test_relaxed_barrier_is_twice_continuously_differentiable():
    c = ca.SX.sym("c")
    value, slope, curvature = relaxed_barrier(c, 0.1)
    evaluate = ca.Function("barrier", [c], [value, slope, curvature])
    for point in (0.1 - 1e-7, 0.1 + 1e-7, -0.5, 0.05, 0.4):
        v, s, k = (float(a) for a in evaluate(point))
        h = 1e-6
        assert s == pytest.approx(
            (float(evaluate(point + h)[0]) - float(evaluate(point - h)[0])) / (2 * h), rel=1e-5
        )
        assert k == pytest.approx(
            (float(evaluate(point + h)[1]) - float(evaluate(point - h)[1])) / (2 * h), rel=1e-4
        )
    below, above = evaluate(0.1 - 1e-9), evaluate(0.1 + 1e-9)
    for left, right in zip(below, above):
        assert float(left) == pytest.approx(float(right), rel=1e-6)


def test_banded_barrier_is_smooth_convex_and_vanishes_above_its_band():
    c = ca.SX.sym("c")
    band = 0.4
    value, slope, curvature = banded_barrier(c, 0.1, np.array([band]))
    evaluate = ca.Function("banded", [c], [value, slope, curvature])
    full = ca.Function("barrier", [c], list(relaxed_barrier(c, 0.1)))
    h = 1e-6
    for point in (-0.3, 0.05, 0.1 + 1e-7, 0.25, band - 1e-3):
        v, s, k = (float(a) for a in evaluate(point))
        assert s == pytest.approx(
            (float(evaluate(point + h)[0]) - float(evaluate(point - h)[0])) / (2 * h), rel=1e-5
        )
        assert k == pytest.approx(
            (float(evaluate(point + h)[1]) - float(evaluate(point - h)[1])) / (2 * h), rel=1e-4
        )
        assert v > 0.0 and s < 0.0 and k > 0.0
    for point in (band, band + 1e-3, 2.0):
        assert all(float(a) == 0.0 for a in evaluate(point))
    for left, right in zip(evaluate(band - 1e-9), evaluate(band)):
        assert float(left) == pytest.approx(float(right), abs=1e-6)
    # below the band its slope is the barrier's, less at most 2 / b
    for point in (0.0, 0.1, 0.2, 0.3):
        difference = float(evaluate(point)[1]) - float(full(point)[1])
        assert 0.0 <= difference <= 2.0 / band


def test_banded_cost_leaves_the_target_to_the_quadratic_cost():
    z = ca.SX.sym("z", 2)
    rows = ca.vertcat(0.5 + z[0] - z[1] ** 2, 0.05 + z[1])
    centre = np.array([0.5, 0.05])
    plain = gauss_newton_cost([z], z, np.ones(2))
    banded = gauss_newton_cost([z], z, np.ones(2), rows, 10.0, 0.1, centre, banded=True)
    recentred = gauss_newton_cost([z], z, np.ones(2), rows, 10.0, 0.1, centre)
    at = ca.Function("at", [z], [banded[1][0], banded[2][0][0], recentred[2][0][0]])
    gradient, hessian, recentred_hessian = (np.array(a) for a in at(np.zeros(2)))
    np.testing.assert_allclose(gradient.ravel(), 0.0, atol=1e-12)
    # the row with room (0.5 > 2 delta) adds no curvature, the one without stays recentred
    row_curvature = np.array(ca.Function("J", [z], [ca.jacobian(rows, z)])(np.zeros(2)))
    expected = np.eye(2) + 10.0 * (1 / 0.1**2) * np.outer(row_curvature[1], row_curvature[1])
    np.testing.assert_allclose(hessian, expected, rtol=1e-9)
    assert recentred_hessian[0, 0] > hessian[0, 0] + 10.0
    assert float(ca.Function("v", [z], [plain[0]])(np.zeros(2))) == 0.0


def test_gauss_newton_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    z, u = ca.SX.sym("z", 3), ca.SX.sym("u", 2)
    residuals = ca.vertcat(ca.sin(z[0]) * u[0], z[1] ** 2 - u[1], z[2] + u[0] * u[1])
    rows = ca.vertcat(1.0 - z[0] ** 2 - u[1] ** 2, 0.5 + z[1] * u[0])
    cost, gradient, hessian = gauss_newton_cost(
        [z, u], residuals, np.array([1.0, 2.0, 0.5]), rows, 0.3, 0.2, centre=np.array([0.9, 0.4])
    )
    functions = ca.Function("c", [z, u], [cost, *gradient, hessian[0][0], hessian[1][1]])
    for _ in range(5):
        zv, uv = rng.normal(size=3) * 0.5, rng.normal(size=2) * 0.5
        _, gz, gu, hzz, huu = (np.array(a) for a in functions(zv, uv))
        step = 1e-6
        for index in range(3):
            e = np.zeros(3)
            e[index] = step
            fd = (float(functions(zv + e, uv)[0]) - float(functions(zv - e, uv)[0])) / (2 * step)
            assert gz.ravel()[index] == pytest.approx(fd, rel=1e-5, abs=1e-8)
        for index in range(2):
            e = np.zeros(2)
            e[index] = step
            fd = (float(functions(zv, uv + e)[0]) - float(functions(zv, uv - e)[0])) / (2 * step)
            assert gu.ravel()[index] == pytest.approx(fd, rel=1e-5, abs=1e-8)
        assert np.all(np.linalg.eigvalsh(hzz) > -1e-12)
        assert np.all(np.linalg.eigvalsh(huu) > -1e-12)
