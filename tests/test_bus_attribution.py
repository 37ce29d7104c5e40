# No reply is ever taken for the answer to another request: late, duplicated, foreign or mangled.
from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable, Iterator

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handsim import Faults, VirtualHand
from rh8d.bus import DEFAULT_QUARANTINE_S, Bus, BusStats
from rh8d.control_table import ACTUATOR
from rh8d.errors import BusError, BusTimeoutError, CrcError, ReplyMismatchError
from rh8d.protocol import Instruction, InstructionPacket, encode_status
from tests.scripted_device import ScriptedDevice

A = ACTUATOR
# Two registers of one size whose values differ: a reply taken for the wrong one shows.
MEMORY = {A["goal_speed"].address: 0x0123, A["torque_limit"].address: 0x03FE}
REGISTERS = (A["goal_speed"], A["torque_limit"])


def answer(request: InstructionPacket) -> bytes:
    """What an honest servo 31 answers to a READ of MEMORY."""
    assert request.instruction == Instruction.READ
    address, length = struct.unpack("<HH", request.params)
    return encode_status(31, 0, MEMORY[address].to_bytes(length, "little"))


def test_defaults_are_pinned() -> None:
    """The documented defaults, as literals: a changed default is a changed guarantee."""
    assert DEFAULT_QUARANTINE_S == 0.1
    with VirtualHand(paced=False, sensors=False) as hand, Bus(hand.control_port) as bus:
        assert (bus.retries, bus.latency_s, bus.return_delay_s, bus.quarantine_s) == (
            3, 0.01, 0.0005, 0.1)


@pytest.mark.parametrize("setting", ["latency_s", "quarantine_s", "return_delay_s"])
@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf])
def test_invalid_timing_settings_are_refused(setting: str, value: float) -> None:
    with pytest.raises(ValueError, match=setting):
        Bus("loop://", **{setting: value})


@pytest.mark.parametrize("setting", ["latency_s", "quarantine_s"])
def test_zero_waits_are_refused(setting: str) -> None:
    with pytest.raises(ValueError, match=setting):
        Bus("loop://", **{setting: 0.0})


@pytest.mark.parametrize("delay_s", [0.012, 0.02, 0.03, 0.06])
def test_late_replies_never_answer_the_next_read(delay_s: float) -> None:
    """The case this guards: every reply late, two registers read in turn."""
    with VirtualHand(paced=False, sensors=False) as hand, Bus(hand.control_port) as bus:
        memory = hand.servo(33).registers
        expected = {r.name: memory.read(r.address, r.size) for r in (A["model_number"],
                                                                   A["goal_speed"])}
        assert len(set(expected.values())) == 2
        hand.set_faults(Faults(reply_delay_s=delay_s))
        answered = 0
        for i in range(8):
            register = (A["model_number"], A["goal_speed"])[i % 2]
            try:
                value = bus.read(33, register)
            except BusTimeoutError as error:
                assert "came after its transaction had given up" in str(error)
                assert "raise latency_s" in str(error)
                continue
            answered += 1
            assert value == expected[register.name]
        stats = bus.stats
    assert stats.late_packets > 0 and stats.quarantines > 0 and stats.discarded_bytes > 0


#: The bus's reply allowance where the scripted device must answer in time: a thread on a
#: loaded two-core machine can take tens of milliseconds to be scheduled, and these tests
#: are about the retry's wait (quiet of latency_s against quarantine_s), not the allowance.
ALLOWANCE_S = 0.03

def test_a_late_reply_is_discarded_before_the_next_request() -> None:
    """Replies come 30 ms late, after the bus gave up: each is thrown away, none returned."""
    device = ScriptedDevice(responder=lambda r: (answer(r), 0.03))
    try:
        with Bus(device.path, retries=0, latency_s=0.005) as bus:
            for register in REGISTERS * 3:
                with pytest.raises(BusTimeoutError):
                    bus.read(31, register)
            stats = bus.stats
    finally:
        device.close()
    # The last late reply is only seen by the quarantine a next request would run.
    assert stats.late_packets == 5 and stats.quarantines == 5 and stats.received == 0


