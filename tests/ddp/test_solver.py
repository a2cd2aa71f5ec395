"""The constrained DDP solver on small problems with known answers."""

from dataclasses import dataclass

import numpy as np
import proxsuite
import pytest

from gaitstop.ddp import ConstrainedDDP, ControlBounds, ShootingProblem, SolverOptions, Status
from gaitstop.ddp.benchmark_problems import (
    CarDynamics,
    PendulumDynamics,
    QuadraticCost,
    car_one_obstacle,
    car_three_obstacles,
    initial_controls,
    inverted_pendulum,
)
from gaitstop.ddp.box_qp import solve_box_qp
from gaitstop.ddp.inner_box import inner_box
from gaitstop.ddp.polytope_qp import PolytopeQP
from helpers import assert_jacobian_matches, finite_difference_jacobian


@dataclass(frozen=True)
class LinearDynamics:
    """``x⁺ = A x + B u``."""

    A: np.ndarray
    B: np.ndarray
    time_step: float = 0.1

    @property
    def state_dimension(self):
        return self.A.shape[0]

    @property
    def control_dimension(self):
        return self.B.shape[1]

    def step(self, x, u):
        return self.A @ x + self.B @ u

    def derivatives(self, xs, us):
        n = xs.shape[0]
        return np.broadcast_to(self.A, (n, *self.A.shape)), np.broadcast_to(
            self.B, (n, *self.B.shape)
        )


def _linear_quadratic_problem(horizon=20, bounds=None):
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    cost = QuadraticCost(np.array([1.0, 0.1]), np.array([0.01]), np.zeros(2))
    terminal = QuadraticCost(np.array([100.0, 10.0]), np.zeros(1), np.zeros(2))
    constraints = () if bounds is None else (ControlBounds(-bounds, bounds),)
    return ShootingProblem(
        LinearDynamics(A, B), cost, terminal, np.array([1.0, 0.0]), horizon, constraints
    )


def _riccati_controls(problem):
    dynamics = problem.dynamics
    A, B = dynamics.A, dynamics.B
    Q = np.diag(problem.running_cost.state_weights)
    R = np.diag(problem.running_cost.control_weights)
    P = np.diag(problem.terminal_cost.state_weights)
    gains = []
    for _ in range(problem.horizon):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
        gains.append(K)
    x, us = problem.x0, []
    for K in reversed(gains):
        u = -K @ x
        us.append(u)
        x = A @ x + B @ u
    return np.array(us)


def test_one_iteration_equals_the_riccati_solution():
    problem = _linear_quadratic_problem()
    solver = ConstrainedDDP(
        problem, SolverOptions(regularisation_initial=0.0, regularisation_min=0.0)
    )
    result = solver.solve(np.zeros((problem.horizon, 1)))
    np.testing.assert_allclose(result.us, _riccati_controls(problem), atol=1e-10)
    assert result.costs[1] == pytest.approx(result.cost, abs=1e-12)
    assert result.status is Status.CONVERGED


