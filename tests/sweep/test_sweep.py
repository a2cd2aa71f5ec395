"""Sweeps: seeded states, Dask against serial, resumability, the report and the CLI."""

import numpy as np
import pytest

import gaitstop
from gaitstop.cli import main
from gaitstop.errors import SettingError
from gaitstop.oracle import STATUSES
from gaitstop.sweep import (
    SweepCase,
    post_impact_box,
    post_impact_state,
    read_table,
    run_case,
    run_sweep,
    runner,
    stratified_fractions,
    sweep_cases,
)
from gaitstop.sweep.report import write_report
from gaitstop.sweep.runner import VOLATILE_COLUMNS
from gaitstop.sweep.states import SLICE_SIDE

DURATION = 0.3


def _stable(rows):
    return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in rows]


def test_post_impact_states_are_seeded_per_index_and_lie_in_the_box(models):
    rabbit = models["rabbit"]
    box = post_impact_box(rabbit)
    states = np.array([post_impact_state(rabbit, 0.5, i) for i in range(20)])
    np.testing.assert_array_equal(states[7], post_impact_state(rabbit, 0.5, 7))
    assert not np.array_equal(states[7], post_impact_state(rabbit, 0.5, 7, seed=1))
    assert np.all(states[:, :3] >= box.lower) and np.all(states[:, :3] <= box.upper)
    np.testing.assert_allclose(np.abs(states[:, 3:]), 0.5)
    assert len({tuple(np.sign(s[3:])) for s in states}) > 3
    corner = post_impact_state(rabbit, 1.0, 0, family="slice")
    np.testing.assert_allclose(corner[3:], [-1.0, -1.0, 0.0])
    np.testing.assert_allclose(corner[:3], box.centre)
    with pytest.raises(SettingError, match="index"):
        post_impact_state(rabbit, 1.0, SLICE_SIDE**2, family="slice")
    with pytest.raises(SettingError, match="level"):
        post_impact_state(rabbit, 0.0, 0)
    chain = post_impact_state(models["chain4"], 0.5, 0)
    assert chain.shape == (8,)


@pytest.mark.parametrize("controller", ["balancing", "switching"])
def test_a_case_is_a_pure_function_of_its_fields(controller):
    """The worker's controller is reused across cases: a case run after another gives
    the row it gives first."""
    case = SweepCase("acrobot", controller, 0.5, 1)
    first = run_case(case, DURATION)
    run_case(SweepCase("acrobot", controller, 1.0, 0), DURATION)
    second = run_case(case, DURATION)
    assert _stable([first]) == _stable([second])
    assert first["feasibility"] == "feasible" and first["outcome"] in ("timeout", "fell")
    with pytest.raises(SettingError, match="perturbation"):
        SweepCase("acrobot", "balancing", 0.5, 1, perturbation="gravity-0")


def test_an_infeasible_start_is_counted_apart():
    row = run_case(SweepCase("rabbit", "switching", 25.0, 0), DURATION)
    assert row["outcome"] == "infeasible"
    assert row["feasibility"] in ("blocked", "outside the cone")


def test_dask_with_two_workers_gives_the_serial_table(tmp_path):
    from distributed import LocalCluster

    cases = sweep_cases("acrobot", ["balancing", "switching"], [0.5], 2)
    cases += sweep_cases("acrobot", ["balancing"], [0.5], 1, perturbations=["mass-10"])
    options = {"duration": DURATION, "progress": False}
    serial = run_sweep(cases, tmp_path / "serial.csv", serial=True, **options)
    parallel = run_sweep(cases, tmp_path / "dask.csv", workers=2, **options)
    assert _stable(serial) == _stable(parallel)
    assert sorted(r["key"] for r in read_table(tmp_path / "dask.csv")) == sorted(
        c.key for c in cases
    )
    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address="127.0.0.1:0"
    ) as cluster:
        external = run_sweep(
            cases, tmp_path / "external.csv", scheduler=cluster.scheduler_address, **options
        )
    assert _stable(external) == _stable(serial)


