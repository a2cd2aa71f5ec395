"""A slowing step that lands on a slower gait's surface, as slowly as the cone allows.

A walker too fast to stop sheds speed only by its steps. Walking a slower
gait's constraints from a faster state sheds it at the impacts alone, by the
gait's δ² per step (RABBIT from 0.8 m/s: its hip still at 0.78 m/s after
eight steps towards the 0.6 m/s gait). A landing step is planned instead:
Bézier constraints of their own from the step's start (no jump there,
:mod:`gaitstop.termination.step_transcription`) that end on the target gait's
touchdown, its configuration q⁻ and the direction of its velocity (α_M and
α_{M−1} from the gait's h(θ⁻) and h'(θ⁻), θ_g = θ⁻), with ζ⁻ = σ⁻²/2 as low
as the step allows, down to the gait's own ζ⁻*. Its impact is then the
gait's impact scaled by θ̇⁻: the impulse keeps the gait's ratio F_T/F_N
(inside the cone), the old stance foot lifts, and the walker starts its next
step on the gait's surface, faster than its orbit by at most what the cone
allowed this step to shed. Through the step the stance GRF keeps the cone
with the stopping step's margin at the Simpson points and twice the
slowing steps' distance from its boundary (:data:`POINT_MARGIN_FACTOR`), the
torques, torso and knees their bounds, the swing foot the gaits' clearance.

Which landing (:func:`~gaitstop.termination.slowing.slowing_step`): the one
nearest its target's orbit, the slowest gait's of those on one. Measured on
RABBIT from the 0.8 m/s gait's fixed point (hip 0.97 m/s): a landing reaches
a slower gait's orbit exactly one 0.1 m/s gait down only (0.8 → 0.7,
0.6 → 0.5); onto the 0.3 m/s gait's surface it leaves the hip slowest
(0.74 m/s; a blended step towards 0.6 m/s: 0.92) but at 3.6 times that
orbit's energy, on short steps that shed little at their impacts.
``walk_to_stop("rabbit5", 0.8, stop_at=0.9)`` stopped after 6 extra steps
taking the slowest hip each time (0.97, 0.74, 0.68, 0.63, 0.57, 0.52 m/s),
after 4 descending orbit by orbit (0.97, 0.87, 0.77, 0.65 m/s); from 0.6 m/s
after 2 either way (before landing steps: none within 8 from 0.8 m/s).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace

import casadi as ca
import numpy as np

from gaitstop.errors import StepFailureError
from gaitstop.termination.slowing import SLOWING_MARGIN, SlowingStep
from gaitstop.termination.step_transcription import (
    ConstraintList,
    StepStart,
    sample_step,
    start_parameters,
)
from gaitstop.termination.stopping_step import ACCEPTED, StoppingSpec
from gaitstop.walking.hzd.controller import HZDController
from gaitstop.walking.hzd.gait import Gait
from gaitstop.walking.hzd.gait_optimisation import GaitSpec
from gaitstop.walking.hzd.hybrid_simulation import StepResult
from gaitstop.walking.hzd.virtual_constraints import VirtualConstraints
from gaitstop.walking.hzd.zero_dynamics import ZeroDynamics
from gaitstop.walking.model.walker import Walker

LANDING_CLEARANCE = next(f.default for f in fields(GaitSpec) if f.name == "clearance")
"""m: the swing foot's mid-step clearance of a landing step, the gaits' own."""
POINT_MARGIN_FACTOR = 2.0
"""The GRF's distance to the cone's boundary at the NLP's points, in multiples of the
simulated step's check (:data:`~gaitstop.termination.slowing.SLOWING_MARGIN` of the weight):
between the points and under the controller's tracking it is less (kept at once: 1.0 left
RABBIT's simulated landings on that bound to 1e-3 N)."""


