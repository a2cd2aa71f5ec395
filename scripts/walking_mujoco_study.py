"""RABBIT's gaits walked on the MuJoCo walker and on the pinned Pinocchio walker, step by step.

For each built-in gait, ``--steps`` steps from its fixed point under its HZD
controller: on :class:`~gaitstop.walking.mujoco.walker.MujocoWalker` (1 kHz
zero-order-hold control, 0.1 ms physics, no impact map: MuJoCo's contact
lands the swing foot) and on :func:`~gaitstop.walking.simulate_walk` (pinned
stance foot, RK4 at 1 ms, rigid impact map). Each step's duration and length
are compared, the stance foot's slip and friction margin measured, and the
touchdown's impulse compared with the rigid impact map's at MuJoCo's own
pre-impact state. Three MuJoCo contacts: the walking default (solref 0.2 ms,
5; 5 mm spheres), the same with 0.5 mm spheres (the rolling gap), and the
standing plant's critically damped solref (1 ms, 1).

Usage: python scripts/walking_mujoco_study.py [--steps 10]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from gaitstop.studies.results import results_directory
from gaitstop.walking import ImpactMap, load_gait, load_walker, simulate_walk
from gaitstop.walking.mujoco.closed_loop import MujocoWalk, simulate_walk_mujoco
from gaitstop.walking.mujoco.walker import MujocoWalker
from gaitstop.walking.mujoco.walker_mjcf import STANDING_SOLREF, WALKING_SOLREF

RESULTS = results_directory(__file__)
SPEEDS = (0.4, 0.6, 0.8)


@dataclass(frozen=True)
class Contact:
    """One MuJoCo contact setting of the study."""

    label: str
    solref: tuple[float, float]
    foot_radius: float


CONTACTS = (
    Contact("walking default", WALKING_SOLREF, 0.005),
    Contact("0.5 mm feet", WALKING_SOLREF, 0.0005),
    Contact("standing solref", STANDING_SOLREF, 0.005),
)


def pinned_margins(walker, steps) -> list[float]:
    """μ − max |F_T/F_N| of the pinned stance foot over each Pinocchio step."""
    mu = walker.friction_cone.mu
    margins = []
    for step in steps:
        grf = np.array([walker.grf(x, u) for x, u in zip(step.states, step.torques, strict=True)])
        margins.append(mu - float(np.max(np.abs(grf[:, 0]) / grf[:, 1])))
    return margins


def ratio(impulse: np.ndarray) -> float:
    return abs(float(impulse[0] / impulse[1]))


def step_rows(walk: MujocoWalk, pinned, margins, impact_map) -> list[str]:
    """The per-step table of one MuJoCo walk against the Pinocchio walk."""
    rows = []
    for index, (step, reference) in enumerate(zip(walk.steps, pinned, strict=True)):
        rigid = impact_map(step.touchdown_state).impulse
        rows.append(
            f"| {index} | {step.stance_leg} | {step.duration:.4f} "
            f"| {100 * (step.duration / reference.duration - 1):+.2f} "
            f"| {step.step_length:.4f} "
            f"| {100 * (step.step_length / reference.impact.step[0] - 1):+.2f} "
            f"| {1e3 * step.max_slip:.4f} | {1e3 * step.touchdown_slip:+.4f} "
            f"| {step.min_friction_margin:.4f} | {margins[index]:.4f} "
            f"| {step.touchdown_impulse[1]:.2f} / {rigid[1]:.2f} "
            f"| {ratio(step.touchdown_impulse):.4f} / {ratio(rigid):.4f} "
            f"| {step.max_touchdown_ratio:.3f} | {1e-3 * step.peak_touchdown_force[1]:.1f} "
            f"| {1e3 * step.lift_off_delay:.1f} | {'✓' if step.lifted_cleanly else '✗'} |"
        )
    return rows


def summary_row(contact: Contact, speed, walk, pinned, margins, impact_map, seconds) -> str:
    steps = walk.steps
    durations = [abs(s.duration / r.duration - 1) for s, r in zip(steps, pinned, strict=True)]
    lengths = [
        abs(s.step_length / r.impact.step[0] - 1) for s, r in zip(steps, pinned, strict=True)
    ]
    ratios = [ratio(s.touchdown_impulse) for s in steps]
    rigid = [ratio(impact_map(s.touchdown_state).impulse) for s in steps]
    clean = sum(s.lifted_cleanly for s in steps)
    return (
        f"| {contact.label} | {speed} "
        f"| {100 * np.mean(durations):.2f} / {100 * max(durations):.2f} "
        f"| {100 * max(lengths):.2f} | {1e3 * max(s.max_slip for s in steps):.4f} "
        f"| {1e3 * max(abs(s.touchdown_slip) for s in steps):.4f} "
        f"| {1e6 * max(s.max_stance_lift for s in steps):.2f} "
        f"| {min(s.min_friction_margin for s in steps):.4f} | {min(margins):.4f} "
        f"| {np.mean(ratios):.4f} / {np.mean(rigid):.4f} "
        f"| {max(s.max_touchdown_ratio for s in steps):.3f} | {clean}/{len(steps)} "
        f"| {seconds:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    arguments = parser.parse_args()
    started = time.perf_counter()
    walker = load_walker("rabbit5")
    impact_map = ImpactMap(walker)
    summary, details = [], []
    for speed in SPEEDS:
        gait = load_gait(speed)
        controller = gait.controller(walker)
        pinned = simulate_walk(controller, gait.fixed_point, arguments.steps)
        margins = pinned_margins(walker, pinned)
        for contact in CONTACTS:
            plant = MujocoWalker(walker, solref=contact.solref, foot_radius=contact.foot_radius)
            clock = time.perf_counter()
            walk = simulate_walk_mujoco(
                lambda _, controller=controller: controller,
                gait.fixed_point,
                arguments.steps,
                plant=plant,
            )
            seconds = time.perf_counter() - clock
            summary.append(summary_row(contact, speed, walk, pinned, margins, impact_map, seconds))
            if contact is CONTACTS[0]:
                details += [f"### {speed} m/s", "", *STEP_HEADER, *step_rows(
                    walk, pinned, margins, impact_map
                ), ""]  # fmt: skip
    lines = [
        "# RABBIT's gaits on the MuJoCo walker against the pinned Pinocchio walker",
        "",
        f"Command: `python scripts/walking_mujoco_study.py --steps {arguments.steps}` "
        f"({arguments.steps} steps per gait and contact, 3 gaits, 3 MuJoCo contacts; "
        f"{time.perf_counter() - started:.0f} s in all).",
        "",
        "MuJoCo: `MujocoWalker` (floating at the torso, two sphere feet, μ = 0.3, elliptic "
        "cone, impratio 10, 30 no-slip iterations, solimp 0.99 0.999 0.0005), the gait's HZD "
        "controller at 1 kHz with zero-order hold on 0.1 ms physics steps, the stance leg "
        "swapped when the swing foot's contact appears past θ = 0; no impact map. Pinocchio: "
        "`simulate_walk` (pinned stance foot, RK4 at 1 ms, touchdown by Brent's method, rigid "
        "impact map). Both from the gait's fixed point.",
        "",
        "Slip: the stance foot's contact point's horizontal drift since the step's start "
        "(rolling removed), the landing's included; landing slip: over the 10 ms after the "
        "touchdown. Margins μ − |F_T/F_N| in single support (MuJoCo: the 1 kHz samples after "
        "the landing's 10 ms). Touchdown impulse: MuJoCo's ground force on the landing foot "
        "over 10 ms, less its last force held over them; the map's is the rigid impact map's "
        "at MuJoCo's own pre-impact state. Clean lift: the old stance foot is off the ground, "
        "above 0.1 mm, at the window's end.",
        "",
        "## Summary",
        "",
        "| MuJoCo contact | gait m/s | ΔT mean / max % | ΔL max % | max slip mm "
        "| max landing slip mm | max stance lift µm | min margin MuJoCo | min margin pinned "
        "| \\|P_T/P_N\\| MuJoCo / map | max \\|F_T/F_N\\| landing | clean lifts | run s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *summary,
        "",
        FINDINGS,
        "",
        "## Step by step (walking default contact)",
        "",
        "ΔT and ΔL against the Pinocchio walk's same step. P_N in N s; peak F_N over the "
        "landing's first physics step (kN); lift-off: the old stance foot's last contact "
        "after the touchdown.",
        "",
        *details,
    ]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "walking_mujoco.md").write_text("\n".join(lines))
    print("\n".join(lines))


STEP_HEADER = (
    "| step | stance leg | T s | ΔT % | L m | ΔL % | slip mm | landing slip mm "
    "| margin MuJoCo | margin pinned | P_N MuJoCo / map | \\|P_T/P_N\\| MuJoCo / map "
    "| max \\|F_T/F_N\\| landing | peak F_N kN | lift-off ms | clean |",
    "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
)
FINDINGS = """## Findings (10 steps)

