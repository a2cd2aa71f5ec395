"""The command line: help, a short run writing every file, and one-line errors."""

import base64
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import gaitstop
from gaitstop.cli import main
from gaitstop.model.example_robots import example_robot_urdf


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    output = capsys.readouterr().out
    assert "stabilize" in output and "model" in output and "library" in output


def test_library_info_names_the_cache_file_and_says_none(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path))
    assert main(["library", "info", "--robot", "acrobot"]) == 0
    output = capsys.readouterr().out
    assert str(tmp_path) in output and "library_acrobot_" in output and "none" in output
    assert main(["library", "build", "--robot", "acrobot", "--states", "-1"]) == 2
    assert "states" in capsys.readouterr().err
    assert main(["library", "build", "--robot", "acrobot", "--states", "0", "--pushes", ""]) == 2
    assert "nothing to build from" in capsys.readouterr().err


def test_a_library_build_says_which_cached_library_it_replaces(tmp_path, monkeypatch, capsys):
    from gaitstop.model.time_scale import time_scale
    from gaitstop.oracle import library as library_module

    def no_plans(biped, states, **options):  # the oracle's work is not what is tested
        fingerprint = library_module.library_path(biped).stem.rsplit("_", 1)[1]
        empty = np.zeros((0, 2 * biped.n_links))
        return library_module.RecoveryLibrary(
            biped.name, fingerprint, empty, (), time_scale(biped), np.array(states)
        )

    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path))
    monkeypatch.setattr(library_module, "build_library", no_plans)
    build = ["library", "build", "--robot", "acrobot", "--no-progress", "--levels", "0.5"]
    assert main([*build, "--states", "3", "--pushes", ""]) == 0
    assert "replaces" not in capsys.readouterr().out
    assert main([*build, "--states", "0"]) == 0
    assert "it replaces the cached one: 0 plans from 3 states" in capsys.readouterr().out


def test_short_stabilize_run_writes_every_file(tmp_path, capsys):
    assert (
        main(["stabilize", "--scenario", "hard", "--duration", "0.2", "--out", str(tmp_path)]) == 0
    )
    names = {path.name for path in tmp_path.iterdir()}
    assert names == {
        "summary.json",
        "time_series.csv",
        "joints.png",
        "grf.png",
        "torques.png",
        "lyapunov.png",
        "animation.html",
    }
    page = (tmp_path / "animation.html").read_text()
    assert "MeshCat.Viewer" in page and "gaitstopCommands" in page
    assert page.count("gaitstopCommands") >= 2 and "<script src=" not in page
    encoded = page.split("var gaitstopCommands = [")[1].split("];")[0]
    types = {
        umsgpack.unpackb(base64.b64decode(item.strip().strip('"')))["type"]
        for item in encoded.split(",")
        if item.strip()
    }
    assert {"set_object", "set_transform", "set_animation"} <= types
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robot"] == "rabbit" and summary["activations"]["MPC"] >= 1
    rows = (tmp_path / "time_series.csv").read_text().splitlines()
    assert rows[0].startswith("t,q0,q1,q2") and len(rows) == 202
    for png in ("joints.png", "grf.png", "torques.png", "lyapunov.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "outcome" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["stabilize", "--robot", "/no/such/robot.urdf"], "neither a built-in robot"),
        (["stabilize", "--x0", "1,2,3"], "--x0 needs 6 numbers"),
        (["stabilize", "--x0", "0.3,0,0,0,0,0"], "infeasible initial state"),
        (["model", "--robot", str(example_robot_urdf("solo12"))], "--swing-foot-frame"),
        (["stabilize", "--initial-torque", "a,b"], "--initial-torque"),
        (["model", "--posture", "left_knee=x"], "--posture"),
    ],
)
def test_errors_are_one_line_with_nonzero_exit(arguments, message):
    completed = subprocess.run(
        [sys.executable, "-m", "gaitstop.cli", *arguments], capture_output=True, text=True
    )
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in completed.stderr


def test_version_and_license():
    import gaitstop

    completed = subprocess.run(
        [sys.executable, "-m", "gaitstop.cli", "--version"], capture_output=True, text=True
    )
    assert (
        completed.returncode == 0 and completed.stdout.strip() == f"gaitstop {gaitstop.__version__}"
    )
    root = Path(__file__).resolve().parents[1]
    assert "BSD 3-Clause" in (root / "LICENSE").read_text()
    assert 'license = "BSD-3-Clause"' in (root / "pyproject.toml").read_text()


def test_robot_flags_reach_the_loader(capsys):
    assert main(["model", "--robot", "erd:solo12"]) == 0
    report = capsys.readouterr().out
    assert "kept joints (foot up): HL_KFE + HR_KFE, HL_HFE + HR_HFE" in report
    assert "posture values set to 0" in report
    assert main(["model", "--robot", "rabbit", "--mu", "0.5", "--f-max", "400"]) == 0
    assert "mu = 0.5, F_max = 400.0 N" in capsys.readouterr().out
    assert main(["model", "--robot", "erd:bolt", "--posture", "FL_KFE=-1,FR_KFE=-1"]) == 0
    assert "posture: FL_KFE -1, FR_KFE -1" in capsys.readouterr().out
    flat = ["model", "--robot", "erd:talos", "--contact", "flat"]
    assert main([*flat, "--footprint", "0.05,0.15"]) == 0
    assert "heel 0.05 m behind and toe 0.15 m ahead of the ankle" in capsys.readouterr().out


def test_a_robot_without_rabbits_links_starts_from_its_standard_push(tmp_path, capsys):
    """The default start is the hard scenario on 3 links, else the robot's standard push."""
    from gaitstop.sweep.states import standard_push

    out = str(tmp_path)
    command = ["stabilize", "--controller", "balancing", "--duration", "0.01", "--out", out]
    assert main([*command, "--robot", "chain4"]) == 0
    chain4 = gaitstop.load_biped("chain4")
    summary = json.loads((tmp_path / "summary.json").read_text())
    np.testing.assert_allclose(summary["x0"], standard_push(chain4), atol=1e-12)
    capsys.readouterr()
    assert main([*command, "--robot", "chain4", "--scenario", "hard"]) == 2
    assert "3-link" in capsys.readouterr().err


def test_a_xacro_robot_takes_its_arguments_on_the_command_line(capsys):
    from gaitstop.model.catalogue import data_directory

    source = str(data_directory("robots") / "chain.urdf.xacro")
    assert main(["model", "--robot", source, "--xacro-arg", "robot:=chain4"]) == 0
    assert capsys.readouterr().out.startswith("chain4: 4-link standing chain")
    assert main(["model", "--robot", source]) == 2
    assert "Undefined substitution argument robot" in capsys.readouterr().err
    assert main(["model", "--robot", source, "--xacro-arg", "robot"]) == 2
    assert "name:=value" in capsys.readouterr().err
