"""Named initial states for :func:`gaitstop.stabilize` (the CLI's ``--scenario``).

- ``thesis``: §5.4's RABBIT state, q = (1.39, 0.52, −0.69), q̇ = (0.5, −0.8, −1.2).
  With gaitstop's RABBIT parameters K_B alone keeps |F_T/F_N| ≤ 0.15 there (the
  thesis's unpublished inertias differ, and its K_B left the cone).
- ``hard``: the same configuration with q̇ = (−0.97, 1.17, 1.04), found by a seeded
  sweep of post-impact velocities: K_B alone leaves the cone for 55 ms (it slips)
  yet converges when the foot is held, so the switching controller has
  something to do. The notes' "twice the thesis velocities" does not leave the
  cone with these parameters (|F_T/F_N| peaks at 0.275 < μ).
- ``mild``: a small push from the equilibrium, for any robot (0.3 rad/s).
- ``push``: the same with 0.6 rad/s; on the 2-link chain K_B alone leaves the
  cone from there.
"""

from __future__ import annotations

import numpy as np

from gaitstop.errors import SettingError
from gaitstop.model.standing_model import StandingModel, require_model

THESIS_STATE = np.array([1.39, 0.52, -0.69, 0.5, -0.8, -1.2])
HARD_STATE = np.array([1.39, 0.52, -0.69, -0.97, 1.17, 1.04])
SCENARIOS = ("thesis", "hard", "mild", "push")
PUSH_SPEEDS = {"mild": 0.3, "push": 0.6}


def scenario_state(name: str, biped: StandingModel) -> np.ndarray:
    """The initial state of scenario ``name`` for ``biped``.

    ``thesis`` and ``hard`` are RABBIT's (3 links); ``mild`` and ``push`` add
    ±0.3 or ±0.6 rad/s (alternating) to the joint velocities and −0.05 rad to
    q0 at the model's equilibrium.

    Raises
    ------
    SettingError
        Unknown name, or a RABBIT scenario asked of a chain with another link count
        (a ``ValueError`` too).
    """
    biped = require_model(biped)
    if name not in SCENARIOS:
        raise SettingError("scenario", name, f"one of {SCENARIOS}")
    if name in PUSH_SPEEDS:
        n = biped.n_links
        offset = np.zeros(2 * n)
        offset[0] = -0.05
        offset[n:] = PUSH_SPEEDS[name] * (-1.0) ** np.arange(n)
        return biped.equilibrium + offset
    if biped.n_links != 3:
        raise SettingError(
            "scenario", name, f"a 3-link RABBIT state; {biped.name} has {biped.n_links} links"
        )
    return (THESIS_STATE if name == "thesis" else HARD_STATE).copy()
