"""What the MPC's terminal LQR should price: its quadratic weights, or the running cost's expansion.

The planner's terminal cost is the cost-to-go of its own LQR at (z*, u*).
With the running cost's quadratic weights alone the LQR's control is nearly
free (R = h w_u / u_s², 1.6e-6 per (N m)² on ANYmal) and the actuator torque
τ costs nothing, so a plan that ends in a fast fall costs little more at
its end than x* does: on the heavy-bodied quadrupeds the real-time
iteration settled into plans that hold an offset posture and fall after the
horizon. The alternative takes the running cost's whole second-order
expansion at x*, the barriers' curvature included (the cone prices τ, the
torque rows the command): ``PlannerWeights.terminal_barriers``. This runs the
MPC with both stage costs and a command factor f
(``PlannerWeights.terminal_command``) on the point-foot robots of
``robots.md`` from their standard push and on the first RABBIT sweep states
of two levels, pinned foot, serially.

Usage: python scripts/terminal_cost_study.py [--rabbit-states 10] [--robots bolt,solo8]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from gaitstop.control.mpc import MPCSettings
from gaitstop.errors import InfeasibleStateError
from gaitstop.model.example_robots import EXAMPLE_ROBOTS, HUMANOIDS, load_example_robot
from gaitstop.model.loader import load_biped
from gaitstop.recovery.stabilize import stabilize
from gaitstop.studies.results import results_directory
from gaitstop.sweep.states import post_impact_state, standard_push

RESULTS = results_directory(__file__)
VARIANTS = {
    "quadratic, f = 1 (default)": (False, 1.0),
    "quadratic, f = 100": (False, 100.0),
    "expansion, f = 1": (True, 1.0),
    "expansion, f = 100": (True, 100.0),
}
"""Column → (terminal_barriers, terminal_command)."""
LEVELS = (0.5, 1.0)


def run(biped, x0, variant: str) -> str:
    """The MPC's outcome from x0 with the terminal LQR of ``VARIANTS[variant]``."""
    settings = MPCSettings.for_robot(biped)
    barriers, factor = VARIANTS[variant]
    weights = dataclasses.replace(
        settings.weights, terminal_barriers=barriers, terminal_command=factor
    )
    try:
        result = stabilize(
            biped,
            x0,
            settings=dataclasses.replace(settings, weights=weights),
            duration=10.0,
            stop_on_convergence=True,
        )
    except InfeasibleStateError:
        return "infeasible start"
    return "✓" if result.success else f"✗ {result.fall_cause or result.outcome}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rabbit-states", type=int, default=10)
    parser.add_argument(
        "--robots",
        default=",".join(name for name in EXAMPLE_ROBOTS if name not in HUMANOIDS),
        help="comma-separated point-foot robots of example-robot-data",
    )
    arguments = parser.parse_args()
    robots = [name for name in arguments.robots.split(",") if name]
    unknown = sorted((set(robots) - set(EXAMPLE_ROBOTS)) | (set(robots) & set(HUMANOIDS)))
    if unknown:
        parser.error(f"not point-foot robots of example-robot-data: {', '.join(unknown)}")
    command = f"python scripts/terminal_cost_study.py --rabbit-states {arguments.rabbit_states}"
    if arguments.robots != parser.get_default("robots"):
        command += f" --robots {arguments.robots}"
    started = time.perf_counter()
    lines = [
        "# The MPC's terminal LQR: what its stage cost prices",
        "",
        f"Produced by `{command}` (serial, pinned foot, 10 s runs); see the script's"
        " docstring for why. quadratic: the LQR's stage cost is the running cost's"
        " quadratic weights (the default); expansion: the running cost's second-order"
        " expansion at x*, barriers included; f multiplies the LQR's command weight.",
        "",
        f"| start | {' | '.join(VARIANTS)} |",
        "|---|" + "---|" * len(VARIANTS),
    ]
    counts = {variant: [0, 0] for variant in VARIANTS}
    pinned_successes = dict.fromkeys(VARIANTS, 0)
    for name in robots:
        biped = load_example_robot(name)
        x0 = standard_push(biped, 0.1)
        cells = [run(biped, x0, variant) for variant in VARIANTS]
        for variant, cell in zip(VARIANTS, cells):
            pinned_successes[variant] += cell == "✓"
        lines.append(f"| {name}, standard push | " + " | ".join(cells) + " |")
    rabbit = load_biped("rabbit")
    for level in LEVELS:
        for index in range(arguments.rabbit_states):
            x0 = post_impact_state(rabbit, level, index)
            for variant in VARIANTS:
                outcome = run(rabbit, x0, variant)
                counts[variant][0] += outcome == "✓"
                counts[variant][1] += 1
    lines.append(
        f"| robots recovered (of {len(robots)}) | "
        + " | ".join(str(count) for count in pinned_successes.values())
        + " |"
    )
    if arguments.rabbit_states:
        lines.append(
            f"| RABBIT, sweep states 0-{arguments.rabbit_states - 1} at {LEVELS} rad/s"
            " (successes) | " + " | ".join(f"{ok}/{total}" for ok, total in counts.values()) + " |"
        )
    lines += ["", f"Wall time {time.perf_counter() - started:.0f} s."]
    report = "\n".join(lines) + "\n"
    (RESULTS / "terminal_cost.md").write_text(report)
    print(report)


if __name__ == "__main__":
    main()
