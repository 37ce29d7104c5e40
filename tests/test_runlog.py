# The MCAP run log: what is written reads back exactly, and replay reproduces every command.
"""Round trips of :mod:`controller.runlog` through real MCAP files."""

from __future__ import annotations

import io
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zstandard
from hypothesis import example, given, settings
from hypothesis import strategies as st
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from controller import (
    Command,
    ControllerParams,
    ControllerState,
    GraspType,
    Hold,
    Mode,
    Observation,
    Request,
    step,
)
from controller.runlog import (
    RUN_LOG_ZSTD_LEVEL,
    Run,
    RunLogError,
    RunLogWriter,
    _McapFile,
    _scan,
    read_run,
    replay,
    same_commands,
)

PARAMS = ControllerParams(support_debounce=2, k_grasp_m_per_n=0.01)
odd_values = st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 5e-324, 1e300])
readings = st.one_of(st.floats(-2.0, 20.0), odd_values)


@st.composite
def cycles(draw: st.DrawFn) -> Observation:
    """Observations with realistic and odd readings, absent fingers, stale frames, requests."""
    normal = np.array(draw(st.lists(readings, min_size=5, max_size=5)))
    tangential = np.array(draw(st.lists(readings, min_size=15, max_size=15))).reshape(5, 3)
    angle = draw(st.floats(-math.pi, math.pi))
    c, s = math.cos(angle), math.sin(angle)
    hand = np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])
    pads = np.stack([np.eye(3), hand, hand.T, np.eye(3), hand])
    dt = draw(st.one_of(st.just(0.02), st.floats(0.0, 0.2)))
    request = draw(st.sampled_from(list(Request)))
    grasp_type = draw(st.one_of(st.none(), st.sampled_from(list(GraspType))))
    return Observation(normal, tangential, pads, hand, dt, request, grasp_type)


def _record(path: Path, run: list[Observation], chunk_bytes: int = 64 * 1024) -> list[Command]:
    state = ControllerState.initial(PARAMS)
    commands = []
    with RunLogWriter(path, PARAMS, state, chunk_bytes=chunk_bytes) as log:
        for i, obs in enumerate(run):
            state, cmd = step(state, obs, PARAMS)
            log.write(0.02 * i, obs, cmd, {"index_flexion": 0.1 * i}, latency_s=1e-4 * i)
            commands.append(cmd)
    return commands


@settings(max_examples=25, deadline=None)
@given(st.lists(cycles(), min_size=1, max_size=30))
def test_a_recorded_run_reads_back_and_replays_bit_for_bit(run: list[Observation]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        recorded = _record(path, run)
        back = read_run(path)
        assert back.params == PARAMS
        assert back.initial_state == ControllerState.initial(PARAMS)
        assert same_commands(back.commands, recorded)
        assert same_commands(replay(path), recorded)
        for name in ("normal_n", "tangential_n", "pad_rotations", "hand_orientation", "dt_s"):
            logged = np.array([getattr(o, name) for o in run])
            assert np.array_equal(back.array(name), logged, equal_nan=True), name
            assert np.array_equal(np.signbit(back.array(name)), np.signbit(logged))
        assert [o.request for o in back.observations] == [o.request for o in run]
        assert [o.grasp_type for o in back.observations] == [o.grasp_type for o in run]
        assert back.array("grasp_size_m").shape == (len(run),)
        assert back.array("net_force_world_n").shape == (len(run), 3)
        assert np.array_equal(back.latency_s, 1e-4 * np.arange(len(run)))
        assert np.array_equal(back.time_s, 0.02 * np.arange(len(run)))


def _closing_run(n: int) -> list[Observation]:
    pads = np.stack([np.eye(3)] * 5)
    first = Observation(np.zeros(5), np.zeros((5, 3)), pads, np.eye(3), 0.02, Request.GRASP)
    rest = [Observation(np.full(5, 0.01 * i), np.zeros((5, 3)), pads, np.eye(3), 0.02)
            for i in range(n)]
    return [first, *rest]


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 44), st.sampled_from([0.0, -0.0, 1.0, 1.0 + 2**-52,
                                                               math.nan, math.inf])),
                min_size=1, max_size=20))
