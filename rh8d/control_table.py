"""The RH8D's actuator and main-board registers as typed data, and planning of block reads.

Registers are frozen values; a read of several registers is planned as one contiguous block.

Addresses and sizes are those of Seed Robotics' public drivers (MX-series layout; sources
and the unconfirmed points in docs/HARDWARE.md, "Control table").
Multi-byte registers are little-endian and are written in one write (a split write is
reported to lose the low byte), which is why :meth:`Block.pack` builds whole blocks.
"""

from __future__ import annotations

import operator
import struct
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Literal, NamedTuple

from rh8d.protocol import MAX_ID

Access = Literal["r", "rw"]
_STRUCT_CODE = {(1, False): "B", (1, True): "b", (2, False): "H", (2, True): "h",
                (4, False): "I", (4, True): "i"}

#: What a scan reads at address 0 to tell the main board from a servo.
MAIN_BOARD_MODEL_NUMBER = 405
#: *Assumption*, not confirmed on hardware: the actuators' model number (0x0168). The vendor
#: firmware reports its own value; treat this as the emulator's default, not as a check.
ACTUATOR_MODEL_NUMBER = 0x0168


@dataclass(frozen=True)
class Register:
    """One register: where it lives, how it is encoded, and what a raw count means.

    ``scale`` converts a raw count to ``unit`` (value = raw * scale); ``limits`` narrow the
    range :func:`encode` accepts below what the size and signedness allow.
    """

    name: str
    address: int
    size: Literal[1, 2, 4]
    signed: bool = False
    access: Access = "rw"
    unit: str = "count"
    scale: float = 1.0
    doc: str = ""
    limits: tuple[int, int] | None = None

    @property
    def end(self) -> int:
        """The address just past this register."""
        return self.address + self.size

    @property
    def range(self) -> tuple[int, int]:
        """The raw values :func:`encode` accepts, inclusive."""
        if self.limits is not None:
            return self.limits
        bits = 8 * self.size
        return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if self.signed else (0, (1 << bits) - 1)


def decode(register: Register, raw: bytes) -> int:
    """The raw value of ``register`` from its bytes (little-endian)."""
    if len(raw) != register.size:
        raise ValueError(f"{register.name} is {register.size} bytes, got {len(raw)}")
    return int.from_bytes(raw, "little", signed=register.signed)


def encode(register: Register, value: int) -> bytes:
    """The bytes that write raw ``value`` to ``register``; refuses values out of its range."""
    try:
        value = operator.index(value)
    except TypeError:
        raise TypeError(f"{register.name} takes an integer, got {value!r}") from None
    low, high = register.range
    if not low <= value <= high:
        raise ValueError(f"{register.name} value {value} out of range {low}..{high}")
    return value.to_bytes(register.size, "little", signed=register.signed)


def _table(*registers: Register) -> Mapping[str, Register]:
    return MappingProxyType({register.name: register for register in registers})


