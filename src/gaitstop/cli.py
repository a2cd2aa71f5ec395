"""The ``gaitstop`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gaitstop.errors import GaitstopError
from gaitstop.model.loader import load_biped
from gaitstop.report import write_report
from gaitstop.scenarios import SCENARIOS, scenario_state
from gaitstop.stabilize import CONTROLLERS, stabilize


def _model_command(arguments: argparse.Namespace) -> int:
    model = load_biped(arguments.robot)
    print(model.summary())
    return 0


def _initial_state(arguments: argparse.Namespace, model) -> np.ndarray:
    if arguments.x0 is None:
        return scenario_state(arguments.scenario, model)
    try:
        values = np.array([float(v) for v in arguments.x0.split(",")])
    except ValueError as error:
        raise ValueError(f"--x0 must be comma-separated numbers, got {arguments.x0!r}") from error
    if values.size != 2 * model.n_links:
        raise ValueError(
            f"--x0 needs {2 * model.n_links} numbers (q then q̇) for {model.name}, got {values.size}"
        )
    return values


def _stabilize_command(arguments: argparse.Namespace) -> int:
    model = load_biped(arguments.robot)
    x0 = _initial_state(arguments, model)
    print(f"{model.name}: {model.n_links} links; x0 = {np.round(x0, 4).tolist()}", flush=True)
    print(
        f"simulating {arguments.duration} s with the {arguments.controller} controller ...",
        flush=True,
    )
    result = stabilize(
        model,
        x0,
        controller=arguments.controller,
        duration=arguments.duration,
        stop_on_convergence=arguments.stop_on_convergence,
    )
    print(result.summary())
    paths = write_report(result, model, Path(arguments.out))
    print(f"wrote {len(paths)} files to {arguments.out}/: " + ", ".join(p.name for p in paths))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gaitstop`` command."""
    parser = argparse.ArgumentParser(
        prog="gaitstop", description="Bring a walking point-feet biped to a safe standstill."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    commands = parser.add_subparsers(dest="command", required=True)
    model = commands.add_parser("model", help="print a robot's standing model summary")
    model.add_argument(
        "--robot",
        default="rabbit",
        help="built-in name (rabbit, rabbit5, acrobot, chain4, bolt) or a URDF path",
    )
    model.set_defaults(run=_model_command)

    run = commands.add_parser("stabilize", help="run one recovery and write its figures")
    run.add_argument("--robot", default="rabbit", help="built-in name or a URDF path")
    run.add_argument("--scenario", default="hard", choices=SCENARIOS)
    run.add_argument("--x0", help="initial state q…,q̇… (overrides --scenario)")
    run.add_argument("--controller", default="switching", choices=CONTROLLERS)
    run.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    run.add_argument(
        "--stop-on-convergence", action="store_true", help="end once ||x - x*|| < 1e-2"
    )
    run.add_argument("--out", default="out", help="output directory")
    run.set_defaults(run=_stabilize_command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; errors are one line on stderr and exit code 2."""
    arguments = build_parser().parse_args(argv)
    try:
        return arguments.run(arguments)
    except (GaitstopError, ValueError, OSError) as error:
        if arguments.debug:
            raise
        print(f"gaitstop: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
