"""Sans-IO Dynamixel Protocol 2.0 codec: packets, CRC-16, byte stuffing, an incremental decoder.

Bytes in, typed packets out, and the reverse; no serial port, no sleep, no clock.

Only Protocol 2.0 is implemented (the RH8D's default and what the vendor's drivers use).
The version is a setting of :class:`Decoder` so that a 1.0 codec can be added beside this one
without changing callers; asking for any other version raises ``ValueError``.

Wire format (ROBOTIS e-manual)::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | [ERR] | params | CRC_L CRC_H

``LEN`` counts the stuffed instruction, error and parameter bytes plus the two CRC bytes.
Stuffing inserts an ``FD`` after every ``FF FF FD`` in that region, so a header can never
appear inside a packet; the CRC covers the stuffed packet from the first header byte.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum, IntEnum

from rh8d.memo import remembered

PROTOCOL_VERSION = 2.0
HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC  # 252: the highest id a device may have
ALERT_BIT = 0x80
#: Default limit on a whole packet (header to CRC), as ROBOTIS's SDK buffers (1 KiB).
DEFAULT_MAX_PACKET_SIZE = 1024

_PREFIX_SIZE = 7  # header, id, two length bytes
_VALID_IDS = frozenset(range(MAX_ID + 1)) | {BROADCAST_ID}
_STUFF_FROM = b"\xff\xff\xfd"
_STUFF_TO = b"\xff\xff\xfd\xfd"


__all__ = [
    "ALERT_BIT",
    "BROADCAST_ID",
    "CLEAR_KEY",
    "DEFAULT_MAX_PACKET_SIZE",
    "HEADER",
    "MAX_ID",
    "PROTOCOL_VERSION",
    "Decoder",
    "Event",
    "Instruction",
    "InstructionPacket",
    "Packet",
    "ProtocolError",
    "RejectReason",
    "Rejected",
    "StatusError",
    "StatusPacket",
    "crc16",
    "encode_action",
    "encode_bulk_read",
    "encode_bulk_write",
    "encode_clear",
    "encode_factory_reset",
    "encode_instruction",
    "encode_ping",
    "encode_read",
    "encode_reboot",
    "encode_reg_write",
    "encode_status",
    "encode_sync_read",
    "encode_sync_write",
    "encode_write",
    "parse_bulk_read_params",
    "parse_bulk_write_params",
    "parse_clear_params",
    "parse_factory_reset_params",
    "parse_frame",
    "parse_read_params",
    "parse_sync_read_params",
    "parse_sync_write_params",
    "parse_write_params",
    "stuff",
    "unstuff",
]


class ProtocolError(ValueError):
    """A packet or instruction parameter block that Protocol 2.0 does not allow."""


class Instruction(IntEnum):
    """Protocol 2.0 instruction bytes (STATUS is the devices' reply)."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    FAST_SYNC_READ = 0x8A
    BULK_READ = 0x92
    BULK_WRITE = 0x93


_STATUS = int(Instruction.STATUS)  # as an int: an enum member's lookup is not free


class StatusError(IntEnum):
    """The low seven bits of a status packet's ERR byte."""

    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7

    @classmethod
    def _missing_(cls, value: object) -> StatusError | None:
        """Codes the e-manual does not define become ``UNKNOWN_<n>``, never a silent None."""
        if not isinstance(value, int) or not 0 < value < ALERT_BIT:
            return None
        member = int.__new__(cls, value)
        member._name_ = f"UNKNOWN_{value}"
        member._value_ = value
        return member


class RejectReason(Enum):
    """Why the decoder dropped bytes instead of yielding a packet."""

    BAD_CRC = "bad CRC"
    BAD_LENGTH = "bad length"
    GARBAGE = "garbage"
    BAD_STUFFING = "bad stuffing"


@dataclass(frozen=True, slots=True)
class StatusPacket:
    """A device's reply; ``params`` exclude the ERR byte."""

    id: int
    error: int
    params: bytes

    @property
    def alert(self) -> bool:
        """The device has a hardware error: read its hardware-error register."""
        return bool(self.error & ALERT_BIT)

    @property
    def status_error(self) -> StatusError | None:
        """The ERR byte's error code, or None when the instruction succeeded."""
        code = self.error & 0x7F
        return StatusError(code) if code else None


@dataclass(frozen=True, slots=True)
class InstructionPacket:
    """A request from the host (what an emulated device receives)."""

    id: int
    instruction: int
    params: bytes


@dataclass(frozen=True, slots=True)
class Rejected:
    """Bytes the decoder dropped, and why; ``raw`` is exactly the bytes dropped."""

    reason: RejectReason
    raw: bytes


Packet = StatusPacket | InstructionPacket
Event = StatusPacket | InstructionPacket | Rejected


#: The CRC's polynomial, x^16 + x^15 + x^2 + 1, with its x^16 bit.
_CRC_POLY = 0x18005
#: CRCs of the packets seen last: an emulated device checks the very bytes its host's
#: encoder framed, and the host the device's replies (one computation for the two).
_CRC_MEMO: dict[bytes, int] = {}
_CRC_MEMO_LIMIT = 256


def crc16(data: bytes | bytearray | memoryview) -> int:
    """CRC-16 of Protocol 2.0: polynomial 0x8005, initial value 0, not reflected."""
    key = data if type(data) is bytes else bytes(data)
    return remembered(_CRC_MEMO, key, _crc16, _CRC_MEMO_LIMIT)


def _crc_masks(size: int) -> tuple[int, tuple[tuple[int, int], ...]]:
    """The masks of :func:`_crc16` for messages of up to ``size`` bytes: ``(size, ((mask,
    bit), ...))``, one pair for each of the CRC's 16 bits.

    Bit ``i`` of a message, counted from its last bit, stands for x^i; its CRC is the
    message times x^16 modulo the polynomial, so the message's bit i adds x^(i + 16) mod the
    polynomial (``column`` below) to it. CRC bit j's mask has bit i set where that column has
    bit j set.
    """
    columns = []
    column = _CRC_POLY ^ 0x10000  # x^16 mod the polynomial
    for _ in range(8 * size):
        columns.append(column)
        column <<= 1
        if column & 0x10000:
            column ^= _CRC_POLY
    columns.reverse()  # the most significant bit first, as int() reads digits
    return size, tuple((int("".join("1" if c >> j & 1 else "0" for c in columns), 2), 1 << j)
                       for j in range(16))


_crc_parity = _crc_masks(64)  # grown to the longest message seen, in powers of two


def _crc16(data: bytes) -> int:
    """The CRC without the memo: the CRC is linear in the message's bits (over GF(2), the
    initial value 0), so each of its bits is the parity of the message's bits under a mask.
    Sixteen ANDs and bit counts, whatever the length, instead of a lookup per byte."""
    global _crc_parity
    size, masks = _crc_parity
    if len(data) > size:
        _crc_parity = _crc_masks(1 << (len(data) - 1).bit_length())
        size, masks = _crc_parity
    message = int.from_bytes(data, "big")
    crc = 0
    for mask, bit in masks:
        if (message & mask).bit_count() & 1:
            crc |= bit
    return crc


def stuff(body: bytes) -> bytes:
    """Insert an ``FD`` after every ``FF FF FD`` (instruction, error and parameter bytes)."""
    return body.replace(_STUFF_FROM, _STUFF_TO)


def unstuff(body: bytes) -> bytes:
    """Undo :func:`stuff`; ``ProtocolError`` if some ``FF FF FD`` lacks its stuffing byte."""
    if _STUFF_FROM not in body:
        return body
    if body.count(_STUFF_FROM) != body.count(_STUFF_TO):
        raise ProtocolError(f"unstuffed FF FF FD in packet body {body.hex(' ')}")
    return body.replace(_STUFF_TO, _STUFF_FROM)


def _check_id(id: int, *, broadcast: bool) -> None:
    if not (0 <= id <= MAX_ID or (broadcast and id == BROADCAST_ID)):
        allowed = "0..252 or 254 (broadcast)" if broadcast else "0..252"
        raise ProtocolError(f"id {id} out of range {allowed}")


def _u16(value: int, what: str) -> bytes:
    if not 0 <= value <= 0xFFFF:
        raise ProtocolError(f"{what} {value} out of range 0..65535")
    return value.to_bytes(2, "little")


def _frame(id: int, body: bytes) -> bytes:
    stuffed = stuff(body)
    length = len(stuffed) + 2
    if length > 0xFFFF:
        raise ProtocolError(f"packet of {length} bytes exceeds the 16-bit length field")
    head = _PREFIX.pack(HEADER, id, length) + stuffed
    return head + _CRC.pack(crc16(head))


_PREFIX = struct.Struct(f"<{len(HEADER)}sBH")  # header, id, length
_CRC = struct.Struct("<H")


def encode_instruction(id: int, instruction: Instruction, params: bytes = b"") -> bytes:
    """One instruction packet to ``id`` (0..252, or ``BROADCAST_ID``)."""
    _check_id(id, broadcast=True)
    if not 0 <= instruction <= 0xFF or instruction == _STATUS:
        raise ProtocolError(f"instruction {instruction} is not a host instruction")
    return _frame(id, bytes((instruction,)) + params)


def encode_status(id: int, error: int, params: bytes = b"") -> bytes:
    """One status packet from device ``id`` (0..252): what an emulated device replies."""
    _check_id(id, broadcast=False)
    if not 0 <= error <= 0xFF:
        raise ProtocolError(f"error byte {error} out of range 0..255")
    return _frame(id, bytes((_STATUS, error)) + params)


def encode_ping(id: int) -> bytes:
    """PING: the device replies with its model number and firmware version."""
    return encode_instruction(id, Instruction.PING)


def encode_read(id: int, address: int, length: int) -> bytes:
    """READ ``length`` bytes from ``address``."""
    return encode_instruction(id, Instruction.READ, _address_length(address, length))


def encode_write(id: int, address: int, data: bytes) -> bytes:
    """WRITE ``data`` from ``address`` in one packet (multi-byte registers need that)."""
    return encode_instruction(id, Instruction.WRITE, _address_data(address, data))


def encode_reg_write(id: int, address: int, data: bytes) -> bytes:
    """A write that waits for ACTION to take effect."""
    return encode_instruction(id, Instruction.REG_WRITE, _address_data(address, data))


def encode_action(id: int) -> bytes:
    """ACTION: apply the writes registered with REG_WRITE."""
    return encode_instruction(id, Instruction.ACTION)


def encode_reboot(id: int) -> bytes:
    """REBOOT the device."""
    return encode_instruction(id, Instruction.REBOOT)


_FACTORY_RESET_MODES = (0x01, 0x02, 0xFF)


def encode_factory_reset(id: int, mode: int = 0xFF) -> bytes:
    """``mode`` 0xFF resets everything, 0x01 all but the id, 0x02 all but id and baud rate."""
    if mode not in _FACTORY_RESET_MODES:
        raise ProtocolError(f"factory reset mode {mode:#x} is not 0x01, 0x02 or 0xFF")
    return encode_instruction(id, Instruction.FACTORY_RESET, bytes((mode,)))


#: The fixed key that must follow CLEAR's option byte (e-manual: 0x44 0x58 0x4C 0x22).
CLEAR_KEY = b"\x44\x58\x4c\x22"


def encode_clear(id: int, option: int = 0x01) -> bytes:
    """CLEAR; option 0x01 resets the multi-turn present position (e-manual)."""
    if not 0 <= option <= 0xFF:
        raise ProtocolError(f"clear option {option} out of range 0..255")
    return encode_instruction(id, Instruction.CLEAR, bytes((option,)) + CLEAR_KEY)


def encode_sync_read(ids: Sequence[int], address: int, length: int) -> bytes:
    """Read the same block from several devices; each replies in the order of ``ids``."""
    _check_ids(ids)
    return encode_instruction(
        BROADCAST_ID, Instruction.SYNC_READ, _address_length(address, length) + bytes(ids)
    )


def encode_sync_write(address: int, length: int, data_by_id: Mapping[int, bytes]) -> bytes:
    """Write ``length`` bytes from ``address`` to each device; no device replies."""
    _check_ids(list(data_by_id))
    parts = [_address_length(address, length)]
    for id, data in data_by_id.items():
        if len(data) != length:
            raise ProtocolError(f"sync write data for id {id} is {len(data)} bytes, not {length}")
        parts.append(bytes((id,)) + data)
    return encode_instruction(BROADCAST_ID, Instruction.SYNC_WRITE, b"".join(parts))


def encode_bulk_read(items: Sequence[tuple[int, int, int]]) -> bytes:
    """Read a different block ``(id, address, length)`` from each device."""
    _check_ids([id for id, _, _ in items])
    params = b"".join(bytes((id,)) + _address_length(a, n) for id, a, n in items)
    return encode_instruction(BROADCAST_ID, Instruction.BULK_READ, params)


def encode_bulk_write(items: Sequence[tuple[int, int, bytes]]) -> bytes:
    """Write a different block ``(id, address, data)`` to each device; no device replies."""
    _check_ids([id for id, _, _ in items])
    params = b"".join(bytes((id,)) + _address_length(a, len(data)) + data for id, a, data in items)
    return encode_instruction(BROADCAST_ID, Instruction.BULK_WRITE, params)


def _check_ids(ids: Sequence[int]) -> None:
    if not ids:
        raise ProtocolError("no ids given")
    for id in ids:
        _check_id(id, broadcast=False)
    if len(set(ids)) != len(ids):
        raise ProtocolError(f"duplicate ids in {list(ids)}")


def _address_length(address: int, length: int) -> bytes:
    if length < 1:
        raise ProtocolError(f"length {length} must be at least 1")
    return _u16(address, "address") + _u16(length, "length")


def _address_data(address: int, data: bytes) -> bytes:
    if not data:
        raise ProtocolError("no data to write")
    return _u16(address, "address") + data


# Instruction parameter parsers (what an emulated device needs).


def _need(params: bytes, size: int, what: str, *, exact: bool = True) -> None:
    if len(params) < size or (exact and len(params) != size):
        kind = "exactly" if exact else "at least"
        raise ProtocolError(f"{what} needs {kind} {size} parameter bytes, got {len(params)}")


def _parse_address_length(params: bytes, what: str) -> tuple[int, int]:
    address, length = struct.unpack_from("<HH", params)
    if length < 1:
        raise ProtocolError(f"{what} of length 0")
    return int(address), int(length)


def _parse_id_list(raw: Iterable[int], what: str) -> list[int]:
    ids = list(raw)
    if len(set(ids)) != len(ids):
        raise ProtocolError(f"{what} names an id twice: {ids}")
    if ids and max(ids) > MAX_ID:
        high = next(id for id in ids if id > MAX_ID)
        raise ProtocolError(f"{what} names id {high}, above {MAX_ID}")
    return ids


def parse_read_params(params: bytes) -> tuple[int, int]:
    """READ parameters -> ``(address, length)``."""
    _need(params, 4, "READ")
    return _parse_address_length(params, "READ")


def parse_write_params(params: bytes) -> tuple[int, bytes]:
    """WRITE or REG_WRITE parameters -> ``(address, data)``."""
    _need(params, 3, "WRITE", exact=False)
    return int.from_bytes(params[:2], "little"), bytes(params[2:])


def parse_factory_reset_params(params: bytes) -> int:
    """FACTORY_RESET parameters -> the reset mode (0x01, 0x02 or 0xFF)."""
    _need(params, 1, "FACTORY_RESET")
    if params[0] not in _FACTORY_RESET_MODES:
        raise ProtocolError(f"factory reset mode {params[0]:#x} is not 0x01, 0x02 or 0xFF")
    return params[0]


def parse_clear_params(params: bytes) -> int:
    """CLEAR parameters -> the option byte; the fixed key must follow it."""
    _need(params, 1 + len(CLEAR_KEY), "CLEAR")
    if params[1:] != CLEAR_KEY:
        raise ProtocolError(f"CLEAR key {params[1:].hex(' ')} is not {CLEAR_KEY.hex(' ')}")
    return params[0]


def parse_sync_read_params(params: bytes) -> tuple[int, int, list[int]]:
    """SYNC_READ parameters -> ``(address, length, ids)`` in reply order."""
    _need(params, 5, "SYNC_READ", exact=False)
    address, length = _parse_address_length(params, "SYNC_READ")
    return address, length, _parse_id_list(params[4:], "SYNC_READ")


def parse_sync_write_params(params: bytes) -> tuple[int, int, dict[int, bytes]]:
    """SYNC_WRITE parameters -> ``(address, length, {id: data})``."""
    _need(params, 6, "SYNC_WRITE", exact=False)
    address, length = _parse_address_length(params, "SYNC_WRITE")
    body = bytes(params[4:])
    step = length + 1
    if len(body) % step:
        raise ProtocolError(
            f"SYNC_WRITE body of {len(body)} bytes is not a whole number of {step}-byte items"
        )
    ids = _parse_id_list(body[::step], "SYNC_WRITE")  # each item's first byte
    return address, length, {id: body[at + 1 : at + step]
                             for id, at in zip(ids, range(0, len(body), step), strict=True)}


def parse_bulk_read_params(params: bytes) -> list[tuple[int, int, int]]:
    """BULK_READ parameters -> ``[(id, address, length), ...]`` in reply order."""
    if not params or len(params) % 5:
        raise ProtocolError(f"BULK_READ needs 5-byte items, got {len(params)} bytes")
    items = []
    for offset in range(0, len(params), 5):
        address, length = _parse_address_length(params[offset + 1 : offset + 5], "BULK_READ")
        items.append((params[offset], address, length))
    _parse_id_list((id for id, _, _ in items), "BULK_READ")
    return items


def parse_bulk_write_params(params: bytes) -> list[tuple[int, int, bytes]]:
    """BULK_WRITE parameters -> ``[(id, address, data), ...]``."""
    items = []
    offset = 0
    while offset < len(params):
        if len(params) - offset < 6:
            raise ProtocolError(f"BULK_WRITE item at byte {offset} is truncated")
        address, length = _parse_address_length(params[offset + 1 : offset + 5], "BULK_WRITE")
        end = offset + 5 + length
        if end > len(params):
            raise ProtocolError(f"BULK_WRITE item at byte {offset} announces {length} bytes")
        items.append((params[offset], address, bytes(params[offset + 5 : end])))
        offset = end
    if not items:
        raise ProtocolError("BULK_WRITE without items")
    _parse_id_list((id for id, _, _ in items), "BULK_WRITE")
    return items


# The incremental decoder.


def parse_frame(
    frame: bytes | bytearray, start: int = 0, end: int | None = None
) -> Packet | RejectReason:
    """The packet the whole frame ``frame[start:end]`` holds, or why it holds none (its CRC,
    checked on the stuffed bytes, its stuffing, its length); the caller has found its header
    and sized it from the length it announces. The one frame check of the stream
    :class:`Decoder` and of :class:`rh8d.bus.Bus`'s replies."""
    if end is None:
        end = len(frame)
    if crc16(frame[start : end - 2]) != frame[end - 2] | frame[end - 1] << 8:
        return RejectReason.BAD_CRC
    try:
        body = unstuff(bytes(frame[start + _PREFIX_SIZE : end - 2]))
    except ProtocolError:
        return RejectReason.BAD_STUFFING
    id = frame[start + 4]
    if body[0] != _STATUS:
        return InstructionPacket(id, body[0], body[1:])
    if len(body) < 2:
        return RejectReason.BAD_LENGTH
    return StatusPacket(id, body[1], body[2:])


def _next_start(buf: bytearray, begin: int, stop: int) -> int:
    """First index in ``[begin, stop)`` where a header starts or may start; else ``stop``.

    A header cut off by the end of the buffer counts: its packet may still be arriving.
    """
    found = buf.find(HEADER, begin, stop + 3)
    if found >= 0:
        return found
    for i in range(max(begin, len(buf) - 3), min(stop, len(buf))):
        if HEADER.startswith(buf[i:]):
            return i
    return stop


#: How many feeds a :class:`Decoder` remembers (then it forgets them all and starts again).
_DECODER_MEMO_LIMIT = 64


class Decoder:
    """Turns a byte stream, fed in any chunks, into packets and reports of what it dropped.

    A packet is yielded only when its CRC (checked on the stuffed bytes, before unstuffing),
    length and stuffing are all valid. After a rejected packet the decoder resumes at the
    next header *inside* it, so a truncated packet never swallows the good one behind it.
    ``max_packet_size`` bounds a whole packet: a larger announced length is ``BAD_LENGTH``.
    Only ``version=2.0`` is implemented.
    """

    def __init__(
        self, *, max_packet_size: int = DEFAULT_MAX_PACKET_SIZE, version: float = PROTOCOL_VERSION
    ) -> None:
        if version != PROTOCOL_VERSION:
            raise ValueError(f"protocol version {version} is not implemented (only 2.0)")
        if max_packet_size < _PREFIX_SIZE + 3:
            raise ValueError(f"max_packet_size {max_packet_size} cannot hold any packet")
        self.max_packet_size = max_packet_size
        self._buf = bytearray()
        # Feeds that began and ended on an empty buffer, and what they gave (events are
        # frozen): an emulated servo bus hears the same few requests frame after frame, a
        # SYNC_READ between the SYNC_WRITEs. Only under the bound they were decoded under.
        self._memo: dict[bytes, tuple[Event, ...]] = {}
        self._memo_size = max_packet_size

    def pending(self) -> int:
        """Bytes held back because they may be the start of a packet still arriving."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Event]:
        """Everything ``data`` completes, in stream order; an incomplete packet waits."""
        buf = self._buf
        empty_before = not buf
        if empty_before:
            if self._memo_size != self.max_packet_size:
                self._memo.clear()
                self._memo_size = self.max_packet_size
            data = data if type(data) is bytes else bytes(data)
            known = self._memo.get(data)
            if known is not None:
                return list(known)
        buf += data
        events: list[Event] = []
        pos = 0
        n = len(buf)
        while pos < n:
            start = _next_start(buf, pos, n)
            if start > pos:
                events.append(Rejected(RejectReason.GARBAGE, bytes(buf[pos:start])))
                pos = start
                continue
            if n - pos < _PREFIX_SIZE:
                break
            length = buf[pos + 5] | buf[pos + 6] << 8
            reason: RejectReason | None = None
            if buf[pos + 4] not in _VALID_IDS:
                reason, end = RejectReason.GARBAGE, pos + _PREFIX_SIZE
            elif length < 3 or length + _PREFIX_SIZE > self.max_packet_size:
                reason, end = RejectReason.BAD_LENGTH, pos + _PREFIX_SIZE
            else:
                end = pos + _PREFIX_SIZE + length
                if end > n:
                    break
                packet_or_reason = parse_frame(buf, pos, end)
                if isinstance(packet_or_reason, RejectReason):
                    reason = packet_or_reason
                else:
                    events.append(packet_or_reason)
                    pos = end
                    continue
            skip = _next_start(buf, pos + 1, end)
            events.append(Rejected(reason, bytes(buf[pos:skip])))
            pos = skip
        del buf[:pos]
        if empty_before and not buf and data:
            if len(self._memo) >= _DECODER_MEMO_LIMIT:
                self._memo.clear()
            self._memo[data] = tuple(events)
        return events
