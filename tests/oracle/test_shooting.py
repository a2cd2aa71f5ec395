"""The oracle's multiple-shooting transcription: its model, its nodes, its verdicts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import gaitstop
from gaitstop.errors import SettingError
from gaitstop.oracle import OracleSettings, RecoverabilityOracle
from gaitstop.oracle.shooting import shooting_rate
from gaitstop.sweep.states import post_impact_state

INTERVALS = 50
"""Fewer than the default 200: the properties hold on any grid, and it solves in seconds."""
CLEARANCE_MARGIN = 0.02
"""On so coarse a grid the plan needs room for its tracking: with no margin a cylinder of the
femur or torso, tracked a few mm off the plan, strikes the ground (the outline check)."""


@pytest.fixture(scope="module")
def rabbit():
    return gaitstop.load_biped("rabbit")


@pytest.fixture(scope="module")
def oracle(rabbit):
    settings = OracleSettings(
        transcription="multiple-shooting",
        shooting_intervals=INTERVALS,
        starts=((1.0, "braking"), (4.0 / 3.0, "previous")),
        clearance_margin=CLEARANCE_MARGIN,
    )
    return RecoverabilityOracle(rabbit, settings)


def test_the_shooting_rate_is_pinocchios_forward_dynamics_with_the_actuator_lag(rabbit):
    """f(z, u) from the symbolic twin against ABA (Pinocchio) and τ̇ = a (u − τ)."""
    rate = shooting_rate(rabbit, 30.0)
    n = rabbit.n_links
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = rabbit.equilibrium + rng.uniform(-0.4, 0.4, 2 * n)
        torque, command = rng.uniform(-50, 50, (2, rabbit.n_inputs))
        z_rate = np.asarray(rate(np.r_[x, torque], command)).ravel()
        np.testing.assert_allclose(z_rate[: 2 * n], rabbit.dynamics(x, torque), atol=1e-8)
        np.testing.assert_allclose(z_rate[2 * n :], 30.0 * (command - torque), atol=1e-12)


def test_a_solution_keeps_every_constraint_at_its_nodes_and_integrates_node_to_node(rabbit, oracle):
    """The plan's nodes: RK4 of each node under its held command gives the next node,
    the GRF is the margin inside the cone, torques within their limits, x* at the end."""
    x0 = post_impact_state(rabbit, 0.25, 0)
    z0 = np.r_[x0, np.zeros(rabbit.n_inputs)]
    horizon, margin = 3.0, 5.0
    solution = oracle._solve(z0, horizon, oracle._guess(z0, horizon, "braking"), margin)
    assert solution.success and solution.hold
    n, h = rabbit.n_links, horizon / INTERVALS
    rate = shooting_rate(rabbit, oracle.settings.actuator_bandwidth)
    for z, u, following in zip(
        solution.nodes[:-1], solution.node_commands[:-1], solution.nodes[1:], strict=True
    ):
        k1 = np.asarray(rate(z, u)).ravel()
        k2 = np.asarray(rate(z + h / 2 * k1, u)).ravel()
        k3 = np.asarray(rate(z + h / 2 * k2, u)).ravel()
        k4 = np.asarray(rate(z + h * k3, u)).ravel()
        np.testing.assert_allclose(z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), following, atol=1e-6)
    G, bounds = rabbit.friction_cone.inequalities()
    for z in solution.nodes[1:]:
        force = rabbit.grf(z[: 2 * n], z[2 * n :])
        assert np.all(G @ force <= bounds - margin * np.linalg.norm(G, axis=1) + 1e-4)
    limits = rabbit.torque_limits + 1e-4  # IPOPT relaxes bounds by 1e-8 (scaled)
    assert np.all(np.abs(solution.nodes[:, 2 * n :]) <= limits)
    assert np.all(np.abs(solution.node_commands) <= limits)
    np.testing.assert_allclose(solution.nodes[-1, : 2 * n], rabbit.equilibrium, atol=1e-6)


def test_the_compiled_nlp_iterates_as_casadis_vm(rabbit, oracle):
    """The default, compiled NLP and the VM's from the same start: the same IPOPT path."""
    vm = RecoverabilityOracle(rabbit, replace(oracle.settings, compiled=False))
    z0 = np.r_[post_impact_state(rabbit, 0.5, 1), np.zeros(rabbit.n_inputs)]
    horizon = 3.0
    solutions = [
        each._solve(z0, horizon, each._guess(z0, horizon, "braking"), 5.0) for each in (oracle, vm)
    ]
    assert solutions[0].iterations == solutions[1].iterations
    np.testing.assert_allclose(solutions[0].nodes, solutions[1].nodes, atol=1e-6)


def test_a_shooting_verdict_is_a_tracked_plan_with_held_commands(rabbit, oracle):
    verdict = oracle.verdict(post_impact_state(rabbit, 0.25, 0))
    assert verdict.status == "recoverable"
    plan = verdict.plan
    steps = int(round(3.0 / INTERVALS / plan.period))
    held = plan.commands[: steps * (len(plan.commands) // steps)].reshape(-1, steps, 2)
    assert np.all(held == held[:, :1, :])  # one command per interval


def test_the_transcription_is_checked():
    with pytest.raises(SettingError, match="transcription"):
        OracleSettings(transcription="pseudospectral")
    with pytest.raises(SettingError, match="shooting_intervals"):
        OracleSettings(shooting_intervals=1)