def test_box_qp_matches_proxsuite_on_random_instances():
    rng = np.random.default_rng(50)
    for _ in range(50):
        n = int(rng.integers(1, 5))
        M = rng.standard_normal((n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        g = 3.0 * rng.standard_normal(n)
        lower = -rng.uniform(0.1, 2.0, n)
        upper = rng.uniform(0.1, 2.0, n)
        solution = solve_box_qp(H, g, lower, upper)
        qp = proxsuite.proxqp.dense.QP(n, 0, n)
        qp.settings.eps_abs = 1e-12
        qp.init(H, g, None, None, np.eye(n), lower, upper)
        qp.solve()
        np.testing.assert_allclose(solution.x, qp.results.x, atol=1e-6)
        assert np.all(solution.x >= lower - 1e-12) and np.all(solution.x <= upper + 1e-12)


def test_polytope_qp_is_exact_on_its_active_set():
    rng = np.random.default_rng(51)
    workspace = PolytopeQP(2, 5)
    for _ in range(30):
        M = rng.standard_normal((2, 2))
        H = M @ M.T + 0.1 * np.eye(2)
        g = 3.0 * rng.standard_normal(2)
        C = rng.standard_normal((5, 2))
        d = rng.uniform(0.1, 1.0, 5)
        solution = workspace.solve(H, g, C, d)
        assert solution.success
        assert np.all(C @ solution.x <= d + 1e-9)
        gradient = H @ solution.x + g
        # KKT: the gradient is a non-negative combination of active row normals.
        active = C[solution.active]
        multipliers = np.linalg.lstsq(active.T, -gradient, rcond=None)[0] if active.size else []
        np.testing.assert_allclose(
            active.T @ multipliers if active.size else 0.0, -gradient, atol=1e-7
        )
        assert np.all(np.asarray(multipliers) >= -1e-7)


def test_inner_box_lies_inside_the_polytope():
    rng = np.random.default_rng(52)
    for _ in range(100):
        G = rng.standard_normal((4, 2))
        g = rng.uniform(0.0, 1.0, 4)
        a, b = inner_box(G, g, -np.ones(2), np.ones(2))
        corners = np.array([[a[0], a[1]], [a[0], b[1]], [b[0], a[1]], [b[0], b[1]]])
        assert np.all(corners @ G.T <= g + 1e-12)
        assert np.all(a <= 0.0) and np.all(b >= 0.0)


def test_control_bounded_linear_problem_respects_its_bounds():
    problem = _linear_quadratic_problem(bounds=np.array([2.0]))
    result = ConstrainedDDP(problem).solve(np.zeros((problem.horizon, 1)))
    assert result.converged
    assert np.max(np.abs(result.us)) <= 2.0 + 1e-12
    assert np.max(np.abs(result.us)) == pytest.approx(2.0)


@pytest.mark.parametrize("variant", ["box", "polytope"])
def test_pendulum_constraint_holds_at_convergence(variant):
    problem = inverted_pendulum(horizon=150)
    result = ConstrainedDDP(problem, SolverOptions(variant=variant)).solve(
        initial_controls(problem)
    )
    assert result.converged, result.message
    assert np.max(result.xs[:, 1]) < 1.0
    assert result.constraint_violation <= 1e-6
    assert abs(result.xs[-1, 0]) < 0.05
    unconstrained = ShootingProblem(
        problem.dynamics, problem.running_cost, problem.terminal_cost, problem.x0, problem.horizon
    )
    free = ConstrainedDDP(unconstrained).solve(initial_controls(problem))
    assert np.max(free.xs[:, 1]) > 1.0, "the constraint should be active on this problem"
    assert free.cost < result.cost


def test_car_obstacle_constraints_hold_on_a_short_horizon():
    problem = car_three_obstacles(horizon=60)
    result = ConstrainedDDP(problem).solve(initial_controls(problem))
    assert result.status in (Status.CONVERGED, Status.MAX_ITERATIONS)
    assert result.constraint_violation <= 1e-6
    for constraint in problem.constraints[:3]:
        assert min(constraint.function(x)[0] for x in result.xs) >= 0.0


def _check_dynamics_derivatives(dynamics, x, u):
    fx, fu = dynamics.derivatives(x[None], u[None])
    assert_jacobian_matches(lambda y: dynamics.step(y, u), fx[0], x)
    assert_jacobian_matches(lambda w: dynamics.step(x, w), fu[0], u)
    fxx, fux, fuu = dynamics.second_derivatives(x[None], u[None])
    assert_jacobian_matches(lambda y: dynamics.derivatives(y[None], u[None])[0][0], fxx[0], x)
    assert_jacobian_matches(lambda y: dynamics.derivatives(y[None], u[None])[1][0], fux[0], x)
    assert_jacobian_matches(lambda w: dynamics.derivatives(x[None], w[None])[1][0], fuu[0], u)


@pytest.mark.parametrize("dynamics", [PendulumDynamics(), CarDynamics()])
def test_dynamics_derivatives_match_finite_differences(dynamics):
    rng = np.random.default_rng(53)
    for _ in range(5):
        x = rng.standard_normal(dynamics.state_dimension)
        u = 0.5 * rng.standard_normal(dynamics.control_dimension)
        _check_dynamics_derivatives(dynamics, x, u)


@pytest.mark.parametrize("make", [inverted_pendulum, car_one_obstacle, car_three_obstacles])
def test_cost_derivatives_match_finite_differences(make):
    problem = make(horizon=3)
    rng = np.random.default_rng(54)
    x = rng.standard_normal(problem.x0.size)
    u = 0.5 * rng.standard_normal(problem.dynamics.control_dimension)
    cost = problem.running_cost
    d = cost.derivatives(x[None], u[None])
    assert_jacobian_matches(lambda y: np.atleast_1d(cost.value(y, u)), d.lx[0][None], x)
    assert_jacobian_matches(lambda w: np.atleast_1d(cost.value(x, w)), d.lu[0][None], u)
    assert_jacobian_matches(lambda y: cost.derivatives(y[None], u[None]).lx[0], d.lxx[0], x)
    assert_jacobian_matches(lambda w: cost.derivatives(x[None], w[None]).lu[0], d.luu[0], u)
    gradient, hessian = problem.terminal_cost.derivatives(x)
    assert_jacobian_matches(
        lambda y: np.atleast_1d(problem.terminal_cost.value(y)), gradient[None], x
    )
    assert_jacobian_matches(lambda y: problem.terminal_cost.derivatives(y)[0], hessian, x)


def test_state_constraint_row_jacobians_match_finite_differences():
    problem = car_one_obstacle(horizon=3)
    constraint = problem.constraints[0]
    dynamics = problem.dynamics
    x = np.array([-0.5, -1.0, 0.3, 1.5])
    u = np.array([0.2, 1.0])
    fx, fu = dynamics.derivatives(x[None], u[None])
    value, cx, cu = constraint.evaluate(x, u, dynamics.step(x, u), fx[0], fu[0])
    assert value == pytest.approx(constraint.value(x, u, dynamics.step(x, u)))

    def row(y, w):
        return constraint.value(y, w, dynamics.step(y, w))

    np.testing.assert_allclose(cx, finite_difference_jacobian(lambda y: row(y, u), x), atol=1e-7)
    np.testing.assert_allclose(cu, finite_difference_jacobian(lambda w: row(x, w), u), atol=1e-7)


def test_infeasible_start_is_a_status():
    problem = inverted_pendulum(horizon=20)
    problem.x0 = np.array([-np.pi, 1.5])
    result = ConstrainedDDP(problem).solve(initial_controls(problem))
    assert result.status is Status.INFEASIBLE_START
    assert "omega" in result.message


def test_diverging_rollout_is_a_status():
    problem = car_one_obstacle(horizon=20)
    problem.constraints = ()
    controls = np.tile([0.5, 1e4], (20, 1))
    result = ConstrainedDDP(problem).solve(controls)
    assert result.status is Status.DIVERGED
    assert not result.converged


def test_unknown_options_are_rejected():
    with pytest.raises(ValueError, match="variant"):
        SolverOptions(variant="boxy")
    with pytest.raises(ValueError, match="regularisation"):
        SolverOptions(regularisation="tikhonov")
