"""``stabilize()``: one closed-loop recovery of a standing biped to its upright equilibrium."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gaitstop.contact.admissible_set import is_blocked
from gaitstop.control.balancing import BalancingController
from gaitstop.control.ddp_only import DDPOnly
from gaitstop.control.supervisor import (
    BALANCING,
    ControllerMemory,
    SupervisorLog,
    SwitchingController,
    SwitchingSettings,
)
from gaitstop.errors import InfeasibleStateError
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.actuator import ActuatorModel
from gaitstop.sim.plant import PinnedFootPlant

CONTROLLERS = ("switching", "balancing", "ddp")
OUTCOMES = ("converged", "fell", "diverged", "timeout")
DIVERGENCE_ERROR = 1e3
"""‖x − x*‖ beyond which a run is declared diverged."""


@dataclass
class StabilizeResult:
    """The record of one run of :func:`stabilize`.

    Attributes
    ----------
    outcome : str
        "converged", "fell" (the GRF left the cone: slip or lift-off),
        "diverged" or "timeout".
    t, x, command, torque, grf, mode, lyapunov : numpy.ndarray
        Time series at the control instants: time (s), state, commanded and
        actual torque, GRF (F_T, F_N), active controller, V.
    events : list of str
        Contact losses and other notable moments, in order.
    log : SupervisorLog
        Switches, V(t_2i), activation counts and DDP activations.
    step_times : numpy.ndarray
        Compute time of each control step, s.
    equilibrium : numpy.ndarray
    """

    outcome: str
    t: np.ndarray
    x: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    grf: np.ndarray
    mode: np.ndarray
    lyapunov: np.ndarray
    events: list
    log: SupervisorLog
    step_times: np.ndarray
    equilibrium: np.ndarray
    cone_margin: np.ndarray = field(default=None)
    wall_time: float = 0.0

    @property
    def success(self) -> bool:
        """Converged without the GRF leaving the cone."""
        return self.outcome == "converged" and not any("contact" in e for e in self.events)

    @property
    def final_error(self) -> float:
        """‖x − x*‖ at the end."""
        return float(np.linalg.norm(self.x[-1] - self.equilibrium))

    def settling_time(self, tolerance: float = 1e-2) -> float | None:
        """First time after which ‖x − x*‖ stays below ``tolerance`` (None if never)."""
        error = np.linalg.norm(self.x - self.equilibrium, axis=1)
        outside = np.flatnonzero(error >= tolerance)
        if outside.size == 0:
            return float(self.t[0])
        if outside[-1] + 1 >= self.t.size:
            return None
        return float(self.t[outside[-1] + 1])

    def summary(self) -> str:
        """A short human-readable table of the run."""
        activations = ", ".join(f"{mode} {count}" for mode, count in self.log.activations.items())
        ddp = self.log.ddp_activations
        settle = self.settling_time()
        lines = [
            f"outcome: {self.outcome} ({'success' if self.success else 'no success'})",
            f"simulated {self.t[-1]:.3f} s in {self.wall_time:.2f} s of wall time",
            f"final error ||x - x*||: {self.final_error:.3e}",
            "time to settle (||x - x*|| < 1e-2): "
            + ("not reached" if settle is None else f"{settle:.3f} s"),
            f"minimum cone margin: {np.min(self.cone_margin):.3f} N",
            f"activations: {activations}",
            f"switches: {len(self.log.switches)}; V(t_2i) decreasing (Theorem 4): "
            f"{self.log.theorem4_holds()}",
        ]
        if ddp:
            lines.append(
                "DDP activations (iterations / time ms): "
                + ", ".join(f"{a.iterations}/{1e3 * a.solve_time:.1f}" for a in ddp)
            )
        lines.append(
            f"compute per step: median {1e6 * np.median(self.step_times):.1f} us, "
            f"p99 {1e6 * np.percentile(self.step_times, 99):.1f} us"
        )
        if self.events:
            lines.append("events: " + "; ".join(self.events[:5]))
        return "\n".join(lines)


class BalancingOnly:
    """K_B alone (its command is sent whatever the cone says)."""

    def __init__(self, balancing: BalancingController, actuators: ActuatorModel, period: float):
        self.balancing = balancing
        self.memory = ControllerMemory(balancing.n_extension, actuators, period)
        self.actuators = actuators
        self.mode = BALANCING
        self.log = SupervisorLog()

    def reset(self, torque: np.ndarray) -> None:
        self.memory.reset(torque)
        self.log = SupervisorLog()
        self._started = False

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        step = self.balancing.step(x, self.memory.xi)
        self.last_lyapunov = step.lyapunov
        if not self._started:
            self._started = True
            self.log.balancing_starts.append((t, step.lyapunov))
            self.log.activations[BALANCING] += 1
        command = self.actuators.saturate(step.torque)
        self.memory.advance(command, step.extension_rate)
        return command


def _check_initial_state(model: StandingModel, x0: np.ndarray, torque0: np.ndarray) -> None:
    if is_blocked(model, x0):
        raise InfeasibleStateError(x0, "blocked: no torque keeps the GRF in the friction cone")
    grf = model.grf(x0, torque0)
    if not model.friction_cone.contains(grf):
        raise InfeasibleStateError(
            x0, "the GRF with the initial actuator torques is outside the friction cone", grf
        )


def stabilize(
    biped: StandingModel,
    x0: np.ndarray,
    *,
    controller: str = "switching",
    duration: float = 10.0,
    period: float = 1e-3,
    actuator_bandwidth: float = 30.0,
    initial_torque: np.ndarray | None = None,
    stop_on_contact_loss: bool = True,
    convergence_tolerance: float = 1e-2,
    stop_on_convergence: bool = False,
    substeps: int = 1,
    settings: SwitchingSettings | None = None,
    balancing: BalancingController | None = None,
) -> StabilizeResult:
    """Drive a standing biped from x0 to its upright equilibrium, keeping the foot still.

    Parameters
    ----------
    biped : StandingModel
        From :func:`gaitstop.load_biped`.
    x0 : numpy.ndarray
        Initial state (q, q̇), shape (2n,).
    controller : str
        "switching" (Algorithm 1), "balancing" (K_B alone) or "ddp" (K_D alone:
        one DDP to x* over the whole duration, then K_B).
    duration : float
        Simulated time, s.
    period : float
        Control period (zero-order hold), s; 1 kHz by default.
    actuator_bandwidth : float
        a of ``a/(s + a)`` (eq. 117); ``inf`` for ideal actuators.
    initial_torque : numpy.ndarray, optional
        Actual joint torques at t = 0 (default zero, as in the thesis).
    stop_on_contact_loss : bool
        End the run as a fall when the GRF leaves the cone (default); False
        keeps integrating with the foot pinned, to show what the forces would be.
    convergence_tolerance : float
        ‖x − x*‖ below which the run counts as converged.
    stop_on_convergence : bool
        End the run once converged.
    substeps : int
        RK4 steps of the plant per control period.
    settings : SwitchingSettings, optional
    balancing : BalancingController, optional
        Reuse a built K_B (its construction compiles the symbolic twin).

    Returns
    -------
    StabilizeResult

    Raises
    ------
    StateError
        x0 has the wrong shape or non-finite entries.
    InfeasibleStateError
        x0 is blocked, or its GRF under the initial torques is outside the cone.
    ValueError
        An unknown controller name.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; choose from {CONTROLLERS}")
    x0 = biped.check_state(x0, "x0")
    torque0 = (
        np.zeros(biped.n_inputs)
        if initial_torque is None
        else biped.check_input(initial_torque, "initial_torque")
    )
    _check_initial_state(biped, x0, torque0)
    actuators = ActuatorModel(actuator_bandwidth, biped.torque_limits)
    balancing = balancing or BalancingController(biped)
    if controller == "switching":
        agent = SwitchingController(biped, actuators, period, settings, balancing)
    elif controller == "balancing":
        agent = BalancingOnly(balancing, actuators, period)
    else:
        agent = DDPOnly(biped, actuators, period, balancing)
    agent.reset(torque0)
    run = RunSettings(
        duration, period, substeps, stop_on_contact_loss, convergence_tolerance, stop_on_convergence
    )
    return simulate(biped, agent, actuators, x0, torque0, run)