@dataclass(frozen=True)
class LandingPlan:
    """A landing step onto a gait's surface and what it predicts.

    Attributes
    ----------
    constraints : VirtualConstraints
        θ⁺ = θ_c (the step's start), θ⁻ = the target gait's θ⁻.
    target : Gait
    feasible : bool
        IPOPT converged: the landing exists from the start.
    status : str
        IPOPT's return status.
    iterations : int
    solve_time : float
        Wall time of the solve, s.
    duration : float
        The step's duration on the zero dynamics, s.
    touchdown_energy : float
        ζ⁻ = σ⁻²/2 at the touchdown (kg² m⁴ s⁻²).
    orbit_energy : float
        The target gait's own ζ⁻* on its orbit (the landing's floor).
    """

    constraints: VirtualConstraints
    target: Gait
    feasible: bool
    status: str
    iterations: int
    solve_time: float
    duration: float
    touchdown_energy: float
    orbit_energy: float


class LandingPlanner:
    """The landing-step NLP of a walker, built once and solved for each start and target gait.

    Parameters
    ----------
    walker : Walker
    spec : StoppingSpec, optional
        The stopping step's degree, grid, margins and bounds (its touchdown,
        capture and hand-over terms do not apply).
    """

    def __init__(self, walker: Walker, spec: StoppingSpec | None = None):
        self.walker = walker
        self.spec = StoppingSpec() if spec is None else spec
        self._orbit_energies: dict[float, float] = {}
        self._build()

    def _build(self) -> None:
        walker, spec = self.walker, self.spec
        inputs, degree = walker.n_links - 1, spec.degree
        begin = StepStart.symbols(inputs)
        target = ca.SX.sym("target", 2 * inputs + 2)
        end, end_slope = target[:inputs], target[inputs : 2 * inputs]
        theta_g, floor = target[2 * inputs], target[2 * inputs + 1]
        decision = ca.SX.sym("w", (degree - 4) * inputs)
        before_end = end - end_slope * (theta_g - begin.theta_c) / degree
        alpha = ca.horzcat(
            *begin.first_coefficients(theta_g, degree),
            ca.reshape(decision, inputs, degree - 4),
            before_end,
            end,
        )
        step = sample_step(
            ZeroDynamics(walker, degree),
            ca.vec(alpha),
            begin.theta_c,
            theta_g,
            begin.zeta_c,
            spec.intervals,
        )
        touchdown_energy = step.zeta[-1]

        constraints = ConstraintList()
        knee_sign = ca.SX.sym("knee_sign")
        cone = walker.friction_cone
        constraints.add(theta_g - begin.theta_c, 0.02, np.inf)
        constraints.add_walking_bounds(walker, step, begin.sign, knee_sign, spec)
        constraints.add_cone(
            step.grf,
            cone.mu - spec.friction_margin,
            spec.min_normal_force,
            cone.f_max - spec.normal_force_margin,
        )
        weight = walker.total_mass * walker.gravity
        distance = POINT_MARGIN_FACTOR * SLOWING_MARGIN * weight
        constraints.add_cone_distance(step.grf, cone.mu, distance)
        constraints.add_clearance(step, LANDING_CLEARANCE)
        constraints.add(touchdown_energy - floor, 0.0, np.inf)
        constraints.add(step.duration, 0.0, spec.max_duration)
        cost = touchdown_energy / floor + spec.effort_weight * step.effort
        parameters = ca.vertcat(begin.parameters, knee_sign, target)
        self._solver, self._lower, self._upper = constraints.solver(
            "landing_step", decision, parameters, cost, spec.max_iterations
        )
        self._report = ca.Function(
            "report", [decision, parameters], [alpha, step.duration, touchdown_energy]
        )

    def orbit_energy(self, gait: Gait) -> float:
        """ζ⁻* of ``gait``'s orbit (its restricted Poincaré map's fixed point)."""
        key = gait.target_speed
        if key not in self._orbit_energies:
            constraints = gait.constraints
            dynamics = ZeroDynamics(self.walker, constraints.degree)
            energy = dynamics.restricted_fixed_point(
                constraints.coefficients, constraints.theta_minus
            )[0]
            self._orbit_energies[key] = float(energy)
        return self._orbit_energies[key]

    def plan(self, x_c: np.ndarray, walking: VirtualConstraints, target: Gait) -> LandingPlan:
        """Solve for the landing step onto ``target``'s surface from ``x_c``.

        Parameters
        ----------
        x_c : numpy.ndarray
            The walker's state where the step starts (2n), in single support.
        walking : VirtualConstraints
            The walking constraints in force there (their curvature continues).
        target : Gait
            The gait whose touchdown the step ends on.

        Returns
        -------
        LandingPlan
            ``feasible`` False when IPOPT finds no such step.
        """
        walker, degree = self.walker, self.spec.degree
        x_c = walker.check_state(x_c, "x_c")
        theta_c = walker.phase(x_c[: walker.n_links])
        ending = target.constraints
        theta_g = ending.theta_minus
        floor = self.orbit_energy(target)
        parameters = np.concatenate(
            [
                start_parameters(walker, x_c, walking),
                ending.desired(theta_g, 0),
                ending.desired(theta_g, 1),
                [theta_g, floor],
            ]
        )
        fractions = np.arange(3, degree - 1) / degree
        phases = theta_c + fractions * (theta_g - theta_c)
        guess = np.column_stack(
            [
                (1.0 - share) * walking.desired(phase, 0) + share * ending.desired(phase, 0)
                for share, phase in zip(fractions, phases)
            ]
        )
        started = time.perf_counter()
        result = self._solver(
            x0=guess.reshape(-1, order="F"), p=parameters, lbg=self._lower, ubg=self._upper
        )
        solve_time = time.perf_counter() - started
        stats = self._solver.stats()
        alpha, duration, energy = (
            np.array(value) for value in self._report(np.array(result["x"]).ravel(), parameters)
        )
        return LandingPlan(
            constraints=VirtualConstraints(
                coefficients=alpha,
                theta_plus=theta_c,
                theta_minus=float(theta_g),
                phase_coefficients=walker.phase_coefficients.copy(),
            ),
            target=target,
            feasible=stats["return_status"] in ACCEPTED,
            status=str(stats["return_status"]),
            iterations=int(stats["iter_count"]),
            solve_time=solve_time,
            duration=duration.item(),
            touchdown_energy=energy.item(),
            orbit_energy=floor,
        )


