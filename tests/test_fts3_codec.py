# Tests of the sans-IO FTS3 codec: round trips, vendor lines, rejects, resync, commands.
from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fts3 import (
    Command,
    CommandName,
    CommandSyntaxError,
    Event,
    ForceFrame,
    FrameParser,
    LineSplitter,
    Notice,
    Rejected,
    RejectReason,
    Reply,
    encode_command,
    encode_set_epoch,
    encode_set_period,
    format_frame,
    format_text_line,
    parse_command,
)

PRINTABLE_NO_AT = "".join(chr(c) for c in range(0x20, 0x7F) if chr(c) != "@") + "\t"

millinewtons = st.one_of(st.none(), st.integers(-50_000, 50_000))
board_times = st.one_of(
    st.none(),
    st.builds(lambda s, ms: s + ms / 1000.0, st.integers(0, 2**32 - 1), st.integers(0, 999)),
)


@st.composite
def frames(draw: st.DrawFn) -> ForceFrame:
    values = draw(st.lists(millinewtons, min_size=15, max_size=15))
    forces = np.array([math.nan if v is None else v / 1000.0 for v in values]).reshape(5, 3)
    return ForceFrame(draw(board_times), 0.0, forces)


replies = st.builds(lambda t: Reply("#" + t), st.text(PRINTABLE_NO_AT, max_size=40))
notices = st.builds(
    Notice,
    st.text(PRINTABLE_NO_AT, min_size=1, max_size=40).filter(
        lambda t: t.strip() != "" and not t.startswith("#")
    ),
)
events = st.lists(st.one_of(frames(), replies, notices), max_size=25)
terminators = st.sampled_from([b"\n", b"\r\n", b"\r"])


def encode(event: Event, terminator: bytes) -> bytes:
    if isinstance(event, ForceFrame):
        return format_frame(event.forces_n, event.board_time_s, terminator)
    assert isinstance(event, Reply | Notice)
    return format_text_line(event.text, terminator)


def feed_in_chunks(parser: FrameParser, data: bytes, cuts: list[int]) -> list[Event]:
    out: list[Event] = []
    bounds = [0, *sorted(c % (len(data) + 1) for c in cuts), len(data)]
    for start, end in itertools.pairwise(bounds):
        out.extend(parser.feed(data[start:end]))
    return out


@settings(max_examples=150, deadline=None)
@given(events, st.lists(terminators, min_size=25, max_size=25), st.lists(st.integers(0, 10**6)))
def test_any_valid_stream_split_anywhere_parses_back_exactly(
    sent: list[Event], ends: list[bytes], cuts: list[int]
) -> None:
    data = b"".join(encode(event, end) for event, end in zip(sent, ends, strict=False))
    parser = FrameParser()
    assert feed_in_chunks(parser, data, cuts) == sent
    assert parser.pending() == 0


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=600), st.lists(st.integers(0, 10**6), max_size=8))
def test_bytes_without_sync_character_never_make_a_frame(data: bytes, cuts: list[int]) -> None:
    data = data.replace(b"@", b"")
    parsed = feed_in_chunks(FrameParser(), data, cuts)
    assert not any(isinstance(event, ForceFrame) for event in parsed)


@settings(max_examples=150, deadline=None)
@given(
    st.binary(max_size=600) | st.text(max_size=300).map(lambda t: t.encode("utf-8", "replace")),
    events,
    terminators,
)
def test_after_any_garbage_the_next_lines_parse(
    garbage: bytes, sent: list[Event], end: bytes
) -> None:
    """Garbage yields whatever it yields on its own; what follows a newline is intact."""
    alone = FrameParser().feed(garbage + b"\n")
    valid = b"".join(encode(event, end) for event in sent)
    assert FrameParser().feed(garbage + b"\n" + valid) == alone + sent


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=2000), st.integers(64, 300))
def test_buffer_stays_bounded(data: bytes, limit: int) -> None:
    splitter = LineSplitter(limit)
    for start in range(0, len(data), 97):
        splitter.feed(data[start : start + 97])
        assert splitter.pending() <= limit


