# Tests of the virtual servo bus: encoded packets on a real pty, replies checked byte for byte.
from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator

import pytest
import serial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handsim import Faults, VirtualHand
from handsim import hand as virtual_hand
from rh8d import protocol as p
from rh8d.control_table import ACTUATOR_MODEL_NUMBER, MAIN_BOARD_MODEL_NUMBER
from rh8d.emulator import servo_bus
from rh8d.emulator.firmware import ACTUATOR_DEFAULTS, LIMITED_BY, ActuatorFirmware, Firmware
from rh8d.emulator.plant import (
    NO_LOAD_SPEED_TICKS_S,
    KinematicPlant,
    ServoCommand,
    ServoReading,
    ThermalModel,
)
from rh8d.errors import HardwareFault
from rh8d.protocol import BROADCAST_ID, Decoder, StatusError, StatusPacket
from seriallink.pty import PtyEndpoint
from tests.sim_process import sim_process
from tests.virtual_fixtures import quiet_hand  # noqa: F401 (the fixture `hand`)

ACTUATOR_IDS = list(range(31, 39))
ALERT = p.ALERT_BIT
PING_PARAMS = ACTUATOR_MODEL_NUMBER.to_bytes(2, "little") + b"\x01"
QUIET_S = 0.03  # no reply within this long means none is coming (unpaced replies take < 1 ms)


class Link:
    """The host end: pyserial on the hand's control port."""

    def __init__(self, port: str) -> None:
        self.serial = serial.Serial(port, 1_000_000, timeout=0.5)

    def send(self, packet: bytes) -> None:
        self.serial.reset_input_buffer()
        self.serial.write(packet)

    def raw(self, size: int) -> bytes:
        return bytes(self.serial.read(size))

    def quiet(self) -> bool:
        """Nothing more arrives."""
        time.sleep(QUIET_S)
        return bool(self.serial.in_waiting == 0)

    def exchange(self, packet: bytes, *expected: bytes) -> None:
        """Send ``packet``; the replies are exactly ``expected``, then silence."""
        self.send(packet)
        want = b"".join(expected)
        assert self.raw(len(want)) == want
        assert self.quiet()

    def status(self, packet: bytes) -> StatusPacket:
        """Send ``packet`` and decode its one reply."""
        self.send(packet)
        decoder = Decoder()
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            for event in decoder.feed(self.serial.read(self.serial.in_waiting or 1)):
                assert isinstance(event, StatusPacket), event
                return event
        raise AssertionError("no reply")

    def read(self, id: int, address: int, size: int, *, signed: bool = False) -> int:
        reply = self.status(p.encode_read(id, address, size))
        assert reply.error & 0x7F == 0, reply
        return int.from_bytes(reply.params, "little", signed=signed)


@pytest.fixture
def link(hand: VirtualHand) -> Iterator[Link]:
    port = Link(hand.control_port)
    yield port
    port.serial.close()


def ok(id: int, params: bytes = b"") -> bytes:
    return p.encode_status(id, 0, params)


def err(id: int, code: int) -> bytes:
    return p.encode_status(id, code)


def u16(value: int) -> bytes:
    return value.to_bytes(2, "little", signed=value < 0)


# Instructions and their replies.


def test_ping_answers_model_number_and_firmware(hand: VirtualHand, link: Link) -> None:
    link.exchange(p.encode_ping(30), ok(30, u16(MAIN_BOARD_MODEL_NUMBER) + b"\x01"))
    for id in ACTUATOR_IDS:
        link.exchange(p.encode_ping(id), ok(id, PING_PARAMS))
    link.exchange(p.encode_ping(39))  # nobody there: silence


def test_broadcast_ping_answers_every_device_in_id_order(link: Link) -> None:
    link.exchange(
        p.encode_ping(BROADCAST_ID),
        ok(30, u16(MAIN_BOARD_MODEL_NUMBER) + b"\x01"),
        *(ok(id, PING_PARAMS) for id in ACTUATOR_IDS),
    )


def test_read_returns_the_register_bytes(hand: VirtualHand, link: Link) -> None:
    memory = bytes(hand.servo(36).registers.memory)
    link.exchange(p.encode_read(36, 30, 40), ok(36, memory[30:70]))
    hand.servo(30).registers.write(94, 2, 1234)  # the palm IR sensor sees something
    link.exchange(p.encode_read(30, 94, 2), ok(30, u16(1234)))


def test_write_stores_and_a_goal_write_switches_torque_on(hand: VirtualHand, link: Link) -> None:
    regs = hand.servo(35).registers
    assert regs.read(24, 1) == 0
    link.exchange(p.encode_write(35, 30, u16(2000) + u16(300)), ok(35))
    assert (regs.read(30, 2), regs.read(32, 2), regs.read(24, 1)) == (2000, 300, 1)
    link.exchange(p.encode_write(35, 26, bytes([1, 2, 3])), ok(35))  # D, I, P together
    assert bytes(regs.memory[26:29]) == bytes([1, 2, 3])


# Each status error code: tests/test_emulator_conformance.py.


