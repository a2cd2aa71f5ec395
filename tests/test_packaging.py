"""gaitstop from a regular (non-editable) install: its data come with it (issue 11)."""

import os
import subprocess
import sys
import tomllib
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def test_pyproject_lists_every_package_of_the_source_tree():
    settings = tomllib.loads((REPOSITORY / "pyproject.toml").read_text())["tool"]["setuptools"]
    source = REPOSITORY / "src"
    packages = {
        ".".join(folder.relative_to(source).parts)
        for folder in (source / "gaitstop").rglob("*")
        if folder.is_dir() and any(folder.glob("*.py"))
    } | {"gaitstop"}
    kinds = ("urdf", "robots", "scripts")
    data = {f"gaitstop.data.{kind}" for kind in kinds}
    data_subfolders = {  # setuptools warns of (and may drop) a data folder it is not told of
        f"gaitstop.data.{kind}." + ".".join(folder.relative_to(REPOSITORY / kind).parts)
        for kind in kinds
        for folder in (REPOSITORY / kind).rglob("*")
        if folder.is_dir()
        and folder.name != "__pycache__"
        and not folder.is_relative_to(REPOSITORY / "scripts" / "results")  # not shipped
    }
    assert set(settings["packages"]) == packages | data | data_subfolders
    assert {settings["package-dir"][name] for name in data} == set(kinds)


PROBE = """
import numpy as np, gaitstop
from gaitstop.model.catalogue import data_directory
from gaitstop.studies.reproduce import SCRIPTS
root = gaitstop.__file__.rsplit("/", 1)[0]
assert data_directory("urdf").is_relative_to(root), data_directory("urdf")
assert (SCRIPTS / "sweep_study.py").is_file() and SCRIPTS.is_relative_to(root)
assert any((data_directory("robots") / "gaits").glob("*.json")), "the walkers' gaits"
rabbit = gaitstop.load_biped("rabbit")
assert rabbit.friction_cone.mu == 0.3 and rabbit.gravity == 9.8
by_path = gaitstop.load_biped(data_directory("urdf") / "rabbit.urdf")
assert by_path.friction_cone == rabbit.friction_cone
result = gaitstop.stabilize(rabbit, gaitstop.scenario_state("mild", rabbit), duration=0.05)
assert not result.events, result.events
print("ok", root)
"""


def test_a_wheel_installed_elsewhere_runs_the_built_in_robot(tmp_path):
    """Build the wheel, install it (no dependencies) into a folder of its own, and run
    RABBIT from there: the checkout's urdf/ and robots/ must not be needed."""
    wheels, target = tmp_path / "wheels", tmp_path / "site"
    built = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheels),
            str(REPOSITORY),
        ],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert "Warning" not in built.stderr, built.stderr  # an install prints no build warnings
    wheel = next(wheels.glob("gaitstop-*.whl"))
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    environment = {**os.environ, "PYTHONPATH": str(target)}
    completed = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=environment,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    assert completed.stdout.startswith("ok " + str(target))
