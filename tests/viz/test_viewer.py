"""The meshcat scene, its offline page and video export: framing, cone, timeline, bad input."""

import json
import shutil

import meshcat
import numpy as np
import pytest
import umsgpack

import gaitstop
from gaitstop.errors import SettingError, VideoError
from gaitstop.viz.recording import RecordingWindow
from gaitstop.viz.scene import RecoveryScene, write_animation_html
from gaitstop.viz.scene_parts import CAMERA_PRESETS, CAMERA_TARGET_FRACTION, camera_position
from gaitstop.viz.video import check_video_path, record_video

CAMERA_FRAME_TO_WORLD = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
"""meshcat's camera parent frame (y up) is the world turned +90° about x."""


def recorded(model):
    window = RecordingWindow()
    scene = RecoveryScene(meshcat.Visualizer(window=window), model)
    return scene, [umsgpack.unpackb(command) for command in window.commands]


def test_camera_presets_look_at_the_plane_of_motion_face_on_from_the_side():
    side = CAMERA_FRAME_TO_WORLD @ camera_position("side", 1.0)
    front = CAMERA_FRAME_TO_WORLD @ camera_position("front", 1.0)
    assert abs(side[0]) < 1e-12 and side[1] < -1.0  # on −y: sees the x-z plane
    assert front[0] > 1.0 and abs(front[1]) < 1e-12
    np.testing.assert_allclose(
        camera_position("oblique", 2.0), 2.0 * np.array(camera_position("oblique", 1.0))
    )
    with pytest.raises(SettingError, match="camera"):
        RecoveryScene(
            meshcat.Visualizer(window=RecordingWindow()), gaitstop.load_biped("acrobot")
        ).set_camera("top")


def test_the_scene_is_lowered_so_the_camera_looks_at_the_middle_of_the_robot(models):
    rabbit = models["rabbit"]
    scene, commands = recorded(rabbit)
    root = [
        c for c in commands if c["type"] == "set_transform" and c["path"] == "/meshcat/gaitstop"
    ]
    matrix = np.array(root[-1]["matrix"]).reshape(4, 4).T
    assert matrix[2, 3] == pytest.approx(-CAMERA_TARGET_FRACTION * scene.height, rel=1e-6)


def test_the_cone_reaches_f_max_in_the_arrows_scale_and_is_capped_only_when_bounded(models):
    for name in ("rabbit", "acrobot"):
        model = models[name]
        scene, commands = recorded(model)
        paths = {c["path"] for c in commands if c["type"] == "set_object"}
        capped = np.isfinite(model.friction_cone.f_max)
        assert ("/meshcat/gaitstop/cone/cap" in paths) == capped
        cone = next(
            c
            for c in commands
            if c.get("path") == "/meshcat/gaitstop/cone/surface" and c["type"] == "set_object"
        )
        height = cone["object"]["geometries"][0]["height"]
        top = model.friction_cone.f_max if capped else 2.0 * model.total_mass * model.gravity
        assert height == pytest.approx(top / scene.contact.newtons_per_metre)
        weight = model.total_mass * model.gravity
        weight_arrow = weight / scene.contact.newtons_per_metre
        assert weight_arrow == pytest.approx(min(0.6, 0.9 * weight / top) * scene.height)
        assert height <= 0.9 * scene.height * (1 + 1e-9)  # the F_max disc stays in the frame


def test_the_page_has_a_timeline_of_the_switches_and_a_button_per_camera(tmp_path, models):
    rabbit = models["rabbit"]
    result = gaitstop.stabilize(rabbit, gaitstop.scenario_state("hard", rabbit), duration=0.3)
    half = np.arange(result.mode.size) >= result.mode.size // 2  # a switch to the filter
    result.mode = np.where(half, "filter", result.mode)  # (whether the run has one is chaos)
    page = write_animation_html(result, rabbit, tmp_path / "run.html", "front").read_text()
    timeline = json.loads(page.split("var gaitstopTimeline = ")[1].split(";\n")[0])
    colours = json.loads(page.split("var gaitstopColours = ")[1].split(";\n")[0])
    assert set(timeline["mode"]) == {"MPC", "filter"} and set(timeline["mode"]) <= set(colours)
    for preset in CAMERA_PRESETS:
        assert f'id="gaitstop-camera-{preset}"' in page
    assert "F_max = 700 N" in page and "gaitstop-timeline" in page
    assert "sphere above the robot, what is active" in page  # the marker is labelled


def test_video_export_names_what_is_wrong_before_any_work(tmp_path, monkeypatch):
    for bad in ("out.avi", "out", "movie.mp4.txt"):
        with pytest.raises(SettingError, match="mp4 or .gif"):
            check_video_path(tmp_path / bad)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(VideoError, match="chromedriver"):
        record_video(tmp_path / "page.html", tmp_path / "out.gif", 30)


