"""The emulated RH8D servo bus: a thread that serves Protocol 2.0 on a pty for a set of devices.

It decodes what the host writes, dispatches it to the devices' firmware and writes their
replies back.

One thread reads the pty, feeds :class:`rh8d.protocol.Decoder` and dispatches each packet:
unicast instructions to :meth:`Firmware.execute`, SYNC/BULK reads and writes to the listed
devices' ``read``/``write``. Replies go out in the order the request lists the devices, which is
how servos chain their status packets on a real bus (broadcast PING: in id order). No reply is
sent to a broadcast instruction other than PING, to SYNC_WRITE or BULK_WRITE, to an id nobody
has, or when a device's status return level forbids it. A packet whose CRC is wrong but whose
header names one of the devices gets a ``CRC`` error status from that device, as on hardware.
Garbage is dropped and counted; nothing the host sends can stop the thread.

Wire-accurate pacing (``paced=True``) models a half-duplex bus at ``baudrate`` with 10 bits a
byte (8N1; 10 us a byte at 1 Mbps): a request occupies the wire for its length from when it
arrived (or from when the wire fell free), each reply starts the device's return delay
(register 5, 2 us units; default 4 us) after the wire falls free, and is written whole at the
moment its last byte would have left the wire. Unpaced, replies are written at once.

What that timing models, and what it does not: every deadline is absolute, counted from when
the request's last byte would have left the wire (the servo's clock starts there), so a late
wake-up delays one write but never the replies after it. "Arrived" is when the thread had read
the request, an upper bound on when the host wrote it, so no reply comes earlier than a real
wire would carry it: at the earliest, one return delay plus 10 us a byte after the request's
wire time. A reply is written in one piece at the moment its last byte is due, not byte by
byte: behind an FTDI adapter a host gets bytes in USB transfers anyway, so only when a whole
reply is in is modelled. No byte comes earlier than on a wire (on one, a reply's first bytes
could be seen up to its length sooner); the adapter's own latency is not added.

Waiting is tuned for wake-up latency, which is most of what the emulator adds to a cycle: the
thread sleeps to each deadline with :func:`seriallink.timing.sleep_until` (its timer slack at
1 ns; measurements: docs/TUNING.md).

Two transports (``transport``): on a pty (default) the bus thread reads the host's bytes; in
process (``"memory"``, :mod:`seriallink.memory`) there is no thread: each host write is
answered in the writer's thread before the write returns, and a reply's wire time (paced, or
late by a fault) is stamped on its bytes instead of slept, so the host still sees it only then.

:meth:`ServoBus.unplug` closes the pty as a pulled cable would (the host's reads and writes
fail), :meth:`ServoBus.replug` serves a new one (at the same path with ``stable_path``, a
symlink as udev's ``/dev/serial/by-id`` names are); the devices keep their registers.

Fault injection (:class:`Faults`, changeable at run time): each reply byte is dropped with
probability ``drop_rate`` or gets one bit flipped with ``bit_flip_rate``; every reply waits an
extra ``reply_delay_s``; with probability ``late_rate`` a reply is held back an extra ``late_s``
(paced, the wire stays busy meanwhile, so the replies after it move too); with
``duplicate_rate`` a reply frame goes out twice, back to back; devices in ``silent_ids`` act
as unplugged (they neither act nor answer). Hardware alerts are raised on the firmware
(``ActuatorFirmware.raise_alert``).

For lockstep simulation the bus counts packets that wrote a goal position
(:attr:`ServoBus.goal_writes`) and lets a simulator wait for the next one
(:meth:`ServoBus.wait_goal_write`), counted once the whole packet has been applied.
"""

from __future__ import annotations

import logging
import math
import operator
import random
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from rh8d.emulator.firmware import ActuatorFirmware, Firmware, Reply
from rh8d.memo import remembered
from rh8d.protocol import (
    BROADCAST_ID,
    Decoder,
    Instruction,
    InstructionPacket,
    ProtocolError,
    Rejected,
    RejectReason,
    StatusError,
    encode_status,
    parse_bulk_read_params,
    parse_bulk_write_params,
    parse_sync_read_params,
    parse_sync_write_params,
)
from seriallink.endpoint import DeviceEndpoint, Transport, make_endpoint
from seriallink.timing import precise_timers, sleep_until
from seriallink.worker import Worker

