"""The Dynamixel 2.0 bus over a serial port: one lock, real timeouts, bounded retries, typed errors.

``Bus``: every instruction of the RH8D's servo bus as a method that returns values or raises.

* It holds the bus's one ``threading.Lock`` from request to last reply, so threads that
  share a bus never interleave packets.
* Each request and its replies are one exchange of :class:`rh8d.exchange.Exchanger`, which
  attributes every reply to its request or rejects it (the quarantine after a failure),
  retries, and counts in :class:`BusStats`. Nothing is ever returned from a failed read.
* The port opens exclusively (a second client gets :class:`~rh8d.errors.PortBusyError`); a
  lost link (the device unplugged, the emulator gone) raises
  :class:`~rh8d.errors.LinkLostError`, the bus closes its port, every later call raises the
  same at once without touching it, and :meth:`Bus.reopen` opens it again.
* The alert bit of a status packet raises :class:`~rh8d.errors.HardwareAlert` with the
  servo's hardware-error register decoded, unless the call passes ``alerts=False``.
* A block read every cycle is best passed as a planned :class:`~rh8d.control_table.Block`:
  its codec is compiled once. The port is never reconfigured per transaction.

Only Protocol 2.0 is implemented; ``protocol_version`` is a setting so that 1.0 can be added.
"""

from __future__ import annotations

import contextlib
import copy
import math
import threading
from collections.abc import Iterable, Mapping, Sequence
from functools import partial
from typing import Any, NamedTuple

import serial

from rh8d.control_table import ACTUATOR, Block, BlockCodec, Register, plan_block
from rh8d.description import device_name
from rh8d.errors import LINK_ERRORS, BusError, BusTimeoutError, HardwareAlert, LinkLostError
from rh8d.exchange import DEFAULT_QUARANTINE_S, BusStats, Exchanger, IdStats, Into, Reask
from rh8d.latency import check_latency
from rh8d.memo import remembered
from rh8d.protocol import (
    BROADCAST_ID,
    PROTOCOL_VERSION,
    Instruction,
    StatusPacket,
    encode_bulk_read,
    encode_bulk_write,
    encode_clear,
    encode_factory_reset,
    encode_instruction,
    encode_ping,
    encode_read,
    encode_reboot,
    encode_sync_read,
    encode_sync_write,
    encode_write,
)
from seriallink.link import Link
from seriallink.port import open_port

__all__ = ["DEFAULT_QUARANTINE_S", "Bus", "BusStats", "IdStats", "PingReply", "device_name"]

BITS_PER_BYTE = 10  # 8N1
_COMPILED_LIMIT = 64
_SYNC_WRITE = Instruction.SYNC_WRITE  # looked up once: an enum member's lookup is not free


class PingReply(NamedTuple):
    id: int
    model_number: int
    firmware: int


