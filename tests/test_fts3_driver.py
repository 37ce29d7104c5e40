# The FTS3 driver against the virtual FTS3 board through a real pty, byte for byte.
from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from serial.tools.list_ports_common import ListPortInfo

from fts3 import (
    FTS3,
    CommandError,
    ForceFrame,
    FrameParser,
    FTS3Error,
    FTS3TimeoutError,
    RejectReason,
    StaleStreamError,
    find_fts3_port,
    format_frame,
    fts3_ports,
)
from fts3.emulator import (
    DroppedLines,
    EmptySensor,
    GarbageBytes,
    StalledStream,
    TornLines,
    VirtualFTS3Board,
)
from seriallink.pty import PtyEndpoint


def ramp(k: int) -> np.ndarray:
    """Forces that identify frame k (whole millinewtons, so they survive the wire)."""
    return np.full((5, 3), k / 1000.0) + np.arange(15).reshape(5, 3) / 1000.0


@pytest.fixture
def manual() -> Iterator[tuple[VirtualFTS3Board, FTS3]]:
    """A board that sends a line only on emit(), and a driver patient enough for that."""
    with (
        VirtualFTS3Board(paced=False) as board,
        FTS3(board.path, stale_after_s=2.0) as sensors,
    ):
        yield board, sensors


def test_paced_stream_rate_follows_the_period_and_no_frame_is_lost() -> None:
    with (
        VirtualFTS3Board(force_source=lambda t: np.full((5, 3), -t)) as board,
        FTS3(board.path) as sensors,
    ):
        sensors.enable_time()
        stream = sensors.frames()
        got = [next(stream) for _ in range(50)]
        rate = sensors.stats.rate_hz
        sensors.set_period(40)
        slow = [next(stream) for _ in range(15)][-10:]
        stats = sensors.stats
    times = np.array([f.board_time_s for f in got], dtype=float)
    np.testing.assert_allclose(np.diff(times), 0.02, atol=1e-9)  # consecutive: none lost
    assert 45.0 < rate < 55.0
    np.testing.assert_allclose(np.diff([f.board_time_s for f in slow]), 0.04, atol=1e-9)
    assert board.period_s == 0.04
    np.testing.assert_allclose(got[-1].forces_n, -times[-1], atol=0.0005)
    assert stats.dropped == 0 and stats.timestamp_gaps == 0 and stats.rejects == 0
    host = np.array([f.host_time_s for f in got])
    assert abs(np.median(np.diff(host)) - 0.02) < 0.002  # paced to deadlines, no drift


def test_every_frame_arrives_in_order_while_the_consumer_keeps_up(
    manual: tuple[VirtualFTS3Board, FTS3],
) -> None:
    board, sensors = manual
    stream = sensors.frames()
    received = []
    for k in range(300):
        board.emit(ramp(k))
        received.append(next(stream))
    for k, frame in enumerate(received):
        np.testing.assert_allclose(frame.forces_n, ramp(k), atol=1e-12)
    assert sensors.stats.frames == 300 and sensors.stats.dropped == 0


def test_a_slow_consumer_loses_the_oldest_frames_and_they_are_counted() -> None:
    with VirtualFTS3Board(paced=False) as board, FTS3(board.path, queue_size=10) as sensors:
        stream = sensors.frames()
        for k in range(40):
            board.emit(ramp(k))
        deadline = time.monotonic() + 2.0
        while sensors.stats.frames < 40 and time.monotonic() < deadline:
            time.sleep(0.005)
        kept = [next(stream) for _ in range(10)]
        assert sensors.stats.dropped == 30
    for k, frame in zip(range(30, 40), kept, strict=True):
        np.testing.assert_allclose(frame.forces_n, ramp(k), atol=1e-12)


