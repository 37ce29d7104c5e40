"""The virtual RH8D as one product: servo bus, main board, actuators, plant, clock and FTS3 board.

``VirtualHand`` is an emulated RH8D on ptys (or, with ``transport="memory"``, on in-process
lines, :mod:`seriallink.memory`), in-process (a context manager) or as a process.

::

    with VirtualHand(paced=False) as hand:
        bus = Bus(hand.control_port)            # any Protocol 2.0 host, byte for byte
        hand.servo(36).registers.read(36, 2)    # what the emulated servo holds
        hand.raise_alert(36, HardwareFault.OVERLOAD)

As a process (what ``rh8d sim`` runs)::

    python -m handsim [--side left] [--no-pacing] [--bit-flip-rate 0.01] [--late-rate 0.1] ...

prints ``control: /dev/pts/N`` and ``sensors: /dev/pts/M`` and serves until interrupted.

Plugging in a physics world: pass ``plant=`` (a :class:`~rh8d.emulator.plant.ServoPlant`;
default :class:`~rh8d.emulator.plant.KinematicPlant`) and ``external_clock=True``. No thread then
moves the servos; the simulator calls :meth:`VirtualHand.advance` after each physics step, which
pushes every actuator's goal registers into the plant, advances it and stores its readings
(position, speed, current, temperature; protection included). With the internal clock a thread
calls it with the real elapsed time every ``tick_s`` (2 ms) while a servo moves or counts
toward an overload, every 20 ms when the hand is at rest, and at once after a goal write.
For lockstep pacing ("the sensor frames pace everything") a simulator emits a sensor frame, then
``n = hand.wait_goal_write(n, timeout)`` returns once the controller's next packet that writes a
goal position (its SYNC_WRITE) has been applied, and only then advances the physics. The FTS3
board's forces come from ``hand.board.set_force_source(fn)``; palm sensors are main-board
registers (``hand.servo(30).registers.write(94, 2, value)``).
"""

from __future__ import annotations

import argparse
import math
import signal
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import TYPE_CHECKING

from rh8d.calibration import Calibration
from rh8d.cli_args import (
    CommandParser,
    UsageError,
    baud_rate,
    integer,
    probability,
    seconds,
    servo_id,
)
from rh8d.description import ACTUATORS, MAIN_BOARD_ID, Side, hand_ids
from rh8d.emulator.firmware import ActuatorFirmware, Firmware
from rh8d.emulator.plant import KinematicPlant, ServoPlant
from rh8d.emulator.servo_bus import NO_FAULTS, BusStats, Faults, ServoBus
from seriallink.endpoint import Transport
from seriallink.worker import Worker

if TYPE_CHECKING:
    from fts3.emulator import VirtualFTS3Board

#: How often the internal clock advances the plant while a servo moves or is overloading, s.
TICK_S = 0.002
#: How often it advances a hand at rest, s (a goal write wakes it at once).
IDLE_TICK_S = 0.02
#: ``rh8d sim --late-delay`` default, s: a late reply misses the driver's default 10 ms window.
LATE_DELAY_S = 0.05


def rest_ticks() -> list[int]:
    """Where the actuators start: each joint at 0 rad, or its nearest limit."""
    joints = Calibration().joints
    return [joints[name].to_ticks(0.0) for name in ACTUATORS]


