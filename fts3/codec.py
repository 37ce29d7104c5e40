# Sans-IO FTS3 codec: bytes in, typed events out; commands and data lines the other way.
"""The FTS3 wire protocol, pure: no serial port, no sleep, no clock (the h11 model).

A data line is ``@,[<sec>,<ms>,]X1,Y1,Z1,...,X5,Y5,Z5,`` in millinewtons, ended by
``\\n`` or ``\\r\\n``. There is no checksum, so the parser is strict where a wrong value
could slip through: exactly 15 (or, with timestamps, 17) fields, the vendor's trailing
comma required (without it a single lost comma would shift every column after it),
numbers only, magnitudes bounded. '@' is the sync character: a data line glued to the
torn remains of the previous line is still recovered. Lines starting with '#' are command
replies; other printable lines are notices. Nothing the parser is fed can raise.
"""

from __future__ import annotations

import math
import re

import numpy as np
import numpy.typing as npt

from fts3.errors import CommandSyntaxError
from fts3.frames import (
    COMMAND_ARITY,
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


def _printable(data: bytes) -> bool:
    return not data.translate(None, _PRINTABLE)


class LineSplitter:
    """Cuts a byte stream into lines without their terminator, with a bounded buffer.

    A run longer than ``max_line_bytes`` without a newline is reported as one OVERLONG
    reject and skipped up to the next newline or '@', so the line after it survives.
    """

    def __init__(self, max_line_bytes: int = DEFAULT_MAX_LINE_BYTES) -> None:
        if max_line_bytes < 1:
            raise ValueError(f"max_line_bytes must be positive, got {max_line_bytes}")
        self._max = max_line_bytes
        self._buffer = bytearray()
        self._skipping = False

    def pending(self) -> int:
        """Bytes held while waiting for the end of a line."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[bytes | Rejected]:
        """The lines ``data`` completes (without terminators), and OVERLONG rejects, in order."""
        out: list[bytes | Rejected] = []
        buffer = self._buffer
        buffer += data
        start = 0
        while True:
            if self._skipping:
                start = self._skip(start)
                if self._skipping:
                    break
            end = buffer.find(b"\n", start)
            if end < 0:
                break
            line = bytes(buffer[start : end - 1 if buffer[end - 1 : end] == b"\r" else end])
            start = end + 1
            if len(line) <= self._max:
                out.append(line)
            else:
                out.extend(self._overlong(line, complete=True))
        del buffer[:start]
        if len(buffer) > self._max:
            out.extend(self._overlong(bytes(buffer), complete=False))
        return out

    def _skip(self, start: int) -> int:
        """Drop bytes from ``start`` up to a newline (eaten) or an '@' (kept)."""
        buffer = self._buffer
        end = buffer.find(b"\n", start)
        sync = buffer.find(b"@", start, None if end < 0 else end)
        if sync >= 0:
            self._skipping = False
            return sync
        if end >= 0:
            self._skipping = False
            return end + 1
        return len(buffer)

    def _overlong(self, run: bytes, *, complete: bool) -> list[bytes | Rejected]:
        """Reject an overlong run, keeping a final '@' segment short enough to be a line."""
        sync = run.rfind(b"@", 1)
        keep = sync > 0 and len(run) - sync <= self._max
        cut = sync if keep else len(run)
        out: list[bytes | Rejected] = [Rejected(RejectReason.OVERLONG, run[: min(cut, self._max)])]
        if complete:
            if keep:
                out.append(run[sync:])
            return out
        self._buffer.clear()
        if keep:
            self._buffer += run[sync:]
        else:
            self._skipping = True
        return out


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
        sec, ms, *fields = match.groups()
        values = [math.nan if field is None else float(field) for field in fields]
        limit = self._max_abs_mn
        if any(abs(value) > limit for value in values) or (ms is not None and int(ms) > 999):
            return Rejected(RejectReason.OUT_OF_RANGE, raw)
        board_time_s = None if sec is None or ms is None else int(sec) + int(ms) / 1000.0
        forces = np.array(values, dtype=np.float64).reshape(N_SENSORS, 3) / 1000.0
        return ForceFrame(board_time_s, host_time_s, forces)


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
    if math.inf in values or -math.inf in values:  # a third of numpy's isinf().any() here
        raise ValueError("forces must be finite or NaN (absent)")
    fields = ["" if v != v else str(round(v * 1000.0)) for v in values]  # v != v: NaN
    if board_time_s is not None:
        if not (math.isfinite(board_time_s) and board_time_s >= 0):
            raise ValueError(f"board time must be finite and >= 0, got {board_time_s}")
        sec, ms = divmod(round(board_time_s * 1000.0), 1000)
        fields = [str(sec), str(ms), *fields]
    return ("@," + ",".join(fields) + ",").encode("ascii") + terminator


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