def _listening(process) -> set[tuple[str, int]]:
    return {
        (c.laddr.ip, c.laddr.port)
        for p in (process, *process.children(recursive=True))
        for c in p.net_connections("inet")
        if c.status == "LISTEN"
    }


def test_the_sweeps_cluster_and_its_dashboard_listen_on_loopback_only():
    import psutil

    this = psutil.Process()
    before = _listening(this)
    client, cluster = runner._client(None, 1)
    try:
        opened = _listening(this) - before
        assert opened and {ip for ip, _ in opened} == {"127.0.0.1"}
        assert client.dashboard_link.startswith("http://127.0.0.1:")
    finally:
        client.close()
        cluster.close()


def test_a_rerun_skips_finished_cases_and_retries_errors(tmp_path, monkeypatch):
    table = tmp_path / "table.csv"
    cases = sweep_cases("acrobot", ["balancing"], [0.5], 3)
    run_sweep(cases[:2], table, serial=True, duration=DURATION, progress=False)
    calls = []
    real = runner.run_case

    def counting(case, duration):
        calls.append(case.key)
        return real(case, duration)

    monkeypatch.setattr(runner, "run_case", counting)
    rows = run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    assert calls == [cases[2].key]
    assert [r["key"] for r in rows] == [c.key for c in cases]
    broken = dict(rows[0], outcome="error", note="RuntimeError: x")
    with open(table, "a") as stream:
        stream.write(",".join(str(broken[c]) for c in runner.COLUMNS) + "\n")
    calls.clear()
    run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    assert calls == []  # the finished row of the same key wins over the later error
    lines = table.read_text().splitlines()
    assert len(lines) == 1 + len(cases) + 1


def test_a_case_that_errs_again_is_retried_but_not_written_twice(tmp_path, monkeypatch):
    table = tmp_path / "table.csv"
    cases = sweep_cases("acrobot", ["balancing"], [0.5], 2)
    real = runner.run_case

    def failing_first(case, duration):
        row = real(case, duration)
        return dict(row, outcome="error", note="RuntimeError: x") if case == cases[0] else row

    monkeypatch.setattr(runner, "run_case", failing_first)
    for _ in range(3):
        rows = run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    assert [r["outcome"] for r in rows][0] == "error"
    keys = [r["key"] for r in runner.read_table(table)]
    assert sorted(keys) == sorted(c.key for c in cases)  # one row per case after 3 runs
    monkeypatch.setattr(runner, "run_case", real)
    rows = run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    assert rows[0]["outcome"] != "error"  # fixed: its finished row is added and wins
    assert len(runner.read_table(table)) == len(cases) + 1


def test_a_sweep_runs_the_default_controller_beside_the_others_unless_told():
    from gaitstop.cli import build_parser
    from gaitstop.sweep.stages import CONTROLLERS

    arguments = build_parser().parse_args(["sweep", "--robot", "acrobot"])
    assert arguments.controllers.split(",") == list(CONTROLLERS)
    assert CONTROLLERS[0] == gaitstop.default_controller(gaitstop.load_biped("acrobot"))
    assert {"mpc", "switching"} <= set(CONTROLLERS)


def test_report_and_cli(tmp_path):
    code = main(
        [
            "sweep",
            "--robot",
            "acrobot",
            "--levels",
            "0.5",
            "--states",
            "1",
            "--duration",
            str(DURATION),
            "--serial",
            "--no-progress",
            "--out",
            str(tmp_path),
            "--name",
            "tiny",
            "--perturbations",
            "nominal,delay-1",
            "--controllers",
            "mpc,balancing,switching",
            "--oracle",
        ]
    )
    assert code == 0
    report = (tmp_path / "tiny.md").read_text()
    assert "| balancing | 0.5 | 1 |" in report and "| mpc | 0.5 | 1 |" in report
    assert "delay-1" in report and "kept" in report
    assert (tmp_path / "figures" / "tiny_rates.png").stat().st_size > 1000
    rows = read_table(tmp_path / "tiny.csv")
    assert len(rows) == 8  # 3 controllers x 1 state x 2 perturbations, and two verdicts
    assert "| 0.5 | 1 |" in report.split("Recoverability oracle")[1]
    assert "| 0.5 | 1 |" in report.split("The oracle's two transcriptions")[1]
    write_report(rows, tmp_path / "again.md", title="again", preamble=[])
    assert "Robustness" in (tmp_path / "again.md").read_text()
    assert main(["sweep", "--robot", "acrobot", "--states", "0", "--serial"]) == 2


