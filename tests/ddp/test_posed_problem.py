"""The public gaitstop.ddp.Problem: derivatives, both routes against references, bad input."""

import casadi as ca
import numpy as np
import pytest

from gaitstop.ddp import (
    ConstrainedDDP,
    ControlInequality,
    Problem,
    RelaxedBarrier,
    StateInequality,
    chapter4,
)
from gaitstop.ddp.benchmark_problems import initial_controls, inverted_pendulum
from gaitstop.errors import ProblemDefinitionError, SettingError, UnsupportedConstraintError
from helpers import assert_jacobian_matches

X, U = ca.SX.sym("x", 2), ca.SX.sym("u", 1)


def cart_pendulum(**changes):
    """A damped pendulum on ``ẋ = f(x, u)``, RK4, with one inequality of each kind."""
    arguments = dict(
        state_derivative=ca.vertcat(X[1], -9.8 * ca.sin(X[0]) - 0.1 * X[1] + U[0] * ca.cos(X[0])),
        time_step=0.05,
        running_cost=0.1 * ca.sumsqr(X - ca.DM([np.pi, 0])) + ca.log(1 + U[0] ** 2),
        terminal_cost=10 * ca.sumsqr(X - ca.DM([np.pi, 0])) + ca.cos(X[0]) * X[1] ** 2,
        x0=np.zeros(2),
        horizon=6,
        control_bounds=(-5.0, 5.0),
        constraints=(
            StateInequality(ca.vertcat(4.0 - X[1] ** 2, 2.0 + X[0]), alpha=0.2, name="speed"),
            ControlInequality(3.0 - U[0] ** 2 - X[0] * U[0], name="effort"),
        ),
    )
    arguments.update(changes)
    return Problem(X, U, **arguments)


def test_derivatives_match_finite_differences():
    shooting = cart_pendulum().shooting_problem()
    dynamics, running, terminal = shooting.dynamics, shooting.running_cost, shooting.terminal_cost
    rng = np.random.default_rng(71)
    xs, us = rng.normal(size=(3, 2)), rng.normal(size=(3, 1))
    fx, fu = dynamics.derivatives(xs, us)
    costs = running.derivatives(xs, us)
    for i, (x, u) in enumerate(zip(xs, us)):
        assert_jacobian_matches(lambda y, u=u: dynamics.step(y, u), fx[i], x)
        assert_jacobian_matches(lambda w, x=x: dynamics.step(x, w), fu[i], u)
        assert_jacobian_matches(lambda y, u=u: [running.value(y, u)], costs.lx[i][None], x)
        assert_jacobian_matches(lambda w, x=x: [running.value(x, w)], costs.lu[i][None], u)

        def gradients(y, w):
            d = running.derivatives(y[None], w[None])
            return d.lx[0], d.lu[0]

        assert_jacobian_matches(lambda y, u=u: gradients(y, u)[0], costs.lxx[i], x)
        assert_jacobian_matches(lambda w, x=x: gradients(x, w)[1], costs.luu[i], u)
        assert_jacobian_matches(lambda y, u=u: gradients(y, u)[1], costs.lux[i], x)
        gradient, hessian = terminal.derivatives(x)
        assert_jacobian_matches(lambda y: [terminal.value(y)], gradient[None], x)
        assert_jacobian_matches(lambda y: terminal.derivatives(y)[0], hessian, x)
        for constraint in shooting.constraints[1:]:
            x_next = dynamics.step(x, u)
            _, cx, cu = constraint.evaluate(x, u, x_next, fx[i], fu[i])

            def row(y, w, constraint=constraint):
                return constraint.value(y, w, dynamics.step(y, w))

            assert_jacobian_matches(lambda y, u=u, row=row: row(y, u), cx, x)
            assert_jacobian_matches(lambda w, x=x, row=row: row(x, w), cu, u)


def test_euler_dynamics_are_one_euler_step():
    problem = cart_pendulum(integrator="euler", state_derivative=ca.vertcat(X[1], U[0] - X[0]))
    step = problem.shooting_problem().dynamics.step(np.array([0.3, -1.0]), np.array([2.0]))
    np.testing.assert_allclose(step, [0.3 - 0.05, -1.0 + 0.05 * 1.7], atol=1e-15)


