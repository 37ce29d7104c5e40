"""`rh8d doctor`: the bring-up check a new owner runs first; says what is wrong and where.

``rh8d doctor --port P [--sensor-port S] [--side right|left] [--json]``.

One pass over what must be right before anything else works: the port opens (and refuses a
second client while the bus has it), the USB adapter's latency timer, every device of the
hand answers (model, firmware), each servo's return delay, temperature and voltage against
its limits, hardware faults by joint, the bus's round-trip time, and with ``--sensor-port``
the FTS3 stream's rate, staleness and which fingertips report valid data. It only reads: no
register is written, so no joint moves and no fault is cleared. Each finding is a
:class:`Check` (ok, warn or fail); the hand is healthy when none failed, and the command
exits with 0 only then.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fts3.driver import FTS3
from fts3.errors import FTS3Error
from fts3.frames import SENSOR_NAMES, ForceFrame
from rh8d.bus import Bus, device_name
from rh8d.cli_args import baud_rate, one_line, positive_int, positive_seconds
from rh8d.control_table import ACTUATOR, Register
from rh8d.description import hand_ids
from rh8d.errors import BusError, BusTimeoutError, RH8DError, StatusPacketError, fault_names
from rh8d.latency import (
    SYSFS_USB_SERIAL,
    LatencyTimerWarning,
    fix_command,
    read_latency_timer,
    usb_serial_name,
)
from rh8d.recovery import (
    MAX_VOLTAGE_LIMIT,
    MIN_VOLTAGE_LIMIT,
    PRESENT_VOLTAGE,
    PROTECTION_BLOCK,
    Protection,
)
from seriallink.errors import LinkError, PortBusyError
from seriallink.port import open_port

Status = Literal["ok", "warn", "fail"]
_RANK: dict[Status, int] = {"ok": 0, "warn": 1, "fail": 2}

RETURN_DELAY = ACTUATOR["return_delay"]

#: A round trip above this is a warning: the bus then cannot keep a fast control loop.
SLOW_ROUND_TRIP_S = 0.003
#: A servo this close to its temperature limit is a warning.
TEMPERATURE_MARGIN_C = 10
#: The sensor stream fails the check when no frame comes for this long (FTS3's default
#: staleness limit).
SENSOR_STALE_S = 0.1


@dataclass(frozen=True)
class Check:
    """One finding: what was checked, on what (a port, a joint, a fingertip), and the verdict."""

    name: str
    subject: str
    status: Status
    detail: str
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Report:
    """Every check of one run; healthy when none failed."""

    checks: tuple[Check, ...]

    @property
    def healthy(self) -> bool:
        return not self.failures

    @property
    def failures(self) -> list[str]:
        """One line per failed check, naming its subject (the joint, the fingertip, the port)."""
        return [f"{c.subject}: {c.detail}" for c in self.checks if c.status == "fail"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "healthy": self.healthy,
            "failures": self.failures,
            "warnings": [f"{c.subject}: {c.detail}" for c in self.checks if c.status == "warn"],
            "checks": [
                {"check": c.name, "subject": c.subject, "status": c.status, "detail": c.detail,
                 **c.data}
                for c in self.checks
            ],
        }

    def table(self) -> str:
        width = max(len(c.subject) for c in self.checks)
        lines = [f"{'STATUS':6}  {'CHECK':13}  {'SUBJECT':{width}}  DETAIL"]
        lines += [f"{c.status.upper():6}  {c.name:13}  {c.subject:{width}}  {c.detail}"
                  for c in self.checks]
        failed = sum(c.status == "fail" for c in self.checks)
        warned = sum(c.status == "warn" for c in self.checks)
        lines.append("healthy" + (f" ({warned} warnings)" if warned else "") if not failed
                     else f"NOT healthy: {failed} failed, {warned} warnings")
        return "\n".join(lines)


def diagnose(
    port: str,
    *,
    side: Literal["right", "left"] = "right",
    baudrate: int = 1_000_000,
    sensor_port: str | None = None,
    pings: int = 100,
    sensor_s: float = 1.0,
    sysfs: Path = SYSFS_USB_SERIAL,
) -> Report:
    """Check the hand on ``port`` (and its sensors on ``sensor_port``); read-only."""
    usb_name = usb_serial_name(port)
    before = None if usb_name is None else read_latency_timer(usb_name, sysfs)
    checks: list[Check] = []
    try:
        with warnings.catch_warnings():  # the doctor reports the latency timer itself
            warnings.simplefilter("ignore", LatencyTimerWarning)
            bus = Bus(port, baudrate=baudrate, retries=1)
    except (RH8DError, OSError) as exc:
        checks.append(Check("port", port, "fail", one_line(exc)))
        checks.append(latency_timer_check(port, before, None, sysfs))
    else:
        with bus:
            checks.append(Check("port", port, "ok", f"opened at {baudrate} bps"))
            checks.append(exclusive_check(port, baudrate))
            after = None if usb_name is None else read_latency_timer(usb_name, sysfs)
            checks.append(latency_timer_check(port, before, after, sysfs))
            device_checks = [device_check(bus, id) for id in hand_ids(side)]
            checks += device_checks
            answering = [c.data["id"] for c in device_checks if "model_number" in c.data]
            checks.append(round_trip_check(bus, answering, pings))
    if sensor_port is not None:
        checks += sensor_checks(sensor_port, sensor_s)
    return Report(tuple(checks))




def _who(id: int) -> str:
    return f"{device_name(id) or 'device'} (id {id})"


def exclusive_check(port: str, baudrate: int) -> Check:
    """While the bus holds ``port``, a second client must be refused (one client per port)."""
    if "://" in port:
        return Check("exclusive", port, "ok", "a pyserial URL: opened as is, there is no lock")
    try:
        second = open_port(port, baudrate=baudrate, timeout=0)
    except PortBusyError:
        return Check("exclusive", port, "ok", "a second client is refused while the bus has it")
    except LinkError as exc:
        return Check("exclusive", port, "warn", f"a second open failed: {one_line(exc)}")
    second.close()
    return Check("exclusive", port, "fail",
                 "a second client could open the port too; its replies would be mixed up "
                 "with the bus's")


def latency_timer_check(port: str, before: int | None, after: int | None,
                        sysfs: Path = SYSFS_USB_SERIAL) -> Check:
    """The FTDI latency timer before opening and while open (None: not a USB adapter's)."""
    name = usb_serial_name(port)
    if name is None or (before is None and after is None):
        what = "not a USB serial adapter" if name is None else f"{name} exposes no latency timer"
        return Check("latency timer", port, "ok", f"{what}: nothing to set")
    timer = after if after is not None else before
    assert timer is not None
    data: dict[str, Any] = {"latency_timer_ms": before if before is not None else timer,
                            "fix": None}
    if timer > 1:
        data["fix"] = fix_command(name, sysfs)
        return Check("latency timer", port, "fail",
                     f"{timer} ms: every reply waits up to {timer} ms; set it to 1 ms with: "
                     f"{data['fix']}", data)
    if before is not None and before > 1:
        data["fix"] = fix_command(name, sysfs)
        return Check("latency timer", port, "warn",
                     f"{before} ms at rest, 1 ms only while this program has the port open "
                     f"(low-latency mode); set it for good with: {data['fix']}", data)
    return Check("latency timer", port, "ok", f"{timer} ms", data)


def device_check(bus: Bus, id: int) -> Check:
    """Device ``id`` answers a PING; for a servo also its registers against their limits."""
    subject = _who(id)
    data: dict[str, Any] = {"id": id, "joint": device_name(id)}
    try:
        reply = bus.ping(id)
    except BusTimeoutError:
        return Check("device", subject, "fail",
                     f"does not answer (check its cable and power, and that it has id {id} "
                     f"at {bus.baudrate} bps)", data)
    except BusError as exc:
        return Check("device", subject, "fail", one_line(exc), data)
    data.update(model_number=reply.model_number, firmware=reply.firmware)
    found: list[tuple[Status, str]] = [
        ("ok", f"model {reply.model_number}, firmware {reply.firmware}")]
    board = device_name(id) == "main board"
    try:
        found.append(_return_delay(bus, id, data))
        if not board:
            found += _faults(bus, id, data)
            found += _protection(bus, id, data)
    except BusError as exc:
        found.append(("fail", f"reading its registers failed: {one_line(exc)}"))
    found.sort(key=lambda finding: -_RANK[finding[0]])  # the worst first, then the rest
    return Check("device", subject, found[0][0], "; ".join(text for _, text in found), data)


def _read(bus: Bus, id: int, register: Register) -> int:
    return bus.read(id, register, alerts=False)


def _return_delay(bus: Bus, id: int, data: dict[str, Any]) -> tuple[Status, str]:
    try:
        delay_s = _read(bus, id, RETURN_DELAY) * RETURN_DELAY.scale
    except StatusPacketError as exc:
        return "warn", ("return delay not readable "
                        f"({exc.status_error.name if exc.status_error else exc.error})")
    data["return_delay_us"] = round(delay_s * 1e6)
    if delay_s > bus.return_delay_s:
        return "fail", (f"return delay {delay_s * 1e6:.0f} us, above the "
                        f"{bus.return_delay_s * 1e6:.0f} us the bus allows per reply: set "
                        f"register {RETURN_DELAY.address} lower")
    return "ok", f"return delay {delay_s * 1e6:.0f} us"


def _faults(bus: Bus, id: int, data: dict[str, Any]) -> list[tuple[Status, str]]:
    bits = _read(bus, id, ACTUATOR["hardware_error"])
    data["hardware_error"] = bits
    data["faults"] = fault_names(bits)
    if bits:
        return [("fail", f"hardware fault {', '.join(fault_names(bits))} "
                         f"(hardware error 0x{bits:02X})")]
    return []


def _protection(bus: Bus, id: int, data: dict[str, Any]) -> list[tuple[Status, str]]:
    """Temperature and voltage against their limits, with one READ (rh8d.recovery's block)."""
    try:
        reading = Protection(**bus.read_many(id, PROTECTION_BLOCK, alerts=False))
    except StatusPacketError as exc:
        return [("warn", f"temperature and voltage not readable "
                         f"({exc.status_error.name if exc.status_error else exc.error})")]
    return [_temperature(reading, data), _voltage(reading, data)]


def _temperature(reading: Protection, data: dict[str, Any]) -> tuple[Status, str]:
    celsius, limit = reading.present_temperature, reading.temperature_limit
    data.update(temperature_c=celsius, temperature_limit_c=limit)
    text = f"{celsius} C (limit {limit} C)"
    if celsius >= limit:
        return "fail", f"{text}: at its limit, let it cool"
    if celsius >= limit - TEMPERATURE_MARGIN_C:
        return "warn", f"{text}: within {TEMPERATURE_MARGIN_C} C of its limit"
    return "ok", text


def _voltage(reading: Protection, data: dict[str, Any]) -> tuple[Status, str]:
    volts = reading.present_voltage * PRESENT_VOLTAGE.scale
    low = reading.min_voltage_limit * MIN_VOLTAGE_LIMIT.scale
    high = reading.max_voltage_limit * MAX_VOLTAGE_LIMIT.scale
    data.update(voltage_v=round(volts, 1), voltage_limits_v=[round(low, 1), round(high, 1)])
    text = f"{volts:.1f} V (limits {low:.1f}-{high:.1f} V)"
    if not low <= volts <= high:
        return "fail", f"{text}: outside its limits, check the power supply"
    return "ok", text


def round_trip_check(bus: Bus, ids: Iterable[int], pings: int) -> Check:
    """Median and p99 PING round trip over ``pings`` pings spread over ``ids``."""
    targets = list(ids)
    if not targets:
        return Check("round trip", bus.port_name, "warn", "skipped: no device answered")
    times: list[float] = []
    for i in range(pings):
        start = time.perf_counter()
        try:
            bus.ping(targets[i % len(targets)])
        except BusError:
            continue
        times.append(time.perf_counter() - start)
    lost = pings - len(times)
    if not times:
        return Check("round trip", bus.port_name, "fail", f"all {pings} pings unanswered",
                     {"pings": pings, "lost": lost})
    median = statistics.median(times)
    p99 = sorted(times)[math.ceil(0.99 * len(times)) - 1]
    data = {"pings": pings, "lost": lost, "median_ms": round(median * 1e3, 3),
            "p99_ms": round(p99 * 1e3, 3)}
    text = f"median {median * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms over {len(times)} pings"
    if lost:
        return Check("round trip", bus.port_name, "fail",
                     f"{lost} of {pings} pings unanswered; {text}", data)
    if p99 > SLOW_ROUND_TRIP_S:
        return Check("round trip", bus.port_name, "warn",
                     f"{text}: above {SLOW_ROUND_TRIP_S * 1e3:.0f} ms (check the latency timer "
                     "and the host's load)", data)
    return Check("round trip", bus.port_name, "ok", text, data)


def sensor_checks(port: str, seconds: float, stale_s: float = SENSOR_STALE_S) -> list[Check]:
    """The FTS3 stream over ``seconds``: its rate and longest gap (a gap above ``stale_s``
    fails it), and each fingertip's data."""
    try:
        with FTS3(port, stale_after_s=stale_s) as sensors:
            frames = _collect(sensors, seconds)
            rejects = sensors.stats.rejects
    except (FTS3Error, OSError) as exc:
        return [Check("sensor stream", port, "fail", one_line(exc))]
    span = frames[-1].host_time_s - frames[0].host_time_s
    rate = (len(frames) - 1) / span if span > 0 else 0.0
    gaps = np.diff([f.host_time_s for f in frames])
    max_gap = float(gaps.max()) if gaps.size else 0.0
    data = {"frames": len(frames), "rate_hz": round(rate, 1), "max_gap_s": round(max_gap, 4),
            "rejected_lines": rejects}
    text = f"{rate:.1f} Hz, longest gap {max_gap * 1e3:.0f} ms over {len(frames)} frames"
    if rejects:
        stream = Check("sensor stream", port, "warn", f"{text}; {rejects} malformed lines", data)
    else:
        stream = Check("sensor stream", port, "ok", text, data)
    return [stream, *(_fingertip_check(i, frames) for i in range(len(SENSOR_NAMES)))]


def _collect(sensors: FTS3, seconds: float) -> list[ForceFrame]:
    """Every frame for ``seconds`` (StaleStreamError if the stream stops)."""
    frames: list[ForceFrame] = []
    end = time.monotonic() + seconds
    for frame in sensors.frames():
        frames.append(frame)
        if frame.host_time_s >= end:
            break
    return frames


def _fingertip_check(index: int, frames: list[ForceFrame]) -> Check:
    name = SENSOR_NAMES[index]
    valid = sum(bool(np.isfinite(frame.forces_n[index]).all()) for frame in frames)
    data = {"fingertip": name, "valid_frames": valid, "frames": len(frames)}
    if valid == len(frames):
        return Check("fingertip", name, "ok", "valid data in every frame", data)
    if valid == 0:
        return Check("fingertip", name, "fail",
                     "no valid data (sensor missing, unplugged or broken)", data)
    return Check("fingertip", name, "fail", f"valid data in only {valid} of {len(frames)} frames",
                 data)


# The command.


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``rh8d doctor`` to the `rh8d` parser."""
    doctor = commands.add_parser(
        "doctor",
        help="bring-up check of a hand (and its sensors): what is wrong, and where",
        description="Check the port, the USB latency timer, that every device of the hand "
        "answers (model, firmware), each servo's return delay, temperature, voltage and "
        "hardware faults, the bus round-trip time and, with --sensor-port, the FTS3 stream "
        "and each fingertip. Reads only. Exits with 0 when healthy, else 1 with a line per "
        "failure naming the joint or fingertip.",
    )
    doctor.add_argument("--port", required=True,
                        help="the hand's bus: /dev/ttyUSB0, or the 'control:' path of 'rh8d sim'")
    doctor.add_argument("--sensor-port", help="the FTS3 board's port (default: not checked)")
    doctor.add_argument("--side", choices=("right", "left"), default="right",
                        help="which hand: ids 30-38 (right) or 40-48 (left)")
    doctor.add_argument("--baudrate", type=baud_rate, default=1_000_000,
                        help="bus speed, a Dynamixel baud rate (default 1000000)")
    doctor.add_argument("--pings", type=positive_int, default=100,
                        help="pings timed for the round trip (default 100)")
    doctor.add_argument("--sensor-seconds", type=positive_seconds, default=1.0, metavar="S",
                        help="how long the sensor stream is watched (default 1)")
    doctor.add_argument("--json", action="store_true",
                        help="print one JSON document on stdout instead of the table")
    doctor.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Print the report (table or JSON) on stdout, each failure on stderr; 0 if healthy."""
    report = diagnose(args.port, side=args.side, baudrate=args.baudrate,
                      sensor_port=args.sensor_port, pings=args.pings,
                      sensor_s=args.sensor_seconds)
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.table(), flush=True)
    for failure in report.failures:
        print(f"rh8d doctor: {failure}", file=sys.stderr)
    return 0 if report.healthy else 1
