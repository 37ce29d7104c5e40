"""An in-process serial line: a device end an emulator serves and a host end a driver opens.

``MemoryEndpoint`` is the device side, the in-process twin of
:class:`~seriallink.pty.PtyEndpoint`: its ``path`` is a ``mem://`` name that
:func:`seriallink.open_port` resolves, in this process only, to a :class:`MemoryPort`, the
host side, which :class:`~seriallink.link.Link` drives like any pyserial port. The bytes are
the same as on a pty; what is gone is the kernel, the thread hop and the sleep.

* Host to device: with a receiver set (:meth:`MemoryEndpoint.set_receiver`), every write is
  handed to it at once, in the writer's thread, so an emulator's reply is in before the
  write returns. Without one, the bytes wait for :meth:`MemoryEndpoint.read`.
* Device to host: :meth:`MemoryEndpoint.write` takes ``at``, the ``time.perf_counter()`` at
  which the bytes become readable (a paced wire, a late reply); until then the host neither
  sees nor counts them, as if they were still on the wire.
* One client at a time (opening a held name raises the family's busy error), and
  :meth:`MemoryEndpoint.close` is the pulled cable: the host's reads and writes raise
  ``OSError(EIO)`` from then on, which :class:`~seriallink.link.Link` reports as a lost link.
"""

from __future__ import annotations

import errno
import itertools
import threading
import time
from collections import deque
from collections.abc import Callable

from seriallink.errors import DEFAULT_ERRORS, ErrorFamily

#: The scheme of in-process port names.
SCHEME = "mem://"
#: How many unread bytes the host's input holds before :meth:`MemoryEndpoint.writable` says
#: no (a pty's buffer is about this size).
CAPACITY = 4096

Receiver = Callable[[bytes], None]

_registry: dict[str, MemoryEndpoint] = {}
_registry_lock = threading.Lock()
_names = itertools.count(1)


def _hung_up(name: str) -> OSError:
    return OSError(errno.EIO, f"{name} was hung up (the device end closed)")


class MemoryEndpoint:
    """Device side of an in-process serial line; ``path`` is the port name a driver opens.

    ``link``: a ``mem://`` name to serve under instead of a fresh one (what a stable
    ``/dev/serial/by-id`` name is to a pty); a new endpoint with the same ``link`` takes the
    name over, as a device plugged in again.
    """

    def __init__(self, link: str | None = None) -> None:
        if link is not None and not link.startswith(SCHEME):
            raise ValueError(f"an in-process port name starts with {SCHEME!r}, got {link!r}")
        self.path: str = link if link is not None else f"{SCHEME}serial-{next(_names)}"
        # The lock guards everything below; calls that do not wait take it directly (the
        # condition's own enter and exit are Python code, run several times a frame).
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._to_host: deque[tuple[float, bytes]] = deque()  # (readable at, bytes)
        self._unread = 0  # the bytes in _to_host
        self._waiting = 0  # threads in a wait on the condition: whom a write must wake
        self._to_device = bytearray()
        self._receiver: Receiver | None = None
        self._closed = False
        self._client: MemoryPort | None = None
        with _registry_lock:
            _registry[self.path] = self

    @property
    def closed(self) -> bool:
        return self._closed

    def set_receiver(self, receiver: Receiver | None) -> None:
        """Hand every host write to ``receiver`` in the writer's thread (None: buffer them)."""
        with self._lock:
            self._receiver = receiver

    def read(self, max_bytes: int = 4096, timeout: float | None = None) -> bytes:
        """Bytes the host wrote, waiting at most ``timeout`` s; b"" if none came or closed."""
        with self._cond:
            if not self._to_device and not self._closed:
                self._waiting += 1
                try:
                    self._cond.wait_for(lambda: self._to_device or self._closed, timeout)
                finally:
                    self._waiting -= 1
            if self._closed:
                return b""
            data = bytes(self._to_device[:max_bytes])
            del self._to_device[:max_bytes]
            return data

    def write(self, data: bytes, at: float | None = None) -> None:
        """Send bytes to the host, readable from ``at`` (``time.perf_counter()``; None: now).

        Dropped if the endpoint is closed, as bytes sent down a pulled cable are.
        """
        if not data:
            return
        with self._lock:
            if self._closed:
                return
            self._to_host.append((0.0 if at is None else at, bytes(data)))
            self._unread += len(data)
            if self._waiting:
                self._cond.notify_all()

    def writable(self) -> bool:
        """Whether the host's input has room (a host that never reads fills it)."""
        with self._lock:
            return self._unread < CAPACITY

    def unread_by_client(self) -> int:
        """Bytes written to the host that it has not read yet (those still on the wire too)."""
        with self._lock:
            return self._unread

    def discard_input(self) -> None:
        """Drop whatever the host wrote and nobody has read yet."""
        with self._lock:
            self._to_device.clear()

    def close(self) -> None:
        """Hang up: the host's reads and writes fail from now on; the name is freed. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._to_host.clear()
            self._unread = 0
            self._cond.notify_all()
        with _registry_lock:
            if _registry.get(self.path) is self:
                del _registry[self.path]

    def __enter__(self) -> MemoryEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # The host side's half, called by MemoryPort under no lock of its own.

    def _attach(self, client: MemoryPort, exclusive: bool) -> bool:
        with self._lock:
            if self._closed or (exclusive and self._client is not None):
                return False
            self._client = client
            return True

    def _detach(self, client: MemoryPort) -> None:
        with self._lock:
            if self._client is client:
                self._client = None

    def _from_host(self, data: bytes, name: str) -> None:
        with self._lock:
            if self._closed:
                raise _hung_up(name)
            receiver = self._receiver
            if receiver is None:
                self._to_device += data
                self._cond.notify_all()
                return
        receiver(bytes(data))  # outside the lock: the reply comes back through write()

    def _ready(self, now: float) -> int:
        """Bytes readable at ``now`` (call under the condition)."""
        count = 0
        for at, chunk in self._to_host:
            if at > now:
                break
            count += len(chunk)
        return count

    def _take(self, size: int, timeout: float | None, name: str) -> bytes:
        """Up to ``size`` readable bytes, waiting at most ``timeout`` s for the first one."""
        clock = time.perf_counter
        give_up = None if timeout is None else clock() + timeout
        with self._cond:
            while True:
                if self._closed:
                    raise _hung_up(name)
                now = clock()
                if self._ready(now):
                    break
                wait = None if give_up is None else give_up - now
                if self._to_host:  # the next chunk is still on the wire
                    due = self._to_host[0][0] - now
                    wait = due if wait is None else min(wait, due)
                if wait is not None and wait <= 0:
                    return b""
                self._waiting += 1
                try:
                    self._cond.wait(wait)
                finally:
                    self._waiting -= 1
            return self._pop_ready(size, now)

    def _pop_ready(self, size: int, now: float) -> bytes:
        """Up to ``size`` of the bytes readable at ``now``, taken (call under the lock)."""
        to_host = self._to_host
        at, chunk = to_host[0]
        if at <= now and len(chunk) <= size and (len(to_host) == 1 or to_host[1][0] > now
                                                  or len(chunk) == size):
            to_host.popleft()  # the usual case: one reply, or one sensor line, all of it
            self._unread -= len(chunk)
            return chunk
        out = bytearray()
        while to_host and len(out) < size and to_host[0][0] <= now:
            at, chunk = to_host.popleft()
            room = size - len(out)
            if len(chunk) > room:
                to_host.appendleft((at, chunk[room:]))
                chunk = chunk[:room]
            out += chunk
        self._unread -= len(out)
        return bytes(out)

    def _take_waiting(self, name: str) -> bytes:
        """Every byte readable now, taken at once (b"" if none): a host's non-blocking read."""
        with self._lock:
            if self._closed:
                raise _hung_up(name)
            if not self._to_host:
                return b""
            return self._pop_ready(self._unread, time.perf_counter())

    def _in_waiting(self, name: str) -> int:
        with self._lock:
            if self._closed:
                raise _hung_up(name)
            return self._ready(time.perf_counter())

    def _reset_input(self) -> None:
        with self._lock:
            now = time.perf_counter()
            while self._to_host and self._to_host[0][0] <= now:
                self._unread -= len(self._to_host.popleft()[1])