def test_arrays_changed_in_place_or_by_one_bit_are_logged_as_they_were(
    edits: list[tuple[int, float]],
) -> None:
    """The writer re-renders an array only when its bits change: the same array object
    edited in place, a flipped zero sign, one ulp, a repeat, all read back bit for bit."""
    pads = np.stack([np.eye(3)] * 5)
    state = ControllerState.initial(PARAMS)
    snapshots = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        with RunLogWriter(path, PARAMS, state) as log:
            for i, (index, value) in enumerate(edits):
                pads.flat[index] = value  # in place: the writer must not trust the object
                obs = Observation(np.ones(5), np.zeros((5, 3)), pads, np.eye(3), 0.02)
                log.write(0.02 * i, obs, step(state, obs, PARAMS)[1])
                snapshots.append(pads.copy())
        logged = read_run(path).array("pad_rotations")
    expected = np.array(snapshots)
    assert np.array_equal(logged, expected, equal_nan=True)
    assert np.array_equal(np.signbit(logged), np.signbit(expected))


def test_replay_with_other_params_gives_other_commands(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    recorded = _record(path, _closing_run(20))
    assert recorded[-1].mode is Mode.GRASP
    slower = replay(path, PARAMS.model_copy(update={"k_grasp_m_per_n": 0.001}))
    assert not same_commands(slower, recorded)
    assert slower[-1].grasp_size_m > recorded[-1].grasp_size_m


class _ParamsWithoutBandRatio:
    """What a log written before ``band_ratio`` existed holds: every other field."""

    def __init__(self, params: ControllerParams) -> None:
        self._params = params

    def model_dump(self, mode: str) -> dict[str, object]:
        dumped = self._params.model_dump(mode=mode)
        del dumped["band_ratio"]
        return dumped


def test_a_log_from_before_the_proportional_band_replays_with_the_fixed_band(
        tmp_path: Path) -> None:
    fixed = PARAMS.model_copy(update={"band_n": 1.0, "band_ratio": 0.0})
    state = ControllerState.initial(fixed)
    recorded = []
    path = tmp_path / "old.mcap"
    with RunLogWriter(path, _ParamsWithoutBandRatio(fixed), state) as log:  # type: ignore[arg-type]
        for i, obs in enumerate(_closing_run(20)):
            state, cmd = step(state, obs, fixed)
            log.write(0.02 * i, obs, cmd)
            recorded.append(cmd)
    assert read_run(path).params == fixed
    assert same_commands(replay(path), recorded)
    proportional = fixed.model_copy(update={"band_ratio": 0.5})
    assert not same_commands(replay(path, proportional), recorded)  # the band_ratio matters


def test_unknown_signal_is_a_key_error(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _record(path, _closing_run(2))
    with pytest.raises(KeyError, match="grip"):
        read_run(path).array("grip")


def test_an_mcap_file_that_is_not_a_run_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        writer.finish()  # type: ignore[no-untyped-call]
    with pytest.raises(RunLogError, match="/controller/start"):
        read_run(path)
    (tmp_path / "text.mcap").write_text("hello")
    with pytest.raises(RunLogError, match="not an MCAP file"):
        read_run(tmp_path / "text.mcap")


@pytest.fixture(scope="module")
def long_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, list[Command]]:
    path = tmp_path_factory.mktemp("long") / "run.mcap"
    recorded = _record(path, _closing_run(500), chunk_bytes=4096)
    return path.read_bytes(), recorded


@pytest.mark.parametrize("keep", [0.3, 0.6, 0.99])
def test_a_log_cut_short_yields_its_complete_cycles_and_says_so(
    tmp_path: Path, long_run: tuple[bytes, list[Command]], keep: float
) -> None:
    data, recorded = long_run
    (tmp_path / "cut.mcap").write_bytes(data[: int(len(data) * keep)])
    back = read_run(tmp_path / "cut.mcap")
    assert back.truncated
    assert 0 < len(back.commands) <= len(recorded)
    assert same_commands(back.commands, recorded[: len(back.commands)])
    assert same_commands(replay(tmp_path / "cut.mcap"), recorded[: len(back.commands)])


def test_a_damaged_chunk_is_detected_not_misread(
    tmp_path: Path, long_run: tuple[bytes, list[Command]]
) -> None:
    data, recorded = long_run
    assert not read_run_bytes(tmp_path, data).truncated
    stream = io.BytesIO(data)
    chunk_ends = [stream.tell() for record in StreamReader(stream, emit_chunks=True).records
                  if isinstance(record, Chunk)]
    damaged = bytearray(data)
    damaged[chunk_ends[len(chunk_ends) // 2] - 10] ^= 0x04  # inside the compressed records
    back = read_run_bytes(tmp_path, bytes(damaged))
    assert back.truncated
    assert 0 < len(back.commands) < len(recorded)
    assert same_commands(back.commands, recorded[: len(back.commands)])


def read_run_bytes(tmp_path: Path, data: bytes) -> Run:
    (tmp_path / "x.mcap").write_bytes(data)
    return read_run(tmp_path / "x.mcap")


# The writer's JSON must hold exactly what ``json`` would write: every value, to the bit.


def _json_value(x: object) -> object:
    """A value as the log stores it: NaN as null, infinities as strings, the rest as is."""
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, list | tuple):
        return [_json_value(v) for v in x]
    return x


def _dumps(x: object) -> bytes:
    return json.dumps(x, allow_nan=False, separators=(",", ":")).encode()


def _exactly(x: object) -> object:
    """Parsed JSON with every number tagged by its type and bits (-0.0 is not 0.0, 1 not 1.0),
    keys in their order."""
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, float):
        return ("float", x.hex())
    if isinstance(x, int):
        return ("int", x)
    if isinstance(x, list):
        return [_exactly(v) for v in x]
    assert isinstance(x, dict)
    return [(k, _exactly(v)) for k, v in x.items()]


def _strict(data: bytes) -> object:
    """The JSON document ``data`` holds; standard JSON only (no NaN or Infinity tokens)."""
    def refuse(token: str) -> object:
        raise AssertionError(f"{token} is not standard JSON")
    return _exactly(json.loads(data, parse_constant=refuse))


def _reference(obs: Observation, cmd: Command, sent: dict[str, object], time_s: float,
               latency_s: float) -> list[bytes]:
    """The three messages of a cycle, each one ``json.dumps`` of the documented object."""
    observation = {name: _json_value(getattr(obs, name).tolist()) for name in
                   ("normal_n", "tangential_n", "pad_rotations", "hand_orientation")}
    observation |= {"dt_s": _json_value(obs.dt_s), "request": obs.request.value,
                    "grasp_type": None if obs.grasp_type is None else obs.grasp_type.value}
    command = {name: _json_value(getattr(cmd, name)) for name in
               ("grasp_size_m", "normal_hat_n", "tangential_hat_n", "f_min_n", "f_max_n",
                "angle_to_gravity_rad")}
    command |= {"grasp_type": cmd.grasp_type.value, "mode": cmd.mode.value,
                "hold": None if cmd.hold is None else cmd.hold.value,
                "net_force_world_n": _json_value(cmd.net_force_world_n),
                "support_count": cmd.support_count, "support_armed": cmd.support_armed}
    cycle = {"time_s": time_s, "latency_s": _json_value(latency_s),
             "sent": {k: _json_value(v) for k, v in sent.items()}}
    return [_dumps(observation), _dumps(command), _dumps(cycle)]


numbers = st.one_of(readings, st.floats(), st.integers(-3, 3),
                    st.floats(-1.0, 1.0).map(np.float64))


@st.composite
def commands(draw: st.DrawFn) -> Command:
    """Commands with any values a caller may hand the writer: odd floats, ints, numpy floats."""
    values = draw(st.lists(numbers, min_size=9, max_size=9))
    return Command(*values[:1], draw(st.sampled_from(list(GraspType))),
                   draw(st.sampled_from(list(Mode))),
                   draw(st.one_of(st.none(), st.sampled_from(list(Hold)))), *values[1:5],
                   (values[5], values[6], values[7]), values[8],
                   draw(st.integers(0, 10**6) | st.booleans()), draw(st.booleans()))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(cycles(), commands(),
                          st.dictionaries(st.sampled_from(["thumb_flexion", "index_flexion",
                                                           "wrist_rotation"]), numbers),
                          st.floats(0.0, 1e6), numbers),
                min_size=1, max_size=6))