# Addresses 4-16, 42 and 44 (baud rate to status return level, present voltage, registered)
# follow the MX-series table the vendor's layout is based on; the emulator serves them, and
# they are not confirmed on RH8D hardware.
#: Actuator registers by name (docs/HARDWARE.md, "Control table").
ACTUATOR: Mapping[str, Register] = _table(
    Register("model_number", 0, 2, access="r"),
    Register("firmware_version", 2, 1, access="r"),
    Register("id", 3, 1, limits=(0, 252), doc="EEPROM; takes effect at once"),
    Register("baud_rate", 4, 1, access="r", doc="code: 2 Mbps / (value + 1)"),
    Register("return_delay", 5, 1, unit="s", scale=2e-6, limits=(0, 254),
             doc="the servo's wait before it replies, 2 us units"),
    Register("cw_angle_limit", 6, 2, unit="tick", limits=(0, 4095),
             doc="lowest goal position accepted"),
    Register("ccw_angle_limit", 8, 2, unit="tick", limits=(0, 4095),
             doc="highest goal position accepted"),
    Register("temperature_limit", 11, 1, unit="degC", limits=(0, 150),
             doc="overheat shutdown temperature"),
    Register("min_voltage_limit", 12, 1, unit="V", scale=0.1, limits=(50, 250),
             doc="input-voltage fault below this"),
    Register("max_voltage_limit", 13, 1, unit="V", scale=0.1, limits=(50, 250),
             doc="input-voltage fault above this"),
    Register("status_return_level", 16, 1, limits=(0, 2),
             doc="0: replies to PING only, 1: to reads too, 2: to all"),
    Register("shutdown", 18, 1, doc="faults that cut torque: 4 overheat, 32 overload (default 36)"),
    Register("torque_enable", 24, 1, limits=(0, 1), doc="writing a goal position also enables it"),
    Register("d_gain", 26, 1, doc="write D, I, P together: 3 bytes from 26"),
    Register("i_gain", 27, 1),
    Register("p_gain", 28, 1),
    Register("goal_position", 30, 2, unit="tick", limits=(0, 4095)),
    Register("goal_speed", 32, 2, limits=(0, 1023), doc="0 means maximum speed"),
    Register("torque_limit", 34, 2, limits=(0, 1023)),
    Register("present_position", 36, 2, access="r", unit="tick"),
    Register("present_speed", 38, 2, signed=True, access="r"),
    Register("present_voltage", 42, 1, access="r", unit="V", scale=0.1, ),
    Register("present_temperature", 43, 1, access="r", unit="degC"),
    Register("registered", 44, 1, access="r", doc="1 while a REG_WRITE waits for ACTION"),
    Register("moving", 46, 1, access="r", doc="1 while moving toward the goal"),
    Register("hardware_error", 47, 1, doc="fault bits; write 0 to clear"),
    Register("overload_threshold", 66, 1),
    Register("overload_value", 67, 1, access="r"),
    Register(
        "present_current",
        68,
        2,
        signed=True,
        access="r",
        unit="A",
        scale=1e-3,
        doc="raw count is mA",
    ),
    Register("current_limit", 71, 2, unit="A", scale=1e-3, doc="raw count is mA"),
)

#: Main-board registers by name (docs/HARDWARE.md, "Control table").
MAIN_BOARD: Mapping[str, Register] = _table(
    Register("model_number", 0, 2, access="r", doc=f"{MAIN_BOARD_MODEL_NUMBER} on the RH8D"),
    Register("firmware_version", 2, 1, access="r"),
    Register("id", 3, 1, limits=(0, 252)),  # 4, 5 and 16 as on the actuators (not confirmed)
    Register("baud_rate", 4, 1, access="r", doc="code: 2 Mbps / (value + 1)"),
    Register("return_delay", 5, 1, unit="s", scale=2e-6, limits=(0, 254),
             doc="the board's wait before it replies, 2 us units"),
    Register("status_return_level", 16, 1, limits=(0, 2),
             doc="0: replies to PING only, 1: to reads too, 2: to all"),
    Register("palm_ir_distance", 94, 2, access="r"),
    Register("capacitive_1", 98, 2, access="r"),
    Register("capacitive_2", 100, 2, access="r"),
)


class BlockCodec(NamedTuple):
    """A block with its extract and pack, as plain methods or compiled to ``struct`` calls.

    ``rows`` gives the parameters of a SYNC_WRITE of ``{id: {name: value}}`` (address, length,
    then each id and its data) with one ``struct`` call, or None when the plain path must
    encode them (anything unusual: it raises the control table's and the codec's errors).
    """

    block: Block
    extract: Callable[[bytes], dict[str, int]]
    pack: Callable[[Mapping[str, int]], bytes]
    rows: Callable[[Mapping[int, Mapping[str, int]]], bytes | None]


def _no_rows(values: Mapping[int, Mapping[str, int]]) -> None:
    return None


@dataclass(frozen=True)
class Block:
    """A contiguous span ``[address, address + length)`` covering ``registers``."""

    address: int
    length: int
    registers: tuple[Register, ...]

    def extract(self, data: bytes) -> dict[str, int]:
        """Each register's raw value from the bytes read for this block."""
        if len(data) != self.length:
            raise ValueError(f"block at {self.address} is {self.length} bytes, got {len(data)}")
        return {
            r.name: decode(r, data[r.address - self.address : r.end - self.address])
            for r in self.registers
        }

    @cached_property
    def codec(self) -> BlockCodec:
        """:func:`compile_block` of this block, made once and kept: for blocks read or
        written every cycle."""
        return compile_block(self)

    @property
    def plain_codec(self) -> BlockCodec:
        """This block's plain ``extract`` and ``pack``, compiled nothing: for a one-off."""
        return BlockCodec(self, self.extract, self.pack, _no_rows)

    def pack(self, values: Mapping[str, int]) -> bytes:
        """The bytes of one write of this block; it must be exactly tiled by writable registers.

        A gap would overwrite bytes nobody asked to change, so it is refused.
        """
        if set(values) != {r.name for r in self.registers}:
            raise ValueError(f"values for {sorted(values)} do not match the block's registers")
        data = bytearray()
        for register in sorted(self.registers, key=lambda r: r.address):
            if register.access != "rw":
                raise ValueError(f"{register.name} is read-only")
            if register.address != self.address + len(data):
                raise ValueError(f"{register.name} does not follow on at {len(data)} bytes")
            data += encode(register, values[register.name])
        return bytes(data)


