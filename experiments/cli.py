"""The command line shared by the example programs: one experiment, its options, its summary.

``python examples/<experiment>.py [options]`` runs it and prints a one-line summary on
stdout; with ``--json`` stdout holds exactly one JSON document (the outcome) and the summary
goes to stderr, so ``--json | jq .`` works. Exit status 0 when the outcome is a success.

Without ``--grasp`` a run uses the experiment's own grasp if the object suits it, else the
object's first suitable grasp, and says so on stderr; a ``--grasp`` the catalog does not list
for the object is a usage error (exit 2). On a real hand each step waits for Enter on a
terminal, or lasts ``--step-s`` seconds. ``--foxglove`` streams the run live to a Foxglove
WebSocket server on 127.0.0.1 (``--foxglove-port``, ``--host``; see :mod:`viewer.cli`).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from controller.law import GraspType
from controller.params import ControllerParams
from experiments.command import EXPECTED_ERRORS
from experiments.runner import LOT_KG, LOTS, Experiment, RunConfig, choose_grasp, run_experiment
from handsim import objects
from rh8d.cli_args import CommandParser, integer, one_line, positive_seconds, real
from seriallink.endpoint import TRANSPORTS
from viewer.cli import add_server_arguments, live_loop_hook
from viewer.errors import ViewerError
from viewer.live import LiveView

_positive = real(above=0.0)
#: What a run reports as one line with exit status 1 (ValueError: settings RunConfig refuses;
#: EOFError: the operator's stdin closed during a real hand's run, see :func:`ask_on_stderr`).
_FAILURES: tuple[type[BaseException], ...] = (*EXPECTED_ERRORS, ValueError, EOFError,
                                              ViewerError)


def _speed(text: str) -> float:
    """An argparse type: a positive finite speed, or 'max' (as fast as the host runs)."""
    if text in ("max", "inf"):
        return math.inf
    try:
        return _positive(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (or 'max')") from None


def build_parser(experiment: Experiment) -> argparse.ArgumentParser:
    """The options of ``experiment``'s program (its defaults in the help)."""
    parser = CommandParser(
        description=f"{experiment.title}. Runs on the virtual hand unless --port is given.")
    parser.add_argument("--port", help="the real hand's control port (e.g. /dev/ttyUSB0)")
    parser.add_argument("--sensor-port", help="the real hand's FTS3 sensor port")
    parser.add_argument("--object", choices=sorted(objects.CATALOG), default=experiment.object,
                        help=f"object from the catalog (default: {experiment.object})")
    parser.add_argument("--grasp", choices=[g.value for g in GraspType], metavar="TYPE",
                        help=f"grasp type ({', '.join(g.value for g in GraspType)}), one the "
                        f"catalog lists for the object (default: {experiment.grasp_type} if "
                        "the object suits it, else its first suitable grasp)")
    parser.add_argument("--mass", type=_positive, metavar="KG", help="override the object's mass")
    parser.add_argument("--friction", type=_positive, help="override the object's friction")
    parser.add_argument("--seed", type=integer(0), default=0, metavar="N",
                        help="seed of the virtual sensors' noise (default: 0)")
    if experiment.coin_lots:
        parser.add_argument("--lot-g", type=_positive, metavar="G",
                            help=f"mass of one lot of coins, landing at once, g (default: "
                            f"{1000 * LOT_KG:g})")
        parser.add_argument("--lots", type=integer(1), metavar="N",
                            help=f"how many lots fall in (default: {LOTS})")
    parser.add_argument("--speed", type=_speed, default=math.inf, metavar="K",
                        help="simulated seconds per wall second, or 'max' (default: max; "
                        "every frame waits for the controller, so results do not depend on it)")
    parser.add_argument("--transport", choices=TRANSPORTS, default="memory",
                        help="the virtual hand's serial lines: in process (default, fastest) "
                        "or ptys (the drivers' threads and the kernel's serial stack at work; "
                        "the same bytes and outcome)")
    parser.add_argument("--headless", action="store_true",
                        help="no window (the virtual runs never open one; kept for scripts)")
    parser.add_argument("--params", type=Path, metavar="PARAMS.json",
                        help="controller parameters (default: the tuned ones)")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help=f"where the log and plot go (default: runs/{experiment.name}/)")
    parser.add_argument("--step-s", type=positive_seconds, metavar="SECONDS",
                        help="on a real hand: each operator step lasts this long instead of "
                        "waiting for Enter (needed when stdin is not a terminal)")
    parser.add_argument("--json", action="store_true",
                        help="print the outcome as one JSON document on stdout (the summary "
                        "goes to stderr)")
    add_server_arguments(parser, switch=True)
    return parser


def ask_on_stderr(text: str) -> str:
    """Show an operator instruction on stderr and wait for Enter (stdout stays the outcome's).

    A closed stdin raises EOFError: a real hand's run does not go on without its operator.
    """
    print(text, end="", file=sys.stderr, flush=True)
    line = sys.stdin.readline() if sys.stdin is not None else ""
    if not line:
        raise EOFError("stdin is closed: on a real hand the operator confirms each step "
                       "with Enter (or give --step-s S)")
    return line


def _interactive() -> bool:
    """Stdin is a terminal (an operator can press Enter)."""
    return sys.stdin is not None and sys.stdin.isatty()


def main(experiment: Experiment, argv: Sequence[str] | None = None) -> int:
    """Run ``experiment`` with the options in ``argv``; 0 on success, 1 on a failed or
    stopped run (one line), 2 on bad options."""
    parser = build_parser(experiment)
    args = parser.parse_args(argv)

    def usage(message: str) -> int:
        print(f"{parser.prog}: error: {message}", file=sys.stderr)
        return 2
    if (args.port is None) != (args.sensor_port is None):
        return usage("give both --port and --sensor-port for a real hand")
    if args.step_s is not None and args.port is None:
        return usage("argument --step-s: it times the operator's steps on a real hand "
                     "(give --port and --sensor-port)")
    if args.port is not None and args.step_s is None and not _interactive():
        return usage("stdin is not a terminal: run it interactively or give --step-s S")
    try:
        grasp, note = choose_grasp(experiment, objects.get(args.object), args.grasp)
    except ValueError as err:
        return usage(f"argument --grasp: {one_line(err)}")
    if note:
        print(note, file=sys.stderr, flush=True)
    lot_g, lots = (args.lot_g, args.lots) if experiment.coin_lots else (None, None)
    views: list[LiveView] = []
    on_loop = live_loop_hook(args, views) if args.foxglove else None
    try:
        params = ControllerParams.load(args.params) if args.params else RunConfig().params
        config = RunConfig(object=args.object, mass_kg=args.mass, friction=args.friction,
                           grasp_type=grasp, seed=args.seed, speed=args.speed,
                           out_dir=args.out, port=args.port, sensor_port=args.sensor_port,
                           params=params, prompt=ask_on_stderr, step_s=args.step_s,
                           transport=args.transport,
                           lot_kg=None if lot_g is None else lot_g / 1000, lots=lots,
                           on_loop=on_loop)
        outcome = run_experiment(experiment, config)
    except _FAILURES as err:
        print(f"{experiment.name}: {one_line(err)}", file=sys.stderr)
        return 1
    finally:
        for view in views:
            view.close()
    if args.json:
        print(outcome.to_json(), flush=True)
    print(outcome.summary() + (f"; plot: {outcome.plot}" if outcome.plot else "")
          + (f"; stopped: {outcome.error}" if outcome.error else ""),
          file=sys.stderr if args.json else sys.stdout)
    return 0 if outcome.success else 1