def test_every_command_round_trips(manual: tuple[VirtualFTS3Board, FTS3]) -> None:
    board, sensors = manual
    assert sensors.get_version() == "FTS3 virtual board 1.0"
    sensors.enable_time()
    assert board.timestamps
    sensors.set_epoch(1000.5)
    board.emit()  # one period later on the manual clock
    assert sensors.wait_frame(1.0).board_time_s == pytest.approx(1000.52, abs=1e-9)
    board.emit()
    assert sensors.wait_frame(1.0).board_time_s == pytest.approx(1000.54, abs=1e-9)
    sensors.disable_time()
    board.emit()
    assert sensors.wait_frame(1.0).board_time_s is None
    sensors.set_period(25)
    assert board.period_s == 0.025
    sensors.pause()
    assert board.paused and board.emit() is None
    sensors.resume()
    assert not board.paused and board.emit() is not None
    assert sensors.stats.replies == 7
    with pytest.raises(ValueError):
        sensors.set_period(19)


def test_board_calibrate_zeroes_the_present_load() -> None:
    load = np.full((5, 3), -1.5)
    bias = np.array([0.1, -0.2, 0.3])
    with (
        VirtualFTS3Board(paced=False, force_source=load, bias_n=bias) as board,
        FTS3(board.path, stale_after_s=2.0) as sensors,
    ):
        board.emit()
        np.testing.assert_allclose(sensors.wait_frame(1.0).forces_n, load + bias)
        sensors.calibrate()
        np.testing.assert_allclose(board.tare_n, load + bias)
        board.set_force_source(np.full((5, 3), -2.0))
        board.emit()
        np.testing.assert_allclose(sensors.wait_frame(1.0).forces_n, -0.5, atol=1e-9)


def test_software_tare_subtracts_the_mean_of_n_frames() -> None:
    with (
        VirtualFTS3Board(bias_n=[[0.2, -0.1, 0.05]], noise_n=0.01, seed=3) as board,
        FTS3(board.path) as sensors,
    ):
        offsets = sensors.tare(20)
        np.testing.assert_allclose(offsets, np.tile([0.2, -0.1, 0.05], (5, 1)), atol=0.01)
        after = np.stack([sensors.wait_frame(1.0).forces_n for _ in range(20)])
        assert abs(after.mean()) < 0.005 and np.abs(after).max() < 0.05
        sensors.calibrate()  # a board tare replaces the software one
        board_tared = sensors.wait_frame(1.0)
        assert np.abs(board_tared.forces_n).max() < 0.05


def tare_while_emitting(board: VirtualFTS3Board, sensors: FTS3, n_frames: int) -> np.ndarray:
    """Run a software tare on a thread while the manual board emits, until it is done."""
    result: list[np.ndarray] = []
    worker = threading.Thread(target=lambda: result.append(sensors.tare(n_frames)))
    worker.start()
    while worker.is_alive():
        board.emit()
        worker.join(0.01)
    assert result, "the tare raised"
    return result[0]


def settle(board: VirtualFTS3Board, sensors: FTS3) -> None:
    """Wait until the driver has taken in every line the board sent."""
    deadline = time.monotonic() + 2.0
    while sensors.stats.frames < board.frames_sent and time.monotonic() < deadline:
        time.sleep(0.002)
    assert sensors.stats.frames == board.frames_sent


def test_a_new_software_tare_uses_raw_frames_only_and_keeps_the_old_one_meanwhile(
    manual: tuple[VirtualFTS3Board, FTS3],
) -> None:
    board, sensors = manual
    board.set_force_source(np.full((5, 3), 0.4))
    np.testing.assert_allclose(tare_while_emitting(board, sensors, 3), 0.4)
    settle(board, sensors)
    before = sensors.stats.frames
    stream = sensors.frames()
    board.emit()
    np.testing.assert_allclose(next(stream).forces_n, 0.0, atol=1e-12)  # tared, not yet waited
    board.set_force_source(np.full((5, 3), 0.7))  # the load changes, then a new tare
    np.testing.assert_allclose(tare_while_emitting(board, sensors, 2), 0.7, atol=1e-12)
    board.emit()
    settle(board, sensors)
    seen = [next(stream).forces_n for _ in range(sensors.stats.frames - before - 1)]
    old = [bool(np.allclose(f, 0.3, atol=1e-12)) for f in seen]  # the first tare still held
    new = [bool(np.allclose(f, 0.0, atol=1e-12)) for f in seen]
    k = old.count(True)
    assert k >= 2 and all(old[:k]) and all(new[k:]) and new[-1], seen


