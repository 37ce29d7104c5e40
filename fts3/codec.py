"""Sans-IO FTS3 codec: bytes in, typed events out; commands and data lines the other way.

The FTS3 wire protocol, pure: no serial port, no sleep, no clock (the h11 model).

A data line is ``@,[<sec>,<ms>,]X1,Y1,Z1,...,X5,Y5,Z5,`` in millinewtons, ended by
``\\n``, ``\\r\\n`` or a lone ``\\r``; the board clock is bounded by its counter
(``MAX_BOARD_SECONDS``, ms 0..999). There is no checksum, so the parser is strict where
a wrong value could slip through: exactly 15 (or, with timestamps, 17) fields, the
vendor's trailing comma required (without it a single lost comma would shift every column after it),
numbers only, magnitudes bounded. '@' is the sync character: a data line glued to the
torn remains of the previous line is still recovered. Lines starting with '#' are command
replies; other printable lines are notices. Nothing the parser is fed can raise.
"""

from __future__ import annotations

import math
import re
import struct

import numpy as np
import numpy.typing as npt

from fts3.errors import CommandSyntaxError
from fts3.frames import (
    COMMAND_ARITY,
    MAX_BOARD_SECONDS,
    N_SENSORS,
    Command,
    CommandName,
    Event,
    ForceFrame,
    Notice,
    Rejected,
    RejectReason,
    Reply,
)

#: Default bound on a plausible reading (the sensor saturates near 30 N).
DEFAULT_MAX_ABS_N = 50.0
#: Default longest line kept; a full timestamped line is about 125 bytes.
DEFAULT_MAX_LINE_BYTES = 256

_N_VALUES = N_SENSORS * 3
_VALUE = rb"(-?\d+(?:\.\d+)?)?"
_DATA_LINE = re.compile(rb"@,(?:(\d+),(\d+),)?" + rb",".join([_VALUE] * _N_VALUES) + rb",")
_PRINTABLE = bytes(range(0x20, 0x7F)) + b"\t"
#: Digits no bound of ``_bounded`` needs fewer of (any shorter number is tried as it is).
_DIGITS = len(str(MAX_BOARD_SECONDS))


def _printable(data: bytes) -> bool:
    return not data.translate(None, _PRINTABLE)


class LineSplitter:
    """Cuts a byte stream into lines without their terminator, with a bounded buffer.

    CR, LF and CRLF each end one line (a CRLF split across two feeds too). A line longer
    than ``max_line_bytes`` is reported as one OVERLONG reject (its bytes up to the last
    '@' among its first ``max_line_bytes + 1``, at most ``max_line_bytes`` of them) and
    dropped, except its final '@' segment if that is short enough to be a line: a data
    line glued to a runaway run survives. The result never depends on how the stream is
    cut into feeds.
    """

    def __init__(self, max_line_bytes: int = DEFAULT_MAX_LINE_BYTES) -> None:
        if max_line_bytes < 1:
            raise ValueError(f"max_line_bytes must be positive, got {max_line_bytes}")
        self._max = max_line_bytes
        self._buffer = bytearray()  # the line so far; once overlong, its last '@' segment
        self._overlong = False
        self._after_cr = False

    def pending(self) -> int:
        """Bytes held while waiting for the end of a line."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[bytes | Rejected]:
        """The lines ``data`` completes (without terminators), and OVERLONG rejects, in order."""
        out: list[bytes | Rejected] = []
        size = len(data)
        start = 1 if self._after_cr and data[:1] == b"\n" else 0
        if size:
            self._after_cr = False
        while True:
            lf = data.find(b"\n", start)
            cr = data.find(b"\r", start, size if lf < 0 else lf)  # a CR before the LF ends first
            end = lf if cr < 0 else cr
            if end < 0:
                break
            if self._buffer or self._overlong or end - start > self._max:
                self._extend(data[start:end], out)
                out.extend(self._end_line())
            else:  # the usual case: a whole line in this read
                out.append(bytes(data[start:end]))
            start = end + 1
            if cr >= 0 and start < size and data[start] == 0x0A:  # CRLF
                start += 1
            self._after_cr = cr >= 0 and start == size
        if start < size:
            self._extend(data[start:], out)
        return out

    def _extend(self, part: bytes, out: list[bytes | Rejected]) -> None:
        """Add ``part`` (no terminator in it) to the current line."""
        buffer = self._buffer
        if not self._overlong:
            if len(buffer) + len(part) <= self._max:
                buffer += part
                return
            known = bytes(buffer) + part
            sync = known.rfind(b"@", 1, self._max + 1)
            out.append(Rejected(RejectReason.OVERLONG, known[: sync if sync > 0 else self._max]))
            self._overlong = True
            buffer[:] = known[sync : self._max + 1] if sync > 0 else b""
            part = known[self._max + 1 :]
        sync = part.rfind(b"@")
        if sync >= 0:
            buffer[:] = part[sync:]
        elif buffer:
            buffer += part
        if len(buffer) > self._max:
            buffer.clear()

    def _end_line(self) -> list[bytes]:
        """The line a terminator ends: the whole line, or an overlong one's final '@' segment."""
        line = bytes(self._buffer)
        self._buffer.clear()
        keep = not self._overlong or line
        self._overlong = False
        return [line] if keep else []