def test_a_bad_video_path_on_the_command_line_exits_2_before_simulating(capsys, tmp_path):
    from gaitstop.cli import main

    assert main(["stabilize", "--video", str(tmp_path / "x.avi"), "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert "--video" in captured.err and "simulating" not in captured.out


def test_meshes_are_read_only_from_the_robots_own_folders(tmp_path):
    """A shared page carries the robot's meshes, never another file the URDF points at."""
    from gaitstop.model.loader import mesh_roots
    from gaitstop.model.mesh_files import resolve_mesh

    package = tmp_path / "my_robot"
    (package / "urdf").mkdir(parents=True)
    (package / "meshes").mkdir()
    (package / "package.xml").write_text("<package/>")
    urdf = package / "urdf" / "robot.urdf"
    urdf.write_text("<robot/>")
    mesh = package / "meshes" / "shin.stl"
    secret = tmp_path / "secret.stl"
    for path in (mesh, secret):
        path.write_bytes(b"solid x\nendsolid x\n")
    roots = mesh_roots(urdf)
    assert roots == (package / "urdf", package)
    for name in ("../meshes/shin.stl", "package://my_robot/meshes/shin.stl", str(mesh)):
        assert resolve_mesh(name, roots) == mesh, name
    for name in (
        str(secret),
        f"file://{secret}",
        "../../secret.stl",
        "package://my_robot/../secret.stl",
        "package://other_robot/meshes/shin.stl",
        "package://example-robot-data/../../../../../secret.stl",
    ):
        assert resolve_mesh(name, roots) is None, name
    assert mesh_roots(None) == () and resolve_mesh("meshes/shin.stl", ()) is None
    loose = tmp_path / "loose.urdf"
    assert mesh_roots(loose) == (tmp_path,)  # no package: the URDF's own folder only


def test_a_scene_whose_meshes_are_refused_says_so_and_draws_the_chain(models):
    import dataclasses

    from gaitstop.model.mesh_files import resolve_mesh
    from gaitstop.model.standing_model import StandingModel

    bolt = models["bolt"]
    chain = bolt.chain
    absolute = tuple(  # the same files, named by their absolute paths
        tuple(
            (dataclasses.replace(v, filename=str(resolve_mesh(v.filename, chain.mesh_roots))), p)
            for v, p in pairs
        )
        for pairs in chain.visuals
    )

    def drawn_meshes(roots):
        moved = dataclasses.replace(chain, visuals=absolute, mesh_roots=roots)
        _, commands = recorded(StandingModel(moved, bolt.gravity, bolt.friction_cone))
        return sum("visual" in c["path"] for c in commands if c["type"] == "set_object")

    assert drawn_meshes(chain.mesh_roots) == 9  # inside the robot's folders
    with pytest.warns(UserWarning, match=r"9 mesh\(es\) not drawn.*outside the robot"):
        assert drawn_meshes((chain.mesh_roots[0] / "elsewhere",)) == 0


def test_package_meshes_are_found_in_package_dirs_and_ros_package_path(tmp_path, monkeypatch):
    from gaitstop.errors import SettingError
    from gaitstop.model.loader import package_folders
    from gaitstop.model.mesh_files import resolve_mesh

    shelf = tmp_path / "src"  # a folder of packages, as a ROS workspace has
    mesh = shelf / "my_robot" / "meshes" / "shin.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_bytes(b"solid x\nendsolid x\n")
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    name = "package://my_robot/meshes/shin.stl"
    assert resolve_mesh(name, package_folders(None)) is None  # URDF text: nowhere to look
    assert resolve_mesh(name, package_folders([shelf])) == mesh.resolve()
    assert resolve_mesh(name, package_folders([shelf / "my_robot"])) == mesh.resolve()
    assert resolve_mesh("package://my_robot/../../secret.stl", package_folders([shelf])) is None
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"{tmp_path / 'missing'}:{shelf}")
    assert resolve_mesh(name, package_folders(None)) == mesh.resolve()
    for bad in (str(shelf), [tmp_path / "missing"], [3]):
        with pytest.raises(SettingError, match="package_dirs"):
            package_folders(bad)
    model = gaitstop.load_biped("acrobot", package_dirs=[shelf])
    assert shelf.resolve() in model.chain.mesh_roots


def test_a_flat_foot_is_drawn_on_the_ground_under_an_ankle_at_its_height():
    from gaitstop.model.example_robots import load_example_robot

    g1 = load_example_robot("g1")
    _, commands = recorded(g1)
    foot = [c for c in commands if c["path"].endswith("robot/foot")]
    assert any(c["type"] == "set_object" for c in foot)
    placed = [c for c in foot if c["type"] == "set_transform"][-1]
    centre = np.array(placed["matrix"]).reshape(4, 4).T[:3, 3]
    assert centre[0] == pytest.approx(0.5 * (g1.foot.toe - g1.foot.heel))
    links = [
        c for c in commands if c["type"] == "set_transform" and c["path"].endswith("robot/link0")
    ]
    ankle = np.array(links[-1]["matrix"]).reshape(4, 4).T[:3, 3]
    assert ankle[2] == pytest.approx(g1.foot.ankle_height)
