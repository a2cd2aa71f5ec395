"""What one sweep case is: a robot, a controller, a post-impact state, a perturbation, a plant.

A case is plain data (picklable, hashable) so that Dask can ship it to any
worker and a results table can be keyed by it. :data:`PERTURBATIONS` names
the perturbations the CLI and the committed studies use.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.perturbation import Perturbation
from gaitstop.oracle.collocation import OracleSettings
from gaitstop.recovery.factory import CONTROLLERS
from gaitstop.sim.simulate import PLANTS
from gaitstop.sweep.states import FAMILIES, PUSH_DIRECTIONS, SLICE_SIDE

ORACLE = "oracle-verdict"
"""The pseudo-controller of a case that asks the recoverability oracle about its state
(the Hermite–Simpson collocation, :class:`~gaitstop.oracle.OracleSettings`' defaults)."""
ORACLE_SHOOTING = "oracle-shooting"
"""The pseudo-controller that asks the oracle's second transcription (:data:`SHOOTING_ORACLE`)."""
ORACLES = (ORACLE, ORACLE_SHOOTING)
"""Both transcriptions: a state either finds a verified plan for is recoverable."""
SHOOTING_ORACLE = OracleSettings(
    transcription="multiple-shooting",
    starts=((1.0, "braking"), (4.0 / 3.0, "braking")),
    max_iterations=1000,
    escalation=(),
)
"""The second transcription's search: RK4 multiple shooting on 200 intervals, T = 3 and 4 s
from the braking guess, up to 1000 IPOPT iterations, so that a start ends solved or
"locally infeasible" rather than at the limit (on 8 states the collocation leaves unknown,
150 iterations ended every start at the limit, 1000 ended them locally infeasible)."""

PERTURBATIONS: dict[str, tuple[Perturbation, float | str]] = {
    "nominal": (Perturbation(), 0.0),
    "mass-5": (Perturbation(mass_scale=0.95, inertia_scale=0.95), 0.0),
    "mass+5": (Perturbation(mass_scale=1.05, inertia_scale=1.05), 0.0),
    "mass-10": (Perturbation(mass_scale=0.9, inertia_scale=0.9), 0.0),
    "mass+10": (Perturbation(mass_scale=1.1, inertia_scale=1.1), 0.0),
    "mass-20": (Perturbation(mass_scale=0.8, inertia_scale=0.8), 0.0),
    "mass+20": (Perturbation(mass_scale=1.2, inertia_scale=1.2), 0.0),
    "noise-1e-3": (Perturbation(sensor_noise=1e-3), 0.0),
    "noise-1e-2": (Perturbation(sensor_noise=1e-2), 0.0),
    "delay-1": (Perturbation(measurement_delay=1), 0.0),
    "delay-5": (Perturbation(measurement_delay=5), 0.0),
    "mu-0.25": (Perturbation(friction_coefficient=0.25), 0.0),
    "mu-0.05": (Perturbation(friction_error=0.05), 0.0),
    "bandwidth-20": (Perturbation(actuator_bandwidth=20.0), 0.0),
    "latency-measured": (Perturbation(), "measured"),
}
"""Named perturbations: (what the plant and sensors do, compute latency).

``mass±p`` scales every link's mass and inertia by 1 ± p %; ``noise-σ`` adds
Gaussian noise of σ (rad, rad/s) to the measured state; ``delay-k`` delays
the measurement by k periods; ``mu-0.25`` is a ground of μ = 0.25 under a
controller that assumes the model's, ``mu-0.05`` a ground of μ 0.05 below
the model's (RABBIT's μ 0.3 against 0.25, to rounding; a μ 0.6 robot's
against 0.55); ``bandwidth-20`` actuators of 20 rad/s under a controller
that assumes 30; ``latency-measured`` applies each
command after the controller's own compute time.
"""

INITIAL_TORQUES = ("zero", "balancing", "hold")
"""The actuators' torque at t = 0: zero (the thesis), K_B's first command, or the
robot's default (its holding torques u* when they are not zero)."""
EXAMPLE_ROBOT_PREFIX = "erd:"
"""A case's robot ``erd:<name>`` is example-robot-data's ``<name>`` loaded with its
catalogue call (:mod:`gaitstop.model.example_robots`)."""


@dataclass(frozen=True, order=True)
class SweepCase:
    """One closed-loop run of a sweep (or, with an oracle as ``controller``, one oracle query).

    Attributes
    ----------
    robot : str
        Built-in robot name, or ``erd:<name>`` (:data:`EXAMPLE_ROBOT_PREFIX`).
    controller : str
        A name of :func:`gaitstop.make_controller`, or ``"oracle-verdict"`` /
        ``"oracle-shooting"`` (:data:`ORACLES`).
    level : float
        Velocity level of the post-impact state, rad/s.
    index : int
        Index of the state in its family.
    family : str
        ``"box"``, ``"slice"``, ``"push"`` or ``"nudged"`` (see :mod:`gaitstop.sweep.states`).
    perturbation : str
        A key of :data:`PERTURBATIONS`.
    plant : str
        ``"pinned"`` or ``"mujoco"``.
    initial_torque : str
        One of :data:`INITIAL_TORQUES`.
    """

    robot: str
    controller: str
    level: float
    index: int
    family: str = "box"
    perturbation: str = "nominal"
    plant: str = "pinned"
    initial_torque: str = "zero"

    def __post_init__(self):
        if self.controller not in (*CONTROLLERS, *ORACLES):
            raise SettingError(
                "controller", self.controller, f"choose from {[*CONTROLLERS, *ORACLES]}"
            )
        if self.plant not in PLANTS:
            raise SettingError("plant", self.plant, f"choose from {list(PLANTS)}")
        if self.family not in FAMILIES:
            raise SettingError("family", self.family, f"choose from {list(FAMILIES)}")
        if not (isinstance(self.level, (int, float)) and np.isfinite(self.level)):
            raise SettingError("level", self.level, "a finite velocity level, rad/s")
        if self.level <= 0.0:
            raise SettingError("level", self.level, "a velocity level above 0 rad/s")
        size = {"slice": SLICE_SIDE**2, "push": len(PUSH_DIRECTIONS)}.get(self.family)
        if not isinstance(self.index, int) or self.index < 0:
            raise SettingError("index", self.index, "a whole number >= 0")
        if size is not None and self.index >= size:
            raise SettingError(
                "index", self.index, f"the {self.family} family has {size} states (0..{size - 1})"
            )
        if self.perturbation not in PERTURBATIONS:
            raise SettingError(
                "perturbation", self.perturbation, f"choose from {list(PERTURBATIONS)}"
            )
        if self.initial_torque not in INITIAL_TORQUES:
            raise SettingError(
                "initial_torque", self.initial_torque, f"choose from {INITIAL_TORQUES}"
            )

    @property
    def key(self) -> str:
        """A unique text key of the case (the results table's first column)."""
        return "|".join(str(value) for value in asdict(self).values())

    @property
    def state_key(self) -> tuple:
        """The post-impact state this case starts from (shared by every controller)."""
        return (self.robot, self.family, self.level, self.index, self.initial_torque)


def nominal_start(row: dict) -> bool:
    """Whether a sweep table's row starts from the nominal post-impact distribution.

    The box family, no perturbation and zero initial torque: the starts every
    basin rate is counted on (any controller, plant and outcome).
    """
    return (
        row["family"] == "box"
        and row["perturbation"] == "nominal"
        and row["initial_torque"] == "zero"
    )


def evenly_spaced(states: list, limit: int | None) -> list:
    """``limit`` of the states spread evenly over the sorted list (every level kept), or all.

    How a study runs a quick subset of a committed table's states, none chosen by hand.
    """
    if limit is None or limit >= len(states):
        return states
    return [states[i * len(states) // limit] for i in range(limit)]


def stratified_fractions(count: int, seed: int) -> np.ndarray:
    """``count`` fractions in [0, 1): one at a seeded random point of each of ``count`` equal parts.

    How a study spreads stop commands or pushes over a step without putting
    them on any grid the method was built on.
    """
    rng = np.random.default_rng(seed)
    return (np.arange(count) + rng.uniform(size=count)) / count
