"""The figures' geometry and controller spans, checked against independent computations."""

from types import SimpleNamespace

import numpy as np
import pinocchio as pin

from gaitstop.protocols import ControllerLog, DDPActivation
from gaitstop.viz.figures import lyapunov_series, mode_spans
from gaitstop.viz.stick_figure import chain_points


def test_mode_spans_cut_a_run_where_the_active_controller_changes():
    t = np.arange(7) * 0.1
    mode = np.array(["K_B", "K_B", "K_G", "K_G", "K_D", "K_B", "K_B"])
    spans = mode_spans(t, mode)
    assert [name for _, _, name in spans] == ["K_B", "K_G", "K_D", "K_B"]
    np.testing.assert_allclose([s for s, _, _ in spans], [0.0, 0.2, 0.4, 0.5])
    np.testing.assert_allclose([e for _, e, _ in spans], [0.2, 0.4, 0.5, 0.6])


def test_the_stick_figure_puts_every_joint_where_pinocchio_does(model):
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = model.equilibrium[: model.n_links] + rng.uniform(-0.8, 0.8, model.n_links)
        points = chain_points(model, q)
        data = model.pin_model.createData()
        pin.forwardKinematics(model.pin_model, data, q)
        joints = np.array([placement.translation[[0, 2]] for placement in data.oMi[1:]])
        np.testing.assert_allclose(points[:-1], joints, atol=1e-12)


def test_the_lyapunov_figure_draws_v_or_else_the_plans_cost():
    log = ControllerLog()
    log.ddp_activations = [
        DDPActivation(0.0, 1, 1e-3, "planned", 40.0),
        DDPActivation(0.02, 1, 1e-3, "planned", np.inf),  # a failed replan: not drawn
        DDPActivation(0.04, 1, 1e-3, "planned", 12.0),
    ]
    t = np.arange(5) * 0.01
    mpc_run = SimpleNamespace(t=t, lyapunov=np.full(5, np.nan), log=log)
    times, values, name = lyapunov_series(mpc_run)
    np.testing.assert_allclose(times, [0.0, 0.04])
    np.testing.assert_allclose(values, [40.0, 12.0])
    assert "plan cost" in name
    switching_run = SimpleNamespace(t=t, lyapunov=np.linspace(1.0, 0.5, 5), log=log)
    times, values, name = lyapunov_series(switching_run)
    np.testing.assert_allclose(values, switching_run.lyapunov)
    assert name == "V = ηᵀPη"