class FrameParser:
    """Incremental parser: ``feed(bytes)`` returns frames, replies, notices and rejects in order.

    ``host_time_s`` stamps the frames of that chunk (the parser has no clock of its own).
    """

    def __init__(
        self,
        *,
        max_abs_n: float = DEFAULT_MAX_ABS_N,
        max_line_bytes: int = DEFAULT_MAX_LINE_BYTES,
    ) -> None:
        if not max_abs_n > 0:
            raise ValueError(f"max_abs_n must be positive, got {max_abs_n}")
        self._max_abs_mn = max_abs_n * 1000.0
        self._lines = LineSplitter(max_line_bytes)

    def pending(self) -> int:
        """Bytes of an unfinished line held for the next ``feed``."""
        return self._lines.pending()

    def feed(self, data: bytes, host_time_s: float = 0.0) -> list[Event]:
        """Every event the lines completed by ``data`` make, in stream order; never raises."""
        events: list[Event] = []
        for line in self._lines.feed(data):
            if isinstance(line, Rejected):
                events.append(line)
            else:
                self._classify(line, host_time_s, events)
        return events

    def _classify(self, line: bytes, host_time_s: float, events: list[Event]) -> None:
        if line[:1] == b"@" and line.find(b"@", 1) < 0:  # a data line alone: the usual case
            events.append(self._data(line, host_time_s))
            return
        head, *segments = line.split(b"@")
        if head.strip():
            events.append(_text_event(head))
        for index, segment in enumerate(segments, start=1):
            raw = b"@" + segment
            if index < len(segments):
                events.append(Rejected(RejectReason.TORN, raw))
            else:
                events.append(self._data(raw, host_time_s))

    def _data(self, raw: bytes, host_time_s: float) -> ForceFrame | Rejected:
        match = _DATA_LINE.fullmatch(raw)
        if match is None:
            return Rejected(_diagnose(raw), raw)
        groups = match.groups()
        sec, ms, fields = groups[0], groups[1], groups[2:]
        if None in fields:  # an absent axis: NaN
            present = [float(field) for field in fields if field is not None]
            values = [math.nan if field is None else float(field) for field in fields]
        else:
            values = present = list(map(float, fields))
        if present and max(map(abs, present)) > self._max_abs_mn:
            return Rejected(RejectReason.OUT_OF_RANGE, raw)
        board_time_s = None
        if sec is not None and ms is not None:
            seconds, milliseconds = _bounded(sec, MAX_BOARD_SECONDS), _bounded(ms, 999)
            if seconds is None or milliseconds is None:
                return Rejected(RejectReason.OUT_OF_RANGE, raw)
            board_time_s = seconds + milliseconds / 1000.0
        # Newtons: the division on Python floats is numpy's, one IEEE division each.
        newtons = _FORCES.pack(*[value / 1000.0 for value in values])
        return ForceFrame.owning(board_time_s, host_time_s,
                                 np.frombuffer(newtons).reshape(N_SENSORS, 3))


_FORCES = struct.Struct(f"{_N_VALUES}d")


def _bounded(digits: bytes, limit: int) -> int | None:
    """The decimal ``digits`` as an int if at most ``limit``, else None (never a huge int)."""
    if len(digits) > _DIGITS and len(digits.lstrip(b"0")) > len(str(limit)):
        return None
    value = int(digits)
    return value if value <= limit else None


