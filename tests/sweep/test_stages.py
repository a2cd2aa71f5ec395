"""The staged sweep protocol: each stage picks its cases from what the earlier stages found."""

from __future__ import annotations

import numpy as np
import pytest

from gaitstop.errors import SettingError
from gaitstop.sweep import ORACLE, PERTURBATIONS, runner
from gaitstop.sweep.cases import ORACLE_SHOOTING, ORACLES
from gaitstop.sweep.stages import (
    STAGES,
    SweepProtocol,
    finished_rows,
    oracle_plan_states,
    run_stages,
    stage_cases,
    wall_lines,
)

PROTOCOL = SweepProtocol(
    "acrobot", states=4, robust_states=2, levels=(0.25, 0.5, 1.0), torque_states=1
)
RECOVERABLE = {(0.25, 1), (0.25, 3), (0.5, 0), (1.0, 2)}
"""(level, index) pairs the fake collocation oracle finds a plan for."""
SHOOTING_FINDS = {(0.25, 0), (0.25, 1), (1.0, 2)}
"""(level, index) pairs the fake shooting oracle finds a plan for: (0.25, 0) only it."""


def _fake_row(case, duration):
    """A row as run_case writes it: the oracle recovers RECOVERABLE, K_B succeeds on index 0."""
    row = dict.fromkeys(runner.COLUMNS, "")
    row.update(key=case.key, **{name: getattr(case, name) for name in runner.CASE_COLUMNS})
    if case.controller in ORACLES:
        found = RECOVERABLE if case.controller == ORACLE else SHOOTING_FINDS
        success = (case.level, case.index) in found
    else:
        success = case.index == 0 and case.plant == "pinned"
    row.update(outcome="converged" if success else "fell", success=success, wall_s=1.0)
    return row


@pytest.fixture
def fake_runs(monkeypatch):
    monkeypatch.setattr(runner, "run_case", _fake_row)


def test_robustness_perturbs_only_oracle_recoverable_states_of_the_two_lowest_levels(
    tmp_path, fake_runs
):
    table = tmp_path / "sweep.csv"
    rows = run_stages(PROTOCOL, table, ("nominal", "oracle", "robustness"), serial=True)
    robust = [r for r in rows if r["perturbation"] != "nominal"]
    states = {(float(r["level"]), int(r["index"])) for r in robust}
    assert states == {(0.25, 1), (0.25, 3), (0.5, 0)}  # the collocation's: they stay put
    asked = {(r["controller"], float(r["level"]), int(r["index"])) for r in rows}
    for level in PROTOCOL.levels:
        for index in range(PROTOCOL.states):
            assert {(oracle, level, index) for oracle in ORACLES} <= asked
    assert {r["perturbation"] for r in robust} == set(PERTURBATIONS) - {"nominal"}
    per_state = len(PROTOCOL.controllers) * (len(PERTURBATIONS) - 1)
    assert len(robust) == per_state * len(states)


def test_mujoco_reruns_every_nominal_pinned_success_and_nothing_else(tmp_path, fake_runs):
    table = tmp_path / "sweep.csv"
    rows = run_stages(PROTOCOL, table, ("nominal", "oracle", "mujoco"), serial=True)
    on_mujoco = [r for r in rows if r["plant"] == "mujoco"]
    successes = [
        r
        for r in rows
        if r["success"] == "True" and r["controller"] not in ORACLES and r["plant"] == "pinned"
    ]
    assert sorted((r["controller"], r["level"], r["index"]) for r in on_mujoco) == sorted(
        (r["controller"], r["level"], r["index"]) for r in successes
    )
    assert len(on_mujoco) == len(PROTOCOL.controllers) * len(PROTOCOL.levels)


def test_a_rerun_runs_nothing_new_and_the_walls_count_each_run_once(tmp_path, fake_runs):
    table = tmp_path / "sweep.csv"
    first = run_stages(PROTOCOL, table, STAGES, serial=True)
    lines = wall_lines(table)
    again = run_stages(PROTOCOL, table, STAGES, serial=True)
    assert len(again) == len(first) == len(finished_rows(table))
    assert wall_lines(table) == lines
    assert lines[-1].startswith(f"- the table's {len(first)} cases took {len(first)} s")


def test_a_stage_that_is_not_there_is_a_setting_error(tmp_path):
    with pytest.raises(SettingError, match="stages"):
        run_stages(PROTOCOL, tmp_path / "sweep.csv", ("nominal", "warmup"))
    with pytest.raises(SettingError, match="stage"):
        stage_cases(PROTOCOL, "warmup", [])
    with pytest.raises(SettingError, match="states"):
        SweepProtocol("acrobot", states=0)