def test_every_message_holds_exactly_what_json_would_write(
    run: list[tuple[Observation, Command, dict[str, object], float, float]],
) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        with RunLogWriter(path, PARAMS, ControllerState.initial(PARAMS)) as log:
            for obs, cmd, sent, time_s, latency_s in run:
                log.write(time_s, obs, cmd, sent, latency_s)  # type: ignore[arg-type]
        messages, truncated = _scan(path)
    assert not truncated
    got = [_strict(data) for topic, data, _ in messages if topic != "/controller/start"]
    want = [_strict(text) for cycle in run for text in _reference(*cycle)]
    assert got == want


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 3000),
       st.lists(st.tuples(st.integers(1, 4), st.integers(0, 2**40), st.binary(max_size=300),
                          st.integers(0, 2**32 - 1)), max_size=60))
@example(147 + 31 + 10, [(1, 5, b"x" * 10, 0), (2, 3, b"y", 1)])  # a chunk of exactly its size
def test_the_log_file_is_what_the_mcap_writer_writes(
    chunk_size: int, messages: list[tuple[int, int, bytes, int]]
) -> None:
    """The writer's own message path gives mcap.Writer's file, byte for byte (any chunk
    size, channel order, times out of order, empty and large messages)."""
    ours, theirs = io.BytesIO(), io.BytesIO()
    mine = _McapFile(ours, chunk_size, "", "lib")
    writer = Writer(theirs, chunk_size=chunk_size)
    writer.start(profile="", library="lib")
    assert mine.schema("", "", b"") == writer.register_schema("", "", b"") == 1
    for topic in ("/a", "/b", "/c", "/d"):
        assert mine.channel(topic, "json", 1) == writer.register_channel(topic, "json", 1)
    for channel, time, data, sequence in messages:
        mine.message(channel, time, data, sequence)
        writer.add_message(channel, time, data, time, sequence)
    mine.finish()
    writer.finish()  # type: ignore[no-untyped-call]
    assert ours.getvalue() == theirs.getvalue()


