"""``stabilize()``: one closed-loop recovery of a standing biped to its upright equilibrium."""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitstop.contact.admissible_set import BLOCKED, OUTSIDE_THE_CONE, initial_feasibility
from gaitstop.control.balancing import BalancingController
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.plan import Plan
from gaitstop.control.supervisor import SwitchingSettings
from gaitstop.errors import InfeasibleStateError, SettingError
from gaitstop.model.actuator import THESIS_BANDWIDTH, default_actuators
from gaitstop.model.ground_clearance import link_outline
from gaitstop.model.joint_limits import joint_ranges, limit_violation
from gaitstop.model.perturbation import Perturbation
from gaitstop.model.standing_model import StandingModel, require_model
from gaitstop.recovery.factory import (
    CONTROLLERS,
    MPC_CONTROLLERS,
    default_controller,
    make_controller,
)
from gaitstop.sim.result import StabilizeResult
from gaitstop.sim.simulate import simulate

__all__ = ["CONTROLLERS", "StabilizeResult", "check_initial_state", "stabilize"]


def check_initial_state(biped: StandingModel, x0: np.ndarray, torque0: np.ndarray) -> None:
    """Raise :class:`InfeasibleStateError` unless the foot can be held at x0.

    x0 is infeasible when a joint is beyond its position or velocity limits,
    when the robot is below the ground (its centre of mass, a joint or a
    link's shape under the foot's height:
    :func:`~gaitstop.model.ground_clearance.link_outline`), when it is blocked
    (no torque keeps the GRF in the cone) or when the GRF under the actuators'
    initial torques is already outside; initial torques beyond the limits are
    a :class:`SettingError` naming them.
    """
    limits = biped.torque_limits
    if np.any(np.abs(torque0) > limits + 1e-9):
        raise SettingError(
            "initial_torque", torque0.tolist(), f"beyond the torque limits ±{limits.tolist()} N m"
        )
    q = x0[: biped.n_links]
    _check_joint_limits(biped, x0)
    lowest, part = link_outline(biped.chain).lowest(q)
    com_height = float(biped.com(q)[1])
    if com_height <= 0.0 or lowest < -1e-9:
        raise InfeasibleStateError(
            x0,
            f"the robot is below the ground (centre of mass at {com_height:.3g} m, {part}"
            f" at {lowest:.3g} m)",
        )
    feasibility = initial_feasibility(biped, x0, torque0)
    if feasibility == BLOCKED:
        raise InfeasibleStateError(x0, "blocked: no torque keeps the GRF in the friction cone")
    if feasibility == OUTSIDE_THE_CONE:
        raise InfeasibleStateError(
            x0,
            "the GRF with the initial actuator torques is outside the friction cone",
            biped.grf(x0, torque0),
        )


def _check_joint_limits(biped: StandingModel, x0: np.ndarray) -> None:
    """Raise :class:`InfeasibleStateError` naming the first joint of x0 beyond its limits."""
    n = biped.n_links
    violation = limit_violation(joint_ranges(biped), x0[:n])
    if violation is not None:
        joint, angle = violation
        raise InfeasibleStateError(
            x0,
            f"{joint.label} at {angle:.4g} rad is outside its limits"
            f" [{joint.minimum:.4g}, {joint.maximum:.4g}] rad",
        )
    names = biped.chain.joint_names
    for k, (speed, limit) in enumerate(zip(x0[n + 1 :], biped.velocity_limits)):
        if abs(speed) > limit + 1e-9:
            raise InfeasibleStateError(
                x0,
                f"joint q{k + 1} ({names[k]}) turns at {speed:.4g} rad/s, beyond its"
                f" velocity limit {limit:.4g} rad/s",
            )


