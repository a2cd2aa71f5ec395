"""K_D on the compiled iLQR: its problem's derivatives, and the switching controller using it."""

import numpy as np
import pytest

import gaitstop
from gaitstop.control.compiled_fallback import fallback_casadi_problem
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel, default_actuators


def test_fallback_costs_have_the_gradients_of_their_values(models):
    rabbit = models["rabbit"]
    problem = fallback_casadi_problem(rabbit, default_actuators(rabbit), 1e-3, 5, 2.5, 1e-6)
    rng = np.random.default_rng(5)
    target = rabbit.equilibrium + 0.05 * rng.normal(size=6)
    for _ in range(3):
        z = np.concatenate([rabbit.equilibrium + 0.1 * rng.normal(size=6), rng.normal(size=2)])
        u = 20.0 * rng.normal(size=2)
        node = problem.node(z, u, target)
        gradient_z, gradient_u = np.array(node[4]).ravel(), np.array(node[5]).ravel()
        step = 1e-6
        for index in range(z.size):
            e = np.zeros(z.size)
            e[index] = step
            fd = (
                float(problem.running_cost(z + e, u, target))
                - float(problem.running_cost(z - e, u, target))
            ) / (2 * step)
            assert gradient_z[index] == pytest.approx(fd, rel=1e-4, abs=1e-7)
        for index in range(u.size):
            e = np.zeros(u.size)
            e[index] = step
            fd = (
                float(problem.running_cost(z, u + e, target))
                - float(problem.running_cost(z, u - e, target))
            ) / (2 * step)
            assert gradient_u[index] == pytest.approx(fd, rel=1e-4, abs=1e-9)
        assert np.all(np.linalg.eigvalsh(np.array(node[6])) > -1e-12)


def test_switching_with_the_compiled_fallback_keeps_the_cone(models):
    rabbit = models["rabbit"]
    x0 = gaitstop.scenario_state("hard", rabbit)
    settings = gaitstop.SwitchingSettings(ddp_solver="compiled")
    result = gaitstop.stabilize(rabbit, x0, controller="switching", settings=settings, duration=0.6)
    assert result.outcome == "timeout" and not result.events
    assert np.min(result.cone_margin) > 0.0
    assert result.log.activations["K_D"] >= 1
    assert all(a.status == "converged" for a in result.log.ddp_activations)
    assert result.log.theorem4_holds()


def test_the_compiled_fallback_needs_filtered_actuators(models):
    rabbit = models["rabbit"]
    with pytest.raises(SettingError, match="ddp_solver"):
        gaitstop.make_controller(
            rabbit,
            "switching",
            actuators=ActuatorModel(np.inf, rabbit.torque_limits),
            ddp_solver="compiled",
        )
    with pytest.raises(SettingError, match="ddp_solver"):
        gaitstop.SwitchingSettings(ddp_solver="fast")
