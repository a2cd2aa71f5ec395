"""Closed-loop walking on the MuJoCo walker: the controller on the state of the current stance leg.

At every control period (1 ms by default) the walker's state is read from
MuJoCo with the current stance leg, the step's controller (any callable
x → u) gives the torques, clipped to the walker's limits and held over the
physics steps (zero-order hold). A step ends when the swing foot's contact
appears once the walker's phase θ = c q (:meth:`Walker.phase`, 0 with the
hip above the stance foot) has reached ``min_phase``; from the next control
period on the legs swap roles. There is no impact map: MuJoCo's contact does
the impact, with the old stance foot on the ground until it lifts.

Touchdowns are located to the physics step (0.1 ms): a contact found in a
physics step was found at the state the step started from, which is the
step's x⁻. Over ``impact_window`` after a touchdown the ground's force on
both feet is integrated at every physics step: the new stance foot's impulse
and peak force, and whether the old stance foot lets go.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import SettingError, StepFailureError
from gaitstop.sim.mjcf import LIFT_CLEARANCE
from gaitstop.walking.mujoco.walker import MujocoWalker
from gaitstop.walking.mujoco.walker_mjcf import ANGLES, LEGS, SLIDE_Z

Controller = Callable[[np.ndarray], np.ndarray]

IMPACT_WINDOW = 0.01
"""s after a touchdown over which its impulse and the old stance foot's lift-off count."""
MIN_NORMAL_FORCE = 1.0
"""N: friction ratios |F_T/F_N| count only where the normal force is above this."""


@dataclass(frozen=True)
class MujocoStep:
    """One step in MuJoCo, from its start (the previous touchdown) to its touchdown.

    Attributes
    ----------
    stance_leg : int
        The physical leg in stance.
    start_time, touchdown_time : float
        s since the start of the walk.
    touchdown_state : numpy.ndarray
        x⁻ (2n,) in this step's labelling: the state at the start of the
        physics step whose contacts first held the swing foot.
    step_length : float
        World x of the swing foot's centre minus the stance foot's at touchdown, m.
    max_slip : float
        Largest |slip| of the stance foot over the step, m: the horizontal
        drift of its contact point since the step's start, rolling removed
        (the landing's ``touchdown_slip`` included).
    max_sliding_speed : float
        Largest horizontal speed of the stance sphere's lowest material point
        in single support (after the landing's impact window), m/s.
    max_stance_lift : float
        Largest height of the stance sphere's bottom above the ground, m.
    min_friction_margin : float
        Smallest μ − |F_T/F_N| of the stance foot in single support, at the
        control periods where F_N > :data:`MIN_NORMAL_FORCE`.
    touchdown_impulse : numpy.ndarray
        (F_T, F_N) of the impact on the new stance foot, N s: the ground's
        force integrated over ``impact_window`` from the touchdown, less the
        force of the window's last physics step held over it (the support's
        share), to compare with the rigid impact map's impulse.
    peak_touchdown_force : numpy.ndarray
        (max |F_T|, max F_N) on the new stance foot over the window, N.
    max_touchdown_ratio : float
        Largest |F_T/F_N| on the new stance foot over the window's physics steps.
    touchdown_slip : float
        The new stance foot's contact-point drift over the window, m.
    lift_off_delay : float
        s from the touchdown to the end of the old stance foot's last contact
        in the window.
    lifted_cleanly : bool
        The old stance foot is off the ground at the window's end, its sphere
        above :data:`~gaitstop.sim.mujoco_plant.LIFT_CLEARANCE`.
    """

    stance_leg: int
    start_time: float
    touchdown_time: float
    touchdown_state: np.ndarray
    step_length: float
    max_slip: float
    max_sliding_speed: float
    max_stance_lift: float
    min_friction_margin: float
    touchdown_impulse: np.ndarray
    peak_touchdown_force: np.ndarray
    max_touchdown_ratio: float
    touchdown_slip: float
    lift_off_delay: float
    lifted_cleanly: bool

    @property
    def duration(self) -> float:
        """Step duration, s."""
        return self.touchdown_time - self.start_time


