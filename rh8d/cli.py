"""The `rh8d` subcommands of the rh8d package: scan, state and calibrate, on any hand.

Subcommands contributed by :mod:`rh8d` to the `rh8d` command.

A handler returns the exit status and lets typed errors (:class:`rh8d.errors.RH8DError`)
propagate: the `rh8d` dispatcher prints them as one line and exits with 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

from rh8d import calibrate as routine
from rh8d.bus import Bus, device_name
from rh8d.calibration import MX_SPEED_UNIT_TICKS_S, SPEED_UNIT_MAX, Calibration
from rh8d.cli_args import UsageError, baud_rate, id_range, integer, positive_seconds, real
from rh8d.control_table import MAIN_BOARD_MODEL_NUMBER
from rh8d.description import ACTUATORS
from rh8d.errors import fault_names
from rh8d.hand import RH8D

#: ``rh8d calibrate --auto`` defaults.
AUTO_SPEED_TICKS_S = 400.0
AUTO_CURRENT_LIMIT_MA = 300
AUTO_SETTLE_S = 0.3
#: The fastest goal speed (1023 units of 0.114 rev/min) in ticks a second.
SPEED_TICKS_S_MAX = SPEED_UNIT_MAX * MX_SPEED_UNIT_TICKS_S


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add this package's subcommands to the `rh8d` parser."""
    scan = commands.add_parser(
        "scan",
        help="list the devices on a bus: ids, model numbers, firmware",
        description="Ping every id in --ids and print the ones that answer, with model number "
        f"(main board {MAIN_BOARD_MODEL_NUMBER}), firmware version and what the device is.",
    )
    _port_options(scan)
    scan.add_argument("--ids", type=id_range, default=range(30, 49), metavar="FIRST-LAST",
                      help="ids to ping, e.g. 0-252 (default 30-48: both hands)")
    scan.set_defaults(handler=_scan)

    state = commands.add_parser(
        "state",
        help="print every joint's position, speed, current, temperature and faults",
        description="Read the hand's state with one SYNC_READ and print one line per joint: "
        "position (rad and degrees), goal, speed (rad/s), current (mA), temperature (C), "
        "whether it moves, and its hardware faults by name. Exits with 1, naming each joint and "
        "fault, when any joint reports a hardware fault.",
    )
    _port_options(state)
    _side_option(state)
    state.set_defaults(handler=_state)

    calibrate = commands.add_parser(
        "calibrate",
        help="measure each joint's tick range on the hand and write a calibration file",
        description="Record each joint's range and write the calibration JSON that "
        "RH8D.open(calibration=...) loads. By default torque goes off and you move every joint "
        "by hand through its whole range, then press Enter. With --auto each joint in turn is "
        "driven slowly, under a low current limit, to both ends of its travel until it stalls "
        "against its stop or reaches the travel's end, and back. A range that is reversed, "
        "under 200 ticks or beyond the servo's travel (0-4095) is refused and nothing is "
        "written. Torque and current limits are restored when it ends, also on Ctrl-C.",
    )
    _port_options(calibrate)
    _side_option(calibrate)
    calibrate.add_argument("--out", default="calibration.json", metavar="CAL.json",
                           help="the file to write (default: calibration.json)")
    calibrate.add_argument("--auto", action="store_true",
                           help="drive the joints to their ends instead of moving them by hand")
    calibrate.add_argument("--joints", nargs="+", choices=ACTUATORS, metavar="JOINT",
                           help="the joints to calibrate (default: all eight); the others "
                           "keep the --base calibration's ticks")
    calibrate.add_argument("--base", metavar="CAL.json",
                           help="the calibration to start from: its angles, current limits "
                           "and each joint's sense (default: the SDK's defaults)")
    calibrate.add_argument("--speed", type=real(high=SPEED_TICKS_S_MAX, above=0.0),
                           metavar="TICKS/S",
                           help=f"--auto: drive speed (default {AUTO_SPEED_TICKS_S:g} ticks a "
                           "second, about a tenth of a turn)")
    calibrate.add_argument("--current-limit", type=integer(1, 32767), metavar="MA",
                           help=f"--auto: each joint's current limit while it is driven "
                           f"(default {AUTO_CURRENT_LIMIT_MA} mA, never above its own)")
    calibrate.add_argument("--settle", type=positive_seconds, metavar="S",
                           help=f"--auto: how long a joint must stay still to be at an end "
                           f"(default {AUTO_SETTLE_S:g} s)")
    calibrate.add_argument("--json", action="store_true",
                           help="print the measured ranges as one JSON document")
    calibrate.set_defaults(handler=_calibrate)


def _port_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True,
                        help="serial port or pyserial URL of the hand's bus, e.g. /dev/ttyUSB0 or "
                        "the 'control:' path that 'rh8d sim' prints")
    parser.add_argument("--baudrate", type=baud_rate, default=1_000_000,
                        help="bus speed, a Dynamixel baud rate (default 1000000)")


def _side_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--side", choices=("right", "left"), default="right",
                        help="which hand: actuator ids 31-38 (right) or 41-48 (left)")