def test_a_broadcast_with_a_bad_crc_gets_no_reply(link: Link) -> None:
    packet = bytearray(p.encode_write(BROADCAST_ID, 30, u16(10)))
    packet[-2] ^= 0x40
    link.exchange(bytes(packet))  # a broadcast is never answered, not even with an error


def test_garbage_is_skipped_and_the_next_packet_answered(hand: VirtualHand, link: Link) -> None:
    link.exchange(b"\x00\xff\xff\x13\xff\xff\xfd\x00" + p.encode_ping(31),
                  ok(31, PING_PARAMS))
    assert hand.bus_stats.rejected
    assert hand.bus_stats.internal_errors == 0


def test_broadcast_read_and_write_get_no_reply(hand: VirtualHand, link: Link) -> None:
    link.exchange(p.encode_read(BROADCAST_ID, 36, 2))
    link.exchange(p.encode_write(BROADCAST_ID, 34, u16(500)))
    assert all(hand.servo(id).registers.read(34, 2) == 500 for id in ACTUATOR_IDS)


def test_reg_write_waits_for_action(hand: VirtualHand, link: Link) -> None:
    regs = hand.servo(37).registers
    link.exchange(p.encode_reg_write(37, 30, u16(1500)), ok(37))
    assert regs.read(30, 2) != 1500 and regs.read(44, 1) == 1
    link.exchange(p.encode_reg_write(37, 36, u16(1)), err(37, StatusError.ACCESS))
    link.exchange(p.encode_action(BROADCAST_ID))
    assert regs.read(30, 2) == 1500 and regs.read(44, 1) == 0
    link.exchange(p.encode_action(37), err(37, StatusError.INSTRUCTION))  # nothing pending
    assert regs.read(30, 2) == 1500


def test_reboot_keeps_eeprom_and_resets_ram(hand: VirtualHand, link: Link) -> None:
    # As ROBOTIS firmware: after a reboot torque is off, the fault gone, RAM at its defaults.
    regs = hand.servo(32).registers
    link.exchange(p.encode_write(32, 5, b"\x00"), ok(32))  # return delay (EEPROM)
    link.exchange(p.encode_write(32, 34, u16(10)), ok(32))  # torque limit (RAM)
    link.exchange(p.encode_write(32, 71, u16(300)), ok(32))  # current limit (RAM)
    link.exchange(p.encode_write(32, 30, u16(3000)), ok(32))  # torque on, goal far away
    regs.write(67, 1, 150)  # an overload count
    hand.raise_alert(32, HardwareFault.OVERLOAD)
    link.exchange(p.encode_reboot(32), err(32, ALERT))  # the reply still reports the fault
    assert regs.read(5, 1) == 0
    assert (regs.read(24, 1), regs.read(47, 1), regs.read(67, 1)) == (0, 0, 0)
    assert (regs.read(34, 2), regs.read(71, 2)) == (1023, ACTUATOR_DEFAULTS["current_limit"])
    assert regs.read(30, 2) == regs.read(36, 2)  # holds where it is, never jumps
    link.exchange(p.encode_ping(32), ok(32, PING_PARAMS))  # no alert bit any more


def test_factory_reset_restores_every_default(hand: VirtualHand, link: Link) -> None:
    regs = hand.servo(34).registers
    link.exchange(p.encode_write(34, 5, b"\x09"), ok(34))
    link.exchange(p.encode_factory_reset(BROADCAST_ID, 0xFF))  # refused by broadcast
    assert regs.read(5, 1) == 9
    link.exchange(p.encode_factory_reset(34, 0xFF), ok(34))
    assert regs.read(5, 1) == ACTUATOR_DEFAULTS["return_delay"]
    assert regs.read(3, 1) == 34


def test_clear_errors_option_clears_the_hardware_error(hand: VirtualHand, link: Link) -> None:
    hand.raise_alert(31, HardwareFault.OVERHEATING)  # at 30 C, its limit 80 C: cooled down
    link.exchange(p.encode_clear(31, 0x01), err(31, ALERT))  # multi-turn: nothing to clear
    link.exchange(p.encode_clear(31, 0x02), ok(31))
    assert hand.servo(31).registers.read(47, 1) == 0


@pytest.mark.parametrize(("fault", "register", "cause", "gone"), [
    (HardwareFault.OVERHEATING, 11, 30, 31),  # temperature limit: at 30 C the servo is hot
    (HardwareFault.INPUT_VOLTAGE, 42, 50, 120),  # 5.0 V, below the 6.0 V minimum
    (HardwareFault.INPUT_VOLTAGE, 42, 170, 160),  # 17.0 V, above the 16.0 V maximum
])
def test_clear_is_refused_while_the_faults_cause_persists(
    hand: VirtualHand, link: Link, fault: int, register: int, cause: int, gone: int
) -> None:
    regs = hand.servo(31).registers
    regs.write(register, 1, cause)
    hand.raise_alert(31, fault)
    link.exchange(p.encode_clear(31, 0x02), err(31, ALERT | StatusError.RESULT_FAIL))
    assert regs.read(47, 1) == fault
    regs.write(register, 1, gone)
    link.exchange(p.encode_clear(31, 0x02), ok(31))
    assert regs.read(47, 1) == 0


