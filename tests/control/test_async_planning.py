"""The MPC's planner beside the loop: a plan is used only after its compute time, and the
loop never waits for a planner thread."""

import re
import time

import numpy as np
import pytest

import gaitstop
from gaitstop.errors import SettingError
from gaitstop.sweep.states import post_impact_state

PERIOD = 1e-3


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


def _slowed(controller, seconds: float):
    """The controller with every replan taking at least ``seconds`` longer."""
    improve = controller._improve

    def slow(z, reference, parameters):
        time.sleep(seconds)
        return improve(z, reference, parameters)

    controller._improve = slow
    return controller


def test_a_simulated_plan_is_used_only_after_its_compute_time(rabbit):
    slow = 0.03  # far above any step of a loaded machine, so only counting it could reach it
    controller = _slowed(gaitstop.make_controller(rabbit, "mpc", planning="simulated"), slow)
    x0 = post_impact_state(rabbit, 0.5, 0)
    result = gaitstop.simulate(rabbit, controller, x0, duration=0.25)
    activations = controller.log.ddp_activations
    assert len(activations) >= 5
    for activation in activations:
        used = float(re.search(r"used from t = ([0-9.]+) s", activation.status).group(1))
        assert used >= activation.time + activation.solve_time - 0.5 * PERIOD
        assert used >= activation.time + PERIOD - 1e-9
    # The loop is charged for its own work only: the steps that asked for a plan would
    # each take the 30 ms sleep if it were counted.
    assert np.sum(result.step_times >= slow) < len(activations) / 2


def test_the_loop_never_waits_for_a_planner_thread(rabbit):
    """A planner that sleeps 50 ms per replan leaves every control step far shorter than
    that (the first commands come from the planner's LQR, then its plans)."""
    controller = _slowed(gaitstop.make_controller(rabbit, "mpc", planning="thread"), 0.05)
    x = rabbit.equilibrium + np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    controller.reset(x, rabbit.equilibrium_input)
    longest, t = 0.0, 0.0
    deadline = time.perf_counter() + 0.4
    while time.perf_counter() < deadline:
        started = time.perf_counter()
        command = controller.command(t, x)
        longest = max(longest, time.perf_counter() - started)
        assert np.all(np.isfinite(command))
        t += PERIOD
        time.sleep(PERIOD / 2)
    assert longest < 0.025
    adopted = [a for a in controller.log.ddp_activations if "used from" in a.status]
    assert adopted and all(a.solve_time >= 0.05 for a in adopted)
    controller.reset(x, rabbit.equilibrium_input)  # waits for the replan in flight


def test_inline_planning_is_the_default_and_the_setting_is_checked(rabbit):
    assert gaitstop.MPCSettings().planning == "inline"
    with pytest.raises(SettingError, match="planning"):
        gaitstop.make_controller(rabbit, "mpc", planning="later")
