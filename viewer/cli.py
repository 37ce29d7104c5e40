"""``rh8d view`` and the ``--foxglove`` options: the live view started from the command line.

``rh8d view --port P --sensor-port S`` reads a real or virtual hand through the SDK's drivers
and streams its standard channels; ``--foxglove`` on an experiment (and on ``rh8d sim``)
streams the grasp controller's. Either way the server listens on 127.0.0.1 (``--host`` to
expose it deliberately) at ``--foxglove-port`` (default 8765), and only when asked.
"""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Callable
from typing import Any

from controller.loop import GraspLoop
from controller.scene import SCENE_RATE_HZ
from rh8d.cli_args import integer, positive_seconds, real
from rh8d.description import MAIN_BOARD_ID, Side
from viewer.live import DEFAULT_HOST, DEFAULT_PORT, LiveView
from viewer.stream import Tareable, ViewedHand, hand_services, stream_hand

#: Seconds without a sensor frame before the view's FTS3 driver calls the stream stale (the
#: view then waits for it to come back).
STALE_AFTER_S = 1.0


def add_server_arguments(parser: argparse.ArgumentParser, *, switch: bool) -> None:
    """``--foxglove-port`` and ``--host`` (and, with ``switch``, ``--foxglove`` to turn the
    live view on: a command that is not only a view listens on nothing without it)."""
    if switch:
        parser.add_argument("--foxglove", action="store_true",
                            help="stream the run live to Foxglove: a WebSocket server on "
                            "--host:--foxglove-port (needs rh8d-sdk[view])")
    parser.add_argument("--foxglove-port", type=integer(0, 65535), default=DEFAULT_PORT,
                        metavar="N", help=f"the Foxglove server's port (default {DEFAULT_PORT}; "
                        "0: any free one, printed)")
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help=f"address the server listens on (default {DEFAULT_HOST}: this "
                        "machine only; 0.0.0.0 exposes it to the network, deliberately)")


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``rh8d view`` to the ``rh8d`` parser."""
    view = commands.add_parser(
        "view", help="stream a hand's joints and fingertip forces live to Foxglove",
        description="Read the hand (real, or virtual: the ports `rh8d sim` prints) through the "
        "SDK's drivers and stream its joint states, frames and fingertip forces to a Foxglove "
        "WebSocket server, with services to tare the sensors and clear the servos' errors, "
        "until Ctrl-C. In Foxglove: Open connection, Foxglove WebSocket, the URL printed; "
        "import the layout `python -m viewer.layouts --path` names.")
    view.add_argument("--port", required=True, help="the hand's control port")
    view.add_argument("--sensor-port", required=True, help="the FTS3 sensor port")
    view.add_argument("--side", choices=sorted(MAIN_BOARD_ID), default="right",
                      help="which hand (default: right)")
    view.add_argument("--calibration", metavar="CAL.json",
                      help="the hand's tick-to-radian calibration (default: the published "
                      "ranges)")
    view.add_argument("--rate", type=real(above=0.0), default=SCENE_RATE_HZ, metavar="HZ",
                      help=f"most messages a second (default {SCENE_RATE_HZ:g})")
    view.add_argument("--duration", type=positive_seconds, metavar="S",
                      help="stop after S seconds (default: until Ctrl-C)")
    add_server_arguments(view, switch=False)
    view.set_defaults(handler=run_view)


def urdf_text(side: Side) -> str:
    """The shipped URDF of ``side``."""
    from handsim.model import urdf_path

    return urdf_path(side).read_text()


def start_live_view(args: argparse.Namespace, side: Side, hand: ViewedHand | None,
                    sensors: Tareable | None) -> LiveView:
    """The server the options ask for, with the hand's services; says where on stderr."""
    view = LiveView(host=args.host, port=args.foxglove_port, urdf=urdf_text(side), side=side,
                    services=hand_services(hand, sensors))
    print(f"foxglove: {view.url}", file=sys.stderr, flush=True)
    return view


def run_view(args: argparse.Namespace) -> int:
    """``rh8d view``: stream until Ctrl-C (or ``--duration``); prints how many published."""
    from fts3 import FTS3
    from rh8d.hand import RH8D

    side: Side = args.side
    with RH8D.open(args.port, side, calibration=args.calibration) as hand, \
            FTS3(args.sensor_port, stale_after_s=STALE_AFTER_S) as sensors, \
            start_live_view(args, side, hand, sensors) as view:
        stop = threading.Event()
        timer = None if args.duration is None else threading.Timer(args.duration, stop.set)
        if timer is not None:
            timer.start()
        try:
            count = stream_hand(hand, sensors, view.publish,
                                side=side, rate_hz=args.rate, stop=stop)
        finally:
            if timer is not None:
                timer.cancel()
    print(f"{count} frames streamed")
    return 0


def live_loop_hook(args: argparse.Namespace,
                   views: list[LiveView]) -> Callable[[GraspLoop], None]:
    """A hook that gives an experiment's grasp loop a live view, started when the loop is
    built with the options in ``args`` and appended to ``views`` for the caller to close.
    It offers no services: a tare in the middle of a grasp would change the run."""
    def attach(loop: GraspLoop) -> None:
        view = start_live_view(args, "right", None, None)
        views.append(view)
        loop.add_scene_listener(view.publish)
    return attach


def add_sim_options(sim: argparse.ArgumentParser) -> None:
    """Give ``rh8d sim`` the ``--foxglove`` options: the virtual hand it serves is then also
    streamed live, read through the drivers on its own ports as ``rh8d view`` reads it."""
    add_server_arguments(sim, switch=True)
    serve = sim.get_default("handler")

    def handler(args: argparse.Namespace) -> int:
        if not args.foxglove:
            result: int = serve(args)
            return result
        if not args.sensors:
            from rh8d.cli_args import UsageError

            raise UsageError("argument --foxglove: the view streams the fingertip sensors "
                             "too (drop --no-sensors)")
        import_foxglove_first()
        from handsim import hand as virtual_hand

        def ready(hand: Any) -> None:
            threading.Thread(target=_view_ports, args=(args, hand), name="live-view",
                             daemon=True).start()
        return virtual_hand.run(args, on_ready=ready)
    sim.set_defaults(handler=handler)


def import_foxglove_first() -> None:
    """Fail before anything starts when the SDK is missing (one line, exit 1)."""
    from viewer.live import import_foxglove

    import_foxglove()


def _view_ports(args: argparse.Namespace, served: Any) -> None:
    """Stream the hand served on ``served``'s ports until it closes (its ports go away)."""
    from fts3 import FTS3
    from rh8d.hand import RH8D

    side: Side = args.side
    try:
        with RH8D.open(served.control_port, side) as hand, \
                FTS3(served.sensor_port, stale_after_s=STALE_AFTER_S) as sensors, \
                start_live_view(args, side, hand, sensors) as view:
            stream_hand(hand, sensors, view.publish, side=side)
    except Exception as err:  # the server could not start, or the hand's ports went away
        closing = getattr(served, "_closed", None)  # Ctrl-C closed the hand: nothing to say
        if closing is None or not closing.is_set():
            print(f"rh8d sim: live view stopped: {err}", file=sys.stderr, flush=True)
