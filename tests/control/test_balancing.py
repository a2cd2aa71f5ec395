"""K_B: relative degree three, invertible decoupling, V decreasing, the zero dynamics."""

import casadi as ca
import numpy as np
import pytest

from gaitstop.control.balancing import BalancingController
from gaitstop.control.lyapunov import (
    lyapunov_matrix,
    output_dynamics_matrix,
    thesis_lyapunov_matrix,
)
from gaitstop.model.time_scale import speed_ratio
from helpers import finite_difference_jacobian


@pytest.fixture(scope="module")
def controllers(models):
    return {name: BalancingController(models[name]) for name in ("acrobot", "rabbit", "chain4")}


def _near_equilibrium(model, rng, spread=0.3):
    n = model.n_links
    x = model.equilibrium + np.concatenate(
        [spread * rng.standard_normal(n), rng.standard_normal(n)]
    )
    return x, 0.5 * rng.standard_normal(n - 2)


@pytest.mark.parametrize("name", ["acrobot", "rabbit", "chain4"])
def test_outputs_have_relative_degree_three(controllers, models, name):
    controller = controllers[name]
    X = controller.symbols["X"]
    G = controller.expressions["input_field"]
    first = ca.Function("LgY", [X], [ca.mtimes(ca.jacobian(controller.expressions["y"], X), G)])
    second = ca.Function("LgLfY", [X], [ca.mtimes(ca.jacobian(controller.expressions["y1"], X), G)])
    decoupling = ca.Function("A", [X], [controller.expressions["decoupling"]])
    rng = np.random.default_rng(60)
    for _ in range(10):
        x, xi = _near_equilibrium(models[name], rng, spread=1.0)
        point = np.concatenate([x, xi])
        assert np.abs(np.array(first(point))).max() < 1e-9
        assert np.abs(np.array(second(point))).max() < 1e-9
        A = np.array(decoupling(point))
        np.testing.assert_allclose(np.tril(A, -1), 0.0, atol=1e-9)
    at_rest = np.array(
        decoupling(np.concatenate([models[name].equilibrium, np.zeros(models[name].n_links - 2)]))
    )
    assert abs(np.linalg.det(at_rest)) > 1e-3
    assert np.linalg.cond(at_rest) < 1e4


@pytest.mark.parametrize("name", ["acrobot", "rabbit", "chain4"])
def test_lyapunov_derivative_is_minus_eta_q_eta_under_kb(controllers, models, name):
    """With τ = u_B and ξ following w, V̇ = −ηᵀQη exactly (eq. 94)."""
    controller = controllers[name]
    rng = np.random.default_rng(61)
    for _ in range(10):
        x, xi = _near_equilibrium(models[name], rng)
        step = controller.step(x, xi)
        offset, gain = controller.lyapunov_rate(x, xi)
        expected = -step.eta @ controller.lyapunov.Q @ step.eta
        assert offset + gain @ step.torque == pytest.approx(expected, rel=1e-7, abs=1e-9)
        assert offset + gain @ step.torque < 0.0


def test_lyapunov_rate_matches_finite_differences_along_any_torque(controllers, models):
    controller, model = controllers["rabbit"], models["rabbit"]
    rng = np.random.default_rng(62)
    x, xi = _near_equilibrium(model, rng)
    torque = np.array([15.0, -25.0])
    offset, gain = controller.lyapunov_rate(x, xi)
    w = controller.step(x, xi).extension_rate
    direction = np.concatenate([model.dynamics(x, torque), w])

    def along(s):
        point = np.concatenate([x, xi]) + s[0] * direction
        return np.array([controller.step(point[:6], point[6:]).lyapunov])

    numeric = finite_difference_jacobian(along, np.zeros(1))[0, 0]
    assert offset + gain @ torque == pytest.approx(numeric, rel=1e-6)


@pytest.mark.parametrize("name", ["acrobot", "rabbit", "chain4"])
def test_closed_loop_eigenvalues_are_the_gains_and_the_zero_dynamics(controllers, models, name):
    """Linearised K_B loop at x*: poles −4, −5, −6 per output in RABBIT's time, i.e. times
    λ = T_RABBIT / T on another robot, and −K/d00 (notes §4)."""
    controller, model = controllers[name], models[name]
    n = model.n_links

    def closed_loop(point):
        x, xi = point[: 2 * n], point[2 * n :]
        step = controller.step(x, xi)
        return np.concatenate([model.dynamics(x, step.torque), step.extension_rate])

    rest = np.concatenate([model.equilibrium, np.zeros(n - 2)])
    eigenvalues = np.sort(np.linalg.eigvals(finite_difference_jacobian(closed_loop, rest)).real)
    d00 = model.mass_matrix(model.equilibrium[:n])[0, 0]
    expected = np.sort(
        np.concatenate(
            [np.repeat([-6.0, -5.0, -4.0], n - 1) * speed_ratio(model), [-controller.gains.k / d00]]
        )
    )
    np.testing.assert_allclose(eigenvalues, expected, atol=2e-4)


def test_thesis_lyapunov_matrix_is_eq_118_and_not_a_lyapunov_function():
    A = output_dynamics_matrix(2, 120.0, 74.0, 15.0)
    thesis = thesis_lyapunov_matrix(A, np.eye(6))
    eq118 = np.array(
        [
            [0.43, 0, -0.5, 0, -1.06, 0],
            [0, 0.43, 0, -0.5, 0, -1.06],
            [-0.5, 0, 1.06, 0, -0.5, 0],
            [0, -0.5, 0, 1.06, 0, -0.5],
            [-1.06, 0, -0.5, 0, 10.98, 0],
            [0, -1.06, 0, -0.5, 0, 10.98],
        ]
    )
    np.testing.assert_allclose(thesis, eq118, atol=0.01)  # the thesis prints two decimals
    correct = lyapunov_matrix(A, np.eye(6))
    np.testing.assert_allclose(A.T @ correct + correct @ A, -np.eye(6), atol=1e-9)
    assert np.linalg.eigvalsh(correct).min() > 0.0
    rate_with_thesis_p = A.T @ thesis + thesis @ A
    assert np.linalg.eigvalsh(rate_with_thesis_p).max() > 0.0, "V̇ indefinite with eq. 118"


def test_compiled_and_interpreted_controllers_agree(models):
    model = models["acrobot"]
    compiled = BalancingController(model, compiled=True)
    interpreted = BalancingController(model, compiled=False)
    rng = np.random.default_rng(63)
    for _ in range(5):
        x, xi = _near_equilibrium(model, rng)
        a, b = compiled.step(x, xi), interpreted.step(x, xi)
        np.testing.assert_allclose(a.torque, b.torque, rtol=1e-10, atol=1e-10)
        assert a.lyapunov == pytest.approx(b.lyapunov, rel=1e-10)


def test_compiled_functions_are_cached_by_content_and_fall_back_without_a_compiler(
    tmp_path, monkeypatch
):
    from gaitstop import codegen

    x = ca.SX.sym("x", 2)
    function = ca.Function("square_sum", [x], [ca.sumsqr(x) + ca.sin(x[0])])
    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path))
    loaded = codegen.compile_function(function)
    assert len(list(tmp_path.glob("square_sum_*.so"))) == 1
    point = np.array([0.3, -1.2])
    assert float(loaded(point)) == pytest.approx(float(function(point)), rel=1e-14)
    codegen.compile_function(function)
    assert len(list(tmp_path.glob("square_sum_*.so"))) == 1
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    assert codegen.compile_function(function) is function
    buffered = codegen.BufferedFunction(function)
    assert buffered(point)[0][0] == pytest.approx(float(function(point)))
