"""The evidence that a plan's predicted fall is approaching, not receding with the horizon."""

import numpy as np
import pytest

from gaitstop.control.fall_evidence import ApproachingFall
from gaitstop.errors import SettingError

PERIOD, INTERVAL = 1e-3, 0.04


def _judged(evidence: ApproachingFall, times, fall_times) -> list[bool]:
    return [
        evidence.observe(t, None if at is None else (at, INTERVAL))
        for t, at in zip(times, fall_times)
    ]


def test_a_fall_fixed_in_time_is_approaching_once_shown_for_the_span():
    evidence = ApproachingFall(0.1, PERIOD)
    times = np.arange(0.0, 0.2, 3e-3)
    verdicts = _judged(evidence, times, [0.5] * len(times))
    first = times[verdicts.index(True)]
    assert 0.1 <= first < 0.1 + 3e-3
    assert all(verdicts[verdicts.index(True) :])
    assert evidence.streak_start == 0.0


def test_a_fall_that_recedes_with_the_horizon_is_not():
    evidence = ApproachingFall(0.1, PERIOD)
    times = np.arange(0.0, 0.5, 3e-3)
    assert not any(_judged(evidence, times, times + 0.7))  # always 0.7 s ahead


def test_a_fall_that_moves_later_by_less_than_a_node_still_approaches():
    evidence = ApproachingFall(0.1, PERIOD)
    times = np.arange(0.0, 0.3, 3e-3)
    jitter = 0.5 + np.where(np.arange(len(times)) % 2, INTERVAL, 0.0)  # one node back and forth
    assert any(_judged(evidence, times, jitter))
    evidence.reset()
    stepped = 0.5 + (times > 0.15) * (INTERVAL + 2 * PERIOD)  # pushed back by more than a node
    verdicts = _judged(evidence, times, stepped)
    assert not any(v for t, v in zip(times, verdicts) if 0.15 < t < 0.25)
    assert verdicts[-1]  # a span after the push it approaches again


def test_a_replan_without_a_fall_breaks_the_streak():
    evidence = ApproachingFall(0.1, PERIOD)
    times = np.arange(0.0, 0.3, 3e-3)
    falls = [None if abs(t - 0.09) < 1e-9 else 0.5 for t in times]
    verdicts = _judged(evidence, times, falls)
    first = times[verdicts.index(True)]
    assert first >= 0.09 + 3e-3 + 0.1 - 1e-9 and evidence.streak_start > 0.09


@pytest.mark.parametrize("span, period", [(0.0, PERIOD), (np.nan, PERIOD), (0.1, -1.0)])
def test_spans_and_periods_must_be_positive(span, period):
    with pytest.raises(SettingError):
        ApproachingFall(span, period)