def test_a_supply_outside_the_voltage_limits_shuts_down_when_enabled(
    hand: VirtualHand, link: Link
) -> None:
    link.exchange(p.encode_write(33, 18, bytes([HardwareFault.INPUT_VOLTAGE])), ok(33))
    link.exchange(p.encode_write(33, 30, u16(2000)), ok(33))  # torque on
    hand.servo(33).registers.write(42, 1, 200)  # 20.0 V
    hand.advance(0.01)
    assert link.status(p.encode_read(33, 47, 1)).params == bytes([HardwareFault.INPUT_VOLTAGE])
    assert hand.servo(33).registers.read(24, 1) == 0
    hand.servo(34).registers.write(42, 1, 200)  # not in 34's shutdown (default 36): no fault
    hand.advance(0.01)
    assert hand.servo(34).registers.read(47, 1) == 0


def test_sync_read_replies_in_the_order_requested(hand: VirtualHand, link: Link) -> None:
    order = [38, 31, 35, 33]
    mem = {id: bytes(hand.servo(id).registers.memory) for id in order}
    link.exchange(p.encode_sync_read(order, 36, 4), *(ok(id, mem[id][36:40]) for id in order))
    link.exchange(p.encode_sync_read([31, 39, 32], 60, 40),  # 39 absent; access error reported
                  err(31, StatusError.ACCESS), err(32, StatusError.ACCESS))


def test_bulk_read_reads_a_block_per_device(hand: VirtualHand, link: Link) -> None:
    hand.servo(30).registers.write(98, 4, 0x0102_0304)
    mem36 = bytes(hand.servo(36).registers.memory)
    link.exchange(p.encode_bulk_read([(36, 30, 40), (30, 98, 4)]),
                  ok(36, mem36[30:70]), ok(30, bytes([4, 3, 2, 1])))


def test_sync_and_bulk_write_apply_silently_and_count_goal_writes(
    hand: VirtualHand, link: Link
) -> None:
    before = hand.goal_writes
    data = {id: u16(100 * id) + u16(50) for id in ACTUATOR_IDS}
    link.exchange(p.encode_sync_write(30, 4, data))
    assert [hand.servo(id).registers.read(30, 2) for id in ACTUATOR_IDS] == [
        100 * id for id in ACTUATOR_IDS
    ]
    assert hand.goal_writes == before + 1  # one packet, one count
    link.exchange(p.encode_bulk_write([(31, 34, u16(700)), (32, 30, u16(9))]))
    assert hand.servo(31).registers.read(34, 2) == 700
    assert hand.servo(32).registers.read(30, 2) == 9
    assert hand.goal_writes == before + 2
    link.exchange(p.encode_sync_write(34, 2, {31: u16(600)}))  # no goal: no count
    assert hand.goal_writes == before + 2


def test_wait_goal_write_wakes_on_the_next_goal_packet(hand: VirtualHand, link: Link) -> None:
    count = hand.goal_writes
    assert hand.wait_goal_write(count, timeout=0.02) == count  # timeout: the old count
    woke: list[int] = []
    waiter = threading.Thread(target=lambda: woke.append(hand.wait_goal_write(count, 2.0)))
    waiter.start()
    time.sleep(0.02)
    link.send(p.encode_sync_write(30, 2, {id: u16(2048) for id in ACTUATOR_IDS}))
    waiter.join(timeout=2.0)
    assert woke == [count + 1]
    assert all(hand.servo(id).registers.read(30, 2) == 2048 for id in ACTUATOR_IDS)


@pytest.mark.parametrize("timeout", [math.nan, -1.0])
def test_wait_goal_write_refuses_a_timeout_that_is_no_time(hand: VirtualHand,
                                                           timeout: float) -> None:
    with pytest.raises(ValueError, match="timeout"):
        hand.wait_goal_write(hand.goal_writes, timeout)


def test_status_return_level_limits_the_replies(hand: VirtualHand, link: Link) -> None:
    link.exchange(p.encode_write(36, 16, b"\x01"))  # reads only, from this very write on
    link.exchange(p.encode_write(36, 34, u16(10)))
    link.exchange(p.encode_read(36, 34, 2), ok(36, u16(10)))
    link.exchange(p.encode_write(36, 16, b"\x00"))
    link.exchange(p.encode_read(36, 34, 2))
    link.exchange(p.encode_ping(36), ok(36, PING_PARAMS))


# Motion, load and protection.


def test_servo_runs_to_its_goal_at_the_no_load_speed(hand: VirtualHand, link: Link) -> None:
    start = link.read(36, 36, 2)
    assert start == 0  # index finger open
    link.exchange(p.encode_write(36, 30, u16(4000)), ok(36))
    hand.advance(0.1)
    assert link.read(36, 36, 2) == round(NO_LOAD_SPEED_TICKS_S * 0.1)
    assert link.read(36, 46, 1) == 1
    assert link.read(36, 38, 2, signed=True) > 700  # ~797 units of 0.114 rpm
    for _ in range(10):
        hand.advance(0.1)
    assert link.read(36, 36, 2) == 4000
    assert (link.read(36, 46, 1), link.read(36, 38, 2)) == (0, 0)