def parse_one(line: bytes, parser: FrameParser | None = None) -> Event:
    (event,) = (parser or FrameParser()).feed(line)
    return event


def test_vendor_line_without_timestamps() -> None:
    frame = parse_one(b"@,-1250,33,7,,,,0,0,-30000,,,-812,5,-5,1,\r\n")
    assert isinstance(frame, ForceFrame)
    assert frame.board_time_s is None
    expected = [
        [-1.25, 0.033, 0.007],
        [math.nan] * 3,
        [0.0, 0.0, -30.0],
        [math.nan, math.nan, -0.812],
        [0.005, -0.005, 0.001],
    ]
    np.testing.assert_array_equal(frame.forces_n, expected)


def test_vendor_line_with_timestamps_and_lf() -> None:
    frame = parse_one(b"@,1700000000,250,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,\n")
    assert isinstance(frame, ForceFrame)
    assert frame.board_time_s == pytest.approx(1700000000.25, abs=1e-6)
    np.testing.assert_array_equal(frame.forces_n.ravel(), np.arange(1, 16) / 1000.0)


def test_all_sensors_absent_and_z_only_sensors() -> None:
    empty = parse_one(b"@" + b"," * 16 + b"\r\n")
    assert isinstance(empty, ForceFrame)
    assert np.isnan(empty.forces_n).all()
    z_only = parse_one(b"@,0,0," + b",,-100," * 5 + b"\n")
    assert isinstance(z_only, ForceFrame)
    assert z_only.board_time_s == 0.0
    assert np.isnan(z_only.forces_n[:, :2]).all()
    np.testing.assert_array_equal(z_only.forces_n[:, 2], [-0.1] * 5)


def test_frames_are_stamped_with_the_callers_time_and_immutable() -> None:
    frame = FrameParser().feed(format_frame(np.zeros((5, 3))), host_time_s=12.5)[0]
    assert isinstance(frame, ForceFrame)
    assert frame.host_time_s == 12.5
    assert frame.age_s(now_s=13.0) == 0.5
    with pytest.raises(ValueError):
        frame.forces_n[0, 0] = 1.0


FIFTEEN = b"1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,"
GOOD = b"@," + FIFTEEN + b"\r\n"


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,", RejectReason.FIELD_COUNT),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,", RejectReason.FIELD_COUNT),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15", RejectReason.FIELD_COUNT),  # no trailing comma
        (b"@,5,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,", RejectReason.FIELD_COUNT),  # one time field
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,1e3,", RejectReason.NOT_NUMERIC),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,0x1,", RejectReason.NOT_NUMERIC),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14, 5,", RejectReason.NOT_NUMERIC),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,1_0,", RejectReason.NOT_NUMERIC),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,nan,", RejectReason.NOT_NUMERIC),
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,50001,", RejectReason.OUT_OF_RANGE),
        (b"@,3,1000," + FIFTEEN, RejectReason.OUT_OF_RANGE),  # ms beyond 999
        (b"@,4294967296,0," + FIFTEEN, RejectReason.OUT_OF_RANGE),  # past a 32-bit counter
        (b"@," + b"1" * 40 + b",0," + FIFTEEN, RejectReason.OUT_OF_RANGE),  # not 1.1e39 s
        (b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,\xff,", RejectReason.GARBAGE),
        (b"\x00\x01\x02", RejectReason.GARBAGE),
        (b"#OK \xfe", RejectReason.GARBAGE),
    ],
)
@pytest.mark.parametrize("end", [b"\n", b"\r\n", b"\r"])
def test_bad_line_is_rejected_and_the_next_line_survives(
    line: bytes, reason: RejectReason, end: bytes
) -> None:
    rejected, frame = FrameParser().feed(line + end + GOOD)
    assert rejected == Rejected(reason, line)
    assert isinstance(frame, ForceFrame)
    np.testing.assert_array_equal(frame.forces_n.ravel(), np.arange(1, 16) / 1000.0)


def test_plausibility_limit_is_a_setting() -> None:
    line = b"@,1,2,3,4,5,6,7,8,9,10,11,12,13,14,2001,\n"
    assert isinstance(parse_one(line, FrameParser(max_abs_n=2.0)), Rejected)
    assert isinstance(parse_one(line, FrameParser(max_abs_n=2.001)), ForceFrame)
    with pytest.raises(ValueError):
        FrameParser(max_abs_n=0.0)


