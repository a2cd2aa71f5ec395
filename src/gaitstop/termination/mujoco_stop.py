"""The walk and the stopping step of a stop record replayed on the MuJoCo walker.

:func:`stop_on_mujoco` walks the record's steps on
:class:`~gaitstop.walking.mujoco.walker.MujocoWalker` with the same
controllers: each walking step's HZD controller, then, in the step of the
stop command, the walking controller until the phase reaches θ_c and the
stopping step's own constraints from there (the plan made on the pinned
walker: the controllers are the record's, the plant is MuJoCo's). The
stopping touchdown is MuJoCo's contact, not the rigid two-feet map; from it
the legs share the standing model's torques alike (its identical-legs
assumption; the walker's actuators are ideal), held over the impact window.
Holding the swing leg's own torques instead pushes the landed foot along the
ground (7 mm of slip at μ in 10 ms, measured): the legs are no longer locked
together as the standing model has them. What it measures: the stance foot's slip
through the walk and the stopping step, the landing foot's slip and friction
ratio over the window, whether the old stance foot stays down (it must: both
feet end on the ground), and where the landing foot ends relative to the
stance foot (eq. 38 is ``0``). The state at the window's end, mapped onto the
legs-together model, is the hand-over for a standing run on MuJoCo's
standing plant (:func:`with_mujoco_handover`). :func:`gaitstop.terminate` with
``plant="mujoco"`` stands from there, and counts the run only when the walk and
the stopping touchdown on MuJoCo slip less than :data:`SLIP_BOUND`
(:attr:`MujocoStop.within_slip_bound`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gaitstop.sim.result import SLIP_TOLERANCE
from gaitstop.termination.legs_together import LegsTogether
from gaitstop.termination.result import StopRecord
from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.gait import Gait
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.model.walker import Walker
from gaitstop.walking.mujoco.closed_loop import (
    IMPACT_WINDOW,
    MujocoStep,
    MujocoWalk,
    simulate_walk_mujoco,
)
from gaitstop.walking.mujoco.walker import MujocoWalker

LANDING_FRACTION = 0.5
"""A swing-foot contact in the stopping step counts as its touchdown past this fraction of
[θ_c, θ_g] (a contact earlier is the lifting foot still touching)."""
SLIP_BOUND = SLIP_TOLERANCE
"""m: a run on MuJoCo whose walk or stopping touchdown slips this much or more has failed (the
standing part's own bound, :data:`gaitstop.sim.result.SLIP_TOLERANCE`)."""


@dataclass(frozen=True)
class MujocoStop:
    """A stop record's walk and stopping step on MuJoCo, and the hand-over it leaves.

    Attributes
    ----------
    walk : MujocoWalk
        The samples; its last step is the stopping step.
    max_slip : float
        Largest |slip| of a stance foot over the walk and the stopping step, m.
    touchdown_slip : float
        The landing foot's slip over the impact window, m.
    max_touchdown_ratio : float
        Largest |F_T / F_N| of the landing foot over the window.
    feet_apart : float
        The landing foot's centre minus the stance foot's at the touchdown, m
        (eq. 38 puts it at 0).
    stance_foot_stayed : bool
        The old stance foot touched the ground through the whole window.
    handover_state : numpy.ndarray
        The legs-together standing state at the window's end.
    handover_torque : numpy.ndarray
        The held torques on the standing model, N m.
    """

    walk: MujocoWalk
    max_slip: float
    touchdown_slip: float
    max_touchdown_ratio: float
    feet_apart: float
    stance_foot_stayed: bool
    handover_state: np.ndarray
    handover_torque: np.ndarray

    @property
    def stopping_step(self) -> MujocoStep:
        """The stopping step's record."""
        return self.walk.steps[-1]

    @property
    def slip(self) -> float:
        """The larger of the walk's slip and the stopping touchdown's, m."""
        return max(self.max_slip, self.touchdown_slip)

    @property
    def within_slip_bound(self) -> bool:
        """The walk and the stopping touchdown slipped less than :data:`SLIP_BOUND`."""
        return bool(self.slip < SLIP_BOUND)


class _StartedAtStep:
    """A gait's HZD controller with its constraints started at the first state it is asked at."""

    def __init__(self, walker: Walker, gait: Gait):
        self.walker, self.gait, self.controller = walker, gait, None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.controller is None:
            constraints = self.gait.constraints.started_at(x)
            self.controller = HZDController(self.walker, constraints, self.gait.gains)
        return self.controller(x)


class _FromPhase:
    """The walking controller until the phase reaches θ_c, then the stopping constraints.

    The stopping constraints are started at the state where they take over
    (:meth:`VirtualConstraints.started_at`: the identity on the pinned walker,
    where that state is the plan's x_c; on MuJoCo it removes the outputs' jump
    that the plant's own x_c would otherwise ask the HZD controller to correct).
    """

    def __init__(self, walking, stopping: VirtualConstraints, gains, walker: Walker):
        self.walking, self.constraints, self.gains, self.walker = walking, stopping, gains, walker
        self.stopping: HZDController | None = None
        self.held, self.last = False, None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        theta = self.walker.phase(x[: self.walker.n_links])
        if self.stopping is None and theta >= self.constraints.theta_plus:
            started = self.constraints.started_at(x)
            self.stopping = HZDController(self.walker, started, self.gains)
        elif self.stopping is not None and not self.held and theta >= self.constraints.theta_minus:
            self.stopping = HZDController(self.walker, _held(self.stopping.constraints), self.gains)
            self.held = True
        self.last = (self.walking if self.stopping is None else self.stopping)(x)
        return self.last


def _held(constraints: VirtualConstraints) -> VirtualConstraints:
    """Constraints holding the posture at θ⁻: the legs identical, the swing foot at the stance foot.

    On MuJoCo the sphere feet touch down a little after θ_g; past it the
    stopping step's polynomial would go on, so the posture is held until the
    contact comes.
    """
    end = constraints.desired(constraints.theta_minus)
    coefficients = np.tile(end[:, None], (1, 4))
    theta = constraints.theta_minus
    return VirtualConstraints(
        coefficients, theta, theta + constraints.span, constraints.phase_coefficients
    )


def _shared(legs: LegsTogether, torque: np.ndarray) -> np.ndarray:
    """The walker torques, shared alike by the legs, with the same standing torques as ``torque``.

    The least-norm u_w with ``Eᵀ B u_w = Eᵀ B torque``: with the legs'
    inertia identical, each leg's joint takes its share of the standing
    model's joint torque.
    """
    m = legs.walker.n_inputs
    embedding = np.column_stack([legs.torque_to_standing(e) for e in np.eye(m)])
    return np.linalg.lstsq(embedding, legs.torque_to_standing(torque), rcond=None)[0]


def _relabelled_torque(plant: MujocoWalker, torque: np.ndarray, old_leg: int) -> np.ndarray:
    """The walker torques with the other leg in stance that apply the same motor torques."""
    m = plant.walker.n_inputs
    new_map = np.column_stack([plant.motor_torques(e, 1 - old_leg) for e in np.eye(m)])
    return np.linalg.lstsq(new_map, plant.motor_torques(torque, old_leg), rcond=None)[0]


def stop_on_mujoco(record: StopRecord, plant: MujocoWalker | None = None) -> MujocoStop:
    """Replay ``record``'s walk and stopping step on the MuJoCo walker.

    Parameters
    ----------
    record : StopRecord
        From :func:`gaitstop.walk_to_stop` (its controllers and plan are used).
    plant : MujocoWalker, optional
        Default: the walker's MuJoCo model with the walking contact.

    Returns
    -------
    MujocoStop

    Raises
    ------
    StepFailureError
        MuJoCo diverges, the hip falls, or a step never touches down.
    """
    walker = record.walker
    plant = plant or MujocoWalker(walker)
    gaits = record.step_gaits
    controllers = [_StartedAtStep(walker, gait) for gait in gaits]
    constraints = record.plan.constraints
    stopping = _FromPhase(controllers[-1], constraints, gaits[-1].gains, walker)
    steps = len(controllers)
    legs = LegsTogether(walker, record.biped)
    first_leg = 0 if record.stance_is_first_leg[0] else 1
    stop_leg = first_leg if steps % 2 == 1 else 1 - first_leg

    def controller_for_step(index: int):
        if index < steps - 1:
            return controllers[index]
        if index == steps - 1:
            return stopping
        held = _relabelled_torque(plant, _shared(legs, stopping.last), stop_leg)
        return lambda x: held

    theta_g = constraints.theta_minus
    walk = simulate_walk_mujoco(
        controller_for_step,
        gaits[0].fixed_point,
        steps,
        plant=plant,
        stance_leg=first_leg,
        min_phase=min(
            0.0, constraints.theta_plus + LANDING_FRACTION * (theta_g - constraints.theta_plus)
        ),
    )
    last = walk.steps[-1]
    state = walker.relabel(walk.states[np.argmax(walk.step_indices == steps)])
    return MujocoStop(
        walk=walk,
        max_slip=max(step.max_slip for step in walk.steps),
        touchdown_slip=abs(last.touchdown_slip),
        max_touchdown_ratio=last.max_touchdown_ratio,
        feet_apart=last.step_length,
        stance_foot_stayed=last.lift_off_delay >= IMPACT_WINDOW - 0.5 * plant.physics_step,
        handover_state=legs.to_standing(state),
        handover_torque=legs.torque_to_standing(stopping.last),
    )


def with_mujoco_handover(record: StopRecord, on_mujoco: MujocoStop) -> StopRecord:
    """``record`` handing over where the MuJoCo walker ended: its standing state and torques.

    The walk's samples stay the pinned walker's (the plan the controllers
    followed); a standing run from the returned record starts from the MuJoCo
    walker's state at the impact window's end, mapped onto the legs-together
    model, with the torques held over the window.
    """
    return replace(
        record,
        handover_state=on_mujoco.handover_state,
        handover_torque=on_mujoco.handover_torque,
    )