def _two_writers(chunk_size: int, zstd_level: int = 3
                 ) -> tuple[io.BytesIO, io.BytesIO, _McapFile, Writer]:
    """Our writer and mcap's, each on its own buffer, with the schemaless schema and the
    channels /a and /b."""
    ours, theirs = io.BytesIO(), io.BytesIO()
    mine = _McapFile(ours, chunk_size, "", "lib", zstd_level)
    writer = Writer(theirs, chunk_size=chunk_size)
    writer.start(profile="", library="lib")
    mine.schema("", "", b"")
    writer.register_schema("", "", b"")
    for topic in ("/a", "/b"):
        mine.channel(topic, "json", 1)
        writer.register_channel(topic, "json", 1)
    return ours, theirs, mine, writer


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 2000),
       st.lists(st.one_of(
           st.tuples(st.just("message"), st.integers(1, 2), st.integers(0, 2**40),
                     st.binary(max_size=200)),
           st.tuples(st.just("attachment"), st.text(min_size=1, max_size=12),
                     st.integers(0, 2**40), st.binary(max_size=500))), max_size=30))
def test_attachments_are_written_as_the_mcap_writer_writes_them(
    chunk_size: int, records: list[tuple[str, Any, int, bytes]]
) -> None:
    """Attachments between the messages (the URDF of a run log) give mcap.Writer's file,
    byte for byte: the records, their index and the statistics' count."""
    ours, theirs, mine, writer = _two_writers(chunk_size)
    for sequence, (kind, what, time, data) in enumerate(records):
        if kind == "message":
            mine.message(what, time, data, sequence)
            writer.add_message(what, time, data, time, sequence)
        else:
            mine.attachment(time, what, "application/xml", data)
            writer.add_attachment(time, time, what, "application/xml", data)
    mine.finish()
    writer.finish()  # type: ignore[no-untyped-call]
    assert ours.getvalue() == theirs.getvalue()


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 3000),
       st.lists(st.tuples(st.integers(1, 2), st.integers(0, 2**40), st.binary(max_size=300)),
                max_size=40))
def test_the_run_logs_zstd_level_changes_only_the_compressed_bytes(
    chunk_size: int, messages: list[tuple[int, int, bytes]]
) -> None:
    """At the run log's level the file is mcap.Writer's but for the compressed chunk data:
    the same records, chunks that decompress to the same bytes, the same statistics."""
    ours, theirs, mine, writer = _two_writers(chunk_size, RUN_LOG_ZSTD_LEVEL)
    for sequence, (channel, time, data) in enumerate(messages):
        mine.message(channel, time, data, sequence)
        writer.add_message(channel, time, data, time, sequence)
    mine.finish()
    writer.finish()  # type: ignore[no-untyped-call]

    def records(file: io.BytesIO) -> list[Any]:
        out: list[Any] = []
        for record in StreamReader(io.BytesIO(file.getvalue()), emit_chunks=True,
                                   validate_crcs=True).records:
            if isinstance(record, Chunk):
                out.append((zstandard.decompress(record.data,
                                                 max_output_size=record.uncompressed_size),
                            record.uncompressed_crc, record.message_start_time,
                            record.message_end_time))
            elif type(record).__name__ not in ("ChunkIndex", "Footer", "SummaryOffset"):
                out.append(record)  # offsets and the summary's CRC follow the chunks' sizes
        return out
    assert records(ours) == records(theirs)
