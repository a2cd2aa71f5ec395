"""simulate(): the controller and plant protocols, perturbations, delays, latency, outcomes."""

import json

import numpy as np
import pytest

import gaitstop
from gaitstop.control.balancing import BalancingController
from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel
from gaitstop.protocols import ControllerLog
from gaitstop.recovery.factory import CONTROLLERS
from gaitstop.sim.simulate import build_plant


@pytest.fixture(scope="module")
def rabbit_balancing(models):
    return BalancingController(models["rabbit"])


class RecordingController:
    """Sends fixed torques and remembers every state it was shown."""

    def __init__(self, torque):
        self.torque = np.asarray(torque, dtype=float)
        self.mode, self.lyapunov, self.log = "fixed", np.nan, ControllerLog()
        self.seen = []

    def reset(self, x0, torque0):
        self.seen = []

    def command(self, t, x):
        self.seen.append(np.array(x))
        return self.torque + 0.0 * t


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_honours_the_protocol(models, rabbit_balancing, name):
    rabbit = models["rabbit"]
    controller = gaitstop.make_controller(
        rabbit, name, balancing=rabbit_balancing, **({"horizon": 20} if name == "ddp" else {})
    )
    assert isinstance(controller, gaitstop.Controller)
    x0 = gaitstop.scenario_state("thesis", rabbit)
    controller.reset(x0, np.zeros(2))
    command = controller.command(0.0, x0)
    assert command.shape == (2,) and np.all(np.isfinite(command))
    assert np.all(np.abs(command) <= rabbit.torque_limits)
    assert controller.mode in ("K_B", "K_G", "K_D", "plan", "MPC", "filter")
    if controller.mode in ("K_B", "K_G", "K_D"):  # V is K_B's; a plan or the MPC has none
        assert np.isfinite(controller.lyapunov) and controller.lyapunov > 0.0
    assert sum(controller.log.activations.values()) >= 1


def test_make_controller_rejects_unknown_names_and_settings(models, rabbit_balancing):
    rabbit = models["rabbit"]
    with pytest.raises(SettingError, match="controller"):
        gaitstop.make_controller(rabbit, "nope")
    with pytest.raises(SettingError, match="horizon"):
        gaitstop.make_controller(rabbit, "mpc", horizon=3)
    with pytest.raises(SettingError, match="margni"):
        gaitstop.make_controller(rabbit, "switching", balancing=rabbit_balancing, margni=1.0)
    with pytest.raises(SettingError, match="another model"):
        gaitstop.make_controller(models["acrobot"], "balancing", balancing=rabbit_balancing)


def test_pinned_plant_honours_the_protocol_and_splits_steps_exactly(models):
    rabbit = models["rabbit"]
    plant = gaitstop.PinnedFootPlant(rabbit)
    assert isinstance(plant, gaitstop.Plant)
    x0 = gaitstop.scenario_state("thesis", rabbit)
    command = np.array([30.0, -20.0])
    plant.reset(x0, np.zeros(2))
    whole = plant.step(command, 1e-3)
    plant.reset(x0, np.zeros(2))
    plant.step(command, 4e-4)
    split = plant.step(command, 6e-4)
    assert split.time == pytest.approx(whole.time)
    np.testing.assert_allclose(split.x, whole.x, atol=1e-9)
    np.testing.assert_allclose(split.torque, whole.torque, atol=1e-9)
    assert whole.contact == "held" and whole.slip == 0.0
    np.testing.assert_allclose(whole.grf, rabbit.grf(whole.x, whole.torque), atol=1e-6)


def test_a_perturbation_changes_the_plant_and_not_the_controller(models, rabbit_balancing):
    rabbit = models["rabbit"]
    mass = rabbit.total_mass
    perturbation = gaitstop.Perturbation(mass_scale=0.9, inertia_scale=0.9)
    plant = build_plant(rabbit, "pinned", ActuatorModel(30.0, rabbit.torque_limits), perturbation)
    assert plant.biped.total_mass == pytest.approx(0.9 * mass)
    assert rabbit.total_mass == mass
    x0 = gaitstop.scenario_state("thesis", rabbit)
    runs = []
    for p in (None, perturbation):
        controller = gaitstop.make_controller(rabbit, "balancing", balancing=rabbit_balancing)
        runs.append(gaitstop.simulate(rabbit, controller, x0, duration=0.2, perturbation=p))
        assert controller.balancing.biped is rabbit
    nominal, lighter = runs
    assert np.max(np.abs(nominal.x - lighter.x)) > 1e-3
    # the lighter robot's GRF carries its own weight, not the model's
    assert lighter.grf[-1, 1] < nominal.grf[-1, 1] - 0.05 * mass * rabbit.gravity
    with pytest.raises(SettingError, match="plant object"):
        gaitstop.simulate(rabbit, controller, x0, plant=plant, perturbation=perturbation)