@dataclass(frozen=True)
class MujocoWalk:
    """A closed-loop walk in MuJoCo, sampled at every control period.

    The samples go on for ``impact_window`` after the last touchdown.

    Attributes
    ----------
    times : numpy.ndarray
        (N,), s.
    states : numpy.ndarray
        (N, 2n): the walker's state with the sample's stance leg.
    torques : numpy.ndarray
        (N, n − 1): the torques applied from the sample on, N m.
    stance_legs : numpy.ndarray
        (N,) int: the physical leg in stance.
    step_indices : numpy.ndarray
        (N,) int: the step the sample belongs to (``len(steps)`` after the last touchdown).
    foot_forces : numpy.ndarray
        (N, 2, 2): (F_T, F_N) of the ground on each physical leg's foot, N.
    slip : numpy.ndarray
        (N,): the stance foot's contact-point drift since the step's start, m.
    sliding_speed : numpy.ndarray
        (N,): horizontal speed of the stance sphere's lowest material point, m/s.
    foot_heights : numpy.ndarray
        (N, 2): height of each physical foot sphere's bottom above the ground, m.
    steps : tuple of MujocoStep
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    stance_legs: np.ndarray
    step_indices: np.ndarray
    foot_forces: np.ndarray
    slip: np.ndarray
    sliding_speed: np.ndarray
    foot_heights: np.ndarray
    steps: tuple[MujocoStep, ...]


@dataclass
class _StanceRecord:
    """The running extremes of one step's stance foot, updated at every sample."""

    leg: int
    start_time: float
    slip_origin: float
    single_support_time: float
    max_slip: float = 0.0
    max_sliding_speed: float = 0.0
    max_lift: float = -np.inf
    max_ratio: float = 0.0

    def add(self, time: float, slip: float, speed: float, lift: float, force: np.ndarray):
        self.max_slip = max(self.max_slip, abs(slip))
        self.max_lift = max(self.max_lift, lift)
        if time < self.single_support_time:
            return
        self.max_sliding_speed = max(self.max_sliding_speed, speed)
        if force[1] > MIN_NORMAL_FORCE:
            self.max_ratio = max(self.max_ratio, abs(force[0]) / force[1])


@dataclass
class _Touchdown:
    """A touchdown and the impact window after it, updated at every physics step."""

    time: float
    state: np.ndarray
    step_length: float
    new_leg: int
    slip_origin: float
    impulse: np.ndarray
    peak: np.ndarray
    max_ratio: float = 0.0
    slip: float = 0.0
    old_contact_end: float = 0.0
    old_touching: bool = True
    last_force: np.ndarray | None = None

    def add(self, time: float, duration: float, force: np.ndarray, old_touching: bool) -> None:
        """The new stance foot's force and the old one's contact over one physics step."""
        self.impulse += duration * force
        self.last_force = force
        self.peak = np.maximum(self.peak, [abs(force[0]), force[1]])
        if force[1] > MIN_NORMAL_FORCE:
            self.max_ratio = max(self.max_ratio, abs(force[0]) / force[1])
        self.old_touching = old_touching
        if old_touching:
            self.old_contact_end = time + duration - self.time


