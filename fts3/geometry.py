"""Sensor conventions as settings, normal/tangential decomposition, and the software tare:
from raw sensor columns to what the controller needs, compression and shear per pad.

Frames: the *sensor frame* is the board's columns X, Y, Z as they arrive. The *pad frame*
is the fingertip frame of the hand's public URDF (docs/HARDWARE.md, "Kinematics"): +x is the
pad's outward normal, y and z lie
in the pad plane. The quantity in the pad frame is the force the object exerts on the pad,
so pressing points along -x.

Defaults (per sensor, each a setting because the hardware convention is unconfirmed):

- ``normal_axis = 0``: the sensor's X column carries the pad normal, so the sensor frame
  *is* the pad frame and the physics world can feed pad-frame forces straight through.
  The vendor's tools call the normal axis Z; for that naming use ``normal_axis = 2``
  (the tangents are then X and Y, in that order).
- ``pressing_sign = -1``: pressing the pad makes the normal reading negative on the wire,
  as the paper's numbers imply (docs/HARDWARE.md, "FTS3 fingertip sensors"; unconfirmed).
- ``tangent_signs = (1, 1)``: the other two columns, in cyclic order after the normal
  column, are the pad frame's y and z.

After :func:`decompose`, ``normal_n`` is compression positive whatever the convention.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from fts3.codec import DEFAULT_MAX_ABS_N, DEFAULT_MAX_LINE_BYTES
from fts3.frames import N_SENSORS, FingertipForces, FloatArray, ForceFrame

Sign = Literal[-1, 1]


class SensorConvention(BaseModel):
    """How one sensor's three columns map onto its pad frame (see the module notes)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    normal_axis: Literal[0, 1, 2] = 0
    pressing_sign: Sign = -1
    tangent_signs: tuple[Sign, Sign] = (1, 1)

    def columns(self) -> tuple[int, int, int]:
        """Sensor column feeding pad x, y, z."""
        c = self.normal_axis
        return c, (c + 1) % 3, (c + 2) % 3

    def signs(self) -> tuple[int, int, int]:
        """Factor from each of those columns to the pad-frame component."""
        return -self.pressing_sign, self.tangent_signs[0], self.tangent_signs[1]


class SensorSettings(BaseModel):
    """Conventions of the five sensors (thumb .. little) and the parser's plausibility limits."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    sensors: Annotated[
        tuple[SensorConvention, ...], Field(min_length=N_SENSORS, max_length=N_SENSORS)
    ] = (SensorConvention(),) * N_SENSORS
    max_abs_n: Annotated[float, Field(gt=0)] = DEFAULT_MAX_ABS_N
    max_line_bytes: Annotated[int, Field(ge=64)] = DEFAULT_MAX_LINE_BYTES

    @classmethod
    def load(cls, path: str | Path) -> SensorSettings:
        """Settings from a JSON file; a typo or a bad value is a pydantic ValidationError."""
        return cls.model_validate_json(Path(path).read_text(encoding="utf-8"))


#: Column index and sign arrays (5, 3), per sensor (column, sign) for pad x, y, z, and
#: whether the sensor frame is the pad frame (every column in place, every sign +1).
Maps = tuple[npt.NDArray[np.intp], FloatArray,
             tuple[tuple[int, float, int, float, int, float], ...], bool]


@lru_cache(maxsize=32)
def _equal_maps(settings: SensorSettings) -> Maps:
    columns = np.array([s.columns() for s in settings.sensors], dtype=np.intp)
    signs = np.array([s.signs() for s in settings.sensors], dtype=np.float64)
    columns.flags.writeable = signs.flags.writeable = False
    per_sensor = tuple((c0, float(s0), c1, float(s1), c2, float(s2)) for (c0, c1, c2), (s0, s1, s2)
                       in ((s.columns(), s.signs()) for s in settings.sensors))
    identity = all(s.columns() == (0, 1, 2) and s.signs() == (1, 1, 1) for s in settings.sensors)
    return columns, signs, per_sensor, identity


_last_maps: tuple[SensorSettings, Maps] | None = None


def _maps(settings: SensorSettings) -> Maps:
    """Column index and sign arrays (5, 3), read-only, cached as every frame needs them
    (outside the model: a cached attribute would leak into its copies and ``==``); the
    last settings by identity, since hashing a model for the cache costs more than a
    frame's arithmetic."""
    global _last_maps
    last = _last_maps
    if last is not None and last[0] is settings:
        return last[1]
    maps = _equal_maps(settings)
    _last_maps = (settings, maps)
    return maps