@pytest.mark.parametrize("dt", [math.nan, -0.01, math.inf])
def test_advance_refuses_a_time_step_that_is_no_time(hand: VirtualHand, dt: float) -> None:
    before = bytes(hand.servo(36).registers.memory)
    with pytest.raises(ValueError, match="dt"):
        hand.advance(dt)
    assert bytes(hand.servo(36).registers.memory) == before


def test_goal_speed_limits_the_speed(hand: VirtualHand, link: Link) -> None:
    link.exchange(p.encode_write(37, 30, u16(3000) + u16(100)), ok(37))
    hand.advance(1.0)
    assert link.read(37, 36, 2) == round(100 * 0.114 * 4096 / 60)


def test_holding_against_an_obstacle_trips_overload(hand: VirtualHand, link: Link) -> None:
    plant = hand.plant
    assert isinstance(plant, KinematicPlant)
    plant.set_obstacle(5, 1000)  # actuator 36 hits something at 1000 ticks
    link.exchange(p.encode_write(36, 30, u16(4000)), ok(36))
    for _ in range(100):
        hand.advance(0.01)
    assert link.read(36, 36, 2) == 1000
    assert link.read(36, 68, 2, signed=True) == ACTUATOR_DEFAULTS["current_limit"]
    assert link.read(36, 47, 1) == 0  # one second of saturation is not yet an overload
    for _ in range(150):
        hand.advance(0.01)
    link.exchange(p.encode_ping(36), p.encode_status(36, ALERT, PING_PARAMS))
    reply = link.status(p.encode_read(36, 47, 1))
    assert reply.error == ALERT and reply.params == bytes([HardwareFault.OVERLOAD])
    assert link.status(p.encode_read(36, 24, 1)).params == b"\x00"  # torque off
    link.exchange(p.encode_write(36, 30, u16(3000)), err(36, ALERT))  # stored; torque stays off
    hand.advance(0.01)
    assert link.status(p.encode_read(36, 24, 1)).params == b"\x00"
    assert link.read(36, 68, 2) == 0
    link.exchange(p.encode_write(36, 47, b"\x00"), ok(36))  # cleared: no alert any more
    link.exchange(p.encode_write(36, 24, b"\x01"), ok(36))
    assert link.read(36, 24, 1) == 1


def test_a_hot_servo_shuts_down_when_overheat_is_enabled(hand: VirtualHand, link: Link) -> None:
    plant = hand.plant
    assert isinstance(plant, KinematicPlant)
    plant.set_obstacle(6, 500)
    link.exchange(p.encode_write(37, 18, bytes([HardwareFault.OVERHEATING])), ok(37))
    link.exchange(p.encode_write(37, 11, bytes([50])), ok(37))  # temperature limit 50 C
    link.exchange(p.encode_write(37, 30, u16(4000)), ok(37))
    for _ in range(300):
        hand.advance(1.0)
        if hand.servo(37).registers.read(47, 1):
            break
    assert link.status(p.encode_read(37, 47, 1)).params == bytes([HardwareFault.OVERHEATING])
    assert link.status(p.encode_read(37, 43, 1)).params[0] >= 50
    assert hand.servo(37).registers.read(24, 1) == 0


def test_raise_alert_sets_the_bit_in_every_status(hand: VirtualHand, link: Link) -> None:
    hand.raise_alert(38, HardwareFault.INPUT_VOLTAGE)
    link.exchange(p.encode_read(38, 47, 1), p.encode_status(38, ALERT, b"\x01"))
    link.exchange(p.encode_sync_read([37, 38], 47, 1), ok(37, b"\x00"),
                  p.encode_status(38, ALERT, b"\x01"))
    with pytest.raises(ValueError, match="main board"):
        hand.raise_alert(30, 1)


def test_internal_clock_moves_the_servos_in_real_time() -> None:
    with VirtualHand(paced=False, sensors=False) as hand:
        link = Link(hand.control_port)
        link.exchange(p.encode_write(36, 30, u16(2000)), ok(36))
        time.sleep(0.1)
        moved = link.read(36, 36, 2)
        assert 0 < moved < 2000
        time.sleep(0.4)
        assert link.read(36, 36, 2) == 2000
        link.serial.close()


# Faults.


def test_unplug_closes_the_port_and_replug_serves_a_new_one(hand: VirtualHand) -> None:
    link = Link(hand.control_port)
    hand.servo(36).registers.write(34, 2, 700)
    hand.unplug()
    with pytest.raises(serial.SerialException):  # what a pulled USB cable does to the host
        link.serial.write(p.encode_ping(36))
        link.serial.read(1)
    link.serial.close()
    with PtyEndpoint() as other:  # another device takes the freed pty number meanwhile
        port = hand.replug()
        assert port == hand.control_port != other.path
        link = Link(port)
        assert link.read(36, 34, 2) == 700  # the servos kept their registers
        link.serial.close()