def test_the_quarantine_waits_only_as_long_as_it_must() -> None:
    """After a failure the next request waits for quarantine_s of quiet; if that much quiet
    has already passed when the user's next call comes, it waits for nothing."""
    reply = encode_status(31, 0, b"\x23\x01")
    device = ScriptedDevice(script=[b"", reply, b"", reply])  # b"": no answer
    try:
        with Bus(device.path, retries=0, latency_s=ALLOWANCE_S, quarantine_s=0.4) as bus:
            with pytest.raises(BusTimeoutError):
                bus.read(31, A["goal_speed"])
            start = time.monotonic()
            assert bus.read(31, A["goal_speed"]) == 0x0123
            assert time.monotonic() - start >= 0.38
            with pytest.raises(BusTimeoutError):
                bus.read(31, A["goal_speed"])
            time.sleep(0.45)
            start = time.monotonic()
            assert bus.read(31, A["goal_speed"]) == 0x0123
            assert time.monotonic() - start < 0.3  # far less than the 0.4 s a wait would take
            assert bus.stats.quarantines == 2
    finally:
        device.close()


def test_no_quarantine_after_a_clean_exchange() -> None:
    device = ScriptedDevice(responder=lambda r: (answer(r), 0.0))
    try:
        with Bus(device.path, latency_s=0.2) as bus:
            start = time.monotonic()
            values = [bus.read(31, r) for r in REGISTERS * 5]
            elapsed = time.monotonic() - start
            stats = bus.stats
    finally:
        device.close()
    assert values == [MEMORY[r.address] for r in REGISTERS * 5]
    assert (stats.quarantines, stats.discarded_bytes, stats.retries) == (0, 0, 0)
    # A read ends when its reply is in, never waiting out the 0.2 s allowance (10 of them:
    # 2 s) or a quarantine.
    assert elapsed < 0.5


def test_a_duplicated_reply_is_rejected_and_the_read_retried() -> None:
    reply = encode_status(31, 0, b"\x23\x01")
    device = ScriptedDevice(script=[reply + reply, reply])
    try:
        with Bus(device.path, latency_s=0.02) as bus:
            assert bus.read(31, A["goal_speed"]) == 0x0123
            stats = bus.stats
    finally:
        device.close()
    assert (stats.mismatched, stats.retries, stats.recovered, stats.quarantines) == (1, 1, 1, 1)


def test_a_foreign_reply_is_a_typed_mismatch() -> None:
    foreign = encode_status(32, 0, b"\x23\x01")  # id 32 answers a read of 31
    device = ScriptedDevice(script=[foreign] * 3)
    try:
        with Bus(device.path, retries=2, latency_s=0.02) as bus, \
                pytest.raises(ReplyMismatchError, match="naming id 32") as error:
            bus.read(31, A["goal_speed"])
    finally:
        device.close()
    assert error.value.raw == foreign and error.value.servo_id == 31


def test_an_echoed_request_is_a_mismatch_not_line_noise() -> None:
    """A request on the line where a reply was due (an adapter that echoes, another host):
    a whole packet, so ours may still come, and the whole quarantine is waited."""
    from rh8d.protocol import encode_ping

    echo = encode_ping(32)  # the shortest packet there is: 3 bytes announced
    device = ScriptedDevice(script=[echo] * 3)
    try:
        with Bus(device.path, retries=2, latency_s=0.02, quarantine_s=0.02) as bus, \
                pytest.raises(ReplyMismatchError):
            bus.read(31, A["goal_speed"])
    finally:
        device.close()


def test_stray_bytes_between_exchanges_are_quarantined_not_flushed_blindly() -> None:
    """An unrequested status packet that arrives between two reads is counted as late and
    discarded by waiting for a quiet line, so a second one right behind it cannot answer."""
    stray = encode_status(31, 0, b"\xff\x03")
    device = ScriptedDevice(responder=lambda r: (answer(r), 0.0))
    try:
        with Bus(device.path, latency_s=0.02, quarantine_s=0.05) as bus:
            assert bus.read(31, A["goal_speed"]) == 0x0123
            device.endpoint.write(stray)
            time.sleep(0.01)
            assert bus.read(31, A["goal_speed"]) == 0x0123
            stats = bus.stats
    finally:
        device.close()
    assert (stats.quarantines, stats.late_packets, stats.discarded_bytes) == (1, 1, len(stray))


