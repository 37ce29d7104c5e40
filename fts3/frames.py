"""The typed events of the FTS3 protocol (force frames, replies, notices, rejects, commands):
plain data, no I/O, what the parser yields and the encoders take.

Forces are newtons (the wire's millinewtons are converted at the codec), arrays are
read-only so a frozen frame really is immutable, and NaN marks an absent axis.
"""

from __future__ import annotations

import operator
import time
from dataclasses import dataclass, field
from enum import Enum, StrEnum

import numpy as np
import numpy.typing as npt

#: Sensor (column) order on the wire: 0 thumb .. 4 little.
SENSOR_NAMES: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
N_SENSORS = len(SENSOR_NAMES)

FloatArray = npt.NDArray[np.float64]
_FLOAT64 = np.dtype(np.float64)


def _frozen_array(values: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """A read-only float64 copy of ``values``; ValueError if the shape is wrong."""
    array = np.array(values, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"expected an array of shape {shape}, got {array.shape}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class ForceFrame:
    """One data line: per-sensor 3-axis force in the sensor frame, newtons, NaN where absent.

    ``board_time_s`` is the board's own clock (None while its timestamp columns are off);
    ``host_time_s`` is ``time.monotonic()`` when the bytes arrived (the codec has no clock,
    so whoever feeds it stamps it).
    """

    board_time_s: float | None
    host_time_s: float
    forces_n: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "forces_n", _frozen_array(self.forces_n, (N_SENSORS, 3)))

    @classmethod
    def owning(cls, board_time_s: float | None, host_time_s: float,
               forces_n: FloatArray) -> ForceFrame:
        """A frame on an array the caller has just made and hands over: taken as it is (made
        read-only, not copied); float64 of shape (5, 3), or ValueError."""
        if type(forces_n) is not np.ndarray or forces_n.dtype != _FLOAT64 \
                or forces_n.shape != (N_SENSORS, 3):
            raise ValueError(f"forces_n must be a float64 array of shape ({N_SENSORS}, 3)")
        if forces_n.flags.writeable:
            forces_n.flags.writeable = False
        frame = object.__new__(cls)
        object.__setattr__(frame, "board_time_s", board_time_s)
        object.__setattr__(frame, "host_time_s", host_time_s)
        object.__setattr__(frame, "forces_n", forces_n)
        return frame

    def age_s(self, now_s: float | None = None) -> float:
        """Seconds since the frame arrived (``now_s`` defaults to ``time.monotonic()``)."""
        return (time.monotonic() if now_s is None else now_s) - self.host_time_s

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ForceFrame):
            return NotImplemented
        return (
            self.board_time_s == other.board_time_s
            and self.host_time_s == other.host_time_s
            and bool(np.array_equal(self.forces_n, other.forces_n, equal_nan=True))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class FingertipForces:
    """Per fingertip: compression-positive normal force and the tangential vector (pad frame).

    ``tangential_n`` has x (the pad normal) component 0; NaN where the sensor gave no data.
    """

    normal_n: FloatArray
    tangential_n: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "normal_n", _frozen_array(self.normal_n, (N_SENSORS,)))
        object.__setattr__(self, "tangential_n", _frozen_array(self.tangential_n, (N_SENSORS, 3)))

    @classmethod
    def owning(cls, normal_n: FloatArray, tangential_n: FloatArray) -> FingertipForces:
        """Forces on arrays the caller has just made and hands over: taken as they are (made
        read-only, not copied); float64 of shapes (5,) and (5, 3), or ValueError."""
        forces = object.__new__(cls)
        for name, array, shape in (("normal_n", normal_n, (N_SENSORS,)),
                                   ("tangential_n", tangential_n, (N_SENSORS, 3))):
            if type(array) is not np.ndarray or array.dtype != _FLOAT64 or array.shape != shape:
                raise ValueError(f"{name} must be a float64 array of shape {shape}")
            if array.flags.writeable:
                array.flags.writeable = False
            object.__setattr__(forces, name, array)
        return forces

    @property
    def tangential_magnitude_n(self) -> FloatArray:
        """Length of each tangential vector, newtons."""
        return np.asarray(np.linalg.norm(self.tangential_n, axis=1), dtype=np.float64)


@dataclass(frozen=True)
class Reply:
    """A line starting with '#', verbatim (without its terminator), e.g. ``#OK calibrate``."""

    text: str

    @property
    def ok(self) -> bool:
        """The board accepted the command (``#OK``); anything else is a refusal."""
        return self.text.startswith("#OK")


@dataclass(frozen=True)
class Notice:
    """Any other printable non-data line the board sent (boot banner, firmware chatter)."""

    text: str


class RejectReason(Enum):
    """Why a line was not turned into a frame."""

    FIELD_COUNT = "wrong number of fields"
    NOT_NUMERIC = "a field is not a number"
    OUT_OF_RANGE = "a value is out of the plausible range"
    OVERLONG = "line longer than the buffer allows"
    TORN = "line cut off before its end"
    GARBAGE = "non-printable bytes"


@dataclass(frozen=True)
class Rejected:
    """A line (or fragment) the parser refused, with the raw bytes for the log."""

    reason: RejectReason
    raw: bytes


Event = ForceFrame | Reply | Notice | Rejected


class CommandName(StrEnum):
    """The board's command words, as sent on the wire."""

    CALIBRATE = "calibrate"
    ENABLE_TIME = "enabletime"
    DISABLE_TIME = "disabletime"
    SET_EPOCH = "setepoch"
    SET_PERIOD = "setperiod"
    PAUSE_DATA = "pausedata"
    RESUME = "resume"
    GET_VERSION = "getversion"


#: Number of integer arguments each command takes.
COMMAND_ARITY: dict[CommandName, int] = {name: 0 for name in CommandName} | {
    CommandName.SET_EPOCH: 2,
    CommandName.SET_PERIOD: 1,
}

#: The board's shortest streaming period, milliseconds.
MIN_PERIOD_MS = 20
#: Largest board clock second: the board counts seconds in an unsigned 32-bit word (an
#: assumption: the vendor documents no range; it is the counter a 32-bit MCU keeps, and it
#: holds Unix time up to 2106). A larger timestamp on the wire is rejected, never believed.
MAX_BOARD_SECONDS = 2**32 - 1


@dataclass(frozen=True)
class Command:
    """A command line to the board; arguments are validated so a bad one is never sent."""

    name: CommandName
    args: tuple[int, ...] = field(default=())

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "args", tuple(operator.index(arg) for arg in self.args))
        except TypeError:
            raise ValueError(f"{self.name} takes whole numbers, got {self.args}") from None
        arity = COMMAND_ARITY[self.name]
        if len(self.args) != arity:
            raise ValueError(f"{self.name} takes {arity} argument(s), got {len(self.args)}")
        if self.name is CommandName.SET_PERIOD and self.args[0] < MIN_PERIOD_MS:
            raise ValueError(f"setperiod needs at least {MIN_PERIOD_MS} ms, got {self.args[0]}")
        if self.name is CommandName.SET_EPOCH and not (
            0 <= self.args[0] <= MAX_BOARD_SECONDS and 0 <= self.args[1] <= 999
        ):
            raise ValueError(
                f"setepoch needs 0 <= seconds <= {MAX_BOARD_SECONDS} and 0 <= ms <= 999,"
                f" got {self.args}"
            )
