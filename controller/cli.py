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
from controller.runlog import RunLogError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rh8d",
        description="Seed Robotics RH8D hand with FTS3 fingertip sensors: driver, virtual hand "
        "and force-feedback grasp controller.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    rh8d.cli.register(commands)
    fts3.cli.register(commands)
    plot = commands.add_parser("plot", help="draw a run log's signal figure as PNG")
    plot.add_argument("log", metavar="RUN.mcap", help="a run log written by GraspLoop")
    plot.add_argument("-o", "--output", metavar="OUT.png", help="default: RUN.png beside it")
    plot.set_defaults(handler=_plot)
    return parser


def _plot(args: argparse.Namespace) -> int:
    from controller.plot import plot_run  # matplotlib loads only for this command

    try:
        out = plot_run(args.log, args.output)
    except (OSError, RunLogError) as err:
        print(f"rh8d plot: {err}", file=sys.stderr)
        return 1
    print(out)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    result: int = args.handler(args)
    return result


if __name__ == "__main__":
    sys.exit(main())
