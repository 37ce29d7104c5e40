"""The `rh8d ros2` subcommand: the bridge beside a real hand (``--port``) or a virtual one.

Subcommand contributed by :mod:`ros2bridge` to the `rh8d` command. Cyclone DDS loads only
when the command runs: without it the command says, in one line, how to install it. With
``--sim`` the physics-backed virtual hand runs in this process on the in-process transport,
in real time, its open hand around the object (staged by the ``place`` function the `rh8d`
command hands to :func:`register`, when it does).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from rh8d.cli_args import positive_seconds, real
from rh8d.description import Side
from ros2bridge.errors import BridgeError


class Placement(Protocol):
    """Where the open hand goes for a grasp (what :func:`experiments.placement.place` gives)."""

    @property
    def flange_pos(self) -> Any: ...
    @property
    def flange_quat(self) -> Any: ...
    @property
    def pregrasp_size_m(self) -> float: ...


#: (world, decoder, grasp type) -> the grasp's placement.
PlaceFn = Callable[[Any, Any, str], Placement]

#: Seconds without a sensor frame before the drivers and the controller call it stale.
STALE_AFTER_S = 0.5
#: The grasp type the virtual hand is staged for.
SIM_GRASP_TYPE = "tripod"


@dataclass
class _Options:
    place: PlaceFn | None


def register(commands: argparse._SubParsersAction[Any], place: PlaceFn | None = None) -> None:
    """Add `rh8d ros2` to the `rh8d` parser; ``place`` stages the virtual hand's grasp."""
    from handsim.objects import CATALOG  # the catalog's names only, no physics

    ros2 = commands.add_parser(
        "ros2", help="the hand, its fingertips and the grasp controller on ROS 2 topics",
        description="Publish the hand on ROS 2 topics over Eclipse Cyclone DDS (no ROS "
        "install needed): /rh8d/joint_states, /rh8d/joint_goals, "
        "/rh8d/fingertips/<finger>/wrench, /rh8d/diagnostics, /rh8d/grasp/state, "
        "/rh8d/robot_description; subscribe "
        "/rh8d/joint_commands and /rh8d/grasp/command. The domain is ROS_DOMAIN_ID, the "
        "middleware configuration CYCLONEDDS_URI. Runs until Ctrl-C or SIGTERM; needs "
        "rh8d-sdk[ros2].")
    where = ros2.add_mutually_exclusive_group()
    where.add_argument("--port", metavar="PORT", help="the hand's serial port")
    where.add_argument("--sim", action="store_true",
                       help="run the physics-backed virtual hand in this process")
    ros2.add_argument("--sensor-port", metavar="PORT",
                      help="the FTS3 board's serial port (required with --port)")
    ros2.add_argument("--side", choices=("right", "left"), default="right",
                      help="which hand: ids 30-38 (right) or 40-48 (left), and its URDF")
    ros2.add_argument("--rate", type=real(high=1000.0, above=0.0), default=50.0,
                      metavar="HZ", help="joint state rate (default 50)")
    ros2.add_argument("--max-age", type=positive_seconds, default=0.5, metavar="S",
                      help="a joint command stamped further than this from now is refused "
                      "(default 0.5)")
    ros2.add_argument("--namespace", default="/rh8d", metavar="NS",
                      help="the topics' prefix (default /rh8d)")
    ros2.add_argument("--object", choices=sorted(CATALOG), default="bottle", metavar="NAME",
                      help="with --sim: the object on the table, one of "
                      f"{', '.join(sorted(CATALOG))} (default bottle)")
    ros2.set_defaults(handler=lambda args: run(args, _Options(place)))


def run(args: argparse.Namespace, options: _Options) -> int:
    """``rh8d ros2``: start the bridge, serve until interrupted, close it."""
    from rh8d.cli_args import UsageError

    if args.port is None and not args.sim:
        raise UsageError("one of the arguments --port --sim is required")
    if args.port is not None and args.sensor_port is None:
        raise UsageError("argument --sensor-port: required with --port")
    if args.sim and args.sensor_port is not None:
        raise UsageError("argument --sensor-port: not with --sim (the virtual board is used)")
    if not args.namespace.startswith("/") or args.namespace.endswith("/"):
        raise UsageError(f"argument --namespace: a ROS 2 namespace is /name, got "
                         f"{args.namespace!r}")
    try:
        return _serve(args, options)
    except BridgeError as err:
        print(f"rh8d ros2: {err}", file=sys.stderr)
        return 1