def simulate_walk_mujoco(
    controller_for_step: Callable[[int], Controller],
    x0: np.ndarray,
    steps: int,
    *,
    plant: MujocoWalker,
    stance_leg: int = 0,
    foot_x: float = 0.0,
    control_period: float = 1e-3,
    min_phase: float = 0.0,
    max_step_duration: float = 3.0,
    impact_window: float = IMPACT_WINDOW,
) -> MujocoWalk:
    """Walk ``steps`` steps in MuJoCo from the walker state ``x0``.

    Parameters
    ----------
    controller_for_step : callable
        ``controller_for_step(i)`` is step i's controller x → u (walker
        coordinates, N m); called for i = 0 … ``steps``, the last one driving
        the ``impact_window`` after the last touchdown.
    x0 : numpy.ndarray
        (2n,) the walker's state at the start, ``stance_leg`` in stance.
    steps : int
        Touchdowns to walk to (≥ 1).
    plant : MujocoWalker
        Reset by the run.
    stance_leg : int
        The physical leg in stance first.
    foot_x : float
        World x of the first stance foot's centre, m.
    control_period : float
        s, a multiple of the plant's physics step.
    min_phase : float
        θ (rad) from which a swing-foot contact is a touchdown.
    max_step_duration : float
        s; no touchdown by then is a failure.
    impact_window : float
        s after a touchdown over which its impact is measured; longer than
        the control period.

    Returns
    -------
    MujocoWalk

    Raises
    ------
    StateError
        ``x0`` or a controller's torque has the wrong shape or non-finite entries.
    SettingError
        ``steps`` < 1, ``stance_leg`` not 0 or 1, ``control_period`` or
        ``impact_window`` not a positive multiple of the physics step, or the
        window not longer than the control period.
    StepFailureError
        MuJoCo's accelerations diverge, the hip falls below half its standing
        height, or a step has no touchdown within ``max_step_duration``.
    """
    if steps < 1:
        raise SettingError("steps", steps, "at least 1")
    substeps = _physics_steps(plant, "control_period", control_period)
    window = _physics_steps(plant, "impact_window", impact_window)
    if window <= substeps:
        raise SettingError("impact_window", impact_window, "longer than the control period")
    run = _Walk(plant, controller_for_step, min_phase, window * plant.physics_step)
    run.start(x0, stance_leg, foot_x)
    while len(run.steps) < steps:
        run.control_period(substeps)
        if run.time - run.stance.start_time > max_step_duration:
            raise StepFailureError(
                run.time - run.stance.start_time, f"no touchdown within {max_step_duration} s"
            )
    return run.result()


def _physics_steps(plant: MujocoWalker, name: str, duration: float) -> int:
    count = duration / plant.physics_step
    if not (count > 0.5 and abs(count - round(count)) < 1e-6):
        raise SettingError(name, duration, f"a positive multiple of {plant.physics_step} s")
    return int(round(count))


SAMPLE_FIELDS = (
    "times",
    "states",
    "torques",
    "stance_legs",
    "step_indices",
    "foot_forces",
    "slip",
    "sliding_speed",
    "foot_heights",
)


