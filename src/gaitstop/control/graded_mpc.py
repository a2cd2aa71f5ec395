"""The MPC at two margin levels, the level of a run chosen from a plan's evidence.

The MPC plans, and its safety filter holds, a cone tightened for the model's
uncertainty (:func:`~gaitstop.control.margins.uncertainty_margins`). RABBIT's
default (±10 % mass, 0.05 in μ) plans with μ_c 0.23 where the ground's μ is
0.3: that keeps every robust state's recovery on a ground of μ 0.25, and it
loses the states whose only recoveries use the friction between
(``scripts/results/margins_rabbit.md``). One margin cannot do both, so a run
picks its level at reset from the start plan's evidence:

- the **robust** MPC (the settings' uncertainties) when its plan source has a
  plan from x0 inside the robust cone: a recovery that keeps the robust cone
  exists, and the run keeps the robustness the margins buy;
- else the **light** MPC (``light_uncertainty``), from its own plan source's
  plan inside the light cone when there is one, else from the straight line:
  no recovery inside the robust cone was found, so holding it would only
  bend the plan away from the recoveries there are.

Each MPC keeps its own compiled planner and filter (both built at
construction, so no run waits for a compile). The light level is not zero:
with no margin at all the filter holds the GRF on the cone's boundary and
RABBIT's MPC slipped within 10 ms from each of the 7 states tried.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitstop.control.mpc import MPCController, MPCSettings
from gaitstop.control.plan import Plan
from gaitstop.errors import SettingError

ROBUST, LIGHT = "robust", "light"
LEVELS = (ROBUST, LIGHT)
LIGHT_UNCERTAINTY = (0.02, 0.02)
"""(relative mass and inertia error, error of μ) of the light level: on RABBIT μ_c 0.276 and
F_N ≥ 6.7 N, about the oracle's own 5 N inside the true cone."""


def light_settings(
    robust: MPCController, uncertainty: tuple[float, float] = LIGHT_UNCERTAINTY
) -> MPCSettings:
    """The robust MPC's settings with the light level's uncertainties (each at most the
    robust level's own)."""
    settings = robust.settings
    return replace(
        settings,
        mass_uncertainty=min(uncertainty[0], settings.mass_uncertainty),
        friction_uncertainty=min(uncertainty[1], settings.friction_uncertainty),
    )


class GradedMPC:
    """Two MPCs of one robot, at a robust and a light margin level (see the module docstring).

    Parameters
    ----------
    robust, light : MPCController
        The two levels, each with its own plan source (``library``) whose plans keep its
        own cone; the light one's margins no wider than the robust one's.

    Attributes
    ----------
    level : str
        The running level, :data:`ROBUST` or :data:`LIGHT`.
    active : MPCController
        The running level's MPC.
    """

    def __init__(self, robust: MPCController, light: MPCController):
        if robust.library is None:
            raise SettingError("robust", "no plan source", "the level is chosen from its plan")
        if robust.biped is not light.biped:
            raise SettingError("light", "another model", "both levels control the same model")
        if light.margins.friction_coefficient < robust.margins.friction_coefficient:
            raise SettingError(
                "light", light.margins.friction_coefficient, "a cone no tighter than the robust"
            )
        self.robust, self.light = robust, light
        self.biped = robust.biped
        self.active, self.level = robust, ROBUST

    @property
    def mode(self) -> str:
        return self.active.mode

    @property
    def lyapunov(self) -> float:
        return self.active.lyapunov

    @property
    def log(self):
        return self.active.log

    @property
    def planner_time(self) -> float:
        return self.active.planner_time

    @property
    def start_plan(self) -> Plan | None:
        return self.active.start_plan

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> None:
        """Start a run at x0 with actual torques torque0, at the level its plans allow."""
        self.robust.reset(x0, torque0)
        if self.robust.start_plan is not None:
            self.active, self.level = self.robust, ROBUST
            return
        self.light.reset(x0, torque0)
        self.active, self.level = self.light, LIGHT

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The running level's torque command at time t for the measured state x, N m."""
        return self.active.command(t, x)
