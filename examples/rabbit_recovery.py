"""Bring RABBIT (legs together) from a post-impact state to upright, and look at the run.

Writes the four standard figures and the offline meshcat animation into
``out/example_rabbit/``. Usage: python examples/rabbit_recovery.py [--duration 5]
"""

import argparse
from pathlib import Path

import gaitstop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("out/example_rabbit"))
    arguments = parser.parse_args()

    rabbit = gaitstop.load_biped("rabbit")
    x0 = gaitstop.scenario_state("hard", rabbit)  # a state K_B alone slips from
    result = gaitstop.stabilize(rabbit, x0, duration=arguments.duration)
    print(result.summary())
    figures = result.plot(arguments.out)
    page = result.to_html(arguments.out / "animation.html")
    print("figures:", ", ".join(str(path) for path in figures))
    print("animation (open it in a browser):", page)


if __name__ == "__main__":
    main()
