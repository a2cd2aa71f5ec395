"""A walker's stop table: the stopping step and the standing plan at a grid of phases, built ahead.

The walk is periodic: on a gait's orbit the state a given time into a step is
always the same, so the stopping step
(:class:`~gaitstop.termination.stopping_step.StoppingPlanner`) and the
standing recovery from its hand-over (the oracle in the MPC's own cone, or
the MPC rehearsed: :mod:`gaitstop.termination.standing_check`) are functions
of the gait's speed and the time into the step. A table of them on a grid of
times (:func:`build_stop_table`, on Dask when asked for workers) is cached
under a fingerprint of the walker, its gaits and both planners' settings
(:func:`cached_stop_table`). At a stop command the answer
is a lookup (:meth:`StopTable.next_stop`): the first tabulated time at or
after the command in this step whose stop is feasible, whose simulated step
keeps the cone (:mod:`gaitstop.termination.stop_check`) and whose hand-over
is shown standable. The walker walks on to that time, on the orbit with nothing
to compute, and stops from there; a command after the step's last such entry
is answered with the first entry of the next step.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gaitstop.codegen import cache_directory, write_atomically
from gaitstop.errors import SettingError
from gaitstop.oracle.ahead import map_ahead
from gaitstop.oracle.collocation import OracleVerdict
from gaitstop.oracle.library import LIBRARIES_VARIABLE, model_fingerprint, mpc_plan_settings
from gaitstop.termination.standing_check import StandingCheck, standing_check
from gaitstop.termination.stop_check import checked_stopping_step
from gaitstop.termination.stopping_step import StoppingPlan, StoppingPlanner, StoppingSpec
from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.gait import builtin_gaits, load_gait
from gaitstop.walking.hzd.hybrid_simulation import simulate_step
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.model.impact import ImpactMap
from gaitstop.walking.model.walker import Walker

FORMAT = 3
"""Version of the table's file layout (part of the fingerprint)."""
POINTS = 20
"""Default number of tabulated times per step (the step's start included)."""
SPEED_MATCH = 1e-6
"""m/s within which a gait's speed is a tabulated one."""
TIME_MATCH = 1e-9
"""s by which a tabulated stop may precede the command (rounding only: never before it)."""


@dataclass(frozen=True)
class StopEntry:
    """One tabulated stop: from the gait's state ``elapsed`` s into a step.

    Attributes
    ----------
    speed : float
        The gait's speed, m/s.
    elapsed : float
        Time into the step, s (a whole number of the walk's time steps).
    phase : float
        The walking constraints' phase fraction s there.
    state : numpy.ndarray
        The walker's state there (on the orbit).
    plan : StoppingPlan
        The stopping step planned from that state.
    standing_check : StandingCheck or None
        The standing recovery from the simulated step's hand-over (None when
        the stopping step is infeasible or refused).
    refusal : str or None
        Why the feasible plan's simulated step is refused
        (:func:`~gaitstop.termination.stop_check.checked_stopping_step`).
    """

    speed: float
    elapsed: float
    phase: float
    state: np.ndarray
    plan: StoppingPlan
    standing_check: StandingCheck | None
    refusal: str | None = None

    @property
    def standing_plan(self) -> OracleVerdict | None:
        """The oracle's standing plan from the hand-over (``standing_check.plan``)."""
        return None if self.standing_check is None else self.standing_check.plan

    @property
    def usable(self) -> bool:
        """Whether the walker can stop from here: a stopping step whose simulated step keeps
        the cone, and a hand-over shown standable."""
        return bool(
            self.plan.feasible
            and self.refusal is None
            and self.standing_check is not None
            and self.standing_check.standable
        )


