"""Gaits at any speed of the walker's range: the built-in grid, and between it on demand.

The built-in gaits (``robots/gaits/``, written by ``scripts/optimise_gaits.py``)
sit on a grid of speeds. A speed between them is optimised on first use by the
same IPOPT problem over the hybrid zero dynamics
(:func:`~gaitstop.walking.hzd.gait_optimisation.optimise_gait`), warm-started
from the nearest built-in gait so that the family stays on one branch of
solutions, then checked on the full closed loop as the built-in ones are
(:func:`~gaitstop.walking.hzd.gait_check.check_gait`: a fixed point of the
return map, every eigenvalue inside the unit circle, the single-support GRF
and the impact impulse inside the friction cone, the old stance foot
lifting). A gait that passes is kept in the content-addressed cache under a
digest of the walker and the requirements; one that fails is a
:class:`~gaitstop.errors.GaitError` naming the check, never a gait.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gaitstop.codegen import cache_directory, write_atomically
from gaitstop.errors import GaitError, SettingError
from gaitstop.numbers import is_real
from gaitstop.walking.hzd.controller import HZDController, HZDGains
from gaitstop.walking.hzd.gait import SPEED_TOLERANCE, Gait, builtin_gaits, load_gait
from gaitstop.walking.hzd.gait_check import GaitCheck, check_gait
from gaitstop.walking.hzd.gait_optimisation import GaitSolution, GaitSpec, optimise_gait
from gaitstop.walking.model.walker import Walker

KNEE_BOUNDS = (-1.3, -0.05)
"""RABBIT's knees (q[1] and q[4]) bend backwards: negative angles, never straight (rad)."""
HIP_BOUNDS = (-np.pi, np.pi)
SPEED_RANGE = (0.3, 0.9)
"""m/s: the speeds ``scripts/results/gaits.md`` finds a checked gait at, ends included."""
FIXED_POINT_RESIDUAL = 1e-8
"""‖P(x⁺*) − x⁺*‖∞ a checked gait's fixed point keeps below."""


def gait_spec(speed: float) -> GaitSpec:
    """RABBIT's gait requirements at ``speed`` (knees bent backwards, the GaitSpec defaults)."""
    return GaitSpec(speed=speed, joint_bounds=(KNEE_BOUNDS, HIP_BOUNDS, HIP_BOUNDS, KNEE_BOUNDS))


@dataclass(frozen=True)
class MadeGait:
    """A gait made by :func:`make_gait`, with what its optimisation and its check measured.

    Attributes
    ----------
    gait : Gait
    solution : GaitSolution
    check : GaitCheck
    """

    gait: Gait
    solution: GaitSolution
    check: GaitCheck


def check_failures(check: GaitCheck, mu: float) -> list[str]:
    """What keeps a checked period from being a gait (empty: none).

    A fixed point to :data:`FIXED_POINT_RESIDUAL`, stable, the stance foot
    pressed (F_N > 0) and inside the cone of friction ``mu`` at every sample
    and at the impact, and the old stance foot lifting after it.
    """
    failures = []
    if not check.residual <= FIXED_POINT_RESIDUAL:
        failures.append(f"no fixed point (residual {check.residual:.1e})")
    if not check.is_stable():
        failures.append(f"unstable (|λ|max {check.spectral_radius:.3f})")
    if not check.min_normal_force > 0.0:
        failures.append(f"the stance foot lifts (F_N {check.min_normal_force:.1f} N)")
    if not check.max_friction_ratio < mu:
        failures.append(f"slips in single support (|F_T/F_N| {check.max_friction_ratio:.3f})")
    if not (check.impact_normal_impulse > 0.0 and check.impact_friction_ratio < mu):
        failures.append(f"slips at the impact (|F_T/F_N| {check.impact_friction_ratio:.3f})")
    if not check.lift_velocity > 0.0:
        failures.append("the old stance foot does not lift")
    return failures


