"""The MPC's multipliers on its kinematic rows: the problem they change, their update and shift."""

import numpy as np
import pytest

import gaitstop
from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.mpc_problem import PlannerWeights, held_rows, standing_problem, standing_rows
from gaitstop.control.multipliers import RowMultipliers
from gaitstop.errors import SettingError
from gaitstop.model.actuator import default_actuators
from gaitstop.model.symbolic_twin import SymbolicTwin

HORIZON = 6


@pytest.fixture(scope="module")
def acrobot(models):
    return models["acrobot"]


@pytest.fixture(scope="module")
def problems(acrobot):
    """The acrobot's recovery problem without and with multipliers, and its rows."""
    actuators, margins = default_actuators(acrobot), uncertainty_margins(acrobot)
    twin = SymbolicTwin(acrobot.pin_model)
    weights = PlannerWeights()
    plain = standing_problem(acrobot, actuators, margins, HORIZON, 0.04, weights, twin)
    held = standing_problem(
        acrobot, actuators, margins, HORIZON, 0.04, weights, twin, multipliers=True
    )
    pieces = standing_rows(acrobot, actuators, margins, weights, twin)
    return plain, held, pieces


def _point(acrobot):
    z = np.concatenate([acrobot.equilibrium, acrobot.equilibrium_input])
    z[: acrobot.n_links] += [-0.9, 1.4]  # leaning, the tip near the ground
    z[acrobot.n_links :] += 0.3
    return z, acrobot.equilibrium_input + 2.0


def test_without_multipliers_the_problem_is_the_barriers_one(acrobot, problems):
    plain, held, pieces = problems
    z, u = _point(acrobot)
    rows = held_rows(pieces)[0].numel()
    assert held.np == 1 + rows and plain.np == 1
    for a, b in zip(plain.node(z, u, 0.01), held.node(z, u, np.r_[0.01, np.zeros(rows)])):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        float(plain.terminal_cost(z, 0.04)),
        float(held.terminal_cost(z, np.r_[0.04, np.zeros(rows)])),
    )


def test_a_held_row_adds_its_multiplier_times_its_gradient(acrobot, problems):
    """The running cost's gradient changes by −h Σ (λ − ρ c) ∇c over the rows λ holds."""
    plain, held, pieces = problems
    z, u = _point(acrobot)
    import casadi as ca

    running, _, _ = held_rows(pieces)
    rows = ca.Function("rows", [pieces.z], [running])
    jacobian = np.array(ca.Function("J", [pieces.z], [ca.jacobian(running, pieces.z)])(z))
    values = np.array(rows(z)).ravel()
    multipliers = np.full(values.size, 50.0)
    h, penalty = 0.01, PlannerWeights().multiplier_penalty
    lz_plain = np.array(plain.node(z, u, h)[4]).ravel()
    lz_held = np.array(held.node(z, u, np.r_[h, multipliers])[4]).ravel()
    holding = multipliers - penalty * values > 0.0
    expected = -h * jacobian[holding].T @ (multipliers - penalty * values)[holding]
    np.testing.assert_allclose(lz_held - lz_plain, expected, rtol=1e-9, atol=1e-9)


def test_the_rows_at_the_nodes_are_the_clearance_of_the_chain(acrobot, problems):
    _, _, pieces = problems
    multipliers = RowMultipliers(pieces, HORIZON, 1e4)
    z, u = _point(acrobot)
    xs = np.tile(z, (HORIZON + 1, 1))
    xs[:, 0] += np.linspace(0.0, 0.3, HORIZON + 1)
    rows = multipliers.rows(xs, np.tile(u, (HORIZON, 1)))
    assert rows.shape == (HORIZON + 1, multipliers.size)
    clearance = PlannerWeights().clearance
    # the elbow's ±π range leads (two rows; node N holds no range), then the elbow's height
    # over the tip's upright height, less the clearance
    np.testing.assert_allclose(rows[:-1, :2], [[z[1] + np.pi, np.pi - z[1]]] * HORIZON)
    elbows = [acrobot.joint_heights(xs[k, : acrobot.n_links])[1] for k in (0, HORIZON)]
    heights = [elbow / (rows[k, 2] + clearance) for elbow, k in zip(elbows, (0, HORIZON))]
    assert elbows[0] != pytest.approx(elbows[1], rel=0.05)
    assert heights[0] == pytest.approx(heights[1], rel=1e-9)
    assert heights[0] > acrobot.joint_heights(acrobot.equilibrium[: acrobot.n_links])[1]


def test_multipliers_follow_their_nodes_and_hold_what_a_plan_crosses(acrobot, problems):
    _, _, pieces = problems
    multipliers = RowMultipliers(pieces, HORIZON, 100.0)
    last = np.arange((HORIZON + 1) * multipliers.size, dtype=float).reshape(HORIZON + 1, -1)
    interval = np.array([0, 0, 1, 2, 4, 5])
    beyond = np.array([False] * 5 + [True])
    shifted = multipliers.shifted(last, interval, beyond)
    np.testing.assert_array_equal(shifted[:5], last[interval[:5]])
    assert not shifted[5].any()
    np.testing.assert_array_equal(shifted[-1], last[-1])
    z, u = _point(acrobot)
    xs, us = np.tile(z, (HORIZON + 1, 1)), np.tile(u, (HORIZON, 1))
    rows = multipliers.rows(xs, us)
    updated = multipliers.updated(np.zeros_like(rows), xs, us)
    np.testing.assert_allclose(updated, np.clip(-100.0 * rows, 0.0, 100.0))


def test_the_mpc_with_multipliers_carries_them_with_its_plan(acrobot):
    with pytest.raises(SettingError, match="constraints"):
        MPCSettings(constraints="hard")
    with pytest.raises(SettingError, match="multiplier_penalty"):
        PlannerWeights(multiplier_penalty=0.0)
    mpc = gaitstop.make_controller(acrobot, "mpc", constraints="multipliers")
    x0 = gaitstop.scenario_state("mild", acrobot)
    gaitstop.simulate(acrobot, mpc, x0, duration=0.05)
    held = mpc.plan.multipliers
    assert held.shape == (mpc.settings.horizon + 1, mpc.multipliers.size)
    assert np.all(held >= 0.0) and np.all(held <= mpc.settings.weights.multiplier_penalty)
    plain = gaitstop.make_controller(acrobot, "mpc")
    assert plain.multipliers is None and plain.plan is None
