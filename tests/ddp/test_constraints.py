"""The eq. 57 rows of a state constraint under each reading of α, and the seeded starts."""

import dataclasses

import numpy as np
import pytest

from gaitstop.ddp.benchmark_problems import (
    car_three_obstacles,
    initial_controls,
    inverted_pendulum,
    seeded_starts,
    with_alpha_reading,
)
from gaitstop.ddp.constraints import ALPHA_READINGS, StateConstraint
from gaitstop.ddp.peers import symbolic_row
from helpers import assert_jacobian_matches


def _nodes(problem, count, seed):
    """Seeded (x, u) pairs away from the constraints' singular points, moving (v > 0)."""
    rng = np.random.default_rng(seed)
    nx, nu = problem.dynamics.state_dimension, problem.dynamics.control_dimension
    for _ in range(count):
        x = rng.standard_normal(nx)
        x[-1] = abs(x[-1]) + 0.5
        yield x, 0.3 * rng.standard_normal(nu)


def _state_constraints(problem):
    return [c for c in problem.constraints if isinstance(c, StateConstraint)]


@pytest.mark.parametrize("reading", ALPHA_READINGS)
@pytest.mark.parametrize("make", [inverted_pendulum, car_three_obstacles])
def test_each_reading_row_and_derivatives_match_finite_differences(reading, make):
    problem = with_alpha_reading(make(horizon=3), reading)
    dynamics = problem.dynamics
    for constraint in _state_constraints(problem):
        assert constraint.reading == reading
        for x, u in _nodes(problem, 3, seed=57):
            fx, fu = dynamics.derivatives(x[None], u[None])
            value, cx, cu = constraint.evaluate(x, u, dynamics.step(x, u), fx[0], fu[0])

            def row(y, w, constraint=constraint):
                return constraint.value(y, w, dynamics.step(y, w))

            np.testing.assert_allclose(value, row(x, u), rtol=1e-12, atol=1e-12)
            assert_jacobian_matches(lambda y, u=u, row=row: row(y, u), cx, x, tolerance=1e-6)
            assert_jacobian_matches(lambda w, x=x, row=row: row(x, w), cu, u, tolerance=1e-6)


@pytest.mark.parametrize("make", [inverted_pendulum, car_three_obstacles])
def test_default_reading_is_eq_57_per_step(make):
    problem = make(horizon=3)
    dynamics = problem.dynamics
    for constraint in _state_constraints(problem):
        assert constraint.reading == "per_step"
        for x, u in _nodes(problem, 3, seed=58):
            x_next = dynamics.step(x, u)
            h = np.atleast_1d(constraint.function(x))
            expected = constraint.state_jacobian(x) @ (x_next - x) + constraint.alpha * h
            np.testing.assert_allclose(constraint.value(x, u, x_next), expected, rtol=1e-14)


def test_readings_relate_as_documented():
    problem = car_three_obstacles(horizon=3)
    dynamics = problem.dynamics
    per_step, per_second, difference = (
        _state_constraints(with_alpha_reading(problem, reading))
        for reading in ("per_step", "per_second", "difference")
    )
    for x, u in _nodes(problem, 3, seed=59):
        x_next = dynamics.step(x, u)
        for a, b, c in zip(per_step, per_second, difference):
            slower = dataclasses.replace(a, alpha=a.alpha * dynamics.time_step)
            np.testing.assert_allclose(b.value(x, u, x_next), slower.value(x, u, x_next))
            # convex h: the exact one-step change is at least its linearisation
            assert np.all(c.value(x, u, x_next) >= a.value(x, u, x_next) - 1e-12)
            hard = dataclasses.replace(c, alpha=1.0)
            np.testing.assert_allclose(hard.value(x, u, x_next), c.function(x_next))


def test_unknown_reading_and_per_second_without_time_step_are_rejected():
    constraint = _state_constraints(inverted_pendulum(horizon=3))[0]
    with pytest.raises(ValueError, match="reading"):
        dataclasses.replace(constraint, reading="per_minute")
    with pytest.raises(ValueError, match="time step"):
        dataclasses.replace(constraint, reading="per_second")


def test_seeded_starts_are_reproducible_and_distinct():
    problem = car_three_obstacles(horizon=5)
    first, again = seeded_starts(problem, 4), seeded_starts(problem, 4)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(first[0], initial_controls(problem, seed=0))
    assert len({a.tobytes() for a in first}) == 4


@pytest.mark.parametrize("reading", ALPHA_READINGS)
def test_ipopt_poses_the_same_row_as_the_solver(reading):
    problem = with_alpha_reading(car_three_obstacles(horizon=3), reading)
    nx = problem.dynamics.state_dimension
    for constraint in _state_constraints(problem):
        symbolic = symbolic_row(constraint, nx)
        for x, u in _nodes(problem, 2, seed=60):
            x_next = problem.dynamics.step(x, u)
            np.testing.assert_allclose(
                np.array(symbolic(x, x_next)).ravel(), constraint.value(x, u, x_next), rtol=1e-12
            )
