"""The stop table: a stop command answered by a lookup on the gait's orbit."""

from dataclasses import dataclass

import numpy as np
import pytest

from gaitstop.errors import SettingError
from gaitstop.termination.stop_table import (
    StopEntry,
    StopTable,
    orbit_times,
)

SPEED = 0.4


@dataclass
class _Plan:
    feasible: bool


@dataclass
class _Standing:
    standable: bool


def _entry(elapsed: float, feasible: bool = True, standable: bool = True) -> StopEntry:
    standing = _Standing(standable) if feasible else None
    return StopEntry(SPEED, elapsed, elapsed, np.zeros(10), _Plan(feasible), standing)


def test_an_entry_whose_simulated_step_is_refused_is_not_usable():
    """A feasible plan with a standing plan still needs its simulated step inside the cone."""
    refused = StopEntry(
        SPEED, 0.1, 0.1, np.zeros(10), _Plan(True), _Standing(True), "its stopping step falls"
    )
    table = StopTable("rabbit5", "test", 1e-3, (_entry(0.0), refused, _entry(0.2)))
    assert not refused.usable and _entry(0.2).usable
    assert table.next_stop(SPEED, 0.05).elapsed == 0.2


def test_the_next_stop_is_the_first_usable_entry_at_or_after_the_command():
    entries = (_entry(0.0), _entry(0.1, standable=False), _entry(0.2), _entry(0.3, False))
    table = StopTable("rabbit5", "test", 1e-3, entries)
    assert table.next_stop(SPEED, 0.0).elapsed == 0.0
    assert table.next_stop(SPEED, 0.05).elapsed == 0.2  # 0.1 is not shown standable
    assert table.next_stop(SPEED, 0.2).elapsed == 0.2
    assert table.next_stop(SPEED, 0.2001) is None  # never before the command; 0.3: no step
    assert table.next_stop(0.6, 0.0) is None and not table.has_gait(0.6)
    assert table.has_gait(SPEED + 1e-9) and table.speeds() == [SPEED]


def test_tabulated_times_are_whole_time_steps_within_the_step():
    times = orbit_times(0.53, 20, 1e-3)
    assert times.size == 20 and times[0] == 0.0 and times[-1] < 0.53
    np.testing.assert_allclose(times / 1e-3, np.round(times / 1e-3), atol=1e-9)
    assert np.all(np.diff(times) > 0.0)


def test_a_table_survives_its_file_and_a_foreign_file_is_refused(tmp_path):
    table = StopTable("rabbit5", "test", 1e-3, (_entry(0.0),))
    loaded = StopTable.load(table.save(tmp_path / "table.pkl"))
    assert loaded.fingerprint == "test" and loaded.next_stop(SPEED, 0.0).elapsed == 0.0
    (tmp_path / "other.pkl").write_bytes(b"not a table")
    with pytest.raises(SettingError, match="stop table"):
        StopTable.load(tmp_path / "other.pkl")


def test_the_command_line_refuses_a_stop_table_that_is_not_built(tmp_path, monkeypatch, capsys):
    from gaitstop.cli import main

    monkeypatch.setenv("GAITSTOP_LIBRARIES", str(tmp_path))
    assert main(["library", "info", "--walker", "rabbit5"]) == 0
    assert "none" in capsys.readouterr().out
    arguments = ["terminate", "--stop-table", "--out", str(tmp_path / "out")]
    assert main(arguments) == 2
    assert "gaitstop library build --walker rabbit5" in capsys.readouterr().err
