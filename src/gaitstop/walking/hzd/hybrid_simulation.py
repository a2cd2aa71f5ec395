"""Simulate the closed-loop walker step by step: single support, then the impact.

A step runs a fixed-step RK4 of ``ẋ = f(x) + g(x) u(x)`` until the swing foot
crosses the ground downwards after a minimum phase fraction; the crossing is
located within the last RK4 step by Brent's method on the step length, then
the impact map gives the next step's initial state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from gaitstop.errors import StepFailureError
from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.model.impact import ImpactMap, ImpactResult
from gaitstop.walking.model.push import WalkingPush

MIN_PHASE = 0.5
"""Touchdowns count only after this phase fraction s (the lift-off at s = 0 is not one)."""
SCUFF_DEPTH = 1e-4
"""m: a swing foot this far below the ground before MIN_PHASE is a failed step."""


@dataclass(frozen=True)
class StepResult:
    """One simulated step.

    Attributes
    ----------
    times : numpy.ndarray
        (N,), s, from 0 at the step's start to the touchdown.
    states : numpy.ndarray
        (N, 2n), the last one at touchdown (x⁻).
    torques : numpy.ndarray
        (N, n − 1), the controller's torque at each state, N m.
    impact : ImpactResult
        The impact at the touchdown; ``impact.state`` starts the next step.
    hip_forces : numpy.ndarray or None
        (N, 2), a push's force on the hip over the RK4 step from each sample, N
        (None: no push in the step).
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    impact: ImpactResult
    hip_forces: np.ndarray | None = None

    def hip_force(self, index: int) -> np.ndarray | None:
        """The push's force on the hip from sample ``index`` on (None: none)."""
        if self.hip_forces is None or not np.any(self.hip_forces[index]):
            return None
        return self.hip_forces[index]

    @property
    def duration(self) -> float:
        """Step duration, s."""
        return float(self.times[-1])


def rk4_step(dynamics, x: np.ndarray, step: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``ẋ = dynamics(x)`` of length ``step`` (s)."""
    k1 = dynamics(x)
    k2 = dynamics(x + 0.5 * step * k1)
    k3 = dynamics(x + 0.5 * step * k2)
    k4 = dynamics(x + step * k3)
    return x + step / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def simulate_step(
    controller: HZDController,
    x0: np.ndarray,
    *,
    impact_map: ImpactMap | None = None,
    time_step: float = 1e-3,
    max_duration: float = 3.0,
    push: WalkingPush | None = None,
    start: float = 0.0,
) -> StepResult:
    """Simulate one step of the closed loop from the post-impact state ``x0``.

    Parameters
    ----------
    controller : HZDController
        Its walker is the plant, its virtual constraints give the phase fraction.
    x0 : numpy.ndarray
        (2n,) state at the start of the step.
    impact_map : ImpactMap, optional
        Reused across steps to save building it.
    time_step : float
        RK4 step, s.
    max_duration : float
        s; no touchdown by then is a failure.
    push : WalkingPush, optional
        A push on the hip; its force over each RK4 step is the one at the
        step's start (on the walk's clock).
    start : float
        s of the walk at this step's start (the push's clock).

    Returns
    -------
    StepResult

    Raises
    ------
    StepFailureError
        The hip falls below half its standing height, the swing foot scuffs
        the ground before ``MIN_PHASE``, the state diverges, or no touchdown
        within ``max_duration``.
    """
    walker = controller.walker
    impact_map = ImpactMap(walker) if impact_map is None else impact_map
    n = walker.n_links
    x = walker.check_state(x0, "x0")
    hip_floor = 0.5 * walker.hip_position(np.zeros(n))[1]

    hip_force = None

    def closed_loop(state: np.ndarray) -> np.ndarray:
        return walker.dynamics(state, controller(state), hip_force)

    def height(state: np.ndarray) -> float:
        return float(walker.swing_foot_position(state[:n])[1])

    times, states, torques, forces = [0.0], [x], [controller(x)], []
    time, previous_height = 0.0, height(x)
    while time < max_duration:
        if push is not None:
            hip_force = push.hip_force(start + time)
            forces.append(np.zeros(2) if hip_force is None else hip_force)
        begin = x
        x = rk4_step(closed_loop, begin, time_step)
        if not np.all(np.isfinite(x)):
            raise StepFailureError(time, "the state diverged")
        current_height = height(x)
        phase = controller.constraints.phase_fraction(x[:n])
        if phase >= MIN_PHASE and current_height < 0.0 <= previous_height:
            fraction = brentq(
                lambda tau, begin=begin: height(rk4_step(closed_loop, begin, tau)),
                0.0,
                time_step,
                xtol=1e-15,
                rtol=1e-15,
            )
            x = rk4_step(closed_loop, begin, fraction)
            times.append(time + fraction)
            states.append(x)
            torques.append(controller(x))
            if push is not None:
                forces.append(np.zeros(2))  # the touchdown: the step is over
            pushed = push is not None and bool(np.any(forces))
            return StepResult(
                times=np.array(times),
                states=np.array(states),
                torques=np.array(torques),
                impact=impact_map(x),
                hip_forces=np.array(forces) if pushed else None,
            )
        time += time_step
        if phase < MIN_PHASE and current_height < -SCUFF_DEPTH:
            raise StepFailureError(time, f"the swing foot scuffs the ground at s = {phase:.3f}")
        if walker.hip_position(x[:n])[1] < hip_floor:
            raise StepFailureError(time, "the hip fell below half its standing height")
        times.append(time)
        states.append(x)
        torques.append(controller(x))
        previous_height = current_height
    raise StepFailureError(time, f"no touchdown within {max_duration} s")


def simulate_walk(
    controller: HZDController, x0: np.ndarray, steps: int, *, time_step: float = 1e-3
) -> list[StepResult]:
    """Simulate ``steps`` consecutive steps from the post-impact state ``x0``."""
    impact_map = ImpactMap(controller.walker)
    results, x = [], x0
    for _ in range(steps):
        results.append(simulate_step(controller, x, impact_map=impact_map, time_step=time_step))
        x = results[-1].impact.state
    return results
