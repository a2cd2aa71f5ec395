"""The bad-input campaign of issue 13 as a table: each input gets its typed error, naming it."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gaitstop
from gaitstop.errors import (
    InfeasibleStateError,
    NotUrdfError,
    RobotDescriptionError,
    SettingError,
)

CHAIN = """<?xml version="1.0" encoding="{encoding}"?>
<robot name="{name}">
  <link name="foot"><inertial><mass value="1"/><origin xyz="0 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="{second}"><inertial><mass value="{mass}"/><origin xyz="0 0 0.5"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="body"><inertial><mass value="5"/><origin xyz="0 0 0.5"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="pivot" type="continuous"><parent link="foot"/><child link="{second}"/>
    <axis xyz="0 1 0"/></joint>
  <joint name="hip" type="revolute"><parent link="{second}"/><child link="body"/>
    <origin xyz="0 0 1"/><axis xyz="0 1 0"/><limit effort="100" lower="-3" upper="3" velocity="10"/>
  </joint>
</robot>
"""


def _chain(**fields):
    values = {"encoding": "UTF-8", "name": "bad", "second": "leg", "mass": "10"}
    values.update(fields)
    return CHAIN.format(**values)


@pytest.mark.parametrize(
    ("settings", "name"),
    [
        ({"friction_coefficient": "0.3"}, "friction_coefficient"),
        ({"friction_coefficient": -0.3}, "friction_coefficient"),
        ({"gravity": float("nan")}, "gravity"),
        ({"gravity": 0.0}, "gravity"),
        ({"gravity": -9.81}, "gravity"),
        ({"max_normal_force": 0.0}, "max_normal_force"),
    ],
)
def test_loader_settings_are_checked(settings, name):
    with pytest.raises(SettingError, match=name):
        gaitstop.load_biped("acrobot", **settings)


def test_unreadable_files_are_named(tmp_path):
    binary = tmp_path / "robot.urdf"
    binary.write_bytes(b"\x7fELF\x00\x01\x02")
    with pytest.raises(NotUrdfError, match="binary.*robot.urdf"):
        gaitstop.load_biped(binary)
    with pytest.raises(NotUrdfError, match="directory"):
        gaitstop.load_biped(tmp_path)
    with pytest.raises(NotUrdfError, match="cannot be read|neither"):
        gaitstop.load_biped("x" * 5000 + ".urdf")
    wrong = tmp_path / "wrong.urdf"
    wrong.write_bytes(_chain().replace("bad", "b\xe9b").encode("latin-1"))
    with pytest.raises(NotUrdfError, match="not UTF-8 text.*wrong.urdf"):
        gaitstop.load_biped(wrong)


def test_a_declared_latin1_urdf_loads(tmp_path):
    declared = tmp_path / "latin1.urdf"
    declared.write_bytes(_chain(encoding="ISO-8859-1", name="b\xe9b").encode("latin-1"))
    assert gaitstop.load_biped(declared).name == "b\xe9b"


def test_duplicate_names_are_refused_and_xacro_is_expanded():
    twice = _chain().replace(
        "</robot>",
        '<link name="leg"><inertial><mass value="99"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>',
    )
    with pytest.raises(NotUrdfError, match="'leg' is used twice"):
        gaitstop.load_biped(twice)
    xacro = _chain().replace(
        '<robot name="bad">',
        '<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:property name="m" value="1"/>',
    )
    assert gaitstop.load_biped(xacro).n_links == 2  # expanded (tests/model/test_loader.py)


@pytest.mark.parametrize(
    ("name", "settings"),
    [
        ("ddp", {"horizon": 0}),
        ("ddp", {"alpha": -1.0}),
        ("ddp", {"control_weight": -1e-3}),
        ("switching", {"ddp_horizon": 0}),
        ("switching", {"margin": -1.0}),
        ("mpc", {"replan_period": -1.0}),
        ("mpc", {"mass_uncertainty": 2.0}),
    ],
)
def test_controller_settings_are_checked(models, name, settings):
    with pytest.raises(SettingError, match=next(iter(settings))):
        gaitstop.make_controller(models["rabbit"], name, **settings)


def test_initial_states_below_the_ground_or_torques_beyond_the_limits(models):
    rabbit = models["rabbit"]
    below = rabbit.equilibrium.copy()
    below[0] = -np.pi / 2
    with pytest.raises(InfeasibleStateError, match="below the ground"):
        gaitstop.stabilize(rabbit, below, duration=0.01)
    with pytest.raises(SettingError, match="initial_torque.*torque limits"):
        gaitstop.stabilize(
            rabbit, rabbit.equilibrium, initial_torque=np.array([250.0, 0.0]), duration=0.01
        )


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["stabilize", "--duration", "-1"], "duration"),
        (["stabilize", "--duration", "inf"], "duration"),
        (["model", "--robot", "/"], "directory"),
        (["stabilize", "--controller", "nope"], "invalid choice"),
        (["stabilize", "--duration", "0.01", "--out", "FILE"], "--out"),
    ],
)
def test_cli_errors_are_one_line_with_exit_2(arguments, message):
    arguments = [a.replace("FILE", __file__) for a in arguments]
    completed = subprocess.run(
        [sys.executable, "-m", "gaitstop.cli", *arguments], capture_output=True, text=True
    )
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert "Traceback" not in completed.stderr
    assert message in lines[-1]


def test_reproduce_refuses_fewer_than_one_job_before_running_anything(tmp_path):
    out = tmp_path / "report"
    arguments = ["reproduce", "--quick", "--jobs", "0", "--out", str(out)]
    completed = subprocess.run(
        [sys.executable, "-m", "gaitstop.cli", *arguments], capture_output=True, text=True
    )
    assert completed.returncode == 2 and "Traceback" not in completed.stderr
    assert "jobs" in completed.stderr.strip().splitlines()[-1]
    assert not list(out.glob("*.md"))


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--controllers", "pid"], "controller = 'pid'"),
        (["--plants", "moon"], "plant = 'moon'"),
        (["--duration", "0"], "duration = 0.0"),
        (["--levels", ","], "levels = []"),
        (["--controllers", ""], "controllers = []"),
        (["--family", "slice", "--states", "100"], "the slice family has 81 states"),
        (["--name", "../outside"], "--name = '../outside'"),
        (["--name", "/tmp/elsewhere"], "a file stem"),
    ],
)
def test_sweep_settings_are_checked_before_any_case_runs(arguments, message, tmp_path, capsys):
    from gaitstop.cli import main

    command = ["sweep", "--robot", "acrobot", "--serial", "--no-progress", "--out", str(tmp_path)]
    assert main([*command, *arguments]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and message in error[0]
    assert not list(tmp_path.glob("*.csv"))


def test_errors_cross_process_boundaries_with_their_message_and_attributes():
    import pickle

    from gaitstop import errors

    raised = [
        errors.InfeasibleStateError(np.zeros(2), "GRF outside the cone", grf=np.ones(2)),
        errors.SettingError("period", -1.0, "must be > 0"),
        errors.StateError("x0", "NaN in entry 3"),
        errors.JointAxisError("knee", (0.0, 1.0, 0.0), "not the chain's axis"),
    ]
    for error in raised:
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error) and str(copy) == str(error)
        assert copy.__dict__.keys() == error.__dict__.keys()


def test_one_except_clause_catches_every_gaitstop_error():
    """``except gaitstop.GaitstopError`` catches each typed error the package raises."""
    import inspect

    from gaitstop import errors

    raised = [
        value
        for value in vars(errors).values()
        if inspect.isclass(value)
        and issubclass(value, Exception)
        and value.__module__ == errors.__name__
    ]
    assert len(raised) > 5
    assert all(issubclass(error, gaitstop.GaitstopError) for error in raised)
    assert "GaitstopError" in gaitstop.__all__


def test_ctrl_c_is_one_line_and_exit_130():
    """``python -m gaitstop`` runs the command line; an interrupt ends it without a traceback."""
    import signal
    import time

    upright = ",".join(f"{value:.12g}" for value in gaitstop.load_biped("rabbit").equilibrium)
    command = [sys.executable, "-m", "gaitstop", "stabilize", "--duration", "300"]
    command += ["--controller", "balancing", "--x0", upright]  # K_B holds it: a long run
    # pytest-xdist's workers ignore SIGINT, and an ignored signal stays ignored in a child:
    # the command is started as from a shell, with the default disposition
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # noqa: PLW1509
    )
    for line in process.stdout:  # past the imports, into the run
        if line.startswith("simulating"):
            break
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    try:
        _, error = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 130
    assert "Traceback" not in error and error.strip().splitlines()[-1] == "gaitstop: interrupted"


ACROBOT_URDF = (Path(__file__).resolve().parents[1] / "urdf" / "acrobot.urdf").read_text()
HIP_LIMIT = 'lower="-3.141592653589793" upper="3.141592653589793"'


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        ((HIP_LIMIT, 'lower="1.0" upper="-1.0"'), NotUrdfError, "lower limit 1 above its upper"),
        (('gravity="9.81"', 'gravity="inf"'), SettingError, "gravity"),
        (('friction_coefficient="0.6"', 'friction_coefficient="inf"'), SettingError, "friction"),
        (
            (
                '<axis xyz="0 -1 0"/>\n    <limit',
                '<axis xyz="0 -1 0"/>\n    <mimic joint="pivot"/>\n    <limit',
            ),
            RobotDescriptionError,
            "hip mimics pivot",
        ),
    ],
)
def test_a_robot_that_would_load_as_another_is_refused(change, error, message):
    """An inverted limit, an infinite gravity or μ, a chain joint coupled by <mimic>."""
    old, new = change
    assert old in ACROBOT_URDF
    with pytest.raises(error, match=message):
        gaitstop.load_biped(ACROBOT_URDF.replace(old, new))
    assert np.isinf(
        gaitstop.load_biped(
            ACROBOT_URDF.replace('max_normal_force="700.0"', 'max_normal_force="inf"')
        ).friction_cone.f_max
    )


@pytest.mark.parametrize(
    "call",
    [
        lambda r, x0: gaitstop.stabilize(r, x0, duration="5"),
        lambda r, x0: gaitstop.stabilize(r, x0, duration=0.01, period="0.001"),
        lambda r, x0: gaitstop.stabilize(r, x0, duration=0.01, convergence_tolerance="a"),
        lambda r, x0: gaitstop.stabilize(r, x0, duration=0.01, latency="soon"),
        lambda r, x0: gaitstop.stabilize(r, "1,2,3,4,5,6", duration=0.01),
        lambda r, x0: gaitstop.stabilize(r, x0, duration=0.01, initial_torque="0,0"),
        lambda r, x0: gaitstop.stabilize(r, x0, duration=0.01, initial_torque=[None, 1.0]),
        lambda r, x0: gaitstop.Perturbation(mass_scale="1.1"),
        lambda r, x0: gaitstop.Perturbation(inertia_scale=(1.0, -1.0, 1.0)),
        lambda r, x0: gaitstop.Perturbation(sensor_noise="1e-3"),
        lambda r, x0: gaitstop.Perturbation(measurement_delay=1.5),
        lambda r, x0: gaitstop.Perturbation(friction_error=np.nan),
        lambda r, x0: gaitstop.Perturbation(friction_error=0.05, friction_coefficient=0.2),
        lambda r, x0: gaitstop.Perturbation(friction_error=0.3).plant_model(r),
        lambda r, x0: gaitstop.MPCSettings(weights={"angle": 1.0}),
        lambda r, x0: gaitstop.stabilize(r, x0, duration=0.01, perturbation="mass"),
        lambda r, x0: gaitstop.scenario_state("mild", "rabbit"),
        lambda r, x0: gaitstop.make_controller("rabbit", "mpc"),
        lambda r, x0: gaitstop.FrictionCone(0.0),
        lambda r, x0: gaitstop.FrictionCone(0.3, "700"),
        lambda r, x0: r.grf(x0, np.zeros(5)),
        lambda r, x0: r.grf("abc", np.zeros(2)),
        lambda r, x0: r.grf_affine(x0[:4]),
        lambda r, x0: r.dynamics(x0, np.zeros(5)),
        lambda r, x0: gaitstop.terminate("rabbit5", speed="0.4"),
    ],
)
def test_numbers_given_as_text_or_in_the_wrong_kind_are_typed_errors(models, call):
    rabbit = models["rabbit"]
    with pytest.raises(gaitstop.GaitstopError):
        call(rabbit, gaitstop.scenario_state("thesis", rabbit))


def _settings_classes():
    from gaitstop.control.mpc import MPCSettings
    from gaitstop.control.mpc_problem import PlannerWeights
    from gaitstop.control.sqp_rti import SQPSettings
    from gaitstop.control.supervisor import SwitchingSettings
    from gaitstop.ddp.solver import SolverOptions
    from gaitstop.oracle.collocation import OracleSettings
    from gaitstop.termination.stopping_step import StoppingSpec
    from gaitstop.walking.hzd.gait_optimisation import GaitSpec

    return (
        MPCSettings,
        PlannerWeights,
        SQPSettings,
        SwitchingSettings,
        SolverOptions,
        OracleSettings,
        StoppingSpec,
        GaitSpec,
    )


@pytest.mark.parametrize(
    "settings, field",
    [
        (cls, field.name)
        for cls in _settings_classes()
        for field in dataclasses.fields(cls)
        if field.type in ("float", "int", "str")
    ],
)
def test_every_settings_field_refuses_a_value_of_the_wrong_kind(settings, field):
    """A number as text (or text as a number) is a SettingError naming the field."""
    required = {  # a GaitSpec's speed: a valid value
        f.name: 0.5
        for f in dataclasses.fields(settings)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    }
    given = 1 if settings.__dataclass_fields__[field].type == "str" else "1"
    with pytest.raises(SettingError, match=f"^{field} = "):
        settings(**{**required, field: given})