def landing_steps(
    planner: LandingPlanner,
    x: np.ndarray,
    walking: VirtualConstraints,
    current: Gait,
    gaits: Sequence[Gait],
    simulate: Callable[[HZDController, np.ndarray], StepResult],
) -> list[SlowingStep]:
    """The landing steps from ``x`` onto each gait of ``gaits``, planned and simulated.

    Parameters
    ----------
    planner : LandingPlanner
    x : numpy.ndarray
        The post-impact state the step starts from.
    walking : VirtualConstraints
        The constraints in force at ``x`` (the walker's gait started there).
    current : Gait
        The walker's gait (its gains track the landing step).
    gaits : sequence of Gait
        The gaits whose surfaces the step may land on.
    simulate : callable
        ``simulate(controller, x) -> StepResult``: one step of the walk from ``x``.

    Returns
    -------
    list of SlowingStep
        One per feasible landing that does not fall in simulation; ``walked``
        is the target gait with the landing's constraints and ``current``'s
        gains, ``target`` the gait itself.
    """
    walker = planner.walker
    steps = []
    for gait in gaits:
        plan = planner.plan(x, walking, gait)
        if not plan.feasible:
            continue
        controller = HZDController(walker, plan.constraints, current.gains)
        try:
            step = simulate(controller, x)
        except StepFailureError:
            continue
        walked = replace(gait, constraints=plan.constraints, gains=current.gains)
        excess = plan.touchdown_energy / plan.orbit_energy - 1.0
        steps.append(SlowingStep.measured(walker, walked, gait, controller, step, excess))
    return steps