class _Walk:
    """A walk's bookkeeping: the stance leg and step, the samples, the open touchdown."""

    def __init__(self, plant: MujocoWalker, controller_for_step, min_phase: float, window: float):
        self.plant, self.walker = plant, plant.walker
        self.controller_for_step = controller_for_step
        self.min_phase, self.window = float(min_phase), window
        self.samples: dict[str, list] = {name: [] for name in SAMPLE_FIELDS}
        self.steps: list[MujocoStep] = []
        self.step = 0
        self.touchdown: _Touchdown | None = None
        self.ended: _StanceRecord | None = None
        standing_hip = self.walker.hip_position(np.zeros(self.walker.n_links))[1]
        self.hip_floor = 0.5 * (standing_hip + plant.foot_radius)

    @property
    def time(self) -> float:
        return float(self.plant.data.time)

    def start(self, x0: np.ndarray, stance_leg: int, foot_x: float) -> None:
        x0 = self.walker.check_state(x0, "x0")
        self.controller = self.controller_for_step(0)
        self.plant.reset(x0, stance_leg, self._torque(x0), foot_x=foot_x)
        self.stance = _StanceRecord(
            stance_leg, self.time, self.plant.rolling_position(stance_leg), self.time
        )

    def _torque(self, x: np.ndarray) -> np.ndarray:
        torque = self.plant.check_torque(self.controller(x), "torque")
        return np.clip(torque, -self.walker.torque_limits, self.walker.torque_limits)

    def control_period(self, substeps: int) -> None:
        """Sample, call the controller, hold its torques over ``substeps`` physics steps."""
        plant = self.plant
        plant.forward()
        if self.touchdown is not None and self.ended is None:
            self._switch_legs()
        x = plant.walker_state(self.stance.leg)
        torque = self._torque(x)
        self._sample(x, torque)
        motors = plant.motor_torques(torque, self.stance.leg)
        for _ in range(substeps):
            before = self.time
            angles = plant.data.qpos[ANGLES].copy(), plant.data.qvel[ANGLES].copy()
            plant.advance(motors)
            if plant.diverged:
                raise StepFailureError(before - self.stance.start_time, "MuJoCo diverged")
            if self.touchdown is not None:
                self._impact(before, angles[0])
            elif plant.foot_contacts(1 - self.stance.leg):
                self._check_touchdown(before, angles)
        if plant.data.qpos[SLIDE_Z] < self.hip_floor:
            raise StepFailureError(
                self.time - self.stance.start_time, "the hip fell below half its standing height"
            )

    def _check_touchdown(self, time: float, angles: tuple[np.ndarray, np.ndarray]) -> None:
        """A swing-foot contact past ``min_phase`` is the touchdown; x⁻ is the state before."""
        plant, stance = self.plant, self.stance.leg
        x_minus = plant.walker_state(stance, angles)
        if self.walker.phase(x_minus[: self.walker.n_links]) < self.min_phase:
            return
        swing = 1 - stance
        self.touchdown = _Touchdown(
            time=time,
            state=x_minus,
            step_length=float(plant.foot_centre(swing)[0] - plant.foot_centre(stance)[0]),
            new_leg=swing,
            slip_origin=plant.rolling_position(swing, angles[0]),
            impulse=np.zeros(2),
            peak=np.zeros(2),
        )
        self._impact(time, angles[0])

    def _impact(self, time: float, angles: np.ndarray) -> None:
        """One physics step of the open touchdown's window, from ``time`` at hinge ``angles``."""
        touchdown, plant = self.touchdown, self.plant
        force = plant.ground_force(touchdown.new_leg)
        touching = bool(plant.foot_contacts(1 - touchdown.new_leg))
        touchdown.add(time, plant.physics_step, force, touching)
        if time + plant.physics_step - touchdown.time >= self.window - 1e-12:
            touchdown.slip = (
                plant.rolling_position(touchdown.new_leg, angles) - touchdown.slip_origin
            )
            self._close_step()

    def _switch_legs(self) -> None:
        touchdown = self.touchdown
        self.ended = self.stance
        self.stance = _StanceRecord(
            touchdown.new_leg, touchdown.time, touchdown.slip_origin, touchdown.time + self.window
        )
        self.step += 1
        self.controller = self.controller_for_step(self.step)

    def _close_step(self) -> None:
        touchdown, stance, plant = self.touchdown, self.ended, self.plant
        old_leg = 1 - touchdown.new_leg
        lift = plant.foot_centre(old_leg)[1] - plant.foot_radius
        self.steps.append(
            MujocoStep(
                stance_leg=stance.leg,
                start_time=stance.start_time,
                touchdown_time=touchdown.time,
                touchdown_state=touchdown.state,
                step_length=touchdown.step_length,
                max_slip=stance.max_slip,
                max_sliding_speed=stance.max_sliding_speed,
                max_stance_lift=stance.max_lift,
                min_friction_margin=plant.friction_coefficient - stance.max_ratio,
                touchdown_impulse=touchdown.impulse - self.window * touchdown.last_force,
                peak_touchdown_force=touchdown.peak.copy(),
                max_touchdown_ratio=touchdown.max_ratio,
                touchdown_slip=touchdown.slip,
                lift_off_delay=touchdown.old_contact_end,
                lifted_cleanly=not touchdown.old_touching and lift > LIFT_CLEARANCE,
            )
        )
        self.touchdown, self.ended = None, None

    def _sample(self, x: np.ndarray, torque: np.ndarray) -> None:
        plant, samples, leg = self.plant, self.samples, self.stance.leg
        forces = [plant.ground_force(foot) for foot in LEGS]
        heights = [plant.foot_centre(foot)[1] - plant.foot_radius for foot in LEGS]
        slip = plant.rolling_position(leg) - self.stance.slip_origin
        speed = plant.sliding_speed(leg)
        self.stance.add(self.time, slip, speed, heights[leg], forces[leg])
        for name, value in zip(
            SAMPLE_FIELDS,
            (self.time, x, torque, leg, self.step, forces, slip, speed, heights),
            strict=True,
        ):
            samples[name].append(value)

    def result(self) -> MujocoWalk:
        arrays = {name: np.array(values) for name, values in self.samples.items()}
        return MujocoWalk(**arrays, steps=tuple(self.steps))
