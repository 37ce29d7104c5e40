"""The controller's settings as one validated pydantic model, loadable from and savable to JSON.

Every number the grasp law uses, with its unit, its default and its valid range.

Defaults are the paper's values where it gives them (G = 2.0, a_t = 0.7, a_n = 0.5; the
paper, Sec. IV-B) but one: f_offset is 0.3 N, not the paper's 50 mN, because a grip that
light cannot catch a load that lands at once (a handful of coins) before the object falls;
``ControllerParams.paper()`` keeps 50 mN. The rest were tuned on the virtual hand over the
sweep of the catalog's objects. K, which the paper gives without a unit, is metres of grasp
size per newton of force error per control step (one sensor frame), and must stay below
about 1 / contact stiffness or the grasp oscillates; the deadband widens with the load,
``w = band_n + band_ratio * G * f_t``, because a fixed width suits one weight only. The
measurements behind each default, with the commands that reproduce them, are in
docs/TUNING.md; docs/CONTROL_LAW.md ties each setting to the paper.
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
        default=0.3, ge=0.0,
        description="f_offset: least normal force per finger, N (the paper: 0.05; see "
        "offset_cap_ratio for fragile objects)")
    band_n: float = Field(
        default=0.075, ge=0.0, description="fixed part of the deadband's width above f_min, N")
    band_ratio: float = Field(
        default=0.5, ge=0.0,
        description="part of the deadband's width proportional to the squeeze the load asks "
        "for, G times the tangential load (0: a fixed width, the paper's form), "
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
    # Extensions beyond the paper (docs/CONTROL_LAW.md), on by default since they held more
    # of the sweep (docs/TUNING.md); EXTENSIONS_OFF turns them off, paper() is the paper's law.
    contact_n: float = Field(
        default=0.05, gt=0.0,
        description="normal force at which an active finger counts as touching, N")
    close_until_all_touch: bool = Field(
        default=True,
        description="in GRASP, keep closing until every active finger touches (the mean "
        "reaching the band is not enough: one finger pressing alone pushes the object away)")
    touch_max_n: float = Field(
        default=1.0, gt=0.0,
        description="close_until_all_touch closes for a finger that does not touch only "
        "while no active finger presses harder than this, N (a finger that cannot reach "
        "the object must not make the others squeeze until a servo trips)")
    carry_angle_rad: float | None = Field(
        default=math.pi / 4, gt=0.0, lt=math.pi,
        description="the load counts as carried (arming support detection) only within this "
        "angle of gravity, rad (None: support_angle_rad, the law as before); a sideways "
        "push on an object still on the table is not carrying it")
    approach_step_m: float | None = Field(
        default=0.002, gt=0.0,
        description="largest closing step while no active finger touches, m (None: "
        "max_step_m)")
    contact_step_m: float | None = Field(
        default=0.0005, gt=0.0,
        description="largest closing step once a finger touches, m (None: max_step_m)")
    max_force_rate_n_per_s: float | None = Field(
        default=10.0, gt=0.0,
        description="no closing step in a frame where the mean normal force rose faster "
        "than this, N/s (None: no limit): the closing never overshoots at first contact")
    hold_on_outside_push: bool = Field(
        default=True,
        description="in GRASP, no closing while a support pushes (its frames counted towards "
        "a release) or while a pad is pushed from outside (a normal force below -contact_n: "
        "the finger's back on the table): neither is load to squeeze for")
    max_normal_n: float | None = Field(
        default=None, gt=0.0,
        description="the normal force no active finger may exceed, N (None: no limit): "
        "above it the grasp opens, the band is capped below the mean at which the "
        "hardest-pressing finger would reach it, and closing slows as that finger nears it "
        "(fragile objects)")
    hand_max_normal_n: float | None = Field(
        default=12.0, gt=0.0,
        description="the hand's own limit on any active finger's normal force, N, kept like "
        "max_normal_n (the lower of the two applies; None: none): the RH8D's fingers give "
        "10-15 N at the firmware's default current limit (handsim.model), and squeezing past "
        "that holds a servo saturated until its overload cut-off trips")
    slip_gain_max: float | None = Field(
        default=4.0, gt=0.0,
        description="the margin G may rise on incipient slip up to this (or gain, if that is "
        "higher), dimensionless (None: G stays fixed, the paper's law); it never falls below "
        "gain in a grasp")
    slip_drop_ratio: float = Field(
        default=0.15, gt=0.0, lt=1.0,
        description="a fall of the mean normal force by this fraction of its reference, "
        "with the grasp not opening, while the load pulls along gravity, is incipient slip")
    slip_gain_step: float = Field(
        default=0.25, gt=0.0,
        description="relative rise of the margin per incipient slip, dimensionless")
    slip_safety: float = Field(
        default=1.3, ge=1.0,
        description="on a slip the margin is also at least this over the friction the "
        "pads showed when it began (tangential over normal load), dimensionless")
    load_rate_s: float = Field(
        default=0.05, ge=0.0,
        description="the band's floor also counts this many seconds of the tangential "
        "load's present rise, s (0: off): a sudden load is answered before it is filtered")
    light_load_n: float | None = Field(
        default=0.005, gt=0.0,
        description="the low-passed net pad load along gravity (within carry_angle_rad) that "
        "also counts as carrying the object while every active finger touches it, N (None: "
        "only carry_min_n, the law as before): a 1 g object's 10 mN is within the raw "
        "readings' noise, not within their low-pass's")
    load_alpha: float = Field(
        default=0.1, gt=0.0, le=1.0,
        description="low-pass weight of a new net pad load in the carried-load estimate "
        "(light_load_n, support_ratio), dimensionless")
    support_floor_n: float | None = Field(
        default=0.03, gt=0.0,
        description="with support_ratio, the support push the release needs is support_ratio "
        "times the most the hand has carried, at least this and at most support_min_n, N; a "
        "frame in which no active finger touches the carried object any more (pushed out "
        "by the support, taken, fallen) counts towards the release too (None: "
        "support_min_n always and an empty hand closes, the law as before): a light object "
        "slides up through the grasp before it pushes 0.3 N")
    support_ratio: float = Field(
        default=0.25, gt=0.0,
        description="the support push a release needs, as a part of the carried load "
        "(see support_floor_n), dimensionless")
    relief_ratio: float | None = Field(
        default=0.25, gt=0.0, lt=1.0,
        description="with the carried-load estimate (light_load_n or support_floor_n), after "
        "a steady carry (carry_frames frames with the low-passed load along gravity within "
        "this part of the most carried of it, and the raw load as near the low-pass, so not a "
        "grasp chattering on the table): a frame in which the low-passed load along gravity "
        "has fallen to this part of the most the hand has carried, a fall of at least the "
        "push a release needs, counts towards the release, dimensionless (None: only a load "
        "pointing away from gravity does, the law as before): a support that takes the "
        "weight while the pads slide on the object leaves the load pointing down, not up")
    release_min_step_m: float | None = Field(
        default=0.0005, gt=0.0,
        description="in RELEASE the grasp opens at least this much per control step, m "
        "(None: only in proportion to the squeeze, the paper's law, which stops opening "
        "once the squeeze is gone)")
    offset_cap_ratio: float = Field(
        default=0.5, gt=0.0, le=1.0,
        description="with max_normal_n set, f_offset is at most this part of it, "
        "dimensionless: a fragile object's grip keeps the rest of its budget for the load")
    ready_frames: int = Field(
        default=10, ge=1,
        description="consecutive frames every active finger must touch with the mean in "
        "the band before the grasp reports itself ready to lift, count")

    @classmethod
    def paper(cls) -> ControllerParams:
        """The paper's law exactly: its G, f_offset, a_t and a_n, the pads' shear as the load,
        a fixed band, and none of the extensions (the sweep's ``paper`` baseline)."""
        return cls.model_validate({**EXTENSIONS_OFF, "force_model": "pad_shear",
                                   "band_ratio": 0.0, "band_n": 0.05})

    @property
    def extended(self) -> bool:
        """Whether any extension beyond the paper's law is on."""
        return (self.close_until_all_touch or self.hold_on_outside_push
                or self.approach_step_m is not None
                or self.contact_step_m is not None or self.max_force_rate_n_per_s is not None
                or self.max_normal_n is not None or self.slip_gain_max is not None
                or self.load_rate_s > 0.0 or self.carry_angle_rad is not None
                or self.light_load_n is not None or self.support_floor_n is not None
                or self.release_min_step_m is not None or self.relief_ratio is not None
                or self.hand_max_normal_n is not None)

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
        asked = self.gain * tangential_n
        f_min = asked + self.force_offset_n
        return f_min, f_min + self.band_n + self.band_ratio * asked

    @property
    def carry_limit_rad(self) -> float:
        """How far from gravity the load may point and still count as carried, rad."""
        return self.support_angle_rad if self.carry_angle_rad is None else self.carry_angle_rad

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


#: The settings that turn every extension beyond the paper off (the law of release 0.1).
EXTENSIONS_OFF: dict[str, object] = {
    "close_until_all_touch": False, "hold_on_outside_push": False, "carry_angle_rad": None,
    "approach_step_m": None, "contact_step_m": None, "max_force_rate_n_per_s": None,
    "max_normal_n": None, "slip_gain_max": None, "load_rate_s": 0.0,
    "light_load_n": None, "support_floor_n": None, "release_min_step_m": None,
    "relief_ratio": None,
    "force_offset_n": 0.05, "hand_max_normal_n": None,
}