def test_torn_line_glued_to_the_next_is_reported_and_the_next_recovered() -> None:
    events = FrameParser().feed(b"@,1,2,3,4,5" + b"@,9,9," + GOOD)
    assert events[:2] == [
        Rejected(RejectReason.TORN, b"@,1,2,3,4,5"),
        Rejected(RejectReason.TORN, b"@,9,9,"),
    ]
    assert isinstance(events[2], ForceFrame) and len(events) == 3


def test_torn_reply_keeps_its_text_and_the_data_after_it() -> None:
    reply, frame = FrameParser().feed(b"#OK calib" + GOOD)
    assert reply == Reply("#OK calib")
    assert isinstance(frame, ForceFrame)


def test_overlong_run_is_rejected_once_and_the_next_line_survives() -> None:
    parser = FrameParser(max_line_bytes=100)
    events: list[Event] = []
    for _ in range(30):
        events += parser.feed(b"x" * 50)
        assert parser.pending() <= 100
    events += parser.feed(b"tail of the run\n" + GOOD)
    assert [type(e) for e in events] == [Rejected, ForceFrame]
    first = events[0]
    assert isinstance(first, Rejected)
    assert first.reason is RejectReason.OVERLONG and len(first.raw) == 100


def test_overlong_run_resyncs_on_a_data_line_without_newline_before_it() -> None:
    events = FrameParser(max_line_bytes=100).feed(b"z" * 300 + GOOD)
    assert events[0] == Rejected(RejectReason.OVERLONG, b"z" * 100)
    assert isinstance(events[1], ForceFrame) and len(events) == 2


def test_blank_lines_are_ignored_and_replies_and_notices_kept_verbatim() -> None:
    events = FrameParser().feed(b"\r\n\n#OK getversion 1.2 \r\nFTS3 boot, 5 sensors\n  \n")
    assert events == [Reply("#OK getversion 1.2 "), Notice("FTS3 boot, 5 sensors")]
    assert isinstance(events[0], Reply) and events[0].ok
    assert not Reply("#ERR unknown").ok


def test_formatter_writes_the_vendor_format() -> None:
    forces = np.full((5, 3), math.nan)
    forces[0] = [-1.2504, 0.0004, 0.0]
    forces[4, 2] = 30.0
    line = format_frame(forces, 17.25)
    assert line == b"@,17,250,-1250,0,0,,,,,,,,,,,,30000,\r\n"
    assert format_frame(forces, None, b"\n").startswith(b"@,-1250,0,0,")


# Whole millinewtons and their halves (round half to even), signed zeros, NaN, big values.
_field_values = st.one_of(
    st.integers(-60_000, 60_000).map(lambda mn: mn / 1000.0),
    st.integers(-120_000, 120_000).map(lambda half: half / 2000.0),
    st.sampled_from([0.0, -0.0, -0.0004, 0.0005, -0.0005, math.nan]),
    st.floats(-1e9, 1e9),
)


@settings(max_examples=300, deadline=None)
@given(
    hnp.arrays(np.float64, (5, 3), elements=_field_values),
    st.one_of(st.none(), st.floats(0, 1e7)),
)
def test_formatter_is_the_vendor_format_field_by_field(
    forces: np.ndarray, board_time_s: float | None
) -> None:
    """The line, spelled out the slow way: whole millinewtons, empty fields for NaN."""
    fields = ["" if math.isnan(v) else str(round(v * 1000.0)) for v in forces.ravel()]
    if board_time_s is not None:
        fields = [*map(str, divmod(round(board_time_s * 1000.0), 1000)), *fields]
    assert format_frame(forces, board_time_s) == ("@," + ",".join(fields) + ",\r\n").encode()