def make_gait(
    walker: Walker,
    speed: float,
    gains: HZDGains | None = None,
    guess: np.ndarray | None = None,
) -> MadeGait:
    """Optimise the gait at ``speed`` and check it on the closed loop.

    Parameters
    ----------
    walker : Walker
    speed : float
        Target speed, m/s.
    gains : HZDGains, optional
    guess : numpy.ndarray, optional
        The optimiser's start (:func:`gait_guess`); default its crude symmetric gait
        (:func:`~gaitstop.walking.hzd.gait_optimisation.initial_guess`).

    Returns
    -------
    MadeGait

    Raises
    ------
    GaitError
        IPOPT found no gait, or the gait fails its check (:func:`check_failures`).
    """
    gains = gains or HZDGains()
    solution = optimise_gait(walker, gait_spec(speed), guess)
    if not solution.success:
        raise GaitError(speed, f"the optimiser found none ({solution.status})")
    controller = HZDController(walker, solution.constraints, gains)
    check = check_gait(controller, solution.post_impact_state)
    failures = check_failures(check, walker.friction_cone.mu)
    if failures:
        raise GaitError(speed, "; ".join(failures))
    properties = check.properties() | {
        "restricted_eigenvalue": solution.restricted_eigenvalue,
        "optimiser_cost": solution.cost,
        "optimiser_iterations": solution.iterations,
        "optimiser_fixed_point_gap": float(
            np.abs(check.fixed_point - solution.post_impact_state).max()
        ),
    }
    gait = Gait(
        robot=walker.name,
        coordinates=walker.chain.joint_names,
        target_speed=float(speed),
        constraints=solution.constraints,
        gains=gains,
        fixed_point=check.fixed_point,
        properties=properties,
    )
    return MadeGait(gait, solution, check)


def gait_guess(walker: Walker, gait: Gait) -> np.ndarray:
    """The optimiser's decision vector (α column-wise, θ⁻, ζ⁻) of a known gait.

    ζ⁻ = ζ⁺ / δ², ζ⁺ = σ⁺²/2 with σ⁺ = D(q⁺)₀ q̇⁺ the fixed point's angular
    momentum about the stance foot (the zero dynamics' own σ).
    """
    n = walker.n_links
    q_plus, v_plus = gait.fixed_point[:n], gait.fixed_point[n:]
    sigma_plus = float(walker.mass_matrix(q_plus)[0] @ v_plus)
    zeta_minus = 0.5 * sigma_plus**2 / float(gait.properties["restricted_eigenvalue"])
    constraints = gait.constraints
    alpha = constraints.coefficients.reshape(-1, order="F")
    return np.concatenate([alpha, [constraints.theta_minus, zeta_minus]])


def gait_fingerprint(walker: Walker, speed: float, gains: HZDGains) -> str:
    """A digest of what a gait at ``speed`` depends on: the walker, the requirements, the gains."""
    chain = walker.chain
    digest = hashlib.sha256(
        "\n".join(
            [
                walker.name,
                repr(tuple(chain.joint_names)),
                repr((float(walker.gravity), float(walker.friction_cone.mu))),
                json.dumps(asdict(gait_spec(speed)), sort_keys=True, default=repr),
                json.dumps(asdict(gains), sort_keys=True),
            ]
        ).encode()
    )
    arrays = (chain.joint_points, chain.masses, chain.coms, chain.inertias, chain.torque_limits)
    for array in arrays:
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    return digest.hexdigest()[:20]


def gait_path(walker: Walker, speed: float, gains: HZDGains) -> Path:
    """Where the cache keeps the gait at ``speed``."""
    fingerprint = gait_fingerprint(walker, speed, gains)
    return cache_directory() / f"gait_{walker.name}_{speed:.4f}_{fingerprint}.json"


def gait_at(walker: Walker, speed: float) -> Gait:
    """The walker's checked gait at ``speed``: built in, cached, or optimised now.

    Parameters
    ----------
    walker : Walker
    speed : float
        m/s, within :data:`SPEED_RANGE`.

    Returns
    -------
    Gait

    Raises
    ------
    SettingError
        A speed that is not a number in :data:`SPEED_RANGE`.
    GaitFileError
        The walker has no built-in gaits to start from.
    GaitError
        No checked gait at this speed (see :func:`make_gait`).
    """
    low, high = SPEED_RANGE
    if not (is_real(speed) and low - SPEED_TOLERANCE <= speed <= high + SPEED_TOLERANCE):
        raise SettingError("speed", speed, f"a walking speed in [{low}, {high}] m/s")
    speed = float(speed)
    built = builtin_gaits(walker.name)
    nearest = min(built, key=lambda target: abs(target - speed)) if built else None
    if nearest is None or abs(nearest - speed) < SPEED_TOLERANCE:
        return load_gait(speed, walker.name)
    start = load_gait(nearest, walker.name)
    path = gait_path(walker, speed, start.gains)
    if path.is_file():
        return Gait.load(path)
    guess = gait_guess(walker, start)
    made = make_gait(walker, speed, start.gains, guess)
    write_atomically(path, lambda stream: stream.write(made.gait.to_text().encode()))
    return made.gait
