# The bytes under the bus: flush, write and deadline-bounded reads on a serial port, no spinning.
"""``Link``: the few byte operations :class:`rh8d.bus.Bus` needs, each as cheap as the port allows.

A pyserial port on a POSIX system is driven through its file descriptor: one ``select`` with
the time left to a deadline, then one ``os.read`` of whatever has arrived; ``tcflush`` to
drop stale input; ``os.write``. Nothing reconfigures the port (pyserial's ``timeout`` setter
is a ``tcsetattr`` each time), and a read takes every byte that is in, so a burst of replies
costs one wake-up. Any other port (a pyserial URL such as ``loop://``) goes through its
pyserial methods, its ``timeout`` set to the time left before each read.
"""

from __future__ import annotations

import os
import select
import termios
import time
from typing import Any

import serial

_CHUNK = 4096


class Link:
    """Byte transport on ``port`` (an open pyserial port); deadlines are ``time.monotonic()``."""

    def __init__(self, port: Any) -> None:
        self.port = port
        self._posix = os.name == "posix" and isinstance(port, serial.Serial)

    def _fd(self) -> int:
        fd = self.port.fd
        if fd is None:
            raise serial.PortNotOpenError()
        return int(fd)

    def discard_input(self) -> None:
        """Drop whatever has arrived and not been read."""
        if self._posix:
            termios.tcflush(self._fd(), termios.TCIFLUSH)
        else:
            self.port.reset_input_buffer()

    def write(self, data: bytes) -> None:
        """Send all of ``data`` (blocking while the port's output buffer is full)."""
        if not self._posix:
            self.port.write(data)
            return
        fd, view = self._fd(), memoryview(data)
        while view:
            try:
                view = view[os.write(fd, view):]
            except BlockingIOError:
                select.select([], [fd], [])

    def read(self, deadline: float) -> bytes:
        """Every byte that has arrived, waiting until ``deadline`` for one; b"" if none came."""
        left = max(0.0, deadline - time.monotonic())
        if not self._posix:
            port = self.port
            port.timeout = left
            return bytes(port.read(max(1, port.in_waiting)))
        fd = self._fd()
        if not select.select([fd], [], [], left)[0]:
            return b""
        try:
            data = os.read(fd, _CHUNK)
        except BlockingIOError:  # select saw data that someone else then took
            return b""
        if not data:
            raise serial.SerialException(
                "device reports readiness to read but returned no data "
                "(device disconnected or multiple access on port?)")
        return data