def _text_event(line: bytes) -> Reply | Notice | Rejected:
    if not _printable(line):
        return Rejected(RejectReason.GARBAGE, line)
    text = line.decode("ascii")
    return Reply(text) if text.startswith("#") else Notice(text)


def _diagnose(raw: bytes) -> RejectReason:
    """The reason a would-be data line failed the strict pattern."""
    if not _printable(raw):
        return RejectReason.GARBAGE
    fields = raw.split(b",")[1:]
    if not fields or fields[-1] != b"" or len(fields) - 1 not in (_N_VALUES, _N_VALUES + 2):
        return RejectReason.FIELD_COUNT
    return RejectReason.NOT_NUMERIC


def format_frame(
    forces_n: npt.ArrayLike, board_time_s: float | None = None, terminator: bytes = b"\r\n"
) -> bytes:
    """One data line exactly as the board writes it: millinewtons, NaN as an empty field."""
    forces = np.asarray(forces_n, dtype=np.float64)
    if forces.shape != (N_SENSORS, 3):
        raise ValueError(f"forces must have shape ({N_SENSORS}, 3), got {forces.shape}")
    values = forces.ravel().tolist()
    try:  # the usual line, every value finite: round() refuses NaN and the infinities
        fields = _FIELDS % tuple([round(v * 1000.0) for v in values])
    except (ValueError, OverflowError):
        if math.inf in values or -math.inf in values:
            raise ValueError("forces must be finite or NaN (absent)") from None
        fields = "".join("," if v != v else f"{round(v * 1000.0)}," for v in values)  # NaN: ""
    if board_time_s is not None:
        if not (math.isfinite(board_time_s) and board_time_s >= 0):
            raise ValueError(f"board time must be finite and >= 0, got {board_time_s}")
        sec, ms = divmod(round(board_time_s * 1000.0), 1000)
        return f"@,{sec},{ms},{fields}".encode("ascii") + terminator
    return ("@," + fields).encode("ascii") + terminator


#: A data line's force fields, each with its comma.
_FIELDS = "%d," * _N_VALUES


def format_text_line(text: str, terminator: bytes = b"\r\n") -> bytes:
    """A reply (``#OK ...``) or notice line; refuses text that would not parse back as one."""
    if not (text.isascii() and text.strip() and "@" not in text and _printable(text.encode())):
        raise ValueError(f"not a printable one-line reply or notice without '@': {text!r}")
    return text.encode("ascii") + terminator


def encode_command(name: CommandName, *args: int, terminator: bytes = b"\n") -> bytes:
    """A command line, e.g. ``encode_command(CommandName.SET_PERIOD, 20) == b"setperiod,20\\n"``."""
    command = Command(name, tuple(args))
    return ",".join([command.name.value, *map(str, command.args)]).encode("ascii") + terminator


def _milliseconds(seconds: float, what: str) -> int:
    if not math.isfinite(seconds):
        raise ValueError(f"{what} must be a finite number of seconds, got {seconds}")
    return round(seconds * 1000.0)


def encode_set_period(period_s: float) -> bytes:
    """``setperiod`` from seconds (the wire wants whole milliseconds, at least 20)."""
    return encode_command(CommandName.SET_PERIOD, _milliseconds(period_s, "period"))


def encode_set_epoch(epoch_s: float) -> bytes:
    """``setepoch,S,MS``: the board clock then reads ``epoch_s`` now."""
    sec, ms = divmod(_milliseconds(epoch_s, "epoch"), 1000)
    return encode_command(CommandName.SET_EPOCH, sec, ms)


def parse_command(line: bytes) -> Command:
    """The board's side: a received command line (without terminator) as a ``Command``."""
    words = line.strip().split(b",")
    try:
        name = CommandName(words[0].decode("ascii").strip().lower())
    except (UnicodeDecodeError, ValueError):
        raise CommandSyntaxError(f"unknown command: {line!r}") from None
    if len(words) - 1 != COMMAND_ARITY[name]:
        raise CommandSyntaxError(f"{name} takes {COMMAND_ARITY[name]} argument(s): {line!r}")
    try:
        return Command(name, tuple(int(word.strip()) for word in words[1:]))
    except ValueError as error:
        raise CommandSyntaxError(f"bad arguments to {name}: {line!r} ({error})") from None