def test_a_push_family_sweep_runs_both_ways_and_has_its_own_table(tmp_path):
    arguments = ["sweep", "--robot", "acrobot", "--family", "push", "--levels", "0.1,0.2"]
    arguments += ["--states", "2", "--controllers", "balancing", "--initial-torques", "hold"]
    arguments += ["--duration", str(DURATION), "--serial", "--no-progress"]
    assert main([*arguments, "--out", str(tmp_path), "--name", "pushes"]) == 0
    rows = read_table(tmp_path / "pushes.csv")
    assert sorted((r["level"], r["index"]) for r in rows) == [
        ("0.1", "0"),
        ("0.1", "1"),
        ("0.2", "0"),
        ("0.2", "1"),
    ]
    report = (tmp_path / "pushes.md").read_text()
    section = report.split("## Push family: forward and backward, actuators hold")[1]
    assert "push (m/s per m)" in section and "| balancing | 0.2 | 2 |" in section
    assert main([*arguments[:-4], "--states", "3", "--serial", "--out", str(tmp_path)]) == 2


def test_mujoco_and_oracle_cases_fill_their_columns():
    mujoco = run_case(SweepCase("acrobot", "balancing", 0.25, 0, plant="mujoco"), DURATION)
    assert mujoco["outcome"] in ("timeout", "fell") and mujoco["max_slip_mm"] != ""
    pinned = run_case(SweepCase("acrobot", "balancing", 0.25, 0), DURATION)
    assert float(pinned["max_slip_mm"]) == 0.0
    for oracle in runner.ORACLES:
        verdict = run_case(SweepCase("acrobot", oracle, 0.25, 0), DURATION)
        assert verdict["outcome"] in STATUSES
        assert (verdict["outcome"] == "recoverable") == verdict["success"]
        assert verdict["note"] and float(verdict["wall_s"]) > 0.0


def test_a_start_outside_the_plants_own_cone_is_infeasible(models, monkeypatch):
    from gaitstop.model.perturbation import Perturbation
    from gaitstop.sweep import cases

    rabbit = models["rabbit"]
    ratios = [
        abs(np.divide(*rabbit.grf(post_impact_state(rabbit, 0.5, i), np.zeros(2))))
        for i in range(20)
    ]
    index = int(np.argmax(ratios))
    mu = 0.5 * (ratios[index] + 0.1)
    assert ratios[index] > mu + 0.01
    monkeypatch.setitem(
        cases.PERTURBATIONS, "slippery", (Perturbation(friction_coefficient=mu), 0.0)
    )
    nominal = run_case(SweepCase("rabbit", "balancing", 0.5, index), DURATION)
    slippery = run_case(
        SweepCase("rabbit", "balancing", 0.5, index, perturbation="slippery"), DURATION
    )
    assert nominal["feasibility"] == "feasible"
    assert slippery["feasibility"] == "outside the cone" and slippery["outcome"] == "infeasible"