def plan_block(registers: Iterable[Register]) -> Block:
    """The smallest contiguous block covering ``registers`` (one READ or SYNC_READ)."""
    unique = tuple({r.name: r for r in registers}.values())
    if not unique:
        raise ValueError("no registers to plan a block for")
    address = min(r.address for r in unique)
    return Block(address, max(r.end for r in unique) - address, unique)


def compile_block(block: Block) -> BlockCodec:
    """``block.extract`` and ``block.pack`` as one ``struct`` call each: same results, faster.

    Packing checks names and ranges itself and hands anything unusual to ``block.pack``, so
    errors are the control table's own. Overlapping registers (no single struct) keep the
    plain methods; a block with gaps or read-only registers keeps the plain ``pack``.
    """
    fields = sorted(block.registers, key=lambda r: r.address)
    layout, at, gaps = ["<"], block.address, False
    for register in fields:
        if register.address < at:
            return BlockCodec(block, block.extract, block.pack, _no_rows)
        gaps = gaps or register.address > at
        layout.append(f"{register.address - at}x{_STRUCT_CODE[register.size, register.signed]}")
        at = register.end
    layout.append(f"{block.address + block.length - at}x")
    codec = struct.Struct("".join(layout))
    names = tuple(r.name for r in fields)
    name_set = frozenset(names)
    ranges = tuple(r.range for r in fields)

    def extract(data: bytes) -> dict[str, int]:
        if len(data) != block.length:
            raise ValueError(f"block at {block.address} is {block.length} bytes, got {len(data)}")
        return dict(zip(names, codec.unpack(data), strict=True))

    def pack(values: Mapping[str, int]) -> bytes:
        if values.keys() != name_set:
            return block.pack(values)
        row = tuple(values[name] for name in names)
        for value, (low, high) in zip(row, ranges, strict=True):
            if type(value) is not int or not low <= value <= high:
                return block.pack(values)
        return codec.pack(*row)

    head = struct.pack("<HH", block.address, block.length)
    row_layout = "B" + "".join(layout[1:])
    row_structs: dict[int, struct.Struct] = {}
    values_of = operator.itemgetter(*names) if len(names) > 1 else \
        (lambda row: (row[names[0]],))
    width, step = len(names), len(names) + 1
    columns = ((0, (0, MAX_ID)), *enumerate(ranges, start=1))  # the ids', then each value's

    def rows(values: Mapping[int, Mapping[str, int]]) -> bytes | None:
        count = len(values)
        if not count:
            return None
        flat: list[int] = []
        try:
            for id, row in values.items():
                if len(row) != width:  # with every name found: no other key
                    return None
                flat.append(id)
                flat += values_of(row)
            if set(map(type, flat)) != {int}:
                return None
            for column, (low, high) in columns:  # one C-level pass over each column
                values_in = flat[column::step]
                if min(values_in) < low or max(values_in) > high:
                    return None
        except (KeyError, TypeError):  # a name missing, a row that is no mapping
            return None
        rows_struct = row_structs.get(count)
        if rows_struct is None:
            rows_struct = row_structs[count] = struct.Struct("<" + row_layout * count)
        return head + rows_struct.pack(*flat)

    if not gaps and all(r.access == "rw" for r in fields):
        return BlockCodec(block, extract, pack, rows)
    return BlockCodec(block, extract, block.pack, _no_rows)


#: The vendor driver's state read: 40 bytes from goal position to present current.
ACTUATOR_STATE_BLOCK = plan_block(
    ACTUATOR[name]
    for name in (
        "goal_position",
        "goal_speed",
        "torque_limit",
        "present_position",
        "present_speed",
        "present_temperature",
        "moving",
        "hardware_error",
        "overload_threshold",
        "overload_value",
        "present_current",
    )
)
#: The vendor driver's command write: goal position and speed, 4 bytes from 30.
ACTUATOR_GOAL_BLOCK = plan_block((ACTUATOR["goal_position"], ACTUATOR["goal_speed"]))