def test_silent_servo_neither_answers_nor_acts(hand: VirtualHand, link: Link) -> None:
    hand.set_faults(Faults(silent_ids=frozenset({33})))
    link.exchange(p.encode_write(33, 34, u16(5)))
    assert hand.servo(33).registers.read(34, 2) != 5
    mem = {id: bytes(hand.servo(id).registers.memory) for id in (32, 34)}
    link.exchange(p.encode_sync_read([32, 33, 34], 36, 2),
                  ok(32, mem[32][36:38]), ok(34, mem[34][36:38]))


def test_reply_corruption_is_reported_by_the_decoder(hand: VirtualHand, link: Link) -> None:
    hand.set_faults(Faults(bit_flip_rate=1.0))
    link.send(p.encode_read(36, 30, 40))
    events = Decoder().feed(link.raw(51))
    assert events and not any(isinstance(e, StatusPacket) for e in events)
    hand.set_faults(Faults(drop_rate=0.5, seed=3))
    link.send(p.encode_read(36, 30, 40))
    time.sleep(QUIET_S)
    assert 0 < link.serial.in_waiting < 51


def test_reply_delay_delays_the_reply(hand: VirtualHand, link: Link) -> None:
    hand.set_faults(Faults(reply_delay_s=0.05))
    start = time.perf_counter()
    link.status(p.encode_ping(31))
    assert time.perf_counter() - start >= 0.05


def test_faults_refuse_impossible_settings() -> None:
    with pytest.raises(ValueError, match="bit_flip_rate"):
        Faults(bit_flip_rate=1.5)
    with pytest.raises(ValueError, match="reply_delay_s"):
        Faults(reply_delay_s=-1.0)
    with pytest.raises(ValueError, match="drop_rate"):
        Faults(drop_rate=math.nan)


@pytest.mark.parametrize("baudrate", [0, -9600, math.nan])
def test_a_bus_speed_that_is_no_speed_is_refused(baudrate: float) -> None:
    with pytest.raises(ValueError, match="baudrate"):
        VirtualHand(paced=True, sensors=False, baudrate=baudrate)  # type: ignore[arg-type]


