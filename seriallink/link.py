"""The bytes on an open port: flush, write and deadline-bounded reads, every failure a lost link.

``Link``: the few byte operations a driver needs, each as cheap as the port allows.

A pyserial port on a POSIX system is driven through its file descriptor: one ``select`` with
the time left to a deadline, then one ``os.read`` of whatever has arrived; ``tcflush`` to
drop stale input; ``os.write``. Nothing reconfigures the port (pyserial's ``timeout`` setter
is a ``tcsetattr`` each time), and a read takes every byte that is in, so a burst costs one
wake-up. Any other port (a pyserial URL such as ``loop://``, an in-process line of
:mod:`seriallink.memory`) goes through its pyserial methods, its ``timeout`` set to the time
left before each read, which also takes every byte that came with the first; an in-process
line is first asked for every byte already in, in one call, and waited on only if none is.

Any OS, termios or pyserial error, and a port that reports data to read but yields none (what
a pulled USB adapter or a closed pty does), raises the family's ``lost`` error with the
original as ``__cause__``. From then on the link is lost: every call raises at once without
touching the port again.
"""

from __future__ import annotations

import os
import select
import termios
import time
from typing import Any, NoReturn

import serial

from seriallink.errors import DEFAULT_ERRORS, ErrorFamily
from seriallink.memory import MemoryPort

_CHUNK = 4096


class Link:
    """Byte transport on ``port`` (an open pyserial port); deadlines are ``time.monotonic()``."""

    def __init__(self, port: Any, errors: ErrorFamily = DEFAULT_ERRORS) -> None:
        self.port = port
        self.errors = errors
        self.name = str(getattr(port, "port", None) or getattr(port, "name", None) or port)
        self._posix = os.name == "posix" and isinstance(port, serial.Serial)
        # A port that reads what is waiting in one call (an in-process line's) is asked so.
        self._read_waiting = port.read_waiting if isinstance(port, MemoryPort) else None
        self._lost: BaseException | None = None  # what ended the link

    @property
    def lost(self) -> bool:
        """Whether the link failed; every call then raises the family's ``lost`` error."""
        return self._lost is not None

    def discard_input(self) -> None:
        """Drop whatever has arrived and not been read."""
        self._check()
        try:
            if self._posix:
                termios.tcflush(self._fd(), termios.TCIFLUSH)
            else:
                self.port.reset_input_buffer()
        except (OSError, termios.error) as exc:
            self._fail("discarding input", exc)

    def write(self, data: bytes) -> None:
        """Send all of ``data`` (blocking while the port's output buffer is full)."""
        self._check()
        try:
            if not self._posix:
                self.port.write(data)
                return
            fd, view = self._fd(), memoryview(data)
            while view:
                try:
                    view = view[os.write(fd, view):]
                except BlockingIOError:
                    select.select([], [fd], [])
        except (OSError, termios.error) as exc:
            self._fail("writing", exc)

    def read(self, deadline: float) -> bytes:
        """Every byte that has arrived, waiting until ``deadline`` for one; b"" if none came."""
        self._check()
        try:
            if self._read_waiting is not None:  # an in-process line: what is in, in one step
                data = self._read_waiting()
                if data:
                    return bytes(data)
            left = max(0.0, deadline - time.monotonic())
            if not self._posix:
                port = self.port
                port.timeout = left
                data = bytes(port.read(max(1, port.in_waiting)))
                waiting = port.in_waiting if data else 0  # what came with the first byte
                return data + bytes(port.read(waiting)) if waiting else data
            if not select.select([self._fd()], [], [], left)[0]:
                return b""
            return self._read_fd(eof_is_loss=True)
        except (OSError, termios.error, EOFError) as exc:
            self._fail("reading", exc)

    def read_waiting(self) -> bytes:
        """The bytes already waiting, without blocking; b"" if there are none."""
        self._check()
        try:
            if not self._posix:
                if self._read_waiting is not None:
                    return bytes(self._read_waiting())
                port = self.port
                return bytes(port.read(port.in_waiting)) if port.in_waiting else b""
            return self._read_fd(eof_is_loss=False)
        except (OSError, termios.error, EOFError) as exc:
            self._fail("reading", exc)

    def _read_fd(self, eof_is_loss: bool) -> bytes:
        """One read of the (non-blocking) descriptor after ``select`` said it is readable."""
        fd = self._fd()
        try:
            data = os.read(fd, _CHUNK)
        except BlockingIOError:  # nothing there (or someone else took it first)
            return b""
        if not data and eof_is_loss:
            raise EOFError("the port reports data to read but returned none")
        return data

    def _fd(self) -> int:
        fd = self.port.fd
        if fd is None:
            raise serial.PortNotOpenError()
        return int(fd)

    def _check(self) -> None:
        """Raise at once, without touching the port, once the link is lost."""
        if self._lost is not None:
            raise self.errors.lost(
                f"the link to {self.errors.device} {self.name} was lost earlier "
                f"({self._lost}); call reopen() (or reconnect()) once the device is back",
                self.name,
            ) from self._lost

    def _fail(self, doing: str, exc: BaseException) -> NoReturn:
        """Mark the link lost and raise the family's ``lost`` error from ``exc``."""
        self._lost = exc
        raise self.errors.lost(
            f"the link to {self.errors.device} {self.name} was lost while {doing} ({exc}): "
            "the device was unplugged, powered off or closed; call reopen() (or reconnect()) "
            "once it is back",
            self.name,
        ) from exc
