"""Emulated firmware of one RH8D bus device: its control table and what each instruction does.

The registers of an actuator or of the main board, and the Protocol 2.0 semantics on them.

A :class:`Firmware` is one device on the bus; :mod:`rh8d.emulator.servo_bus` decodes packets and
calls it, and the clock (:mod:`handsim.hand`) couples an :class:`ActuatorFirmware` to its
:class:`~rh8d.emulator.plant.ServoPlant`: :meth:`ActuatorFirmware.command` hands the goal
registers to the plant, :meth:`ActuatorFirmware.update` stores what the plant reports. Every
method takes the table's one lock (``registers.lock``), briefly, so the bus thread and a
simulation thread can share a device.

Register layout: :mod:`rh8d.control_table` (the actuators' MX-style table and the main board's
model 405 with palm IR and capacitive sensors), plus what real firmware also has: baud rate (4),
return delay (5), status return level (16) and, on actuators, CW/CCW angle limits (6, 8),
temperature limit (11), voltage limits (12, 13), present voltage (42, 0.1 V units; what a
simulator sets) and the REG_WRITE flag (44). Addresses below 24 are EEPROM (kept by REBOOT),
the rest RAM. Id and baud rate are read-only here: the emulated hand's wiring is fixed.
Emulator defaults (documented, not measured on an RH8D): return delay 2 (x 2 us = 4 us),
status return level 2 (reply to everything), angle limits 0 and 4095 (no wheel mode),
shutdown 36 (overheat + overload), temperature limit 80 C, voltage limits 6.0-16.0 V and
12.0 V present, current limit 1000 mA, overload threshold 200, P gain 32.

Status errors follow the ROBOTIS Protocol 2.0 e-manual's table
(https://emanual.robotis.com/docs/en/dxl/protocol2/, "Status Packet"); the RH8D's own firmware
is not documented, so where the manual leaves a case open the choice is marked "emulator".
Checked in this order; nothing is changed when one is set:

* ``INSTRUCTION`` (0x02): "undefined instruction" (FAST_SYNC_READ included), and "Action
  without Reg Write".
* ``RESULT_FAIL`` (0x01): CLEAR whose conditions are not met (the manual's Clear section): a
  wrong key, an option other than 0x01/0x02, or 0x02 while a fault's cause persists (an
  overheat at or above the temperature limit, an input-voltage fault outside the voltage
  limits). Emulator: FACTORY_RESET with a mode other than 0x01/0x02/0xFF, and CLEAR or
  FACTORY_RESET parameters of the wrong size.
* ``DATA_LENGTH`` (0x05), emulator: other instructions' parameters of the wrong size (what
  :mod:`rh8d.protocol`'s parsers refuse).
* ``ACCESS`` (0x07): "writing to read-only or undefined address, reading a write-only or
  undefined address, writing ROM area while torque enabled". Precisely: a write any byte of
  which is read-only or belongs to no register, or that runs past the table; a write to
  EEPROM (below 24) while torque is on (REG_WRITE too); a read (READ, or one device's part
  of SYNC_READ or BULK_READ) whose first or last byte belongs to no register, or that runs
  past the table. A read may span undefined bytes between registers (they read 0): the
  driver's block reads do (:data:`rh8d.control_table.ACTUATOR_STATE_BLOCK`, 30-69, spans
  40-41, 45 and 48-65). It may start or end inside a register. No register is write-only.
* ``DATA_LENGTH`` (0x05): "shorter than the data length of the corresponding address", a
  write that covers only part of a multi-byte register (on hardware a split write loses the
  low byte).
* ``DATA_RANGE`` (0x04): "outside the range of the minimum/maximum value", a value outside the
  register's own range (goal position 0-4095, torque enable 0-1, register 47 only 0).
* ``DATA_LIMIT`` (0x06): "outside of the Limit value", a value outside what other registers
  hold as its limits (:data:`LIMITED_BY`: goal position within the CW/CCW angle limits).
* ``CRC`` (0x03) is produced by the bus, which sees the corrupted packet.

Bit 7 (alert) is set in every reply while the hardware-error register (47) is not zero.

REBOOT, as ROBOTIS firmware: the reply (still with the alert bit) goes out first, then every
writable RAM register returns to its default (torque off, current limit 1000 mA ...), the
hardware error and the overload count are cleared, a pending REG_WRITE is dropped and the goal
is set to the present position, so nothing moves; EEPROM is kept. For ``boot_s`` seconds after
it (default 0) the device neither hears nor answers the bus. CLEAR 0x02 clears the hardware
error as writing 0 to 47 does, but only once the cause is gone (see RESULT_FAIL).

Protection: the overload value (67) counts up at 100 a second while the motor draws at least
95 % of its effort cap (current limit x torque limit / 1023) and down at 25 a second otherwise;
reaching the overload threshold (66) is an overload, a temperature at or above the limit (11)
an overheat, a present voltage (42) outside the limits (12, 13) an input-voltage fault. If
the fault's bit is in the shutdown register (18) it is set in register 47 and torque goes off;
torque cannot come back on (not by writing 24, not by a goal write, which otherwise switches
torque on) until the host writes 0 to register 47 or reboots the servo.
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields as dataclass_fields
from dataclasses import replace
from typing import NamedTuple

from rh8d.calibration import DEFAULT_CURRENT_LIMIT_MA
from rh8d.control_table import (
    ACTUATOR,
    ACTUATOR_MODEL_NUMBER,
    MAIN_BOARD,
    MAIN_BOARD_MODEL_NUMBER,
    Register,
)
from rh8d.emulator.plant import TORQUE_LIMIT_FULL, ServoCommand, ServoReading
from rh8d.errors import HardwareFault
from rh8d.protocol import (
    ALERT_BIT,
    Instruction,
    ProtocolError,
    StatusError,
    parse_clear_params,
    parse_factory_reset_params,
    parse_read_params,
    parse_write_params,
)
from rh8d.recovery import (
    Protection,
    fault_persists,
)

FIRMWARE_VERSION = 1
#: Register 4 value for 1 Mbps (MX: 2 Mbps / (value + 1)).
BAUD_1MBPS = 1
#: Return delay unit (register 5), seconds.
RETURN_DELAY_UNIT_S = 2e-6
EEPROM_END = 24

#: CLEAR options: 0x01 resets multi-turn (nothing to do on these absolute servos), 0x02 clears
#: the hardware error like writing 0 to register 47.
CLEAR_MULTI_TURN = 0x01
CLEAR_ERRORS = 0x02

_OVERLOAD_RISE_PER_S = 100.0
_OVERLOAD_FALL_PER_S = 25.0
_SATURATED = 0.95
_INT16 = 1 << 15


#: Registers whose accepted values are bounded by the values of two others (the manual's
#: "Limit value"): outside them is a DATA_LIMIT error, outside the register's own range a
#: DATA_RANGE error.
LIMITED_BY: Mapping[str, tuple[str, str]] = {
    "goal_position": ("cw_angle_limit", "ccw_angle_limit"),
}


def _emulated(table: Mapping[str, Register]) -> tuple[Register, ...]:
    """The control table as the emulator serves it: id read-only, 47 writable only to 0."""
    registers = dict(table)
    registers["id"] = replace(registers["id"], access="r")
    if "hardware_error" in registers:
        registers["hardware_error"] = replace(registers["hardware_error"], limits=(0, 0))
    return tuple(registers.values())


ACTUATOR_REGISTERS = _emulated(ACTUATOR)
MAIN_BOARD_REGISTERS = _emulated(MAIN_BOARD)

_COMMON_DEFAULTS = {
    "firmware_version": FIRMWARE_VERSION,
    "baud_rate": BAUD_1MBPS,
    "return_delay": 2,
    "status_return_level": 2,
}
ACTUATOR_DEFAULTS: Mapping[str, int] = {
    **_COMMON_DEFAULTS,
    "model_number": ACTUATOR_MODEL_NUMBER,
    "cw_angle_limit": 0,
    "ccw_angle_limit": 4095,
    "temperature_limit": 80,
    "min_voltage_limit": 60,
    "max_voltage_limit": 160,
    "present_voltage": 120,
    "shutdown": HardwareFault.OVERHEATING | HardwareFault.OVERLOAD,
    "p_gain": 32,
    "torque_limit": TORQUE_LIMIT_FULL,
    "overload_threshold": 200,
    "current_limit": DEFAULT_CURRENT_LIMIT_MA,
}
MAIN_BOARD_DEFAULTS: Mapping[str, int] = {
    **_COMMON_DEFAULTS,
    "model_number": MAIN_BOARD_MODEL_NUMBER,
}


class Reply(NamedTuple):
    """A status reply before framing: ERR byte (alert bit included) and parameters."""

    error: int
    params: bytes = b""


class Registers:
    """A device's control-table memory: raw bytes, its fields, and the lock that guards both.

    :meth:`read` and :meth:`write` take the lock and bypass access rights and limits: they are
    how a simulator sets a sensor value or a test inspects the emulated state, not what the host
    can do. :meth:`get` and :meth:`set` are the firmware's own fast access by register name,
    for callers that already hold the lock.
    """

    def __init__(self, registers: Sequence[Register], defaults: Mapping[str, int]) -> None:
        self.fields = {r.name: r for r in registers}
        self.size = max(r.end for r in registers)
        self.memory = bytearray(self.size)
        self.owner: list[Register | None] = [None] * self.size
        for r in registers:
            self.owner[r.address : r.end] = [r] * r.size
        self._slots = {r.name: (r.address, _codec(r)) for r in registers}
        self.lock = threading.RLock()
        self.defaults = defaults
        for name, value in defaults.items():
            self.set(name, value)

    def read(self, address: int, size: int, *, signed: bool = False) -> int:
        """The ``size`` bytes at ``address`` as one little-endian number."""
        with self.lock:
            self._check_block(address, size)
            return int.from_bytes(self.memory[address : address + size], "little", signed=signed)

    def write(self, address: int, size: int, value: int) -> None:
        """Store ``value`` (negative ones in two's complement) in ``size`` bytes at ``address``.

        A value that does not fit is refused (ValueError), never wrapped into another one.
        """
        if not -(1 << (8 * size - 1)) <= value < (1 << 8 * size):
            raise ValueError(f"value {value} does not fit in {size} bytes")
        with self.lock:
            self._check_block(address, size)
            self.memory[address : address + size] = (value % (1 << 8 * size)).to_bytes(
                size, "little"
            )

    def _check_block(self, address: int, size: int) -> None:
        if not (size >= 1 and address >= 0 and address + size <= self.size):
            raise ValueError(f"no {size}-byte block at address {address}: the control table "
                             f"spans addresses 0..{self.size - 1}")

    def get(self, name: str) -> int:
        """Register ``name``'s value (the caller holds the lock)."""
        address, codec = self._slots[name]
        value: int = codec.unpack_from(self.memory, address)[0]
        return value

    def set(self, name: str, value: int) -> None:
        """Set register ``name`` (the caller holds the lock); struct.error if it cannot hold it."""
        address, codec = self._slots[name]
        codec.pack_into(self.memory, address, value)


def _code(register: Register) -> str:
    code = {1: "b", 2: "h", 4: "i"}[register.size]
    return code if register.signed else code.upper()


def _codec(register: Register) -> struct.Struct:
    return struct.Struct("<" + _code(register))


#: A limit's two registers: (unpack_from, address) of the low one, then of the high one.
_Limit = tuple[Callable[..., tuple[int, ...]], int, Callable[..., tuple[int, ...]], int]


#: The value checks of a write: its covered registers' verdict (0, DATA_RANGE, DATA_LIMIT)
#: on the table's memory and the data.
_ValueCheck = Callable[[bytearray, bytes], int]


def _refused(memory: bytearray, data: bytes) -> int:
    """The value check of a write refused before its values (never called)."""
    raise AssertionError("a refused write has no values to check")


class _WritePlan(NamedTuple):
    """The parts of the write checks that depend only on where a write lands and how long it
    is, worked out once per (address, size): ``access`` (ACCESS if it is off the table or
    touches a byte that is read-only or no register's, else 0), whether it starts in the
    EEPROM, ``partial`` (DATA_LENGTH if it covers part of a register, else 0), and the check
    of the covered registers' values."""

    access: int
    eeprom: bool
    partial: int
    values: _ValueCheck = _refused


def _value_check(unpack: Callable[[bytes], tuple[int, ...]],
                 checks: tuple[tuple[int, int, _Limit | None], ...]) -> _ValueCheck:
    """The covered registers' checks in order, each its range then its limit registers: one
    unpack, then a comparison per register (written out for one and two registers, the
    usual writes, as a loop for more)."""
    def within(memory: bytearray, value: int, limit: _Limit | None) -> bool:
        if limit is None:
            return True
        low_limit, low_at, high_limit, high_at = limit
        return bool(low_limit(memory, low_at)[0] <= value <= high_limit(memory, high_at)[0])

    if len(checks) == 1:
        ((low, high, limit),) = checks

        def one(memory: bytearray, data: bytes) -> int:
            (value,) = unpack(data)
            if not low <= value <= high:
                return StatusError.DATA_RANGE
            return 0 if within(memory, value, limit) else StatusError.DATA_LIMIT
        return one

    if len(checks) == 2 and checks[1][2] is None:  # the goal write: a limit on the first only
        (low0, high0, limit0), (low1, high1, _) = checks
        floor, floor_at, ceiling, ceiling_at = limit0 if limit0 is not None else \
            (None, 0, None, 0)

        def two(memory: bytearray, data: bytes) -> int:
            value0, value1 = unpack(data)
            if not low0 <= value0 <= high0:
                return StatusError.DATA_RANGE
            if floor is not None and ceiling is not None and not \
                    floor(memory, floor_at)[0] <= value0 <= ceiling(memory, ceiling_at)[0]:
                return StatusError.DATA_LIMIT
            if not low1 <= value1 <= high1:
                return StatusError.DATA_RANGE
            return 0
        return two

    def many(memory: bytearray, data: bytes) -> int:
        for value, (low, high, limit) in zip(unpack(data), checks, strict=True):
            if not low <= value <= high:
                return StatusError.DATA_RANGE
            if not within(memory, value, limit):
                return StatusError.DATA_LIMIT
        return 0
    return many


def _plan_write(regs: Registers, address: int, size: int) -> _WritePlan:
    end = address + size
    if end > regs.size:
        return _WritePlan(StatusError.ACCESS, False, 0)
    covered = regs.owner[address:end]
    if any(f is None or f.access != "rw" for f in covered):
        return _WritePlan(StatusError.ACCESS, False, 0)
    eeprom = address < EEPROM_END
    registers: list[Register] = []
    offset = 0  # each covered register once, walking from one to the next
    while offset < size:
        f = covered[offset]
        assert f is not None
        registers.append(f)
        offset += f.size
    if not registers or registers[0].address < address or registers[-1].end > end:
        return _WritePlan(0, eeprom, StatusError.DATA_LENGTH)

    def limit(name: str) -> _Limit | None:
        if name not in LIMITED_BY:
            return None
        low, high = (regs.fields[n] for n in LIMITED_BY[name])
        return _codec(low).unpack_from, low.address, _codec(high).unpack_from, high.address

    return _WritePlan(0, eeprom, 0, _value_check(
        struct.Struct("<" + "".join(map(_code, registers))).unpack,
        tuple((*f.range, limit(f.name)) for f in registers)))


class Firmware:
    """One device: answers PING, READ, WRITE, REG_WRITE, ACTION, REBOOT, FACTORY_RESET, CLEAR."""

    def __init__(
        self,
        id: int,
        registers: Sequence[Register] = MAIN_BOARD_REGISTERS,
        defaults: Mapping[str, int] = MAIN_BOARD_DEFAULTS,
    ) -> None:
        self.registers = Registers(registers, defaults)
        self.registers.set("id", id)
        self.id = id
        self._registered: tuple[int, bytes] | None = None
        self._write_plans: dict[tuple[int, int], _WritePlan] = {}
        level = self.registers.fields["status_return_level"]
        assert level.size == 1 and not level.signed  # read as one byte below
        self._return_level = level.address
        #: How long the device stays deaf after a REBOOT (0: back at once), seconds.
        self.boot_s = 0.0
        self._booted_at = 0.0  # time.monotonic() when the last restart ends; 0: done

    @property
    def booting(self) -> bool:
        """Restarting after a REBOOT: the device neither hears nor answers the bus."""
        if not self._booted_at:  # never restarted, or back since (asked for every packet)
            return False
        if time.monotonic() < self._booted_at:
            return True
        self._booted_at = 0.0
        return False

    @property
    def return_delay_s(self) -> float:
        """How long the device waits before it replies (register 5), seconds."""
        return self.registers.get("return_delay") * RETURN_DELAY_UNIT_S

    def answers(self, instruction: int) -> bool:
        """Whether the status return level (16) lets this instruction be answered."""
        if instruction == _PING:
            return True
        level = self.registers.memory[self._return_level]
        return level >= 2 or (level == 1 and instruction in _READS)

    def hardware_error(self) -> int:
        """Register 47 (the main board has none: always 0)."""
        return 0

    def status(self, code: int, params: bytes = b"") -> Reply:
        """A reply with error ``code`` (0 = none) and the alert bit while a fault is set."""
        return Reply(code | (ALERT_BIT if self.hardware_error() else 0), params)

    def execute(self, instruction: int, params: bytes, *, broadcast: bool = False) -> Reply:
        """Carry out one instruction addressed to this device (or to all, ``broadcast``).

        The reply describes the device after the instruction, except for REBOOT, which a
        servo answers before it restarts.
        """
        with self.registers.lock:
            if instruction == Instruction.REBOOT and not params:
                reply = self.status(0)
                self._reset(range(EEPROM_END, self.registers.size))
                self._booted_at = time.monotonic() + self.boot_s
                return reply
            try:
                code, data = self._execute(instruction, params, broadcast)
            except ProtocolError:  # parameters protocol.py's parsers refuse
                conditional = (Instruction.CLEAR, Instruction.FACTORY_RESET)
                code = StatusError.RESULT_FAIL if instruction in conditional else \
                    StatusError.DATA_LENGTH
                data = b""
            return self.status(code, data)

    def _execute(self, instruction: int, params: bytes, broadcast: bool) -> tuple[int, bytes]:
        if instruction == Instruction.PING:
            return 0, bytes(self.registers.memory[0:3])
        if instruction == Instruction.READ:
            return self._read(*parse_read_params(params))
        if instruction == Instruction.WRITE:
            return self.write(*parse_write_params(params)), b""
        if instruction == Instruction.REG_WRITE:
            return self._reg_write(*parse_write_params(params)), b""
        if instruction == Instruction.ACTION and not params:
            return self._action(), b""
        if instruction in (Instruction.ACTION, Instruction.REBOOT):
            raise ProtocolError("ACTION and REBOOT take no parameters")
        if instruction == Instruction.FACTORY_RESET:
            return self._factory_reset(params, broadcast), b""
        if instruction == Instruction.CLEAR:
            return self._clear(params), b""
        return StatusError.INSTRUCTION, b""

    def read(self, address: int, length: int) -> Reply:
        """READ, and one device's part of SYNC_READ and BULK_READ (see the module docstring:
        a block must start and end on a register; the undefined bytes inside it read 0)."""
        with self.registers.lock:
            code, data = self._read(address, length)
            return Reply(code | (ALERT_BIT if self.hardware_error() else 0), data)

    def _read(self, address: int, length: int) -> tuple[int, bytes]:
        regs = self.registers
        end = address + length
        if end > regs.size or regs.owner[address] is None or regs.owner[end - 1] is None:
            return StatusError.ACCESS, b""
        return 0, bytes(regs.memory[address:end])

    def write(self, address: int, data: bytes) -> int:
        """WRITE, and one device's part of SYNC_WRITE and BULK_WRITE: the error code, 0 if done."""
        with self.registers.lock:
            plan = self._write_plans.get((address, len(data)))
            if plan is None:  # _check_write's, inlined: SYNC_WRITE calls this every frame
                code = self._check_write(address, data)
            else:
                access, eeprom, partial, check_values = plan
                code = access or (StatusError.ACCESS if eeprom and self._torque_enabled()
                                  else partial) or check_values(self.registers.memory, data)
            if not code:
                self._apply(address, data)
            return code

    def _check_write(self, address: int, data: bytes) -> int:
        plan = self._write_plans.get((address, len(data)))
        if plan is None:
            plan = self._write_plans[address, len(data)] = _plan_write(self.registers, address,
                                                                       len(data))
        access, eeprom, partial, check_values = plan
        if access:
            return access
        if eeprom and self._torque_enabled():
            return StatusError.ACCESS  # the EEPROM is locked while torque is on
        if partial:
            return partial
        return check_values(self.registers.memory, data)

    def _torque_enabled(self) -> bool:
        """Whether torque is on (the main board has no torque: never)."""
        return False

    def _apply(self, address: int, data: bytes) -> None:
        self.registers.memory[address : address + len(data)] = data

    def _reg_write(self, address: int, data: bytes) -> int:
        code = self._check_write(address, data)
        if not code:
            self._registered = (address, bytes(data))
            self._set_registered(True)
        return code

    def _set_registered(self, flag: bool) -> None:
        """Actuators show a pending REG_WRITE in register 44; the main board has no such flag."""

    def _action(self) -> int:
        if self._registered is None:
            return StatusError.INSTRUCTION  # the e-manual: "Action without Reg Write"
        address, data = self._registered
        self._registered = None
        self._set_registered(False)
        self._apply(address, data)
        return 0

    def _reset(self, addresses: range) -> None:
        """Writable registers in ``addresses`` to their defaults; a pending REG_WRITE dropped."""
        for f in self.registers.fields.values():
            if f.access == "rw" and f.address in addresses:
                self.registers.set(f.name, self.registers.defaults.get(f.name, 0))
        self._registered = None
        self._set_registered(False)

    def _factory_reset(self, params: bytes, broadcast: bool) -> int:
        mode = parse_factory_reset_params(params)
        if not (broadcast and mode == 0xFF):  # e-manual: never a broadcast full reset
            self._reset(range(self.registers.size))
        return 0

    def _clear(self, params: bytes) -> int:
        option = parse_clear_params(params)
        if option == CLEAR_MULTI_TURN:
            return 0
        if option != CLEAR_ERRORS or self._fault_persists():
            return StatusError.RESULT_FAIL
        self._clear_errors()
        return 0

    def _fault_persists(self) -> bool:
        """Whether a set hardware-error bit's cause is still there (main board: no faults)."""
        return False

    def _clear_errors(self) -> None:
        """Nothing to clear on the main board."""


class ActuatorFirmware(Firmware):
    """A servo: goal registers drive its plant, present registers and protection follow it."""

    def __init__(self, id: int, initial: ServoReading) -> None:
        """``initial``: what the plant reports before the first tick; the goal is set to it."""
        super().__init__(id, ACTUATOR_REGISTERS, ACTUATOR_DEFAULTS)
        self.goal_writes = 0
        self._overload = 0.0
        fields = self.registers.fields
        self._goal = fields["goal_position"].address
        self._error = fields["hardware_error"].address
        self._torque = fields["torque_enable"].address
        self._command_values: tuple[int, ...] | None = None
        self._command = ServoCommand(0, 0, False, 0, 0)
        self._settled_reading: ServoReading | None = None
        self._settled_memory = b""
        self.update(initial, 0.0)
        self.registers.set("goal_position", initial.position_ticks)

    def hardware_error(self) -> int:
        """Register 47: the fault bits (0 = none)."""
        return self.registers.memory[self._error]

    @property
    def busy(self) -> bool:
        """Moving, or counting toward an overload: the clock should tick it often."""
        return bool(self.registers.memory[_A.moving]) or self._overload > 0

    def _apply(self, address: int, data: bytes) -> None:
        mem = self.registers.memory
        end = address + len(data)
        mem[address:end] = data
        if address <= self._goal < end:
            self.goal_writes += 1
            mem[self._torque] = 1
        if address <= self._error < end:  # the host wrote 0 to it: a clean slate
            self._overload = 0.0
        if mem[self._error]:  # a fault keeps torque off
            mem[self._torque] = 0

    def _set_registered(self, flag: bool) -> None:
        self.registers.set("registered", int(flag))

    def _reset(self, addresses: range) -> None:
        """Also forget faults and hold where the servo is, so a reset never makes it jump."""
        super()._reset(addresses)
        self._clear_errors()
        self.registers.set("goal_position", self.registers.get("present_position"))

    def _clear_errors(self) -> None:
        self.registers.set("hardware_error", 0)
        self.registers.set("overload_value", 0)
        self._overload = 0.0

    def _torque_enabled(self) -> bool:
        return bool(self.registers.memory[self._torque])

    def _fault_persists(self) -> bool:
        """The rule the driver's recovery policy applies, with no temperature margin."""
        regs = self.registers
        reading = Protection(*(regs.get(f.name) for f in dataclass_fields(Protection)))
        return fault_persists(regs.get("hardware_error"), reading, temperature_margin_c=0)

    def raise_alert(self, bits: int) -> None:
        """A hardware fault, as if the servo had detected it: alert on, torque off.

        ``bits`` are register 47 bits (1..255, see :class:`rh8d.errors.HardwareFault`).
        """
        if not 1 <= bits <= 0xFF:
            raise ValueError(f"hardware fault bits must be 1..255 (register 47), got {bits}")
        with self.registers.lock:
            regs = self.registers
            regs.set("hardware_error", regs.get("hardware_error") | bits)
            regs.set("torque_enable", 0)

    def command(self) -> ServoCommand:
        """The goal registers for the plant (the same object while they do not change)."""
        with self.registers.lock:
            values = _COMMAND.unpack_from(self.registers.memory)
            if values != self._command_values:  # the registers changed: a new command
                self._command_values = values
                torque, goal, speed, torque_limit, current_limit = values
                self._command = ServoCommand(goal, speed, bool(torque), torque_limit,
                                             current_limit)
            return self._command

    def update(self, reading: ServoReading, dt: float) -> None:
        """Store the plant's readings after ``dt`` seconds and apply the protection rules.

        This runs every clock tick for every servo, so it packs bytes directly at addresses
        taken from the register table once (checked against it at import), and it does
        nothing when it would change nothing: the same reading into the same registers with
        no overload pending (the update is a fixed point then, whatever ``dt``).
        """
        with self.registers.lock:
            mem = self.registers.memory
            if reading == self._settled_reading and mem == self._settled_memory:
                return
            # Clamped into what each register holds (comparisons, not min/max: a call each).
            position, speed, current, temperature = reading
            if not -_INT16 <= speed < _INT16:
                speed = -_INT16 if speed < 0 else _INT16 - 1
            if not -_INT16 <= current < _INT16:
                current = -_INT16 if current < 0 else _INT16 - 1
            if not 0 <= position <= 0xFFFF:
                position = 0 if position < 0 else 0xFFFF
            a = _A
            _POSITION_SPEED.pack_into(mem, a.present_position, position, speed)
            _S16.pack_into(mem, a.present_current, current)
            mem[a.present_temperature] = temperature if 0 <= temperature <= 255 else \
                (0 if temperature < 0 else 255)
            mem[a.moving] = speed != 0
            (temperature_limit, min_voltage, max_voltage, shutdown, torque_enabled, torque_limit,
             voltage, overload_threshold, current_limit) = _PROTECTION.unpack_from(mem)
            cap = current_limit * torque_limit / TORQUE_LIMIT_FULL
            saturated = torque_enabled and abs(current) >= _SATURATED * cap
            rate = _OVERLOAD_RISE_PER_S if saturated else -_OVERLOAD_FALL_PER_S
            overload = self._overload + rate * dt  # min(max(x, 0.0), 255.0), NaN and -0.0 kept
            if overload < 0.0:
                overload = 0.0
            if overload > 255.0:
                overload = 255.0
            self._overload = overload
            mem[a.overload_value] = int(overload)
            faults = 0
            if overload >= overload_threshold:
                faults |= HardwareFault.OVERLOAD
            if temperature >= temperature_limit:
                faults |= HardwareFault.OVERHEATING
            if not min_voltage <= voltage <= max_voltage:
                faults |= HardwareFault.INPUT_VOLTAGE
            faults &= shutdown
            if faults:
                self.raise_alert(faults)
            settled = self._overload == 0.0 and not saturated
            self._settled_reading = reading if settled else None
            self._settled_memory = bytes(mem) if settled else b""


class _Addresses:
    """Addresses of the registers :meth:`ActuatorFirmware.update` writes every tick."""

    def __init__(self, registers: Sequence[Register]) -> None:
        fields = {r.name: r for r in registers}
        for name in ("present_position", "present_current", "present_temperature", "moving",
                     "overload_value"):
            setattr(self, name, fields[name].address)
        # The packed layouts below rely on these neighbours and sizes.
        assert fields["present_speed"].address == fields["present_position"].end
        assert fields["present_current"].size == 2
        assert fields["torque_enable"].size == fields["hardware_error"].size == 1

    present_position: int
    present_current: int
    present_temperature: int
    moving: int
    overload_value: int


_A = _Addresses(ACTUATOR_REGISTERS)
_PING = int(Instruction.PING)
_READS = frozenset(map(int, (Instruction.READ, Instruction.SYNC_READ, Instruction.BULK_READ)))
_S16 = struct.Struct("<h")
_POSITION_SPEED = struct.Struct("<Hh")


def _gather(registers: Sequence[Register], names: Sequence[str]) -> struct.Struct:
    """One struct that unpacks the registers ``names``, given in address order, from the start
    of a control table's memory."""
    fields = {r.name: r for r in registers}
    layout, at = "<", 0
    for name in names:
        register = fields[name]
        assert register.address >= at, "names must be in address order, without overlaps"
        layout += f"{register.address - at}x{_code(register)}"
        at = register.end
    return struct.Struct(layout)


#: The registers :meth:`ActuatorFirmware.update`'s protection rules read, in one unpack.
_PROTECTION = _gather(ACTUATOR_REGISTERS, (
    "temperature_limit", "min_voltage_limit", "max_voltage_limit", "shutdown", "torque_enable",
    "torque_limit", "present_voltage", "overload_threshold", "current_limit"))
#: What :meth:`ActuatorFirmware.command` hands the plant, in one unpack.
_COMMAND = _gather(ACTUATOR_REGISTERS, ("torque_enable", "goal_position", "goal_speed",
                                        "torque_limit", "current_limit"))
