"""One late stop command, many checks: the extra step, the MPC standing, what the run shows.

One ``terminate`` run, the README's example (a stopping NLP rejected, one
extra step, the standing plan, the MPC to standstill), is shared by every
test of the file: each assertion on it once cost its own 30-50 s run.
"""

import json

import meshcat
import numpy as np
import pytest
import umsgpack

import gaitstop
from gaitstop.termination.report import write_termination_report
from gaitstop.viz.recording import RecordingWindow
from gaitstop.viz.skeleton import standing_skeleton
from gaitstop.viz.termination_scene import TerminationScene
from gaitstop.viz.termination_track import termination_track
from helpers import WALK_STOP_STAND, readme_python_blocks, run_readme_blocks


@pytest.fixture(scope="module")
def stopped():
    """The README's walk → stop → stand example, run as written: RABBIT at 0.5 m/s told to
    stop in the middle of its second step, the MPC standing.

    Too late to stop in that step: the stopping NLP from there is rejected and
    the robot takes one more step.
    """
    (block,) = [b for b in readme_python_blocks() if WALK_STOP_STAND in b]
    return run_readme_blocks([block], {"gaitstop": gaitstop})["stopped"]


def test_a_late_stop_takes_one_more_step(stopped):
    kinds = [kind for _, kind, _ in stopped.events]
    assert kinds == [
        "impact",
        "stop command",
        "extra step",
        "impact",
        "standing plan",
        "touchdown",
        "hand-over",
    ]
    assert stopped.extra_steps == 1 and len(stopped.rejected_plans) == 1
    # the stopping step starts from the next step's start
    last_walking_impact = stopped.impacts[-2][0]
    assert stopped.phase[stopped.time > last_walking_impact][0] == "stop step"
    assert stopped.phase[stopped.time < last_walking_impact][-1] == "walk"


def test_the_run_ends_upright_with_the_mpc_standing(stopped):
    """Walk, stop and stand, every instant inside the cone and no joint through the floor.

    The MPC starts from the standing plan made at the stop command from the
    predicted hand-over; without it, from this hand-over state the MPC
    folded the chain through the floor (scripts/results/terminate.md).
    """
    assert stopped.standing_plan.recoverable
    np.testing.assert_allclose(stopped.plan.standing_state, stopped.handover_state, atol=1e-4)
    assert stopped.success and stopped.outcome == "upright", stopped.outcome
    assert np.min(stopped.cone_margin) > 0.0 and stopped.impacts_admissible
    lowest = min(stopped.biped.joint_heights(x[:3])[1:].min() for x in stopped.standing.x)
    assert lowest > 0.0
    assert stopped.time_to_standstill > stopped.touchdown_time - stopped.stop_command_time


def test_both_legs_and_the_torso_are_where_the_standing_model_puts_them_at_the_hand_over(stopped):
    track = termination_track(stopped)
    last_walking = int(np.flatnonzero(track.walking)[-1])
    handover = standing_skeleton(
        stopped.biped, stopped.handover_state[None], float(stopped.stance_foot_x[-1])
    )
    skeleton = track.skeleton
    for leg in (skeleton.first_leg, skeleton.second_leg):
        np.testing.assert_allclose(leg[last_walking], handover.first_leg[0], atol=1e-6)
    np.testing.assert_allclose(skeleton.torso[last_walking], handover.torso[0], atol=1e-6)
    segment = np.linalg.norm(np.diff(skeleton.first_leg, axis=1), axis=2)
    assert np.ptp(segment, axis=0).max() < 1e-9  # rigid links in every phase


def test_the_track_runs_on_one_clock_through_walk_stop_and_stand(stopped):
    track = termination_track(stopped)
    assert np.all(np.diff(track.time) >= 0.0)
    modes = list(dict.fromkeys(track.mode))
    assert modes[:2] == ["walk", "stop step"] and len(modes) >= 3
    assert track.impact_times.size == len(stopped.impacts)
    assert track.time[-1] == pytest.approx(stopped.touchdown_time + stopped.standing.t[-1])


def test_the_report_writes_summary_series_figures_and_the_page(stopped, tmp_path):
    paths = write_termination_report(stopped, tmp_path)
    names = {path.relative_to(tmp_path).as_posix() for path in paths}
    assert {
        "summary.json",
        "time_series.csv",
        "termination_joints.png",
        "termination_grf.png",
        "phase_portrait.png",
        "standing/grf.png",
        "animation.html",
    } <= names
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] == stopped.success and summary["outcome"] == stopped.outcome
    page = (tmp_path / "animation.html").read_text()
    timeline = json.loads(page.split("var gaitstopTimeline = ")[1].split(";\n")[0])
    assert len(timeline["ticks"]) == len(stopped.impacts)
    assert "walk" in timeline["mode"] and "stop step" in timeline["mode"]


def test_the_scene_draws_two_legs_that_swap_stance_at_every_impact(stopped):
    window = RecordingWindow()
    track = termination_track(stopped)
    TerminationScene(meshcat.Visualizer(window=window), track, stopped.walker.friction_cone, 1.0)
    commands = [umsgpack.unpackb(command) for command in window.commands]
    drawn = {c["path"] for c in commands if c["type"] == "set_object"}
    k = stopped.walker.chain.joints_per_leg
    for leg in ("first_leg", "second_leg"):
        assert {f"/meshcat/gaitstop/robot/{leg}/segment{j}" for j in range(k)} <= drawn
    walking = track.walking
    first_foot = track.skeleton.first_leg[walking, 0]
    second_foot = track.skeleton.second_leg[walking, 0]
    stance_foot = np.where(stopped.stance_is_first_leg[:, None], first_foot, second_foot)
    np.testing.assert_allclose(stance_foot[:, 0], stopped.stance_foot_x, atol=1e-9)
    np.testing.assert_allclose(stance_foot[:, 1], 0.0, atol=1e-9)
    assert np.count_nonzero(np.diff(stopped.stance_is_first_leg.astype(int))) >= 1


def test_bad_terminate_requests_on_the_command_line_are_one_line_and_exit_2(capsys, tmp_path):
    from gaitstop.cli import main

    assert main(["terminate", "--speed", "1.5", "--out", str(tmp_path)]) == 2
    assert "[0.3, 0.9]" in capsys.readouterr().err
    assert main(["terminate", "--stop-at", "-1", "--out", str(tmp_path)]) == 2
    assert "stop" in capsys.readouterr().err
    assert main(["terminate", "--robot", "urdf/acrobot.urdf", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_printing_a_result_is_a_line_not_its_arrays(stopped):
    for result in (stopped, stopped.standing, stopped.standing_plan, stopped.standing_plan.plan):
        text = repr(result)
        assert len(text) < 300 and "\n" not in text and "array" not in text, text
    assert "upright" in repr(stopped) and "converged" in repr(stopped.standing)
