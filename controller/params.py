# The controller's settings as one validated pydantic model, loadable from and savable to JSON.
"""Every number the grasp law uses, with its unit, its default and its valid range.

Defaults are the paper's values where it gives them (G = 2.0, f_offset = 50 mN,
a_t = 0.7, a_n = 0.5). The paper's K = 100 has no unit; here K is metres of grasp
size per newton of force error *per control step* (one sensor frame).
K = 0.002 m/N per frame was tuned on the virtual hand with fixed-width bands: closed loop
on the 380 g bottle over K in {0.0005 .. 0.008} x w in {0.1, 0.25, 0.5} N; from K = 0.004
the grasp size limit-cycles, and on the bottle w < 0.25 N chatters on sensor noise; K =
0.002 settles within 0.5 s of contact without reversals. The loop closes through the
object, so ``k_grasp_m_per_n`` times the contact stiffness (newtons of normal force per
metre of grasp size) must stay below about 1, or the grasp oscillates. The support
thresholds (0.3 N for 5 frames) were tuned with the paper's experiments on the virtual hand.
Support detection is armed only after 25 carried frames (0.5 s at 50 Hz), so that a nudge
during the lift does not read as a support. A step of the grasp size is at most 1 mm
(50 mm/s at 50 Hz, about the fingers' speed): without the limit the force spike of a first
contact (4-5 N for a frame or two) asked for 8 mm a frame, and the fingers slammed shut on
the bottle at 13-20 N.

The deadband's width grows with the load: ``w = band_n + band_ratio * f_min`` (0.05 N +
0.5 f_min). ``band_ratio = 0`` is a fixed width, the paper's form; ``band_n = 1.0`` with
it is this SDK's earlier default. A fixed width fits one weight only: 1.0 N kept the
bottle and the chips can still while the arm accelerated (0.1 N dropped the can while
rotating it), but is nine times the empty cup's f_min (0.115 N), so the grip the closing
left on the cup (0.31 N) was never loosened towards it, and the first 20 g of coins
(f_min +0.13 N) stayed inside the band: no tightening. Proportional, the band is 0.11 N
wide on the empty cup and 1.3 N on the bottle; the cup's grasp size did not move in any of
the 700 frames it was held between lots (no chatter). Around the default, all five
experiments also pass at 0.02 or 0.05 N + 0.3 f_min, and rotate_and_place (the most
marginal) at 0.05 N + 0.4 or 0.6 f_min, at 0.1 N + 0.5 f_min, and with four other noise
seeds; at 0.1 N + 0.3 f_min it dropped the can with one seed of two. The price: a lot of
40 g or more landing at once pulls the lightly held cup out of the grip before the grasp
can close (README, the cup experiment).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

#: Grasp-size range used when neither the file nor the decoder gives one, metres.
DEFAULT_SIZE_LIMITS_M = (0.02, 0.13)


class ParamsError(ValueError):
    """A parameter file or value was refused; the message names every bad field."""


class ControllerParams(BaseModel):
    """Settings of the force-feedback grasp law (SI units; immutable)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    gain: float = Field(
        default=2.0, ge=0.0,
        description="G: desired normal force per newton of tangential force, dimensionless")
    force_offset_n: float = Field(
        default=0.05, ge=0.0, description="f_offset: least normal force per finger, N")
    band_n: float = Field(
        default=0.05, ge=0.0, description="fixed part of the deadband's width above f_min, N")
    band_ratio: float = Field(
        default=0.5, ge=0.0,
        description="part of the deadband's width proportional to f_min (0: a fixed width, "
        "the paper's form; band_n=1.0 with band_ratio=0 is this SDK's earlier default), "
        "dimensionless")
    k_grasp_m_per_n: float = Field(
        default=0.002, gt=0.0,
        description="K: grasp-size change per newton of force error per control step, m/N")
    k_release_m_per_n: float = Field(
        default=0.001, gt=0.0,
        description="K_release: opening per newton of normal force per control step, m/N")
    max_step_m: float = Field(
        default=0.001, gt=0.0,
        description="largest change of the grasp size in one control step, m")
    alpha_tangential: float = Field(
        default=0.7, gt=0.0, le=1.0,
        description="a_t: low-pass weight of a new tangential reading, dimensionless")
    alpha_normal: float = Field(
        default=0.5, gt=0.0, le=1.0,
        description="a_n: low-pass weight of a new normal reading, dimensionless")
    size_limits_m: tuple[float, float] | None = Field(
        default=None, description="(min, max) grasp size, m; None = the decoder's range")
    support_angle_rad: float = Field(
        default=math.pi / 2, gt=0.0, lt=math.pi,
        description="net pad load further than this from gravity is a support, rad")
    support_min_n: float = Field(
        default=0.3, ge=0.0, description="least net pad load of a support push, N")
    carry_min_n: float = Field(
        default=0.05, ge=0.0,
        description="least net pad load along gravity that counts as carrying the object, N "
        "(a 5 g weight; ten times the summed noise of three virtual pads, so a 28 g foam "
        "brick is felt)")
    support_debounce: int = Field(
        default=5, ge=1, description="consecutive support frames before RELEASE, count")
    force_model: Literal["net_load", "pad_shear"] = Field(
        default="net_load",
        description="how the tangential load and the support test are read from the pads: "
        "the summed pad load in the world frame (the object's load on the hand), or, as the "
        "paper writes, the pads' tangential parts only (see controller.law)")
    carry_frames: int = Field(
        default=25, ge=1,
        description="consecutive frames the load must pull along gravity in GRASP before a "
        "support can release (25 = 0.5 s at 50 Hz: a nudge during the lift is no support), "
        "count")
    stale_after_s: float = Field(
        default=0.1, gt=0.0,
        description="a frame later than this after the previous one is stale, s")
    max_force_n: float = Field(
        default=50.0, gt=0.0,
        description="a reading beyond this magnitude is corrupt and holds the grasp, N")
    gravity_world: tuple[float, float, float] = Field(
        default=(0.0, 0.0, -1.0), description="direction of gravity, world frame, any length")

    @model_validator(mode="after")
    def _check_relations(self) -> ControllerParams:
        if self.size_limits_m is not None:
            low, high = self.size_limits_m
            if not 0.0 < low < high:
                raise ValueError(f"size_limits_m must satisfy 0 < min < max, got {low}, {high}")
        if math.hypot(*self.gravity_world) == 0.0:
            raise ValueError("gravity_world must not be the zero vector")
        return self

    def band(self, tangential_n: float) -> tuple[float, float]:
        """(f_min, f_max) for a filtered tangential load: the least squeeze that holds it, and
        the squeeze above which the grasp loosens (the band widens with the load)."""
        f_min = self.gain * tangential_n + self.force_offset_n
        return f_min, f_min + self.band_n + self.band_ratio * f_min

    @property
    def size_range_m(self) -> tuple[float, float]:
        """The grasp-size limits the law clamps to, metres."""
        return self.size_limits_m if self.size_limits_m is not None else DEFAULT_SIZE_LIMITS_M

    def with_size_range(self, size_range_m: tuple[float, float]) -> ControllerParams:
        """These params, taking ``size_range_m`` (the decoder's) unless limits were set."""
        if self.size_limits_m is not None:
            return self
        return self.model_validate({**self.model_dump(), "size_limits_m": size_range_m})

    @classmethod
    def from_json(cls, text: str) -> ControllerParams:
        """Parse JSON text; unknown keys and invalid values raise :class:`ParamsError`."""
        try:
            return cls.model_validate_json(text)
        except ValidationError as err:
            raise ParamsError(f"invalid controller parameters:\n{err}") from None

    @classmethod
    def load(cls, path: str | Path) -> ControllerParams:
        """Read a JSON parameter file (keys are the field names; missing keys take defaults)."""
        return cls.from_json(Path(path).read_text())

    def save(self, path: str | Path) -> None:
        """Write every field to a JSON file that :meth:`load` reads back unchanged."""
        Path(path).write_text(self.model_dump_json(indent=2) + "\n")
