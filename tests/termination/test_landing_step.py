"""A landing step: from a step's start onto a slower gait's touchdown, as slowly as it can."""

from __future__ import annotations

import numpy as np
import pytest

from gaitstop.termination.landing_step import LandingPlanner, landing_steps
from gaitstop.termination.slowing import SLOWING_MARGIN, hip_speed, slowing_step
from gaitstop.walking import load_gait, load_walker, simulate_step
from gaitstop.walking.hzd.controller import HZDController


@pytest.fixture(scope="module")
def walker():
    return load_walker("rabbit5")


@pytest.fixture(scope="module")
def planner(walker):
    return LandingPlanner(walker)


@pytest.fixture(scope="module")
def fast():
    return load_gait(0.6)


@pytest.fixture(scope="module")
def landings(walker, planner, fast):
    """Landings from the 0.6 m/s orbit onto the 0.3 and 0.4 m/s gaits' surfaces."""
    x = fast.fixed_point
    walking = fast.constraints.started_at(x)
    return landing_steps(planner, x, walking, fast, [load_gait(0.3), load_gait(0.4)], simulate_step)


def test_the_orbit_energy_is_the_gaits_own_touchdown_simulated(walker, planner):
    """ζ⁻* from the restricted Poincaré map equals σ⁻²/2 at the end of a simulated step."""
    gait = load_gait(0.4)
    step = simulate_step(gait.controller(walker), gait.fixed_point)
    n = walker.n_links
    before = step.states[-1]
    sigma = float(walker.mass_matrix(before[:n])[0] @ before[n:])
    assert planner.orbit_energy(gait) == pytest.approx(0.5 * sigma**2, rel=1e-3)


def test_a_landing_starts_without_a_jump_and_ends_on_the_targets_touchdown(walker, planner, fast):
    x = fast.fixed_point
    walking = fast.constraints.started_at(x)
    target = load_gait(0.3)
    plan = planner.plan(x, walking, target)
    assert plan.feasible and plan.touchdown_energy >= plan.orbit_energy * (1 - 1e-9)
    constraints, ending = plan.constraints, target.constraints
    n = walker.n_links
    theta = walker.phase(x[:n])
    assert constraints.theta_plus == pytest.approx(theta)
    np.testing.assert_allclose(constraints.desired(theta, 0), x[1:n], atol=1e-9)
    theta_rate = walker.phase_coefficients @ x[n:]
    np.testing.assert_allclose(constraints.desired(theta, 1), x[n + 1 :] / theta_rate, atol=1e-9)
    np.testing.assert_allclose(constraints.desired(theta, 2), walking.desired(theta, 2), atol=1e-7)
    for order in (0, 1):
        np.testing.assert_allclose(
            constraints.desired(ending.theta_minus, order),
            ending.desired(ending.theta_minus, order),
            atol=1e-9,
        )


def test_a_simulated_landing_arrives_on_the_targets_surface_slower(walker, landings, fast):
    """After its impact the walker is in the target's post-impact configuration, on its
    surface (the velocity along the gait's), and slower than walking on would leave it."""
    assert len(landings) == 2
    on = simulate_step(fast.controller(walker), fast.fixed_point)
    n = walker.n_links
    for landing in landings:
        after = landing.step.impact.state
        target = landing.target
        np.testing.assert_allclose(after[:n], target.fixed_point[:n], atol=5e-3)
        direction = target.fixed_point[n:] / np.linalg.norm(target.fixed_point[n:])
        assert abs(after[n:] @ direction) / np.linalg.norm(after[n:]) > 0.999
        assert landing.speed < hip_speed(walker, on.impact.state) - 0.1
        assert landing.walked.constraints is landing.controller.constraints
        assert (
            landing.walked.gains == fast.gains
            and landing.walked.target_speed == target.target_speed
        )


def test_the_landing_nearest_its_orbit_is_taken_the_slower_on_a_tie(walker, landings, fast):
    """From the 0.6 m/s orbit: the 0.4 and 0.3 m/s gaits' orbits are out of reach in one
    step (their excess is positive); the one with the least excess is taken, and of two
    within rounding of the same excess the slower target."""
    from dataclasses import replace

    weight = walker.total_mass * walker.gravity
    assert all(landing.margin >= SLOWING_MARGIN * weight for landing in landings)
    assert all(landing.excess > 0.0 for landing in landings)
    chosen = slowing_step(walker, fast.fixed_point, fast, [fast], simulate_step, landings=landings)
    assert chosen is min(landings, key=lambda landing: landing.excess)
    assert isinstance(chosen.controller, HZDController)
    tied = [replace(landing, excess=0.0) for landing in landings]
    chosen = slowing_step(walker, fast.fixed_point, fast, [fast], simulate_step, landings=tied)
    assert chosen.target.target_speed == min(landing.target.target_speed for landing in tied)


def test_a_landing_one_gait_down_lands_on_its_orbit(walker, planner, fast):
    """0.6 → 0.5 m/s in one step: the touchdown energy reaches the 0.5 m/s orbit's (excess 0)
    and the simulated impact lands on its fixed point."""
    x = fast.fixed_point
    five = load_gait(0.5)
    (landing,) = landing_steps(
        planner, x, fast.constraints.started_at(x), fast, [five], simulate_step
    )
    assert abs(landing.excess) < 1e-3
    np.testing.assert_allclose(landing.step.impact.state, five.fixed_point, atol=2e-3)
