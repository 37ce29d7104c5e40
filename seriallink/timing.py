"""Sleeping to a deadline within microseconds: what a paced emulator needs to reply on time.

A long sleep lets an idle CPU drop into a deep state, whose wake-up can come over 100 us
late, so :func:`sleep_until` sleeps in slices of at most :data:`SLICE_S` and spins the last
:data:`SPIN_S`; :func:`precise_timers` sets the calling thread's timer slack to 1 ns (Linux).
"""

from __future__ import annotations

import contextlib
import ctypes
import sys
import time

#: The longest busy-wait before a deadline, after a sleep that ends this early.
SPIN_S = 20e-6
#: The longest sleep on the way to a deadline: short enough that the CPU stays in a shallow
#: idle state, which it leaves in microseconds.
SLICE_S = 150e-6
#: Waits longer than this start with one plain sleep that ends half of it early (saving slices).
_LONG_WAIT_S = 0.002
_PR_SET_TIMERSLACK = 29


def precise_timers() -> None:
    """Let this thread's sleeps end within microseconds of their deadline (Linux)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None).prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0)


def sleep_until(deadline: float) -> None:
    """Return once ``time.perf_counter()`` has reached ``deadline`` (never before it).

    Sleeps of at most SLICE_S (after one plain sleep to ``_LONG_WAIT_S / 2`` before a far
    deadline), then a spin of at most SPIN_S.
    """
    clock = time.perf_counter
    remaining = deadline - clock()
    if remaining > _LONG_WAIT_S:
        time.sleep(remaining - _LONG_WAIT_S / 2)
        remaining = deadline - clock()
    while remaining > SPIN_S:
        time.sleep(min(remaining - SPIN_S, SLICE_S))
        remaining = deadline - clock()
    while clock() < deadline:
        pass
