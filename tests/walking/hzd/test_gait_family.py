"""Gaits between the built-in speeds: optimised on demand, checked independently, cached."""

import dataclasses

import numpy as np
import pytest

from gaitstop.errors import GaitError, SettingError
from gaitstop.walking import GaitSolution, ReturnMap, builtin_gaits, check_gait, load_gait
from gaitstop.walking.hzd import gait_family
from gaitstop.walking.hzd.gait_family import SPEED_RANGE, check_failures, gait_at, gait_path

OFF_GRID = 0.55


@pytest.fixture(scope="module")
def off_grid(walker, tmp_path_factory):
    """The 0.55 m/s gait, made in an empty cache."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("GAITSTOP_CACHE", str(tmp_path_factory.mktemp("cache")))
        gait = gait_at(walker, OFF_GRID)
        yield gait, gait_path(walker, OFF_GRID, gait.gains)


def test_the_built_in_grid_spans_the_family_range():
    speeds = sorted(builtin_gaits("rabbit5"))
    assert (speeds[0], speeds[-1]) == SPEED_RANGE
    assert np.diff(speeds).max() == pytest.approx(0.1)


def test_a_built_in_speed_is_the_built_in_gait(walker):
    gait = gait_at(walker, 0.4)
    np.testing.assert_array_equal(gait.fixed_point, load_gait(0.4).fixed_point)


def test_an_off_grid_gait_is_periodic_at_its_speed_and_in_the_cone(walker, off_grid):
    """One step of the closed loop from its fixed point, on the Pinocchio plant."""
    gait, _ = off_grid
    assert gait.target_speed == OFF_GRID
    step = ReturnMap(gait.controller(walker)).step(gait.fixed_point)
    np.testing.assert_allclose(step.impact.state, gait.fixed_point, atol=1e-7)
    assert step.impact.step[0] / step.duration == pytest.approx(OFF_GRID, abs=1e-4)
    forces = np.array([walker.grf(x, u) for x, u in zip(step.states, step.torques)])
    mu = walker.friction_cone.mu
    assert forces[:, 1].min() > 0.0
    assert np.abs(forces[:, 0] / forces[:, 1]).max() < mu
    impulse = step.impact.impulse
    assert impulse[1] > 0.0 and abs(impulse[0] / impulse[1]) < mu
    moduli = [np.hypot(*value) for value in gait.properties["eigenvalues"]]
    assert max(moduli) < 1.0


def test_an_off_grid_gait_lies_between_its_neighbours(off_grid):
    """The warm start keeps the family on one branch: step length between 0.5's and 0.6's."""
    gait, _ = off_grid
    lengths = [load_gait(speed).properties["step_length"] for speed in (0.5, 0.6)]
    assert lengths[0] < gait.properties["step_length"] < lengths[1]


def test_an_off_grid_gait_is_cached_and_read_back(walker, off_grid, monkeypatch):
    gait, path = off_grid
    assert path.is_file()
    monkeypatch.setenv("GAITSTOP_CACHE", str(path.parent))

    def no_solve(*arguments, **keywords):
        raise AssertionError("a cached gait was optimised again")

    monkeypatch.setattr(gait_family, "make_gait", no_solve)
    again = gait_at(walker, OFF_GRID)
    np.testing.assert_array_equal(again.constraints.coefficients, gait.constraints.coefficients)
    np.testing.assert_array_equal(again.fixed_point, gait.fixed_point)


@pytest.mark.parametrize("speed", [0.2, 1.2, float("nan"), "fast"])
def test_a_speed_outside_the_range_is_named(walker, speed):
    with pytest.raises(SettingError, match=r"speed.*\[0.3, 0.9\]"):
        gait_at(walker, speed)


@pytest.fixture(scope="module")
def slowest_check(walker):
    """The 0.4 m/s gait's check on the closed loop."""
    gait = load_gait(0.4)
    return check_gait(gait.controller(walker), gait.fixed_point)


def test_each_failed_check_is_named(walker, slowest_check):
    check = slowest_check
    assert check_failures(check, walker.friction_cone.mu) == []
    broken = {
        "residual": (1e-3, "no fixed point"),
        "eigenvalues": (np.array([1.2, 0.1]), "unstable"),
        "min_normal_force": (-1.0, "lifts"),
        "max_friction_ratio": (0.31, "slips in single support"),
        "impact_friction_ratio": (0.5, "slips at the impact"),
        "lift_velocity": (-0.1, "does not lift"),
    }
    for field, (value, words) in broken.items():
        failures = check_failures(dataclasses.replace(check, **{field: value}), 0.3)
        assert len(failures) == 1 and words in failures[0], field


def test_a_gait_the_optimiser_misses_or_that_fails_its_check_is_a_gait_error(
    walker, slowest_check, monkeypatch
):
    gait = load_gait(0.4)
    solved = GaitSolution(
        constraints=gait.constraints,
        zeta_minus=1.0,
        post_impact_state=gait.fixed_point,
        step_length=0.2,
        step_duration=0.5,
        cost=1.0,
        restricted_eigenvalue=0.7,
        success=True,
        status="Solve_Succeeded",
        iterations=1,
    )
    monkeypatch.setattr(gait_family, "optimise_gait", lambda *a, **k: solved)
    broken = dataclasses.replace(slowest_check, residual=1.0)
    monkeypatch.setattr(gait_family, "check_gait", lambda *a, **k: broken)
    with pytest.raises(GaitError, match="0.4 m/s: no fixed point"):
        gait_family.make_gait(walker, 0.4)
    missed = dataclasses.replace(solved, success=False, status="Infeasible_Problem_Detected")
    monkeypatch.setattr(gait_family, "optimise_gait", lambda *a, **k: missed)
    with pytest.raises(GaitError, match="found none \\(Infeasible_Problem_Detected\\)"):
        gait_family.make_gait(walker, 0.4)
