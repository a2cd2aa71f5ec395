"""The ``gaitstop`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from gaitstop.errors import GaitstopError
from gaitstop.model.loader import load_biped


def _model_command(arguments: argparse.Namespace) -> int:
    model = load_biped(arguments.robot)
    print(model.summary())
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
