"""The emulated FTS3 sensor board: streams data lines on its own pty and obeys its commands.

``VirtualFTS3Board`` speaks the exact wire format of :mod:`fts3.codec` on a pty, or in process
(``transport="memory"``, :mod:`seriallink.memory`): there no thread serves the commands, each
is answered in the host's thread as it writes it, and ``emit`` puts its line straight into the
host's input.

Two clocks: ``paced=True`` (default) streams on a timer thread that sleeps to deadlines
(frame k leaves at start + k * period, so there is no drift), ``paced=False`` sends a line
only when a simulator calls :meth:`emit`, and the board clock then advances one period per
frame. Forces come from a settable source (a constant, or a callable of board time in
seconds) or from ``emit(forces)``; all are newtons in the sensor frame, which under the
default :class:`fts3.SensorSettings` is the pad frame (pressing gives a negative X). With
the manual clock the source is called only from ``emit`` (and ``calibrate`` tares the
last frame's forces); with the timer thread it is called from that thread, and by
``calibrate`` from the command thread (always under the board's lock).

What the board reads is ``force + bias - tare + noise`` (noise seeded), saturated at
``range_n`` (the sensor's range, about 30 N) and rounded to 1 mN; ``present`` (5, 3) marks
the axes fitted (False: an empty field, e.g. a Z-only or a missing sensor).
Faults (:class:`TornLines`, :class:`DroppedLines`, :class:`EmptySensor`,
:class:`GarbageBytes`, :class:`StalledStream`, :class:`Unplugged`) are injected with
:meth:`inject`. Unplugging closes the pty, so the client's reads fail as on a pulled USB
cable; :meth:`replug` serves a new pty, at the same ``path`` when the board was made with
``stable_path`` (a symlink, as udev's ``/dev/serial/by-id/...`` names are).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType

import numpy as np
import numpy.typing as npt

from fts3.codec import LineSplitter, format_frame, format_text_line, parse_command
from fts3.errors import CommandSyntaxError
from fts3.frames import N_SENSORS, Command, CommandName, FloatArray
from seriallink.endpoint import DeviceEndpoint, Transport, make_endpoint
from seriallink.worker import Worker

ForceSource = Callable[[float], npt.ArrayLike]

_COMMAND_POLL_S = 0.05
_SHAPE = (N_SENSORS, 3)
#: How long an unplug mid-line waits for the client to read the bytes sent before it.
_CUT_DRAIN_S = 0.2


@dataclass(frozen=True)
class TornLines:
    """The next ``count`` lines are cut short (their end and terminator never sent)."""

    count: int = 1


@dataclass(frozen=True)
class DroppedLines:
    """The next ``count`` lines are never sent (the board clock runs on: a timestamp gap)."""

    count: int = 1


@dataclass(frozen=True)
class EmptySensor:
    """Sensor ``sensor`` (0 thumb .. 4 little) sends empty fields for ``frames`` lines
    (None: until :meth:`VirtualFTS3Board.clear_faults`)."""

    sensor: int
    frames: int | None = None


@dataclass(frozen=True)
class GarbageBytes:
    """Bytes written just before the next line: ``data``, or ``length`` seeded random bytes."""

    data: bytes | None = None
    length: int = 16


@dataclass(frozen=True)
class StalledStream:
    """No line for ``duration_s`` of board time (None: until ``clear_faults``)."""

    duration_s: float | None = None


@dataclass(frozen=True)
class Unplugged:
    """The board is unplugged while sending its next line (a data line or a reply): only its
    first ``after_bytes`` bytes go out (at most all but the terminator), the client reads
    them, then the pty closes. :meth:`VirtualFTS3Board.replug` plugs it in again."""

    after_bytes: int = 0


Fault = TornLines | DroppedLines | EmptySensor | GarbageBytes | StalledStream | Unplugged


def _per_axis(value: npt.ArrayLike, name: str) -> FloatArray:
    try:
        return np.broadcast_to(np.asarray(value, dtype=np.float64), (N_SENSORS, 3)).copy()
    except ValueError:
        raise ValueError(f"{name} must broadcast to ({N_SENSORS}, 3)") from None


class VirtualFTS3Board:
    """An FTS3 board on its own pty (``.path``); ``start()`` it, ``close()`` it."""

    def __init__(
        self,
        *,
        period_s: float = 0.02,
        force_source: ForceSource | npt.ArrayLike | None = None,
        noise_n: npt.ArrayLike = 0.0,
        bias_n: npt.ArrayLike = 0.0,
        seed: int = 0,
        paced: bool = True,
        present: npt.ArrayLike = True,
        range_n: float = 30.0,
        version: str = "FTS3 virtual board 1.0",
        terminator: bytes = b"\r\n",
        stable_path: str | None = None,
        transport: Transport = "pty",
    ) -> None:
        if not period_s >= 0.02:  # NaN too: it would stream without pause
            raise ValueError(f"the FTS3 period is at least 0.02 s, got {period_s}")
        format_text_line(version)  # refuse a version text that would not parse back
        self._period_s = period_s
        self._noise = _per_axis(noise_n, "noise_n")
        self._noisy = bool(self._noise.any())
        self._bias = _per_axis(bias_n, "bias_n")
        if not (np.all(self._noise >= 0) and np.all(np.isfinite(self._noise + self._bias))):
            raise ValueError("noise_n must be finite and >= 0, bias_n finite (newtons)")
        if not range_n > 0:
            raise ValueError(f"range_n must be positive, got {range_n}")
        self._range_n = range_n
        self._absent = ~np.broadcast_to(np.asarray(present, dtype=bool), (N_SENSORS, 3))
        self._all_present = not self._absent.any()
        self._rng = np.random.default_rng(seed)
        self._paced = paced
        self._version = version
        self._terminator = terminator
        self._lock = threading.RLock()
        self._source: ForceSource | None = None
        self._last_forces: FloatArray = np.zeros((N_SENSORS, 3))
        self.set_force_source(force_source)
        self._timestamps = False
        self._paused = False
        self._epoch_offset_s = 0.0
        self._tare: FloatArray = np.zeros((N_SENSORS, 3))
        self._tared = False  # whether any offset of the tare is not 0
        self._manual_uptime_s = 0.0
        self._cut_after: int | None = None
        self.clear_faults()
        self.frames_sent = 0
        self.lines_lost_to_overflow = 0
        self.lines_lost_unplugged = 0
        self._stable_path = stable_path
        self._transport: Transport = transport
        self._commands = LineSplitter()  # the in-process line's (the thread keeps its own)
        self._endpoint: DeviceEndpoint | None = self._plug_in()
        self.path: str = self._endpoint.path
        self._t0 = time.monotonic()
        self._stop = threading.Event()  # closing: both threads end, nothing is sent
        self._workers: list[Worker] = []
        self._started = False

    # -- configuration --------------------------------------------------------------------

    def set_force_source(self, source: ForceSource | npt.ArrayLike | None) -> None:
        """A callable ``fn(board_time_s) -> (5, 3)`` newtons, a constant array, or None (zero)."""
        if source is None or callable(source):
            function = source
        else:
            constant = _per_axis(source, "force_source")
            function = lambda _t: constant  # noqa: E731
        with self._lock:
            self._source = function

    def inject(self, fault: Fault) -> None:
        """Apply ``fault`` from the next line on (counts add up; a stall restarts)."""
        with self._lock:
            if isinstance(fault, TornLines):
                self._torn += fault.count
            elif isinstance(fault, DroppedLines):
                self._dropped += fault.count
            elif isinstance(fault, EmptySensor):
                if not 0 <= fault.sensor < N_SENSORS:
                    raise ValueError(f"sensor must be 0..{N_SENSORS - 1}, got {fault.sensor}")
                self._empty[fault.sensor] = fault.frames
            elif isinstance(fault, Unplugged):
                if fault.after_bytes < 0:
                    raise ValueError(f"after_bytes must be >= 0, got {fault.after_bytes}")
                self._cut_after = fault.after_bytes
            elif isinstance(fault, GarbageBytes):
                data = fault.data
                if data is None:
                    data = self._rng.integers(0, 256, fault.length, dtype=np.uint8).tobytes()
                self._garbage += data
            else:
                duration = np.inf if fault.duration_s is None else fault.duration_s
                self._stall_until_s = self._uptime_s() + duration

    def clear_faults(self) -> None:
        """End every injected fault; garbage not yet sent is discarded."""
        with self._lock:
            self._torn = 0
            self._dropped = 0
            self._empty: dict[int, int | None] = {}
            self._garbage = b""
            self._stall_until_s = -np.inf
            self._cut_after = None

    # -- what tests and simulators inspect ------------------------------------------------

    @property
    def plugged(self) -> bool:
        """Whether the board is plugged in (its pty open)."""
        return self._endpoint is not None

    @property
    def period_s(self) -> float:
        """The streaming period now (``setperiod`` changes it)."""
        return self._period_s

    @property
    def timestamps(self) -> bool:
        """Whether lines carry the board time (``enabletime``)."""
        return self._timestamps

    @property
    def paused(self) -> bool:
        """Whether ``pausedata`` stopped the stream."""
        return self._paused

    @property
    def tare_n(self) -> FloatArray:
        """The offsets the last ``calibrate`` subtracts (5, 3), newtons."""
        with self._lock:
            return self._tare.copy()

    def board_time_s(self) -> float:
        """The board clock now (uptime plus any ``setepoch`` shift)."""
        with self._lock:
            return self._uptime_s() + self._epoch_offset_s

    # -- streaming ------------------------------------------------------------------------

    def emit(self, forces_n: npt.ArrayLike | None = None) -> bytes | None:
        """Send one frame now (the manual clock's tick); returns the bytes sent, or None.

        ``forces_n`` overrides the force source for this frame. Without a timer thread the
        board clock first advances by one period, so frame k is stamped k periods after
        start, as with the timer (k = 1, 2, ...).
        """
        with self._lock:
            if not self._paced:
                self._manual_uptime_s += self._period_s
            return self._frame(self._uptime_s(), forces_n)

    def _uptime_s(self) -> float:
        return time.monotonic() - self._t0 if self._paced else self._manual_uptime_s

    def _forces_at(self, board_time_s: float) -> FloatArray:
        if self._source is not None:
            out = self._source(board_time_s)
            # A float64 (5, 3) array (PadForceSource, a constant) only needs copying.
            exact = isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == _SHAPE
            self._last_forces = np.array(out) if exact else _per_axis(out, "force source output")
        return self._last_forces

    def _frame(self, uptime_s: float, forces_n: npt.ArrayLike | None) -> bytes | None:
        """Build and send the frame for ``uptime_s`` with the faults that apply."""
        if self._paused:
            return None
        board_time = uptime_s + self._epoch_offset_s
        if forces_n is None:
            forces = self._forces_at(board_time)
        else:
            forces = self._last_forces = _per_axis(forces_n, "forces_n")
        # x - 0.0 is x to the bit: with no tare (the usual case) one operation, not two.
        reading = forces + self._bias
        if self._tared:
            reading -= self._tare
        if self._noisy:  # standard_normal: the draws of normal(0.0, 1.0), for less
            reading += self._rng.standard_normal(_SHAPE) * self._noise
        np.minimum(np.maximum(reading, -self._range_n, out=reading), self._range_n, out=reading)
        if not self._all_present:
            reading[self._absent] = np.nan
        for sensor, left in list(self._empty.items()):
            reading[sensor] = np.nan
            if left is not None:
                if left <= 1:
                    del self._empty[sensor]
                else:
                    self._empty[sensor] = left - 1
        if uptime_s < self._stall_until_s:
            return None
        if self._dropped:
            self._dropped -= 1
            return None
        line = format_frame(reading, board_time if self._timestamps else None, self._terminator)
        if self._torn:
            self._torn -= 1
            line = line[: int(self._rng.integers(1, len(line) - len(self._terminator)))]
        line, self._garbage = self._garbage + line, b""
        if not self._send(line):
            return None
        self.frames_sent += 1
        return line

    def _stream(self, stop: threading.Event) -> None:
        """Timer thread: frame k at start + k * period, sleeping to each deadline."""
        deadline = time.monotonic() + self._period_s
        while not stop.wait(max(0.0, deadline - time.monotonic())):
            with self._lock:
                self._frame(deadline - self._t0, None)
                period = self._period_s
            deadline += period
            now = time.monotonic()
            if now - deadline > period:  # fell behind (machine stalled): skip, never burst
                deadline += (now - deadline) // period * period

    def _send(self, data: bytes) -> bool:
        """Write unless nobody reads and the pty is full (then the bytes are lost, as on USB),
        or the board is unplugged; an :class:`Unplugged` fault cuts this line and unplugs."""
        with self._lock:
            endpoint = self._endpoint
            if self._stop.is_set() or endpoint is None:
                self.lines_lost_unplugged += endpoint is None
                return False
            if self._cut_after is not None:
                cut, self._cut_after = self._cut_after, None
                endpoint.write(data[: min(cut, len(data) - len(self._terminator))])
                deadline = time.monotonic() + _CUT_DRAIN_S
                while endpoint.unread_by_client() and time.monotonic() < deadline:
                    time.sleep(0.001)
                self.unplug()
                return False
            if not endpoint.writable():
                self.lines_lost_to_overflow += 1
                return False
            endpoint.write(data)
            return True

    # -- plugging -------------------------------------------------------------------------

    def _plug_in(self) -> DeviceEndpoint:
        if self._transport == "pty":
            return make_endpoint("pty", self._stable_path)
        self._commands = LineSplitter()  # plugged in again: no half command from before
        return make_endpoint("memory", self._stable_path, receiver=self._receive)

    def unplug(self) -> None:
        """Pull the cable now: the pty closes, the client's reads and writes fail, lines the
        board would send meanwhile are lost (``lines_lost_unplugged``). Idempotent."""
        with self._lock:
            if self._endpoint is not None:
                self._endpoint.close()
                self._endpoint = None

    def replug(self) -> str:
        """Plug the board in again on a new pty (at the same ``path`` with ``stable_path``)
        and return its path; the board keeps its clock and settings. Idempotent."""
        with self._lock:
            if self._endpoint is None and not self._stop.is_set():
                self._endpoint = self._plug_in()
                self.path = self._endpoint.path
            return self.path

    # -- commands -------------------------------------------------------------------------

    def _serve_commands(self, stop: threading.Event) -> None:
        lines, served = LineSplitter(), self._endpoint
        while not stop.is_set():
            endpoint = self._endpoint
            if endpoint is None:  # unplugged: nothing can arrive
                stop.wait(_COMMAND_POLL_S)
                continue
            if endpoint is not served:  # plugged in again: no half command from before
                lines, served = LineSplitter(), endpoint
            data = endpoint.read(timeout=_COMMAND_POLL_S)
            if data:
                self._obey(lines, data)

    def _receive(self, data: bytes) -> None:
        """The in-process line: a host write, answered now in the host's thread."""
        if not self._stop.is_set():
            self._obey(self._commands, data)

    def _obey(self, lines: LineSplitter, data: bytes) -> None:
        """Answer every whole command line in ``data``."""
        for line in lines.feed(data):
            if isinstance(line, bytes) and line.strip():
                self._send(format_text_line(self._answer(line), self._terminator))

    def _answer(self, line: bytes) -> str:
        try:
            command = parse_command(line)
        except CommandSyntaxError:
            word = line.split(b",")[0].decode("ascii", errors="replace")
            known = word.strip().lower() in {name.value for name in CommandName}
            return "#ERR bad arguments" if known else "#ERR unknown command"
        with self._lock:
            return self._execute(command)

    def _execute(self, command: Command) -> str:
        name = command.name
        if name is CommandName.CALIBRATE:
            # Manual clock: tare what the last frame carried, so the source is only ever
            # called from emit(), on the simulator's thread.
            forces = self._forces_at(self.board_time_s()) if self._paced else self._last_forces
            self._tare = forces + self._bias
            self._tared = bool(self._tare.any())
        elif name is CommandName.ENABLE_TIME:
            self._timestamps = True
        elif name is CommandName.DISABLE_TIME:
            self._timestamps = False
        elif name is CommandName.SET_EPOCH:
            sec, ms = command.args
            self._epoch_offset_s = sec + ms / 1000.0 - self._uptime_s()
        elif name is CommandName.SET_PERIOD:
            self._period_s = command.args[0] / 1000.0
        elif name is CommandName.PAUSE_DATA:
            self._paused = True
        elif name is CommandName.RESUME:
            self._paused = False
        else:
            return f"#OK {self._version}"
        return f"#OK {name.value}"

    # -- lifetime -------------------------------------------------------------------------

    def start(self) -> VirtualFTS3Board:
        """Start serving commands (a thread on a pty; in process they are answered as they
        come) and, when paced, streaming. Idempotent."""
        if not self._started:
            self._started = True
            targets = [self._serve_commands] if self._transport == "pty" else []
            targets += [self._stream] if self._paced else []
            self._t0 = time.monotonic()
            for target in targets:
                worker = Worker(target, name="virtual-fts3", stop=self._stop, keep_error=False)
                self._workers.append(worker.start())
        return self

    def close(self) -> None:
        """Stop the threads and close the pty. Idempotent."""
        self._stop.set()
        for worker in self._workers:
            worker.stop()
        self.unplug()

    def __enter__(self) -> VirtualFTS3Board:
        return self.start()

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
