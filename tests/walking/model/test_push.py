"""A push on the hip while walking: its force, the GRF under it (two ways), its clock."""

import numpy as np
import pinocchio as pin
import pytest

import gaitstop
from gaitstop.errors import SettingError
from gaitstop.walking import ImpactMap, WalkingPush, load_gait, simulate_step
from gaitstop.walking.model.floating_contact import FloatingWalker

PLANE = [0, 2]


def test_the_grf_under_a_push_is_pinocchios_contact_force(walker):
    """Newton less the push against the free-flyer model's contact force with J_hipᵀ F added."""
    floating = FloatingWalker(walker)
    hip = floating.model.getFrameId("hip")
    models, datas, data = floating._contacts["stance_foot"]
    rng = np.random.default_rng(3)
    for _ in range(8):
        x = np.concatenate([rng.uniform(-0.8, 0.8, 5), rng.normal(0.0, 1.5, 5)])
        u, force = rng.uniform(-80.0, 80.0, 4), rng.uniform(-200.0, 200.0, 2)
        q, v = floating.floating_state(x)
        jacobian = pin.computeFrameJacobian(floating.model, data, q, hip, pin.LOCAL_WORLD_ALIGNED)[
            PLANE
        ]
        tau = np.concatenate([np.zeros(6), u]) + jacobian.T @ force
        pin.constraintDynamics(floating.model, data, q, v, tau, models, datas, floating.settings)
        np.testing.assert_allclose(walker.grf(x, u, force), data.lambda_c[PLANE], atol=1e-7)


def test_no_push_is_no_force(walker):
    x = np.concatenate([np.full(5, 0.1), np.full(5, -0.3)])
    u = np.ones(4)
    np.testing.assert_array_equal(walker.dynamics(x, u, None), walker.dynamics(x, u))
    np.testing.assert_allclose(walker.grf(x, u, np.zeros(2)), walker.grf(x, u), atol=1e-9)


def test_a_push_acts_over_its_window_on_the_walks_clock(walker, gait):
    """Step started 0.3 s into the walk, push from 0.45 s for 0.1 s: samples 150-249 pushed."""
    controller = gait.controller(walker)
    impact_map = ImpactMap(walker)
    push = WalkingPush(time=0.45, impulse=6.0, duration=0.1)
    plain = simulate_step(controller, gait.fixed_point, impact_map=impact_map)
    pushed = simulate_step(
        controller, gait.fixed_point, impact_map=impact_map, push=push, start=0.3
    )
    assert pushed.hip_forces.shape == (pushed.times.size, 2)
    on = np.flatnonzero(pushed.hip_forces[:, 0])
    assert (on[0], on[-1], on.size) == (150, 249, 100)
    np.testing.assert_allclose(pushed.hip_forces[on], [[60.0, 0.0]] * on.size)
    np.testing.assert_array_equal(pushed.states[:151], plain.states[:151])
    assert not np.allclose(pushed.states[152], plain.states[152])
    # forward push: the hip moves forward faster than unpushed at the window's end
    n = walker.n_links
    hip_rate = [walker.hip_jacobian(s[:n]) @ s[n:] for s in (pushed.states[250], plain.states[250])]
    assert hip_rate[0][0] > hip_rate[1][0]


def test_a_step_the_push_misses_records_no_force(walker, gait):
    late = WalkingPush(time=5.0, impulse=6.0)
    step = simulate_step(gait.controller(walker), gait.fixed_point, push=late)
    assert step.hip_forces is None and step.hip_force(0) is None


@pytest.mark.parametrize(
    "fields",
    [
        {"time": -0.1, "impulse": 1.0},
        {"time": 0.1, "impulse": float("nan")},
        {"time": 0.1, "impulse": 1.0, "duration": 0.0},
        {"time": 0.1, "impulse": 1.0, "duration": 2.0},
        {"time": "soon", "impulse": 1.0},
    ],
)
def test_bad_pushes_are_named(fields):
    with pytest.raises(SettingError, match="push"):
        WalkingPush(**fields)


def test_a_push_after_the_stop_command_or_off_the_pinned_walker_is_refused():
    duration = load_gait(0.6).properties["step_duration"]
    late = WalkingPush(time=1.2 * duration, impulse=2.0)
    with pytest.raises(SettingError, match="before the stop command"):
        gaitstop.walk_to_stop("rabbit5", 0.6, stop_at=1.25 * duration, push=late)
    with pytest.raises(SettingError, match="pinned walker only"):
        gaitstop.terminate("rabbit5", 0.6, push=late, plant="mujoco")
    with pytest.raises(SettingError, match="WalkingPush"):
        gaitstop.walk_to_stop("rabbit5", 0.6, push=(0.1, 2.0))