def test_python_route_equals_the_hand_built_pendulum_iterate_by_iterate():
    reference = inverted_pendulum(horizon=60)
    controls = initial_controls(reference)
    expected = ConstrainedDDP(reference).solve(controls)
    solution_problem = chapter4.inverted_pendulum(horizon=60)
    solution = solution_problem.solve(initial_controls=controls)
    assert solution.iterations == expected.iterations
    np.testing.assert_allclose(solution.result.costs, expected.costs, rtol=1e-12)
    np.testing.assert_allclose(solution.us, expected.us, atol=1e-12)
    np.testing.assert_allclose(solution.result.feedback, expected.feedback, atol=1e-10)
    assert solution.cost == pytest.approx(expected.cost, rel=1e-12)
    assert solution.constraint_violation == pytest.approx(expected.constraint_violation, abs=1e-12)
    shooting = solution_problem.shooting_problem()
    rows = [
        shooting.constraints[0].value(*node)
        for node in zip(solution.xs, solution.us, solution.xs[1:])
    ]
    assert np.min(rows) < 1e-8, "eq. 57's row of ω < 1 should be active"


def test_compiled_route_equals_the_python_route_on_the_barrier_form():
    problem = cart_pendulum(horizon=15, control_bounds=(-50.0, 50.0))
    barrier = RelaxedBarrier(weight=1e-2, relaxation=0.1)
    controls = np.full((15, 1), 0.1)
    python = problem.solve("python", controls, barrier=barrier)
    compiled = problem.solve("compiled", controls, barrier=barrier)
    assert np.max(np.abs(python.us)) < 50.0, "no bound may be active for the routes to agree"
    assert compiled.iterations == python.iterations
    np.testing.assert_allclose(compiled.result.costs, python.result.costs, rtol=1e-10)
    np.testing.assert_allclose(compiled.us, python.us, atol=1e-8)
    np.testing.assert_allclose(compiled.result.feedback, python.result.feedback, atol=1e-7)
    assert compiled.cost == pytest.approx(python.cost, rel=1e-10)
    assert compiled.cost < compiled.result.cost, "the posed cost is reported without the barrier"


def test_the_compiled_route_refuses_hard_rows():
    with pytest.raises(UnsupportedConstraintError, match="speed.*barrier") as error:
        cart_pendulum().solve("compiled")
    assert error.value.constraint == "speed"


@pytest.mark.parametrize(
    "changes, part",
    [
        ({"x0": [0.0, np.nan]}, "x0"),
        ({"x0": np.zeros(3)}, "x0"),
        ({"running_cost": ca.vertcat(X[0], U[0])}, "running_cost"),
        ({"terminal_cost": X[0] * U[0]}, "terminal_cost"),
        ({"running_cost": X[0] * ca.SX.sym("w")}, "running_cost"),
        ({"next_state": X}, "dynamics"),
        ({"state_derivative": ca.vertcat(X[1], X[0], U[0])}, "state_derivative"),
        ({"time_step": 0.0}, "time_step"),
        ({"integrator": "leapfrog"}, "integrator"),
        ({"horizon": 0}, "horizon"),
        ({"control_bounds": (1.0, -1.0)}, "control_bounds"),
        ({"control_bounds": (np.nan, 1.0)}, "control_bounds lower"),
        ({"constraints": (StateInequality(U, alpha=0.1, name="h"),)}, "h"),
        ({"constraints": (StateInequality(X[1], alpha=0.0, name="h"),)}, "h"),
        ({"constraints": (ControlInequality(X[0], name="g"),)}, "g"),
        ({"constraints": ("x < 1",)}, "constraints"),
    ],
)
def test_bad_input_is_a_typed_error_naming_it(changes, part):
    with pytest.raises(ProblemDefinitionError) as error:
        cart_pendulum(**changes)
    assert error.value.name == part


def test_bad_symbols_and_settings_are_typed_errors():
    with pytest.raises(ProblemDefinitionError, match="state: CasADi SX symbols"):
        Problem(ca.MX.sym("x", 2), U, running_cost=0, terminal_cost=0, x0=np.zeros(2), horizon=3)
    with pytest.raises(ProblemDefinitionError, match="control: .*distinct symbols"):
        cart_pendulum().__class__(
            X, 2 * U, next_state=X, running_cost=0, terminal_cost=0, x0=np.zeros(2), horizon=3
        )
    problem = cart_pendulum()
    with pytest.raises(ProblemDefinitionError, match="initial_controls"):
        problem.solve(initial_controls=np.zeros((5, 1)))
    with pytest.raises(SettingError, match="solver"):
        problem.solve("fortran")
    with pytest.raises(SettingError, match="relaxation"):
        RelaxedBarrier(1e-3, -1.0)
