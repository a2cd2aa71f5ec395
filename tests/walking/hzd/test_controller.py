"""The HZD controller linearises the output dynamics: ÿ = −K_p y − K_d ẏ, then clips."""

import numpy as np
import pytest

from gaitstop.walking import HZDController, HZDGains, load_gait

RNG_SEED = 13


@pytest.fixture(scope="module")
def controller(walker):
    return load_gait(0.6).controller(walker)


def _output_acceleration(controller, x, u, step=1e-6):
    """ÿ by differentiating ẏ along ẋ = f(x, u) numerically."""
    rate = controller.walker.dynamics(x, u)
    ahead = controller.constraints.outputs(x + step * rate)[1]
    behind = controller.constraints.outputs(x - step * rate)[1]
    return (ahead - behind) / (2 * step)


def test_output_dynamics_are_the_pd_law_off_the_surface(walker, controller):
    rng = np.random.default_rng(RNG_SEED)
    gains = controller.gains
    for s in (0.1, 0.5, 0.8):
        theta = controller.constraints.theta_plus + s * controller.constraints.span
        x = controller.constraints.surface_state(theta, 0.8)
        x = x + np.concatenate(
            [np.zeros(1), 0.02 * rng.standard_normal(4), 0.1 * rng.standard_normal(5)]
        )
        u = controller.unsaturated(x)
        y, y_rate = controller.constraints.outputs(x)
        expected = -gains.proportional * y - gains.derivative * y_rate
        np.testing.assert_allclose(_output_acceleration(controller, x, u), expected, atol=1e-5)


def test_outputs_decay_as_a_critically_damped_pair(walker, controller):
    """From y(0) = y0, ẏ(0) = 0 the closed loop follows y = y0 (1 + ωt) e^(−ωt), ω = 20."""
    x = controller.constraints.surface_state(controller.constraints.theta_plus, 0.8)
    x[2] += 0.01
    y0 = controller.constraints.outputs(x)[0]
    step, elapsed = 1e-4, 0.1
    for _ in range(int(round(elapsed / step))):
        k1 = walker.dynamics(x, controller(x))
        k2 = walker.dynamics(x + 0.5 * step * k1, controller(x + 0.5 * step * k1))
        k3 = walker.dynamics(x + 0.5 * step * k2, controller(x + 0.5 * step * k2))
        k4 = walker.dynamics(x + step * k3, controller(x + step * k3))
        x = x + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    omega = 20.0
    expected = y0 * (1 + omega * elapsed) * np.exp(-omega * elapsed)
    np.testing.assert_allclose(controller.constraints.outputs(x)[0], expected, atol=1e-9)


def test_torques_are_clipped_at_the_limits(walker, controller):
    stiff = HZDController(walker, controller.constraints, HZDGains(1e6, 2e3))
    x = controller.constraints.surface_state(controller.constraints.theta_plus, 0.8)
    x[2] += 0.2
    raw = stiff.unsaturated(x)
    assert np.abs(raw).max() > 100.0
    np.testing.assert_allclose(stiff(x), np.clip(raw, -100.0, 100.0))
