"""The device end of a serial line, whichever carries it: a pty or an in-process stream.

An emulator serves a :class:`DeviceEndpoint` made by :func:`make_endpoint`. On a pty
(``transport="pty"``) a thread of the emulator reads it, and any process can open its path;
in process (``"memory"``) the emulator sets a receiver that answers each host write in the
writer's thread, and only this process can open it. The bytes are the same.
"""

from __future__ import annotations

from typing import Literal, Protocol

from seriallink.memory import MemoryEndpoint, Receiver
from seriallink.pty import PtyEndpoint

Transport = Literal["pty", "memory"]
TRANSPORTS: tuple[Transport, ...] = ("memory", "pty")


class DeviceEndpoint(Protocol):
    """What an emulator needs of its end of the line.

    ``write(data, at)`` sends ``data`` so that the host reads it no sooner than ``at`` (a
    ``time.perf_counter()``): a pty endpoint sleeps until then, an in-process one stamps it.
    """

    @property
    def path(self) -> str: ...
    @property
    def closed(self) -> bool: ...
    def read(self, max_bytes: int = 4096, timeout: float | None = None) -> bytes: ...
    def write(self, data: bytes, at: float | None = None) -> None: ...
    def writable(self) -> bool: ...
    def unread_by_client(self) -> int: ...
    def discard_input(self) -> None: ...
    def close(self) -> None: ...


def make_endpoint(transport: Transport, link: str | None = None,
                  receiver: Receiver | None = None) -> DeviceEndpoint:
    """A new device end on ``transport`` (at the stable name ``link`` if given).

    ``receiver`` is for the in-process line only (ValueError on a pty): the function that
    takes each host write there and then.
    """
    if transport == "pty":
        if receiver is not None:
            raise ValueError("a pty endpoint is read by a thread; it takes no receiver")
        return PtyEndpoint(link, nonblocking=True)
    if transport == "memory":
        endpoint = MemoryEndpoint(link)
        endpoint.set_receiver(receiver)
        return endpoint
    raise ValueError(f"transport must be one of {TRANSPORTS}, got {transport!r}")
