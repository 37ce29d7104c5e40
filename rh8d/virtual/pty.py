# The device end of a pseudo-terminal: where an emulated board reads and writes its serial bytes.
"""A pty pair whose slave path a user opens with pyserial exactly like /dev/ttyUSB0.

The emulator keeps the slave open too, so a client that closes and reopens the port
never turns the master into an end-of-file.
"""

from __future__ import annotations

import os
import select
import termios
import tty


class PtyEndpoint:
    """Device side of a pty; ``path`` is the port name to hand to a driver."""

    def __init__(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        self.path: str = os.ttyname(self._slave)
        self._closed = False

    def fileno(self) -> int:
        return self._master

    def read(self, max_bytes: int = 4096, timeout: float | None = None) -> bytes:
        """Bytes the client wrote, waiting at most ``timeout`` seconds; b"" if none came."""
        if self._closed:
            return b""
        ready, _, _ = select.select([self._master], [], [], timeout)
        if not ready:
            return b""
        try:
            return os.read(self._master, max_bytes)
        except OSError:
            return b""

    def write(self, data: bytes) -> None:
        """Send bytes to the client, all of them."""
        view = memoryview(data)
        while view and not self._closed:
            try:
                written = os.write(self._master, view)
            except BlockingIOError:
                select.select([], [self._master], [], 0.1)
                continue
            view = view[written:]

    def discard_input(self) -> None:
        """Drop whatever the client wrote and nobody has read yet."""
        termios.tcflush(self._master, termios.TCIFLUSH)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            os.close(self._master)
            os.close(self._slave)

    def __enter__(self) -> PtyEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