def test_formatter_refuses_what_would_not_parse_back() -> None:
    with pytest.raises(ValueError):
        format_frame(np.zeros((4, 3)))
    with pytest.raises(ValueError):
        format_frame(np.full((5, 3), math.inf))
    one_inf = np.zeros((5, 3))
    one_inf[4, 2] = -math.inf
    with pytest.raises(ValueError):
        format_frame(one_inf)
    with pytest.raises(ValueError):
        format_frame(np.zeros((5, 3)), -1.0)
    for text in ["", "  ", "#OK @ 5", "two\nlines", "caf\u00e9", "bell\x07"]:
        with pytest.raises(ValueError):
            format_text_line(text)


def test_command_encoders_write_every_command() -> None:
    assert encode_command(CommandName.CALIBRATE) == b"calibrate\n"
    assert encode_command(CommandName.ENABLE_TIME) == b"enabletime\n"
    assert encode_command(CommandName.DISABLE_TIME) == b"disabletime\n"
    assert encode_command(CommandName.PAUSE_DATA) == b"pausedata\n"
    assert encode_command(CommandName.RESUME) == b"resume\n"
    assert encode_command(CommandName.GET_VERSION) == b"getversion\n"
    assert encode_command(CommandName.SET_PERIOD, 25) == b"setperiod,25\n"
    assert encode_command(CommandName.SET_EPOCH, 5, 7, terminator=b"\r\n") == b"setepoch,5,7\r\n"
    assert encode_set_period(0.04) == b"setperiod,40\n"
    assert encode_set_epoch(1700000000.125) == b"setepoch,1700000000,125\n"


@pytest.mark.parametrize(
    ("name", "args"),
    [
        (CommandName.SET_PERIOD, (19,)),
        (CommandName.SET_PERIOD, ()),
        (CommandName.SET_EPOCH, (1,)),
        (CommandName.SET_EPOCH, (1, 1000)),
        (CommandName.SET_EPOCH, (-1, 0)),
        (CommandName.SET_EPOCH, (4_294_967_296, 0)),  # past the board's 32-bit second counter
        (CommandName.CALIBRATE, (1,)),
    ],
)
def test_command_encoder_refuses_bad_arguments(name: CommandName, args: tuple[int, ...]) -> None:
    with pytest.raises(ValueError):
        encode_command(name, *args)


def test_commands_take_whole_numbers_and_finite_times_only() -> None:
    assert encode_command(CommandName.SET_PERIOD, np.int64(25)) == b"setperiod,25\n"  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="whole numbers"):
        encode_command(CommandName.SET_PERIOD, 25.5)  # type: ignore[arg-type]
    for seconds in (math.inf, -math.inf, math.nan):
        with pytest.raises(ValueError, match="finite"):
            encode_set_period(seconds)
        with pytest.raises(ValueError, match="finite"):
            encode_set_epoch(seconds)


@st.composite
def commands(draw: st.DrawFn) -> Command:
    name = draw(st.sampled_from(list(CommandName)))
    if name is CommandName.SET_PERIOD:
        return Command(name, (draw(st.integers(20, 100_000)),))
    if name is CommandName.SET_EPOCH:
        return Command(name, (draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 999))))
    return Command(name)


@settings(max_examples=100, deadline=None)
@given(commands(), terminators)
def test_command_round_trip(command: Command, end: bytes) -> None:
    line = encode_command(command.name, *command.args, terminator=end)
    assert parse_command(line.rstrip(b"\r\n")) == command


@pytest.mark.parametrize(
    "line", [b"reboot", b"setperiod", b"setperiod,abc", b"setperiod,5", b"\xff", b"calibrate,1"]
)
def test_board_side_refuses_bad_command_lines(line: bytes) -> None:
    with pytest.raises(CommandSyntaxError):
        parse_command(line)


def test_frames_are_equal_only_when_times_and_every_force_match() -> None:
    forces = np.full((5, 3), math.nan)
    forces[1] = [0.25, -0.5, 1.0]
    frame = ForceFrame(3.5, 7.0, forces)
    assert frame == ForceFrame(3.5, 7.0, forces.copy())  # NaN (absent) equals NaN
    other = forces.copy()
    other[1, 2] = 1.001
    assert frame != ForceFrame(3.5, 7.0, other)
    assert frame != ForceFrame(3.5, 7.5, forces)
    assert frame != ForceFrame(4.5, 7.0, forces)
    assert frame != ForceFrame(None, 7.0, forces)
    assert frame != "frame"
    assert ForceFrame.__eq__(frame, forces) is NotImplemented