def _scan(args: argparse.Namespace) -> int:
    with Bus(args.port, baudrate=args.baudrate, retries=1) as bus:
        found = bus.scan(args.ids)
    if not found:
        print(f"no device answered on {args.port} (ids {args.ids.start}-{args.ids.stop - 1})")
        return 1
    for reply in found.values():
        what = device_name(reply.id) or "unknown device"
        print(f"id {reply.id:3d}  model {reply.model_number:5d}  firmware {reply.firmware:3d}  "
              f"{what}")
    return 0


def _state(args: argparse.Namespace) -> int:
    """Print the table; 1, with a line per faulty joint on stderr, if any reports a fault."""
    with RH8D.open(args.port, args.side, baudrate=args.baudrate) as hand:
        state = hand.read_state()  # closing writes nothing: the joints stay as they are
    for name in hand.joint_names:
        angle = state.positions_rad[name]
        print(f"{name:20s} {angle:+7.3f} rad {math.degrees(angle):+7.1f} deg  "
              f"goal {state.goals_rad[name]:+7.3f}  speed {state.speeds_rad_s[name]:+6.2f} rad/s  "
              f"current {state.currents_ma[name]:5d} mA  {state.temperatures_c[name]:3d} C  "
              f"{'moving' if state.moving[name] else 'still '}  "
              f"faults {', '.join(fault_names(state.hardware_errors[name])) or 'none'}")
    faulty = {name: bits for name, bits in state.hardware_errors.items() if bits}
    for name, bits in faulty.items():
        print(f"rh8d state: {name} (id {hand.ids[name]}) reports a hardware fault: "
              f"{', '.join(fault_names(bits))} (hardware error 0x{bits:02X})", file=sys.stderr)
    return 1 if faulty else 0


def _calibrate(args: argparse.Namespace) -> int:
    """``rh8d calibrate``: measure, check, write the file; the ranges on stdout."""
    auto_only = [f"--{name.replace('_', '-')}" for name in ("speed", "current_limit", "settle")
                 if getattr(args, name) is not None]
    if auto_only and not args.auto:
        raise UsageError(f"argument {auto_only[0]}: only with --auto")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise UsageError(f"argument --out: no directory {out.parent} to write {out.name} in")
    if out.is_dir():
        raise UsageError(f"argument --out: {out} is a directory; name the file to write")
    try:
        settings = routine.AutoSettings(
            speed_ticks_s=args.speed or AUTO_SPEED_TICKS_S,
            current_limit_ma=args.current_limit or AUTO_CURRENT_LIMIT_MA,
            settle_s=args.settle or AUTO_SETTLE_S)
    except ValueError as err:
        raise UsageError(f"argument --speed or --settle: {err}") from None
    base = Calibration.load(args.base) if args.base else Calibration()
    joints = tuple(args.joints or ACTUATORS)
    with RH8D.open(args.port, args.side, calibration=base, baudrate=args.baudrate) as hand:
        if args.auto:
            print(f"rh8d calibrate: driving {len(joints)} joint(s) to their ends at "
                  f"{settings.speed_ticks_s:g} ticks/s under {settings.current_limit_ma} mA; "
                  "Ctrl-C stops it", file=sys.stderr, flush=True)
            ranges = routine.find_ranges(hand, joints, settings,
                                         report=lambda line: print(line, file=sys.stderr,
                                                                   flush=True))
        else:
            ranges = _record_by_hand(hand, joints, sys.stdin, sys.stderr)
    calibration = routine.calibration_from_ranges(base, ranges)
    calibration.save(out)
    if args.json:
        print(json.dumps({"calibration": str(out), "side": args.side, "joints": {
            r.joint: {"tick_at_lower": r.tick_at_lower, "tick_at_upper": r.tick_at_upper,
                      "lower_end": r.lower_end, "upper_end": r.upper_end}
            for r in ranges}}, indent=2))
        return 0
    for r in ranges:
        joint = calibration.joints[r.joint]
        print(f"{r.joint:20s} ticks {r.tick_at_lower:4d} .. {r.tick_at_upper:4d} "
              f"({r.span:4d}) -> {joint.lower_rad:+.3f} .. {joint.upper_rad:+.3f} rad  "
              f"({r.lower_end}, {r.upper_end})")
    print(f"wrote {out}")
    return 0


def _record_by_hand(hand: RH8D, joints: tuple[str, ...], stdin: TextIO,
                    stderr: TextIO) -> list[routine.JointRange]:
    """The interactive routine: instructions and (on a terminal) a live table on ``stderr``,
    Enter (or the end of ``stdin``) to finish."""
    stop = threading.Event()

    def wait_for_enter() -> None:
        try:
            stdin.readline()
        finally:
            stop.set()

    print("rh8d calibrate: torque is off. Move every joint by hand through its whole range, "
          "from one stop to the other; then press Enter.", file=stderr, flush=True)
    live = stderr.isatty()
    drawn = [False]

    def show(seen: Mapping[str, tuple[int, int, int]]) -> None:
        if not live:
            return
        lines = [f"{name:20s} min {low:4d}  now {now:4d}  max {high:4d}  range {high - low:4d}"
                 for name, (low, now, high) in seen.items()]
        up = f"\x1b[{len(lines)}F" if drawn[0] else ""
        stderr.write(up + "".join(f"\x1b[2K{line}\n" for line in lines))
        stderr.flush()
        drawn[0] = True

    threading.Thread(target=wait_for_enter, name="calibrate: Enter", daemon=True).start()
    return routine.record_ranges(hand, joints, stop=stop, show=show)
