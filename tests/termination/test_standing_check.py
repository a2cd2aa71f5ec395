"""A stop's hand-over is standable when the oracle plans it or, unknown, the MPC stands up."""

import numpy as np
import pytest

import gaitstop
from gaitstop.oracle import OracleVerdict
from gaitstop.oracle.library import mpc_plan_settings
from gaitstop.termination import standing_check as check
from gaitstop.termination.standing_check import Rehearsal, StandingCheck

UNKNOWN_VERDICT = OracleVerdict(
    False, None, "no plan found in 3 starts (iteration limit)", 3, 0.0, np.nan
)
BLOCKED_VERDICT = OracleVerdict(False, None, "blocked at start", 0, 0.0, np.nan)


@pytest.fixture(scope="module")
def rabbit():
    return gaitstop.load_biped("rabbit")


def test_a_hand_over_is_standable_with_a_plan_or_a_successful_rehearsal():
    found = OracleVerdict(True, None, "found", 1, 0.0, 1.0)
    stood, fell = Rehearsal(True, "converged", 3.1, 1.0), Rehearsal(False, "fell (slip)", None, 1.0)
    assert StandingCheck(found, None).standable
    assert StandingCheck(UNKNOWN_VERDICT, stood).standable
    assert not StandingCheck(UNKNOWN_VERDICT, fell).standable
    assert not StandingCheck(UNKNOWN_VERDICT, None).standable
    reason = StandingCheck(UNKNOWN_VERDICT, fell).reason
    assert "iteration limit" in reason and "fell (slip)" in reason


@pytest.mark.parametrize("verdict, rehearsed", [(UNKNOWN_VERDICT, True), (BLOCKED_VERDICT, False)])
def test_only_an_unknown_verdict_is_rehearsed(rabbit, monkeypatch, verdict, rehearsed):
    """A proved verdict (blocked at start) needs no rehearsal; an unknown one gets one, from
    the same state and torques."""
    asked = []
    monkeypatch.setattr(check, "recoverability", lambda *arguments, settings: verdict)

    def rehearse(biped, state, torque):
        asked.append((state, torque))
        return Rehearsal(True, "converged", 2.0, 0.1)

    monkeypatch.setattr(check, "rehearse", rehearse)
    state, torque = rabbit.equilibrium + 0.01, np.array([1.0, -1.0])
    result = check.standing_check(rabbit, state, torque, mpc_plan_settings(rabbit))
    assert (result.rehearsal is not None) == rehearsed and result.standable == rehearsed
    if rehearsed:
        assert asked[0][0] is state and asked[0][1] is torque


def test_a_found_plan_is_not_rehearsed(rabbit, monkeypatch):
    found = OracleVerdict(True, None, "found", 1, 0.0, 1.0)
    monkeypatch.setattr(check, "recoverability", lambda *arguments, settings: found)
    monkeypatch.setattr(check, "rehearse", lambda *arguments: pytest.fail("rehearsed"))
    result = check.standing_check(
        rabbit, rabbit.equilibrium, np.zeros(2), mpc_plan_settings(rabbit)
    )
    assert result.standable and result.rehearsal is None


def test_the_rehearsal_is_the_mpc_standing_up_or_falling(rabbit):
    """Near upright the MPC stands up; thrown backwards it cannot, and says why; a blocked
    start is no success either."""
    torque = np.zeros(rabbit.n_links - 1)
    near = rabbit.equilibrium + np.r_[0.02, -0.02, 0.02, np.zeros(rabbit.n_links)]
    stood = check.rehearse(rabbit, near, torque, duration=3.0)
    assert stood.success and stood.outcome == "converged" and 0.0 < stood.settling_time <= 3.0
    thrown = rabbit.equilibrium + np.r_[np.zeros(rabbit.n_links), -2.5, 0.0, 0.0]
    fell = check.rehearse(rabbit, thrown, torque, duration=3.0)
    assert not fell.success and fell.settling_time is None and fell.outcome.startswith("fell (")
    blocked = rabbit.equilibrium + np.r_[np.zeros(rabbit.n_links), -6.0, 0.0, 0.0]
    refused = check.rehearse(rabbit, blocked, torque, duration=3.0)
    assert not refused.success and refused.outcome.startswith("infeasible start (")
