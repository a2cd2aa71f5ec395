"""A recovery library per robot: the oracle's verified plans over sampled states, cached.

Built offline (:func:`build_library`, on Dask when asked for workers) from any
set of standing states — the post-impact distribution and pushes
(``gaitstop library build``) — and kept in the content-addressed cache
(:func:`gaitstop.codegen.cache_directory`, or ``$GAITSTOP_LIBRARIES``)
under the model's and the oracle's fingerprint, so a changed robot or
oracle never reads another's plans. At a controller's reset the start plan is the library plan whose
start is nearest the state (:meth:`RecoveryLibrary.nearest`), by the scaled
distance ``d² = ‖Δq‖² + T² ‖Δq̇‖²`` with T = √(ℓ/g) the robot's own time
scale (:func:`~gaitstop.model.time_scale.time_scale`), so angles and
velocities count alike on every robot. The MPC refines the plan on line
from the actual state.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gaitstop.codegen import cache_directory, write_atomically
from gaitstop.control.graded_mpc import LIGHT, ROBUST, light_settings
from gaitstop.control.margins import uncertainty_margins
from gaitstop.control.mpc import MPCSettings
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError, StateError
from gaitstop.model.joint_limits import angle_bounds
from gaitstop.model.standing_model import StandingModel
from gaitstop.model.time_scale import time_scale
from gaitstop.oracle.ahead import map_ahead
from gaitstop.oracle.collocation import OracleSettings, recoverability

FORMAT = 2
"""Version of the file layout (part of the fingerprint; 2: the states without a plan kept)."""
PLAN_FIELDS = ("times", "states", "torques", "commands", "grf")


def mpc_plan_settings(biped: StandingModel, mpc: MPCSettings | None = None) -> OracleSettings:
    """The oracle's settings for an MPC's start plans: inside the MPC's own tightened cone.

    ``mpc`` is the MPC's settings (default the robot's, ``MPCSettings.for_robot``).

    The plan keeps each face of the cone the MPC plans with (μ_c, the
    normal-force floor) by the width of the MPC's barrier relaxation
    (δ m g), where the MPC's barrier turns quadratic and would bend its plan
    away: with the oracle's own 5 N margin on the true cone the plan ran
    outside the MPC's cone, and on its boundary the MPC started from it
    slipped from two of the first four 0.4 m/s hand-overs of the termination
    study. The same for the ground: every joint and the tip stay above the
    MPC's own clearance by its barrier's band (the clearance margin
    ``clearance_relaxation`` of the height above ``clearance``); a plan
    grazing the floor sits inside the MPC's clearance barrier, which pushes
    its plan off the start plan. Both bands are the margins the oracle's
    retries widen. And the joints: every angle stays inside
    its range by the same band (``clearance_relaxation`` rad: the ranges
    share the clearance's barrier); a standing plan hugging a ±π range, as
    RABBIT's stand-ups from a walk's hand-over do, sits inside the MPC's
    barrier there. Without the
    thorough second search (``escalation=()``): a start plan is wanted within
    seconds (at a stop command, per library state), and the second search
    takes minutes where the first finds nothing.
    """
    mpc = mpc or MPCSettings.for_robot(biped)
    margins = uncertainty_margins(biped, mpc.mass_uncertainty, mpc.friction_uncertainty)
    band = mpc.weights.relaxation * biped.total_mass * biped.gravity
    return OracleSettings(
        cone_margins=margins,
        margin=band,
        ground_clearance=mpc.weights.clearance,
        clearance_margin=mpc.weights.clearance_relaxation,
        range_margin=mpc.weights.clearance_relaxation,
        escalation=(),
    )


def model_fingerprint(biped: StandingModel, settings: OracleSettings) -> str:
    """A digest of everything a plan depends on: the chain and its joint ranges, gravity, the
    cone, the oracle."""
    chain = biped.chain
    parts = [
        f"format {FORMAT}",
        biped.name,
        repr(float(biped.gravity)),
        repr((float(biped.friction_cone.mu), float(biped.friction_cone.f_max))),
        json.dumps(asdict(settings), sort_keys=True, default=repr),
    ]
    arrays = [
        chain.joint_positions,
        chain.masses,
        chain.coms,
        chain.inertias,
        chain.torque_limits,
        *angle_bounds(biped),
        np.asarray(chain.reference_angle),
        biped.equilibrium,
    ]
    digest = hashlib.sha256("\n".join(parts).encode())
    for array in arrays:
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    return digest.hexdigest()[:20]


@dataclass(frozen=True)
class RecoveryLibrary:
    """Verified plans to x* from sampled states of one robot.

    Attributes
    ----------
    robot : str
    fingerprint : str
        :func:`model_fingerprint` of the model and oracle that made the plans.
    states : numpy.ndarray
        (K, 2n) the start of each plan.
    plans : tuple of Plan
    time_scale : float
        T of the distance, s.
    unplanned : numpy.ndarray
        (K', 2n) the states the build asked the oracle about and it found no plan for:
        evidence too, that no recovery inside this library's cone starts there.
    """

    robot: str
    fingerprint: str
    states: np.ndarray
    plans: tuple
    time_scale: float
    unplanned: np.ndarray

    def __len__(self) -> int:
        return len(self.plans)

    @property
    def tried(self) -> int:
        """States the build asked the oracle about (``len(self)`` of them had a plan)."""
        return len(self.plans) + len(self.unplanned)

    def distances(self, x0: np.ndarray, states: np.ndarray | None = None) -> np.ndarray:
        """(K,) scaled distances from ``x0`` to every plan's start (or to ``states``)."""
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (self.states.shape[1],) or not np.all(np.isfinite(x0)):
            raise StateError(
                "x0", f"must be {self.states.shape[1]} finite numbers (q, q̇), got {x0.shape}"
            )
        n = x0.size // 2
        scale = np.concatenate([np.ones(n), np.full(n, self.time_scale)])
        reference = self.states if states is None else states
        return np.linalg.norm((reference - x0) * scale, axis=1)

    def nearest_unplanned(self, x0: np.ndarray) -> float:
        """The scaled distance from ``x0`` to the nearest state without a plan (∞: none)."""
        if not len(self.unplanned):
            return np.inf
        return float(np.min(self.distances(x0, self.unplanned)))

    def nearest(self, x0: np.ndarray) -> tuple[Plan | None, float]:
        """The plan whose start is nearest ``x0`` and its distance (None, ∞ when empty)."""
        if not self.plans:
            return None, np.inf
        distances = self.distances(x0)
        best = int(np.argmin(distances))
        return self.plans[best], float(distances[best])

    def save(self, path: Path) -> Path:
        """Write the library to ``path`` (``.npz``) atomically; returns the path."""
        path = Path(path)
        arrays = {"states": self.states, "unplanned": self.unplanned}
        for index, plan in enumerate(self.plans):
            for name in PLAN_FIELDS:
                arrays[f"plan{index}_{name}"] = getattr(plan, name)
            arrays[f"plan{index}_period"] = np.asarray(plan.period)
        header = {
            "robot": self.robot,
            "fingerprint": self.fingerprint,
            "time_scale": self.time_scale,
            "plans": len(self.plans),
            "format": FORMAT,
        }
        arrays["header"] = np.asarray(json.dumps(header))
        return write_atomically(path, lambda stream: np.savez_compressed(stream, **arrays))

    @classmethod
    def load(cls, path: Path) -> RecoveryLibrary:
        """Read a library written by :meth:`save`.

        Raises
        ------
        SettingError
            The file is not a recovery library of this format.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                if header.get("format") != FORMAT:
                    raise SettingError("library", str(path), f"not a format {FORMAT} library")
                plans = tuple(
                    Plan(
                        *(np.array(data[f"plan{index}_{name}"]) for name in PLAN_FIELDS),
                        float(data[f"plan{index}_period"]),
                    )
                    for index in range(header["plans"])
                )
                states = np.array(data["states"])
                unplanned = np.array(data["unplanned"])
        except (OSError, KeyError, ValueError) as error:
            raise SettingError("library", str(path), f"cannot be read ({error})") from error
        return cls(
            header["robot"],
            header["fingerprint"],
            states,
            plans,
            float(header["time_scale"]),
            unplanned,
        )


class OracleOnReset:
    """A "library" that asks the oracle about the very state at every lookup (a PlanLibrary).

    Not real time (a solve takes seconds): the bound a library refined on line
    from the actual state could reach, for studies.

    Parameters
    ----------
    biped : StandingModel
    settings : OracleSettings, optional
        Default :func:`mpc_plan_settings`.
    """

    def __init__(self, biped: StandingModel, settings: OracleSettings | None = None):
        self.biped = biped
        self.settings = settings or mpc_plan_settings(biped)

    def nearest(self, x0: np.ndarray) -> tuple[Plan | None, float]:
        """The oracle's verified plan from ``x0`` (distance 0), or None, ∞ without one."""
        plan = recoverability(self.biped, x0, settings=self.settings).plan
        return (plan, 0.0) if plan is not None else (None, np.inf)


class OracleLevels:
    """A graded MPC's level source that asks the oracle about the very state (a LevelSource).

    The robust level with the oracle's plan inside the robust cone when there is one,
    else the light level with its plan inside the light cone, or none. Not real time
    (each solve takes seconds): for studies, the bound a library could reach.

    Parameters
    ----------
    biped : StandingModel
    robust, light : MPCSettings
        The two levels' settings: each plan keeps its level's own cone
        (:func:`mpc_plan_settings`).
    """

    def __init__(self, biped: StandingModel, robust: MPCSettings, light: MPCSettings):
        self.robust = OracleOnReset(biped, mpc_plan_settings(biped, robust))
        self.light = OracleOnReset(biped, mpc_plan_settings(biped, light))

    def level(self, x0: np.ndarray) -> tuple[str, Plan | None]:
        """(level, start plan) for a run from ``x0``."""
        plan, _ = self.robust.nearest(x0)
        if plan is not None:
            return ROBUST, plan
        return LIGHT, self.light.nearest(x0)[0]


LIBRARIES_VARIABLE = "GAITSTOP_LIBRARIES"
"""The environment variable naming another folder for the recovery libraries (default: the
compile cache): a study that builds libraries of its own sets it, so that the user's stay."""


def library_path(biped: StandingModel, settings: OracleSettings | None = None) -> Path:
    """Where ``biped``'s library is kept (default settings: :func:`mpc_plan_settings`).

    In ``$GAITSTOP_LIBRARIES`` when it is set (and not empty), else in the cache.
    """
    fingerprint = model_fingerprint(biped, settings or mpc_plan_settings(biped))
    folder = os.environ.get(LIBRARIES_VARIABLE) or cache_directory()
    return Path(folder) / f"library_{biped.name}_{fingerprint}.npz"


def cached_library(
    biped: StandingModel, settings: OracleSettings | None = None
) -> RecoveryLibrary | None:
    """The cached library of ``biped`` for these oracle settings, or None if there is none."""
    path = library_path(biped, settings)
    return RecoveryLibrary.load(path) if path.is_file() else None


class LibraryLevels:
    """A graded MPC's level source from two libraries (a LevelSource, real time).

    The robust library's plans keep the robust cone; the light one's keep the light cone
    and start from the states the robust search found nothing for
    (:func:`build_graded_library`). The evidence nearest the run's start decides
    whether the robust cone admits a recovery from there: a robust plan's start
    (the robust level, from that plan), or a state the robust search found
    nothing for (the light level, from the light plan made there when there is
    one, else from the straight line); ties go to the robust level. (Format 1
    libraries kept no plan-less states, so a robust miss without a light plan
    was no evidence: on RABBIT's sweep the nearest evidence was then nearly
    always a robust plan, and the graded run recovered 54 of 62 against the
    straight-line MPC's 55; graded by the nearest evidence, 56 from those 108
    states and 58 from 208: ``scripts/results/library_rabbit.md``.)

    Parameters
    ----------
    robust, light : RecoveryLibrary
    """

    def __init__(self, robust: RecoveryLibrary, light: RecoveryLibrary):
        if robust.robot != light.robot:
            raise SettingError("light", light.robot, f"a library of {robust.robot}")
        self.robust, self.light = robust, light

    def level(self, x0: np.ndarray) -> tuple[str, Plan | None]:
        """(level, start plan) for a run from ``x0``."""
        robust, robust_distance = self.robust.nearest(x0)
        missed = self.robust.nearest_unplanned(x0)
        if robust is not None and robust_distance <= missed:
            return ROBUST, robust
        light, light_distance = self.light.nearest(x0)
        if light is not None and light_distance <= missed:
            return LIGHT, light
        return (LIGHT, None) if np.isfinite(missed) else (ROBUST, None)  # no evidence at all


def light_plan_settings(biped: StandingModel) -> OracleSettings:
    """The oracle's settings for the light level's start plans (inside the light cone)."""
    return mpc_plan_settings(biped, light_settings(MPCSettings.for_robot(biped)))


def build_graded_library(
    biped: StandingModel,
    states: Iterable[np.ndarray],
    *,
    workers: int = 1,
    progress: bool = True,
) -> tuple[RecoveryLibrary, RecoveryLibrary]:
    """The robust library over ``states``, and the light library over the states it missed.

    Parameters and errors as :func:`build_library`; the libraries are not saved
    (:func:`library_path` with :func:`mpc_plan_settings` and :func:`light_plan_settings`).

    Returns
    -------
    robust, light : RecoveryLibrary
        ``light.tried`` counts the robust library's misses.
    """
    states = [np.asarray(x, dtype=float) for x in states]
    robust = build_library(biped, states, workers=workers, progress=progress)
    settings = light_plan_settings(biped)
    if not len(robust.unplanned):
        empty = np.zeros((0, 2 * biped.n_links))
        fingerprint = model_fingerprint(biped, settings)
        return robust, RecoveryLibrary(
            biped.name, fingerprint, empty, (), robust.time_scale, empty.copy()
        )
    light = build_library(
        biped, list(robust.unplanned), settings=settings, workers=workers, progress=progress
    )
    return robust, light


def _verdict(biped: StandingModel, x0: np.ndarray, settings: OracleSettings):
    verdict = recoverability(biped, x0, settings=settings)
    return verdict.plan


def build_library(
    biped: StandingModel,
    states: Iterable[np.ndarray],
    *,
    settings: OracleSettings | None = None,
    workers: int = 1,
    progress: bool = True,
) -> RecoveryLibrary:
    """Ask the oracle about every state and keep the verified plans.

    Parameters
    ----------
    biped : StandingModel
    states : iterable of numpy.ndarray
        (2n,) standing states, each with zero initial torque.
    settings : OracleSettings, optional
        Default :func:`mpc_plan_settings` (plans inside the MPC's own cone).
    workers : int
        1: in this process; more: a Dask LocalCluster of that many processes
        (no dashboard).
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    RecoveryLibrary
        Not saved: :meth:`RecoveryLibrary.save` to :func:`library_path` keeps it.

    Raises
    ------
    SettingError
        ``workers`` below 1, or no states.
    """
    settings = settings or mpc_plan_settings(biped)
    states = [np.asarray(x, dtype=float) for x in states]
    if not states:
        raise SettingError("states", 0, "a library needs at least one state")
    jobs = [(x0, settings) for x0 in states]
    plans = map_ahead(_verdict, biped, jobs, workers=workers, progress=progress, unit="state")
    kept = [index for index, plan in enumerate(plans) if plan is not None]
    missed = [index for index, plan in enumerate(plans) if plan is None]
    width = 2 * biped.n_links
    return RecoveryLibrary(
        biped.name,
        model_fingerprint(biped, settings),
        np.array([states[index] for index in kept]).reshape(len(kept), width),
        tuple(plans[index] for index in kept),
        time_scale(biped),
        np.array([states[index] for index in missed]).reshape(len(missed), width),
    )
