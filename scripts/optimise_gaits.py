"""Optimise RABBIT's periodic HZD walking gaits and check each on the closed loop.

For each target speed (:func:`gaitstop.walking.hzd.gait_family.make_gait`): IPOPT
over the hybrid zero dynamics
(:func:`gaitstop.walking.hzd.gait_optimisation.optimise_gait`), then, on the
Pinocchio plant under the HZD controller, the Poincaré return map's fixed
point (Newton), the eigenvalues of its numerical Jacobian, the torques, the
single-support GRF and the impact impulse
(:func:`gaitstop.walking.hzd.gait_check.check_gait`).

Writes robots/gaits/rabbit5_<speed>.json (the gaits gaitstop loads with
``gaitstop.walking.load_gait``) and scripts/results/gaits.md.

Usage: python scripts/optimise_gaits.py [--speeds 0.3 0.4 ... 0.9] [--gaits DIR]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gaitstop.errors import GaitError
from gaitstop.studies.results import results_directory
from gaitstop.walking import load_walker
from gaitstop.walking.hzd.controller import HZDGains
from gaitstop.walking.hzd.gait import gait_directory, gait_file_name
from gaitstop.walking.hzd.gait_family import KNEE_BOUNDS, gait_spec, make_gait

RESULTS = results_directory(__file__)
DEFAULT_SPEEDS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=list(DEFAULT_SPEEDS))
    parser.add_argument("--gaits", type=Path, default=gait_directory())
    arguments = parser.parse_args()
    walker = load_walker("rabbit5")
    gains = HZDGains()
    arguments.gaits.mkdir(parents=True, exist_ok=True)
    rows, spectra = [], []
    for speed in arguments.speeds:
        start = time.perf_counter()
        try:
            made = make_gait(walker, speed, gains)
        except GaitError as error:
            rows.append(f"| {speed:.1f} | {error.reason} |" + " |" * 11)
            continue
        solve_time = time.perf_counter() - start
        gait, solution, check = made.gait, made.solution, made.check
        gait.save(arguments.gaits / gait_file_name(walker.name, speed))
        mu = walker.friction_cone.mu
        rows.append(
            f"| {speed:.1f} | {check.speed:.4f} | {check.step_length:.3f} | "
            f"{check.step_duration:.3f} | {check.max_torque:.1f} | {check.min_normal_force:.0f} | "
            f"{mu - check.max_friction_ratio:.4f} | {mu - check.impact_friction_ratio:.4f} | "
            f"{check.lift_velocity:.3f} | {check.spectral_radius:.4f} | "
            f"{solution.restricted_eigenvalue:.4f} | {check.residual:.1e} | "
            f"{solution.iterations} / {solve_time:.1f} s |"
        )
        spectra.append(
            f"- {speed:.1f} m/s: " + ", ".join(f"{abs(value):.2e}" for value in check.eigenvalues)
        )
        print(rows[-1], flush=True)
    spec = gait_spec(arguments.speeds[0])
    lines = [
        "# RABBIT's periodic walking gaits (HZD)",
        "",
        "Command: `python scripts/optimise_gaits.py "
        + f"--speeds {' '.join(f'{s:g}' for s in arguments.speeds)}`",
        "",
        "Optimised by IPOPT over the hybrid zero dynamics (Bézier degree "
        f"{spec.degree}, {2 * spec.intervals + 1} Simpson points), then checked on the "
        "full closed-loop hybrid system: Pinocchio plant pinned at the stance foot, HZD "
        f"controller (K_p = {gains.proportional:g}, K_d = {gains.derivative:g}, torques "
        "clipped at ±100 N m), RK4 at 1 ms with the touchdown located by Brent's method, "
        "impact map. Requirements: friction margin |F_T| ≤ "
        f"(μ − {spec.friction_margin}) F_N with μ = {walker.friction_cone.mu} in single "
        f"support and at the impact, F_N ≥ {spec.min_normal_force:g} N, |u| ≤ "
        f"{spec.torque_fraction:g} × 100 N m, swing-foot clearance {spec.clearance:g} m at "
        f"mid-step, knees in [{KNEE_BOUNDS[0]}, {KNEE_BOUNDS[1]}] rad, torso within "
        f"±{spec.torso_bounds[1]} rad of upright, δ² ≤ {spec.max_restricted_eigenvalue}.",
        "",
        "Margins are μ − |F_T/F_N| (≥ 0: no slip). The lift velocity is the old stance "
        "foot's vertical velocity just after the impact (≥ 0: it leaves the ground). "
        "|λ|max is the spectral radius of the numerical (central differences, 1e-6) "
        "Jacobian of the return map at its fixed point on the post-impact section; δ² is "
        "the restricted (zero-dynamics) map's eigenvalue the optimiser predicts. The "
        "residual is ‖P(x*) − x*‖∞ after Newton's method.",
        "",
        "| target m/s | speed m/s | step m | duration s | max \\|u\\| N m | min F_N N | "
        "cone margin, step | cone margin, impact | lift m/s | \\|λ\\|max | δ² | "
        "residual | IPOPT iterations / time (with the check) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        "Eigenvalue moduli of the full return map (one is zero up to differencing: the "
        "map's image lies on the section; the largest is δ², the transverse ones are "
        "e^(−20 T)-small):",
        "",
        *spectra,
    ]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "gaits.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
