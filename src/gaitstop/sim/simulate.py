"""``simulate()``: one closed loop of any controller on any plant, with perturbations.

Each control period T the controller gets the measured state (the plant's
true state, delayed and noisy as the perturbation says) and returns a command;
the command is held (zero-order hold) from the moment it is ready, which is
``latency`` after the measurement; until then the previous command holds.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.actuator import ActuatorModel, default_actuators
from gaitstop.model.kinematic_falls import KinematicFalls
from gaitstop.model.perturbation import Perturbation
from gaitstop.model.standing_model import StandingModel, require_model, state_error
from gaitstop.numbers import is_real
from gaitstop.protocols import HELD, SLIP, TIME_RESOLUTION, Plant
from gaitstop.sim.plant import PinnedFootPlant
from gaitstop.sim.result import StabilizeResult

PLANTS = ("pinned", "mujoco")
DIVERGENCE_ERROR = 1e3
"""‖x − x*‖ beyond which a run is declared diverged."""
STALL_SPEED = 1e-3
"""rad/s: a run that ends with ‖q̇‖ below this, away from x*, has stalled."""
SLIP_LIMIT = 1e-2
"""m of foot drift at which a run on a free foot ends as a fall (slip)."""


def _has_methods(thing, *names: str) -> bool:
    """Whether ``thing`` is an object with these methods (a plant or controller, not a name)."""
    return not isinstance(thing, str) and all(callable(getattr(thing, n, None)) for n in names)


def build_plant(
    biped: StandingModel,
    plant: str | Plant,
    actuators: ActuatorModel,
    perturbation: Perturbation | None = None,
) -> Plant:
    """The plant of a run: ``"pinned"``, ``"mujoco"``, or a given :class:`Plant`.

    A named plant simulates ``perturbation.plant_model(biped)`` with
    ``perturbation.plant_actuators(actuators)``.

    Raises
    ------
    SettingError
        An unknown plant name, or a plant object together with a perturbation
        of the model (build the plant on ``perturbation.plant_model(biped)``).
    OptionalDependencyError
        ``"mujoco"`` without the mujoco package.
    """
    perturbation = perturbation or Perturbation()
    if not isinstance(plant, str) and not _has_methods(plant, "reset", "step"):
        raise SettingError("plant", plant, f"choose from {PLANTS} or pass a Plant")
    if not isinstance(plant, str):
        if perturbation.changes_model or perturbation.actuator_bandwidth is not None:
            raise SettingError(
                "plant",
                type(plant).__name__,
                "a plant object cannot take a perturbation of the robot, ground or actuators; "
                "build it on perturbation.plant_model(biped)",
            )
        return plant
    if plant not in PLANTS:
        raise SettingError("plant", plant, f"choose from {PLANTS} or pass a Plant")
    model = perturbation.plant_model(biped)
    plant_actuators = perturbation.plant_actuators(actuators)
    if plant == "pinned":
        return PinnedFootPlant(model, plant_actuators)
    from gaitstop.sim.mujoco_plant import MujocoPlant

    return MujocoPlant(model, plant_actuators)


def _quantised_latency(latency) -> float | None:
    """Fixed latency rounded up to the plants' time resolution, or None for "measured"."""
    if isinstance(latency, str):
        if latency == "measured":
            return None
        raise SettingError("latency", latency, "seconds >= 0, or 'measured'")
    value = float(latency) if is_real(latency) else np.nan
    if not (np.isfinite(value) and value >= 0.0):
        raise SettingError("latency", latency, "seconds >= 0, or 'measured'")
    return TIME_RESOLUTION * np.ceil(value / TIME_RESOLUTION - 1e-9)


def _check_run(duration: float, period: float, convergence_tolerance: float) -> int:
    for name, value in (
        ("duration", duration),
        ("period", period),
        ("convergence_tolerance", convergence_tolerance),
    ):
        if not is_real(value):
            raise SettingError(name, value, "a number")
    if not (np.isfinite(period) and period > 0.0):
        raise SettingError("period", period, "must be finite and > 0 s")
    ticks = period / TIME_RESOLUTION
    if abs(ticks - round(ticks)) > 1e-6:
        raise SettingError("period", period, f"must be a multiple of {TIME_RESOLUTION} s")
    if not (np.isfinite(duration) and duration >= period):
        raise SettingError("duration", duration, f"must be finite and >= one period ({period} s)")
    if not (np.isfinite(convergence_tolerance) and convergence_tolerance > 0.0):
        raise SettingError("convergence_tolerance", convergence_tolerance, "must be > 0")
    return int(round(duration / period))