#: The defaults documented above.
DEFAULT_SETTINGS = SensorSettings()

_ROWS = np.arange(N_SENSORS)[:, None]


def _forces(frame_or_forces: ForceFrame | npt.ArrayLike) -> FloatArray:
    if isinstance(frame_or_forces, ForceFrame):  # float64 (5, 3) already
        return frame_or_forces.forces_n
    array = np.asarray(frame_or_forces, dtype=np.float64)
    if array.shape != (N_SENSORS, 3):
        raise ValueError(f"forces must have shape ({N_SENSORS}, 3), got {array.shape}")
    return array


def pad_from_sensor(
    frame_or_forces: ForceFrame | npt.ArrayLike, settings: SensorSettings = DEFAULT_SETTINGS
) -> FloatArray:
    """Forces on each pad in its pad frame, from sensor columns. Axes never mix NaNs."""
    columns, signs, _, identity = _maps(settings)
    if identity:  # the same frame: a copy (a product with +1 changes no bit)
        return np.array(_forces(frame_or_forces))
    return np.asarray(signs * _forces(frame_or_forces)[_ROWS, columns], dtype=np.float64)


def sensor_from_pad(
    forces_pad_n: npt.ArrayLike, settings: SensorSettings = DEFAULT_SETTINGS
) -> FloatArray:
    """The inverse: what the board reads for given pad-frame forces (for simulators)."""
    columns, signs, _, identity = _maps(settings)
    if identity:
        return np.array(_forces(forces_pad_n))
    raw = np.empty((N_SENSORS, 3))
    raw[_ROWS, columns] = signs * _forces(forces_pad_n)
    return raw


def decompose(
    frame_or_forces: ForceFrame | npt.ArrayLike, settings: SensorSettings = DEFAULT_SETTINGS
) -> FingertipForces:
    """Normal force (compression positive) and tangential vector (pad frame, x = 0) per pad."""
    # pad_from_sensor's products (none for the identity), then 0.0 - x and the NaN test, on
    # a frame's 15 Python floats: the same IEEE operations as numpy's on the arrays, at a
    # third of the cost.
    _, _, per_sensor, identity = _maps(settings)
    rows = _forces(frame_or_forces).tolist()
    if not identity:
        rows = [[s0 * row[c0], s1 * row[c1], s2 * row[c2]]
                for (c0, s0, c1, s1, c2, s2), row in zip(per_sensor, rows, strict=True)]
    normal: list[float] = []
    tangential: list[float] = []
    nan = math.nan
    for x, y, z in rows:
        normal.append(0.0 - x)
        tangential += (nan if y != y and z != z else 0.0, y, z)  # y != y: y is NaN
    return FingertipForces.owning(np.frombuffer(_NORMALS.pack(*normal)),
                                  np.frombuffer(_TANGENTS.pack(*tangential)).reshape(N_SENSORS, 3))


_NORMALS = struct.Struct(f"{N_SENSORS}d")
_TANGENTS = struct.Struct(f"{3 * N_SENSORS}d")


def tare_offsets(frames: Sequence[ForceFrame]) -> FloatArray:
    """Software tare: the mean reading per axis over ``frames`` (0 where never present)."""
    if not frames:
        raise ValueError("a software tare needs at least one frame")
    stack = np.stack([frame.forces_n for frame in frames])
    present = ~np.isnan(stack)
    counts = present.sum(axis=0)
    sums = np.where(present, stack, 0.0).sum(axis=0)
    return np.asarray(np.where(counts > 0, sums / np.maximum(counts, 1), 0.0), dtype=np.float64)


def apply_tare(frame: ForceFrame, offsets_n: npt.ArrayLike) -> ForceFrame:
    """The frame with ``offsets_n`` (5, 3) subtracted; absent axes stay absent."""
    return ForceFrame(frame.board_time_s, frame.host_time_s, frame.forces_n - _forces(offsets_n))