def test_a_second_frames_iterator_takes_over_and_keeps_its_queue(
    manual: tuple[VirtualFTS3Board, FTS3],
) -> None:
    board, sensors = manual
    first = sensors.frames()
    board.emit(ramp(0))
    np.testing.assert_allclose(next(first).forces_n, ramp(0), atol=1e-12)
    second = sensors.frames()
    board.emit(ramp(1))
    assert next(first, None) is None  # superseded: it ends (and cleans up) without stealing
    board.emit(ramp(2))
    for k in (1, 2):
        np.testing.assert_allclose(next(second).forces_n, ramp(k), atol=1e-12)


def test_bad_timeouts_and_settings_are_refused(manual: tuple[VirtualFTS3Board, FTS3]) -> None:
    _, sensors = manual
    for timeout in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="timeout"):
            sensors.wait_frame(timeout)
    with pytest.raises(ValueError):
        FTS3(serial.serial_for_url("loop://"), stale_after_s=float("nan"))


def test_stalled_stream_is_detected_and_the_gap_counted() -> None:
    with VirtualFTS3Board() as board, FTS3(board.path, stale_after_s=0.1) as sensors:
        sensors.enable_time()
        sensors.wait_frame(1.0)
        board.inject(StalledStream(0.4))
        start = time.monotonic()
        with pytest.raises(StaleStreamError):
            while True:
                sensors.wait_frame(1.0)
        assert time.monotonic() - start < 0.3
        assert sensors.stats.stale
        time.sleep(0.35)
        frame = sensors.wait_frame(1.0)
        stats = sensors.stats
        counts = sensors.frame_counts()
    assert not stats.stale and frame.age_s() < 0.1
    assert counts == (stats.frames, stats.missed_frames) and counts[1] > 0
    assert stats.timestamp_gaps == 1 and 15 <= stats.missed_frames <= 22


def test_recovery_after_torn_dropped_and_garbage_lines(
    manual: tuple[VirtualFTS3Board, FTS3],
) -> None:
    board, sensors = manual
    sensors.enable_time()
    stream = sensors.frames()
    board.emit(ramp(0))
    board.inject(TornLines(1))
    board.emit(ramp(1))  # torn: its tail never leaves the board
    board.inject(GarbageBytes(b"\x00\xff\x13garbage\xfe"))
    board.emit(ramp(2))  # glued to the torn line and the garbage, still recovered
    board.inject(DroppedLines(2))
    board.emit(ramp(3))
    board.emit(ramp(4))
    board.inject(GarbageBytes(b"junk\xff\n\x01"))
    board.emit(ramp(5))  # a garbage line, then garbage glued to the front of this one
    board.emit(ramp(6))
    got = [next(stream) for _ in range(4)]
    for k, frame in zip([0, 2, 5, 6], got, strict=True):
        np.testing.assert_allclose(frame.forces_n, ramp(k), atol=1e-12)
        assert frame.board_time_s == pytest.approx(0.02 * (k + 1), abs=1e-9)
    stats = sensors.stats
    assert stats.rejects_by_reason == {RejectReason.TORN: 1, RejectReason.GARBAGE: 2}
    assert stats.timestamp_gaps == 2 and stats.missed_frames == 3
    assert stats.frames == 4


def test_empty_sensor_reads_as_absent_for_its_frames(
    manual: tuple[VirtualFTS3Board, FTS3],
) -> None:
    board, sensors = manual
    stream = sensors.frames()
    board.inject(EmptySensor(3, frames=2))
    for _ in range(3):
        board.emit(np.ones((5, 3)))
    first, second, third = (next(stream) for _ in range(3))
    for frame in (first, second):
        assert np.isnan(frame.forces_n[3]).all()
        np.testing.assert_array_equal(np.delete(frame.forces_n, 3, axis=0), 1.0)
    np.testing.assert_array_equal(third.forces_n, 1.0)