@dataclass(frozen=True)
class StopTable:
    """Tabulated stops of one walker.

    Attributes
    ----------
    walker : str
    fingerprint : str
        :func:`table_fingerprint` of what the stops depend on.
    time_step : float
        The walk's RK4 step the times are whole multiples of, s.
    entries : tuple of StopEntry
    """

    walker: str
    fingerprint: str
    time_step: float
    entries: tuple

    def speeds(self) -> list[float]:
        """The gait speeds tabulated, m/s."""
        return sorted({entry.speed for entry in self.entries})

    def has_gait(self, speed: float) -> bool:
        """Whether the gait of this speed is tabulated."""
        return any(abs(entry.speed - speed) < SPEED_MATCH for entry in self.entries)

    def next_stop(self, speed: float, elapsed: float) -> StopEntry | None:
        """The first usable entry of the gait at or after ``elapsed`` s into the step, or None
        (never one before the command: the walker cannot stop in its past).

        Parameters
        ----------
        speed : float
            The gait's speed (a tabulated one), m/s.
        elapsed : float
            Time into the step of the stop command, s.
        """
        later = [
            entry
            for entry in self.entries
            if abs(entry.speed - speed) < SPEED_MATCH
            and entry.elapsed >= elapsed - TIME_MATCH
            and entry.usable
        ]
        return min(later, key=lambda entry: entry.elapsed) if later else None

    def save(self, path: Path) -> Path:
        """Write the table to ``path`` atomically; returns the path."""
        content = pickle.dumps({"format": FORMAT, "table": self})
        return write_atomically(path, lambda stream: stream.write(content))

    @classmethod
    def load(cls, path: Path) -> StopTable:
        """Read a table written by :meth:`save` (this package's own cache file).

        Raises
        ------
        SettingError
            The file is not a stop table of this format.
        """
        try:
            content = pickle.loads(Path(path).read_bytes())  # noqa: S301 - our own cache file
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError) as error:
            raise SettingError("stop table", str(path), f"cannot be read ({error})") from error
        if not (isinstance(content, dict) and content.get("format") == FORMAT):
            raise SettingError("stop table", str(path), f"not a format {FORMAT} stop table")
        return content["table"]


def table_fingerprint(
    walker: Walker, speeds: tuple, points: int, time_step: float, spec: StoppingSpec
) -> str:
    """A digest of what the table's stops depend on: the walker, its gaits, both planners."""
    biped = walker.standing_model()
    digest = hashlib.sha256(
        "\n".join(
            [
                f"format {FORMAT}",
                walker.name,
                model_fingerprint(biped, mpc_plan_settings(biped)),
                json.dumps(asdict(spec), sort_keys=True, default=repr),
                repr((tuple(float(s) for s in speeds), int(points), float(time_step))),
            ]
        ).encode()
    )
    for speed in speeds:
        gait = load_gait(speed, walker.name)
        digest.update(np.ascontiguousarray(gait.fixed_point, dtype=float).tobytes())
        digest.update(np.ascontiguousarray(gait.constraints.coefficients, dtype=float).tobytes())
    return digest.hexdigest()[:20]


def stop_table_path(walker: Walker, fingerprint: str) -> Path:
    """Where the table with this fingerprint is kept (``$GAITSTOP_LIBRARIES`` or the cache)."""
    folder = os.environ.get(LIBRARIES_VARIABLE) or cache_directory()
    return Path(folder) / f"stop_table_{walker.name}_{fingerprint}.pkl"


def cached_stop_table(
    walker: Walker,
    speeds: tuple | None = None,
    points: int = POINTS,
    time_step: float = 1e-3,
    spec: StoppingSpec | None = None,
) -> StopTable | None:
    """The walker's cached table for these settings (default: every built-in gait), or None."""
    speeds = tuple(sorted(builtin_gaits(walker.name))) if speeds is None else tuple(speeds)
    fingerprint = table_fingerprint(walker, speeds, points, time_step, spec or StoppingSpec())
    path = stop_table_path(walker, fingerprint)
    return StopTable.load(path) if path.is_file() else None


def orbit_times(duration: float, points: int, time_step: float) -> np.ndarray:
    """``points`` times spread over a step of ``duration`` s, each a whole number of time steps."""
    steps = np.unique(np.round(np.arange(points) * duration / points / time_step).astype(int))
    return steps * time_step


