"""The device end of a pseudo-terminal: where an emulated board reads and writes its serial bytes.

A pty pair whose slave path a user opens with pyserial exactly like /dev/ttyUSB0.

The emulator keeps the slave open too, so a client that closes and reopens the port
never turns the master into an end-of-file. Closing the endpoint is what unplugging the
device is to the client: its reads and writes fail (EIO) from then on. ``close`` may be
called while another thread reads or writes; it wakes the reader and waits for both.

With ``link``, the endpoint also keeps a symlink at that path pointing at its pty (as udev's
``/dev/serial/by-id/...`` names point at ``/dev/ttyUSB0``), removed on close, so a device that
is unplugged and plugged in again (a new endpoint with the same ``link``) keeps its name.
"""

from __future__ import annotations

import array
import contextlib
import fcntl
import os
import select
import termios
import threading
import tty

from seriallink.timing import sleep_until

_WRITE_WAIT_S = 0.1


class PtyEndpoint:
    """Device side of a pty; ``path`` is the port name to hand to a driver.

    ``nonblocking``: writes never block on a full pty (they wait for room in short slices,
    which is what an emulator that must go on serving wants).
    """

    def __init__(self, link: str | None = None, *, nonblocking: bool = False) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        if nonblocking:
            os.set_blocking(self._master, False)
        self.tty: str = os.ttyname(self._slave)
        self._wake_r, self._wake_w = os.pipe()
        self._read_lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._closed = False
        self._close_lock = threading.Lock()
        self._link = link
        if link is not None:
            fresh = f"{link}.{os.getpid()}.new"
            os.symlink(self.tty, fresh)
            os.replace(fresh, link)  # atomic: the name never points at nothing in between
        self.path: str = self.tty if link is None else link

    def fileno(self) -> int:
        return self._master

    @property
    def closed(self) -> bool:
        return self._closed

    def read(self, max_bytes: int = 4096, timeout: float | None = None) -> bytes:
        """Bytes the client wrote, waiting at most ``timeout`` seconds; b"" if none came
        (or the endpoint is closed, also while waiting)."""
        with self._read_lock:
            if self._closed:
                return b""
            ready, _, _ = select.select([self._master, self._wake_r], [], [], timeout)
            if self._closed or self._master not in ready:
                return b""
            try:
                return os.read(self._master, max_bytes)
            except OSError:
                return b""

    def write(self, data: bytes, at: float | None = None) -> None:
        """Send bytes to the client, all of them (the rest is dropped if it closes meanwhile).

        ``at``: not before this ``time.perf_counter()`` (the caller sleeps until then).
        """
        if at is not None:
            sleep_until(at)
        view = memoryview(data)
        with self._write_lock:
            while view and not self._closed:
                try:
                    written = os.write(self._master, view)
                except BlockingIOError:
                    select.select([], [self._master], [], _WRITE_WAIT_S)
                    continue
                view = view[written:]

    def writable(self) -> bool:
        """Whether a write would not have to wait (the client has left room in the pty)."""
        if self._closed:
            return False
        return bool(select.select([], [self._master], [], 0)[1])

    def unread_by_client(self) -> int:
        """Bytes written to the client that it has not read yet."""
        if self._closed:
            return 0
        return _bytes_waiting(self._slave)

    def discard_input(self) -> None:
        """Drop whatever the client wrote and nobody has read yet."""
        termios.tcflush(self._master, termios.TCIFLUSH)

    def close(self) -> None:
        """Hang up: the client's reads and writes fail from now on. Idempotent."""
        with self._close_lock:
            if self._closed:
                return
            self._closed = True
            os.write(self._wake_w, b"\0")  # a read blocked in select returns at once
            with self._read_lock, self._write_lock:
                for fd in (self._master, self._slave, self._wake_r, self._wake_w):
                    os.close(fd)
        if self._link is not None:
            with contextlib.suppress(OSError):
                if os.readlink(self._link) == self.tty:  # not yet taken by a new endpoint
                    os.unlink(self._link)

    def __enter__(self) -> PtyEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _bytes_waiting(fd: int) -> int:
    count = array.array("i", [0])
    fcntl.ioctl(fd, termios.FIONREAD, count, True)
    return int(count[0])