def test_lower_ground_friction_makes_the_foot_slip(models, rabbit_balancing):
    rabbit = models["rabbit"]
    x0 = gaitstop.scenario_state("thesis", rabbit)
    slippery = gaitstop.Perturbation(friction_coefficient=0.05)
    controller = gaitstop.make_controller(rabbit, "balancing", balancing=rabbit_balancing)
    result = gaitstop.simulate(rabbit, controller, x0, duration=0.5, perturbation=slippery)
    assert result.outcome == "fell" and result.fall_cause == "slip"
    nominal = gaitstop.simulate(rabbit, controller, x0, duration=0.5)
    assert nominal.outcome == "timeout" and not nominal.contact_lost


def test_a_friction_error_lowers_the_plants_mu_by_it_on_every_robot(models):
    for name in ("rabbit", "acrobot"):
        biped = models[name]
        mu = biped.friction_cone.mu
        plant = gaitstop.Perturbation(friction_error=0.05).plant_model(biped)
        assert plant.friction_cone.mu == pytest.approx(mu - 0.05)
        assert plant.friction_cone.f_max == biped.friction_cone.f_max
        assert biped.friction_cone.mu == mu  # the controller's model is left alone
    rabbit = models["rabbit"]
    lowered = gaitstop.Perturbation(friction_error=0.05).plant_model(rabbit).friction_cone
    absolute = gaitstop.Perturbation(friction_coefficient=0.25).plant_model(rabbit).friction_cone
    assert lowered.mu == pytest.approx(absolute.mu, abs=1e-15)
    assert gaitstop.Perturbation(friction_error=0.0).plant_model(rabbit) is rabbit


def test_measurement_delay_and_noise_reach_the_controller_only(models):
    rabbit = models["rabbit"]
    x0 = rabbit.equilibrium + np.r_[0.0, 0.0, 0.0, 0.05, -0.05, 0.05]
    holding = rabbit.equilibrium_input
    controller = RecordingController(holding)
    clean = gaitstop.simulate(rabbit, controller, x0, duration=0.02)
    delay = gaitstop.Perturbation(measurement_delay=3)
    delayed = gaitstop.simulate(rabbit, controller, x0, duration=0.02, perturbation=delay)
    seen = np.array(controller.seen)
    np.testing.assert_allclose(delayed.x, clean.x)
    np.testing.assert_allclose(seen[3:], delayed.x[:-3])
    np.testing.assert_allclose(seen[:3], np.tile(x0, (3, 1)))
    noisy = gaitstop.Perturbation(sensor_noise=1e-2, seed=4)
    result = gaitstop.simulate(rabbit, controller, x0, duration=0.2, perturbation=noisy)
    error = np.array(controller.seen) - result.x
    np.testing.assert_allclose(result.x, gaitstop.simulate(rabbit, controller, x0, duration=0.2).x)
    assert np.std(error) == pytest.approx(1e-2, rel=0.1)


def test_latency_holds_the_previous_command(models):
    rabbit = models["rabbit"]
    x0 = gaitstop.scenario_state("thesis", rabbit)
    ideal = ActuatorModel(np.inf, rabbit.torque_limits)

    class Ramp(RecordingController):
        def command(self, t, x):
            return np.array([100.0 * t, -50.0 * t])

    controller = Ramp(np.zeros(2))
    kwargs = {"duration": 0.01, "actuators": ideal}
    prompt = gaitstop.simulate(rabbit, controller, x0, **kwargs)
    np.testing.assert_allclose(prompt.torque[1:], prompt.command[:-1])
    late = gaitstop.simulate(rabbit, controller, x0, latency=2e-3, **kwargs)
    np.testing.assert_allclose(late.torque[3:], late.command[:-3])
    np.testing.assert_allclose(late.torque[:3], 0.0)
    measured = gaitstop.simulate(rabbit, controller, x0, latency="measured", **kwargs)
    assert np.all(np.isfinite(measured.x))
    for bad in (-1e-3, np.nan, "soon"):
        with pytest.raises((SettingError, ValueError)):
            gaitstop.simulate(rabbit, controller, x0, latency=bad, **kwargs)


