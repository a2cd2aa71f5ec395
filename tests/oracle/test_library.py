"""The recovery library: built from the oracle's verified plans, looked up by the nearest
start, kept under the model's fingerprint, and the MPC's start plan at every reset."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import gaitstop
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError, StateError
from gaitstop.model.time_scale import time_scale
from gaitstop.oracle import OracleSettings
from gaitstop.oracle.library import (
    RecoveryLibrary,
    build_library,
    cached_library,
    library_path,
    model_fingerprint,
    mpc_plan_settings,
)

# The oracle test's state that the switching controller drops (it has a verified plan),
# and one whose admissible set is empty (no plan).
DROPPED = np.array([1.66205753, -0.05811745, -0.08193672, 0.64915138, -0.64915138, 0.64915138])
BLOCKED = np.array([1.3175768, -0.17145578, -0.2336223, 3.0, 3.0, -3.0])


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


def _plan(start: np.ndarray, marker: float) -> Plan:
    times = np.linspace(0.0, 0.01, 11)
    states = np.tile(start, (11, 1))
    torques = np.full((11, 2), marker)
    return Plan(times, states, torques, torques.copy(), np.zeros((11, 2)), 1e-3)


def _synthetic(rabbit, count: int = 25, seed: int = 5) -> RecoveryLibrary:
    rng = np.random.default_rng(seed)
    starts = rabbit.equilibrium + rng.normal(0.0, [0.2, 0.2, 0.2, 1.0, 1.0, 1.0], (count, 6))
    plans = tuple(_plan(start, float(k)) for k, start in enumerate(starts))
    return RecoveryLibrary("rabbit", "test", starts, plans, time_scale(rabbit), np.zeros((0, 6)))


def test_the_lookup_is_the_nearest_start_in_the_scaled_metric(rabbit):
    library = _synthetic(rabbit)
    T = library.time_scale
    rng = np.random.default_rng(6)
    for _ in range(20):
        x0 = rabbit.equilibrium + rng.normal(0.0, [0.2, 0.2, 0.2, 1.0, 1.0, 1.0])
        brute = [
            np.sqrt(np.sum((s[:3] - x0[:3]) ** 2) + T**2 * np.sum((s[3:] - x0[3:]) ** 2))
            for s in library.states
        ]
        plan, distance = library.nearest(x0)
        assert plan is library.plans[int(np.argmin(brute))]
        assert distance == pytest.approx(min(brute))
    plan, distance = library.nearest(library.states[7])
    assert plan is library.plans[7] and distance == 0.0
    empty = RecoveryLibrary("rabbit", "test", np.zeros((0, 6)), (), T, np.zeros((3, 6)))
    assert empty.nearest(x0) == (None, np.inf)
    with pytest.raises(StateError, match="finite"):
        library.nearest(np.full(6, np.nan))
    with pytest.raises(StateError):
        library.nearest(np.zeros(4))


def test_a_saved_library_reads_back_and_a_foreign_file_is_refused(rabbit, tmp_path):
    library = _synthetic(rabbit, count=4)
    path = library.save(tmp_path / "library.npz")
    again = RecoveryLibrary.load(path)
    assert (again.robot, again.fingerprint, again.tried) == ("rabbit", "test", 4)
    np.testing.assert_array_equal(again.states, library.states)
    for mine, theirs in zip(library.plans, again.plans):
        for name in ("times", "states", "torques", "commands", "grf"):
            np.testing.assert_array_equal(getattr(mine, name), getattr(theirs, name))
        assert mine.period == theirs.period
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, something=np.zeros(3))
    with pytest.raises(SettingError, match="library"):
        RecoveryLibrary.load(foreign)
    (tmp_path / "text.npz").write_text("not a library")
    with pytest.raises(SettingError, match="cannot be read"):
        RecoveryLibrary.load(tmp_path / "text.npz")


def test_the_fingerprint_follows_the_model_and_the_oracle(rabbit):
    settings = OracleSettings()
    same = gaitstop.load_biped("rabbit")
    assert model_fingerprint(same, settings) == model_fingerprint(rabbit, settings)
    lighter_gravity = gaitstop.load_biped("rabbit", gravity=9.0)
    assert model_fingerprint(lighter_gravity, settings) != model_fingerprint(rabbit, settings)
    slippery = gaitstop.load_biped("rabbit", friction_coefficient=0.5)
    assert model_fingerprint(slippery, settings) != model_fingerprint(rabbit, settings)
    assert model_fingerprint(rabbit, OracleSettings(margin=9.0)) != model_fingerprint(
        rabbit, settings
    )
    assert library_path(rabbit) != library_path(rabbit, settings)


def test_a_built_library_keeps_the_verified_plans_only(rabbit, tmp_path, monkeypatch):
    """In this process with a stand-in oracle (its solves are test_oracle's), and on Dask
    with the real one on a state it rules out at t = 0 (no solve)."""
    from gaitstop.oracle import library as module

    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path))
    settings = OracleSettings()

    def answer(biped, x0, settings):
        plan = _plan(x0, 2.0) if np.array_equal(x0, DROPPED) else None
        return type("Verdict", (), {"plan": plan})()

    with monkeypatch.context() as patch:
        patch.setattr(module, "recoverability", answer)
        library = build_library(rabbit, [BLOCKED, DROPPED], settings=settings, progress=False)
    assert library.tried == 2 and len(library) == 1
    np.testing.assert_array_equal(library.states[0], DROPPED)
    assert library.plans[0].torques[0, 0] == 2.0
    assert library.fingerprint == model_fingerprint(rabbit, settings)
    assert cached_library(rabbit, settings) is None
    library.save(library_path(rabbit, settings))
    assert len(cached_library(rabbit, settings)) == 1
    on_dask = build_library(rabbit, [BLOCKED], settings=settings, workers=2, progress=False)
    assert on_dask.tried == 1 and len(on_dask) == 0 and on_dask.states.shape == (0, 6)
    with pytest.raises(SettingError, match="workers"):
        build_library(rabbit, [DROPPED], settings=settings, workers=0)
    with pytest.raises(SettingError, match="states"):
        build_library(rabbit, [], settings=settings)


def test_the_mpc_starts_from_the_nearest_library_plan(rabbit, tmp_path, monkeypatch):
    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path))
    with pytest.warns(UserWarning, match="gaitstop library build --robot rabbit"):
        without = gaitstop.make_controller(rabbit, "mpc-library")
    without.reset(rabbit.equilibrium, np.zeros(2))
    assert without.library is None and without.start_plan is None
    library = _synthetic(rabbit)
    library.save(library_path(rabbit))
    mpc = gaitstop.make_controller(rabbit, "mpc-library")
    for index in (3, 11):
        mpc.reset(library.states[index], np.zeros(2))
        assert mpc.start_plan.torques[0, 0] == index and mpc.library_distance == 0.0
    plain = gaitstop.make_controller(rabbit, "mpc")
    plain.reset(library.states[3], np.zeros(2))
    assert plain.start_plan is None and plain.library_distance == np.inf


def test_the_library_plans_keep_inside_the_mpcs_own_cone_and_clearance(rabbit):
    settings = mpc_plan_settings(rabbit)
    mpc = gaitstop.make_controller(rabbit, "mpc")
    weights = mpc.settings.weights
    assert settings.cone_margins == mpc.margins
    assert settings.margin == pytest.approx(weights.relaxation * rabbit.total_mass * rabbit.gravity)
    assert settings.ground_clearance == weights.clearance
    assert settings.clearance_margin == weights.clearance_relaxation > 0.0
    assert settings.range_margin == weights.clearance_relaxation > 0.0


def test_the_oracle_on_reset_plans_from_the_very_state(rabbit, monkeypatch):
    """It asks the oracle about x0 itself, with the MPC's own cone (the solve is the
    oracle's, tested in test_oracle; here a stand-in answers)."""
    from gaitstop.oracle import library as module
    from gaitstop.oracle.library import OracleOnReset

    asked = []

    def answer(biped, x0, settings):
        asked.append((x0.copy(), settings))
        plan = _plan(x0, 1.0) if x0[3] < 2.0 else None
        return type("Verdict", (), {"plan": plan})()

    monkeypatch.setattr(module, "recoverability", answer)
    exact = OracleOnReset(rabbit)
    plan, distance = exact.nearest(DROPPED)
    assert distance == 0.0 and np.array_equal(plan.states[0], DROPPED)
    assert exact.nearest(BLOCKED) == (None, np.inf)
    np.testing.assert_array_equal(asked[1][0], BLOCKED)
    assert asked[0][1] == mpc_plan_settings(rabbit)
    graded = gaitstop.make_controller(rabbit, "mpc-oracle")
    levels = graded.levels  # each level asks inside its own cone
    assert levels.robust.settings == mpc_plan_settings(rabbit, graded.robust.settings)
    assert levels.light.settings == mpc_plan_settings(rabbit, graded.light.settings)
    assert levels.robust.settings == mpc_plan_settings(rabbit)
    assert levels.light.settings.cone_margins.friction_coefficient > (
        levels.robust.settings.cone_margins.friction_coefficient
    )
    # the robust level where its cone has a plan, else the light level with its own
    asked.clear()
    assert levels.level(DROPPED)[0] == "robust" and len(asked) == 1
    assert levels.level(BLOCKED) == ("light", None) and len(asked) == 3
    assert asked[2][1] == levels.light.settings


def test_a_study_can_keep_its_libraries_apart_from_the_users(rabbit, tmp_path, monkeypatch):
    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path / "cache"))
    users = library_path(rabbit)
    assert users.parent == tmp_path / "cache"
    monkeypatch.setenv("GAITSTOP_LIBRARIES", str(tmp_path / "study"))
    apart = library_path(rabbit)
    assert apart.parent == tmp_path / "study" and apart.name == users.name
    monkeypatch.setenv("GAITSTOP_LIBRARIES", "")  # set but empty: the cache, as by default
    assert library_path(rabbit) == users