def test_a_timeout_names_the_joint() -> None:
    with VirtualHand(paced=False, sensors=False) as hand:
        hand.set_faults(Faults(silent_ids=frozenset({33})))
        with Bus(hand.control_port, retries=0) as bus, \
                pytest.raises(BusTimeoutError, match=r"id 33 \(wrist_flexion\)"):
            bus.ping(33)


# What a mangled or late reply may look like: (kind, position or delay fraction).
FAULT = st.one_of(
    st.tuples(st.just("late"), st.floats(0.0, 10.0)),  # delay, in multiples of the budget
    st.tuples(st.just("flip"), st.integers(0, 12), st.integers(0, 7)),
    st.tuples(st.just("truncate"), st.integers(0, 12)),
    st.tuples(st.just("duplicate")),
    st.tuples(st.just("swap"), st.integers(0, 11)),
    st.tuples(st.just("none")),
)


def mangle(frame: bytes, fault: tuple[object, ...], budget_s: float) -> tuple[bytes, float]:
    kind = fault[0]
    if kind == "late":
        return frame, float(fault[1]) * budget_s  # type: ignore[arg-type]
    if kind == "flip":
        at, bit = int(fault[1]), int(fault[2])  # type: ignore[call-overload]
        return frame[:at] + bytes((frame[at] ^ 1 << bit,)) + frame[at + 1:], 0.0
    if kind == "truncate":
        return frame[:int(fault[1])], 0.0  # type: ignore[call-overload]
    if kind == "duplicate":
        return frame + frame, 0.0
    if kind == "swap":
        at = int(fault[1])  # type: ignore[call-overload]
        return frame[:at] + frame[at + 1:at + 2] + frame[at:at + 1] + frame[at + 2:], 0.0
    return frame, 0.0


LATENCY_S = 0.005
QUARANTINE_S = 0.06  # more than ten budgets: every drawn delay is inside the guarantee


@pytest.fixture(scope="module")
def faulty() -> Iterator[tuple[ScriptedDevice, Bus, list[tuple[object, ...]]]]:
    faults: list[tuple[object, ...]] = []
    budget = LATENCY_S + 0.0005 + 30e-6 * 10

    def respond(request: InstructionPacket) -> tuple[bytes, float] | None:
        fault = faults.pop(0) if faults else ("none",)
        return mangle(answer(request), fault, budget)

    device = ScriptedDevice(responder=respond)
    bus = Bus(device.path, retries=2, latency_s=LATENCY_S, quarantine_s=QUARANTINE_S)
    yield device, bus, faults
    bus.close()
    device.close()


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=st.lists(st.tuples(st.sampled_from(REGISTERS), FAULT), min_size=1, max_size=4))
def test_no_fault_ever_yields_a_wrong_value(
    faulty: tuple[ScriptedDevice, Bus, list[tuple[object, ...]]],
    plan: list[tuple[object, tuple[object, ...]]],
) -> None:
    """Late (0 to 10 budgets), bit-flipped, truncated, duplicated or reordered replies: every
    read returns the register's value or raises a typed BusError; none returns the other's."""
    _, bus, faults = faulty
    for register, fault in plan:
        faults.clear()
        faults.append(fault)
        try:
            value = bus.read(31, register)  # type: ignore[arg-type]
        except BusError:
            continue
        assert value == MEMORY[register.address]  # type: ignore[attr-defined]