class VirtualHand:
    """An emulated RH8D serving its control port (and, with ``sensors``, an FTS3 board).

    ``stable_path``: the control port is also reached through this symlink, which survives
    :meth:`unplug` and :meth:`replug` (as udev's ``/dev/serial/by-id/...`` names do).
    """

    def __init__(
        self,
        side: Side = "right",
        *,
        paced: bool = True,
        faults: Faults = NO_FAULTS,
        sensors: bool = True,
        plant: ServoPlant | None = None,
        external_clock: bool = False,
        baudrate: int = 1_000_000,
        tick_s: float = TICK_S,
        stable_path: str | None = None,
        transport: Transport = "pty",
    ) -> None:
        if side not in MAIN_BOARD_ID:
            raise ValueError(f"side must be 'right' or 'left', got {side!r}")
        if not tick_s > 0:
            raise ValueError(f"tick_s must be positive, got {tick_s}")
        base = MAIN_BOARD_ID[side]
        self.side = side
        self.plant: ServoPlant = plant if plant is not None else KinematicPlant(rest_ticks())
        self.main_board = Firmware(base)
        self.actuators = [
            ActuatorFirmware(base + 1 + i, self.plant.reading(i)) for i in range(len(ACTUATORS))
        ]
        self._devices = {d.id: d for d in (self.main_board, *self.actuators)}
        self._bus = ServoBus(list(self._devices.values()), baudrate=baudrate, paced=paced,
                             faults=faults, stable_path=stable_path, transport=transport)
        try:
            self.board: VirtualFTS3Board | None = _start_board(transport) if sensors else None
        except BaseException:
            self._bus.close()
            raise
        self.sensor_port: str | None = self.board.path if self.board is not None else None
        self._closed = threading.Event()  # also the clock's stop event
        self._tick_s = tick_s
        self._clock = None if external_clock else Worker(
            self._run_clock, name="virtual-hand clock", stop=self._closed, keep_error=False
        )
        self._bus.start()
        if self._clock is not None:
            self._clock.start()

    @property
    def control_port(self) -> str:
        """The servo bus's port name (a new one after :meth:`replug` without ``stable_path``)."""
        return self._bus.path

    # Inspection and fault injection.

    def unplug(self) -> None:
        """Pull the control port's cable: its pty closes, the host's reads and writes fail."""
        self._bus.unplug()

    def replug(self) -> str:
        """Plug the control port in again (at ``stable_path`` if given); its port name.

        The servos kept running meanwhile and keep their registers.
        """
        return self._bus.replug()

    def servo(self, id: int) -> Firmware:
        """The emulated firmware of device ``id`` (the main board included)."""
        try:
            return self._devices[id]
        except KeyError:
            known = sorted(self._devices)
            raise KeyError(f"no device {id} on this hand; its ids are {known}") from None

    def raise_alert(self, id: int, bits: int) -> None:
        """Give actuator ``id`` a hardware fault (register 47 bits): torque off, alert on."""
        device = self.servo(id)
        if not isinstance(device, ActuatorFirmware):
            raise ValueError(f"device {id} is the main board, which has no hardware-error register")
        device.raise_alert(bits)

    def set_faults(self, faults: Faults) -> None:
        """Inject these faults from the next reply on (``Faults()`` turns them off)."""
        self._bus.set_faults(faults)

    @property
    def faults(self) -> Faults:
        """The faults injected now."""
        return self._bus.faults

    @property
    def bus_stats(self) -> BusStats:
        """What the emulated bus saw."""
        return self._bus.stats

    # The clock.

    def advance(self, dt: float) -> None:
        """Goal registers into the plant, the plant ``dt`` seconds on, readings into registers.

        ``dt`` must be a finite time >= 0 (ValueError, before anything moves).
        """
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite time >= 0 seconds, got {dt}")
        plant, actuators = self.plant, self.actuators
        command, reading = plant.command, plant.reading
        for i, actuator in enumerate(actuators):
            command(i, actuator.command())
        plant.advance(dt)
        for i, actuator in enumerate(actuators):
            actuator.update(reading(i), dt)

    @property
    def goal_writes(self) -> int:
        """How many packets have written a goal position so far."""
        return self._bus.goal_writes

    def wait_goal_write(self, after: int, timeout: float) -> int:
        """Block until a packet writing a goal arrives after count ``after``; the new count."""
        return self._bus.wait_goal_write(after, timeout)

    def _run_clock(self, stop: threading.Event) -> None:
        """Tick at the period, or sooner when a goal write changed some servo's command."""
        last = time.perf_counter()
        period = self._tick_s
        goals = self.goal_writes
        commands = [a.command() for a in self.actuators]
        while not stop.is_set():
            goals = self.wait_goal_write(goals, max(0.0, last + period - time.perf_counter()))
            now = time.perf_counter()
            latest = [a.command() for a in self.actuators]
            if now < last + period and latest == commands:
                continue  # a goal write that changed nothing: no need to tick early
            commands = latest
            self.advance(now - last)
            last = now
            busy = any(actuator.busy for actuator in self.actuators)
            period = self._tick_s if busy else max(self._tick_s, IDLE_TICK_S)

    # Life cycle.

    def wait(self) -> None:
        """Block until :meth:`close` (from another thread or a signal handler)."""
        self._closed.wait()

    def close(self) -> None:
        """Stop the clock, the bus and the board, and close their ptys. Idempotent."""
        if self._closed.is_set():
            return
        self._closed.set()
        if self._clock is not None:
            self._clock.stop(timeout_s=1.0)  # from the clock itself: without waiting
        self._bus.close()
        if self.board is not None:
            self.board.close()

    def __enter__(self) -> VirtualHand:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _start_board(transport: Transport) -> VirtualFTS3Board:
    """The FTS3 board, imported only when wanted (it pulls in the fts3 codec)."""
    from fts3.emulator import VirtualFTS3Board

    board = VirtualFTS3Board(transport=transport)
    board.start()
    return board


