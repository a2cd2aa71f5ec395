"""Whether a stop's hand-over can be stood up from: a standing plan, or the MPC rehearsed.

A stop is taken only when the robot can stand up after it. The first witness
is the oracle's plan from the hand-over (its collocation inside the MPC's own
tightened cone, :func:`~gaitstop.oracle.library.mpc_plan_settings`), which is
also the MPC's start plan. An oracle that finds no plan has not shown the
hand-over unrecoverable: its verdict is unknown. Measured on RABBIT's
0.6 m/s gait, stopping at the start of a step: the oracle ends all three
starts at the iteration limit (at 150 and at 300 iterations) while the MPC
from the straight line stands up from the same hand-over in 4.4 s; the
termination study put such stops off by a step, four times from every phase.
A hand-over without a plan is therefore rehearsed: the MPC is run from the
straight line on the standing model (Pinocchio's pinned foot) from the
hand-over, with the walking torques carried over, and the stop is taken when
it stands up. The rehearsal is the controller's own model predicting its own
run; the MuJoCo plant is the check that does not share that model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import InfeasibleStateError
from gaitstop.model.standing_model import StandingModel
from gaitstop.oracle import recoverability
from gaitstop.oracle.collocation import UNKNOWN, OracleSettings, OracleVerdict
from gaitstop.recovery.stabilize import stabilize

REHEARSAL_DURATION = 10.0
"""Simulated seconds a rehearsal may take to stand up (the termination study's standing part)."""


@dataclass(frozen=True)
class Rehearsal:
    """The MPC's standing run from a hand-over, predicted on the standing model.

    Attributes
    ----------
    success : bool
        Upright (‖x − x*‖ < 1e-2), the foot held throughout.
    outcome : str
        The run's outcome, with the cause of a fall ("fell (slip)").
    settling_time : float or None
        Time to ‖x − x*‖ < 1e-2, s (None when it did not settle).
    solve_time : float
        Wall time of the rehearsal, s.
    """

    success: bool
    outcome: str
    settling_time: float | None
    solve_time: float


@dataclass(frozen=True)
class StandingCheck:
    """The witnesses of a stand-up from one hand-over.

    Attributes
    ----------
    plan : OracleVerdict
        The oracle's standing plan (the MPC's start plan when it is recoverable).
    rehearsal : Rehearsal or None
        The MPC's run from the straight line, made only when the oracle's verdict is
        unknown (no plan found, nothing proved).
    """

    plan: OracleVerdict
    rehearsal: Rehearsal | None

    @property
    def standable(self) -> bool:
        """Whether a witness shows the robot standing up from the hand-over."""
        return self.plan.recoverable or (self.rehearsal is not None and self.rehearsal.success)

    @property
    def solve_time(self) -> float:
        """Wall time of the oracle and the rehearsal, s."""
        return self.plan.solve_time + (0.0 if self.rehearsal is None else self.rehearsal.solve_time)

    @property
    def reason(self) -> str:
        """What the witnesses found, for a refusal or an event."""
        if self.rehearsal is None:
            return self.plan.reason
        rehearsed = f"the MPC rehearsed from the straight line: {self.rehearsal.outcome}"
        return f"{self.plan.reason}; {rehearsed}"


def rehearse(
    biped: StandingModel,
    state: np.ndarray,
    torque: np.ndarray,
    duration: float = REHEARSAL_DURATION,
) -> Rehearsal:
    """Run the MPC from the straight line on the standing model from ``state``.

    Parameters
    ----------
    biped : StandingModel
    state : numpy.ndarray
        The hand-over's standing state.
    torque : numpy.ndarray
        The actuators' torques there.
    duration : float
        Simulated time allowed to stand up, s.

    Returns
    -------
    Rehearsal
        Not a success when the start is infeasible (below the ground, blocked: the
        outcome says which).
    """
    begin = time.perf_counter()
    try:
        run = stabilize(
            biped,
            state,
            controller="mpc",
            plant="pinned",
            duration=duration,
            initial_torque=torque,
            stop_on_convergence=True,
        )
    except InfeasibleStateError as error:
        return Rehearsal(False, f"infeasible start ({error})", None, time.perf_counter() - begin)
    outcome = run.outcome if run.fall_cause is None else f"{run.outcome} ({run.fall_cause})"
    return Rehearsal(run.success, outcome, run.settling_time, time.perf_counter() - begin)


def standing_check(
    biped: StandingModel,
    state: np.ndarray,
    torque: np.ndarray,
    settings: OracleSettings,
    rehearsal: bool = True,
) -> StandingCheck:
    """The oracle's standing plan from a hand-over, and the MPC rehearsed when it finds none.

    Parameters
    ----------
    biped : StandingModel
    state : numpy.ndarray
        The hand-over's standing state.
    torque : numpy.ndarray
        The actuators' torques carried over to the standing model, N m.
    settings : OracleSettings
        The oracle's (the MPC's start plans: :func:`~gaitstop.oracle.library.mpc_plan_settings`).
    rehearsal : bool
        Rehearse the MPC when the oracle's verdict is unknown (not when it proves the
        hand-over unrecoverable: blocked, or its GRF outside the cone).

    Returns
    -------
    StandingCheck
    """
    plan = recoverability(biped, state, torque, settings=settings)
    run = rehearse(biped, state, torque) if rehearsal and plan.status == UNKNOWN else None
    return StandingCheck(plan, run)