def test_a_corrupted_reply_waits_out_a_frame_and_a_missing_one_a_late_reply() -> None:
    """After a CRC failure the device has answered: the retry waits latency_s of quiet, not
    the whole quarantine; after a foreign reply ours may still come: it waits quarantine_s."""
    good = encode_status(31, 0, b"\x23\x01")
    corrupted = good[:-1] + bytes((good[-1] ^ 1,))
    foreign = encode_status(32, 0, b"\x23\x01")
    for first, least, most in ((corrupted, 0.0, 0.2), (foreign, 0.5, 2.0)):
        device = ScriptedDevice(script=[first, good])
        try:
            with Bus(device.path, latency_s=ALLOWANCE_S, quarantine_s=0.5) as bus:
                start = time.monotonic()
                assert bus.read(31, A["goal_speed"]) == 0x0123
                assert least <= time.monotonic() - start < most
        finally:
            device.close()


def test_a_truncated_reply_waits_out_a_frame_not_the_quarantine() -> None:
    """Bytes lost from a reply that has begun: the rest of it is all that can follow."""
    good = encode_status(31, 0, b"\x23\x01")
    device = ScriptedDevice(script=[good[:9], good])
    try:
        with Bus(device.path, latency_s=ALLOWANCE_S, quarantine_s=0.5) as bus:
            start = time.monotonic()
            assert bus.read(31, A["goal_speed"]) == 0x0123
            assert time.monotonic() - start < 0.2
    finally:
        device.close()


def sync_device(first: Callable[[list[bytes]], list[bytes]]) -> ScriptedDevice:
    """A device answering every SYNC_READ for all its ids (servo n's value 3n), its first
    answer's frames passed through ``first``."""
    from rh8d.protocol import parse_sync_read_params

    def respond(request: InstructionPacket) -> tuple[bytes, float]:
        _, length, ids = parse_sync_read_params(request.params)
        frames = [encode_status(id, 0, (id * 3).to_bytes(length, "little")) for id in ids]
        return b"".join(first(frames) if len(device.requests) == 1 else frames), 0.0

    device = ScriptedDevice(responder=respond)
    return device


def read_three(device: ScriptedDevice) -> tuple[dict[int, dict[str, int]], BusStats, list[int]]:
    """A SYNC_READ of 31..33 on ``device``: the values, the stats, the retry's ids."""
    from rh8d.protocol import parse_sync_read_params

    try:
        with Bus(device.path, latency_s=0.02, quarantine_s=0.02) as bus:
            values = bus.sync_read([31, 32, 33], [A["goal_speed"]])
            stats = bus.stats
    finally:
        device.close()
    return values, stats, parse_sync_read_params(device.requests[1].params)[2]


EXPECTED = {31: {"goal_speed": 93}, 32: {"goal_speed": 96}, 33: {"goal_speed": 99}}


def test_a_sync_read_retries_only_the_replies_that_failed() -> None:
    """Three servos asked, the second's reply corrupted: the good two count, the retry asks
    the second alone, and the values come back in the order asked."""

    def corrupt_second(frames: list[bytes]) -> list[bytes]:
        return [frames[0], frames[1][:-1] + bytes((frames[1][-1] ^ 0x40,)), frames[2]]

    values, stats, retried = read_three(sync_device(corrupt_second))
    assert list(values.items()) == list(EXPECTED.items())
    assert retried == [32]
    assert (stats.retries, stats.recovered, stats.crc_errors) == (1, 1, 1)


def test_surplus_after_a_sync_read_distrusts_every_reply_of_it() -> None:
    """All three replies came intact, then bytes nobody asked for: which reply answered
    this request is unknown, so none is kept and the whole read is asked again."""
    values, stats, retried = read_three(sync_device(lambda frames: [*frames, frames[0]]))
    assert values == EXPECTED
    assert retried == [31, 32, 33]
    assert (stats.mismatched, stats.retries, stats.recovered) == (1, 1, 1)


def test_garbage_with_no_header_in_its_read_is_counted_exactly() -> None:
    """Ten bytes of noise in one read (more than a reply's prefix, no header in them), the
    reply in a later one: exactly ten garbage bytes, the last three held back in case they
    began a header."""
    good = encode_status(31, 0, b"\x23\x01")
    noise = bytes(range(10))
    device = ScriptedDevice(responder=lambda r: [(noise, 0.0), (good, 0.01)])
    try:
        with Bus(device.path, retries=0, latency_s=0.05) as bus:
            assert bus.read(31, A["goal_speed"]) == 0x0123
            assert bus.stats.garbage_bytes == 10
    finally:
        device.close()


