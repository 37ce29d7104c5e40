"""The `rh8d sim` and `rh8d export-model` subcommands: a virtual RH8D, the hand as model files.

Subcommands contributed by :mod:`handsim` to the `rh8d` command. ``python -m handsim.cli``
runs the same two on their own; it needs neither MuJoCo (the ``sim`` extra) nor the
experiments, so a URDF can be written where only the SDK is installed.
"""

from __future__ import annotations

import argparse
import errno
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import handsim.hand as virtual_hand
from fts3.errors import FTS3Error
from rh8d.cli_args import CommandParser, run_command
from rh8d.errors import RH8DError
from seriallink.errors import LinkError

#: The failures :func:`main` reports as one line with exit status 1, as `rh8d` does.
_EXPECTED_ERRORS = (RH8DError, FTS3Error, LinkError, OSError)

#: The file formats of ``rh8d export-model`` and the extension of each.
FORMATS = {"urdf": ".urdf", "mjcf": ".xml"}

_EXPORT_DESCRIPTION = """\
Write the hand's model, generated from rh8d.description, to OUT (stdout when OUT is omitted
or '-'; a directory: rh8d_<side>.urdf or rh8d_<side>.xml in it). The package ships the same
files (handsim/models/). URDF is for tools that load robot descriptions: RViz and
robot_state_publisher, Foxglove's 3D panel, Isaac Sim, PyBullet, Drake. It holds every link
with mass and inertia, the eight actuated joints under the SDK's joint names with their
limits, the coupled phalanges as <mimic> joints, a fixed frame <finger>_pad at each
fingertip pad, and simple collision shapes. MJCF is for MuJoCo: the same hand with the
coupling as equality constraints, a position actuator per SDK joint and the contact
settings the virtual hand simulates with (open it with python -m mujoco.viewer
--mjcf=OUT).
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add `rh8d sim` and `rh8d export-model` to the `rh8d` parser."""
    sim = commands.add_parser(
        "sim",
        help="run a virtual RH8D on pseudo-terminals",
        description="Serve an emulated RH8D (servo bus with main board and eight actuators, "
        "and an FTS3 sensor board) until Ctrl-C or SIGTERM. Prints 'control: /dev/pts/N' and "
        "'sensors: /dev/pts/M': pass those to --port of the other commands, or to any "
        "Dynamixel 2.0 host. Replies are paced at the wire speed of 1 Mbps unless --no-pacing.",
    )
    virtual_hand.add_arguments(sim)
    sim.set_defaults(handler=virtual_hand.run)
    export = commands.add_parser(
        "export-model",
        help="write the hand as URDF (RViz, Foxglove, Isaac, PyBullet) or MJCF (MuJoCo)",
        description=_EXPORT_DESCRIPTION,
    )
    export.add_argument("--format", choices=tuple(FORMATS), default="urdf",
                        help="urdf (the default): robot description for ROS tools, Foxglove "
                        "and other simulators; mjcf: MuJoCo model with actuators and contact "
                        "settings")
    export.add_argument("--side", choices=("right", "left"), default="right",
                        help="which hand (default: right); the left is the mirror image")
    export.add_argument("out", nargs="?", metavar="OUT",
                        help="file or directory to write (default: stdout)")
    export.set_defaults(handler=export_model)


def export_model(args: argparse.Namespace) -> int:
    """``rh8d export-model``: print the model, or write it and print the path written.

    A path that cannot be written is an ``OSError`` whose message names it and says
    what to do (the dispatcher reports it as one line, exit 1).
    """
    from handsim import model  # the writers load only for this command

    text = model.hand_urdf(args.side) if args.format == "urdf" else model.hand_mjcf(args.side)
    if args.out is None or args.out == "-":
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    if out.is_dir():
        out = out / f"rh8d_{args.side}{FORMATS[args.format]}"
    try:
        out.write_bytes(text.encode("utf-8"))
    except OSError as err:
        hint = ("create its folder first" if err.errno == errno.ENOENT
                else "choose a path you can write")
        raise OSError(f"cannot write {out}: {err.strerror}; {hint}, or omit OUT to print "
                      "the model") from None
    print(out)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m handsim.cli sim|export-model ...``: the two commands without `rh8d`."""
    parser = CommandParser(prog="python -m handsim.cli",
                           description="The virtual RH8D and the hand's model files.")
    register(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))
    return run_command(parser, argv, _EXPECTED_ERRORS)


if __name__ == "__main__":
    sys.exit(main())
