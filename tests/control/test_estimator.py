"""The state estimator: its covariance (symmetric, positive definite, the steady-state
Kalman filter's at x*), its error below the sensor's, and the MPC that plans from it."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

import gaitstop
from gaitstop.control.estimator import StateEstimator
from gaitstop.errors import SettingError
from gaitstop.sweep.states import post_impact_state

PERIOD = 1e-3


@pytest.fixture(scope="module")
def rabbit(models):
    return models["rabbit"]


def _fine_step(biped, x, torque, substeps=10):
    """The true motion over one period: semi-implicit Euler on a 10x finer grid."""
    n, h = biped.n_links, PERIOD / substeps
    x = x.copy()
    for _ in range(substeps):
        x[n:] += h * biped.dynamics(x, torque)[n:]
        x[:n] += h * x[n:]
    return x


def test_the_covariance_stays_symmetric_positive_definite_and_reaches_the_steady_state(rabbit):
    sigma = 1e-2
    estimator = StateEstimator(rabbit, PERIOD, sigma)
    estimator.reset(rabbit.equilibrium)
    u_star = rabbit.equilibrium_input
    for _ in range(3000):
        estimator.update(rabbit.equilibrium, u_star)
        P = estimator.covariance
        np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(P).min() > 0.0
    _, F_covariance = estimator.predict(u_star)
    jacobian = rabbit.dynamics_derivatives(rabbit.equilibrium, u_star).state
    n = rabbit.n_links
    F = np.eye(2 * n) + PERIOD * jacobian
    F[:n] += PERIOD**2 * jacobian[n:]
    R, Q = estimator.measurement_covariance, estimator.process_covariance
    prior = solve_discrete_are(F.T, np.eye(2 * n), Q, R)
    posterior = prior - prior @ np.linalg.solve(prior + R, prior)
    scale = np.abs(posterior).max()
    np.testing.assert_allclose(estimator.covariance, posterior, rtol=1e-2, atol=1e-3 * scale)
    # It trusts its model more than the sensor: every variance below σ².
    assert np.all(np.diag(posterior) < sigma**2)


@pytest.mark.parametrize("level", [0.25, 1.0])
def test_the_estimate_is_nearer_the_state_than_the_measurement(rabbit, level):
    """Along a fall with noise σ = 1e-2, the estimate's error is at most half the sensor's."""
    sigma = 1e-2
    rng = np.random.default_rng(3)
    estimator = StateEstimator(rabbit, PERIOD, sigma)
    x = post_impact_state(rabbit, level, 2)
    torque = rabbit.equilibrium_input
    estimator.reset(x + sigma * rng.standard_normal(x.size))
    errors, noise = [], []
    for step in range(250):
        x = _fine_step(rabbit, x, torque)
        measurement = x + sigma * rng.standard_normal(x.size)
        estimate = estimator.update(measurement, torque)
        if step >= 50:
            errors.append(estimate - x)
            noise.append(measurement - x)
    assert np.sqrt(np.mean(np.square(errors))) < 0.5 * np.sqrt(np.mean(np.square(noise)))


def test_estimator_settings_are_checked(rabbit):
    with pytest.raises(SettingError, match="measurement_noise"):
        StateEstimator(rabbit, PERIOD, 0.0)
    with pytest.raises(SettingError, match="model_uncertainty"):
        StateEstimator(rabbit, PERIOD, 1e-2, model_uncertainty=-1.0)
    with pytest.raises(SettingError, match="measurement_noise"):
        gaitstop.make_controller(rabbit, "mpc", measurement_noise=np.nan)


def test_the_mpc_plans_from_the_estimate_when_told_the_noise(rabbit):
    mpc = gaitstop.make_controller(rabbit, "mpc", measurement_noise=1e-2)
    plain = gaitstop.make_controller(rabbit, "mpc")
    assert plain.estimator is None
    x0 = post_impact_state(rabbit, 0.5, 1)
    for controller in (mpc, plain):
        controller.reset(x0, np.zeros(2))
    first = mpc.command(0.0, x0)
    np.testing.assert_array_equal(first, plain.command(0.0, x0))  # the first is the measurement
    np.testing.assert_array_equal(mpc.estimator.estimate, x0)
    measured = x0 + np.array([0.02, -0.02, 0.02, 0.0, 0.0, 0.0])
    mpc.command(PERIOD, measured)
    assert not np.allclose(mpc.estimator.estimate, measured)
