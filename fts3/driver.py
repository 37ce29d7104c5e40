"""The FTS3 device driver: a background reader over pyserial, frames out, commands in.

``FTS3`` owns the sensor port. A reader thread feeds the sans-IO parser, so the caller is
never blocked by the serial line; it only waits when it asks to (``wait_frame``,
``frames``, a command waiting for its ``#OK``). All shared state sits behind one
condition variable.

With ``reader_thread=False`` there is no thread: each call first parses what has arrived,
and a call that waits reads the port itself, in the caller's thread. That is for a program
that does everything in one thread, such as a lockstep simulation on an in-process line
(:mod:`seriallink.memory`), where a thread hop per frame would cost more than the frame.

A port opened by name is locked for this driver alone (:func:`seriallink.open_port`). When
the link fails (the board unplugged, its pty closed) the reader logs it once and stops, the
port is closed, and every later call raises :class:`fts3.errors.LinkLostError` at once
until :meth:`FTS3.reopen` succeeds.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import serial

from fts3.codec import FrameParser, encode_command, encode_set_epoch
from fts3.errors import (
    LINK_ERRORS,
    CommandError,
    FTS3Error,
    FTS3TimeoutError,
    LinkLostError,
    StaleStreamError,
)
from fts3.frames import (
    CommandName,
    Event,
    FloatArray,
    ForceFrame,
    Rejected,
    RejectReason,
    Reply,
)
from fts3.geometry import DEFAULT_SETTINGS, SensorSettings, apply_tare, tare_offsets
from seriallink import Link, Worker, open_port

_log = logging.getLogger(__name__)

#: Seconds a blocking read waits, which bounds how long close() takes.
_READ_TIMEOUT_S = 0.05
#: Frames over which the receive rate is measured.
_RATE_WINDOW = 50
#: A board-time step this many periods long or more counts as a gap.
_GAP_FACTOR = 1.5


@dataclass(frozen=True)
class FTS3Stats:
    """A snapshot of what the driver has seen since it opened."""

    frames: int
    rejects: int
    rejects_by_reason: dict[RejectReason, int]
    replies: int
    notices: int
    dropped: int
    timestamp_gaps: int
    missed_frames: int
    rate_hz: float
    last_frame_age_s: float | None
    stale: bool
    last_reject: Rejected | None


class FTS3:
    """An FTS3 board on a port name, pyserial URL or open serial object (context manager).

    ``stale_after_s``: with no frame for longer than this, ``wait_frame`` and ``frames``
    raise :class:`StaleStreamError`. ``period_s`` is the board's streaming period, used to
    count gaps in its timestamps; ``set_period`` keeps it current. A port name is opened
    exclusively (a second client gets :class:`fts3.errors.PortBusyError`); a serial object
    passed in is used as is and not closed by ``close()``, nor reopened by ``reopen()``.
    """

    def __init__(
        self,
        port: str | serial.Serial,
        *,
        settings: SensorSettings = DEFAULT_SETTINGS,
        stale_after_s: float = 0.1,
        baudrate: int = 1_000_000,
        period_s: float = 0.02,
        queue_size: int = 1024,
        command_timeout_s: float = 0.5,
        reader_thread: bool = True,
    ) -> None:
        if not (stale_after_s > 0 and period_s > 0 and queue_size >= 1 and command_timeout_s > 0):
            raise ValueError(
                "stale_after_s, period_s, command_timeout_s and queue_size must be > 0"
            )
        self.settings = settings
        self.stale_after_s = stale_after_s
        self.command_timeout_s = command_timeout_s
        self._period_s = period_s
        self._port_name = port if isinstance(port, str) else None
        self._baudrate = baudrate
        self._serial: Any = _open(port, baudrate) if isinstance(port, str) else port
        self._link = Link(self._serial, LINK_ERRORS)
        self._io = threading.Lock()  # a write, or the reader closing a lost port
        # Calls that do not wait take the lock itself (the condition's enter and exit are
        # Python code, run several times a frame).
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._command_lock = threading.Lock()
        self._latest: ForceFrame | None = None
        self._count = 0
        self._waited = 0
        self._queue: collections.deque[ForceFrame] = collections.deque(maxlen=queue_size)
        self._queue_on = False
        self._consumer = 0  # which frames() iterator owns the queue
        self._dropped = 0
        self._replies: collections.deque[Reply] = collections.deque(maxlen=64)
        self._n_replies = 0
        self._n_notices = 0
        self._rejects: collections.Counter[RejectReason] = collections.Counter()
        self._last_reject: Rejected | None = None
        self._gaps = 0
        self._missed = 0
        self._receipts: collections.deque[float] = collections.deque(maxlen=_RATE_WINDOW)
        self._tare: FloatArray | None = None
        self._tare_frames: list[ForceFrame] | None = None  # raw frames while tare() collects
        self._error: BaseException | None = None
        self._closed = False
        self._opened_at = time.monotonic()
        self._threaded = reader_thread
        self._parser = self._new_parser()
        self._reader = self._start_reader() if reader_thread else None

    # -- frames ---------------------------------------------------------------------------

    def latest(self) -> ForceFrame | None:
        """The most recent frame (``frame.age_s()`` says how old), or None before the first.

        Raises LinkLostError (or FTS3Error) once the link is lost or the reader failed.
        """
        with self._lock:
            self._catch_up()
            self._check_reader()
            return self._latest

    @property
    def lost(self) -> bool:
        """Whether the link is lost (every call but ``stats``, ``close``, ``reopen`` raises)."""
        with self._lock:
            return isinstance(self._error, LinkLostError)

    def wait_frame(self, timeout: float) -> ForceFrame:
        """The newest frame not yet returned by this method, waiting for one if needed.

        A slow caller gets the newest frame, not a backlog (use ``frames()`` for every one).
        Raises StaleStreamError when no frame came for ``stale_after_s``, FTS3TimeoutError
        when none came within ``timeout``, LinkLostError once the link is lost, FTS3Error
        once closed.
        """
        if not timeout >= 0:
            raise ValueError(f"timeout must be >= 0 seconds, got {timeout}")
        deadline = time.monotonic() + timeout
        with self._lock:
            self._catch_up()
            while True:
                stale_at = self._check_stream()
                if self._count > self._waited:
                    self._waited = self._count
                    assert self._latest is not None
                    return self._latest
                now = time.monotonic()
                if now >= deadline:
                    raise FTS3TimeoutError(f"no new FTS3 frame within {timeout:.3f} s")
                self._await(min(deadline, stale_at) - now)

    def frames(self) -> Iterator[ForceFrame]:
        """Every frame from now on, in order; ends when the driver closes.

        Frames are queued from this call on (up to ``queue_size``); a consumer that falls
        further behind loses the oldest ones, counted in ``stats.dropped``. One consumer at
        a time: a second call restarts the queue and ends the first iterator. Raises
        StaleStreamError like ``wait_frame``.
        """
        with self._lock:
            self._consumer += 1
            self._queue.clear()
            self._queue_on = True
            return self._drain_queue(self._consumer)

    def _drain_queue(self, consumer: int) -> Iterator[ForceFrame]:
        try:
            while True:
                with self._lock:
                    self._catch_up()
                    while self._consumer == consumer and not self._queue:
                        if self._closed:
                            return
                        stale_at = self._check_stream()
                        self._await(stale_at - time.monotonic())
                    if self._consumer != consumer:
                        return
                    frame = self._queue.popleft()
                yield frame
        finally:
            with self._lock:
                if self._consumer == consumer:  # a newer iterator keeps its queue
                    self._queue_on = False
                    self._queue.clear()

    def _check_reader(self) -> None:
        """Raise if the link is lost or the reader failed (call under the condition)."""
        error = self._error
        if isinstance(error, LinkLostError):
            raise LinkLostError(str(error), error.port) from error.__cause__
        if error is not None:
            raise FTS3Error(f"the FTS3 reader stopped: {error}") from error

    def _check_stream(self) -> float:
        """Raise if the reader failed or the stream is stale; else the time it turns stale."""
        self._check_reader()
        if self._closed:
            raise FTS3Error("the FTS3 driver is closed")
        last = self._fresh_since()
        now = time.monotonic()
        if now - last > self.stale_after_s:
            raise StaleStreamError(
                f"no FTS3 frame for {now - last:.3f} s (limit {self.stale_after_s:.3f} s)"
            )
        return last + self.stale_after_s

    def _fresh_since(self) -> float:
        """The last frame's arrival, or the (re)opening if no frame came since."""
        if self._latest is None:
            return self._opened_at
        return max(self._opened_at, self._latest.host_time_s)

    # -- tare -----------------------------------------------------------------------------

    def tare(self, n_frames: int = 25) -> FloatArray:
        """Software tare: average the next ``n_frames`` raw frames and subtract that from then on.

        Only frames that arrive after the call count, as read before any earlier tare, and
        that earlier tare stays applied until the new one is ready, so consumers never see
        untared readings; ``wait_frame`` then waits for a frame with the new tare. Raises
        StaleStreamError (or FTS3Error) like ``wait_frame``.
        """
        if n_frames < 1:
            raise ValueError(f"n_frames must be >= 1, got {n_frames}")
        with self._lock:
            if self._tare_frames is not None:
                raise FTS3Error("a software tare is already running")
            self._catch_up()  # what arrived before the call does not count
            collected: list[ForceFrame] = []
            self._tare_frames = collected
            try:
                while len(collected) < n_frames:
                    stale_at = self._check_stream()
                    self._await(stale_at - time.monotonic())
            finally:
                self._tare_frames = None
            self._tare = tare_offsets(collected[:n_frames])
            self._waited = self._count
            return self._tare.copy()

    def clear_tare(self) -> None:
        """Stop subtracting the software tare (frames are then as the board sends them)."""
        with self._lock:
            self._tare = None

    # -- commands -------------------------------------------------------------------------

    def calibrate(self) -> None:
        """Tare on the board (all sensors to zero under the present load); drops a software tare."""
        self._command(encode_command(CommandName.CALIBRATE))
        self.clear_tare()

    def set_period(self, ms: int) -> None:
        """Streaming period in whole milliseconds, at least 20 (else ValueError, nothing sent)."""
        self._command(encode_command(CommandName.SET_PERIOD, ms))
        self._period_s = ms / 1000.0

    def enable_time(self) -> None:
        """Board timestamps on every line (needed for gap counting)."""
        self._command(encode_command(CommandName.ENABLE_TIME))

    def disable_time(self) -> None:
        """Board timestamps off (frames then carry ``board_time_s=None``)."""
        self._command(encode_command(CommandName.DISABLE_TIME))

    def set_epoch(self, epoch_s: float) -> None:
        """Set the board clock so that it reads ``epoch_s`` now."""
        self._command(encode_set_epoch(epoch_s))

    def pause(self) -> None:
        """Stop the stream (``wait_frame`` then reports it stale)."""
        self._command(encode_command(CommandName.PAUSE_DATA))

    def resume(self) -> None:
        """Restart the stream after ``pause``."""
        self._command(encode_command(CommandName.RESUME))

    def get_version(self) -> str:
        """The board's version text (its ``#OK`` reply without the prefix)."""
        return (
            self._command(encode_command(CommandName.GET_VERSION)).text.removeprefix("#OK").strip()
        )

    def _command(self, line: bytes) -> Reply:
        """Send one command line and wait for the next '#' reply; CommandError unless #OK."""
        what = line.strip().decode("ascii")
        with self._command_lock:
            with self._lock:
                self._catch_up()
                self._check_reader()
                self._replies.clear()
            with self._io:
                self._link.write(line)  # LinkLostError if the port failed
            deadline = time.monotonic() + self.command_timeout_s
            with self._lock:
                while not self._replies:
                    self._check_reader()
                    if self._closed:
                        raise FTS3Error(f"no reply to {what!r}: the driver is closed")
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        raise FTS3TimeoutError(
                            f"no reply to {what!r} within {self.command_timeout_s:.3f} s"
                        )
                    self._await(remaining)
                reply = self._replies.popleft()
        if not reply.ok:
            raise CommandError(f"the board refused {what!r}: {reply.text}")
        return reply

    # -- statistics -----------------------------------------------------------------------

    @property
    def stats(self) -> FTS3Stats:
        """A consistent snapshot of the counters, the measured rate and the staleness."""
        with self._lock:
            if self._error is None and not self._closed:
                self._catch_up()
            now = time.monotonic()
            span = self._receipts[-1] - self._receipts[0] if len(self._receipts) > 1 else 0.0
            return FTS3Stats(
                frames=self._count,
                rejects=sum(self._rejects.values()),
                rejects_by_reason=dict(self._rejects),
                replies=self._n_replies,
                notices=self._n_notices,
                dropped=self._dropped,
                timestamp_gaps=self._gaps,
                missed_frames=self._missed,
                rate_hz=(len(self._receipts) - 1) / span if span > 0 else 0.0,
                last_frame_age_s=None if self._latest is None else now - self._latest.host_time_s,
                stale=now - self._fresh_since() > self.stale_after_s,
                last_reject=self._last_reject,
            )

    def frame_counts(self) -> tuple[int, int]:
        """``(frames, missed_frames)`` of :attr:`stats`, without the rest of the snapshot:
        what a control loop reads every cycle."""
        with self._lock:
            if self._error is None and not self._closed:
                self._catch_up()
            return self._count, self._missed

    # -- reader ---------------------------------------------------------------------------

    def _new_parser(self) -> FrameParser:
        return FrameParser(
            max_abs_n=self.settings.max_abs_n, max_line_bytes=self.settings.max_line_bytes
        )

    def _start_reader(self) -> Worker:
        """A reader thread over the present link, with a fresh parser and its own stop flag.

        The loop hands every error to the waiters itself, so nothing is left to re-raise.
        """
        link, parser = self._link, self._new_parser()
        return Worker(lambda stop: self._read_loop(link, parser, stop), name="fts3-reader",
                      keep_error=False).start()

    def _await(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for news (call under the condition): for the reader
        thread's notification, or, without one, by reading the port in this thread."""
        if self._threaded:
            self._cond.wait(timeout)
        elif self._error is None and not self._closed:
            self._read_port(time.monotonic() + max(0.0, timeout))

    def _catch_up(self) -> None:
        """Without a reader thread: parse what has arrived (call under the condition)."""
        if not self._threaded and self._error is None and not self._closed:
            self._read_port(None)

    def _read_port(self, deadline: float | None) -> None:
        """One read in the caller's thread (waiting until ``deadline``; None: what is
        waiting), parsed; a lost link is recorded as the reader thread would record it."""
        try:
            data = self._link.read_waiting() if deadline is None else self._link.read(deadline)
        except LinkLostError as error:
            _log.error("FTS3 link lost: %s", error)
            self._error = error
            self._release_port()
            return
        if data:
            self._handle(self._parser.feed(data, time.monotonic()))

    def _read_loop(self, link: Link, parser: FrameParser, stop: threading.Event) -> None:
        """Feed the parser whatever arrives until stopped; on a lost link record it, say it
        once in the log, close the port (if ours) and end."""
        try:
            while not stop.is_set():
                data = link.read(time.monotonic() + _READ_TIMEOUT_S)
                if data:
                    self._handle(parser.feed(data, time.monotonic()))
        except LinkLostError as error:
            if not stop.is_set():
                _log.error("FTS3 reader stopped: %s", error)
            with self._lock:
                if self._error is None:
                    self._error = error
            self._release_port()
        except Exception as error:  # a defect below us: report it to every waiter
            _log.exception("FTS3 reader failed")
            with self._lock:
                self._error = error
        finally:
            with self._lock:
                self._cond.notify_all()

    def _release_port(self) -> None:
        """Close a port this driver opened (a lost one is never read or written again)."""
        if self._port_name is not None:
            with self._io:
                self._serial.close()

    def _handle(self, events: list[Event]) -> None:
        with self._lock:
            for event in events:
                if isinstance(event, ForceFrame):
                    self._accept(event)
                elif isinstance(event, Reply):
                    self._n_replies += 1
                    self._replies.append(event)
                elif isinstance(event, Rejected):
                    self._rejects[event.reason] += 1
                    self._last_reject = event
                    _log.debug("FTS3 line rejected (%s): %r", event.reason.name, event.raw)
                else:
                    self._n_notices += 1
                    _log.info("FTS3 board says: %s", event.text)
            if self._threaded:  # without a reader thread nobody waits on the condition
                self._cond.notify_all()

    def _accept(self, frame: ForceFrame) -> None:
        if self._tare_frames is not None:
            self._tare_frames.append(frame)
        if self._tare is not None:
            frame = apply_tare(frame, self._tare)
        previous = self._latest
        if (
            previous is not None
            and previous.board_time_s is not None
            and frame.board_time_s is not None
        ):
            steps = (frame.board_time_s - previous.board_time_s) / self._period_s
            if steps >= _GAP_FACTOR:
                self._gaps += 1
                self._missed += round(steps) - 1
        self._latest = frame
        self._count += 1
        self._receipts.append(frame.host_time_s)
        if self._queue_on:
            if len(self._queue) == self._queue.maxlen:
                self._dropped += 1
            self._queue.append(frame)

    # -- lifetime -------------------------------------------------------------------------

    def reopen(self) -> None:
        """Open the port again (same name and settings) after a lost link, with a fresh parser.

        No byte from before the cut reaches the new parser, so no half line is glued to the
        next; counters and the software tare carry on; ``wait_frame`` waits for a frame
        that arrives after this call. Raises the open errors (PortNotFoundError,
        PortBusyError...) while the device is not back, and stays lost until it is; FTS3Error
        if closed or if the port was passed in as an object (reopen that yourself).
        """
        if self._port_name is None:
            raise FTS3Error("reopen() needs a driver that opened its port by name")
        with self._command_lock:
            with self._lock:
                if self._closed:
                    raise FTS3Error("the FTS3 driver is closed")
                if self._error is None:
                    self._error = LINK_ERRORS.lost(
                        f"{self._port_name} is being reopened", self._port_name)
                self._cond.notify_all()
            if self._reader is not None:
                self._reader.stop()
            self._release_port()
            handle = _open(self._port_name, self._baudrate)
            with self._lock:
                self._serial, self._link = handle, Link(handle, LINK_ERRORS)
                self._replies.clear()
                self._waited = self._count
                self._opened_at = time.monotonic()
                self._error = None
                self._parser = self._new_parser()
                if self._threaded:
                    self._reader = self._start_reader()

    def close(self) -> None:
        """Stop the reader and, if this driver opened the port, close it. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._cond.notify_all()
        if self._reader is not None:
            self._reader.stop()
        self._release_port()

    def __enter__(self) -> FTS3:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _open(port: str, baudrate: int) -> Any:
    """Open a port name or pyserial URL at ``baudrate`` for this driver alone, asking FTDI
    for 1 ms latency, and drop what arrived before."""
    handle: Any = open_port(port, baudrate=baudrate, timeout=_READ_TIMEOUT_S, errors=LINK_ERRORS)
    try:
        handle.set_low_latency_mode(True)
    except (AttributeError, OSError, ValueError) as error:
        level = logging.WARNING if "ttyUSB" in port else logging.DEBUG
        _log.log(level, "low-latency mode not set on %s (%s): frames may arrive late", port, error)
    try:
        Link(handle, LINK_ERRORS).discard_input()
    except LinkLostError:
        handle.close()
        raise
    return handle