def orbit(walker: Walker, speed: float, points: int, time_step: float) -> list[tuple]:
    """``(speed, elapsed, phase, state, constraints)`` at the tabulated times of one step.

    The step is the walk's own first step from the gait's fixed point
    (:func:`~gaitstop.termination.terminate.walk_to_stop` walks the same one).
    """
    gait = load_gait(speed, walker.name)
    constraints = gait.constraints.started_at(gait.fixed_point)
    controller = HZDController(walker, constraints, gait.gains)
    step = simulate_step(
        controller, gait.fixed_point, impact_map=ImpactMap(walker), time_step=time_step
    )
    n = walker.n_links
    rows = []
    for elapsed in orbit_times(step.duration, points, time_step):
        index = int(np.argmin(np.abs(step.times - elapsed)))
        state = step.states[index]
        phase = float(constraints.phase_fraction(state[:n]))
        rows.append((gait.target_speed, float(step.times[index]), phase, state, constraints))
    return rows


def stop_entry(
    planner: StoppingPlanner,
    speed: float,
    elapsed: float,
    phase: float,
    state: np.ndarray,
    constraints: VirtualConstraints,
    time_step: float = 1e-3,
) -> StopEntry:
    """The stop from one tabulated state: the stopping step and its standing plan.

    Parameters
    ----------
    planner : StoppingPlanner
        The walker's.
    speed, elapsed, phase, state, constraints
        A row of :func:`orbit`: the gait, the time into its step and the
        state there, the step's walking constraints.
    time_step : float
        The walk's RK4 step, s: the stopping step is simulated with it and
        refused when it falls or its GRF leaves the cone.
    """
    plan = planner.plan(state, constraints)
    step, standing, refusal = None, None, None
    if plan.feasible:
        gains = load_gait(speed, planner.walker.name).gains
        step, refusal = checked_stopping_step(planner.walker, plan, gains, state, time_step)
    if plan.feasible and refusal is None:
        biped = planner.biped
        standing = standing_check(biped, *planner.legs.handover(step), mpc_plan_settings(biped))
    return StopEntry(speed, elapsed, phase, state, plan, standing, refusal)


@functools.cache
def _planner(walker: Walker, spec: StoppingSpec) -> StoppingPlanner:
    """One stopping planner per process and walker (building it compiles the NLP)."""
    return StoppingPlanner(walker, walker.standing_model(), spec)


def _worker_entry(walker: Walker, spec: StoppingSpec, time_step: float, *row) -> StopEntry:
    return stop_entry(_planner(walker, spec), *row, time_step=time_step)


def build_stop_table(
    walker: Walker,
    speeds: tuple | None = None,
    *,
    points: int = POINTS,
    time_step: float = 1e-3,
    spec: StoppingSpec | None = None,
    workers: int = 1,
    progress: bool = True,
) -> StopTable:
    """Plan the stop from every tabulated time of every gait's step.

    Parameters
    ----------
    walker : Walker
    speeds : tuple of float, optional
        Gait speeds (built-in gaits), m/s; default all of the walker's.
    points : int
        Tabulated times per step.
    time_step : float
        The walk's RK4 step, s (the times are whole multiples of it).
    spec : StoppingSpec, optional
    workers : int
        1: in this process; more: a Dask LocalCluster of that many processes.
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    StopTable
        Not saved: :meth:`StopTable.save` to :func:`stop_table_path` keeps it.

    Raises
    ------
    SettingError
        A speed without a built-in gait, ``points`` or ``workers`` below 1.
    """
    spec = spec or StoppingSpec()
    known = sorted(builtin_gaits(walker.name))
    speeds = tuple(known) if speeds is None else tuple(float(s) for s in speeds)
    unknown = [s for s in speeds if min(abs(s - k) for k in known) > 1e-9]
    if unknown or not speeds:
        raise SettingError("speeds", speeds, f"built-in gait speeds of {walker.name!r}: {known}")
    if not (isinstance(points, int | np.integer) and points >= 1):
        raise SettingError("points", points, "a whole number >= 1")
    jobs = [
        (spec, time_step, *row)
        for speed in speeds
        for row in orbit(walker, speed, points, time_step)
    ]
    entries = map_ahead(
        _worker_entry, walker, jobs, workers=workers, progress=progress, unit="stop"
    )
    fingerprint = table_fingerprint(walker, speeds, points, time_step, spec)
    return StopTable(walker.name, fingerprint, float(time_step), tuple(entries))
