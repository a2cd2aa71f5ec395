"""stabilize(): the scenarios (short versions), other robots, and its error cases."""

import numpy as np
import pytest

import gaitstop
from gaitstop.control.balancing import BalancingController
from gaitstop.errors import InfeasibleStateError, StateError


@pytest.fixture(scope="module")
def rabbit_balancing(models):
    return BalancingController(models["rabbit"])


def test_hard_scenario_switching_keeps_the_cone_where_balancing_slips(models, rabbit_balancing):
    rabbit = models["rabbit"]
    x0 = gaitstop.scenario_state("hard", rabbit)
    alone = gaitstop.stabilize(
        rabbit, x0, controller="balancing", duration=0.4, balancing=rabbit_balancing
    )
    assert alone.outcome == "fell"
    assert any("slip" in event for event in alone.events)
    switching = gaitstop.stabilize(
        rabbit, x0, controller="switching", duration=0.4, balancing=rabbit_balancing
    )
    assert switching.outcome == "timeout" and not switching.events
    assert np.min(switching.cone_margin) > 0.0
    assert switching.log.activations["K_G"] >= 1
    assert switching.log.theorem4_holds()
    assert switching.lyapunov[-1] < 0.5 * switching.lyapunov[0]
    assert set(np.unique(switching.mode)) <= {"K_B", "K_G", "K_D"}


def test_thesis_scenario_stays_in_the_cone_and_v_falls(models, rabbit_balancing):
    rabbit = models["rabbit"]
    result = gaitstop.stabilize(
        rabbit,
        gaitstop.scenario_state("thesis", rabbit),
        controller="switching",
        duration=1.0,
        balancing=rabbit_balancing,
    )
    assert result.outcome == "timeout" and not result.events
    assert np.min(result.cone_margin) > 0.0
    assert result.lyapunov[-1] < 0.05 * result.lyapunov[0]
    assert "outcome" in result.summary()


@pytest.mark.parametrize("name", ["acrobot", "chain4"])
def test_other_robots_recover_from_a_mild_push(models, name):
    model = models[name]
    x0 = gaitstop.scenario_state("mild", model)
    result = gaitstop.stabilize(model, x0, controller="switching", duration=1.5)
    assert not result.events, result.events
    assert result.lyapunov[-1] < 0.1 * result.lyapunov[0]
    assert np.linalg.norm(result.x[-1, model.n_links :]) < np.linalg.norm(x0[model.n_links :])


def test_ideal_actuators_converge_on_the_thesis_scenario(models, rabbit_balancing):
    rabbit = models["rabbit"]
    result = gaitstop.stabilize(
        rabbit,
        gaitstop.scenario_state("thesis", rabbit),
        controller="switching",
        duration=0.5,
        actuator_bandwidth=np.inf,
        balancing=rabbit_balancing,
    )
    assert not result.events
    np.testing.assert_allclose(result.torque[1:], result.command[:-1])


def test_invalid_initial_states_raise_before_simulating(models):
    rabbit = models["rabbit"]
    with pytest.raises(StateError, match="x0"):
        gaitstop.stabilize(rabbit, np.array([1.5, 0.0, np.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(StateError, match="shape"):
        gaitstop.stabilize(rabbit, np.zeros(4))
    with pytest.raises(InfeasibleStateError, match="blocked|outside"):
        gaitstop.stabilize(rabbit, np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="controller"):
        gaitstop.stabilize(rabbit, rabbit.equilibrium, controller="nope")
    with pytest.raises(ValueError, match="scenario"):
        gaitstop.scenario_state("nope", rabbit)


class _BuiltSignal(Exception):  # noqa: N818 - a signal, not an error
    """Raised by a stand-in make_controller once the controller is built (no run wanted)."""


def test_stabilize_runs_the_default_controller_unless_told(models, monkeypatch):
    import gaitstop.recovery.stabilize as module
    from gaitstop.control.graded_mpc import SelfGradedMPC
    from gaitstop.control.mpc import MPCController, MPCSettings

    make = module.make_controller

    def build(*arguments, **settings):
        raise _BuiltSignal(make(*arguments, **settings))

    monkeypatch.setattr(module, "make_controller", build)
    rabbit = models["rabbit"]
    x0 = gaitstop.scenario_state("mild", rabbit)
    for controller, start_plan, kind in (
        (None, None, SelfGradedMPC),
        ("mpc", None, MPCController),
        (None, "a plan", MPCController),  # a start plan is the single-level MPC's
    ):
        with pytest.raises(_BuiltSignal) as built:
            gaitstop.stabilize(rabbit, x0, controller=controller, start_plan=start_plan)
        assert type(built.value.args[0]) is kind
    settings = MPCSettings.for_robot(rabbit, startup_iterations=7)
    with pytest.raises(_BuiltSignal) as built:
        gaitstop.stabilize(rabbit, x0, controller="mpc-graded", settings=settings)
    assert built.value.args[0].robust.settings.startup_iterations == 7
