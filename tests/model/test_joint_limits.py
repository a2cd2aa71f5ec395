"""Joint ranges from the URDF: what the plants, the MPC's rows and the oracle's bounds share."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import gaitstop
from gaitstop.errors import InfeasibleStateError
from gaitstop.model.catalogue import builtin_robot
from gaitstop.model.joint_limits import angle_bounds, joint_ranges, limit_violation
from gaitstop.model.joint_selection import ReductionWarning
from gaitstop.protocols import HELD
from gaitstop.recovery.stabilize import check_initial_state
from gaitstop.sim.simulate import _ContactWatch

KNEE_LIMIT = '<limit effort="200.0" lower="-3.141592653589793" upper="3.141592653589793"'


@pytest.fixture(scope="module")
def rabbit():
    return gaitstop.load_biped("rabbit")


@pytest.fixture(scope="module")
def short_knee():
    """RABBIT with its knee's upper limit at 0.05 rad in the URDF (the hip keeps ±π)."""
    text = builtin_robot("rabbit").urdf.read_text()
    assert text.count(KNEE_LIMIT) == 2
    return gaitstop.load_biped(
        text.replace(KNEE_LIMIT, KNEE_LIMIT.replace('upper="3.1', 'upper="0.05" x="'), 1)
    )


def test_rabbits_ranges_are_its_urdfs_half_turns(rabbit):
    ranges = joint_ranges(rabbit)
    assert [(j.name, j.index) for j in ranges] == [("knee", 1), ("hip", 2)]
    for joint in ranges:
        assert (joint.minimum, joint.maximum) == (-np.pi, np.pi)
    lower, upper = angle_bounds(rabbit)
    np.testing.assert_array_equal(lower, [-np.inf, -np.pi, -np.pi])
    np.testing.assert_array_equal(upper, [np.inf, np.pi, np.pi])


def test_a_joint_past_its_range_is_named_with_its_angle(rabbit, short_knee):
    upright = rabbit.equilibrium[:3]
    ranges = joint_ranges(rabbit)
    assert limit_violation(ranges, upright) is None
    folded = upright + [0.0, 0.0, np.pi + 0.01]  # the torso through the legs
    joint, angle = limit_violation(ranges, folded)
    assert joint.name == "hip" and angle == pytest.approx(np.pi + 0.01)
    assert limit_violation(ranges, upright + [0.0, 0.0, np.pi]) is None  # folded, not past
    joint, angle = limit_violation(joint_ranges(short_knee), upright + [0.0, 0.06, 0.0])
    assert joint.label == "joint q1 (knee)" and joint.maximum == 0.05


def test_a_start_past_a_range_is_refused(rabbit):
    x0 = rabbit.equilibrium.copy()
    x0[2] = -np.pi - 0.1
    with pytest.raises(InfeasibleStateError, match=r"joint q2 \(hip\).*outside its limits"):
        check_initial_state(rabbit, x0, rabbit.equilibrium_input)


def test_the_plants_end_a_run_whose_joint_passes_its_range(rabbit):
    watch = _ContactWatch(rabbit, pinned=True)
    events: list = []
    x = rabbit.equilibrium.copy()
    measurement = SimpleNamespace(contact=HELD, time=0.2, x=x, grf=np.zeros(2), slip=0.0)
    assert watch.update(measurement, events) is None
    x[2] = np.pi + 0.02
    assert watch.update(measurement, events) == "joint limit"
    assert "joint q2 (hip) at 3.162 rad, beyond its range" in events[-1]


def test_a_run_past_the_knees_range_falls_there(short_knee):
    """The balancing controller knows no ranges: from the mild push the knee bends past 0.05
    rad, and the run ends at the first sample beyond it as a joint-limit fall."""
    x0 = gaitstop.scenario_state("mild", short_knee)
    result = gaitstop.stabilize(short_knee, x0, controller="balancing", duration=1.5)
    assert result.fall_cause == "joint limit"
    assert result.x[-1, 1] > 0.05 and np.all(result.x[:-1, 1] <= 0.05 + 1e-9)


def test_cached_plans_are_keyed_by_the_ranges(rabbit, short_knee):
    """A recovery library or stop table made under other ranges is not reused."""
    from gaitstop.oracle import OracleSettings
    from gaitstop.oracle.library import model_fingerprint

    settings = OracleSettings()
    same_text = gaitstop.load_biped(builtin_robot("rabbit").urdf.read_text())
    assert model_fingerprint(same_text, settings) == model_fingerprint(rabbit, settings)
    assert model_fingerprint(short_knee, settings) != model_fingerprint(rabbit, settings)


def test_an_empty_range_is_a_placeholder_said_and_dropped(rabbit):
    """``lower="0" upper="0"`` (the URDF spec's defaults, written by files that mean "no
    range"): a kept joint with it would be frozen, so it is read as none, with a warning."""
    text = builtin_robot("rabbit").urdf.read_text()
    placeholder = text.replace(KNEE_LIMIT, '<limit effort="200.0" lower="0" upper="0"', 1)
    assert placeholder.count('lower="0" upper="0"') == 1
    with pytest.warns(ReductionWarning, match=r"joint 'knee' has an empty range"):
        unranged = gaitstop.load_biped(placeholder)
    assert [j.name for j in joint_ranges(unranged) if np.isfinite(j.maximum)] == ["hip"]
    lower, upper = angle_bounds(unranged)
    np.testing.assert_array_equal(lower, [-np.inf, -np.inf, -np.pi])
    np.testing.assert_array_equal(upper, [np.inf, np.inf, np.pi])