__all__ = ["BITS_PER_BYTE", "NO_FAULTS", "BusStats", "Faults", "ServoBus", "sleep_until"]

log = logging.getLogger(__name__)

BITS_PER_BYTE = 10  # 8N1: start bit, 8 data bits, stop bit
_PACKET_OVERHEAD = 10  # header 4, id 1, length 2, instruction 1, CRC 2
_POLL_S = 0.05  # how often an idle thread checks whether it should stop
_GOAL_WRITES = operator.attrgetter("goal_writes")
# The instructions dispatched on every packet, as ints (an enum member's lookup is not free).
_PING, _SYNC_READ, _SYNC_WRITE, _BULK_READ, _BULK_WRITE = map(int, (
    Instruction.PING, Instruction.SYNC_READ, Instruction.SYNC_WRITE, Instruction.BULK_READ,
    Instruction.BULK_WRITE))


@dataclass(frozen=True)
class Faults:
    """Faults injected into the replies; all off by default. ``seed`` makes a run repeatable.

    Rates are probabilities in [0, 1], delays finite seconds >= 0. Per reply byte:
    ``bit_flip_rate``, ``drop_rate``. Per reply: every one waits ``reply_delay_s``; one is held
    back an extra ``late_s`` with probability ``late_rate`` (so it can arrive after the host
    has given up on it); one is sent twice, back to back, with ``duplicate_rate``.
    """

    bit_flip_rate: float = 0.0
    drop_rate: float = 0.0
    reply_delay_s: float = 0.0
    silent_ids: frozenset[int] = frozenset()
    seed: int = 0
    late_rate: float = 0.0
    late_s: float = 0.0
    duplicate_rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("bit_flip_rate", "drop_rate", "late_rate", "duplicate_rate"):
            rate = getattr(self, name)
            if not 0.0 <= rate <= 1.0:
                raise ValueError(f"Faults.{name} must be a probability in [0, 1], got {rate!r}")
        for name in ("reply_delay_s", "late_s"):
            delay = getattr(self, name)
            if not (math.isfinite(delay) and delay >= 0):
                raise ValueError(f"Faults.{name} must be a finite time >= 0 seconds, "
                                 f"got {delay!r}")
        object.__setattr__(self, "silent_ids", frozenset(self.silent_ids))

    @property
    def alters_replies(self) -> bool:
        """Whether a reply byte or frame may be changed, held back or repeated."""
        return bool(self.bit_flip_rate or self.drop_rate or self.late_rate
                    or self.duplicate_rate)


NO_FAULTS = Faults()


@dataclass
class BusStats:
    """What the emulator saw; ``internal_errors`` counts bugs it survived (should stay 0)."""

    instructions: int = 0
    replies: int = 0
    rejected: dict[RejectReason, int] = field(default_factory=dict)
    malformed: int = 0
    internal_errors: int = 0
    late_replies: int = 0
    duplicated_replies: int = 0


#: How many parameter blocks' parses a bus keeps of each kind (then it forgets them all).
_PARSED_LIMIT = 64


def _sync_read_params(params: bytes) -> tuple[int, int, tuple[int, ...]]:
    """``parse_sync_read_params`` with the ids as a tuple: a parse kept in a memo is shared."""
    address, length, ids = parse_sync_read_params(params)
    return address, length, tuple(ids)


def _sync_write_params(params: bytes) -> tuple[int, int, Mapping[int, bytes]]:
    """``parse_sync_write_params`` with the data read-only: a parse kept in a memo is shared."""
    address, length, data_by_id = parse_sync_write_params(params)
    return address, length, MappingProxyType(data_by_id)


