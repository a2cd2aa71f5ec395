"""The CasADi twin against Pinocchio at random states."""

import numpy as np

from gaitstop.model.symbolic_twin import SymbolicTwin
from helpers import random_states, random_torques


def test_twin_matches_pinocchio(model):
    twin = SymbolicTwin(model.pin_model)
    n = model.n_links
    for x, u in zip(random_states(model, 10, seed=20), random_torques(model, 10, seed=21)):
        q, v = x[:n], x[n:]
        np.testing.assert_allclose(twin.evaluate("mass_matrix", q), model.mass_matrix(q), atol=1e-9)
        np.testing.assert_allclose(
            twin.evaluate("nonlinear_effects", q, v), model.nonlinear_effects(q, v), atol=1e-9
        )
        np.testing.assert_allclose(twin.evaluate("com", q), model.com(q), atol=1e-9)
        np.testing.assert_allclose(
            twin.evaluate("acceleration", q, v, u), model.dynamics(x, u)[n:], atol=1e-9
        )
        np.testing.assert_allclose(twin.evaluate("grf", q, v, u), model.grf(x, u), atol=1e-9)
        momentum = model.mass_matrix(q)[0] @ v
        np.testing.assert_allclose(twin.evaluate("conjugate_momentum", q, v), momentum, atol=1e-9)


def test_conjugate_momentum_rate_is_the_gravity_moment(models):
    """σ̇ = −m g x_c (notes §4): checked by differentiating the twin's σ along the flow."""
    import casadi as ca

    rabbit = models["rabbit"]
    twin = SymbolicTwin(rabbit.pin_model)
    state = ca.vertcat(twin.q, twin.v)
    flow = ca.vertcat(twin.v, twin.acceleration)
    rate = ca.Function(
        "rate", [twin.q, twin.v, twin.u], [ca.jtimes(twin.conjugate_momentum, state, flow)]
    )
    for x, u in zip(random_states(rabbit, 5, seed=22), random_torques(rabbit, 5, seed=23)):
        q, v = x[:3], x[3:]
        expected = -rabbit.total_mass * rabbit.gravity * rabbit.com(q)[0]
        assert abs(float(rate(q, v, u)) - expected) < 1e-8