class Bus:
    """A Protocol 2.0 bus on ``port``: a port name, a pyserial URL, or an open serial object.

    A bus opened from a name or URL owns its port and closes it; an object passed in is left
    open. On a ``ttyUSB`` port the FTDI latency timer is checked (warns above 1 ms; until it
    is fixed, pass ``latency_s`` above the timer, e.g. 0.03 for 16 ms, or reads time out).
    """

    def __init__(
        self,
        port: str | serial.SerialBase,
        *,
        baudrate: int = 1_000_000,
        retries: int = 3,
        latency_s: float = 0.01,
        return_delay_s: float = 0.0005,
        quarantine_s: float = DEFAULT_QUARANTINE_S,
        protocol_version: float = PROTOCOL_VERSION,
    ) -> None:
        if protocol_version != PROTOCOL_VERSION:
            raise NotImplementedError(
                f"protocol version {protocol_version} is not implemented; only 2.0 is "
                "(switch the hand to Protocol 2.0)"
            )
        if retries < 0:
            raise ValueError(f"retries must be >= 0, got {retries}")
        if not (latency_s > 0 and return_delay_s >= 0 and quarantine_s > 0):
            raise ValueError("latency_s and quarantine_s must be > 0 and return_delay_s >= 0 "
                             f"seconds, got {latency_s}, {quarantine_s}, {return_delay_s}")
        if not max(latency_s, return_delay_s, quarantine_s) < math.inf:
            raise ValueError("latency_s, quarantine_s and return_delay_s must be finite")
        self.protocol_version = protocol_version
        self._url = port if isinstance(port, str) else None
        if isinstance(port, str):
            self._port: Any = open_port(port, baudrate=baudrate, timeout=latency_s,
                                        errors=LINK_ERRORS)
            self._owns_port = True
        else:
            self._port = port
            self._owns_port = False
        self.port_name: str = str(getattr(self._port, "port", port))
        check_latency(self.port_name, self._port)
        self.baudrate: int = int(getattr(self._port, "baudrate", baudrate) or baudrate)
        self._exchanger = Exchanger(
            Link(self._port, LINK_ERRORS), self.port_name, byte_s=BITS_PER_BYTE / self.baudrate,
            retries=retries, latency_s=latency_s, return_delay_s=return_delay_s,
            quarantine_s=quarantine_s)
        self._lost: BaseException | None = None  # what ended the link, once it is lost
        self._lock = threading.Lock()
        self._sync_reads: dict[tuple[tuple[int, ...], int, int],
                               tuple[bytes, tuple[tuple[int, int], ...], Reask]] = {}

    # Statistics and life cycle.

    @property
    def retries(self) -> int:
        """How often a failed transaction is tried again."""
        return self._exchanger.retries

    @property
    def latency_s(self) -> float:
        """The allowance for USB and OS scheduling in every transaction's budget, s."""
        return self._exchanger.latency_s

    @property
    def return_delay_s(self) -> float:
        """The budget's allowance per reply for a servo's return delay, s."""
        return self._exchanger.return_delay_s

    @property
    def quarantine_s(self) -> float:
        """How long the line must be quiet after a failure before the next request, s."""
        return self._exchanger.quarantine_s

    @property
    def stats(self) -> BusStats:
        """A snapshot of the counters."""
        with self._lock:
            return copy.deepcopy(self._exchanger.stats)

    def reset_stats(self) -> None:
        with self._lock:
            self._exchanger.stats = BusStats()

    @property
    def lost(self) -> bool:
        """Whether the link was lost (every call raises LinkLostError until :meth:`reopen`)."""
        return self._lost is not None

    def reopen(self) -> None:
        """Open the port again after the link was lost, once the device is back.

        Raises the open errors of :mod:`rh8d.errors` (``PortNotFoundError`` while it is still
        gone). The first request after it waits for a quiet line, like after any failure.
        """
        with self._lock:
            if self._url is None:
                raise BusError(f"the bus on {self.port_name} was given an open port object; "
                               "reopen that object, or open the Bus from a port name")
            self._close_port()
            self._port = open_port(self._url, baudrate=self.baudrate, timeout=self.latency_s,
                                   errors=LINK_ERRORS)
            self._exchanger.relink(Link(self._port, LINK_ERRORS))
            self._lost = None

    def close(self) -> None:
        with self._lock:
            self._close_port()

    def _close_port(self) -> None:
        """Close the port if the bus opened it; a lost device cannot refuse a close."""
        if self._owns_port:
            with contextlib.suppress(Exception):
                self._port.close()

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # Instructions.

    def ping(self, id: int) -> PingReply:
        """The device's model number and firmware version; BusTimeoutError if it is absent."""
        (packet,) = self._transact(encode_ping(id), [(id, 3)], alerts=False)
        p = packet.params
        return PingReply(id, p[0] | p[1] << 8, p[2])

    def scan(self, ids: Iterable[int]) -> dict[int, PingReply]:
        """Ping each id; the ones that answered. Other bus errors still raise."""
        found = {}
        for id in ids:
            try:
                found[id] = self.ping(id)
            except BusTimeoutError:
                continue
        return found

    def read(self, id: int, register: Register, *, alerts: bool = True) -> int:
        """One register's raw value."""
        return self.read_many(id, [register], alerts=alerts)[register.name]

    def read_many(
        self, id: int, registers: Iterable[Register] | Block, *, alerts: bool = True
    ) -> dict[str, int]:
        """Several registers of one device with one READ of the block that spans them."""
        block, extract, _, _ = self._codec(registers)
        (packet,) = self._transact(
            encode_read(id, block.address, block.length), [(id, block.length)], alerts=alerts
        )
        return extract(packet.params)

    def write(self, id: int, register: Register, value: int, *, alerts: bool = True) -> None:
        """Write one register (a multi-byte one in one piece). No reply from BROADCAST_ID."""
        self.write_many(id, {register: value}, alerts=alerts)

    def write_many(
        self, id: int, values: Mapping[Register, int], *, alerts: bool = True
    ) -> None:
        """Write adjacent registers of one device in one WRITE."""
        block, data = _pack(values)
        replies = [] if id == BROADCAST_ID else [(id, 0)]
        self._transact(encode_write(id, block.address, data), replies, alerts=alerts)

    def sync_read(
        self, ids: Sequence[int], registers: Iterable[Register] | Block, *, alerts: bool = True
    ) -> dict[int, dict[str, int]]:
        """The same registers of several devices with one SYNC_READ: ``{id: {name: value}}``.

        ``registers`` may be a planned :class:`~rh8d.control_table.Block` (planned once, read
        every cycle).
        """
        block, extract, _, _ = self._codec(registers)
        # The same read every cycle: encoded once.
        request, replies, reask = remembered(
            self._sync_reads, (tuple(ids), block.address, block.length), _plan_sync_read,
            _COMPILED_LIMIT)
        values: dict[int, dict[str, int]] = {}
        self._transact(request, replies, alerts=alerts, into=(values, extract), reask=reask)
        return values

    def sync_write(
        self, registers: Iterable[Register] | Block, values: Mapping[int, Mapping[str, int]]
    ) -> None:
        """The same registers to several devices with one SYNC_WRITE (nobody replies).

        ``values`` is ``{id: {register name: value}}``, the shape :meth:`sync_read` returns;
        every id must give every register (ValueError otherwise, and nothing is sent).
        """
        self._send_unanswered(self._sync_write_request(registers, values))

    def _sync_write_request(
        self, registers: Iterable[Register] | Block, values: Mapping[int, Mapping[str, int]]
    ) -> bytes:
        """The SYNC_WRITE packet of :meth:`sync_write` (ValueError as there)."""
        block, _, pack, rows = self._codec(registers)
        params = rows(values)
        if params is None:  # not the usual case: the plain path encodes it or says what is wrong
            data = {id: pack(regs) for id, regs in values.items()}
            return encode_sync_write(block.address, block.length, data)
        return encode_instruction(BROADCAST_ID, _SYNC_WRITE, params)

    def _send_unanswered(self, request: bytes) -> None:
        """Send a request nobody replies to (a SYNC_WRITE encoded by this bus)."""
        self._transact(request, [], alerts=False)

    def bulk_read(
        self, requests: Mapping[int, Iterable[Register]], *, alerts: bool = True
    ) -> dict[int, dict[str, int]]:
        """Different registers of several devices with one BULK_READ."""
        blocks = {id: self._codec(regs).block for id, regs in requests.items()}
        items = [(id, b.address, b.length) for id, b in blocks.items()]

        def reask(replies: Sequence[tuple[int, int]]) -> bytes:
            return encode_bulk_read([(id, blocks[id].address, n) for id, n in replies])

        packets = self._transact(
            encode_bulk_read(items), [(id, n) for id, _, n in items], alerts=alerts, reask=reask
        )
        return {p.id: blocks[p.id].extract(p.params) for p in packets}

    def bulk_write(self, values: Mapping[int, Mapping[Register, int]]) -> None:
        """Different registers to several devices with one BULK_WRITE (nobody replies)."""
        items = [(id, b.address, d) for id, (b, d) in ((i, _pack(v)) for i, v in values.items())]
        self._transact(encode_bulk_write(items), [], alerts=False)

    def reboot(self, id: int) -> None:
        """Restart the device (RAM registers back to defaults, faults cleared)."""
        self._transact(encode_reboot(id), [] if id == BROADCAST_ID else [(id, 0)], alerts=False)

    def factory_reset(self, id: int, mode: int = 0xFF) -> None:
        """Every register to its default (mode 0x01 keeps the id, 0x02 the id and baud rate)."""
        replies = [] if id == BROADCAST_ID else [(id, 0)]
        self._transact(encode_factory_reset(id, mode), replies, alerts=False)

    def clear(self, id: int, option: int = 0x01) -> None:
        """CLEAR: option 0x01 resets the multi-turn position; 0x02 clears hardware errors."""
        replies = [] if id == BROADCAST_ID else [(id, 0)]
        self._transact(encode_clear(id, option), replies, alerts=False)

    @staticmethod
    def _codec(registers: Iterable[Register] | Block) -> BlockCodec:
        """The block to read or write: a Block passed in brings its compiled codec (made
        once, kept on the Block); registers are planned into a block each call."""
        if isinstance(registers, Block):
            return registers.codec
        return plan_block(registers).plain_codec

    # The transaction.

    def _transact(
        self,
        request: bytes,
        replies: Sequence[tuple[int, int]],
        *,
        alerts: bool,
        into: Into = None,
        reask: Reask = None,
    ) -> list[StatusPacket]:
        """The replies to ``request``; with ``into`` = (values, extract), also each reply's
        ``extract(params)`` in ``values`` by id, done as it comes (the last reply is all that
        is left to decode once it is in). ``values`` holds nothing usable if this raises."""
        with self._lock:
            if self._lost is not None:
                raise LINK_ERRORS.lost(
                    f"the link to {self.port_name} was lost ({self._lost}); nothing was sent. "
                    "Call reopen() (RH8D.reconnect()) once the device is back", self.port_name)
            try:
                packets = self._exchanger.run(request, replies, into, reask)
                if alerts:
                    for packet in packets:
                        if packet.alert:
                            raise HardwareAlert(packet.id, device_name(packet.id),
                                                self._hardware_error(packet.id))
            except LinkLostError as exc:
                self._lost = exc
                self._close_port()
                raise
            return packets

    def _hardware_error(self, id: int) -> int:
        register = ACTUATOR["hardware_error"]
        request = encode_read(id, register.address, register.size)
        (packet,) = self._exchanger.run(request, [(id, register.size)])
        return packet.params[0]


def _plan_sync_read(key: tuple[tuple[int, ...], int, int]
                    ) -> tuple[bytes, tuple[tuple[int, int], ...], Reask]:
    """For the devices ``ids`` and the block at ``address`` of ``length`` bytes (``key``): the
    SYNC_READ, the replies it asks for, and how to ask again those that did not come."""
    ids, address, length = key
    return (encode_sync_read(ids, address, length), tuple((id, length) for id in ids),
            partial(_reask_sync_read, address, length))


def _reask_sync_read(address: int, length: int, replies: Sequence[tuple[int, int]]) -> bytes:
    """A SYNC_READ of the block at ``address`` for the devices of ``replies`` only."""
    return encode_sync_read([id for id, _ in replies], address, length)


def _pack(values: Mapping[Register, int]) -> tuple[Block, bytes]:
    block = plan_block(values)
    return block, block.pack({r.name: v for r, v in values.items()})