def test_the_oracle_table_says_unknown_unless_the_start_proves_it():
    """No plan is "unknown"; only a start with no admissible torque is "unrecoverable";
    the witnessed recoverable states are the plans and the controllers' recoveries."""
    from gaitstop.oracle.collocation import BLOCKED
    from gaitstop.sweep.report import oracle_table

    def row(controller, index, success, note=""):
        values = dict.fromkeys(runner.COLUMNS, "")
        values.update(
            controller=controller, level="0.5", index=str(index), success=str(success), note=note
        )
        values.update(family="box", perturbation="nominal", plant="pinned", initial_torque="zero")
        return values

    rows = [
        row(ORACLE, 0, True, "found"),
        row(ORACLE, 1, False, "no plan found in 3 starts (iteration limit, …)"),
        row(ORACLE, 2, False, BLOCKED),
        row(ORACLE, 3, False, "no plan found in 3 starts (tracking fell (slip), …)"),
        row("mpc", 0, True),
        row("mpc", 1, True),  # the oracle missed a recoverable state
        row("mpc", 3, False),
    ]
    header, _, line = oracle_table(rows)
    columns = [cell.strip() for cell in header.split("|")[1:-1]]
    values = dict(zip(columns, (cell.strip() for cell in line.split("|")[1:-1]), strict=True))
    assert values["states asked"] == "4" and values["oracle: plan found"] == "1"
    assert values["unknown (no plan)"] == "2"
    assert values["unrecoverable (proved at t = 0)"] == "1"
    assert values["recovered, oracle found none"] == "1"
    assert values["witnessed recoverable"] == "2"


def _report_row(controller, index, success, note="", level="0.5"):
    values = dict.fromkeys(runner.COLUMNS, "")
    values.update(
        controller=controller, level=level, index=str(index), success=str(success), note=note
    )
    values.update(family="box", perturbation="nominal", plant="pinned", initial_torque="zero")
    values.update(feasibility="feasible")
    return values


def test_a_plan_from_either_transcription_makes_a_state_recoverable():
    """The oracle's verdict is both transcriptions': the denominators count a state the
    shooting oracle found a plan for though the collocation did not, once."""
    from gaitstop.sweep.report import findings, level_table, oracle_table

    iteration_limit = "no plan found in 3 starts (iteration limit, iteration limit)"
    rows = [
        _report_row(ORACLE, 0, True, "found"),
        _report_row(ORACLE, 1, False, iteration_limit),
        _report_row(ORACLE, 2, False, iteration_limit),
        _report_row(ORACLE_SHOOTING, 0, True, "found"),
        _report_row(ORACLE_SHOOTING, 1, True, "found"),
        _report_row(ORACLE_SHOOTING, 2, False, "no plan found in 1 start (infeasible)"),
        *(_report_row("mpc", index, index == 1) for index in range(3)),
    ]
    header, _, line = oracle_table(rows)
    columns = [cell.strip() for cell in header.split("|")[1:-1]]
    values = dict(zip(columns, (cell.strip() for cell in line.split("|")[1:-1]), strict=True))
    assert values["states asked"] == "3" and values["oracle: plan found"] == "2"
    assert values["unknown (no plan)"] == "1"
    mpc, oracle = findings(rows)
    assert "1/2 (50%) of the oracle-recoverable" in mpc
    assert oracle.startswith("- oracle: a plan for 2 of 3 states (collocation 1; shooting 2)")
    (mpc_line,) = level_table(rows)[2:]
    assert "| 2/3 (67%) | 1/2 (50%) |" in mpc_line
    assert oracle_plan_states(rows) == [(0.5, 0), (0.5, 1)]


def test_the_transcriptions_are_compared_state_by_state():
    from gaitstop.sweep.report import transcription_table

    infeasible = "no plan found in 2 starts (infeasible, infeasible)"
    rows = [
        _report_row(ORACLE, 0, True, "found"),
        _report_row(ORACLE_SHOOTING, 0, True, "found"),
        _report_row(ORACLE, 1, True, "found"),
        _report_row(ORACLE_SHOOTING, 1, False, infeasible),
        _report_row(ORACLE, 2, False, "no plan found in 3 starts (iteration limit)"),
        _report_row(ORACLE_SHOOTING, 2, True, "found"),
        _report_row(ORACLE, 3, False, "no plan found in 3 starts (iteration limit)"),
        _report_row(ORACLE_SHOOTING, 3, False, infeasible),
        _report_row(ORACLE, 4, False, "no plan found in 3 starts (iteration limit)"),
        _report_row(ORACLE_SHOOTING, 4, False, f"{infeasible[:-1]}, iteration limit)"),
        _report_row(ORACLE, 5, True, "found"),  # asked of one transcription only
    ]
    header, _, line = transcription_table(rows)
    columns = [cell.strip() for cell in header.split("|")[1:-1]]
    values = dict(zip(columns, (cell.strip() for cell in line.split("|")[1:-1]), strict=True))
    assert values == {
        "level (rad/s)": "0.5",
        "asked both": "5",
        "both found a plan": "1",
        "collocation only": "1",
        "shooting only": "1",
        "neither": "2",
        "neither: shooting locally infeasible at every start": "1",
    }
    assert transcription_table(rows[:1]) == ["(no state asked of both transcriptions)"]


