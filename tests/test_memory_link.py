"""The in-process serial line: the same port semantics as a pty, bytes and failures included."""

from __future__ import annotations

import threading
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fts3 import FTS3
from fts3.emulator import Unplugged, VirtualFTS3Board
from fts3.errors import FTS3TimeoutError
from fts3.errors import LinkLostError as FTS3LinkLost
from handsim.hand import VirtualHand
from rh8d.bus import Bus
from rh8d.control_table import ACTUATOR as A
from rh8d.control_table import ACTUATOR_MODEL_NUMBER
from rh8d.emulator.servo_bus import Faults
from rh8d.errors import LINK_ERRORS, RH8DError
from rh8d.hand import RH8D
from seriallink import Link, LinkLostError, PortBusyError, PortNotFoundError, open_port
from seriallink.endpoint import Transport, make_endpoint
from seriallink.memory import MemoryEndpoint


def _open(endpoint: MemoryEndpoint, timeout: float = 0.0) -> Link:
    return Link(open_port(endpoint.path, baudrate=1_000_000, timeout=timeout))


def test_a_host_write_reaches_the_receiver_before_the_write_returns() -> None:
    seen: list[bytes] = []
    with MemoryEndpoint() as device:
        device.set_receiver(lambda data: (seen.append(data), device.write(data[::-1])))
        link = _open(device)
        link.write(b"abc")
        assert seen == [b"abc"]
        assert link.read_waiting() == b"cba"  # the answer is in already: no wait, no thread


def test_without_a_receiver_the_device_reads_what_the_host_wrote() -> None:
    with MemoryEndpoint() as device:
        link = _open(device)
        link.write(b"ping")
        assert device.read(timeout=0) == b"ping"
        assert device.read(timeout=0.01) == b""
        link.write(b"stale")
        device.discard_input()
        assert device.read(timeout=0) == b""


def test_bytes_stamped_later_are_neither_seen_nor_counted_before_their_time() -> None:
    with MemoryEndpoint() as device:
        link = _open(device)
        start = time.perf_counter()
        device.write(b"now")
        device.write(b"later", at=start + 0.05)
        assert link.read_waiting() == b"now"
        assert link.read_waiting() == b""
        assert device.unread_by_client() == 5  # still "on the wire"
        assert link.read(time.monotonic() + 0.01) == b""  # not yet
        data = link.read(time.monotonic() + 1.0)
        assert data == b"later"
        assert time.perf_counter() - start >= 0.05


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.binary(min_size=1, max_size=40), st.floats(0.0, 0.004)),
                min_size=1, max_size=12),
       st.integers(1, 64))
def test_the_host_reads_exactly_the_bytes_written_in_order_never_early(
    chunks: list[tuple[bytes, float]], size: int
) -> None:
    """Any chunking, any stamps that never go back in time, any read size."""
    with MemoryEndpoint() as device:
        port = open_port(device.path, baudrate=1_000_000, timeout=0.1)
        t = time.perf_counter()
        due: list[tuple[float, bytes]] = []
        for data, delay in chunks:
            t += delay
            device.write(data, at=t)
            due.append((t, data))
        got = bytearray()
        expected = b"".join(data for data, _ in chunks)
        while len(got) < len(expected):
            piece = port.read(size)
            now = time.perf_counter()
            assert piece, "a read timed out with bytes still to come"
            assert len(piece) <= size
            end = len(got) + len(piece)
            # every byte of this piece was stamped at or before now
            offset = 0
            for at, data in due:
                if offset >= end:
                    break
                if offset + len(data) > len(got):
                    assert at <= now
                offset += len(data)
            got += piece
        assert bytes(got) == expected
        port.close()


def test_one_client_at_a_time_and_an_unknown_name_is_not_found() -> None:
    with MemoryEndpoint() as device:
        first = open_port(device.path, baudrate=1_000_000, timeout=0)
        with pytest.raises(PortBusyError) as busy:
            open_port(device.path, baudrate=1_000_000, timeout=0)
        assert busy.value.holder == "this process"
        first.close()
        open_port(device.path, baudrate=1_000_000, timeout=0).close()  # free again
    with pytest.raises(PortNotFoundError, match="only inside the process"):
        open_port(device.path, baudrate=1_000_000, timeout=0)


def test_hanging_up_wakes_a_blocked_read_as_a_lost_link() -> None:
    device = MemoryEndpoint()
    link = _open(device)
    threading.Timer(0.05, device.close).start()
    start = time.monotonic()
    with pytest.raises(LinkLostError):
        link.read(time.monotonic() + 2.0)
    assert time.monotonic() - start < 0.5
    with pytest.raises(LinkLostError):  # and from then on, at once
        link.write(b"x")


def test_a_new_endpoint_under_the_same_name_is_the_device_plugged_in_again() -> None:
    first = make_endpoint("memory", "mem://test-replug")
    link = _open(first)  # type: ignore[arg-type]
    first.close()
    with pytest.raises(LinkLostError):
        link.write(b"x")
    second = make_endpoint("memory", "mem://test-replug")
    try:
        again = Link(open_port("mem://test-replug", baudrate=1_000_000, timeout=0))
        again.write(b"y")
        assert second.read(timeout=0) == b"y"
    finally:
        second.close()


def test_a_receiver_is_for_the_in_process_line_only() -> None:
    with pytest.raises(ValueError, match="no receiver"):
        make_endpoint("pty", receiver=lambda data: None)
    with pytest.raises(ValueError, match="transport"):
        make_endpoint("usb", None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="mem://"):
        MemoryEndpoint("/dev/ttyUSB0")


