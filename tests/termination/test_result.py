"""The termination result's success rule: on MuJoCo the walk and its touchdown must hold too."""

from dataclasses import replace

import numpy as np
import pytest

from gaitstop.sim.result import StabilizeResult
from gaitstop.termination.mujoco_stop import SLIP_BOUND, MujocoStop
from gaitstop.termination.result import TerminationResult
from gaitstop.termination.stopping_impact import StoppingImpactResult

STANDING_FORCE = np.array([0.0, 300.0])
"""N: a GRF well inside RABBIT's cone."""


def _mujoco_stop(max_slip: float, touchdown_slip: float) -> MujocoStop:
    """A MuJoCo walk with the given slips and otherwise a clean landing (no samples)."""
    return MujocoStop(
        walk=None,
        max_slip=max_slip,
        touchdown_slip=touchdown_slip,
        max_touchdown_ratio=0.1,
        feet_apart=0.0,
        stance_foot_stayed=True,
        handover_state=np.zeros(6),
        handover_torque=np.zeros(2),
    )


@pytest.fixture(scope="module")
def upright(walker):
    """A synthetic pinned run that meets every part of the rule: in the cone, landed, upright."""
    samples = 3
    standing = StabilizeResult(
        outcome="converged",
        t=np.linspace(0.0, 1.0, samples),
        x=np.zeros((samples, 6)),
        command=np.zeros((samples, 2)),
        torque=np.zeros((samples, 2)),
        grf=np.tile(STANDING_FORCE, (samples, 1)),
        mode=np.array(["mpc"] * samples),
        lyapunov=np.zeros(samples),
        events=[],
        log=None,
        step_times=np.zeros(samples - 1),
        equilibrium=np.zeros(6),
        cone_margin=np.full(samples, 10.0),
        slip=np.zeros(samples),
        contact=np.array(["held"] * samples),
        foot_pinned=False,
    )
    touchdown = StoppingImpactResult(
        state=np.zeros(10),
        velocity=np.zeros(5),
        impulse=np.array([0.0, 5.0]),
        lift_velocity=np.zeros(2),
        step=np.zeros(2),
        stance_impulse=np.array([0.0, 5.0]),
    )
    result = TerminationResult(
        walker=walker,
        biped=None,
        speed=0.4,
        time=np.linspace(0.0, 0.5, samples),
        state=np.zeros((samples, 10)),
        torque=np.zeros((samples, 4)),
        grf=np.tile(STANDING_FORCE, (samples, 1)),
        stance_foot_x=np.zeros(samples),
        stance_is_first_leg=np.ones(samples, dtype=bool),
        phase=np.array(["walk", "stop step", "stop step"]),
        impacts=[(0.5, touchdown)],
        events=[],
        stop_command_time=0.2,
        touchdown_time=0.5,
        extra_steps=0,
        plan=None,
        rejected_plans=[],
        leg_mismatch=None,
        handover_state=np.zeros(6),
        handover_torque=np.zeros(2),
        standing_check=None,
        step_gaits=(),
        push=None,
        standing=standing,
    )
    assert result.success and result.outcome == "upright"
    return result


@pytest.mark.parametrize(
    "max_slip, touchdown_slip",
    [(SLIP_BOUND, 0.0), (0.0, SLIP_BOUND), (3 * SLIP_BOUND, 0.0), (0.0, 1.5 * SLIP_BOUND)],
)
def test_a_mujoco_walk_that_slips_past_the_bound_fails_the_run(upright, max_slip, touchdown_slip):
    """Upright after standing, yet no success: the walk or its landing slipped on MuJoCo."""
    slipped = replace(upright, mujoco_stop=_mujoco_stop(max_slip, touchdown_slip))
    assert slipped.standing.success
    assert not slipped.success
    assert "MuJoCo" in slipped.outcome
    assert f"{1e3 * max(max_slip, touchdown_slip):.2f} mm" in slipped.outcome


@pytest.mark.parametrize("slip", [0.0, 0.5 * SLIP_BOUND, 0.99 * SLIP_BOUND])
def test_a_mujoco_walk_within_the_bound_leaves_the_rest_of_the_rule(upright, slip):
    held = replace(upright, mujoco_stop=_mujoco_stop(slip, slip))
    assert held.success and held.outcome == "upright"
    fell = replace(held, standing=replace(held.standing, outcome="fell", fall_cause="slip"))
    assert not fell.success
