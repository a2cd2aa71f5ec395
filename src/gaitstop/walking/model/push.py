"""A push while walking: a horizontal force pulse on the hip.

The disturbance of the termination study's disturbed walks (issue 24): a
force ``impulse / duration`` along the walking direction on the hip (the
torso's joint with the legs), held for ``duration`` from ``time`` into the
walk. A pulse rather than an instantaneous velocity jump: over a pulse the
stance foot's reaction stays a force the friction cone judges sample by
sample, as for any other force (an instantaneous push asks the pinned foot
for an impulse that is tensile for half the directions at any phase).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.numbers import is_real

MAX_PUSH_DURATION = 0.5
"""s: a longer pulse is a steady force, not a push."""


@dataclass(frozen=True)
class WalkingPush:
    """A horizontal force pulse on the hip.

    Attributes
    ----------
    time : float
        Its start, s from the walk's start.
    impulse : float
        N s along the walking direction (negative: backwards).
    duration : float
        s, in (0, :data:`MAX_PUSH_DURATION`].
    """

    time: float
    impulse: float
    duration: float = 0.1

    def __post_init__(self):
        for name in ("time", "impulse", "duration"):
            value = getattr(self, name)
            if not (is_real(value) and np.isfinite(value)):
                raise SettingError(f"push {name}", value, "a finite number")
        if self.time < 0.0:
            raise SettingError("push time", self.time, "s from the walk's start, >= 0")
        if not 0.0 < self.duration <= MAX_PUSH_DURATION:
            raise SettingError("push duration", self.duration, f"in (0, {MAX_PUSH_DURATION}] s")

    @property
    def end(self) -> float:
        """s from the walk's start when the force stops."""
        return self.time + self.duration

    def hip_force(self, t: float) -> np.ndarray | None:
        """The force (F_x, F_z) on the hip at ``t`` s into the walk, N (None: no push then)."""
        if self.time <= t < self.end:
            return np.array([self.impulse / self.duration, 0.0])
        return None