class MemoryPort:
    """Host side of an in-process serial line: the pyserial calls :class:`Link` makes.

    ``timeout`` bounds :meth:`read`, which returns what is readable once the first byte is
    (None: no limit; 0: never wait), as :class:`~seriallink.link.Link` uses pyserial's.
    """

    def __init__(self, endpoint: MemoryEndpoint, baudrate: int, timeout: float | None) -> None:
        self.port = endpoint.path
        self.name = endpoint.path
        self.baudrate = baudrate
        self.timeout = timeout
        self._endpoint: MemoryEndpoint | None = endpoint

    @property
    def is_open(self) -> bool:
        return self._endpoint is not None

    def _live(self) -> MemoryEndpoint:
        if self._endpoint is None:
            raise OSError(errno.EBADF, f"{self.port} is closed")
        return self._endpoint

    @property
    def in_waiting(self) -> int:
        return self._live()._in_waiting(self.port)

    def read(self, size: int = 1) -> bytes:
        return self._live()._take(size, self.timeout, self.port)

    def read_waiting(self) -> bytes:
        """Every byte readable now (b"" if none), in one step: what
        :meth:`~seriallink.link.Link.read_waiting` asks of a port."""
        return self._live()._take_waiting(self.port)

    def write(self, data: bytes) -> int:
        self._live()._from_host(bytes(data), self.port)
        return len(data)

    def flush(self) -> None:
        self._live()

    def reset_input_buffer(self) -> None:
        self._live()._reset_input()

    def reset_output_buffer(self) -> None:
        self._live()

    def close(self) -> None:
        endpoint, self._endpoint = self._endpoint, None
        if endpoint is not None:
            endpoint._detach(self)

    def __enter__(self) -> MemoryPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def is_memory_port(url: str) -> bool:
    return url.startswith(SCHEME)


def connect(url: str, *, baudrate: int, timeout: float | None, exclusive: bool = True,
            errors: ErrorFamily = DEFAULT_ERRORS) -> MemoryPort:
    """Open the host end of the in-process line ``url``; the family's errors if it cannot."""
    with _registry_lock:
        endpoint = _registry.get(url)
    if endpoint is None:
        raise errors.not_found(
            f"cannot open {errors.device} {url}: no in-process device of that name; a mem:// "
            "port exists only inside the process that serves it (use its pty path from "
            "another process)", url)
    port = MemoryPort(endpoint, baudrate, timeout)
    if not endpoint._attach(port, exclusive):
        if endpoint.closed:
            raise errors.not_found(f"cannot open {errors.device} {url}: the device was "
                                   "unplugged", url)
        raise errors.busy(f"cannot open {errors.device} {url}: it is already open by another "
                          "client in this process; only one client may use a serial port at a "
                          "time, close the other one first", url, "this process")
    return port
