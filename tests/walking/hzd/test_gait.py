"""Gait files: the built-in ones load, round-trip, and bad files are named."""

import json
import tomllib

import numpy as np
import pytest

from gaitstop import errors
from gaitstop.walking import Gait, builtin_gaits, load_gait, load_walker
from gaitstop.walking.hzd.gait import gait_directory
from helpers import REPOSITORY


def test_three_builtin_rabbit_gaits():
    assert sorted(builtin_gaits("rabbit5")) == [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    gait = load_gait(0.8)
    assert gait.robot == "rabbit5" and gait.target_speed == 0.8
    assert gait.constraints.coefficients.shape == (4, 7)
    assert gait.fixed_point.shape == (10,)


def test_a_gait_round_trips_through_json(tmp_path):
    gait = load_gait(0.4)
    path = tmp_path / "copy.json"
    gait.save(path)
    again = Gait.load(path)
    np.testing.assert_array_equal(again.constraints.coefficients, gait.constraints.coefficients)
    np.testing.assert_array_equal(again.fixed_point, gait.fixed_point)
    assert again.properties == gait.properties and again.gains == gait.gains


def test_bad_gait_files_are_named(tmp_path):
    with pytest.raises(errors.GaitFileError, match="speeds available"):
        load_gait(2.5)
    with pytest.raises(errors.GaitFileError, match="cannot be read"):
        Gait.load(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(errors.GaitFileError, match="not JSON"):
        Gait.load(broken)
    document = load_gait(0.4).to_json()
    del document["fixed_point"]
    partial = tmp_path / "partial.json"
    partial.write_text(json.dumps(document))
    with pytest.raises(errors.GaitFileError, match="fixed_point"):
        Gait.load(partial)


def test_a_gait_refuses_a_walker_with_other_joints():
    gait = load_gait(0.6)
    walker = load_walker("rabbit5")
    other = Gait(
        gait.robot,
        ("a", "b", "c", "d"),
        gait.target_speed,
        gait.constraints,
        gait.gains,
        gait.fixed_point,
    )
    with pytest.raises(errors.GaitFileError, match="joints"):
        other.controller(walker)


def test_the_wheel_ships_the_builtin_gaits():
    settings = tomllib.loads((REPOSITORY / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = settings["package-data"]["gaitstop.data.robots.gaits"]
    shipped = {path for pattern in patterns for path in gait_directory().glob(pattern)}
    assert set(builtin_gaits("rabbit5").values()) <= shipped
