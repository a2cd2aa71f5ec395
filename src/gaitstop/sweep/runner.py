"""Running sweep cases: one case in any process, many on Dask, into a resumable table.

``run_case`` is a pure function of its case (seeded states, seeded noise):
the same case gives the same row in any process or thread, bar wall times.
Each thread builds a robot's model and K_B once (they hold evaluation
buffers, so threads do not share them).

``run_sweep`` skips the cases already in the table (resumable), runs the
rest serially or on Dask (a ``distributed.LocalCluster`` with one worker per
core by default, or an existing cluster by its scheduler address), and
appends each row to the CSV the moment it arrives.
"""

from __future__ import annotations

import csv
import fcntl
import os
import sys
import threading
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from gaitstop.contact.admissible_set import initial_feasibility
from gaitstop.errors import OptionalDependencyError, SettingError
from gaitstop.sweep.cases import (
    EXAMPLE_ROBOT_PREFIX,
    ORACLE,
    ORACLES,
    PERTURBATIONS,
    SHOOTING_ORACLE,
    SweepCase,
)
from gaitstop.sweep.states import post_impact_state

RUN_DURATION = 30.0
"""s of simulated time per run (K_B's zero dynamics settles RABBIT in ~21 s)."""
CASE_COLUMNS = tuple(SweepCase.__dataclass_fields__)
RESULT_COLUMNS = (
    "feasibility",
    "outcome",
    "fall_cause",
    "success",
    "settling_s",
    "end_s",
    "first_loss_s",
    "max_slip_mm",
    "min_margin_N",
    "switches",
    "ddp_solves",
    "median_step_us",
    "max_step_ms",
    "wall_s",
    "note",
)
COLUMNS = ("key", *CASE_COLUMNS, *RESULT_COLUMNS)
VOLATILE_COLUMNS = ("wall_s", "median_step_us", "max_step_ms")
"""Columns that measure the machine, not the controller (they differ between reruns)."""


_THREAD = threading.local()
"""Per-thread models and controllers (one per robot and name, reset per case): a
StandingModel, a K_B and a controller keep evaluation buffers, so threads of
one Dask worker (``threads_per_worker`` > 1) must not share them."""


def _models(robot: str) -> dict:
    cache = _THREAD.__dict__.setdefault("models", {})
    if robot not in cache:
        from gaitstop.control.balancing import BalancingController
        from gaitstop.model.example_robots import load_example_robot
        from gaitstop.model.loader import load_biped

        if robot.startswith(EXAMPLE_ROBOT_PREFIX):
            biped = load_example_robot(robot[len(EXAMPLE_ROBOT_PREFIX) :])
        else:
            biped = load_biped(robot)
        cache[robot] = {"biped": biped, "balancing": BalancingController(biped)}
    return cache[robot]


def _biped(robot: str):
    return _models(robot)["biped"]


def _balancing(robot: str):
    return _models(robot)["balancing"]


def _controller(robot: str, name: str, sensor_noise: float = 0.0):
    """This thread's controller ``name`` of ``robot``: built once, reset by every run.

    The MPCs are told the sensor's noise and plan from their state estimator
    (``MPCSettings.measurement_noise``); the other controllers use the
    measurement as it is.
    """
    from gaitstop.recovery.factory import make_controller

    estimating = name.startswith("mpc") and sensor_noise > 0.0
    key = (name, sensor_noise if estimating else 0.0)
    controllers = _models(robot).setdefault("controllers", {})
    if key not in controllers:
        settings = {"measurement_noise": sensor_noise} if estimating else {}
        controllers[key] = make_controller(
            _biped(robot), name, balancing=_balancing(robot), **settings
        )
    return controllers[key]


def case_state(case: SweepCase) -> tuple[np.ndarray, np.ndarray]:
    """The initial state and actual torques of a case."""
    biped = _biped(case.robot)
    x0 = post_impact_state(biped, case.level, case.index, family=case.family)
    torque0 = np.zeros(biped.n_inputs)
    if case.initial_torque == "hold":
        torque0 = biped.default_initial_torque
    if case.initial_torque == "balancing":
        step = _balancing(case.robot).step(x0, np.zeros(_balancing(case.robot).n_extension))
        torque0 = np.clip(step.torque, -biped.torque_limits, biped.torque_limits)
    return x0, torque0


def _empty_row(case: SweepCase, feasibility: str) -> dict:
    row = {"key": case.key, **asdict(case)}
    row.update({column: "" for column in RESULT_COLUMNS})
    row["feasibility"] = feasibility
    row["success"] = False
    return row