# The process (`rh8d sim`, `python -m handsim`).


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rh8d sim`` / ``python -m handsim``.

    Each is checked as it is parsed (one-line argparse error, exit 2); what depends on the
    hand (``--silent`` and ``--alert`` ids of the chosen ``--side``) is checked by :func:`run`,
    which raises :class:`~rh8d.cli_args.UsageError` before it starts anything.
    """
    parser.add_argument("--side", choices=sorted(MAIN_BOARD_ID), default="right",
                        help="which hand: ids 30-38 (right) or 40-48 (left)")
    parser.add_argument("--no-pacing", dest="paced", action="store_false",
                        help="reply at once instead of at the wire speed of --baudrate")
    parser.add_argument("--baudrate", type=baud_rate, default=1_000_000,
                        help="bus speed the replies are paced at, a Dynamixel baud rate "
                             "(default 1000000)")
    parser.add_argument("--no-sensors", dest="sensors", action="store_false",
                        help="do not start the virtual FTS3 board")
    parser.add_argument("--bit-flip-rate", type=probability, default=0.0, metavar="P",
                        help="probability that a reply byte gets one bit flipped")
    parser.add_argument("--drop-rate", type=probability, default=0.0, metavar="P",
                        help="probability that a reply byte is lost")
    parser.add_argument("--reply-delay", type=seconds, default=0.0, metavar="SECONDS",
                        help="extra delay before every reply")
    parser.add_argument("--late-rate", type=probability, default=0.0, metavar="P",
                        help="probability that a reply is held back --late-delay more")
    parser.add_argument("--late-delay", type=seconds, default=LATE_DELAY_S, metavar="SECONDS",
                        help=f"how much later a late reply comes (default {LATE_DELAY_S}, "
                             "five times the driver's default latency_s)")
    parser.add_argument("--duplicate-rate", type=probability, default=0.0, metavar="P",
                        help="probability that a reply frame is sent twice")
    parser.add_argument("--silent", type=servo_id, nargs="*", default=[], metavar="ID",
                        help="ids of this hand that never answer (as if unplugged)")
    parser.add_argument("--seed", type=integer(), default=0, help="seed of the injected faults")
    parser.add_argument("--alert", type=_alert, action="append", default=[], metavar="ID:BITS",
                        help="start servo ID with hardware-error bits BITS (1-255) set "
                             "(register 47, e.g. 36:32 for an overload); may be repeated")


def _alert(text: str) -> tuple[int, int]:
    """An argparse type: ``ID:BITS``, an id 0..252 and register 47 bits 1..255 (or 0x..)."""
    try:
        id, bits = (int(part, 0) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ID:BITS such as 36:32, got {text!r}") from None
    servo_id(str(id))
    if not 1 <= bits <= 0xFF:
        raise argparse.ArgumentTypeError(
            f"hardware-error bits must be 1..255 (register 47), got {bits} in {text!r}")
    return id, bits




def _check_ids(args: argparse.Namespace) -> None:
    """``--silent`` ids must be the hand's, ``--alert`` ids its actuators' (UsageError)."""
    ids = hand_ids(args.side)
    strangers = sorted(set(args.silent) - set(ids))
    if strangers:
        raise UsageError(f"argument --silent: the {args.side} hand has no device "
                         f"{', '.join(map(str, strangers))}; its ids are {ids[0]}-{ids[-1]}")
    for id, _ in args.alert:
        if id not in ids[1:]:
            what = "the main board, which has no hardware-error register" if id == ids[0] \
                else f"no actuator of the {args.side} hand"
            raise UsageError(f"argument --alert: {id} is {what}; its actuators are "
                             f"{ids[1]}-{ids[-1]}")


def run(args: argparse.Namespace,
        on_ready: Callable[[VirtualHand], None] | None = None) -> int:
    """Serve one virtual hand until SIGINT or SIGTERM; print its ports first (then call
    ``on_ready(hand)``, e.g. to start a live view on them).

    Arguments that do not fit the hand raise :class:`~rh8d.cli_args.UsageError` (exit 2).
    """
    _check_ids(args)
    faults = Faults(bit_flip_rate=args.bit_flip_rate, drop_rate=args.drop_rate,
                    reply_delay_s=args.reply_delay, silent_ids=frozenset(args.silent),
                    seed=args.seed, late_rate=args.late_rate, late_s=args.late_delay,
                    duplicate_rate=args.duplicate_rate)
    with VirtualHand(args.side, paced=args.paced, faults=faults, sensors=args.sensors,
                     baudrate=args.baudrate) as hand:
        for id, bits in args.alert:
            hand.raise_alert(id, bits)

        def stop(signum: int, frame: FrameType | None) -> None:
            hand.close()

        signal.signal(signal.SIGINT, stop)
        signal.signal(signal.SIGTERM, stop)
        print(f"control: {hand.control_port}", flush=True)
        if hand.sensor_port is not None:
            print(f"sensors: {hand.sensor_port}", flush=True)
        if on_ready is not None:
            on_ready(hand)
        hand.wait()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m handsim``: parse the options and :func:`run` (usage errors: exit 2)."""
    parser = CommandParser(
        prog="python -m handsim",
        description="Serve a virtual RH8D (servo bus and FTS3 board) on pseudo-terminals.",
    )
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except UsageError as exc:
        parser.error(str(exc))