class _CommandQueue:
    """Commands waiting to be applied, and the piecewise-constant input over one period."""

    def __init__(self, initial: np.ndarray):
        self.current = initial
        self.pending: deque = deque()

    def push(self, apply_time: float, command: np.ndarray) -> None:
        self.pending.append((apply_time, command))

    def segments(self, start: float, end: float):
        """``(duration, command)`` pieces of [start, end), applying due commands."""
        pieces, now = [], start
        while self.pending and self.pending[0][0] < end - 1e-12:
            apply_time, command = self.pending.popleft()
            if apply_time > now + 1e-12:
                pieces.append((apply_time - now, self.current))
                now = apply_time
            self.current = command
        pieces.append((end - now, self.current))
        return pieces


class _Records:
    """Time series of a run (one row per recorded control instant), grown as it runs.

    Sized by the run, not by its ``duration``: a run asked for 10⁵ s that
    converges in 20 s holds 20 s of records.
    """

    INITIAL = 4096
    FIELDS = ("t", "x", "command", "torque", "grf", "lyapunov", "slip", "mode", "contact")

    def __init__(self, capacity: int, state_size: int, input_size: int):
        size = min(capacity, self.INITIAL)
        self.count = 0
        self.t = np.empty(size)
        self.x = np.empty((size, state_size))
        self.command = np.empty((size, input_size))
        self.torque = np.empty((size, input_size))
        self.grf = np.empty((size, 2))
        self.lyapunov = np.empty(size)
        self.slip = np.empty(size)
        self.mode = np.empty(size, dtype=object)
        self.contact = np.empty(size, dtype=object)

    def _grow(self) -> None:
        for name in self.FIELDS:
            old = getattr(self, name)
            new = np.empty((2 * old.shape[0], *old.shape[1:]), dtype=old.dtype)
            new[: old.shape[0]] = old
            setattr(self, name, new)

    def add(self, state, command, mode: str, lyapunov: float) -> None:
        """Append one control instant."""
        k = self.count
        if k == self.t.shape[0]:
            self._grow()
        self.t[k], self.x[k], self.command[k] = state.time, state.x, command
        self.torque[k], self.grf[k], self.lyapunov[k] = state.torque, state.grf, lyapunov
        self.slip[k], self.mode[k], self.contact[k] = state.slip, mode, state.contact
        self.count = k + 1


