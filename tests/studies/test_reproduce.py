"""``gaitstop reproduce`` reruns every committed result with the command that made it."""

from __future__ import annotations

import re

import pytest

from gaitstop.errors import SettingError
from gaitstop.studies.reproduce import EXPERIMENTS, SCRIPTS, experiment_names, reproduce
from gaitstop.studies.results import (
    RESULTS_VARIABLE,
    results_directory,
    run_cases,
    study_command,
    study_parser,
    write_rows,
    write_study,
)

COMMITTED = SCRIPTS / "results"
COMMAND = re.compile(r"`python scripts/(\S+\.py)((?: [^`]+)?)`")


def test_every_committed_result_has_one_experiment():
    results = sorted(path.name for path in COMMITTED.glob("*.md"))
    assert sorted(experiment.result for experiment in EXPERIMENTS) == results


def test_each_experiment_runs_the_command_its_committed_result_names():
    for experiment in EXPERIMENTS:
        command = COMMAND.search((COMMITTED / experiment.result).read_text())
        assert command is not None, f"{experiment.result} names no command"
        script, arguments = command.group(1), command.group(2).split()
        assert (script, arguments) == (experiment.script, list(experiment.arguments))


def test_every_script_that_writes_results_is_an_experiment():
    writers = {
        path.name
        for path in SCRIPTS.glob("*.py")
        if "results_directory(" in path.read_text() or "write_study(" in path.read_text()
    }
    assert writers == {experiment.script for experiment in EXPERIMENTS}


def test_experiment_names_are_unique_and_each_needs_earlier_ones_for_what_it_reads():
    names = experiment_names()
    assert len(set(names)) == len(names)
    for experiment in EXPERIMENTS:
        assert all(names.index(need) < names.index(experiment.name) for need in experiment.needs)
    needs = {experiment.name: set(experiment.needs) for experiment in EXPERIMENTS}
    reads = {"sweep_rabbit", "sweep_acrobot", "sweep_chain4", "bench_stabilize", "bench_kd"}
    assert reads <= needs["mpc_goals"]
    assert {"sweep_rabbit", "oracle_strength_rabbit"} <= needs["basin_bounds_rabbit"]
    for robot in ("rabbit", "acrobot"):
        assert f"sweep_{robot}" in needs[f"oracle_strength_{robot}"]
        assert f"sweep_{robot}" in needs[f"estimator_{robot}"]
    assert "sweep_rabbit" in needs["library_rabbit"]


def test_every_results_file_a_script_reads_is_one_its_experiment_needs():
    """A script's ``RESULTS / "<name>.csv"`` (or ``f"<stem>_{robot}.csv"`` with the
    experiment's own robot) of another experiment is among that experiment's needs."""
    names = set(experiment_names())
    reading = re.compile(r'RESULTS / f?"([a-z_0-9]+?)(_\{[^}]+\})?\.(?:csv|json)"')
    checked = 0
    for experiment in EXPERIMENTS:
        text = (SCRIPTS / experiment.script).read_text()
        robots = {"rabbit", "acrobot", "chain4"} & {
            *experiment.arguments,
            *experiment.name.split("_"),
        }
        for stem, templated in reading.findall(text):
            read = {f"{stem}_{robot}" for robot in robots} if templated else {stem}
            for name in (read & names) - {experiment.name}:
                assert name in experiment.needs, (experiment.name, name)
                checked += 1
    assert checked >= 8


def test_an_unknown_experiment_is_a_setting_error(tmp_path):
    with pytest.raises(SettingError, match="fig9_9.*no experiment named so"):
        reproduce(tmp_path, only=["fig9_9"])


def test_results_go_where_the_variable_says(tmp_path, monkeypatch):
    monkeypatch.setenv(RESULTS_VARIABLE, str(tmp_path / "elsewhere"))
    assert results_directory(SCRIPTS / "lemma4_psi.py") == tmp_path / "elsewhere"
    assert (tmp_path / "elsewhere").is_dir()
    monkeypatch.delenv(RESULTS_VARIABLE)
    assert results_directory(SCRIPTS / "lemma4_psi.py") == COMMITTED


