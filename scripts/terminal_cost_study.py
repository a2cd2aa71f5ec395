"""Does pricing control in the MPC's terminal LQR help? A probe for the next tuning step.

The planner's terminal cost is the cost-to-go of its own LQR at (z*, u*). The
LQR's control is nearly free there (R = h w_u / u_s², 1.6e-6 per (N m)² on
ANYmal), so a plan that ends in a fast fall costs little more at its end
than x* does, and on the heavy-bodied quadrupeds the real-time iteration
settles into plans that hold an offset posture and fall after the horizon.
This runs the MPC with ``PlannerWeights(terminal_command=f)`` for a few
factors f: on the point-foot robots of ``robots.md`` from their standard push
and on the first RABBIT sweep states of two levels, pinned foot, serially.

Usage: python scripts/terminal_cost_study.py [--rabbit-states 10] [--robots bolt,solo8]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from gaitstop.control.mpc import MPCSettings
from gaitstop.errors import InfeasibleStateError
from gaitstop.model.example_robots import EXAMPLE_ROBOTS, FLAT_FEET, load_example_robot
from gaitstop.model.loader import load_biped
from gaitstop.recovery.stabilize import stabilize
from gaitstop.studies.results import results_directory
from gaitstop.sweep.states import post_impact_state, standard_push

RESULTS = results_directory(__file__)
FACTORS = (1.0, 100.0, 10000.0)
LEVELS = (0.5, 1.0)


def run(biped, x0, factor: float) -> str:
    """The MPC's outcome from x0 with the terminal command weight times ``factor``."""
    settings = MPCSettings.for_robot(biped)
    weights = dataclasses.replace(settings.weights, terminal_command=factor)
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
        default=",".join(name for name in EXAMPLE_ROBOTS if name not in FLAT_FEET),
        help="comma-separated point-foot robots of example-robot-data",
    )
    arguments = parser.parse_args()
    robots = [name for name in arguments.robots.split(",") if name]
    unknown = sorted((set(robots) - set(EXAMPLE_ROBOTS)) | (set(robots) & set(FLAT_FEET)))
    if unknown:
        parser.error(f"not point-foot robots of example-robot-data: {', '.join(unknown)}")
    command = f"python scripts/terminal_cost_study.py --rabbit-states {arguments.rabbit_states}"
    if arguments.robots != parser.get_default("robots"):
        command += f" --robots {arguments.robots}"
    started = time.perf_counter()
    header = " | ".join(f"f = {factor:g}" for factor in FACTORS)
    lines = [
        "# The MPC's terminal LQR with priced control (a probe)",
        "",
        f"Produced by `{command}` (serial, pinned foot, 10 s runs); see the script's"
        " docstring for why. f multiplies the command weight of the terminal LQR only;"
        " f = 1 is the default controller.",
        "",
        f"| start | {header} |",
        "|---|" + "---|" * len(FACTORS),
    ]
    counts = {factor: [0, 0] for factor in FACTORS}
    for name in robots:
        biped = load_example_robot(name)
        x0 = standard_push(biped, 0.1)
        cells = [run(biped, x0, factor) for factor in FACTORS]
        lines.append(f"| {name}, standard push | " + " | ".join(cells) + " |")
    rabbit = load_biped("rabbit")
    for level in LEVELS:
        for index in range(arguments.rabbit_states):
            x0 = post_impact_state(rabbit, level, index)
            for factor in FACTORS:
                outcome = run(rabbit, x0, factor)
                counts[factor][0] += outcome == "✓"
                counts[factor][1] += 1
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