def test_a_library_is_saved_into_a_folder_that_does_not_exist_yet(rabbit, tmp_path, monkeypatch):
    monkeypatch.setenv("GAITSTOP_LIBRARIES", str(tmp_path / "new" / "libraries"))
    library = _synthetic(rabbit, count=3)
    path = library.save(library_path(rabbit))
    assert path.parent == tmp_path / "new" / "libraries"
    assert len(RecoveryLibrary.load(path)) == len(library)


def test_the_graded_library_levels_a_run_by_the_nearest_evidence(rabbit, monkeypatch):
    """The light library holds the states the robust search missed, planned in the light
    cone; a run takes the level of the nearest evidence: a robust plan, a light plan, or a
    state neither search planned (the light level from the straight line)."""
    from gaitstop.oracle import library as module
    from gaitstop.oracle.library import LibraryLevels, build_graded_library, light_plan_settings

    light_settings = light_plan_settings(rabbit)
    asked = []

    def answer(biped, x0, settings):
        asked.append(settings)
        robust = settings == mpc_plan_settings(rabbit)
        found = x0[3] < 0.0 if robust else x0[3] < 2.0  # the light cone reaches further
        plan = _plan(x0, 1.0 if robust else 2.0) if found else None
        return type("Verdict", (), {"plan": plan})()

    monkeypatch.setattr(module, "recoverability", answer)
    states = [rabbit.equilibrium + np.r_[0, 0, 0, v, 0, 0] for v in (-1.0, -0.5, 0.5, 1.0, 3.0)]
    robust, light = build_graded_library(rabbit, states, progress=False)
    assert len(robust) == 2 and robust.tried == 5 and len(light) == 2 and light.tried == 3
    np.testing.assert_array_equal(robust.unplanned, states[2:])
    np.testing.assert_array_equal(light.unplanned, states[4:])
    assert light.fingerprint == model_fingerprint(rabbit, light_settings)
    assert asked.count(light_settings) == 3 and light_settings != mpc_plan_settings(rabbit)
    levels = LibraryLevels(robust, light)
    for speed, level, marker in (
        (-0.8, "robust", 1.0),
        (0.8, "light", 2.0),
        (-0.25, "robust", 1.0),
    ):
        chosen, plan = levels.level(rabbit.equilibrium + np.r_[0, 0, 0, speed, 0, 0])
        assert chosen == level and plan.torques[0, 0] == marker
    # nearest 3.0 rad/s, which neither level planned: light, from the straight line
    assert levels.level(rabbit.equilibrium + np.r_[0, 0, 0, 2.9, 0, 0]) == ("light", None)
    nothing = np.zeros((0, 6))
    empty = RecoveryLibrary("rabbit", "test", nothing, (), robust.time_scale, nothing)
    assert LibraryLevels(robust, empty).level(states[3]) == ("light", None)
    assert LibraryLevels(empty, empty).level(states[3]) == ("robust", None)
    with pytest.raises(SettingError, match="library"):
        LibraryLevels(robust, RecoveryLibrary("acrobot", "t", nothing[:, :4], (), 1.0, nothing))


def test_mpc_library_is_graded_when_both_levels_libraries_are_cached(rabbit, tmp_path, monkeypatch):
    from gaitstop.control.graded_mpc import GradedMPC
    from gaitstop.oracle.library import light_plan_settings

    monkeypatch.setenv("GAITSTOP_LIBRARIES", str(tmp_path))
    light = _synthetic(rabbit, count=2, seed=8)  # planned where the robust search was not
    robust = dataclasses.replace(_synthetic(rabbit, count=3), unplanned=light.states)
    robust.save(library_path(rabbit))
    plain = gaitstop.make_controller(rabbit, "mpc-library")
    assert not isinstance(plain, GradedMPC) and len(plain.library) == 3
    light.save(library_path(rabbit, light_plan_settings(rabbit)))
    graded = gaitstop.make_controller(rabbit, "mpc-library")
    assert isinstance(graded, GradedMPC)
    assert (len(graded.levels.robust), len(graded.levels.light)) == (3, 2)
    graded.reset(graded.levels.light.states[1], np.zeros(2))
    assert graded.level == "light" and graded.start_plan is graded.levels.light.plans[1]
