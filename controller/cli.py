# The `rh8d` command: one dispatcher over the subcommands each package contributes.
"""``rh8d <command>``: sim, scan, state (rh8d); forces (fts3); plot, sweep (controller).

The dispatcher sits in the top package so that each lower package only registers its
own commands and never imports a higher layer.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import fts3.cli
import rh8d.cli


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rh8d",
        description="Seed Robotics RH8D hand with FTS3 fingertip sensors: driver, virtual hand "
        "and force-feedback grasp controller.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    rh8d.cli.register(commands)
    fts3.cli.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    result: int = args.handler(args)
    return result


if __name__ == "__main__":
    sys.exit(main())