@pytest.mark.parametrize(("argv", "words"), [
    (["--baudrate", "0"], "not a Dynamixel baud rate"),
    (["--baudrate", "fast"], "whole number"),
    (["--baudrate", "12345"], "not a Dynamixel baud rate (9600, 57600"),
    (["--silent", "999"], "999 is not a device id (0..252)"),
    (["--silent", "33", "45"], "the right hand has no device 45; its ids are 30-38"),
    (["--side", "left", "--silent", "33"], "the left hand has no device 33; its ids are 40-48"),
    (["--silent", "x"], "whole number"),
    (["--bit-flip-rate", "1.5"], "between 0 and 1"),
    (["--drop-rate", "-0.1"], "between 0 and 1"),
    (["--late-rate", "often"], "expected a number"),
    (["--duplicate-rate", "nan"], "finite"),
    (["--reply-delay", "-1"], ">= 0"),
    (["--late-delay", "inf"], "finite"),
    (["--seed", "1.5"], "whole number"),
    (["--alert", "39:32"], "39 is no actuator of the right hand; its actuators are 31-38"),
    (["--alert", "30:1"], "30 is the main board, which has no hardware-error register"),
    (["--side", "left", "--alert", "36:32"], "its actuators are 41-48"),
    (["--alert", "999:1"], "999 is not a device id"),
    (["--alert", "36:0"], "1..255"),
    (["--alert", "36:256"], "1..255"),
    (["--alert", "36"], "ID:BITS"),
])
def test_the_sim_refuses_a_bad_argument_in_one_line_with_exit_2(
    argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit:
        virtual_hand.main(["--no-sensors", *argv])
    assert exit.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    flag = next(a for a in reversed(argv) if a.startswith("--"))
    assert f"argument {flag}" in err and words in err, err


def test_paced_replies_take_at_least_the_wire_time() -> None:
    with VirtualHand(paced=True, sensors=False, external_clock=True) as hand:
        link = Link(hand.control_port)
        request = p.encode_sync_read(ACTUATOR_IDS, 30, 40)
        wire_s = (len(request) + 8 * 51) * 10e-6  # 10 bits a byte at 1 Mbps
        took = []
        for _ in range(5):
            start = time.perf_counter()
            link.send(request)
            assert len(link.raw(8 * 51)) == 8 * 51
            took.append(time.perf_counter() - start)
        assert min(took) >= 0.95 * wire_s
        link.serial.close()


def test_no_paced_reply_arrives_before_the_wire_could_carry_it() -> None:
    # A lower bound per reply, from before the request was written: the request's wire time,
    # then for each reply so far its return delay (4 us) and 10 us a byte. Exact (no margin)
    # and robust on a loaded machine, which only makes replies later; it fails if pacing is
    # off or if any reply goes out before its own deadline (all at the first one's, say).
    with VirtualHand(paced=True, sensors=False, external_clock=True) as hand:
        link = Link(hand.control_port)
        request = p.encode_sync_read(ACTUATOR_IDS, 30, 40)
        size = 11 + 40
        for _ in range(20):
            start = time.perf_counter()
            link.send(request)
            got, arrived = 0, []  # when each reply was all in, as seen here (never early)
            while got < 8 * size:
                got += len(link.raw(link.serial.in_waiting or 1))
                now = time.perf_counter()
                arrived += [now] * (min(got // size, 8) - len(arrived))
            earliest = [start + (len(request) + k * size) * 10e-6 + k * 4e-6 for k in range(1, 9)]
            assert all(a >= bound for a, bound in zip(arrived, earliest, strict=True))
        link.serial.close()


def test_sleep_until_never_returns_before_its_deadline() -> None:
    for wait_s in (0.0, 5e-6, 30e-6, 200e-6, 600e-6, 3e-3):
        deadline = time.perf_counter() + wait_s
        servo_bus.sleep_until(deadline)
        assert time.perf_counter() >= deadline


def test_paced_replies_wait_for_each_servos_return_delay() -> None:
    with VirtualHand(paced=True, sensors=False, external_clock=True) as hand:
        link = Link(hand.control_port)
        request = p.encode_sync_read(ACTUATOR_IDS, 36, 2)

        def fastest(delay: bytes) -> float:
            link.exchange(p.encode_sync_write(5, 1, {id: delay for id in ACTUATOR_IDS}))
            took = []
            for _ in range(3):
                start = time.perf_counter()
                link.send(request)
                assert len(link.raw(8 * 13)) == 8 * 13
                took.append(time.perf_counter() - start)
            return min(took)

        # The two delays take turns, so a change in the machine's load falls on both alike.
        quick, slow = [], []
        for _ in range(5):
            quick.append(fastest(b"\x02"))  # the default: 4 us before each reply
            slow.append(fastest(b"\xfa"))  # 500 us before each reply
        assert min(slow) >= min(quick) + 8 * (250 - 2) * 2e-6 * 0.9
        link.serial.close()


def test_the_sim_process_starts_with_the_alerts_asked_for() -> None:
    with sim_process("--no-pacing", "--no-sensors", "--alert", "36:32") as port:
        link = Link(port)
        assert link.status(p.encode_ping(36)).error == ALERT
        assert link.status(p.encode_ping(35)).error == 0
        assert link.read(36, 47, 1) == HardwareFault.OVERLOAD
        link.serial.close()


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(garbage=st.binary(max_size=200))
def test_the_bus_survives_any_garbage(hand: VirtualHand, link: Link, garbage: bytes) -> None:
    link.send(garbage)
    # A resync point: a full frame of padding flushes any half packet the garbage announced.
    link.send(b"\x00" * 1100)
    time.sleep(0.002)
    assert link.status(p.encode_ping(31)).params == PING_PARAMS
    assert hand.bus_stats.internal_errors == 0


# Laws of the firmware and the plant, without the bus.


def _actuator() -> ActuatorFirmware:
    return ActuatorFirmware(36, ServoReading(100, 0, 0, 30))


@settings(max_examples=200, deadline=None)
@given(address=st.integers(0, 80), data=st.binary(min_size=1, max_size=12))
def test_a_write_is_all_or_nothing(address: int, data: bytes) -> None:
    fw = _actuator()
    before = bytes(fw.registers.memory)
    code = fw.write(address, data)
    after = bytes(fw.registers.memory)
    if code:
        assert after == before
    else:
        assert after[address : address + len(data)] == data
        changed = {i for i in range(len(after)) if after[i] != before[i]}
        assert changed <= set(range(address, address + len(data))) | {24}  # goal enables torque


def _reference_write_check(fw: Firmware, address: int, data: bytes) -> int:
    """The write rules of the module docstring, register by register as they read: what the
    firmware's planned check must return."""
    regs = fw.registers
    end = address + len(data)
    if end > regs.size:
        return StatusError.ACCESS
    covered = regs.owner[address:end]
    if any(f is None or f.access != "rw" for f in covered):
        return StatusError.ACCESS
    if address < 24 and regs.memory[24] and isinstance(fw, ActuatorFirmware):
        return StatusError.ACCESS
    first, last = covered[0], covered[-1]
    assert first is not None and last is not None
    if first.address < address or last.end > end:
        return StatusError.DATA_LENGTH
    offset = 0
    while offset < len(data):
        f = covered[offset]
        assert f is not None
        value = int.from_bytes(data[offset : offset + f.size], "little", signed=f.signed)
        low, high = f.range
        if not low <= value <= high:
            return StatusError.DATA_RANGE
        if f.name in LIMITED_BY:
            low_name, high_name = LIMITED_BY[f.name]
            if not regs.get(low_name) <= value <= regs.get(high_name):
                return StatusError.DATA_LIMIT
        offset += f.size
    return 0


_BYTE = st.integers(0, 255)
#: One to three registers' worth of values at and around their ranges' and limits' edges.
_EDGE = st.sampled_from([0, 1, 2, 100, 254, 255, 1023, 1024, 2048, 4095, 4096, 0xFFFF])
_BOUNDARY_VALUES = st.one_of(
    _EDGE.map(lambda v: bytes([v & 0xFF])),
    st.lists(_EDGE, min_size=1, max_size=3).map(lambda vs: b"".join(u16(v) for v in vs)))


@settings(max_examples=400, deadline=None)
@given(board=st.booleans(), torque=st.booleans(),
       limits=st.tuples(st.integers(0, 4095), st.integers(0, 4095)),
       writes=st.lists(st.tuples(st.sampled_from([5, 6, 8, 11, 16, 24, 30, 32, 34, 47, 66, 71])
                                 | st.integers(0, 110),
                                 st.binary(min_size=1, max_size=12) | _BOUNDARY_VALUES),
                       min_size=1, max_size=6))
def test_the_planned_write_check_is_the_register_by_register_rule(
    board: bool, torque: bool, limits: tuple[int, int], writes: list[tuple[int, bytes]]
) -> None:
    fw: Firmware = Firmware(30) if board else _actuator()
    if not board:
        fw.registers.write(6, 2, limits[0])  # the angle limits the goal must lie within
        fw.registers.write(8, 2, limits[1])
        fw.registers.write(24, 1, int(torque))
    for address, data in writes:  # twice each: the second from the cached plan
        for _ in range(2):
            want = _reference_write_check(fw, address, data)
            before = bytes(fw.registers.memory)
            assert fw.write(address, data) == want
            if want:
                assert bytes(fw.registers.memory) == before


@pytest.mark.parametrize("torque", [0, 1])
@pytest.mark.parametrize(("address", "values"), [
    (30, (100, 0)), (30, (100, 1023)), (30, (100, 1024)), (30, (1999, 5)), (30, (2001, 5)),
    (30, (99, 5)), (30, (4096, 0)), (30, (100, 0, 1023)), (30, (100, 0, 1024)), (30, (2001,)),
    (30, (2001, 0, 5)), (30, (99, 0, 5)),
    (32, (1023,)), (32, (1024,)), (32, (0, 1023)), (24, (1,)), (71, (40000,))])
def test_the_goal_writes_edges_are_the_register_by_register_rule(
    torque: int, address: int, values: tuple[int, ...]
) -> None:
    """Goal 100..2000 allowed by the angle limits, speed 0..1023, torque limit 0..1023."""
    fw = _actuator()
    fw.registers.write(6, 2, 100)
    fw.registers.write(8, 2, 2000)
    fw.registers.write(24, 1, torque)
    data = b"".join(u16(v) for v in values) if address != 24 else bytes(values)
    want = _reference_write_check(fw, address, data)
    assert fw.write(address, data) == want


@pytest.mark.parametrize(("address", "size", "value"),
                         [(72, 2, 0), (73, 1, 0), (-1, 1, 0), (30, 0, 0), (30, 2, 0x1_0000),
                          (30, 2, -0x8001), (47, 1, 256)])
def test_inspection_refuses_blocks_off_the_table_and_values_that_do_not_fit(
    address: int, size: int, value: int
) -> None:
    regs = _actuator().registers
    before = bytes(regs.memory)
    with pytest.raises(ValueError):
        regs.write(address, size, value)
    assert bytes(regs.memory) == before  # nothing wrapped, nothing appended
    if not 0 <= address <= address + size - 1 < regs.size:
        with pytest.raises(ValueError, match="control table"):
            regs.read(address, size)


def test_inspection_writes_signed_values_in_twos_complement() -> None:
    regs = _actuator().registers
    regs.write(68, 2, -5)
    assert regs.read(68, 2, signed=True) == -5
    assert regs.read(68, 2) == 0x10000 - 5


@pytest.mark.parametrize("bits", [0, 256, -1])
def test_raise_alert_refuses_bits_that_are_no_fault(hand: VirtualHand, bits: int) -> None:
    before = bytes(hand.servo(35).registers.memory)
    with pytest.raises(ValueError, match=r"1\.\.255"):
        hand.raise_alert(35, bits)
    assert bytes(hand.servo(35).registers.memory) == before


_READINGS = st.sampled_from([ServoReading(100, 0, 0, 30), ServoReading(100, 0, 1000, 30),
                              ServoReading(900, 40, 300, 60), ServoReading(900, 0, -1000, 85)])
_WRITES = st.sampled_from([(24, b"\x00"), (24, b"\x01"), (11, bytes([50])), (11, bytes([90])),
                           (18, b"\x00"), (18, bytes([36])), (34, u16(200)), (34, u16(1023)),
                           (71, u16(500)), (47, b"\x00"), (66, bytes([1])), (30, u16(900))])


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(_READINGS, st.none() | _WRITES, st.sampled_from([0.0, 0.01, 0.5])),
                min_size=1, max_size=30))
def test_an_update_skipped_as_unchanged_leaves_what_the_full_update_leaves(
    steps: list[tuple[ServoReading, tuple[int, bytes] | None, float]],
) -> None:
    fast, full = _actuator(), _actuator()
    for reading, write, dt in steps:
        for fw in (fast, full):
            if write is not None:
                fw.write(*write)
        full._settled_reading = None  # the reference never skips
        fast.update(reading, dt)
        full.update(reading, dt)
        assert fast.registers.memory == full.registers.memory


def _reference_update(fw: ActuatorFirmware, reading: ServoReading, dt: float) -> None:
    """The update's rules with min/max as the module docstring states them (never skipped)."""
    regs, mem = fw.registers, fw.registers.memory
    position, speed, current, temperature = reading
    speed = min(max(speed, -(1 << 15)), (1 << 15) - 1)
    current = min(max(current, -(1 << 15)), (1 << 15) - 1)
    regs.set("present_position", min(max(position, 0), 0xFFFF))
    regs.set("present_speed", speed)
    regs.set("present_current", current)
    regs.set("present_temperature", min(max(temperature, 0), 255))
    regs.set("moving", int(speed != 0))
    cap = regs.get("current_limit") * regs.get("torque_limit") / 1023
    saturated = regs.get("torque_enable") and abs(current) >= 0.95 * cap
    rate = 100.0 if saturated else -25.0
    fw._overload = min(max(fw._overload + rate * dt, 0.0), 255.0)
    regs.set("overload_value", int(fw._overload))
    faults = 0
    if fw._overload >= regs.get("overload_threshold"):
        faults |= HardwareFault.OVERLOAD
    if temperature >= regs.get("temperature_limit"):
        faults |= HardwareFault.OVERHEATING
    if not regs.get("min_voltage_limit") <= mem[42] <= regs.get("max_voltage_limit"):
        faults |= HardwareFault.INPUT_VOLTAGE
    faults &= regs.get("shutdown")
    if faults:
        fw.raise_alert(faults)


_WILD = st.builds(ServoReading, st.integers(-10, 70000), st.integers(-40000, 40000),
                  st.integers(-40000, 40000), st.integers(-5, 300))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(_READINGS | _WILD, st.none() | _WRITES,
                          st.sampled_from([0.0, -0.0, 0.01, 0.5, 10.0, math.inf])),
                min_size=1, max_size=30))
