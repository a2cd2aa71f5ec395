"""The staged sweep protocol of a robot: which cases each stage runs, into one table.

Stages, in order, all into one resumable CSV table:

1. ``nominal``: every controller on ``states`` seeded post-impact states per
   velocity level (pinned foot, zero initial torque);
2. ``oracle``: the recoverability oracle's verdicts on the same states, from both
   transcriptions (:data:`~gaitstop.sweep.cases.ORACLES`);
3. ``robustness``: every perturbation of :data:`~gaitstop.sweep.PERTURBATIONS`
   on the first ``robust_states`` oracle-recoverable states of each of the
   two lowest levels;
4. ``mujoco``: every nominal success rerun on the independent MuJoCo plant;
5. ``slice``: every controller on the grid of (q̇0, q̇1) ∈ [−L, L]² at the
   box's centre, L = ``slice_level`` (the success map);
6. ``torque``: every controller from the first ``torque_states`` states of
   each level with the actuators already at K_B's first command (a walking
   controller hands over whatever torque it had; notes §8);
7. ``knife-edge``: for the first ``knife_states`` states of each level,
   every controller from the ``"nudged"`` twin of each state (1e-6 away) and,
   where the MuJoCo stage did not, on MuJoCo: the report counts the
   outcomes that flip (:func:`~gaitstop.sweep.report.knife_edge_table`).

Later stages choose their cases from the rows of earlier ones, so a stage
sees what the stages before it found; a rerun skips finished cases.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from gaitstop.errors import SettingError
from gaitstop.numbers import check_field_types
from gaitstop.sweep.cases import ORACLES, PERTURBATIONS, SweepCase, nominal_start
from gaitstop.sweep.runner import ORACLE, read_table, run_sweep, sweep_cases
from gaitstop.sweep.states import SLICE_SIDE

STAGES = ("nominal", "oracle", "robustness", "mujoco", "slice", "torque", "knife-edge")
LEVELS = (0.25, 0.5, 1.0, 1.5, 2.0)
"""rad/s: the post-impact velocity levels."""
CONTROLLERS = ("mpc-graded", "mpc", "balancing", "switching")
"""The controllers a sweep runs unless told: the default (``"mpc-graded"``), the
single-level MPC, K_B alone and the thesis's switching controller."""
ROBUSTNESS = tuple(name for name in PERTURBATIONS if name != "nominal")
ROBUST_LEVELS = 2
"""The robustness stage perturbs states of this many of the lowest levels."""


@dataclass(frozen=True)
class SweepProtocol:
    """The size of a robot's staged sweep.

    Attributes
    ----------
    robot : str
        A built-in robot or ``example:<name>``.
    states : int
        Seeded post-impact states per level (nominal and oracle stages).
    robust_states : int
        Oracle-recoverable states per level in the robustness stage.
    levels : tuple of float
        Velocity levels, rad/s.
    slice_level : float
        Half-width L of the (q̇0, q̇1) slice, rad/s.
    torque_states : int
        States per level started with the actuators at K_B's first command.
    knife_states : int
        States per level run nudged and on MuJoCo to count flipping outcomes.
    controllers : tuple of str
    """

    robot: str
    states: int = 60
    robust_states: int = 12
    levels: tuple[float, ...] = LEVELS
    slice_level: float = 1.0
    torque_states: int = 20
    knife_states: int = 4
    controllers: tuple[str, ...] = field(default=CONTROLLERS)

    def __post_init__(self):
        check_field_types(self)
        for name in ("states", "robust_states", "torque_states", "knife_states"):
            if getattr(self, name) < 1:
                raise SettingError(name, getattr(self, name), "at least 1 state per level")
        if not self.levels:
            raise SettingError("levels", self.levels, "at least one velocity level")


def finished_rows(table: Path) -> list[dict]:
    """The table's rows, one per case: a finished row wins over an errored one."""
    rows: dict[str, dict] = {}
    for row in read_table(table):
        if row["outcome"] != "error" or row["key"] not in rows:
            rows[row["key"]] = row
    return list(rows.values())


def oracle_recoverable(rows: list[dict], level: float, count: int) -> list[int]:
    """The first ``count`` state indices of ``level`` the collocation oracle found a plan for
    (the robustness stage's states: the first transcription's, so that they stay the same
    when the second answers later)."""
    indices = [
        int(row["index"])
        for row in rows
        if row["controller"] == ORACLE and float(row["level"]) == level and row["success"] == "True"
    ]
    return sorted(indices)[:count]


def oracle_plan_states(rows: list[dict]) -> list[tuple[float, int]]:
    """Every nominal (level, index) of a sweep table either oracle found a plan for, sorted:
    the basin's denominator."""
    return sorted(
        {
            (float(row["level"]), int(row["index"]))
            for row in rows
            if row["controller"] in ORACLES and nominal_start(row) and row["success"] == "True"
        }
    )


