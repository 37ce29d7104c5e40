"""Command-line argument types shared by every command: Dynamixel baud rates, ids, bounded numbers.

argparse types that refuse what the hardware or the maths cannot take, and a parser whose
usage errors are one line.

Each type raises :class:`argparse.ArgumentTypeError` with a message that says what is
accepted, which :class:`CommandParser` prints as ``prog: error: argument --x: ...`` and exits
with status 2. A command that can only check an argument after parsing raises
:class:`UsageError`, which the `rh8d` dispatcher reports the same way.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from rh8d.protocol import MAX_ID

#: The rates of the Dynamixel X-series Baud Rate register (address 8, values 0-7), in bps:
#: https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#baud-rate8
DYNAMIXEL_BAUD_RATES = (9600, 57600, 115200, 1_000_000, 2_000_000, 3_000_000, 4_000_000,
                        4_500_000)


class UsageError(Exception):
    """An argument that parsed but cannot be used (checked by the command itself): exit 2."""


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (``prog: error: ...``)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def run_command(parser: argparse.ArgumentParser, argv: Sequence[str] | None,
                expected: tuple[type[BaseException], ...]) -> int:
    """Parse ``argv`` and run the chosen subcommand's ``handler``: its status, or 2 with one
    line for a :class:`UsageError`, 1 with one line for an ``expected`` error, 130 on Ctrl-C;
    anything else is a bug and keeps its traceback."""
    args = parser.parse_args(argv)
    where = f"{parser.prog} {args.command}"
    try:
        result: int = args.handler(args)
    except UsageError as exc:
        print(f"{where}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except expected as exc:
        print(f"{where}: {one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    return result


def one_line(message: object) -> str:
    """``message`` (an error or a text) on one line; an error without one gives its type."""
    text = " ".join(str(message).split())
    return text or type(message).__name__


def _parse_int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def _span(low: float | None, high: float | None) -> str:
    if low is not None and high is not None:
        return f"between {low:g} and {high:g}"
    return f">= {low:g}" if low is not None else f"<= {high:g}"


def _check(value: float, text: str, low: float | None, high: float | None) -> None:
    if (low is not None and value < low) or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"must be {_span(low, high)}, got {text}")


def integer(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: a whole number in ``[low, high]`` (None: unbounded on that side)."""

    def parse(text: str) -> int:
        value = _parse_int(text)
        _check(value, text, low, high)
        return value

    parse.__name__ = "integer"
    return parse


def real(
    low: float | None = None, high: float | None = None, *, above: float | None = None
) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[low, high]``, and ``> above`` if given."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
        _check(value, text, low, high)
        if above is not None and not value > above:
            raise argparse.ArgumentTypeError(f"must be > {above:g}, got {text}")
        return value

    parse.__name__ = "number"
    return parse


#: A probability, 0..1.
probability = real(0.0, 1.0)
#: A duration in seconds, finite and >= 0.
seconds = real(0.0)
#: A duration in seconds, finite and > 0.
positive_seconds = real(above=0.0)
#: A whole number >= 1.
positive_int = integer(1)
#: A whole number >= 0 (e.g. a seed).
non_negative_int = integer(0)


def baud_rate(text: str) -> int:
    """An argparse type: one of :data:`DYNAMIXEL_BAUD_RATES`."""
    value = _parse_int(text)
    if value not in DYNAMIXEL_BAUD_RATES:
        rates = ", ".join(map(str, DYNAMIXEL_BAUD_RATES))
        raise argparse.ArgumentTypeError(f"{value} is not a Dynamixel baud rate ({rates})")
    return value


def servo_id(text: str) -> int:
    """An argparse type: a device id, 0..252 (Protocol 2.0; 253-255 are reserved)."""
    value = _parse_int(text)
    if not 0 <= value <= MAX_ID:
        raise argparse.ArgumentTypeError(f"{value} is not a device id (0..{MAX_ID})")
    return value


def id_range(text: str) -> range:
    """An argparse type: ``FIRST-LAST`` (or one id), 0 <= FIRST <= LAST <= 252."""
    first, _, last = text.partition("-")
    try:
        low, high = int(first), int(last or first)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected FIRST-LAST, e.g. 30-38, got {text!r}") from None
    if not 0 <= low <= high <= MAX_ID:
        raise argparse.ArgumentTypeError(
            f"ids must satisfy 0 <= FIRST <= LAST <= {MAX_ID}, got {text!r}")
    return range(low, high + 1)
