"""The standing model on Pinocchio: structure, derivatives, energy, GRF two ways."""

import numpy as np
import pytest

from gaitstop.errors import StateError
from gaitstop.model.contact_dynamics import PointContactChain
from gaitstop.sim.integrators import rk4_step
from helpers import assert_jacobian_matches, random_states, random_torques


def test_mass_matrix_does_not_depend_on_q0(model):
    for x in random_states(model, 5, seed=1):
        q = x[: model.n_links]
        shifted = q.copy()
        shifted[0] += 1.234
        np.testing.assert_allclose(model.mass_matrix(q), model.mass_matrix(shifted), atol=1e-12)


def test_mass_matrix_is_symmetric_positive_definite(model):
    for x in random_states(model, 5, seed=2):
        D = model.mass_matrix(x[: model.n_links])
        np.testing.assert_allclose(D, D.T, atol=0.0)
        assert np.linalg.eigvalsh(D).min() > 0.0


def test_dynamics_solves_the_equation_of_motion(model):
    n = model.n_links
    for x, u in zip(random_states(model, 5, seed=3), random_torques(model, 5, seed=4)):
        q, v = x[:n], x[n:]
        acceleration = model.dynamics(x, u)[n:]
        residual = model.mass_matrix(q) @ acceleration + model.nonlinear_effects(q, v)
        np.testing.assert_allclose(residual, np.concatenate([[0.0], u]), atol=1e-9)


def test_dynamics_derivatives_match_finite_differences(model):
    for x, u in zip(random_states(model, 3, seed=5), random_torques(model, 3, seed=6)):
        derivatives = model.dynamics_derivatives(x, u)
        assert_jacobian_matches(lambda y, u=u: model.dynamics(y, u), derivatives.state, x)
        assert_jacobian_matches(lambda w, x=x: model.dynamics(x, w), derivatives.input, u)


def test_grf_affine_matches_grf_and_finite_differences(model):
    for x, u in zip(random_states(model, 3, seed=7), random_torques(model, 3, seed=8)):
        A, b = model.grf_affine(x)
        np.testing.assert_allclose(A @ u + b, model.grf(x, u), atol=1e-9 * model.total_mass)
        assert_jacobian_matches(lambda w, x=x: model.grf(x, w), A, u)


def test_grf_agrees_with_point_contact_dynamics(model):
    contact = PointContactChain(model.chain, model.gravity)
    n = model.n_links
    for x, u in zip(random_states(model, 10, seed=9), random_torques(model, 10, seed=10)):
        acceleration, force = contact.solve(x, u)
        np.testing.assert_allclose(force, model.grf(x, u), atol=1e-8, rtol=1e-10)
        np.testing.assert_allclose(acceleration, model.dynamics(x, u)[n:], atol=1e-8, rtol=1e-10)


def test_energy_is_conserved_without_torque(model):
    x = random_states(model, 1, seed=11, speed=1.0)[0]
    zero = np.zeros(model.n_inputs)
    initial = model.energy(x)
    scale = abs(initial) + model.total_mass * model.gravity * 0.1
    dt = 1e-3
    for _ in range(1000):
        x = rk4_step(model.dynamics, x, zero, dt)
    drift = abs(model.energy(x) - initial) / scale
    assert drift < 1e-6, f"relative energy drift {drift:.2e} over 1 s"


def test_rabbit_equilibrium_grf_is_its_weight(models):
    rabbit = models["rabbit"]
    np.testing.assert_allclose(rabbit.equilibrium[:3], [np.pi / 2, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(rabbit.equilibrium_input, 0.0, atol=1e-12)
    np.testing.assert_allclose(rabbit.grf(rabbit.equilibrium, np.zeros(2)), [0.0, 313.6], atol=1e-9)


def test_equilibrium_is_static_with_its_holding_torques(model):
    x_star, u_star = model.equilibrium, model.equilibrium_input
    np.testing.assert_allclose(model.dynamics(x_star, u_star), 0.0, atol=1e-9)
    assert abs(model.com(x_star[: model.n_links])[0]) < 1e-12
    assert model.com(x_star[: model.n_links])[1] > 0.0
    np.testing.assert_allclose(
        model.grf(x_star, u_star), [0.0, model.total_mass * model.gravity], atol=1e-9
    )


def test_bad_states_raise_typed_errors(models):
    rabbit = models["rabbit"]
    with pytest.raises(StateError, match="non-finite"):
        rabbit.check_state(np.array([1.0, np.nan, 0, 0, 0, 0]))
    with pytest.raises(StateError, match="shape"):
        rabbit.check_state(np.zeros(4))
    with pytest.raises(StateError, match="shape"):
        rabbit.check_input(np.zeros(3))