def simulate(
    biped: StandingModel,
    controller,
    x0: np.ndarray,
    *,
    plant: str | Plant = "pinned",
    duration: float = 10.0,
    period: float = 1e-3,
    perturbation: Perturbation | None = None,
    latency: float | str = 0.0,
    initial_torque: np.ndarray | None = None,
    actuators: ActuatorModel | None = None,
    stop_on_contact_loss: bool = True,
    convergence_tolerance: float = 1e-2,
    stop_on_convergence: bool = False,
    record_every: int = 1,
    progress: bool = False,
) -> StabilizeResult:
    """Run ``controller`` on a plant of ``biped`` from x0.

    Parameters
    ----------
    biped : StandingModel
        The nominal robot; the plant simulates ``perturbation.plant_model(biped)``.
    controller : Controller
        Anything honouring :class:`gaitstop.protocols.Controller`
        (see :func:`gaitstop.make_controller`); it is reset here.
    x0 : numpy.ndarray
        Initial state (q, q̇), shape (2n,).
    plant : str or Plant
        ``"pinned"`` (foot held by a point contact, Pinocchio), ``"mujoco"``
        (sphere foot with Coulomb friction), or a plant object.
    duration, period : float
        Simulated time and control period (a multiple of 0.1 ms), s.
    perturbation : Perturbation, optional
        Model, ground, actuator and sensor perturbations.
    latency : float or "measured"
        s from a measurement to its command being applied (rounded up to
        0.1 ms); ``"measured"`` uses the controller's own compute time of
        each step.
    initial_torque : numpy.ndarray, optional
        Actual joint torques at t = 0 (default ``biped.default_initial_torque``:
        the holding torques u* when they are not zero, else zero as in the thesis).
    actuators : ActuatorModel, optional
        The nominal actuators (default 30/(s + 30) with the biped's limits);
        the plant's differ when the perturbation sets a bandwidth.
    stop_on_contact_loss : bool
        End the run as a fall at the first contact loss (a free foot: once it
        has slipped 1 cm, or lifts); False keeps integrating.
    convergence_tolerance : float
        ‖x − x*‖ below which the run counts as converged.
    stop_on_convergence : bool
        End the run once converged.
    record_every : int
        Keep every k-th control instant in the result (the first and the last
        are always kept; the compute time of every step is). The records are
        preallocated arrays: measured on RABBIT at 1 kHz, a result keeps
        0.17 MB per simulated second and the run peaks at 0.32 MB per second
        (appended lists peaked at 0.99); ``record_every=10`` peaks at 0.05.
    progress : bool
        Show a progress bar of the simulated time on stderr.

    Returns
    -------
    StabilizeResult

    Raises
    ------
    StateError
        x0 or the initial torque has the wrong shape or non-finite entries.
    SettingError
        A run setting outside its range.
    """
    if not _has_methods(controller, "reset", "command"):
        raise SettingError(
            "controller",
            controller,
            "a Controller object (gaitstop.make_controller(biped, name)); stabilize() takes names",
        )
    biped = require_model(biped)
    steps = _check_run(duration, period, convergence_tolerance)
    if perturbation is not None and not isinstance(perturbation, Perturbation):
        raise SettingError(
            "perturbation", perturbation, "a Perturbation (gaitstop.Perturbation(mass_scale=...))"
        )
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 1):
        raise SettingError("record_every", record_every, "a whole number of control periods >= 1")
    x0 = biped.check_state(x0, "x0")
    torque0 = (
        biped.default_initial_torque
        if initial_torque is None
        else biped.check_input(initial_torque, "initial_torque")
    )
    perturbation = perturbation or Perturbation()
    fixed_latency = _quantised_latency(latency)
    actuators = actuators or default_actuators(biped)
    plant = build_plant(biped, plant, actuators, perturbation)
    rng = np.random.default_rng(perturbation.seed)
    cone, ground_force, gravity = (
        plant.biped.friction_cone,
        plant.biped.foot.ground_force,
        biped.gravity,
    )
    x_star = biped.equilibrium
    pinned = plant.pinned

    measurement = plant.reset(x0, torque0)
    controller.reset(x0, torque0)
    history = deque([measurement.x], maxlen=perturbation.measurement_delay + 1)
    queue = _CommandQueue(torque0.copy())
    records = _Records(steps // record_every + 3, x0.size, torque0.size)
    cpu, events = [], []
    outcome, fall_cause = "timeout", None
    started = time.perf_counter()
    record = records.add

    watch = _ContactWatch(biped, pinned)
    ending = False
    bar = _progress_bar(steps * period, progress)
    for step in range(steps + 1):
        if bar is not None and step % PROGRESS_STEPS == 0:
            bar.update(round(measurement.time, 3) - bar.n)
        measured = perturbation.measure(history[0], rng)
        tick = time.perf_counter()
        command = controller.command(measurement.time, measured)
        # A controller that plans beside the loop reports that share (Controller protocol).
        compute = time.perf_counter() - tick - getattr(controller, "planner_time", 0.0)
        cpu.append(compute)
        last = step == steps or ending
        if step % record_every == 0 or last:
            record(measurement, command, controller.mode, controller.lyapunov)
        if last:
            break
        delay = (
            fixed_latency
            if fixed_latency is not None
            else TIME_RESOLUTION * np.ceil(compute / TIME_RESOLUTION)
        )
        queue.push(measurement.time + delay, command)
        for length, held in queue.segments(measurement.time, measurement.time + period):
            if length > 1e-12:
                measurement = plant.step(held, TIME_RESOLUTION * round(length / TIME_RESOLUTION))
        history.append(measurement.x)
        if not np.all(np.isfinite(measurement.x)) or (
            np.linalg.norm(state_error(measurement.x, x_star)) > DIVERGENCE_ERROR
        ):
            outcome = "diverged"
            events.append(f"t = {measurement.time:.3f} s: state diverged")
        else:
            cause = watch.update(measurement, events)
            if cause is not None and stop_on_contact_loss:
                outcome, fall_cause = "fell", cause
        if outcome != "timeout":
            if step % record_every != 0:
                record(measurement, command, controller.mode, controller.lyapunov)
            record(measurement, command, controller.mode, np.nan)
            break
        converged = np.linalg.norm(state_error(measurement.x, x_star)) < convergence_tolerance
        ending = stop_on_convergence and converged
    wall = time.perf_counter() - started
    if bar is not None:
        bar.update(round(measurement.time, 3) - bar.n)
        bar.close()
    if outcome == "timeout":
        outcome, fall_cause = _classify_end(measurement, x_star, convergence_tolerance, watch)
        if outcome == "stalled":
            distance = float(np.linalg.norm(state_error(measurement.x, x_star)))
            events.append(
                f"t = {measurement.time:.3f} s: stalled at rest, ||x - x*|| = {distance:.3g}"
            )
    kept = records.count
    return StabilizeResult(
        outcome=outcome,
        t=records.t[:kept].copy(),
        x=records.x[:kept].copy(),
        command=records.command[:kept].copy(),
        torque=records.torque[:kept].copy(),
        grf=records.grf[:kept].copy(),
        mode=np.array(records.mode[:kept].tolist()),
        lyapunov=records.lyapunov[:kept].copy(),
        events=events,
        log=controller.log,
        step_times=np.array(cpu),
        equilibrium=x_star,
        cone_margin=np.array([cone.margin(ground_force(f, gravity)) for f in records.grf[:kept]]),
        slip=records.slip[:kept].copy(),
        contact=np.array(records.contact[:kept].tolist()),
        foot_pinned=pinned,
        fall_cause=fall_cause,
        wall_time=wall,
        biped=biped,
    )


PROGRESS_STEPS = 100
"""Control periods between updates of the progress bar."""


def _progress_bar(duration: float, enabled: bool):
    """A tqdm bar in simulated seconds on stderr, or None."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=round(duration, 3),
        unit="sim s",
        unit_scale=False,
        leave=False,
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} simulated s [{elapsed}<{remaining}]",
    )


class _ContactWatch:
    """Follows the plant's contact state: logs losses and recoveries, names a fall's cause."""

    def __init__(self, biped, pinned: bool):
        self.biped, self.pinned = biped, pinned
        self.falls = KinematicFalls(biped)
        self.previous = HELD
        self.first_cause: str | None = None

    def update(self, measurement, events: list) -> str | None:
        """The cause of a fall at this instant, or None (and log contact changes)."""
        contact, moment = measurement.contact, f"t = {measurement.time:.3f} s"
        if contact != self.previous:
            force = np.round(measurement.grf, 2).tolist()
            events.append(
                f"{moment}: contact lost ({contact}), GRF {force}"
                if contact != HELD
                else f"{moment}: contact held again"
            )
        self.previous = contact
        cause = None
        if found := self.falls.fall(measurement.x[: self.biped.n_links]):
            cause, what = found
            if self.first_cause != cause:
                events.append(f"{moment}: {what} ({cause})")
        elif contact != HELD and (self.pinned or contact != SLIP):
            cause = contact
        elif contact == SLIP and abs(measurement.slip) > SLIP_LIMIT:
            cause = SLIP
        self.first_cause = self.first_cause or cause
        return cause


def _classify_end(measurement, x_star, tolerance: float, watch: _ContactWatch):
    """Outcome and fall cause of a run that used its whole duration."""
    n = x_star.size // 2
    if watch.first_cause is not None:
        return "fell", watch.first_cause
    if np.linalg.norm(state_error(measurement.x, x_star)) < tolerance:
        return "converged", None
    if np.linalg.norm(measurement.x[n:]) < STALL_SPEED:
        return "stalled", None
    return "timeout", None
