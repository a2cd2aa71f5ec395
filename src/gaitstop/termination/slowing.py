"""Slowing down before a stop: the next walking step chosen inside the friction cone.

A walker told to stop that cannot stop in this step walks another. Walking
on at its own gait keeps its speed; switching straight to a slower gait is a
transient of the HZD controller that the cone may not allow (RABBIT's
0.6 → 0.4 m/s leaves it by 82 N), and so may walking the slower gait while
the walker is still faster than that gait's orbit: the zero dynamics sheds
energy only at the impacts (δ² ≈ 0.7 per step), and a gait's constraints
walked too fast push the GRF out of the cone before touchdown (measured:
3.4 N at the end of RABBIT's second 0.4 m/s step after a 0.6 → 0.4 blend).

So each such step is checked one step ahead. A landing step planned onto a
slower gait's touchdown (:mod:`gaitstop.termination.landing_step`) is taken
first when one is admissible: the one landing nearest its target's orbit.
Without one the plan is the earlier one:
at the first extra step from the walking gait, one step on the blend
half-way to the gait :data:`SLOWING_DROP` slower, then that gait (RABBIT's
0.8 → 0.6 and 0.6 → 0.4 blends stay in the cone). The planned step and the
candidates — the walker's own constraints, and for every built-in gait no
faster than the walking speed its constraints and the blend half-way to
them — are simulated from the step's start; a step is admissible when its
GRF stays inside the cone by :data:`SLOWING_MARGIN` of the weight at every
instant and its impact is admissible. The planned step is walked when it is
admissible; else the admissible candidate with the most margin among those
that leave the hip slower after their impact than it starts (choosing the
slowest instead walked RABBIT into states from which every next step left
the cone); without one the slowest admissible one, without any the one
leaving the cone least (the stop's success check reports it). A candidate
that falls (no touchdown, a scuff) is not one. Choosing the safest slower
step at every step, not only where the plan fails, slowed RABBIT from
0.8 m/s by only 0.04 m/s a step: no stop within 8 extra steps.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from gaitstop.contact.friction_cone import FrictionCone
from gaitstop.errors import StepFailureError
from gaitstop.termination.result import impulse_margin
from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.gait import SPEED_TOLERANCE, Gait
from gaitstop.walking.hzd.hybrid_simulation import StepResult
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.model.walker import Walker

SLOWING_DROP = 0.2
"""m/s: the planned slowing heads for the fastest built-in gait at least this much slower."""
SLOWING_MARGIN = 0.01
"""Least distance of a slowing step's GRF to the cone's boundary, per unit weight."""
ORBIT_DIGITS = 3
"""A landing within 10⁻³ of its target's orbit energy counts as landing on the orbit."""
BLEND_SHARE = 0.5
"""How far a blended candidate goes from the walker's constraints to a slower gait's."""


def blend(
    faster: VirtualConstraints, slower: VirtualConstraints, share: float = BLEND_SHARE
) -> VirtualConstraints:
    """The constraints ``share`` of the way from ``faster`` to ``slower`` (coefficients, θ⁺, θ⁻)."""
    return VirtualConstraints(
        (1 - share) * faster.coefficients + share * slower.coefficients,
        (1 - share) * faster.theta_plus + share * slower.theta_plus,
        (1 - share) * faster.theta_minus + share * slower.theta_minus,
        faster.phase_coefficients,
    )


@dataclass(frozen=True)
class SlowingStep:
    """The step a slowing walker walks next.

    Attributes
    ----------
    walked : Gait
        The gait whose constraints (and gains) the step walks.
    target : Gait
        The gait the walker heads for afterwards (the next step's default).
    controller : HZDController
        The step's controller, its constraints started at the step's start.
    step : StepResult
        The simulated step.
    margin : float
        Least distance of its GRF to the cone's boundary over the step, N.
    speed : float
        The hip's forward velocity right after its impact, m/s.
    excess : float
        A landing step's touchdown energy above its target's orbit, relative
        (ζ⁻/ζ⁻* − 1: 0 lands on the orbit itself); 0 for the other steps.
    """

    walked: Gait
    target: Gait
    controller: HZDController
    step: StepResult
    margin: float
    speed: float
    excess: float = 0.0

    @classmethod
    def measured(
        cls,
        walker: Walker,
        walked: Gait,
        target: Gait,
        controller: HZDController,
        step: StepResult,
        excess: float = 0.0,
    ) -> SlowingStep:
        """The simulated ``step`` with its cone margin and its hip speed after the impact."""
        margin = step_margin(step, walker.grf, walker.friction_cone)
        speed = hip_speed(walker, step.impact.state)
        return cls(walked, target, controller, step, margin, speed, excess)

    def admissible(self, weight: float, mu: float) -> bool:
        """Whether the step keeps its GRF inside the cone by :data:`SLOWING_MARGIN` of
        ``weight`` (N) and its impulse inside the cone of friction coefficient ``mu``."""
        return self.margin >= SLOWING_MARGIN * weight and impulse_margin(self.step.impact, mu) > 0


