"""The tick-to-radian map and current limits of each RH8D actuator, as a validated model and file.

No tick-to-angle map has been checked against hardware (docs/HARDWARE.md, "Control
table"), so the defaults are linear over each actuator's range in the hand's public URDF,
and every number is a setting that a JSON file can override.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path
from typing import Self

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rh8d.description import ACTUATOR_RANGES, ACTUATORS
from rh8d.errors import CalibrationError

TICK_MAX = 4095
SPEED_UNIT_MAX = 1023
#: MX-series speed unit, 0.114 rev/min, in position ticks a second (unconfirmed on the RH8D).
MX_SPEED_UNIT_TICKS_S = 0.114 * 4096 / 60
DEFAULT_CURRENT_LIMIT_MA = 1000


class JointCalibration(BaseModel):
    """One actuator: ``tick_at_lower`` maps to ``lower_rad``, ``tick_at_upper`` to ``upper_rad``."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    lower_rad: float = Field(allow_inf_nan=False)
    upper_rad: float = Field(allow_inf_nan=False)
    tick_at_lower: int = Field(default=0, ge=0, le=TICK_MAX)
    tick_at_upper: int = Field(default=TICK_MAX, ge=0, le=TICK_MAX)
    current_limit_ma: int = Field(default=DEFAULT_CURRENT_LIMIT_MA, gt=0, le=32767)

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if not self.lower_rad < self.upper_rad:
            raise ValueError(f"lower_rad {self.lower_rad} must be below upper_rad {self.upper_rad}")
        if self.tick_at_lower == self.tick_at_upper:
            raise ValueError("tick_at_lower and tick_at_upper must differ")
        return self

    @cached_property
    def rad_per_tick(self) -> float:
        """Signed: negative when ticks grow toward the lower limit."""
        return (self.upper_rad - self.lower_rad) / (self.tick_at_upper - self.tick_at_lower)

    @cached_property
    def linear(self) -> tuple[float, float, int, float]:
        """``(lower_rad, upper_rad, tick_at_lower, rad_per_tick)``: the map's numbers, for
        :class:`Calibration`'s conversions of all joints at once."""
        return self.lower_rad, self.upper_rad, self.tick_at_lower, self.rad_per_tick

    def clamp(self, angle_rad: float) -> float:
        """The angle limited to the joint's range; ValueError when it is not a finite number."""
        return _clamp(angle_rad, self.lower_rad, self.upper_rad)

    def to_ticks(self, angle_rad: float) -> int:
        """Goal-position ticks for an angle, after clamping it to the joint's range."""
        return _ticks(angle_rad, *self.linear)

    def to_rad(self, ticks: int) -> float:
        """The angle of a position reading (not clamped: a reading may lie past the limits)."""
        return self.lower_rad + (ticks - self.tick_at_lower) * self.rad_per_tick


# The conversions as plain functions of the map's numbers, clamping by comparison (what
# min(max(x, low), high) returns, without the two calls): a command converts every joint.


def _clamp(angle_rad: float, lower: float, upper: float) -> float:
    if not math.isfinite(angle_rad):
        raise ValueError(f"joint target must be a finite angle in radians, got {angle_rad!r}")
    angle = lower if lower > angle_rad else angle_rad
    return upper if upper < angle else angle


def _ticks(angle_rad: float, lower: float, upper: float, tick_at_lower: int,
           rad_per_tick: float) -> int:
    ticks = round(tick_at_lower + (_clamp(angle_rad, lower, upper) - lower) / rad_per_tick)
    return 0 if ticks < 0 else (TICK_MAX if ticks > TICK_MAX else ticks)


def _default_joints() -> dict[str, JointCalibration]:
    return {
        name: JointCalibration(lower_rad=ACTUATOR_RANGES[name].lower,
                               upper_rad=ACTUATOR_RANGES[name].upper)
        for name in ACTUATORS
    }


class Calibration(BaseModel):
    """Every actuator's map, plus the speed unit shared by all of them."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    joints: dict[str, JointCalibration] = Field(default_factory=_default_joints)
    speed_unit_ticks_s: float = Field(default=MX_SPEED_UNIT_TICKS_S, gt=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _all_joints(self) -> Self:
        missing = [name for name in ACTUATORS if name not in self.joints]
        unknown = [name for name in self.joints if name not in ACTUATORS]
        if missing or unknown:
            raise ValueError(
                f"calibration must name exactly the joints {list(ACTUATORS)}; "
                f"missing {missing}, unknown {unknown}"
            )
        return self

    def goal_ticks(self, targets: Mapping[str, float]) -> dict[str, int]:
        """``JointCalibration.to_ticks`` of each target, by joint name (KeyError: no such
        joint; ValueError: a target that is not a finite number)."""
        joints = self.joints
        return {name: _ticks(angle, *joints[name].linear) for name, angle in targets.items()}

    def angles(self, ticks: Mapping[str, int]) -> dict[str, float]:
        """``JointCalibration.to_rad`` of each reading, by joint name."""
        joints = self.joints
        out = {}
        for name, t in ticks.items():
            lower, _, tick_at_lower, rad_per_tick = joints[name].linear
            out[name] = lower + (t - tick_at_lower) * rad_per_tick
        return out

    def speed_to_units(self, joint: str, speed_rad_s: float) -> int:
        """Goal-speed units for a joint speed; at least 1, since 0 would mean full speed."""
        if not math.isfinite(speed_rad_s) or speed_rad_s <= 0:
            raise ValueError(f"speed must be a positive finite rad/s, got {speed_rad_s!r}")
        units = speed_rad_s / self._rad_s_per_unit(joint)
        return min(max(round(units), 1), SPEED_UNIT_MAX)

    def units_to_speed(self, joint: str, units: int) -> float:
        """Joint speed in rad/s of a signed present-speed reading (signed like the angle)."""
        return units * self.speed_unit_ticks_s * self.joints[joint].rad_per_tick

    def _rad_s_per_unit(self, joint: str) -> float:
        return self.speed_unit_ticks_s * abs(self.joints[joint].rad_per_tick)

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        """Read a JSON calibration file; CalibrationError says what is wrong with it and where."""
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise CalibrationError(f"cannot read calibration file {path}: {exc}") from exc
        try:
            return cls.model_validate(json.loads(text))
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"{path} is not valid JSON: {exc}") from exc
        except ValidationError as exc:
            raise CalibrationError(f"{path} is not a valid RH8D calibration:\n{exc}") from exc

    def save(self, path: str | Path) -> None:
        """Write the JSON file :meth:`load` reads, whole or not at all (a temporary file beside
        it, renamed over it): an interrupted save never leaves half a calibration."""
        path = Path(path)
        partial = path.with_name(f".{path.name}.partial")
        try:
            partial.write_text(self.model_dump_json(indent=2) + "\n")
            os.replace(partial, path)
        except BaseException:
            partial.unlink(missing_ok=True)
            raise
