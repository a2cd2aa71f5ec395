"""The ``gaitstop`` command line: model, stabilize, view, terminate, sweep, library, cache,
reproduce."""

from __future__ import annotations

import argparse
import logging
import os
import re
import signal
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gaitstop import __version__
from gaitstop.errors import GaitstopError, SettingError
from gaitstop.model.example_robots import load_example_robot
from gaitstop.model.loader import load_biped
from gaitstop.recovery.factory import default_controller
from gaitstop.recovery.report import write_report
from gaitstop.recovery.scenarios import SCENARIOS, scenario_state
from gaitstop.recovery.stabilize import CONTROLLERS, stabilize
from gaitstop.sim.simulate import PLANTS
from gaitstop.sweep.cases import EXAMPLE_ROBOT_PREFIX, INITIAL_TORQUES
from gaitstop.sweep.stages import CONTROLLERS as SWEEP_CONTROLLERS
from gaitstop.sweep.states import FAMILIES, LIBRARY_PUSHES
from gaitstop.termination.stop_table import POINTS as STOP_TABLE_POINTS


class DefaultsFormatter(argparse.HelpFormatter):
    """Help that shows each option's default, unless it has none (None, False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default not in (None, False, argparse.SUPPRESS) and "%(default)" not in text:
            text += " (default: %(default)s)"
        return text


def _names(text: str | None) -> list[str] | None:
    return None if text is None else [name.strip() for name in text.split(",") if name.strip()]


def _posture(text: str | None):
    """An SRDF state name, or ``joint=value,…`` joint values."""
    if text is None or "=" not in text:
        return text
    values = {}
    for item in text.split(","):
        joint, _, value = item.partition("=")
        try:
            values[joint.strip()] = float(value)
        except ValueError as error:
            raise SettingError("--posture", text, "a state name or joint=value,…") from error
    return values


def _footprint(text: str | None) -> tuple[float, ...] | None:
    """``--footprint BACK,FRONT`` as numbers (load_biped checks them)."""
    if text is None:
        return None
    try:
        return tuple(float(value) for value in text.split(","))
    except ValueError as error:
        raise SettingError("--footprint", text, "BACK,FRONT in m") from error


def _load(arguments: argparse.Namespace):
    """The standing model the robot flags describe."""
    options = {
        "foot_frame": arguments.foot_frame,
        "swing_foot_frame": arguments.swing_foot_frame,
        "keep_joints": _names(arguments.keep_joints),
        "locked_joints": _names(arguments.locked_joints),
        "posture": _posture(arguments.posture),
        "srdf": arguments.srdf,
        "up_axis": arguments.up_axis,
        "gravity": arguments.gravity,
        "friction_coefficient": arguments.mu,
        "max_normal_force": arguments.f_max,
        "xacro_args": _xacro_arguments(arguments.xacro_arg),
        "package_dirs": arguments.package_dir,
        "contact": arguments.contact,
        "footprint": _footprint(arguments.footprint),
    }
    given = {key: value for key, value in options.items() if value is not None}
    if arguments.robot.startswith(EXAMPLE_ROBOT_PREFIX):
        return load_example_robot(arguments.robot[len(EXAMPLE_ROBOT_PREFIX) :], **given)
    return load_biped(arguments.robot, **given)


def _xacro_arguments(pairs: list[str] | None) -> dict[str, str] | None:
    """``--xacro-arg name:=value`` pairs as a mapping (None when none were given)."""
    if not pairs:
        return None
    arguments = {}
    for pair in pairs:
        name, separator, value = pair.partition(":=")
        if not separator or not name.strip():
            raise SettingError("--xacro-arg", pair, "name:=value")
        arguments[name.strip()] = value
    return arguments


def describe_state(biped, x0: np.ndarray, torque0: np.ndarray) -> str:
    """The initial state with joint names and units, one joint per line."""
    n = biped.n_links
    names = ("q0 (link 0 from the horizontal, unactuated)",) + tuple(
        f"q{k} ({name})" for k, name in enumerate(biped.chain.joint_names, start=1)
    )
    lines = [
        f"  {name}: {x0[k]:+.4f} rad, {x0[n + k]:+.4f} rad/s"
        + (f", torque {torque0[k - 1]:+.3f} N m" if k > 0 else "")
        for k, name in enumerate(names)
    ]
    return "\n".join(lines)


def _model_command(arguments: argparse.Namespace) -> int:
    print(_load(arguments).summary())
    return 0


def _initial_torque(arguments: argparse.Namespace, biped) -> np.ndarray:
    text = arguments.initial_torque
    if text == "hold":
        return biped.default_initial_torque
    if text == "zero":
        return np.zeros(biped.n_inputs)
    try:
        return np.array([float(v) for v in text.split(",")])
    except ValueError as error:
        raise SettingError("--initial-torque", text, "hold, zero or u1,u2,… in N m") from error


def _initial_state(arguments: argparse.Namespace, biped) -> np.ndarray:
    """``--x0``, else ``--scenario``, else the hard scenario (3 links) or the standard push."""
    if arguments.x0 is None:
        if arguments.scenario is not None:
            return scenario_state(arguments.scenario, biped)
        if biped.n_links == 3:
            return scenario_state("hard", biped)
        from gaitstop.sweep.states import standard_push

        return standard_push(biped)
    try:
        values = np.array([float(v) for v in arguments.x0.split(",")])
    except ValueError as error:
        raise ValueError(f"--x0 must be comma-separated numbers, got {arguments.x0!r}") from error
    if values.size != 2 * biped.n_links:
        raise ValueError(
            f"--x0 needs {2 * biped.n_links} numbers (q then q̇) for {biped.name}, got {values.size}"
        )
    return values


def _run(arguments: argparse.Namespace):
    """Load the robot, simulate, print the summary: ``(biped, result)``."""
    biped = _load(arguments)
    x0 = _initial_state(arguments, biped)
    torque0 = _initial_torque(arguments, biped)
    print(f"{biped.name}: {biped.n_links} links; initial state", flush=True)
    print(describe_state(biped, x0, torque0), flush=True)
    controller = arguments.controller or default_controller(biped)
    print(f"simulating {arguments.duration} s with the {controller} controller ...", flush=True)
    result = stabilize(
        biped,
        x0,
        controller=controller,
        plant=arguments.plant,
        duration=arguments.duration,
        initial_torque=torque0,
        stop_on_convergence=arguments.stop_on_convergence,
        progress=sys.stderr.isatty(),
    )
    print(result.summary())
    return biped, result


def writable_directory(path: Path) -> Path:
    """``path``, created if needed, or :class:`SettingError` before any work is done."""
    if path.exists() and not path.is_dir():
        raise SettingError("--out", str(path), "is a file; give a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise SettingError("--out", str(path), f"cannot be created ({error.strerror})") from error
    if not os.access(path, os.W_OK | os.X_OK):
        raise SettingError("--out", str(path), "is not writable")
    return path


def _record_video(arguments: argparse.Namespace, page: Path) -> None:
    from gaitstop.viz.playback import FRAMES_PER_SECOND
    from gaitstop.viz.video import record_video

    print(f"recording {arguments.video} ...", flush=True)
    record_video(page, arguments.video, FRAMES_PER_SECOND)
    print(f"wrote {arguments.video}")


def _stabilize_command(arguments: argparse.Namespace) -> int:
    from gaitstop.viz.video import check_video_path

    writable_directory(Path(arguments.out))
    if arguments.video is not None:
        check_video_path(arguments.video)
    biped, result = _run(arguments)
    paths = write_report(result, biped, Path(arguments.out), camera=arguments.camera)
    print(f"wrote {len(paths)} files to {arguments.out}/: " + ", ".join(p.name for p in paths))
    if arguments.video is not None:
        _record_video(arguments, Path(arguments.out) / "animation.html")
    return 0


def _terminate_command(arguments: argparse.Namespace) -> int:
    from gaitstop.termination.report import write_termination_report
    from gaitstop.termination.terminate import terminate
    from gaitstop.viz.video import check_video_path

    writable_directory(Path(arguments.out))
    if arguments.video is not None:
        check_video_path(arguments.video)
    print(
        f"{arguments.robot}: walking at {arguments.speed} m/s, stop command at "
        + ("the end of the walk" if arguments.stop_at is None else f"t = {arguments.stop_at} s")
        + f", then standing with the {arguments.controller} controller"
        + (" (the whole sequence on MuJoCo)" if arguments.plant == "mujoco" else "")
        + " ...",
        flush=True,
    )
    walker, table = arguments.robot, None
    if arguments.stop_table:  # the walker parsed once, for the table and the walk
        walker, table = _cached_table(arguments.robot)
    result = terminate(
        walker,
        arguments.speed,
        arguments.stop_at,
        controller=arguments.controller,
        plant=arguments.plant,
        walk_steps=arguments.walk_steps,
        standing_duration=arguments.standing_duration,
        stop_on_convergence=arguments.stop_on_convergence,
        table=table,
    )
    print(result.summary())
    paths = write_termination_report(result, Path(arguments.out), camera=arguments.camera)
    print(f"wrote {len(paths)} files to {arguments.out}/: " + ", ".join(p.name for p in paths))
    if arguments.video is not None:
        _record_video(arguments, Path(arguments.out) / "animation.html")
    return 0


def _cached_table(walker_name: str) -> tuple:
    """The walker and its cached stop table, or a SettingError naming the command that builds it."""
    from gaitstop.termination.stop_table import cached_stop_table
    from gaitstop.walking import load_walker

    walker = load_walker(walker_name)
    table = cached_stop_table(walker)
    if table is None:
        raise SettingError(
            "--stop-table",
            walker_name,
            f"no cached stop table: build it with `gaitstop library build --walker {walker_name}`",
        )
    return walker, table


def _view_command(arguments: argparse.Namespace) -> int:
    import meshcat

    from gaitstop.viz.meshcat_server import ViewerServer, check_host
    from gaitstop.viz.playback import FRAMES_PER_SECOND
    from gaitstop.viz.scene import RecoveryScene, write_animation_html
    from gaitstop.viz.video import check_video_path

    check_host(arguments.host)
    if arguments.video is not None:
        check_video_path(arguments.video)
    biped, result = _run(arguments)
    if arguments.video is not None:
        with tempfile.TemporaryDirectory() as scratch:
            page = Path(scratch) / "page.html"
            _record_video(arguments, write_animation_html(result, biped, page, arguments.camera))
    # SIGTERM (as from kill or a supervisor) unwinds like Ctrl-C, so the server stops too.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    server = ViewerServer(arguments.host)
    try:
        visualizer = meshcat.Visualizer(zmq_url=server.zmq_url)
        lasting = (
            "it closes when this command ends (--no-wait)"
            if arguments.no_wait
            else "open it in a browser; Ctrl-C to quit"
        )
        print(f"meshcat viewer: {server.web_url}  ({lasting})", flush=True)
        scene = RecoveryScene(visualizer, biped)
        scene.set_camera(arguments.camera)
        n = biped.n_links
        stride = max(1, int(round(1.0 / (FRAMES_PER_SECOND * (result.t[1] - result.t[0])))))
        for k in range(0, result.t.size, stride):
            scene.pose(result.x[k, :n], result.grf[k], str(result.mode[k]), scene.root)
            time.sleep(1.0 / FRAMES_PER_SECOND)
        scene.animate(result)
        print("streamed; replay it with the viewer's animation controls (Ctrl-C to quit)")
        if not arguments.no_wait:
            try:
                while True:
                    time.sleep(1.0)
            except KeyboardInterrupt:
                pass
    finally:
        server.stop()
    return 0


def _reproduce_command(arguments: argparse.Namespace) -> int:
    from gaitstop.studies.reproduce import reproduce

    out = writable_directory(Path(arguments.out))
    only = arguments.only.split(",") if arguments.only else None
    jobs = arguments.jobs
    if jobs is None:
        jobs = min(2, os.cpu_count() or 1) if arguments.quick else 1
    print(f"report: {reproduce(out, quick=arguments.quick, only=only, jobs=jobs)}")
    return 0


def _cache_command(arguments: argparse.Namespace) -> int:
    from gaitstop import codegen

    directory = codegen.cache_directory()
    if arguments.action == "clear":
        print(f"removed {codegen.clear_cache()} of gaitstop's files from {directory}")
        return 0
    if arguments.action == "warm":
        from gaitstop.recovery.factory import make_controller

        biped = _load(arguments)
        started = time.perf_counter()
        for name in dict.fromkeys(("balancing", "mpc", default_controller(biped))):
            make_controller(biped, name)
        print(f"{biped.name}: K_B and the MPCs built in {time.perf_counter() - started:.1f} s")
        return 0
    if arguments.action == "prune":
        removed = codegen.prune_cache(arguments.days)
        print(f"removed {removed} files unused for {arguments.days:g} days from {directory}")
        return 0
    entries = codegen.cache_entries()
    compiled = [entry for entry in entries if entry.suffix == codegen.LIBRARY_SUFFIX]
    size = sum(entry.stat().st_size for entry in entries)
    print(
        f"{directory}: {len(compiled)} compiled libraries, {len(entries) - len(compiled)}"
        f" recovery libraries, {size / 1e6:.1f} MB;"
        f" {len(codegen.abandoned_builds())} abandoned builds"
    )
    return 0


def _stop_table_command(arguments: argparse.Namespace) -> int:
    from gaitstop.termination.stop_table import (
        build_stop_table,
        cached_stop_table,
        stop_table_path,
    )
    from gaitstop.walking import load_walker

    walker = load_walker(arguments.walker)
    cached = cached_stop_table(walker, points=arguments.points)
    if arguments.action == "info":
        found = "none" if cached is None else _table_summary(cached)
        print(f"{walker.name}'s stop table ({arguments.points} times per step): {found}")
        return 0
    started = time.perf_counter()
    table = build_stop_table(
        walker,
        points=arguments.points,
        workers=arguments.workers,
        progress=not arguments.no_progress,
    )
    path = table.save(stop_table_path(walker, table.fingerprint))
    wall = time.perf_counter() - started
    print(f"{_table_summary(table)} in {wall:.0f} s: {path}")
    return 0


def _table_summary(table) -> str:
    usable = sum(entry.usable for entry in table.entries)
    speeds = ", ".join(f"{speed:g}" for speed in table.speeds())
    return f"{usable} of {len(table.entries)} stops usable (gaits {speeds} m/s)"


def _library_command(arguments: argparse.Namespace) -> int:
    from gaitstop.oracle.library import (
        build_graded_library,
        cached_library,
        library_path,
        light_plan_settings,
    )
    from gaitstop.sweep.states import library_states

    if arguments.walker is not None:
        return _stop_table_command(arguments)
    biped = _load(arguments)
    if arguments.action == "info":
        for level, settings in (("robust", None), ("light", light_plan_settings(biped))):
            library = cached_library(biped, settings)
            found = "none" if library is None else f"{len(library)} plans from {library.tried}"
            print(f"{level}: {library_path(biped, settings)}: {found}")
        return 0
    levels = _csv_list(arguments.levels, float)
    states = library_states(
        biped, levels, arguments.states, _csv_list(arguments.pushes, float), arguments.seed
    )
    if not states:
        raise SettingError("states", 0, "no levels, states or pushes: nothing to build from")
    started = time.perf_counter()
    library, light = build_graded_library(
        biped, states, workers=arguments.workers, progress=not arguments.no_progress
    )
    previous = cached_library(biped)
    path, light_path = library_path(biped), library_path(biped, light_plan_settings(biped))
    library.save(path)
    light.save(light_path)
    wall = time.perf_counter() - started
    print(f"{len(library)} plans from {library.tried} states in {wall:.0f} s: {path}")
    print(f"light level: {len(light)} plans from the {light.tried} states missed: {light_path}")
    if previous is not None:
        print(f"(it replaces the cached one: {len(previous)} plans from {previous.tried} states)")
    return 0


def _csv_list(text: str, kind=str) -> list:
    try:
        return [kind(item) for item in text.split(",") if item.strip()]
    except ValueError as error:
        raise ValueError(f"expected a comma-separated list, got {text!r}") from error


def _sweep_command(arguments: argparse.Namespace) -> int:
    from gaitstop.sweep import run_sweep, sweep_cases
    from gaitstop.sweep.cases import ORACLES
    from gaitstop.sweep.report import write_report as write_sweep_report

    name = arguments.name
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", name) or name.endswith((".csv", ".md")):
        raise SettingError(
            "--name", name, "a file stem (letters, digits, . _ -): the files go in --out"
        )
    controllers = _csv_list(arguments.controllers)
    cases = sweep_cases(
        arguments.robot,
        controllers,
        _csv_list(arguments.levels, float),
        arguments.states,
        family=arguments.family,
        perturbations=_csv_list(arguments.perturbations),
        plants=_csv_list(arguments.plants),
        initial_torques=_csv_list(arguments.initial_torques),
    )
    if arguments.oracle:
        cases += sweep_cases(
            arguments.robot,
            list(ORACLES),
            _csv_list(arguments.levels, float),
            arguments.states,
            family=arguments.family,
            initial_torques=_csv_list(arguments.initial_torques),
        )
    out = writable_directory(Path(arguments.out))
    table = out / f"{arguments.name}.csv"
    print(f"{len(cases)} cases -> {table}", flush=True)
    started = time.perf_counter()
    rows = run_sweep(
        cases,
        table,
        scheduler=arguments.scheduler,
        workers=arguments.workers,
        serial=arguments.serial,
        duration=arguments.duration,
        progress=not arguments.no_progress,
    )
    wall = time.perf_counter() - started
    settings = ", ".join(
        f"{name} {getattr(arguments, name)}"
        for name in ("controllers", "levels", "states", "family", "perturbations", "plants")
    )
    report = write_sweep_report(
        rows,
        out / f"{arguments.name}.md",
        title=f"Sweep {arguments.name}: {arguments.robot}",
        preamble=[
            f"`gaitstop sweep` over {len(rows)} cases ({settings}; oracle {arguments.oracle}; "
            f"{arguments.duration:g} s simulated per run); this invocation ran the unfinished "
            f"ones in {wall:.0f} s of wall time."
        ],
    )
    print(f"table: {table}\nreport: {report}")
    return 0


def _add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    robot = parser.add_argument_group("robot (gaitstop.load_biped)")
    robot.add_argument(
        "--robot",
        default="rabbit",
        help="built-in name (rabbit, rabbit5, acrobot, chain4, bolt), erd:<name> for"
        " example-robot-data's (with gaitstop's catalogue call), or a URDF path",
    )
    robot.add_argument("--foot-frame", help="stance foot link (default: *foot*/*sole* links)")
    robot.add_argument("--swing-foot-frame", help="swing foot link")
    robot.add_argument("--keep-joints", help="exactly these joints kept, comma-separated")
    robot.add_argument("--locked-joints", help="joints locked besides the automatic ones")
    robot.add_argument("--posture", help="SRDF state name, or joint=value,… in rad")
    robot.add_argument("--srdf", help="SRDF file of --posture (default: beside the URDF)")
    robot.add_argument("--up-axis", help="the URDF's up direction: x, y, z, -x, … (default z)")
    robot.add_argument(
        "--mu", type=float, help="friction coefficient (default: the robot's or 0.6)"
    )
    robot.add_argument("--gravity", type=float, help="m/s² (default: the robot's or 9.81)")
    robot.add_argument("--f-max", type=float, help="normal force bound, N (default: none)")
    robot.add_argument(
        "--xacro-arg",
        action="append",
        metavar="NAME:=VALUE",
        help="an argument of a xacro --robot (repeat for more)",
    )
    robot.add_argument(
        "--package-dir",
        action="append",
        metavar="FOLDER",
        help="a folder holding the packages of package:// meshes (repeat; and $ROS_PACKAGE_PATH)",
    )
    robot.add_argument(
        "--contact",
        choices=("point", "flat"),
        help="stand on the foot point, or on a flat foot pivoting on the ankle (default: the"
        " robot's; point)",
    )
    robot.add_argument(
        "--footprint",
        metavar="BACK,FRONT",
        help="the sole's reach behind and ahead of the foot point, m (a flat foot whose URDF"
        " has no foot geometry)",
    )


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    _add_robot_arguments(parser)
    parser.add_argument(
        "--initial-torque",
        default="hold",
        help="actuator torques at t = 0: hold (u* when nonzero), zero, or u1,u2,… N m",
    )
    parser.add_argument(
        "--scenario",
        choices=SCENARIOS,
        help="named x0 (default: hard for a 3-link robot, else the robot's standard push)",
    )
    parser.add_argument("--x0", help="initial state q…,q̇… (overrides --scenario)")
    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="controller (default: mpc-graded on a point foot, mpc on a flat foot)",
    )
    parser.add_argument(
        "--plant", default="pinned", choices=PLANTS, help="pinned foot, or MuJoCo's sphere foot"
    )
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument(
        "--stop-on-convergence", action="store_true", help="end once ||x - x*|| < 1e-2"
    )


def _add_viewer_arguments(parser: argparse.ArgumentParser) -> None:
    from gaitstop.viz.scene_parts import CAMERA_PRESETS, DEFAULT_CAMERA

    parser.add_argument(
        "--camera", default=DEFAULT_CAMERA, choices=CAMERA_PRESETS, help="first view"
    )
    parser.add_argument(
        "--video",
        type=Path,
        help="also record the animation headless as this .mp4 or .gif"
        " (needs gaitstop[video], Chromium and chromedriver)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gaitstop`` command."""
    parser = argparse.ArgumentParser(
        prog="gaitstop", description="Bring a walking point-feet biped to a safe standstill."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action="version", version=f"gaitstop {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)

    model = commands.add_parser(
        "model",
        formatter_class=DefaultsFormatter,
        help="print a robot's standing model summary",
    )
    _add_robot_arguments(model)
    model.set_defaults(run=_model_command)

    run = commands.add_parser(
        "stabilize",
        formatter_class=DefaultsFormatter,
        help="run one recovery and write its files",
    )
    _add_run_arguments(run)
    _add_viewer_arguments(run)
    run.add_argument("--out", default="out", help="output directory")
    run.set_defaults(run=_stabilize_command)

    view = commands.add_parser(
        "view",
        formatter_class=DefaultsFormatter,
        help="run one recovery and stream it to meshcat",
    )
    _add_run_arguments(view)
    _add_viewer_arguments(view)
    view.add_argument("--no-wait", action="store_true", help="exit after streaming")
    view.add_argument(
        "--host",
        default="127.0.0.1",
        help="address the viewer's web server listens on (0.0.0.0: every interface)",
    )
    view.set_defaults(run=_view_command)

    stop = commands.add_parser(
        "terminate",
        formatter_class=DefaultsFormatter,
        help="walk, stop on command, stand: the whole gait termination",
    )
    stop.add_argument("--robot", default="rabbit5", help="built-in walker or a walker URDF")
    stop.add_argument(
        "--speed",
        type=float,
        default=0.6,
        help="gait speed, m/s (0.3-0.9; off the 0.1 grid optimised on first use)",
    )
    stop.add_argument(
        "--stop-at", type=float, help="stop command, s from the walk's start (default: end of walk)"
    )
    stop.add_argument("--walk-steps", type=int, default=2, help="steps before a default stop")
    stop.add_argument(
        "--controller", default="mpc", choices=CONTROLLERS, help="standing controller"
    )
    stop.add_argument(
        "--plant",
        default="pinned",
        choices=PLANTS,
        help="pinned: walk, stop and stand on the pinned foot; mujoco: the walk and stop (planned"
        " pinned) replayed on MuJoCo's walker, then standing there from its hand-over (success"
        " also needs < 1 mm slip in the walk and landing; a fall while walking is an error)",
    )
    stop.add_argument("--standing-duration", type=float, default=5.0, help="simulated s")
    stop.add_argument(
        "--stop-on-convergence", action="store_true", help="end once ||x - x*|| < 1e-2"
    )
    _add_viewer_arguments(stop)
    stop.add_argument(
        "--stop-table",
        action="store_true",
        help="answer the stop command from the walker's cached stop table (a lookup)",
    )
    stop.add_argument("--out", default="out/terminate", help="output directory")
    stop.set_defaults(run=_terminate_command)

    sweep = commands.add_parser(
        "sweep",
        formatter_class=DefaultsFormatter,
        help="controllers x post-impact states x perturbations x plants, on Dask",
    )
    sweep.add_argument(
        "--robot", default="rabbit", help="built-in robot name, or erd:<name> (example-robot-data)"
    )
    sweep.add_argument("--controllers", default=",".join(SWEEP_CONTROLLERS), help="comma-separated")
    sweep.add_argument("--levels", default="0.25,0.5,1,1.5,2", help="velocity levels, rad/s")
    sweep.add_argument("--states", type=int, default=60, help="states per level")
    sweep.add_argument("--family", default="box", choices=FAMILIES)
    sweep.add_argument("--perturbations", default="nominal", help="names, comma-separated")
    sweep.add_argument("--plants", default="pinned", help="pinned and/or mujoco")
    sweep.add_argument(
        "--initial-torques",
        default="zero",
        help=f"comma-separated, of {', '.join(INITIAL_TORQUES)}",
    )
    sweep.add_argument(
        "--oracle", action="store_true", help="also ask the oracle per state (both transcriptions)"
    )
    sweep.add_argument("--duration", type=float, default=30.0, help="simulated s per run")
    sweep.add_argument("--out", default="out/sweep", help="directory of table and report")
    sweep.add_argument("--name", default="sweep", help="file stem of table and report")
    sweep.add_argument("--scheduler", help="address of a running Dask scheduler")
    sweep.add_argument("--workers", type=int, help="LocalCluster workers (default: cores)")
    sweep.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(run=_sweep_command)

    library = commands.add_parser(
        "library",
        formatter_class=DefaultsFormatter,
        help="the robot's recovery library: the oracle's plans, built ahead on Dask",
    )
    library.add_argument("action", choices=("build", "info"))
    _add_robot_arguments(library)
    library.add_argument("--levels", default="0.25,0.5,1,1.5,2", help="velocity levels, rad/s")
    library.add_argument("--states", type=int, default=40, help="post-impact states per level")
    library.add_argument(
        "--pushes",
        default=",".join(f"{speed:g}" for speed in LIBRARY_PUSHES),
        help="standard pushes, m/s per metre of height",
    )
    library.add_argument(
        "--seed", type=int, default=1, help="of the states (the sweeps' are seed 0: unseen)"
    )
    library.add_argument(
        "--walker",
        help="a walker (rabbit5, or a walker URDF): its stop table instead of a robot's library",
    )
    library.add_argument(
        "--points", type=int, default=STOP_TABLE_POINTS, help="a stop table's times per step"
    )
    library.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    library.add_argument("--no-progress", action="store_true", help="no progress bar")
    library.set_defaults(run=_library_command)

    cache = commands.add_parser(
        "cache", help="gaitstop's cache: compiled functions and recovery libraries"
    )
    cache.add_argument("action", choices=("info", "clear", "prune", "warm"))
    cache.add_argument(
        "--days", type=float, default=30.0, help="prune: remove what was unused this long"
    )
    _add_robot_arguments(cache)  # warm: the robot whose controllers to build
    cache.set_defaults(run=_cache_command)

    experiments = commands.add_parser(
        "reproduce", help="run every scripted experiment into one Markdown report"
    )
    experiments.add_argument("--out", default="out/reproduce", help="report directory")
    experiments.add_argument(
        "--quick", action="store_true", help="short versions (fewer repeats, shorter runs)"
    )
    experiments.add_argument(
        "--only",
        help="comma-separated results to rerun (their file names without .md, e.g. lemma4,fig5_8)",
    )
    experiments.add_argument(
        "--jobs",
        type=int,
        help="experiments at once (default 2 with --quick, else 1: the benchmarks time alone)",
    )
    experiments.set_defaults(run=_reproduce_command)
    return parser


def _say_what_is_built() -> None:
    """gaitstop's INFO lines (compiles and their times) on stderr, once."""
    logger = logging.getLogger("gaitstop")
    if not any(isinstance(handler, _StandardError) for handler in logger.handlers):
        handler = _StandardError()
        handler.setFormatter(logging.Formatter("gaitstop: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


class _StandardError(logging.StreamHandler):
    """A handler writing to whatever ``sys.stderr`` is when a line is logged."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; errors are one line on stderr and exit code 2, Ctrl-C 130."""
    arguments = build_parser().parse_args(argv)
    _say_what_is_built()
    try:
        return arguments.run(arguments)
    except (GaitstopError, ValueError, OSError) as error:
        if arguments.debug:
            raise
        print(f"gaitstop: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if arguments.debug:
            raise
        print("gaitstop: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT


if __name__ == "__main__":
    sys.exit(main())