def _serve(args: argparse.Namespace, options: _Options) -> int:
    from ros2bridge.dds import domain_id, require_cyclonedds

    require_cyclonedds()
    domain = domain_id()
    from ros2bridge.bridge import Bridge  # Cyclone DDS loads here

    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: done.set())
    stack = _Stack()
    try:
        hand, sensors, factory, ports = (_open_sim(args, options, stack) if args.sim
                                         else _open_hand(args))
        side: Side = args.side
        from handsim.model import urdf_path

        bridge = Bridge(hand, sensors, domain=domain, urdf=urdf_path(side).read_text(),
                        controller=factory, rate_hz=args.rate, max_age_s=args.max_age,
                        namespace=args.namespace, hand_port=ports[0], sensor_port=ports[1])
        stack.push(bridge.close)
        bridge.start()
        print(f"rh8d ros2: domain {domain}, topics under {args.namespace}, "
              f"hand {ports[0]}, sensors {ports[1]}", flush=True)
        try:
            while not done.wait(0.2) and not bridge.wait(0.0):
                pass
        except KeyboardInterrupt:
            pass
        if bridge.error is not None:
            raise BridgeError(f"the bridge stopped: {bridge.error!r}")
    finally:
        signal.signal(signal.SIGTERM, previous)
        stack.close()
    return 0


class _Stack:
    """Closers run in reverse order, each even if one before it failed."""

    def __init__(self) -> None:
        self._closers: list[Callable[[], object]] = []

    def push(self, closer: Callable[[], object]) -> None:
        self._closers.append(closer)

    def close(self) -> None:
        while self._closers:
            closer = self._closers.pop()
            try:
                closer()
            except Exception as err:
                print(f"rh8d ros2: while closing: {err}", file=sys.stderr)


def _open_hand(args: argparse.Namespace) -> tuple[Any, Any, Any, tuple[str, str]]:
    """The real hand's drivers, and a controller with the arm pose fixed (identity)."""
    from controller.loop import FixedArmPose, GraspLoop
    from fts3 import FTS3
    from rh8d.hand import RH8D
    from synergy import PostureDecoder

    hand = RH8D.open(args.port, args.side)
    try:
        sensors = FTS3(args.sensor_port, stale_after_s=STALE_AFTER_S)
        sensors.enable_time()
    except BaseException:
        hand.close()
        raise
    decoder = PostureDecoder.load()

    def factory(hand: RH8D, sensors: FTS3) -> GraspLoop:
        return GraspLoop(hand, sensors, decoder, FixedArmPose(), side=args.side,
                         frame_timeout_s=STALE_AFTER_S)
    return hand, sensors, factory, (args.port, args.sensor_port)


def _open_sim(args: argparse.Namespace, options: _Options,
              stack: _Stack) -> tuple[Any, Any, Any, tuple[str, str]]:
    """The virtual hand in this process (real time, in-process lines), staged open around
    the object when a ``place`` function was given, and its controller."""
    from controller.law import GraspType
    from controller.loop import GraspLoop
    from controller.params import ControllerParams
    from fts3 import FTS3
    from handsim.model import STALL_CURRENT_MA
    from handsim.simulation import Simulation
    from rh8d.description import ACTUATORS
    from rh8d.hand import RH8D
    from synergy import PostureDecoder

    if args.side != "right":
        from rh8d.cli_args import UsageError
        raise UsageError("argument --side: the virtual hand is a right hand")
    decoder = PostureDecoder.load()
    sim = Simulation(args.object, speed=1.0, transport="memory")
    stack.push(sim.close)
    params = ControllerParams()
    open_hand: dict[str, float] = {}
    if options.place is not None:
        placement = options.place(sim.world, decoder, SIM_GRASP_TYPE)
        open_hand = {"wrist_rotation": 0.0,
                     **decoder.decode(SIM_GRASP_TYPE, placement.pregrasp_size_m).targets}
        sim.world.reset(flange_pos=placement.flange_pos, flange_quat=placement.flange_quat,
                        q8=[open_hand[n] for n in ACTUATORS])
        sim.plant.sync()
        low = decoder.size_range[0]
        params = ControllerParams.model_validate(
            {**params.model_dump(),
             "size_limits_m": (low, max(placement.pregrasp_size_m, low + 1e-3))})
    hand = RH8D.open(sim.control_port)
    stack.push(hand.close)
    hand.set_current_limits({name: round(STALL_CURRENT_MA) for name in ACTUATORS})
    hand.command(open_hand or {"wrist_rotation": 0.0})
    sensors = FTS3(sim.sensor_port, stale_after_s=STALE_AFTER_S)
    stack.push(sensors.close)
    sensors.enable_time()
    sim.start()

    def factory(hand: RH8D, sensors: FTS3) -> GraspLoop:
        return GraspLoop(hand, sensors, decoder, sim, params=params,  # sim: the arm pose
                         frame_timeout_s=STALE_AFTER_S,
                         initial_grasp_type=GraspType.TRIPOD)
    return hand, sensors, factory, (sim.control_port, sim.sensor_port)