- **Walking default contact** (solref 0.2 ms, 5): all three gaits walk; the stance foot
  slips at most 5 µm in a step (the soft contact's creep; the landing itself 0.7 µm), the
  old stance foot leaves the ground within 0.1 ms of every touchdown, and the touchdown
  impulse matches the rigid impact map's at the same pre-impact state: |P_T/P_N| within
  0.003 of it (0.250-0.253 against 0.2505-0.2512), P_N within 0.6 %. Single-support
  friction margins are within 0.002 of the pinned walk's (the same 0.05 design margin).
- **Durations drift by the spheres' rolling.** Step lengths agree to 0.18 %, durations to
  0.6-2 %: the MuJoCo walk settles on its own, slightly quicker orbit, because the 5 mm
  sphere rolls (its centre moves by −r Δq0 each step, a moving pivot the pinned model does
  not have). With 0.5 mm spheres the gap is 0.1-0.2 % in both.
- **The standing plant's solref (1 ms, 1) makes the landing foot rebound**, and that is
  where its 1.2-6.2 mm of "slip" per step comes from, not from the impulse leaving the
  cone. Critically damped, the soft contact lets go when its force reaches zero (ωt = 2)
  with the foot moving out at e⁻² ≈ 0.14 of its landing speed: the foot rises 42-375 µm
  and, the old stance foot having lifted at once, the walker is airborne for about 13 ms
  (0.6 m/s) before landing again, drifting forward meanwhile. The normal impulse is
  (1 + e) times the rigid one, so |P_T/P_N| drops to 0.18-0.22. Before letting go the
  contact point skids v_t τ/2 = 0.6-1.1 mm (the tangential velocity decays as e^(−2t/τ);
  v_t = 1.3-2.2 m/s, the swing foot's forward speed at touchdown), and as the normal force
  decays the ratio reaches the cone (max |F_T/F_N| 0.300). Durations grow by up to 4.4 %;
  at 0.8 m/s a re-landing takes the single-support margin to 0.
- **Why the default works**: MuJoCo's contact follows ÿ = −b ẏ − k y with b = 2/τ and
  k = 1/(τζ)². τ = 0.2 ms (MuJoCo's floor of two physics steps) makes b Δt = 1, so the
  landing velocity is removed in one 0.1 ms step, as by the rigid map; ζ = 5 keeps the
  standing plant's k = 1e6 s⁻² and hence its settled penetration. The peak force (113-213
  kN, the impulse over one physics step) is an artefact of the step size; the impulse is
  not.
- **Stance contact chatter**: MuJoCo constrains J q̈ and leaves the J̇ q̇ of the chain above
  the foot (up to about 1 m/s² while walking) to its reference acceleration; where it points
  up, the stance sphere floats at nanometre heights and its contact drops out for single
  physics steps (about 2 % of the 1 kHz samples), the force made up at the next. The slip
  is not affected.
"""


if __name__ == "__main__":
    main()