class ServoBus:
    """Serves ``devices`` on a new port (``path``) from :meth:`start` until :meth:`close`."""

    def __init__(
        self,
        devices: Sequence[Firmware],
        *,
        baudrate: int = 1_000_000,
        paced: bool = True,
        faults: Faults = NO_FAULTS,
        stable_path: str | None = None,
        transport: Transport = "pty",
    ) -> None:
        if not baudrate > 0:  # NaN too
            raise ValueError(f"baudrate must be positive, got {baudrate}")
        self._devices = {d.id: d for d in sorted(devices, key=lambda d: d.id)}
        self._actuators = [d for d in self._devices.values() if isinstance(d, ActuatorFirmware)]
        self.byte_time_s = BITS_PER_BYTE / baudrate
        self.paced = paced
        self.stats = BusStats()
        self._stable_path = stable_path
        self._transport: Transport = transport
        self._decoder = Decoder()  # the in-process line's (the thread keeps its own)
        # The parses of the SYNC_READ and SYNC_WRITE parameters heard last (read only): the
        # same requests come frame after frame.
        self._sync_reads: dict[bytes, tuple[int, int, tuple[int, ...]]] = {}
        self._sync_writes: dict[bytes, tuple[int, int, Mapping[int, bytes]]] = {}
        self._plug_lock = threading.Lock()
        self._endpoint: DeviceEndpoint | None = self._plug_in()
        self._serving = self._endpoint  # where the request being answered came from
        self.path: str = self._endpoint.path
        self.set_faults(faults)
        self._wire_free = 0.0
        self._goal_seen = 0
        self._goal_writes = 0
        self._goal_lock = threading.RLock()  # taken directly where nobody waits
        self._goal_changed = threading.Condition(self._goal_lock)
        self._goal_waiting = 0  # threads in wait_goal_write: whom a goal write must wake
        self._stop = threading.Event()  # closing: the thread ends, replug() is refused
        self._worker = Worker(self._serve, name=f"servo-bus {self.path}", stop=self._stop,
                              keep_error=False)

    def set_faults(self, faults: Faults) -> None:
        """Inject ``faults`` from the next reply on, their random draws seeded afresh."""
        self.faults = faults
        self._rng = random.Random(faults.seed)
        # Its own stream: turning lateness or duplicates on leaves the byte faults' draws as
        # they were for the same seed.
        self._timing_rng = random.Random(f"timing {faults.seed}")

    def start(self) -> None:
        """Start serving: the bus thread on a pty (once: RuntimeError the second time); in
        process the line is served from the start, in the host's thread."""
        if self._transport == "pty":
            self._worker.start()

    def close(self) -> None:
        """Stop the thread (within its poll period) and close the pty."""
        self._worker.stop(timeout_s=1.0)
        self.unplug()

    def unplug(self) -> None:
        """Pull the cable: the pty closes and the host's reads and writes fail. Idempotent."""
        with self._plug_lock:
            if self._endpoint is not None:
                self._endpoint.close()
                self._endpoint = None

    def replug(self) -> str:
        """Plug in again on a new pty (the same ``path`` with ``stable_path``); its path.

        The devices keep their registers, as servos on a powered hand whose USB cable was
        pulled. Idempotent.
        """
        with self._plug_lock:
            if self._endpoint is None and not self._stop.is_set():
                self._endpoint = self._plug_in()
                self.path = self._endpoint.path
            return self.path

    def _plug_in(self) -> DeviceEndpoint:
        if self._transport == "pty":
            return make_endpoint("pty", self._stable_path)
        self._decoder = Decoder()  # plugged in again: no half packet from before
        return make_endpoint("memory", self._stable_path, receiver=self._receive)

    @property
    def goal_writes(self) -> int:
        """Packets so far that wrote at least one goal position."""
        return self._goal_writes

    def wait_goal_write(self, after: int, timeout: float) -> int:
        """Block until the count exceeds ``after``; the count (still ``after`` on timeout).

        ``timeout`` is in seconds (``math.inf``: no limit); NaN or a negative one is refused,
        since a NaN would block forever.
        """
        if not timeout >= 0:
            raise ValueError(f"timeout must be >= 0 seconds, got {timeout}")
        with self._goal_lock:
            self._goal_waiting += 1
            try:
                self._goal_changed.wait_for(lambda: self._goal_writes > after, timeout)
            finally:
                self._goal_waiting -= 1
            return self._goal_writes

    # The serving thread.

    def _receive(self, data: bytes) -> None:
        """The in-process line: a host write, answered now in the host's thread."""
        endpoint = self._endpoint
        if endpoint is None or self._stop.is_set():
            return
        self._serving = endpoint
        self._feed(self._decoder, data, time.perf_counter())

    def _serve(self, stop: threading.Event) -> None:
        precise_timers()
        decoder = Decoder()
        while not stop.is_set():
            endpoint = self._endpoint
            if endpoint is None:  # unplugged: nothing can arrive
                stop.wait(_POLL_S)
                continue
            if endpoint is not self._serving:  # plugged in again: no half packet from before
                decoder, self._serving = Decoder(), endpoint
            data = endpoint.read(4096, timeout=_POLL_S)
            if not data:
                continue
            self._feed(decoder, data, time.perf_counter())  # after the read: no byte came later

    def _feed(self, decoder: Decoder, data: bytes, arrival: float) -> None:
        """Decode ``data`` and answer every packet in it; nothing the host sends raises."""
        for event in decoder.feed(data):
            try:
                self._handle(event, arrival)
            except OSError:  # the pty was closed under us (unplugged, or closing)
                break
            except Exception:  # a bug must not take the bus down; counted, logged
                self.stats.internal_errors += 1
                log.exception("servo bus failed to handle %r", event)

    def _handle(self, event: object, arrival: float) -> None:
        if isinstance(event, Rejected):
            self.stats.rejected[event.reason] = self.stats.rejected.get(event.reason, 0) + 1
            self._occupy(arrival, len(event.raw))
            self._send(self._crc_reply(event))
        elif isinstance(event, InstructionPacket):
            self.stats.instructions += 1
            self._occupy(arrival, len(event.params) + _PACKET_OVERHEAD)
            try:
                replies = self._dispatch(event)
            except ProtocolError:
                self.stats.malformed += 1
                replies = []
            self._count_goal_writes()
            self._send(replies)
        # A status packet on the bus is another device's reply: nothing to do.

    def _occupy(self, arrival: float, size: int) -> None:
        """A request holds the wire for its length, from arrival or once the wire is free."""
        self._wire_free = max(self._wire_free, arrival) + size * self.byte_time_s

    def _device(self, id: int) -> Firmware | None:
        """The device ``id`` if it can hear the bus now (not silent, not restarting)."""
        device = self._devices.get(id)
        if device is None or id in self.faults.silent_ids or device.booting:
            return None
        return device

    def _live(self) -> list[Firmware]:
        """Every device that can hear the bus now, in id order."""
        return [d for d in self._devices.values() if self._device(d.id) is not None]

    def _crc_reply(self, event: Rejected) -> list[tuple[Firmware, bytes]]:
        raw = event.raw
        if event.reason is not RejectReason.BAD_CRC or len(raw) < 8:
            return []
        device = self._device(raw[4])
        if device is None or raw[7] == Instruction.STATUS or not device.answers(raw[7]):
            return []
        return [(device, self._frame(device, device.status(StatusError.CRC)))]

    @staticmethod
    def _frame(device: Firmware, reply: Reply) -> bytes:
        return encode_status(device.id, reply.error, reply.params)

    def _dispatch(self, packet: InstructionPacket) -> list[tuple[Firmware, bytes]]:
        inst, params = packet.instruction, packet.params
        if packet.id != BROADCAST_ID:
            device = self._device(packet.id)
            if device is None:
                return []
            reply = device.execute(inst, params)
            return [(device, self._frame(device, reply))] if device.answers(inst) else []
        if inst == _SYNC_READ:
            address, length, ids = remembered(self._sync_reads, params, _sync_read_params,
                                              _PARSED_LIMIT)
            return self._reads((id, address, length) for id in ids)
        if inst == _BULK_READ:
            return self._reads(parse_bulk_read_params(params))
        if inst == _SYNC_WRITE:  # every frame's goals: _writes, inlined
            address, _, data_by_id = remembered(self._sync_writes, params, _sync_write_params,
                                                _PARSED_LIMIT)
            devices, silent = self._devices, self.faults.silent_ids
            for id, data in data_by_id.items():
                device = devices.get(id)
                if device is not None and id not in silent and not device.booting:
                    device.write(address, data)
        elif inst == _BULK_WRITE:
            self._writes(parse_bulk_write_params(params))
        elif inst == _PING:
            return [(d, self._frame(d, d.execute(inst, params))) for d in self._live()]
        else:
            for device in self._live():
                device.execute(inst, params, broadcast=True)
        return []

    def _reads(self, items: Iterable[tuple[int, int, int]]) -> list[tuple[Firmware, bytes]]:
        """Each listed device's reply to reading its block, in list order."""
        replies = []
        for id, address, length in items:
            device = self._device(id)
            if device is not None and device.answers(_SYNC_READ):
                replies.append((device, self._frame(device, device.read(address, length))))
        return replies

    def _writes(self, items: Iterable[tuple[int, int, bytes]]) -> None:
        for id, address, data in items:
            device = self._device(id)
            if device is not None:
                device.write(address, data)

    def _count_goal_writes(self) -> None:
        total = sum(map(_GOAL_WRITES, self._actuators))
        if total != self._goal_seen:
            self._goal_seen = total
            with self._goal_lock:
                self._goal_writes += 1
                if self._goal_waiting:
                    self._goal_changed.notify_all()

    def _send(self, replies: list[tuple[Firmware, bytes]]) -> None:
        if not replies:
            return
        faults = self.faults
        if not self.paced:
            self._send_unpaced(replies, faults)
            return
        t = self._wire_free
        for device, frame in replies:
            late, copies = self._timing(faults)
            t += device.return_delay_s + faults.reply_delay_s + late
            for _ in range(copies):
                t += len(frame) * self.byte_time_s
                self._serving.write(self._corrupt(frame), at=t)
        self._wire_free = t
        self.stats.replies += len(replies)

    def _send_unpaced(self, replies: list[tuple[Firmware, bytes]], faults: Faults) -> None:
        """Every reply at once (after ``reply_delay_s`` each), a late one ``late_s`` after."""
        at = None
        if faults.reply_delay_s:
            at = time.perf_counter() + faults.reply_delay_s * len(replies)
        if not faults.alters_replies:  # each frame as it is, all in one write
            self._serving.write(b"".join([frame for _, frame in replies]), at=at)
            self.stats.replies += len(replies)
            return
        pending = bytearray()
        for _, frame in replies:
            late, copies = self._timing(faults)
            if late:
                self._serving.write(bytes(pending), at=at)
                pending.clear()
                at = (time.perf_counter() if at is None else at) + late
            for _ in range(copies):
                pending += self._corrupt(frame)
        self._serving.write(bytes(pending), at=at)
        self.stats.replies += len(replies)

    def _timing(self, faults: Faults) -> tuple[float, int]:
        """This reply's extra delay (0 or ``late_s``) and how many copies of it go out."""
        rng = self._timing_rng
        late = faults.late_s if faults.late_rate and rng.random() < faults.late_rate else 0.0
        copies = 2 if faults.duplicate_rate and rng.random() < faults.duplicate_rate else 1
        self.stats.late_replies += late > 0
        self.stats.duplicated_replies += copies - 1
        return late, copies

    def _corrupt(self, frame: bytes) -> bytes:
        flip, drop = self.faults.bit_flip_rate, self.faults.drop_rate
        if not (flip or drop):
            return frame
        rng = self._rng
        out = bytearray()
        for byte in frame:
            if rng.random() < drop:
                continue
            out.append(byte ^ (1 << rng.randrange(8)) if rng.random() < flip else byte)
        return bytes(out)
