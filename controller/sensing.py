"""The sensor seam: what the grasp controllers consume of fingertip sensors; the FTS3 is one.

:class:`FingertipSensors` is all that :class:`controller.GraspLoop` and the baselines use
of a sensor: the next :class:`FingertipReading` (normal and tangential force per finger in
its pad frame, which fingers it is valid for, when it arrived and the sensor's own clock),
counts of readings received and lost, and the exception types that mean the sensor failed.
:class:`FTS3Fingertips` adapts the :class:`fts3.FTS3` driver; :func:`fingertip_sensors`
wraps one automatically, so ``GraspLoop(hand, fts3.FTS3(port), ...)`` keeps working. Why a
seam: the law's :class:`controller.law.Observation` is sensor-neutral, and so stays the loop.

Pad frame: the fingertip frame of :func:`synergy.kinematics.fingertip_frames`, +x the pad's
outward normal, y and z in the pad plane; the force is the one the object exerts on the pad.
Fingers are ordered thumb, index, middle, ring, little.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

import fts3

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Fingers per reading (thumb, index, middle, ring, little).
N_FINGERS = 5


@dataclass(frozen=True, slots=True)
class FingertipReading:
    """One reading of the five fingertips.

    ``normal_n`` (5,) compression-positive newtons; ``tangential_n`` (5, 3) newtons in each
    pad frame, x component 0; ``valid`` (5,) whether the sensor read that finger at all (an
    invalid finger's numbers are never used, see :meth:`usable`); ``host_time_s`` the
    ``time.monotonic()`` at arrival (latency, staleness); ``sensor_time_s`` the sensor's
    own clock, seconds, None if it has none (intervals then come from arrival times).
    """

    normal_n: FloatArray
    tangential_n: FloatArray
    valid: BoolArray
    host_time_s: float
    sensor_time_s: float | None = None

    def __post_init__(self) -> None:
        for name, shape, kind in _FIELDS:
            value = getattr(self, name)
            if type(value) is np.ndarray and value.dtype is kind and value.shape == shape:
                continue  # already what it must be (the usual case, cheap to tell)
            array = np.asarray(value, dtype=kind)
            if array.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
            object.__setattr__(self, name, array)

    def usable(self) -> tuple[FloatArray, FloatArray]:
        """Normal and tangential forces with every invalid finger NaN, which the law's input
        policy holds on (:attr:`controller.law.Hold.MISSING`) and the baselines read as 0."""
        valid = self.valid.tolist()
        if all(valid):
            return self.normal_n, self.tangential_n
        nan = math.nan  # np.where(valid, forces, nan), on the readings' 20 Python floats
        normal = [n if v else nan for n, v in zip(self.normal_n.tolist(), valid, strict=True)]
        tangential = self.tangential_n.ravel().tolist()
        for i, v in enumerate(valid):
            if not v:
                tangential[3 * i : 3 * i + 3] = _NAN3
        return (np.frombuffer(_NORMALS.pack(*normal)),
                np.frombuffer(_TANGENTS.pack(*tangential)).reshape(N_FINGERS, 3))


_FIELDS = (("normal_n", (N_FINGERS,), np.dtype(np.float64)),
           ("tangential_n", (N_FINGERS, 3), np.dtype(np.float64)),
           ("valid", (N_FINGERS,), np.dtype(np.bool_)))
_NAN3 = (math.nan,) * 3
_NORMALS = struct.Struct(f"{N_FINGERS}d")
_TANGENTS = struct.Struct(f"{3 * N_FINGERS}d")


class ReadingCounts(NamedTuple):
    """Readings since the sensor opened: ``received`` (every one delivered, also those a
    slow caller skipped) and ``lost`` (ones its own clock says never arrived; 0 if it
    cannot tell)."""

    received: int
    lost: int


@runtime_checkable
class FingertipSensors(Protocol):
    """What a grasp controller consumes of fingertip force sensors."""

    @property
    def faults(self) -> tuple[type[Exception], ...]:
        """The exceptions that mean the sensor failed (stale or stopped stream, timeout,
        lost link): on one of them a grasp loop stops in its safe state."""
        ...

    def wait_reading(self, timeout_s: float) -> FingertipReading:
        """The newest reading not yet returned, waiting for one if needed (a slow caller
        gets the newest, not a backlog). Raises one of :attr:`faults` when none came within
        ``timeout_s`` or the stream has gone stale by the sensor's own limit."""
        ...

    def counts(self) -> ReadingCounts:
        """Readings received and lost so far; callable from any thread."""
        ...


def reading_from_frame(frame: fts3.ForceFrame,
                       settings: fts3.SensorSettings = fts3.DEFAULT_SETTINGS) -> FingertipReading:
    """An FTS3 frame as a reading: :func:`fts3.decompose` with ``settings``, valid where the
    sensor sent every axis, the board's clock as the sensor's."""
    forces = fts3.decompose(frame, settings)
    total = sum(frame.forces_n.ravel().tolist())  # NaN if an axis is NaN (or two infinite)
    if total == total:
        valid = _ALL_VALID
    else:  # valid: no NaN (an axis not sent) in the row; x == x is false only for NaN
        valid = np.array([x == x and y == y and z == z for x, y, z in frame.forces_n.tolist()])
    return FingertipReading(forces.normal_n, forces.tangential_n, valid, frame.host_time_s,
                            frame.board_time_s)


_ALL_VALID = np.ones(N_FINGERS, dtype=np.bool_)
_ALL_VALID.flags.writeable = False


class FTS3Fingertips:
    """An :class:`fts3.FTS3` driver as :class:`FingertipSensors`, its frames decomposed with
    the driver's sensor conventions (``driver.settings``). The driver stays the caller's:
    tare, commands and closing go to ``driver``."""

    faults: tuple[type[Exception], ...] = (fts3.FTS3Error,)

    def __init__(self, driver: fts3.FTS3) -> None:
        self.driver = driver

    def wait_reading(self, timeout_s: float) -> FingertipReading:
        return reading_from_frame(self.driver.wait_frame(timeout_s), self.driver.settings)

    def counts(self) -> ReadingCounts:
        return ReadingCounts(*self.driver.frame_counts())


#: What the grasp controllers accept as sensors: an implementation, or an FTS3 to wrap.
Sensors = FingertipSensors | fts3.FTS3


def fingertip_sensors(sensors: Sensors) -> FingertipSensors:
    """``sensors`` as :class:`FingertipSensors`: an :class:`fts3.FTS3` wrapped in
    :class:`FTS3Fingertips`, an implementation as it is; TypeError for anything else."""
    if isinstance(sensors, fts3.FTS3):
        return FTS3Fingertips(sensors)
    if not isinstance(sensors, FingertipSensors):
        raise TypeError(f"sensors must be an fts3.FTS3 or implement "
                        f"controller.FingertipSensors (faults, wait_reading, counts), got "
                        f"{type(sensors).__name__}")
    return sensors
