"""A small recovery sweep: random post-impact states, two controllers, on a Dask LocalCluster.

States are drawn at random (seeded) around RABBIT's post-impact box at each
velocity level; every case is one recovery run; rows go into a CSV table (a
rerun skips the cases already there) and the rates into a Markdown table.
The committed sweeps (scripts/sweep_study.py) are the same thing, larger.
Usage: python examples/small_sweep.py [--states 3] [--levels 0.25,1] [--workers 2]
"""

import argparse
from pathlib import Path

from gaitstop.sweep import run_sweep, sweep_cases
from gaitstop.sweep.report import level_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=3, help="random states per level")
    parser.add_argument("--levels", default="0.25,1", help="velocity levels, rad/s")
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (0: in process)")
    parser.add_argument("--out", type=Path, default=Path("out/example_sweep"))
    arguments = parser.parse_args()

    cases = sweep_cases(
        "rabbit",
        ["mpc", "switching"],
        [float(level) for level in arguments.levels.split(",")],
        arguments.states,
    )
    arguments.out.mkdir(parents=True, exist_ok=True)
    rows = run_sweep(
        cases,
        arguments.out / "table.csv",
        workers=arguments.workers or None,
        serial=arguments.workers == 0,
    )
    for row in rows:
        case = f"{row['controller']:>9}, {row['level']} rad/s, state {row['index']}"
        print(f"{case}: {row['outcome']}")
    print("\n".join(level_table(rows)))


if __name__ == "__main__":
    main()