@dataclass(frozen=True)
class RunSettings:
    """How long and how a closed-loop run goes (see :func:`stabilize` for each field)."""

    duration: float = 10.0
    period: float = 1e-3
    substeps: int = 1
    stop_on_contact_loss: bool = True
    convergence_tolerance: float = 1e-2
    stop_on_convergence: bool = False


def simulate(biped, agent, actuators, x0, torque0, run: RunSettings) -> StabilizeResult:
    """Run ``agent`` (any controller with ``reset``/``command``/``log``) on the plant."""
    duration, period, substeps = run.duration, run.period, run.substeps
    stop_on_contact_loss, tolerance = run.stop_on_contact_loss, run.convergence_tolerance
    stop_on_convergence = run.stop_on_convergence
    plant = PinnedFootPlant(biped, actuators, substeps)
    state = plant.reset(x0, torque0)
    cone = biped.friction_cone
    steps = int(round(duration / period))
    records = {
        key: [] for key in ("t", "x", "command", "torque", "grf", "mode", "V", "margin", "cpu")
    }
    events, outcome = [], "timeout"
    in_contact = True
    started = time.perf_counter()
    x_star = biped.equilibrium
    for _ in range(steps):
        tick = time.perf_counter()
        command = agent.command(state.time, state.x)
        records["cpu"].append(time.perf_counter() - tick)
        records["t"].append(state.time)
        records["x"].append(state.x)
        records["command"].append(command)
        records["torque"].append(state.torque)
        records["grf"].append(state.grf)
        records["mode"].append(getattr(agent, "mode", BALANCING))
        records["V"].append(agent.last_lyapunov)
        margin = cone.margin(state.grf)
        records["margin"].append(margin)
        state = plant.step(state, command, period)
        if not np.all(np.isfinite(state.x)) or np.linalg.norm(state.x - x_star) > DIVERGENCE_ERROR:
            outcome = "diverged"
            events.append(f"t = {state.time:.3f} s: state diverged")
            break
        inside = cone.contains(state.grf, tolerance=1e-9)
        if in_contact and not inside:
            kind = "lift-off" if state.grf[1] < 0 else "slip"
            force = np.round(state.grf, 2).tolist()
            events.append(f"t = {state.time:.3f} s: contact lost ({kind}), GRF {force}")
            if stop_on_contact_loss:
                outcome = "fell"
                break
        if not in_contact and inside:
            events.append(f"t = {state.time:.3f} s: GRF back inside the cone")
        in_contact = inside
        if stop_on_convergence and np.linalg.norm(state.x - x_star) < tolerance:
            outcome = "converged"
            break
    wall = time.perf_counter() - started
    if outcome == "timeout" and np.linalg.norm(state.x - x_star) < tolerance:
        outcome = "converged"
    if outcome == "timeout" and any("contact lost" in e for e in events):
        outcome = "fell"
    records["t"].append(state.time)
    records["x"].append(state.x)
    records["command"].append(records["command"][-1])
    records["torque"].append(state.torque)
    records["grf"].append(state.grf)
    records["mode"].append(records["mode"][-1])
    balancing = agent.balancing
    records["V"].append(balancing.step(state.x, agent.memory.xi).lyapunov)
    records["margin"].append(cone.margin(state.grf))
    return StabilizeResult(
        outcome=outcome,
        t=np.array(records["t"]),
        x=np.array(records["x"]),
        command=np.array(records["command"]),
        torque=np.array(records["torque"]),
        grf=np.array(records["grf"]),
        mode=np.array(records["mode"]),
        lyapunov=np.array(records["V"]),
        events=events,
        log=agent.log,
        step_times=np.array(records["cpu"]),
        equilibrium=x_star,
        cone_margin=np.array(records["margin"]),
        wall_time=wall,
    )
