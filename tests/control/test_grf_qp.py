"""K_G: its command keeps the predicted GRF inside the cone, and the prediction holds."""

import numpy as np
import pytest

from gaitstop.control.balancing import BalancingController
from gaitstop.control.grf_qp import GRFController, predict_grf, tightened_cone
from gaitstop.model.actuator import ActuatorModel
from gaitstop.sim.plant import PinnedFootPlant

PERIOD = 1e-3


@pytest.mark.parametrize("bandwidth", [30.0, np.inf])
def test_kg_keeps_the_next_grf_inside_and_points_inwards(models, bandwidth):
    """Nagumo (eq. 79) in discrete time: from states whose GRF is near a face, K_G's
    command keeps the plant's next GRF inside the tightened cone whenever the QP is feasible."""
    model = models["rabbit"]
    actuators = ActuatorModel(bandwidth, model.torque_limits)
    margin = 5.0
    controller = GRFController(model, actuators, PERIOD, margin)
    balancing = BalancingController(model)
    plant = PinnedFootPlant(model, actuators)
    G, h = tightened_cone(model.friction_cone, margin)
    rng = np.random.default_rng(70)
    feasible = 0
    for _ in range(40):
        x = model.equilibrium + np.concatenate(
            [0.3 * rng.standard_normal(3), 1.5 * rng.standard_normal(3)]
        )
        torque = rng.uniform(-60.0, 60.0, 2)
        grf = model.grf(x, torque)
        if not model.friction_cone.contains(grf) or model.friction_cone.margin(grf) > 30.0:
            continue
        xi = np.zeros(1)
        step = balancing.step(x, xi)
        prediction = predict_grf(model, actuators, x, torque, PERIOD)
        solution = controller.solve(
            prediction, torque, step.torque, balancing.lyapunov_rate(x, xi), step.lyapunov, np.inf
        )
        if solution.torque is None:
            continue
        feasible += 1
        assert np.all(G @ solution.predicted_grf <= h + 1e-6)
        assert np.all(np.abs(solution.torque) <= model.torque_limits + 1e-9)
        plant.reset(x, torque)
        state = plant.step(solution.torque, PERIOD)
        assert model.friction_cone.margin(state.grf) > 0.5 * margin
        np.testing.assert_allclose(state.grf, solution.predicted_grf, atol=2.0)
    assert feasible >= 5


def test_kg_returns_the_balancing_torque_when_it_is_admissible(models):
    model = models["rabbit"]
    actuators = ActuatorModel(30.0, model.torque_limits)
    controller = GRFController(model, actuators, PERIOD, 5.0)
    balancing = BalancingController(model)
    x = model.equilibrium + np.array([0.05, -0.05, 0.02, 0.1, -0.1, 0.1])
    xi = np.zeros(1)
    step = balancing.step(x, xi)
    prediction = predict_grf(model, actuators, x, np.zeros(2), PERIOD)
    solution = controller.solve(
        prediction, np.zeros(2), step.torque, balancing.lyapunov_rate(x, xi), step.lyapunov, np.inf
    )
    np.testing.assert_allclose(solution.torque, step.torque, atol=1e-6)


def test_kg_respects_the_lyapunov_budget(models):
    model = models["rabbit"]
    actuators = ActuatorModel(np.inf, model.torque_limits)
    controller = GRFController(model, actuators, PERIOD, 5.0)
    balancing = BalancingController(model)
    rng = np.random.default_rng(71)
    checked = 0
    for _ in range(30):
        x = model.equilibrium + np.concatenate(
            [0.2 * rng.standard_normal(3), rng.standard_normal(3)]
        )
        xi = np.zeros(1)
        step = balancing.step(x, xi)
        offset, gain = balancing.lyapunov_rate(x, xi)
        prediction = predict_grf(model, actuators, x, np.zeros(2), PERIOD)
        growth = -0.5
        solution = controller.solve(
            prediction, np.zeros(2), step.torque, (offset, gain), step.lyapunov, growth
        )
        if solution.torque is None:
            continue
        checked += 1
        assert offset + gain @ solution.torque <= growth * step.lyapunov + 1e-6
    assert checked >= 5