def test_standard_push_moves_the_centre_of_mass_at_the_asked_speed_per_metre():
    from gaitstop.model.example_robots import load_example_robot
    from gaitstop.model.loader import load_biped
    from gaitstop.sweep.states import post_impact_state, standard_push

    for biped in (load_biped("rabbit"), load_example_robot("solo12")):
        n = biped.n_links
        x0 = standard_push(biped, 0.1)
        np.testing.assert_array_equal(x0[: 2 * n - 1], biped.equilibrium[: 2 * n - 1])
        com_velocity = biped.com_jacobian(x0[:n]) @ x0[n:]
        height = biped.com(x0[:n])[1]
        assert com_velocity[0] == pytest.approx(0.1 * height)
        np.testing.assert_array_equal(post_impact_state(biped, 0.1, 0, family="push"), x0)
        backward = post_impact_state(biped, 0.1, 1, family="push")
        assert (biped.com_jacobian(backward[:n]) @ backward[n:])[0] == pytest.approx(-0.1 * height)
    with pytest.raises(SettingError, match="two states"):
        post_impact_state(biped, 0.1, 2, family="push")
    with pytest.raises(SettingError, match="2 states"):
        SweepCase("rabbit", "mpc", 0.1, 2, "push")


def test_library_states_are_other_draws_than_the_sweeps_and_the_pushes(models):
    from gaitstop.sweep.states import LIBRARY_PUSHES, library_states, standard_push

    rabbit = models["rabbit"]
    states = library_states(rabbit, [0.5, 1.0], 3)
    assert len(states) == 2 * 3 + len(LIBRARY_PUSHES)
    sweep = [post_impact_state(rabbit, level, index) for level in (0.5, 1.0) for index in range(3)]
    assert not any(np.allclose(a, b) for a in states for b in sweep)
    np.testing.assert_array_equal(states[-1], standard_push(rabbit, LIBRARY_PUSHES[-1]))
    with pytest.raises(SettingError, match="states"):
        library_states(rabbit, [0.5], -1)


def test_a_noisy_case_gives_the_mpc_its_estimator_and_the_others_the_measurement():
    from gaitstop.sweep.runner import _controller

    noisy = _controller("acrobot", "mpc", 1e-2)
    assert noisy.estimator is not None and noisy.settings.measurement_noise == 1e-2
    assert _controller("acrobot", "mpc").estimator is None
    assert _controller("acrobot", "mpc", 1e-2) is noisy
    assert _controller("acrobot", "switching", 1e-2) is _controller("acrobot", "switching")


def test_a_second_sweep_into_a_table_another_is_writing_is_refused(tmp_path):
    table = tmp_path / "table.csv"
    cases = sweep_cases("acrobot", ["balancing"], [0.5], 1)
    stream, *_ = runner._open_table(table)  # a sweep holding the table
    try:
        with pytest.raises(SettingError, match="another sweep is writing it"):
            run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    finally:
        stream.close()
    rows = run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    assert len(rows) == 1 and table.read_text().count("key,robot") == 1


def test_a_partial_last_row_is_dropped_before_the_resume_appends(tmp_path):
    table = tmp_path / "table.csv"
    cases = sweep_cases("acrobot", ["balancing"], [0.5], 2)
    run_sweep(cases[:1], table, serial=True, duration=DURATION, progress=False)
    whole = table.read_text()
    table.write_text(whole + whole.splitlines()[-1][:25])  # a disk that filled mid-row
    assert len(read_table(table)) == 1  # a reader skips the fragment
    with pytest.warns(UserWarning, match="partial last row"):
        rows = run_sweep(cases, table, serial=True, duration=DURATION, progress=False)
    written = read_table(table)
    assert [r["key"] for r in written] == [c.key for c in cases] == [r["key"] for r in rows]
    assert table.read_text().startswith(whole)


def test_a_foreign_csv_is_not_taken_for_a_sweep_table(tmp_path):
    table = tmp_path / "mine.csv"
    table.write_text("name,value\nx,1\n")
    with pytest.raises(SettingError, match="not a gaitstop sweep table"):
        run_sweep(sweep_cases("acrobot", ["balancing"], [0.5], 1), table, serial=True)
    assert table.read_text() == "name,value\nx,1\n"


def test_stratified_fractions_put_one_seeded_fraction_in_each_part():
    fractions = stratified_fractions(20, seed=1)
    np.testing.assert_array_equal(np.floor(20 * fractions), np.arange(20))
    np.testing.assert_array_equal(fractions, stratified_fractions(20, seed=1))
    assert not np.array_equal(fractions, stratified_fractions(20, seed=2))