def _oracle_row(case: SweepCase, x0: np.ndarray, torque0: np.ndarray, row: dict) -> dict:
    from gaitstop.oracle import recoverability

    settings = None if case.controller == ORACLE else SHOOTING_ORACLE
    verdict = recoverability(_biped(case.robot), x0, torque0, settings=settings)
    row["outcome"] = verdict.status
    row["success"] = verdict.recoverable
    row["note"] = f"{verdict.reason} (thorough search)" if verdict.thorough else verdict.reason
    row["wall_s"] = round(verdict.solve_time, 3)
    return row


def _run_row(case: SweepCase, x0: np.ndarray, torque0: np.ndarray, row: dict, duration) -> dict:
    from gaitstop.sim.simulate import simulate

    biped = _biped(case.robot)
    perturbation, latency = PERTURBATIONS[case.perturbation]
    controller = _controller(case.robot, case.controller, perturbation.sensor_noise)
    result = simulate(
        biped,
        controller,
        x0,
        plant=case.plant,
        duration=duration,
        perturbation=perturbation,
        latency=latency,
        initial_torque=torque0,
        stop_on_convergence=True,
    )
    settle = result.settling_time
    first_loss = result.first_contact_loss_time()
    row.update(
        outcome=result.outcome,
        fall_cause=result.fall_cause or "",
        success=result.success,
        settling_s="" if settle is None else round(settle, 4),
        end_s=round(float(result.t[-1]), 4),
        first_loss_s="" if first_loss is None else round(first_loss, 4),
        max_slip_mm=round(1e3 * result.max_slip, 4),
        min_margin_N=round(float(np.min(result.cone_margin)), 3),
        switches=len(result.log.switches),
        ddp_solves=len(result.log.ddp_activations),
        median_step_us=round(1e6 * float(np.median(result.step_times)), 1),
        max_step_ms=round(1e3 * float(np.max(result.step_times)), 2),
        wall_s=round(result.wall_time, 3),
    )
    return row


def run_case(case: SweepCase, duration: float = RUN_DURATION) -> dict:
    """Run one case and return its row of the results table (see :data:`COLUMNS`).

    A state that no controller can hold (blocked, or the GRF already outside
    the cone of the plant's ground, e.g. a lower friction than the
    controller's) is not simulated: its row says so in ``feasibility``. An
    exception inside the run gives ``outcome = "error"`` and the traceback's
    last line in ``note`` (such rows are retried by the next run).
    """
    x0, torque0 = case_state(case)
    ground = PERTURBATIONS[case.perturbation][0].plant_model(_biped(case.robot))
    feasibility = initial_feasibility(ground, x0, torque0)
    row = _empty_row(case, feasibility)
    if feasibility != "feasible":
        row["outcome"] = "infeasible"
        return row
    try:
        if case.controller in ORACLES:
            return _oracle_row(case, x0, torque0, row)
        return _run_row(case, x0, torque0, row, duration)
    except Exception as error:  # noqa: BLE001 - a sweep records a failed case and goes on
        row["outcome"] = "error"
        row["note"] = f"{type(error).__name__}: {error}".splitlines()[0][:200]
        return row


def read_table(path: Path) -> list[dict]:
    """The rows of a results table (strings as written), or [] if there is none.

    Raises
    ------
    SettingError
        The file is not a sweep table (its header is not :data:`COLUMNS`).
    """
    path = Path(path)
    if not path.is_file():
        return []
    with open(path, newline="") as stream:
        reader = csv.DictReader(stream)
        if reader.fieldnames is not None and tuple(reader.fieldnames) != COLUMNS:
            raise SettingError(
                "table",
                str(path),
                f"not a gaitstop sweep table: its columns {reader.fieldnames[:4]}… are not"
                f" {list(COLUMNS[:4])}…; give another --out",
            )
        return [row for row in reader if None not in row and None not in row.values()]


def _drop_partial_row(path: Path) -> None:
    """Cut a last row left without its newline (a full disk, a kill mid-write)."""
    with open(path, "rb+") as stream:
        data = stream.read()
        if data and not data.endswith(b"\n"):
            stream.truncate(data.rfind(b"\n") + 1)
            warnings.warn(f"{path}: dropped a partial last row", stacklevel=3)