def stabilize(
    biped: StandingModel,
    x0: np.ndarray,
    *,
    controller: str | None = None,
    plant: str = "pinned",
    duration: float = 10.0,
    period: float = 1e-3,
    actuator_bandwidth: float = THESIS_BANDWIDTH,
    initial_torque: np.ndarray | None = None,
    perturbation: Perturbation | None = None,
    latency: float | str = 0.0,
    stop_on_contact_loss: bool = True,
    convergence_tolerance: float = 1e-2,
    stop_on_convergence: bool = False,
    settings: MPCSettings | SwitchingSettings | None = None,
    record_every: int = 1,
    progress: bool = False,
    balancing: BalancingController | None = None,
    start_plan: Plan | None = None,
) -> StabilizeResult:
    """Drive a standing biped from x0 to its upright equilibrium, keeping the foot still.

    The one-call form of :func:`gaitstop.make_controller` and
    :func:`gaitstop.simulate`.

    Parameters
    ----------
    biped : StandingModel
        From :func:`gaitstop.load_biped`.
    x0 : numpy.ndarray
        Initial state (q, q̇), shape (2n,).
    controller : str, optional
        Default :func:`gaitstop.default_controller`:
        "mpc-graded" on a point foot (the MPC at a robust and a light margin
        level, the light one taking over once the robust plans' fall is
        approaching), "mpc" on a flat foot or with a ``start_plan``. Or "mpc"
        (receding-horizon compiled iLQR with a proxsuite safety filter, one
        margin level), "mpc-library", "mpc-oracle", "switching" (the thesis's
        Algorithm 1), "balancing" (K_B alone), "ddp" (K_D alone: one DDP to x*
        over the whole duration, then K_B) or "oracle" (the recoverability
        oracle's plan, tracked).
    plant : str
        "pinned" (Pinocchio, foot held by a point contact) or "mujoco" (a
        sphere foot with Coulomb friction; needs ``gaitstop[mujoco]``).
    duration : float
        Simulated time, s.
    period : float
        Control period (zero-order hold), s; 1 kHz by default.
    actuator_bandwidth : float
        a of ``a/(s + a)`` (eq. 117); ``inf`` for ideal actuators.
    initial_torque : numpy.ndarray, optional
        Actual joint torques at t = 0 (default ``biped.default_initial_torque``:
        the holding torques u* when they are not zero, else zero as in the thesis).
    perturbation : Perturbation, optional
        How the plant and sensors differ from ``biped`` (the controller's model).
    latency : float or "measured"
        Delay from measurement to applied command, s.
    stop_on_contact_loss : bool
        End the run as a fall when the foot would slip or lift (default);
        False keeps integrating to show what the forces would be.
    convergence_tolerance : float
        ‖x − x*‖ below which the run counts as converged.
    stop_on_convergence : bool
        End the run once converged.
    settings : MPCSettings or SwitchingSettings, optional
        Tuning of the MPC (every "mpc…" controller) or of the switching controller.
    balancing : BalancingController, optional
        Reuse a built K_B (its construction compiles the symbolic twin).
    start_plan : Plan, optional
        For "mpc": a plan to x* from (near) x0, e.g. the oracle's computed
        ahead from a predicted state; the MPC's first replan starts from it
        and from the straight line and keeps the cheaper.
    record_every : int
        Keep every k-th control instant in the result (long runs).
    progress : bool
        Show a progress bar of the simulated time on stderr.

    Returns
    -------
    StabilizeResult

    Raises
    ------
    StateError
        x0 has the wrong shape or non-finite entries.
    InfeasibleStateError
        x0 is blocked, or its GRF under the initial torques is outside the cone.
    SettingError
        An unknown controller or plant, or a run setting outside its range.
    """
    biped = require_model(biped)
    x0 = biped.check_state(x0, "x0")
    torque0 = (
        biped.default_initial_torque
        if initial_torque is None
        else biped.check_input(initial_torque, "initial_torque")
    )
    check_initial_state(biped, x0, torque0)
    actuators = default_actuators(biped, actuator_bandwidth)
    if controller is None:
        controller = "mpc" if start_plan is not None else default_controller(biped)
    tuned = {name: MPCSettings for name in MPC_CONTROLLERS} | {"switching": SwitchingSettings}
    if settings is not None and not isinstance(settings, tuned.get(controller, ())):
        raise SettingError(
            "settings",
            type(settings).__name__,
            "MPCSettings tune the 'mpc' controllers, SwitchingSettings 'switching'",
        )
    options = (
        {}
        if settings is None
        else {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}
    )
    if start_plan is not None and controller != "mpc":
        raise SettingError("start_plan", controller, "a start plan is the MPC's first reference")
    agent = make_controller(
        biped, controller, period=period, actuators=actuators, balancing=balancing, **options
    )
    if start_plan is not None:
        agent.start_plan = start_plan
    return simulate(
        biped,
        agent,
        x0,
        plant=plant,
        duration=duration,
        period=period,
        perturbation=perturbation,
        latency=latency,
        initial_torque=torque0,
        actuators=actuators,
        stop_on_contact_loss=stop_on_contact_loss,
        convergence_tolerance=convergence_tolerance,
        stop_on_convergence=stop_on_convergence,
        record_every=record_every,
        progress=progress,
    )
