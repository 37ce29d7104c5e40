"""Opening a serial port for one client only, with every way it can fail as a typed error.

``open_port``: a device path opened with an OS-level exclusive lock, an in-process ``mem://``
line (:mod:`seriallink.memory`), or a pyserial URL as is.

The lock is pyserial's ``exclusive=True`` (``flock(LOCK_EX | LOCK_NB)`` on the device), so a
second client of the same port, in this process or another, fails at once with
:class:`~seriallink.errors.PortBusyError` instead of reading the first client's replies. Who
holds the lock is read from ``/proc/locks`` where the OS offers it. The lock is advisory: a
program that opens the port without locking it (``cat``, some terminals) is not stopped.
"""

from __future__ import annotations

import errno
import grp
import os
import stat
import termios
from pathlib import Path

import serial

from seriallink import memory
from seriallink.errors import DEFAULT_ERRORS, ErrorFamily, PortError

_NOT_FOUND = {errno.ENOENT, errno.ENODEV, errno.ENXIO, errno.ENOTDIR}
_PERMISSION = {errno.EACCES, errno.EPERM}
_NOT_SERIAL = {errno.ENOTTY, errno.EISDIR}
_BUSY = {errno.EWOULDBLOCK, errno.EAGAIN, errno.EBUSY}
_CMDLINE_CHARS = 80


def open_port(
    url: str,
    *,
    baudrate: int,
    timeout: float | None,
    exclusive: bool = True,
    errors: ErrorFamily = DEFAULT_ERRORS,
) -> serial.SerialBase | memory.MemoryPort:
    """Open ``url`` (a device path, or a pyserial URL such as ``loop://``) at ``baudrate``.

    A device path is locked for this client when ``exclusive``. Failures raise the classes of
    ``errors`` (not found, permission, not a serial port, busy, other), the OS error as the
    ``__cause__``. A baud rate that is not a positive integer is a ValueError. A ``mem://``
    name is an in-process line, exclusive the same way.
    """
    if isinstance(baudrate, bool) or not isinstance(baudrate, int) or baudrate <= 0:
        raise ValueError(f"baudrate must be a positive integer, got {baudrate!r}")
    if memory.is_memory_port(url):
        return memory.connect(url, baudrate=baudrate, timeout=timeout,
                              exclusive=exclusive, errors=errors)
    try:
        if "://" in url:
            return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout)
        return serial.Serial(url, baudrate=baudrate, timeout=timeout, exclusive=exclusive)
    except (OSError, termios.error, ValueError) as exc:  # SerialException is an OSError
        raise translate_open_error(url, exc, errors) from root_cause(exc)


def root_cause(exc: BaseException) -> BaseException:
    """The OS-level error under ``exc`` (pyserial wraps it), or ``exc`` itself."""
    found, seen = exc, set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        seen.add(id(current))
        if _errno(current) is not None and not isinstance(current, serial.SerialException):
            found = current
        current = current.__cause__ or current.__context__
    return found


def translate_open_error(
    port: str, exc: BaseException, errors: ErrorFamily = DEFAULT_ERRORS
) -> PortError:
    """The typed error (not raised) for ``exc``, raised by opening ``port``."""
    code = _errno(root_cause(exc))
    if "://" in port:
        return errors.other(f"cannot open {errors.device} {port}: {exc}", port)
    kind = _kind_of_path(port)
    head = f"cannot open {errors.device} {port}"
    if code in _NOT_FOUND or kind == "missing":
        return errors.not_found(
            f"{head}: no such device; check that it is plugged in and the name is right "
            "(ls /dev/serial/by-id/ lists the adapters that are)", port)
    if code in _PERMISSION:
        return errors.permission(
            f"{head}: permission denied; add your user to the group that owns it "
            f"(sudo usermod -aG {_group_of(port)} $USER), then log out and in again", port)
    if code in _BUSY:
        holder = port_holder(port)
        return errors.busy(
            f"{head}: it is already open by {holder or 'another client'}; only one client "
            "may use a serial port at a time, close the other one first", port, holder)
    if code in _NOT_SERIAL or kind in ("directory", "file", "other"):
        what = {"directory": "a directory", "file": "a regular file"}.get(kind, "not a tty")
        return errors.not_serial(
            f"{head}: not a serial port ({what}); give the adapter's device, "
            "e.g. /dev/ttyUSB0", port)
    return errors.other(f"{head}: {exc}", port)


def port_holder(port: str) -> str | None:
    """Who holds the exclusive lock on ``port``: ``"pid N (command line)"``, None if unknown."""
    try:
        st = os.stat(port)
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return None
    key = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in lines:
        # "1: FLOCK  ADVISORY  WRITE 5237 00:1b:4 0 EOF" (a waiter's line carries "->")
        fields = line.split()
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == key:
            pid = int(fields[4])
            return _describe(pid) if pid > 0 else None
    return None


def _describe(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        raw = b""
    command = raw.replace(b"\0", b" ").decode(errors="replace").strip()
    if len(command) > _CMDLINE_CHARS:
        command = command[: _CMDLINE_CHARS - 3] + "..."
    if pid == os.getpid():
        command = f"{command}, this process" if command else "this process"
    return f"pid {pid} ({command})" if command else f"pid {pid}"


def _errno(exc: BaseException) -> int | None:
    if isinstance(exc, OSError):
        return exc.errno
    if isinstance(exc, termios.error) and exc.args and isinstance(exc.args[0], int):
        return int(exc.args[0])
    return None


def _kind_of_path(port: str) -> str:
    """"missing", "directory", "file", "device" (a character device) or "other"."""
    try:
        mode = os.stat(port).st_mode
    except FileNotFoundError:
        return "missing"
    except OSError:
        return "unknown"
    if stat.S_ISDIR(mode):
        return "directory"
    if stat.S_ISREG(mode):
        return "file"
    return "device" if stat.S_ISCHR(mode) else "other"


def _group_of(port: str) -> str:
    try:
        return grp.getgrgid(os.stat(port).st_gid).gr_name
    except (OSError, KeyError):
        return "dialout"