def test_the_event_types_in_literal_numbers() -> None:
    from fts3.frames import COMMAND_ARITY, MAX_BOARD_SECONDS, MIN_PERIOD_MS, SENSOR_NAMES

    assert SENSOR_NAMES == ("thumb", "index", "middle", "ring", "little")
    assert MIN_PERIOD_MS == 20 and MAX_BOARD_SECONDS == 4_294_967_295
    assert COMMAND_ARITY == {
        "calibrate": 0, "enabletime": 0, "disabletime": 0, "setepoch": 2, "setperiod": 1,
        "pausedata": 0, "resume": 0, "getversion": 0,
    }  # fmt: skip
    assert Command(CommandName.SET_PERIOD, (20,)).args == (20,)
    assert Command(CommandName.SET_EPOCH, (4_294_967_295, 999)).args == (4_294_967_295, 999)
    assert Command(CommandName.SET_EPOCH, (0, 0)).args == (0, 0)
    for args in [(0, -1), (-1, 0), (0, 1000), (4_294_967_296, 0)]:
        with pytest.raises(ValueError, match="setepoch"):
            Command(CommandName.SET_EPOCH, args)
    with pytest.raises(ValueError, match="shape"):
        ForceFrame(None, 0.0, np.zeros((5, 2)))
    frame = ForceFrame(None, 10.0, np.zeros((5, 3)))
    before = time.monotonic()
    age = frame.age_s()  # from the monotonic clock
    assert before - 10.0 <= age <= time.monotonic() - 10.0
    assert Reply("#OK").ok and not Reply("#ERR").ok and not Reply("OK").ok


def test_the_tangential_magnitude_is_the_length_of_each_vector() -> None:
    from fts3 import FingertipForces

    tangential = np.zeros((5, 3))
    tangential[0] = [0.0, 3.0, 4.0]
    tangential[3] = [0.0, -1.0, 0.0]
    parts = FingertipForces(normal_n=np.arange(5.0), tangential_n=tangential)
    np.testing.assert_array_equal(parts.tangential_magnitude_n, [5.0, 0.0, 0.0, 1.0, 0.0])
    with pytest.raises(ValueError):
        parts.normal_n[0] = 1.0


def test_frames_forces_and_commands_are_immutable() -> None:
    import dataclasses

    from fts3 import FingertipForces

    frame = ForceFrame(1.0, 2.0, np.zeros((5, 3)))
    parts = FingertipForces(normal_n=np.zeros(5), tangential_n=np.zeros((5, 3)))
    command = Command(CommandName.SET_PERIOD, (20,))
    for target, field in [(frame, "host_time_s"), (parts, "normal_n"), (command, "args")]:
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(target, field, None)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.none() | st.integers(-10**7, 10**7) | st.decimals(-10**5, 10**5, places=3),
                min_size=15, max_size=15),
       st.floats(1.0, 100.0))
def test_a_data_line_parses_to_its_numbers_or_is_out_of_range_by_the_rule(
    fields: list[object], limit_n: float
) -> None:
    """Any field absent or a number of any size: NaN and the number / 1000 (to the bit), or
    OUT_OF_RANGE exactly when one present field exceeds the limit."""
    text = [("" if f is None else str(f)).encode() for f in fields]
    line = b"@," + b",".join(text) + b",\n"
    (event,) = FrameParser(max_abs_n=limit_n).feed(line)
    values = [math.nan if f is None else float(t) for f, t in zip(fields, text, strict=True)]
    if any(abs(v) > limit_n * 1000.0 for v in values):
        assert isinstance(event, Rejected) and event.reason is RejectReason.OUT_OF_RANGE
        return
    assert isinstance(event, ForceFrame)
    expected = np.array(values).reshape(5, 3) / 1000.0
    assert event.forces_n.view(np.uint64).tolist() == expected.view(np.uint64).tolist()
    assert not event.forces_n.flags.writeable