def test_a_robot_held_at_rest_away_from_upright_has_stalled(models):
    rabbit = models["rabbit"]
    q = np.array([0.0, 0.3, -0.3])
    com = rabbit.com(q)
    q[0] = np.pi / 2 - np.arctan2(com[1], com[0])
    holding = rabbit.nonlinear_effects(q, np.zeros(3))
    assert abs(holding[0]) < 1e-9
    x0 = np.concatenate([q, np.zeros(3)])
    ideal = ActuatorModel(np.inf, rabbit.torque_limits)
    result = gaitstop.simulate(
        rabbit,
        RecordingController(holding[1:]),
        x0,
        duration=0.2,
        actuators=ideal,
        initial_torque=holding[1:],
    )
    assert result.outcome == "stalled"
    assert not result.success
    assert any("stalled at rest" in event and "x*" in event for event in result.events)


def test_a_run_that_pushes_f_n_past_f_max_ends_as_an_overload(models):
    rabbit = models["rabbit"]
    weight = rabbit.total_mass * rabbit.gravity
    # Standing still needs F_N = m g, 20 N above this ground's cap.
    capped = gaitstop.StandingModel(
        rabbit.chain, rabbit.gravity, gaitstop.FrictionCone(rabbit.friction_cone.mu, weight - 20.0)
    )
    holding = capped.equilibrium_input
    result = gaitstop.simulate(
        capped,
        RecordingController(holding),
        capped.equilibrium,
        duration=0.1,
        initial_torque=holding,
    )
    assert result.outcome == "fell" and result.fall_cause == "overload"
    assert any("F_max" in event or "overload" in event for event in result.events)


def test_a_run_holds_what_it_ran_not_what_it_was_allowed(models, rabbit_balancing):
    """Records grow with the run: 10⁶ s allowed, converged in seconds, a few MB held."""
    import tracemalloc

    rabbit = models["rabbit"]
    controller = gaitstop.make_controller(rabbit, "balancing", balancing=rabbit_balancing)
    x0 = rabbit.equilibrium + np.r_[0.0, 0.0, 0.0, 0.02, -0.02, 0.0]
    tracemalloc.start()
    result = gaitstop.simulate(rabbit, controller, x0, duration=1e6, stop_on_convergence=True)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert result.outcome == "converged" and result.t[-1] < 60.0
    assert result.t.size == result.x.shape[0] == result.step_times.size
    assert np.all(np.diff(result.t) > 0.0)
    assert peak < 100e6  # a duration-sized buffer would be 10⁹ rows


def test_run_settings_are_checked(models, rabbit_balancing):
    rabbit = models["rabbit"]
    controller = gaitstop.make_controller(rabbit, "balancing", balancing=rabbit_balancing)
    x0 = gaitstop.scenario_state("thesis", rabbit)
    for settings, name in (
        ({"duration": 0.0}, "duration"),
        ({"duration": np.inf}, "duration"),
        ({"period": 0.0}, "period"),
        ({"period": -1e-3}, "period"),
        ({"period": 1.5e-4}, "period"),
        ({"convergence_tolerance": -1.0}, "convergence_tolerance"),
        ({"plant": "bullet"}, "plant"),
        ({"plant": None}, "plant"),
        ({"plant": 3}, "plant"),
    ):
        with pytest.raises(SettingError, match=name):
            gaitstop.simulate(rabbit, controller, x0, **settings)
    with pytest.raises(SettingError, match="StandingModel"):
        gaitstop.stabilize("rabbit", x0)
    with pytest.raises(SettingError, match="make_controller"):  # a name where an object goes
        gaitstop.simulate(rabbit, "mpc", x0)
    with pytest.raises(SettingError, match="measurement_delay"):
        gaitstop.Perturbation(measurement_delay=-1)
    with pytest.raises(SettingError, match="mass_scale"):
        gaitstop.Perturbation(mass_scale=-1.0).plant_model(rabbit)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("margin", -1.0),
        ("max_grf_duration", 0.0),
        ("max_grf_duration", np.nan),
        ("ddp_horizon", 0),
        ("ddp_horizon", 2.5),
        ("ddp_max_iterations", -3),
        ("ddp_variant", "tube"),
        ("exit_margin", 1.0),
    ],
)
def test_switching_settings_name_the_bad_field(field, value):
    from gaitstop.control.supervisor import SwitchingSettings

    with pytest.raises(SettingError, match=field):
        SwitchingSettings(**{field: value})


def test_bad_run_settings_on_the_command_line_are_one_line_and_exit_2(capsys):
    from gaitstop.cli import main

    for duration in ("-1", "0", "inf", "nan"):
        assert main(["stabilize", "--duration", duration, "--out", "/tmp/unused"]) == 2
        error = capsys.readouterr().err.strip()
        assert error.count("\n") == 0 and "duration" in error