def test_a_status_error_counts_as_a_failed_transaction() -> None:
    device = ScriptedDevice(script=[encode_status(31, 0x04)])  # DATA_RANGE
    try:
        with Bus(device.path, latency_s=0.02) as bus:
            with pytest.raises(BusError):
                bus.read(31, A["goal_speed"])
            stats = bus.stats
    finally:
        device.close()
    assert (stats.failed, stats.status_errors, stats.retries) == (1, 1, 0)


def test_surplus_is_counted_against_the_last_servo_asked() -> None:
    _, stats, _ = read_three(sync_device(lambda frames: [*frames, frames[0]]))
    assert stats.per_id[33].crc_errors == 1
    assert 31 not in stats.per_id or stats.per_id[31].crc_errors == 0


def test_a_babbling_line_gives_up_after_twenty_quarantines_of_quiet() -> None:
    import threading

    device = ScriptedDevice(script=[b""])
    stop = threading.Event()

    def babble() -> None:
        while not stop.is_set():
            device.endpoint.write(b"\x00" * 4)
            time.sleep(0.002)

    try:
        with Bus(device.path, retries=0, latency_s=0.005, quarantine_s=0.05) as bus:
            with pytest.raises(BusTimeoutError):
                bus.read(31, A["goal_speed"])
            threading.Thread(target=babble, daemon=True).start()
            start = time.monotonic()
            with pytest.raises(BusError, match=r"bytes in 1\.0 s\)"):
                bus.read(31, A["goal_speed"])
            assert time.monotonic() - start >= 1.0
    finally:
        stop.set()
        device.close()


@pytest.mark.parametrize(("ids", "learns"), [([31, 32], False), ([31, 32, 33], True)])
def test_only_reads_of_more_than_two_servos_learn_the_wire_speed(
    ids: list[int], learns: bool
) -> None:
    """Sleeping through replies pays off from three on; two are read as they come."""
    with VirtualHand(paced=True, sensors=False) as hand, \
            Bus(hand.control_port, latency_s=0.02) as bus:
        for _ in range(3):
            bus.sync_read(ids, [A["goal_speed"]])
        assert bus._exchanger.pacer.at_wire_speed is learns


@pytest.mark.parametrize("lose", [
    pytest.param(lambda frames: [frames[0], frames[1][1:], frames[2]], id="a header byte"),
    pytest.param(lambda frames: [f[2:] for f in frames], id="two bytes of each header"),
])
def test_replies_that_came_short_wait_out_a_frame_not_the_quarantine(
    lose: Callable[[list[bytes]], list[bytes]],
) -> None:
    """Replies that lost a byte or two each, their headers too, still came: the retry
    waits latency_s of quiet, not quarantine_s."""
    device = sync_device(lose)
    try:
        with Bus(device.path, latency_s=ALLOWANCE_S, quarantine_s=0.5) as bus:
            start = time.monotonic()
            assert bus.sync_read([31, 32, 33], [A["goal_speed"]]) == EXPECTED
            assert time.monotonic() - start < 0.3
    finally:
        device.close()


def test_a_packet_too_short_to_exist_is_noise_even_with_a_valid_crc() -> None:
    """Announced length 2 cannot be a Protocol 2.0 packet (an instruction and a CRC are 3):
    however its CRC reads, it is line noise, not another device's packet."""
    from rh8d.protocol import crc16

    head = b"\xff\xff\xfd\x00\x20\x02\x00"
    impossible = head + crc16(head).to_bytes(2, "little")
    device = ScriptedDevice(script=[impossible] * 3)
    try:
        with Bus(device.path, retries=2, latency_s=0.02) as bus, \
                pytest.raises(CrcError) as error:
            bus.read(31, A["goal_speed"])
    finally:
        device.close()
    assert type(error.value) is CrcError
