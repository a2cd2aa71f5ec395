"""Gains carried to each robot's own time scale and weight (issue 11)."""

import numpy as np
import pytest

import gaitstop
from gaitstop.control.balancing import BalancingGains
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.supervisor import SwitchingSettings
from gaitstop.model import time_scale as scales
from gaitstop.model.actuator import THESIS_BANDWIDTH, default_actuators
from gaitstop.model.example_robots import load_example_robot


def test_reference_scales_are_rabbits_own_so_rabbit_keeps_its_tuned_gains():
    rabbit = gaitstop.load_biped("rabbit")
    assert scales.time_scale(rabbit) == scales.REFERENCE_TIME_SCALE
    assert BalancingGains.for_robot(rabbit) == BalancingGains()
    assert MPCSettings.for_robot(rabbit) == MPCSettings()
    assert SwitchingSettings.for_robot(rabbit) == SwitchingSettings()


def _output_poles(gains: BalancingGains) -> np.ndarray:
    return np.sort(np.roots([1.0, gains.k2, gains.k1, gains.k0]).real)


@pytest.mark.parametrize("name", ["bolt", "solo12", "talos", "double_pendulum"])
def test_per_robot_gains_have_the_same_poles_in_the_robots_own_time(name):
    rabbit = gaitstop.load_biped("rabbit")
    robot = load_example_robot(name)
    reference = _output_poles(BalancingGains.for_robot(rabbit)) * scales.time_scale(rabbit)
    carried = _output_poles(BalancingGains.for_robot(robot)) * scales.time_scale(robot)
    np.testing.assert_allclose(carried, reference, rtol=1e-9)
    assert BalancingGains.for_robot(robot).k * scales.time_scale(robot) == pytest.approx(
        BalancingGains().k * scales.REFERENCE_TIME_SCALE
    )
    # the horizon in units of the slower of √(ℓ/g) and the actuators' 1/a (RABBIT's a here):
    # never shorter than RABBIT's in seconds, longer in proportion on a slower (taller) robot
    horizon = sum(MPCSettings.for_robot(robot).intervals)
    tuned = sum(MPCSettings().intervals)
    body = tuned * scales.time_scale(robot) / scales.REFERENCE_TIME_SCALE
    assert horizon == pytest.approx(max(body, tuned))
    duration = SwitchingSettings.for_robot(robot).max_grf_duration / scales.time_scale(robot)
    assert duration == pytest.approx(
        SwitchingSettings().max_grf_duration / scales.REFERENCE_TIME_SCALE
    )


def test_the_horizon_follows_the_slower_of_the_body_and_the_actuators():
    """Bolt's body is ~1.6 × RABBIT's speed: with RABBIT's actuators its horizon stays
    RABBIT's 0.72 s (the actuators' time); with actuators twice as fast, its body's time."""
    bolt = load_example_robot("bolt")
    tuned = sum(MPCSettings().intervals)
    assert scales.speed_ratio(bolt) > 1.5
    assert sum(MPCSettings.for_robot(bolt).intervals) == pytest.approx(tuned)
    fast = MPCSettings.for_robot(bolt, actuator_bandwidth=2 * THESIS_BANDWIDTH)
    assert sum(fast.intervals) == pytest.approx(tuned / scales.speed_ratio(bolt))
    actuators = default_actuators(bolt, 2 * THESIS_BANDWIDTH)
    controller = gaitstop.make_controller(bolt, "mpc", actuators=actuators)
    assert controller.settings.intervals == fast.intervals


def test_given_fields_override_the_robots_defaults():
    bolt = gaitstop.load_biped("bolt")
    settings = MPCSettings.for_robot(bolt, replan_period=0.005)
    assert settings.replan_period == 0.005
    assert settings.intervals == MPCSettings.for_robot(bolt).intervals
    controller = gaitstop.make_controller(bolt, "switching", ddp_solver="compiled")
    assert controller.settings.ddp_solver == "compiled"
    assert controller.settings.max_grf_duration == pytest.approx(0.02 / scales.speed_ratio(bolt))


def test_placeholder_torque_limits_do_not_size_the_margins():
    """example-robot-data gives Bolt 1000 N m per joint; measured against that, the sampled
    torques put x* outside the planned cone (floor 20.6 N > its 12.3 N weight). The torque
    scale is m g ℓ there, and the limits where they are real (RABBIT)."""
    from gaitstop.control.margins import uncertainty_margins

    rabbit, bolt = gaitstop.load_biped("rabbit"), load_example_robot("bolt")
    np.testing.assert_array_equal(rabbit.torque_scale, rabbit.torque_limits)
    height = bolt.com(bolt.equilibrium[: bolt.n_links])[1]
    np.testing.assert_allclose(bolt.torque_scale, bolt.total_mass * bolt.gravity * height)
    margins = uncertainty_margins(bolt)
    weight_force = bolt.grf(bolt.equilibrium, bolt.equilibrium_input)
    G, h = margins.inequalities(bolt.friction_cone)
    assert margins.samples > 100
    assert np.all(G @ weight_force < h)