@pytest.mark.parametrize("name", ["mpc", "switching", "balancing"])
def test_controllers_see_a_full_turn_as_the_same_posture(models, rabbit_balancing, name):
    rabbit = models["rabbit"]
    controller = gaitstop.make_controller(rabbit, name, balancing=rabbit_balancing)
    x0 = gaitstop.scenario_state("thesis", rabbit)
    turned = x0 + np.r_[2 * np.pi, -2 * np.pi, 4 * np.pi, 0.0, 0.0, 0.0]
    commands = []
    for state in (x0, turned):
        controller.reset(state, np.zeros(2))
        commands.append(controller.command(0.0, state))
    np.testing.assert_allclose(commands[1], commands[0], atol=1e-9)


def test_a_run_from_the_equilibrium_plus_a_turn_converges_at_once(models):
    rabbit = models["rabbit"]
    turned = rabbit.equilibrium + np.r_[2 * np.pi, 0.0, 0.0, 0.0, 0.0, 0.0]
    result = gaitstop.stabilize(rabbit, turned, duration=0.05, stop_on_convergence=True)
    assert result.outcome == "converged" and result.final_error < 1e-9
    assert result.x[-1, 0] == pytest.approx(turned[0])  # the plant keeps its angle


def test_records_can_be_decimated_and_keep_the_first_and_last_instants(models, rabbit_balancing):
    rabbit = models["rabbit"]
    controller = gaitstop.make_controller(rabbit, "balancing", balancing=rabbit_balancing)
    x0 = gaitstop.scenario_state("thesis", rabbit)
    full = gaitstop.simulate(rabbit, controller, x0, duration=0.2)
    sparse = gaitstop.simulate(rabbit, controller, x0, duration=0.2, record_every=7)
    assert full.t.size == 201 and sparse.step_times.size == 201
    np.testing.assert_allclose(sparse.t[:-1], full.t[:-1:7])
    np.testing.assert_allclose(sparse.x[:-1], full.x[:-1:7])
    assert sparse.t[-1] == full.t[-1] and np.allclose(sparse.x[-1], full.x[-1])
    assert sparse.mode.dtype.kind == "U" and sparse.contact.shape == sparse.t.shape
    for bad in (0, 2.5, -1):
        with pytest.raises(SettingError, match="record_every"):
            gaitstop.simulate(rabbit, controller, x0, duration=0.01, record_every=bad)


def test_a_result_plots_and_writes_its_viewer(tmp_path, monkeypatch):
    import webbrowser

    import gaitstop

    rabbit = gaitstop.load_biped("rabbit")
    result = gaitstop.stabilize(rabbit, gaitstop.scenario_state("mild", rabbit), duration=0.05)
    assert result.biped is rabbit
    paths = result.plot(tmp_path / "figures")
    assert [p.name for p in paths] == ["joints.png", "grf.png", "torques.png", "lyapunov.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
    page = result.to_html(tmp_path / "run.html").read_text()
    assert "gaitstopCommands" in page
    opened = []
    monkeypatch.setattr(webbrowser, "open", opened.append)
    shown = result.show(tmp_path / "shown.html")
    assert shown.is_file() and opened == [shown.resolve().as_uri()]


def test_the_viewer_plays_the_first_second_slowed_and_reads_out_each_frame(tmp_path):
    import gaitstop
    from gaitstop.viz.playback import SLOW_MOTION_FACTOR, SLOW_MOTION_SPAN, simulated_time

    playback = np.linspace(0.0, 10.0, 1001)
    shown = simulated_time(playback)
    assert np.all(np.diff(shown) > 0.0)
    slow = playback < SLOW_MOTION_SPAN * SLOW_MOTION_FACTOR
    np.testing.assert_allclose(np.diff(shown[slow]), np.diff(playback[slow]) / SLOW_MOTION_FACTOR)
    np.testing.assert_allclose(np.diff(shown[~slow]), np.diff(playback[~slow]))
    rabbit = gaitstop.load_biped("rabbit")
    result = gaitstop.stabilize(rabbit, gaitstop.scenario_state("mild", rabbit), duration=0.5)
    page = result.to_html(tmp_path / "run.html").read_text()
    timeline = json.loads(page.split("var gaitstopTimeline = ")[1].split(";\n")[0])
    assert abs(len(timeline["time"]) - 0.5 * SLOW_MOTION_FACTOR * timeline["fps"]) <= 1
    assert timeline["mode"][0] in ("MPC", "filter") and "gaitstop-overlay" in page


def test_a_run_can_show_its_progress_and_gives_the_same_result(capsys):
    rabbit = gaitstop.load_biped("rabbit")
    x0 = gaitstop.scenario_state("mild", rabbit)
    quiet = gaitstop.stabilize(rabbit, x0, duration=0.3)
    shown = gaitstop.stabilize(rabbit, x0, duration=0.3, progress=True)
    assert "simulated s" in capsys.readouterr().err
    np.testing.assert_array_equal(shown.x, quiet.x)
