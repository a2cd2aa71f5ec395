"""Seeded post-impact states: where a walker's stopping step leaves the standing chain.

After the swing foot lands next to the stance foot the chain is near its
double-support posture and still moving. Per robot, a configuration box
around that posture and a velocity level L give the distribution:

- ``"box"`` states: q uniform in the box; every velocity component ±L, its
  sign uniform (so ‖q̇‖ = L √n);
- ``"slice"`` states: a grid over the 2-D slice (q̇0, q̇1) ∈ [−L, L]² at the
  box's centre, the other velocities zero (for success maps);
- ``"push"``: the standard push of the robot study, both ways: x* with the
  top joint turning so that the centre of mass moves horizontally at L m/s
  per metre of its height, forward (index 0) or backward (index 1)
  (:func:`standard_push`); a robot's push family is these two at the levels
  :data:`PUSH_LEVELS`, started with the actuators holding u*;
- ``"nudged"`` states: each ``"box"`` state moved by :data:`NUDGE` along a
  seeded unit direction, to find outcomes on a knife edge (a run whose
  outcome changes under so small a change of x0 is chaotic there).

State ``index`` of a level is drawn from its own generator seeded by
``(seed, level in mrad/s, index)``: adding states never changes earlier ones,
so every figure can be regenerated and a sweep resumed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.standing_model import StandingModel

FAMILIES = ("box", "slice", "push", "nudged")
NUDGE = 1e-6
"""‖x0 − x0_box‖ of a ``"nudged"`` state (rad and rad/s)."""
SLICE_SIDE = 9
"""Grid points per side of a velocity slice (index < SLICE_SIDE²)."""
PUSH_DIRECTIONS = (1.0, -1.0)
"""Sign of the push of each index of the ``"push"`` family: forward, backward."""
PUSH_LEVELS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
"""m/s of centre of mass speed per metre of its height: a robot's push family."""


@dataclass(frozen=True)
class PostImpactBox:
    """Configurations after the stopping step's impact: ``lower ≤ q ≤ upper`` (rad)."""

    lower: tuple
    upper: tuple

    @property
    def centre(self) -> np.ndarray:
        """The box's centre (rad)."""
        return 0.5 * (np.asarray(self.lower) + np.asarray(self.upper))


RABBIT_BOX = PostImpactBox(lower=(1.3, -0.2, -0.8), upper=(1.7, 0.6, 0.3))
"""RABBIT's legs-together chain (notes §8): the box of the outside measurements."""


def post_impact_box(biped: StandingModel) -> PostImpactBox:
    """The configuration box of ``biped``.

    RABBIT's (``rabbit``, ``rabbit5``) is :data:`RABBIT_BOX`; any other robot
    gets q* ± (0.15 rad on the pivot, 0.3 rad on each joint).
    """
    if biped.name in ("rabbit", "rabbit5") and biped.n_links == 3:
        return RABBIT_BOX
    q_star = biped.equilibrium[: biped.n_links]
    spread = np.full(biped.n_links, 0.3)
    spread[0] = 0.15
    return PostImpactBox(tuple(q_star - spread), tuple(q_star + spread))


def post_impact_state(
    biped: StandingModel, level: float, index: int, *, family: str = "box", seed: int = 0
) -> np.ndarray:
    """State ``index`` of the post-impact distribution of ``biped`` at velocity level ``level``.

    Parameters
    ----------
    biped : StandingModel
    level : float
        Velocity level L, rad/s (> 0).
    index : int
        Which state (≥ 0; < SLICE_SIDE² for a slice).
    family : str
        ``"box"``, ``"slice"``, ``"push"`` or ``"nudged"`` (see the module docstring).
    seed : int
        Seed of the whole distribution.

    Returns
    -------
    numpy.ndarray
        x0 = (q, q̇), shape (2n,).

    Raises
    ------
    SettingError
        A non-positive level, a negative index, an unknown family.
    """
    if not (np.isfinite(level) and level > 0.0):
        raise SettingError("level", level, "velocity level must be finite and > 0 rad/s")
    if family not in FAMILIES:
        raise SettingError("family", family, f"choose from {FAMILIES}")
    if int(index) != index or index < 0:
        raise SettingError("index", index, "a whole number >= 0")
    n = biped.n_links
    if family == "push":
        if index >= len(PUSH_DIRECTIONS):
            raise SettingError("index", index, "the push family has two states: 0 forward, 1 back")
        return standard_push(biped, PUSH_DIRECTIONS[index] * level)
    box = post_impact_box(biped)
    if family == "slice":
        if index >= SLICE_SIDE**2:
            raise SettingError("index", index, f"a slice has {SLICE_SIDE**2} states")
        grid = np.linspace(-level, level, SLICE_SIDE)
        velocity = np.zeros(n)
        velocity[0], velocity[1] = grid[index % SLICE_SIDE], grid[index // SLICE_SIDE]
        return np.concatenate([box.centre, velocity])
    rng = np.random.default_rng((seed, int(round(1e3 * level)), int(index)))
    q = rng.uniform(box.lower, box.upper)
    signs = rng.choice((-1.0, 1.0), size=n)
    x0 = np.concatenate([q, level * signs])
    if family == "nudged":
        direction = rng.standard_normal(2 * n)  # drawn after the box state: it is unchanged
        x0 = x0 + NUDGE * direction / np.linalg.norm(direction)
    return x0


def standard_push(biped: StandingModel, speed_per_metre: float = 0.1) -> np.ndarray:
    """x* with a velocity on the top joint giving the centre of mass a horizontal speed.

    The speed is ``speed_per_metre`` × the centre of mass height at x* (m/s),
    so robots of every size get the same push in their own proportions; a
    negative ``speed_per_metre`` pushes backwards.
    """
    n = biped.n_links
    x0 = biped.equilibrium.copy()
    jacobian = biped.com_jacobian(x0[:n])
    height = float(biped.com(x0[:n])[1])
    x0[2 * n - 1] = speed_per_metre * height / jacobian[0, n - 1]
    return x0


LIBRARY_PUSHES = (-0.2, -0.15, -0.1, -0.05, 0.05, 0.1, 0.15, 0.2)
"""Push speeds of a recovery library, per metre of height, both ways."""


def library_states(
    biped: StandingModel,
    levels: Sequence[float],
    states_per_level: int,
    pushes: Sequence[float] = LIBRARY_PUSHES,
    seed: int = 1,
) -> list[np.ndarray]:
    """The states a recovery library is built from: post-impact states and pushes.

    ``states_per_level`` box states of each velocity level, drawn with
    ``seed`` (the sweeps draw seed 0, so by default a sweep's states are not
    in the library), then :func:`standard_push` at each of ``pushes``.
    """
    if states_per_level < 0:
        raise SettingError("states", states_per_level, "at least 0 per level")
    states = [
        post_impact_state(biped, level, index, seed=seed)
        for level in levels
        for index in range(states_per_level)
    ]
    return states + [standard_push(biped, speed) for speed in pushes]