def _open_table(path: Path):
    """The CSV locked and opened for appending, its writer (the header written if it is new),
    and the rows it holds.

    Raises
    ------
    SettingError
        Another sweep holds the table's lock, or the file is not a sweep table
        (then it is left as it is).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    stream = open(path, "a+", newline="")  # noqa: SIM115 - closed by run_sweep's with-block
    try:
        fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        rows = read_table(path)  # a foreign file is refused before anything is cut
    except BlockingIOError:
        stream.close()
        raise SettingError(
            "table", str(path), "another sweep is writing it; wait for it or give another --out"
        ) from None
    except SettingError:
        stream.close()
        raise
    _drop_partial_row(path)
    stream.seek(0, os.SEEK_END)
    writer = csv.DictWriter(stream, fieldnames=COLUMNS)
    if stream.tell() == 0:
        writer.writeheader()
    return stream, writer, rows


def _client(scheduler: str | None, workers: int | None):
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:
        raise OptionalDependencyError("distributed", "sweep", "gaitstop sweep on Dask") from error
    if scheduler:
        return Client(scheduler), None
    workers = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    )
    return Client(cluster), cluster


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", smoothing=0.05, disable=not enabled)


def run_sweep(
    cases: Iterable[SweepCase],
    table: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    duration: float = RUN_DURATION,
    progress: bool = True,
) -> list[dict]:
    """Run every case not yet in ``table`` and append its row; return all rows of the cases.

    Parameters
    ----------
    cases : iterable of SweepCase
    table : pathlib.Path
        CSV results table; finished cases found in it are skipped, errored ones
        run again (a row is added only if the case no longer errs, or is new).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); default a
        new LocalCluster.
    workers : int, optional
        Workers of the LocalCluster (default one per core).
    serial : bool
        Run in this process, without Dask.
    duration : float
        Simulated seconds per run.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    list of dict
        The rows of ``cases``, in the order of ``cases``.
    """
    cases = list(dict.fromkeys(cases))
    if workers is not None and workers < 1:
        raise SettingError("workers", workers, "at least 1")
    if not (isinstance(duration, (int, float)) and np.isfinite(duration) and duration > 0.0):
        raise SettingError("duration", duration, "a positive, finite number of seconds")
    table = Path(table)
    stream, writer, rows = _open_table(table)
    with stream:
        done = {row["key"]: row for row in rows if row["outcome"] != "error"}
        errored = {row["key"] for row in rows if row["outcome"] == "error"}
        todo = [case for case in cases if case.key not in done]
        if not todo:
            return [done[case.key] for case in cases]
        with _progress(len(todo), progress) as bar:
            for row in _results(todo, duration, serial, scheduler, workers, progress):
                if row["outcome"] != "error" or row["key"] not in errored:
                    writer.writerow(row)  # a case that errs again is not written twice
                    stream.flush()
                done[row["key"]] = _as_written(row)
                bar.update(1)
    return [done[case.key] for case in cases]


def _results(todo: list, duration: float, serial: bool, scheduler, workers, progress: bool):
    """Rows of ``todo`` as they finish: in this process, or on Dask."""
    if serial:
        for case in todo:
            yield run_case(case, duration)
        return
    from distributed import as_completed

    client, cluster = _client(scheduler, workers)
    if progress:  # above the progress bar, not inside it
        from tqdm import tqdm

        tqdm.write(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
    try:
        futures = client.map(run_case, todo, duration=duration, pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _as_written(row: dict) -> dict:
    """A fresh row as it reads back from the CSV (every value a string)."""
    return {column: str(row[column]) for column in COLUMNS}


def sweep_cases(
    robot: str,
    controllers: Sequence[str],
    levels: Sequence[float],
    states: int,
    *,
    family: str = "box",
    perturbations: Sequence[str] = ("nominal",),
    plants: Sequence[str] = ("pinned",),
    initial_torques: Sequence[str] = ("zero",),
) -> list[SweepCase]:
    """The product controllers × levels × states × perturbations × plants × initial torques.

    Raises
    ------
    SettingError
        An empty list, fewer than one state, or a case :class:`SweepCase` refuses
        (an unknown controller or plant, more states than the family has).
    """
    if not isinstance(states, int) or states < 1:
        raise SettingError("states", states, "at least 1 state per level")
    lists = {
        "controllers": controllers,
        "levels": levels,
        "perturbations": perturbations,
        "plants": plants,
        "initial_torques": initial_torques,
    }
    for name, values in lists.items():
        if len(values) == 0:
            raise SettingError(name, list(values), "at least one")
    return [
        SweepCase(robot, controller, float(level), index, family, perturbation, plant, torque)
        for level in levels
        for index in range(states)
        for torque in initial_torques
        for controller in controllers
        for perturbation in perturbations
        for plant in plants
    ]