def step_margin(step: StepResult, grf: Callable, cone: FrictionCone) -> float:
    """Least distance of a simulated step's GRF to ``cone``'s boundary over its samples, N.

    ``grf(x, u, hip_force)`` is the walker's stance GRF (:meth:`Walker.grf`).
    """
    return min(
        cone.margin(grf(x, u, step.hip_force(index)))
        for index, (x, u) in enumerate(zip(step.states, step.torques))
    )


def hip_speed(walker: Walker, x: np.ndarray) -> float:
    """The hip's forward velocity at ``x`` (m/s)."""
    n = walker.n_links
    return float((walker.hip_jacobian(x[:n]) @ x[n:])[0])


def candidate_steps(
    walker: Walker,
    x: np.ndarray,
    current: Gait,
    gaits: Sequence[Gait],
    simulate: Callable[[HZDController, np.ndarray], StepResult],
    walked_on: tuple[HZDController, StepResult] | None = None,
) -> list[SlowingStep]:
    """Every candidate step from ``x``, simulated (``current``'s reused from ``walked_on``).

    Parameters are :func:`slowing_step`'s.

    Returns
    -------
    list of SlowingStep
        The walker's own gait ``current`` first, then for each other gait of
        ``gaits`` the blend half-way to it and the gait itself; those that
        fall are left out.
    """
    candidates = [(current, current)]
    others = (g for g in gaits if abs(g.target_speed - current.target_speed) > SPEED_TOLERANCE)
    for gait in others:
        halfway = replace(gait, constraints=blend(current.constraints, gait.constraints))
        candidates += [(halfway, gait), (gait, gait)]
    simulated = []
    for walked, target in candidates:
        if walked is current and walked_on is not None:
            controller, step = walked_on
        else:
            controller = HZDController(walker, walked.constraints.started_at(x), walked.gains)
            try:
                step = simulate(controller, x)
            except StepFailureError:
                continue
        simulated.append(SlowingStep.measured(walker, walked, target, controller, step))
    return simulated


def slowing_step(
    walker: Walker,
    x: np.ndarray,
    current: Gait,
    gaits: Sequence[Gait],
    simulate: Callable[[HZDController, np.ndarray], StepResult],
    heading: Gait | None = None,
    walked_on: tuple[HZDController, StepResult] | None = None,
    landings: Sequence[SlowingStep] = (),
) -> SlowingStep:
    """The next step of a walker slowing down from ``x`` (a step's start).

    The admissible landing step (``landings``) that lands nearest its
    target's orbit (least :attr:`SlowingStep.excess`; of those on an orbit,
    the slowest gait's), when there is one. Else the planned step when it is admissible:
    ``current`` walked on, or, with ``heading``, the blend half-way from
    ``current`` to it. Else the admissible candidate with the most margin
    among those that leave the hip slower than it starts; else the slowest
    admissible one; else the one leaving the cone least.

    Parameters
    ----------
    walker : Walker
    x : numpy.ndarray
        The post-impact state the step starts from.
    current : Gait
        The gait the walker walks now.
    gaits : sequence of Gait
        The gaits it may head for: the walking gait and the slower ones.
    simulate : callable
        ``simulate(controller, x) -> StepResult``: one step of the walk from ``x``.
    heading : Gait, optional
        A slower gait of ``gaits`` the plan changes to (one blended step, then that gait).
    walked_on : (HZDController, StepResult), optional
        ``current``'s controller and step from ``x`` when already simulated (not again).
    landings : sequence of SlowingStep
        Landing steps from ``x`` onto slower gaits' surfaces, simulated
        (:func:`~gaitstop.termination.landing_step.landing_steps`).

    Returns
    -------
    SlowingStep

    Raises
    ------
    StepFailureError
        Every candidate falls (the walker's own constraints too).
    """
    weight, mu = walker.total_mass * walker.gravity, walker.friction_cone.mu
    landed = [s for s in landings if s.admissible(weight, mu)]
    if landed:
        return min(landed, key=lambda s: (round(s.excess, ORBIT_DIGITS), s.target.target_speed))
    simulated = candidate_steps(walker, x, current, gaits, simulate, walked_on)
    if not simulated:
        raise StepFailureError(0.0, "every slowing step falls")
    planned = [s for s in simulated if _is_planned(s, current, heading)]
    if planned and planned[0].admissible(weight, mu):
        return planned[0]
    admissible = [s for s in simulated if s.admissible(weight, mu)]
    start_speed = hip_speed(walker, x)
    slower = [s for s in admissible if s.speed < start_speed]
    if slower:
        return max(slower, key=lambda s: s.margin)
    if admissible:
        return min(admissible, key=lambda s: s.speed)
    return max(simulated, key=lambda s: s.margin)


def _is_planned(candidate: SlowingStep, current: Gait, heading: Gait | None) -> bool:
    """Whether ``candidate`` is the planned step: ``current`` on, or the blend to ``heading``."""
    if heading is None:
        return candidate.walked is current
    blended = candidate.walked is not candidate.target
    return blended and abs(candidate.target.target_speed - heading.target_speed) <= SPEED_TOLERANCE