def test_wait_frame_returns_the_newest_and_times_out_without_one(
    manual: tuple[VirtualFTS3Board, FTS3],
) -> None:
    board, sensors = manual
    assert sensors.latest() is None
    with pytest.raises(FTS3TimeoutError):
        sensors.wait_frame(0.05)
    for k in range(3):
        board.emit(ramp(k))
    time.sleep(0.05)
    np.testing.assert_allclose(sensors.wait_frame(1.0).forces_n, ramp(2))  # newest, no backlog
    with pytest.raises(FTS3TimeoutError):
        sensors.wait_frame(0.05)  # nothing new since
    latest = sensors.latest()
    assert latest is not None and 0.05 < latest.age_s() < 1.0


def test_a_refused_command_raises_command_error() -> None:
    """A board that answers #ERR: a real pty served by a tiny responder."""
    with PtyEndpoint() as endpoint:
        stop = threading.Event()

        def refuse() -> None:
            while not stop.is_set():
                if endpoint.read(timeout=0.02):
                    endpoint.write(b"#ERR busy\r\n")

        responder = threading.Thread(target=refuse)
        responder.start()
        try:
            with FTS3(endpoint.path) as sensors, pytest.raises(CommandError, match="#ERR busy"):
                sensors.calibrate()
        finally:
            stop.set()
            responder.join()


def test_a_command_without_reply_times_out() -> None:
    port = serial.serial_for_url("loop://", timeout=0.05)  # echoes: no '#' reply ever comes
    with FTS3(port, command_timeout_s=0.1) as sensors, pytest.raises(FTS3TimeoutError):
        sensors.get_version()
    assert sensors.stats.notices == 1  # the echo surfaced as a notice, not a crash
    assert port.is_open  # a port passed in belongs to the caller
    port.close()


def test_open_and_close_errors_are_typed() -> None:
    with pytest.raises(FTS3Error, match="cannot open"):
        FTS3("/dev/does-not-exist-fts3")
    with VirtualFTS3Board() as board:
        sensors = FTS3(board.path)
        sensors.wait_frame(1.0)
        ended = threading.Event()

        def consume() -> None:
            for _ in sensors.frames():
                pass
            ended.set()

        consumer = threading.Thread(target=consume)
        consumer.start()
        time.sleep(0.05)
        sensors.close()
        sensors.close()
        consumer.join(1.0)
        assert ended.is_set()
        with pytest.raises(FTS3Error, match="closed"):
            sensors.wait_frame(0.1)


def _port(
    device: str, vid: int, pid: int, location: str | None, serial_number: str = ""
) -> ListPortInfo:
    info = ListPortInfo(device, skip_link_detection=True)
    info.vid, info.pid, info.location, info.serial_number = vid, pid, location, serial_number
    return info


def test_discovery_picks_ftdi_interface_b() -> None:
    ports = [
        _port("/dev/ttyUSB0", 0x0403, 0x6010, "1-1.2:1.0"),  # interface A: the servo bus
        _port("/dev/ttyUSB1", 0x0403, 0x6010, "1-1.2:1.1"),  # interface B: the sensors
        _port("/dev/ttyUSB2", 0x0403, 0x6001, "1-1.3:1.1"),  # another FTDI chip
        _port("/dev/cu.usbserial-FT7B", 0x0403, 0x6010, None, "FT7B"),  # FTDI's macOS driver
        _port("/dev/cu.usbserial-FT7A", 0x0403, 0x6010, None, "FT7A"),
    ]
    assert fts3_ports(ports) == ["/dev/cu.usbserial-FT7B", "/dev/ttyUSB1"]
    assert find_fts3_port(ports[:3]) == "/dev/ttyUSB1"
    with pytest.raises(FTS3Error, match="found none"):
        find_fts3_port(ports[:1])
    with pytest.raises(FTS3Error, match="found /dev/cu"):
        find_fts3_port(ports)