def stage_cases(protocol: SweepProtocol, stage: str, rows: list[dict]) -> list[SweepCase]:
    """The cases of one stage, given the rows the earlier stages wrote.

    Raises
    ------
    SettingError
        ``stage`` is not one of :data:`STAGES`.
    """
    robot, controllers, levels = protocol.robot, protocol.controllers, protocol.levels
    if stage == "nominal":
        return sweep_cases(robot, controllers, levels, protocol.states)
    if stage == "oracle":
        return sweep_cases(robot, list(ORACLES), levels, protocol.states)
    if stage == "robustness":
        return [
            SweepCase(robot, controller, level, index, perturbation=perturbation)
            for level in sorted(levels)[:ROBUST_LEVELS]
            for index in oracle_recoverable(rows, level, protocol.robust_states)
            for controller in controllers
            for perturbation in ("nominal", *ROBUSTNESS)
        ]
    if stage == "mujoco":
        return [
            SweepCase(
                robot,
                row["controller"],
                float(row["level"]),
                int(row["index"]),
                perturbation=row["perturbation"],
                plant="mujoco",
            )
            for row in rows
            if row["success"] == "True"
            and row["controller"] not in ORACLES
            and row["plant"] == "pinned"
            and row["perturbation"] == "nominal"
            and row["family"] == "box"
        ]
    if stage == "slice":
        return sweep_cases(
            robot, controllers, [protocol.slice_level], SLICE_SIDE**2, family="slice"
        )
    if stage == "torque":
        return sweep_cases(
            robot, controllers, levels, protocol.torque_states, initial_torques=["balancing"]
        )
    if stage == "knife-edge":
        states = min(protocol.knife_states, protocol.states)
        return [
            *sweep_cases(robot, controllers, levels, states, family="nudged"),
            *sweep_cases(robot, controllers, levels, states, plants=["mujoco"]),
        ]
    raise SettingError("stage", stage, f"one of {STAGES}")


def run_stages(
    protocol: SweepProtocol,
    table: Path,
    stages: tuple[str, ...] = STAGES,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    serial: bool = False,
) -> list[dict]:
    """Run ``stages`` of ``protocol`` in order into ``table``; return its finished rows.

    Each stage's wall time is added to ``<table stem>_walls.json`` beside the
    table (over every invocation, counting only the runs it made), which
    :func:`wall_lines` reports. ``workers``, ``scheduler`` and ``serial`` are
    :func:`~gaitstop.sweep.run_sweep`'s.

    Raises
    ------
    SettingError
        A stage not in :data:`STAGES`.
    """
    unknown = [stage for stage in stages if stage not in STAGES]
    if unknown:
        raise SettingError("stages", unknown, f"each one of {STAGES}")
    table = Path(table)
    walls_file = walls_path(table)
    walls = json.loads(walls_file.read_text()) if walls_file.is_file() else {}
    for stage in (stage for stage in STAGES if stage in stages):
        cases = stage_cases(protocol, stage, finished_rows(table))
        print(f"{stage}: {len(cases)} cases", flush=True)
        started = time.perf_counter()
        before = len(read_table(table))
        run_sweep(cases, table, workers=workers, scheduler=scheduler, serial=serial)
        ran = len(read_table(table)) - before
        if ran:
            entry = walls.get(stage, {"ran": 0, "wall_s": 0.0})
            walls[stage] = {
                "cases": len(cases),
                "ran": entry["ran"] + ran,
                "wall_s": entry["wall_s"] + time.perf_counter() - started,
            }
            walls_file.write_text(json.dumps(walls, indent=2))
    return finished_rows(table)


def walls_path(table: Path) -> Path:
    """The stage wall-time file of ``table``: ``<stem>_walls.json`` beside it."""
    return table.with_name(f"{table.stem}_walls.json")


def wall_lines(table: Path) -> list[str]:
    """Markdown lines: each stage's cases and wall time, and the table's worker time."""
    walls_file = walls_path(table)
    walls = json.loads(walls_file.read_text()) if walls_file.is_file() else {}
    lines = [
        f"- stage {name}: {entry['cases']} cases; {entry['ran']} runs over its invocations took "
        f"{entry['wall_s']:.0f} s of wall time"
        for name, entry in walls.items()
    ]
    rows = finished_rows(table)
    busy = sum(float(row["wall_s"]) for row in rows if row["wall_s"])
    lines.append(
        f"- the table's {len(rows)} cases took {busy:.0f} s of worker time in all "
        "(sum of per-case wall times, over every invocation)"
    )
    return lines
