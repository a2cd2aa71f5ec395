"""A planned stopping step checked where its plan does not look: between the plan's points.

The stopping step's NLP (:mod:`gaitstop.termination.stopping_step`) keeps the
cone at its Simpson points only; between them the torques of a short step
can swing (measured: 50 N m within 2 ms of RABBIT's stop from 0.6 m/s, the
GRF 1.75 N outside the cone). A stop is therefore simulated (the HZD
controller on the pinned walker, the two-feet touchdown) before it is used,
and one that falls, whose GRF leaves the cone at any sample or whose
touchdown impulse leaves it is refused like an infeasible one, both at a
stop command and in the stop table.
"""

from __future__ import annotations

import numpy as np

from gaitstop.errors import StepFailureError
from gaitstop.termination.slowing import step_margin
from gaitstop.termination.stopping_impact import StoppingImpact
from gaitstop.termination.stopping_step import StoppingPlan
from gaitstop.walking.hzd.controller import HZDController, HZDGains
from gaitstop.walking.hzd.hybrid_simulation import StepResult, simulate_step
from gaitstop.walking.model.walker import Walker


def stopping_step(
    walker: Walker, plan: StoppingPlan, gains: HZDGains, x_c: np.ndarray, time_step: float
) -> StepResult:
    """The stopping step of ``plan`` simulated from ``x_c`` with the walking gait's ``gains``.

    Parameters
    ----------
    walker : Walker
    plan : StoppingPlan
        A feasible plan from ``x_c``.
    gains : HZDGains
        The HZD controller's gains (the walking gait's).
    x_c : numpy.ndarray
        The walker's state at the stop, where the plan starts.
    time_step : float
        RK4 step, s.

    Returns
    -------
    StepResult
        Ending at the two-feet touchdown.

    Raises
    ------
    StepFailureError
        The step falls or never touches down.
    """
    return simulate_step(
        HZDController(walker, plan.constraints, gains),
        x_c,
        impact_map=StoppingImpact(walker),
        time_step=time_step,
    )


def checked_stopping_step(
    walker: Walker, plan: StoppingPlan, gains: HZDGains, x_c: np.ndarray, time_step: float
) -> tuple[StepResult | None, str | None]:
    """The plan's stopping step simulated, and why it is refused (None: it is not).

    Parameters are :func:`stopping_step`'s.

    Returns
    -------
    step : StepResult or None
        None when the step falls.
    refusal : str or None
        "its stopping step falls (…)", "… leaves the cone by … N between the
        plan's points" or "… lands outside the cone"; None when every sample's
        GRF and the touchdown impulse are inside the walker's cone.
    """
    try:
        step = stopping_step(walker, plan, gains, x_c, time_step)
    except StepFailureError as failure:
        return None, f"its stopping step falls ({failure.reason})"
    margin = step_margin(step, walker.grf, walker.friction_cone)
    if margin <= 0.0:
        return (
            step,
            f"its stopping step leaves the cone by {-margin:.2f} N between the plan's points",
        )
    return step, None
