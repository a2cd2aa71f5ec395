"""The examples run as a user would run them, and the notebook executes from top to bottom."""

import subprocess
import sys
from pathlib import Path

import nbclient
import nbformat
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(script: str, *arguments: str, cwd: Path) -> str:
    completed = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *arguments],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    return completed.stdout


def test_the_rabbit_example_recovers_and_writes_figures_and_animation(tmp_path):
    output = run("rabbit_recovery.py", "--duration", "4", cwd=tmp_path)
    assert "outcome: converged (success)" in output
    written = sorted(p.name for p in (tmp_path / "out" / "example_rabbit").iterdir())
    assert written == ["animation.html", "grf.png", "joints.png", "lyapunov.png", "torques.png"]


def test_the_own_urdf_example_reduces_the_robot_and_reports_each_push(tmp_path):
    output = run("your_own_urdf.py", "--duration", "2", "--pushes", "0.01,0.1", cwd=tmp_path)
    assert "kept joints (foot up): left_knee + right_knee, left_hip + right_hip" in output
    table = output.split("min cone margin (N)")[1].strip().splitlines()
    assert [line.split()[0] for line in table] == ["0.010", "0.100"]
    assert table[0].split()[1] == "converged"


def test_the_sweep_example_writes_a_table_and_its_rates(tmp_path):
    output = run(
        "small_sweep.py", "--states", "1", "--levels", "0.25", "--workers", "0", cwd=tmp_path
    )
    assert (tmp_path / "out" / "example_sweep" / "table.csv").is_file()
    assert "| mpc | 0.25 | 1 |" in output and "| switching | 0.25 | 1 |" in output


def test_the_pendulum_example_solves_the_thesis_problem_with_the_bound_kept(tmp_path):
    output = run("pendulum_ddp.py", "--horizon", "150", cwd=tmp_path)
    assert output.startswith("converged after")
    max_speed = float(output.split("max ω = ")[1].split(",")[0])
    assert 0.9 < max_speed < 1.0


@pytest.mark.slow  # a Jupyter kernel runs the whole notebook: ~45 s
def test_the_notebook_executes_and_shows_the_viewer_and_figures(tmp_path):
    notebook = nbformat.read(EXAMPLES / "gaitstop_tour.ipynb", as_version=4)
    client = nbclient.NotebookClient(
        notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": tmp_path}}
    )
    client.execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert any("gaitstopCommands" in page for page in html)
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 4
    assert (tmp_path / "out" / "notebook" / "sweep.csv").is_file()