def test_the_update_is_its_rules_with_min_and_max(
    steps: list[tuple[ServoReading, tuple[int, bytes] | None, float]],
) -> None:
    """Readings beyond what the registers hold are clamped, the overload count too, exactly."""
    fast, reference = _actuator(), _actuator()
    for reading, write, dt in steps:
        for fw in (fast, reference):
            if write is not None:
                fw.write(*write)
        fast._settled_reading = None  # the full update every time (the skip: the test above)
        fast.update(reading, dt)
        _reference_update(reference, reading, dt)
        assert fast.registers.memory == reference.registers.memory
        assert math.copysign(1.0, fast._overload) == math.copysign(1.0, reference._overload)
        assert fast._overload == reference._overload


def test_a_limit_lowered_under_a_steady_reading_trips_at_the_next_update() -> None:
    fw = _actuator()
    hot = ServoReading(100, 0, 0, 60)
    fw.update(hot, 0.01)
    fw.update(hot, 0.01)
    assert fw.hardware_error() == 0
    fw.write(11, bytes([50]))  # temperature limit 50 C, below the steady 60 C
    fw.update(hot, 0.01)
    assert fw.hardware_error() == HardwareFault.OVERHEATING


@settings(max_examples=100, deadline=None)
@given(
    start=st.integers(0, 4095),
    goal=st.integers(0, 4095),
    speed=st.integers(0, 1023),
    steps=st.lists(st.floats(1e-4, 0.5), min_size=1, max_size=20),
)
def test_kinematic_servo_never_overshoots_nor_exceeds_its_speed(
    start: int, goal: int, speed: int, steps: list[float]
) -> None:
    plant = KinematicPlant([start])
    plant.command(0, ServoCommand(goal, speed, True, 1023, 1000))
    top = min(speed * 0.114 * 4096 / 60 or float("inf"), NO_LOAD_SPEED_TICKS_S)
    position = float(start)
    for dt in steps:
        plant.advance(dt)
        now = plant.reading(0).position_ticks
        assert min(start, goal) <= now <= max(start, goal)
        assert abs(now - position) <= top * dt + 1
        position = now


@settings(max_examples=100, deadline=None)
@given(current=st.floats(0, 2000), steps=st.lists(st.floats(1e-3, 1000), min_size=1, max_size=20))
def test_temperature_stays_between_ambient_and_its_steady_state(
    current: float, steps: list[float]
) -> None:
    thermal = ThermalModel()
    steady = thermal.ambient_c + thermal.rise_c_per_a2 * (current / 1000) ** 2
    previous = thermal.temperature_c
    for dt in steps:
        now = thermal.advance(current, dt)
        assert previous <= now <= steady + 1e-9
        previous = now