def test_a_studys_rows_are_written_as_a_table_read_back_as_written(tmp_path):
    import csv

    rows = [
        {"state": "0.25/1", "success": True, "wall_s": 1.5},
        {"state": "2/0", "success": False, "wall_s": 0.25},
    ]
    path = write_rows(tmp_path / "study.csv", rows)
    with open(path, newline="") as stream:
        back = list(csv.DictReader(stream))
    assert back == [{key: str(value) for key, value in row.items()} for row in rows]


def test_jobs_below_one_is_a_setting_error(tmp_path):
    with pytest.raises(SettingError, match="jobs"):
        reproduce(tmp_path, jobs=0)


@pytest.mark.parametrize("jobs", [1, 2])
def test_reproduce_runs_a_script_into_its_own_directory_and_goes_on_past_a_failure(
    tmp_path, monkeypatch, jobs
):
    """A real run: the script writes under the report's directory, not the committed one;
    an experiment that fails is marked in the report and named in the error, after the rest
    ran; one that needs it is marked failed without running."""
    from gaitstop.errors import GaitstopError
    from gaitstop.studies import reproduce as module

    broken = module.Experiment("A script that is not there", "no_such_script.py", (), "none.md")
    after = module.Experiment(
        "Reads the missing one", "no_such_script_either.py", (), "after.md", needs=("none",)
    )
    larc = next(e for e in EXPERIMENTS if e.name == "larc")  # a quick run of ~2 s
    monkeypatch.setattr(module, "EXPERIMENTS", (broken, after, larc))
    before = (COMMITTED / "larc.md").stat().st_mtime_ns
    with pytest.raises(GaitstopError, match="2 of 3 experiments failed.*no_such_script.py"):
        reproduce(tmp_path, quick=True, jobs=jobs)
    report = (tmp_path / "report.md").read_text()
    assert "## A script that is not there" in report and "Failed:" in report
    assert "Failed: `needs none, which failed`" in report
    assert (tmp_path / "larc.md").read_text() in report
    assert report.index("## A script that is not there") < report.index("## Thesis §3.5: LARC")
    assert (COMMITTED / "larc.md").stat().st_mtime_ns == before


def test_a_study_runs_its_cases_in_order_and_takes_the_shared_options():
    rows, wall = run_cases(abs, [-3, 2, -1, 0, -7], workers=2, chunksize=2)
    assert rows == [3, 2, 1, 0, 7] and wall >= 0.0
    arguments = study_parser("A study.\n\nMore.").parse_args(["--limit", "3"])
    assert (arguments.workers, arguments.limit) == (2, 3)
    assert study_command("/any/where/scripts/x_study.py", arguments) == (
        "python scripts/x_study.py --workers 2 --limit 3"
    )
    unlimited = study_parser("A study.").parse_args(["--workers", "1"])
    assert study_command("x_study.py", unlimited) == "python scripts/x_study.py --workers 1"


def test_a_study_writes_its_rows_and_its_report_naming_its_command(tmp_path, monkeypatch):
    monkeypatch.setenv(RESULTS_VARIABLE, str(tmp_path))
    arguments = study_parser("A study.").parse_args(["--workers", "1", "--limit", "2"])
    rows = [{"state": 0, "success": True}, {"state": 1, "success": False}]
    path = write_study("x_study.py", arguments, "x", rows, lambda command: f"Command: `{command}`")
    assert path == tmp_path / "x.md"
    assert "python scripts/x_study.py --workers 1 --limit 2" in path.read_text()
    assert (tmp_path / "x.csv").read_text().splitlines()[0] == "state,success"
    path.write_text(path.read_text() + "kept by hand\n")
    write_study("x_study.py", arguments, "x", rows, lambda command: "again")
    assert path.read_text().startswith("again") and "kept by hand" in path.read_text()