def test_board_answers_raw_command_lines_like_the_firmware() -> None:
    with VirtualFTS3Board(paced=False) as board, serial.Serial(board.path, timeout=1.0) as port:
        for line, reply in [
            (b"bogus\r\n", b"#ERR unknown command\r\n"),
            (b"setperiod,5\n", b"#ERR bad arguments\r\n"),
            (b"setperiod\n", b"#ERR bad arguments\r\n"),
            (b" SetPeriod,30 \r\n", b"#OK setperiod\r\n"),
            (b"getversion\n", b"#OK FTS3 virtual board 1.0\r\n"),
        ]:
            port.write(line)
            assert port.readline() == reply
        assert board.period_s == 0.03


def test_board_noise_is_seeded_and_per_axis() -> None:
    noise = np.array([0.0, 0.01, 0.1])

    def record(seed: int) -> list[bytes | None]:
        with VirtualFTS3Board(paced=False, noise_n=noise, bias_n=0.5, seed=seed) as board:
            return [board.emit() for _ in range(150)]

    first, again, other = record(7), record(7), record(8)
    assert first == again and first != other and None not in first
    parser = FrameParser()
    frames = [e for line in first if line for e in parser.feed(line) if isinstance(e, ForceFrame)]
    stack = np.stack([frame.forces_n for frame in frames])
    np.testing.assert_array_equal(stack[:, :, 0], 0.5)  # no noise on x
    np.testing.assert_allclose(stack.std(axis=(0, 1)), noise, atol=0.01, rtol=0.2)
    np.testing.assert_allclose(stack.mean(axis=(0, 1)), 0.5, atol=0.02)


@pytest.mark.parametrize(
    "settings",
    [{"period_s": float("nan")}, {"period_s": 0.019}, {"noise_n": -0.1}, {"bias_n": np.inf}],
)
def test_board_refuses_bad_settings(settings: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        VirtualFTS3Board(**settings)  # type: ignore[arg-type]


def test_board_saturates_at_its_range() -> None:
    with VirtualFTS3Board(paced=False, range_n=30.0) as board:
        line = board.emit(np.full((5, 3), -80.0))
    assert line is not None
    (frame,) = FrameParser().feed(line)
    assert isinstance(frame, ForceFrame)
    np.testing.assert_array_equal(frame.forces_n, -30.0)


@settings(max_examples=25, deadline=None)
@given(
    loads=hnp.arrays(np.float64, (4, 5, 3), elements=st.floats(-40, 40) | st.just(np.nan)),
    noise=hnp.arrays(np.float64, 3, elements=st.sampled_from([0.0, 0.003, 0.5])),
    bias=st.floats(-1, 1),
    present=hnp.arrays(np.bool_, (5, 3)),
    kind=st.sampled_from(["array", "list", "float32"]),
    seed=st.integers(0, 2**32 - 1),
)
def test_board_lines_are_the_documented_reading_byte_for_byte(
    loads: np.ndarray, noise: np.ndarray, bias: float, present: np.ndarray, kind: str, seed: int
) -> None:
    """force + bias + noise, saturated, absent axes empty: recomputed the slow way and
    compared with what arrives through the pty, for every kind of force source output."""
    outputs = {"array": list(loads), "list": [a.tolist() for a in loads],
               "float32": [a.astype(np.float32) for a in loads]}[kind]
    calls = iter(outputs)
    rng = np.random.default_rng(seed)
    with (
        VirtualFTS3Board(paced=False, force_source=lambda _t: next(calls), noise_n=noise,
                         bias_n=bias, present=present, range_n=30.0, seed=seed) as board,
        serial.Serial(board.path, timeout=1.0) as port,
    ):
        for out in outputs:
            reading = np.asarray(out, dtype=np.float64) + bias - 0.0
            if noise.any():
                reading = reading + rng.normal(0.0, 1.0, (5, 3)) * noise
            reading = np.where(present, np.clip(reading, -30.0, 30.0), np.nan)
            expected = format_frame(reading)
            assert board.emit() == expected
            assert port.readline() == expected