# -- the drivers on the in-process line ------------------------------------------------


def _exercise(transport: Transport) -> tuple[object, ...]:
    """A short session with the hand: what the driver returns and what the servos hold."""
    with VirtualHand(paced=False, sensors=False, transport=transport,
                     external_clock=True) as virtual, RH8D.open(virtual.control_port) as hand:
        pings = sorted(hand.bus.scan(range(29, 40)))
        writes = virtual.goal_writes
        sent = hand.command({"index_flexion": 0.5, "wrist_rotation": -0.2})
        virtual.wait_goal_write(writes, 1.0)  # on a pty the bus thread applies it a bit later
        goals = [virtual.servo(id).registers.read(A["goal_position"].address, 4)
                 for id in hand.ids.values()]
        virtual.advance(0.5)
        state = hand.read_state()
        return pings, sent, goals, dict(state.positions_rad), dict(state.hardware_errors)


def test_the_hand_driver_sees_the_same_hand_on_both_transports() -> None:
    memory, pty = _exercise("memory"), _exercise("pty")
    assert memory == pty
    assert memory[0] == list(range(30, 39))


def test_the_in_process_line_runs_no_emulator_thread() -> None:
    before = threading.active_count()
    with VirtualHand(paced=False, sensors=False, transport="memory",
                     external_clock=True) as virtual, Bus(virtual.control_port) as bus:
        assert threading.active_count() == before
        assert bus.ping(31).model_number == ACTUATOR_MODEL_NUMBER


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_late_and_corrupt_replies_in_process_are_retried_or_typed_never_wrong(seed: int) -> None:
    """Each servo holds its own value in a scratch register; whatever the faults, a read
    returns that servo's value or raises one of the driver's errors."""
    faults = Faults(late_rate=0.2, late_s=0.03, bit_flip_rate=0.002, duplicate_rate=0.05,
                    seed=seed)
    with VirtualHand(paced=False, sensors=False, transport="memory", external_clock=True,
                     faults=faults) as virtual, Bus(virtual.control_port) as bus:
        ids = list(range(31, 39))
        speed = A["goal_speed"]
        for id in ids:
            virtual.servo(id).registers.write(speed.address, speed.size, 100 + id)
        returned = 0
        for round_ in range(40):
            id = ids[round_ % len(ids)]
            try:
                value = bus.read(id, speed)
            except RH8DError:
                continue
            assert value == 100 + id
            returned += 1
        assert returned > 20
        assert virtual.bus_stats.late_replies > 0


def test_the_fts3_driver_without_a_reader_thread_reads_in_the_callers_thread() -> None:
    board = VirtualFTS3Board(paced=False, transport="memory", force_source=[[-1.0, 0, 0]] * 5)
    board.start()
    before = threading.active_count()
    try:
        with FTS3(board.path, reader_thread=False, stale_after_s=5.0) as sensors:
            assert threading.active_count() == before
            sensors.enable_time()  # a command: answered while it is written
            board.emit()
            frame = sensors.wait_frame(0.0)  # already in: no wait needed
            assert frame.board_time_s == pytest.approx(0.02)
            assert frame.forces_n[0][0] == pytest.approx(-1.0)
            with pytest.raises(FTS3TimeoutError):
                sensors.wait_frame(0.02)  # nobody emits: times out, no thread to hang
            board.emit()
            board.emit()
            assert sensors.wait_frame(0.0).board_time_s == pytest.approx(0.06)  # the newest
            assert sensors.stats.frames == 3
    finally:
        board.close()


def test_the_fts3_driver_without_a_reader_thread_reports_an_unplug_and_reopens() -> None:
    board = VirtualFTS3Board(paced=False, transport="memory", stable_path="mem://fts3-replug")
    board.start()
    try:
        sensors = FTS3(board.path, reader_thread=False, stale_after_s=5.0)
        board.emit()
        sensors.wait_frame(0.0)
        board.inject(Unplugged(after_bytes=3))
        board.emit()
        with pytest.raises(FTS3LinkLost):
            sensors.wait_frame(0.5)
        assert sensors.lost
        board.replug()
        sensors.reopen()
        board.emit()
        assert sensors.wait_frame(0.0) is not None
        sensors.close()
    finally:
        board.close()


def test_link_errors_on_the_memory_line_are_the_drivers_own() -> None:
    with pytest.raises(LINK_ERRORS.not_found):
        Bus("mem://nobody-serves-this")


def test_a_grasp_loop_answers_every_frame_in_the_simulations_thread() -> None:
    """The guide's example (docs/guide/virtual.md): no thread, every frame answered."""
    from controller import GraspLoop
    from handsim.simulation import Simulation
    from synergy import PostureDecoder

    with Simulation("bottle", lockstep=True, speed=float("inf"), transport="memory") as sim:
        before = threading.active_count()
        hand = RH8D.open(sim.control_port)
        sensors = FTS3(sim.sensor_port, reader_thread=False, stale_after_s=5.0)
        loop = GraspLoop(hand, sensors, PostureDecoder.load(), sim)
        sim.answer_with(loop.cycle)
        loop.grasp("tripod")
        sim.run(1.0)
        assert threading.active_count() == before
        assert sim.stats.frames == 50 and sim.stats.lockstep_timeouts == 0
        assert loop.stats().cycles == 50
        sim.answer_with(None)
        loop.close()
        sensors.close()
        hand.close()


def test_answer_with_needs_the_in_process_line() -> None:
    from handsim.simulation import Simulation

    with Simulation("bottle", transport="pty") as sim, \
            pytest.raises(ValueError, match="in-process"):
        sim.answer_with(lambda: None)