def test_the_findings_rate_each_controller_on_the_witnessed_recoverable_states_too():
    """A state another controller recovered is recoverable whatever the oracle says: it
    joins the denominator of every controller's witnessed rate."""
    from gaitstop.sweep.report import findings

    def row(controller, index, success):
        values = dict.fromkeys(runner.COLUMNS, "")
        values.update(controller=controller, level="0.5", index=str(index), success=str(success))
        values.update(family="box", perturbation="nominal", plant="pinned", initial_torque="zero")
        values.update(feasibility="feasible")
        return values

    rows = [row(ORACLE, 0, True), row(ORACLE, 1, False), row(ORACLE, 2, False)]
    rows += [row("mpc", 0, True), row("mpc", 1, False), row("mpc", 2, False)]
    rows += [row("switching", 0, False), row("switching", 1, True), row("switching", 2, False)]
    mpc, switching = (line for line in findings(rows) if not line.startswith("- oracle"))
    assert "1/1 (100%) of the oracle-recoverable" in mpc
    assert "1/2 (50%) of the witnessed recoverable" in mpc
    assert "0/1 (0%) of the oracle-recoverable" in switching
    assert "1/2 (50%) of the witnessed recoverable" in switching


def test_a_nudged_state_is_its_box_state_moved_by_the_nudge(models):
    from gaitstop.sweep.states import NUDGE, post_impact_state

    rabbit = models["rabbit"]
    for level, index in ((0.25, 0), (1.0, 7), (2.0, 59)):
        box = post_impact_state(rabbit, level, index)
        nudged = post_impact_state(rabbit, level, index, family="nudged")
        assert np.linalg.norm(nudged - box) == pytest.approx(NUDGE, rel=1e-9)
        np.testing.assert_array_equal(post_impact_state(rabbit, level, index), box)


def test_the_knife_edge_stage_pairs_each_state_nudged_and_on_mujoco():
    protocol = SweepProtocol("acrobot", states=4, levels=(0.5, 1.0), knife_states=2)
    cases = stage_cases(protocol, "knife-edge", [])
    nudged = [c for c in cases if c.family == "nudged"]
    on_mujoco = [c for c in cases if c.plant == "mujoco"]
    assert len(nudged) == len(on_mujoco) == 2 * 2 * len(protocol.controllers)
    assert {(c.level, c.index) for c in nudged} == {(v, i) for v in (0.5, 1.0) for i in (0, 1)}
    assert all(c.plant == "pinned" for c in nudged) and all(c.family == "box" for c in on_mujoco)


def test_the_knife_edge_table_counts_the_pairs_that_flip():
    from gaitstop.sweep.report import knife_edge_table

    def row(index, family, plant, success):
        values = dict.fromkeys(runner.COLUMNS, "")
        values.update(controller="mpc", level="0.5", index=str(index), success=str(success))
        values.update(family=family, plant=plant, perturbation="nominal", initial_torque="zero")
        values.update(feasibility="feasible")
        return values

    rows = [
        row(0, "box", "pinned", True),
        row(0, "nudged", "pinned", False),  # flips under the nudge
        row(0, "box", "mujoco", True),
        row(1, "box", "pinned", False),
        row(1, "nudged", "pinned", False),
        row(1, "box", "mujoco", True),  # succeeds on MuJoCo only
        row(2, "box", "pinned", True),
        row(2, "nudged", "pinned", True),
        row(2, "box", "mujoco", False),  # succeeds pinned only
    ]
    header, _, line = knife_edge_table(rows)
    cells = [cell.strip() for cell in line.split("|")[1:-1]]
    assert cells == ["mpc", "3", "1/3 (33%)", "3", "2/3 (67%) (1 / 1)"]


def test_the_mujoco_table_counts_only_the_pinned_successes():
    """The knife-edge stage runs pinned failures on MuJoCo too; they are not the held rate."""
    from gaitstop.sweep.report import pinned_successes_on_mujoco

    def row(index, plant, success):
        values = dict.fromkeys(runner.COLUMNS, "")
        values.update(controller="mpc", level="0.5", index=str(index), success=str(success))
        values.update(family="box", plant=plant, perturbation="nominal", initial_torque="zero")
        values.update(feasibility="feasible")
        return values

    rows = [row(0, "pinned", True), row(0, "mujoco", False), row(1, "pinned", False)]
    rows.append(row(1, "mujoco", True))
    assert [r["index"] for r in pinned_successes_on_mujoco(rows)] == ["0"]


def test_the_basin_is_every_nominal_state_an_oracle_found_a_plan_for():
    rows = []
    for level, index in [(0.25, 1), (0.25, 0), (1.0, 2), (0.5, 3)]:
        planned = (level, index) in RECOVERABLE
        for family, perturbation in (("box", "nominal"), ("slice", "nominal"), ("box", "mass-5")):
            rows.append(
                {
                    "controller": ORACLE,
                    "level": str(level),
                    "index": str(index),
                    "family": family,
                    "perturbation": perturbation,
                    "initial_torque": "zero",
                    "success": str(planned),
                }
            )
        rows.append({**rows[-3], "controller": "mpc", "success": "True"})
    assert oracle_plan_states(rows) == [(0.25, 1), (1.0, 2)]
    rows.append({**rows[-1], "controller": ORACLE_SHOOTING, "index": "3", "level": "0.5"})
    assert oracle_plan_states(rows) == [(0.25, 1), (0.5, 3), (1.0, 2)]
