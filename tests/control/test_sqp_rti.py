"""The SQP-RTI planner: its linearisation against finite differences, and a QP step that
keeps every linearised row and bound at the nodes."""

import casadi as ca
import numpy as np
import pytest

from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import standing_rows, terminal_factor
from gaitstop.control.sqp_rti import RealTimeSQP, SQPSettings
from gaitstop.errors import SettingError
from gaitstop.model.actuator import default_actuators


@pytest.fixture(scope="module")
def planner(models):
    rabbit = models["rabbit"]
    settings = MPCSettings.for_robot(rabbit)
    pieces = standing_rows(
        rabbit, default_actuators(rabbit), uncertainty_margins(rabbit), settings.weights
    )
    factor = terminal_factor(pieces, settings.intervals[-1], settings.weights)
    rows = ca.vertcat(pieces.cone_rows, pieces.limit_rows, pieces.clearance_rows)
    step = ca.Function("step", [pieces.z, pieces.u, pieces.interval], [pieces.next_state, rows])
    return RealTimeSQP(pieces, factor, np.asarray(settings.intervals)), step


def _warm_start(sqp, seed, spread):
    rng = np.random.default_rng(seed)
    N = sqp.horizon
    xs = sqp.z_star + spread * rng.standard_normal((N + 1, sqp.nz))
    us = sqp.u_star + 10.0 * spread * rng.standard_normal((N, sqp.nu))
    return xs, us


def test_the_linearisation_is_the_derivative_of_the_step_and_the_rows(planner):
    sqp, step = planner
    xs, us = _warm_start(sqp, 3, 0.1)
    linear = sqp.linearise(xs, us)
    rng = np.random.default_rng(4)
    for k in (0, 7, sqp.horizon - 1):
        direction_z, direction_u = rng.standard_normal(sqp.nz), rng.standard_normal(sqp.nu)
        epsilon = 1e-6
        after, rows_after = step(
            xs[k] + epsilon * direction_z, us[k] + epsilon * direction_u, sqp.intervals[k]
        )
        before, rows_before = step(
            xs[k] - epsilon * direction_z, us[k] - epsilon * direction_u, sqp.intervals[k]
        )
        finite = (np.array(after) - np.array(before)).ravel() / (2 * epsilon)
        analytic = linear.A[k] @ direction_z + linear.B[k] @ direction_u
        np.testing.assert_allclose(analytic, finite, rtol=1e-5, atol=1e-6)
        nominal = np.array(step(xs[k], us[k], sqp.intervals[k])[0]).ravel()
        np.testing.assert_allclose(linear.next_states[k], nominal, rtol=1e-12, atol=1e-12)
        if k >= 1:  # rows are those of nodes 1..N
            row_after = np.array(step(xs[k] + epsilon * direction_z, us[k], 0.01)[1]).ravel()
            row_before = np.array(step(xs[k] - epsilon * direction_z, us[k], 0.01)[1]).ravel()
            finite_rows = (row_after - row_before) / (2 * epsilon)
            np.testing.assert_allclose(
                linear.row_jacobians[k - 1] @ direction_z, finite_rows, rtol=1e-5, atol=1e-6
            )


def test_a_step_keeps_every_linearised_row_and_bound(planner):
    """Where the QP needs no slack, every row of nodes 1..N holds for the linearised
    dynamics, the commands stay inside the torque limits and the first node is the state."""
    sqp, _ = planner
    sqp.reset()
    kept = 0
    for seed in range(6):
        xs, us = _warm_start(sqp, seed, 0.02)
        z = xs[0] + 0.01
        linear = sqp.linearise(xs, us)
        result = sqp.iterate(z, xs, us)
        assert result.solved
        np.testing.assert_allclose(result.xs[0], z, atol=1e-7)
        assert np.all(np.abs(result.us) <= sqp.limits + 1e-6)
        dz, du = result.xs - xs, result.us - us
        predicted = linear.next_states + np.einsum("kij,kj->ki", linear.A, dz[:-1])
        predicted += np.einsum("kij,kj->ki", linear.B, du)
        np.testing.assert_allclose(result.xs[1:], predicted, atol=1e-6)
        rows = linear.rows + np.einsum("kij,kj->ki", linear.row_jacobians, dz[1:])
        if result.violation < 1e-8:
            kept += 1
            assert rows.min() >= -1e-6
        assert np.all(np.isfinite(result.gains))
    assert kept >= 3


def test_the_equilibrium_is_its_own_plan(planner):
    sqp, _ = planner
    sqp.reset()
    N = sqp.horizon
    xs, us = np.tile(sqp.z_star, (N + 1, 1)), np.tile(sqp.u_star, (N, 1))
    result = sqp.iterate(sqp.z_star, xs, us)
    np.testing.assert_allclose(result.xs, xs, atol=1e-6)
    np.testing.assert_allclose(result.us, us, atol=1e-5)
    assert result.violation < 1e-8 and result.cost < 1e-8


def test_sqp_settings_are_checked():
    with pytest.raises(SettingError, match="violation_weight"):
        SQPSettings(violation_weight=0.0)
    with pytest.raises(SettingError, match="max_iterations"):
        SQPSettings(max_iterations=0)
