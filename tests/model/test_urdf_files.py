"""Committed URDFs equal their regeneration from robots/, and every URDF validates."""

import importlib.util

import pytest
import yourdfpy

from gaitstop.model.catalogue import builtin_robots
from helpers import REPOSITORY


def _build_urdf_script():
    spec = importlib.util.spec_from_file_location(
        "build_urdf", REPOSITORY / "scripts" / "build_urdf.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


BUILD = _build_urdf_script()


@pytest.mark.parametrize("name", sorted(BUILD.SOURCES))
def test_committed_urdf_equals_its_regeneration(name):
    committed = (REPOSITORY / "urdf" / f"{name}.urdf").read_text()
    assert committed == BUILD.generate(name), (
        f"urdf/{name}.urdf is stale: run scripts/build_urdf.py"
    )


def test_regeneration_is_unchanged_after_a_xacro_file_elsewhere_was_loaded(tmp_path):
    """xacro keeps its file stack in module globals: a xacro file expanded from another
    folder (a user's robot) must not make later relative includes resolve from there."""
    from gaitstop.model.xacro_source import expand_xacro

    elsewhere = tmp_path / "description" / "urdf"
    elsewhere.mkdir(parents=True)
    source = elsewhere / "robot.urdf.xacro"
    source.write_text(
        '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="a"/></robot>'
    )
    assert '<link name="a"' in expand_xacro(source.read_text(), "robot", source, {})
    committed = (REPOSITORY / "urdf" / "acrobot.urdf").read_text()
    assert committed == BUILD.generate("acrobot")


@pytest.mark.parametrize("name", sorted(builtin_robots()))
def test_urdf_validates_with_yourdfpy(name):
    robot = yourdfpy.URDF.load(
        str(builtin_robots()[name].urdf), load_meshes=False, build_scene_graph=True
    )
    assert robot.validate()
    assert len(robot.robot.links) >= 3
