# ControllerParams: the paper's defaults, JSON round trip, and refusal of invalid values.
"""Examples and a round-trip property of :class:`controller.ControllerParams`."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from controller import ControllerParams, ParamsError
from controller.params import DEFAULT_SIZE_LIMITS_M


def test_defaults_are_the_papers_values_but_the_offset() -> None:
    p = ControllerParams()
    assert (p.gain, p.force_offset_n, p.alpha_tangential, p.alpha_normal) == (2.0, 0.3, 0.7, 0.5)
    assert p.support_angle_rad == pytest.approx(math.pi / 2)
    assert p.size_range_m == DEFAULT_SIZE_LIMITS_M == (0.02, 0.13)
    paper = ControllerParams.paper()
    assert (paper.gain, paper.force_offset_n, paper.alpha_tangential,
            paper.alpha_normal) == (2.0, 0.05, 0.7, 0.5)
    assert not paper.extended


@settings(deadline=None)
@given(
    gain=st.floats(0.0, 10.0), band=st.floats(0.0, 5.0), ratio=st.floats(0.0, 3.0),
    k=st.floats(1e-6, 0.1), alpha=st.floats(0.01, 1.0), debounce=st.integers(1, 50),
    low=st.floats(0.001, 0.1), span=st.floats(0.001, 0.2),
)
def test_json_round_trip_is_exact(gain: float, band: float, ratio: float, k: float,
                                  alpha: float, debounce: int, low: float, span: float) -> None:
    p = ControllerParams(gain=gain, band_n=band, band_ratio=ratio, k_grasp_m_per_n=k,
                         alpha_normal=alpha, support_debounce=debounce,
                         size_limits_m=(low, low + span))
    assert ControllerParams.from_json(p.model_dump_json()) == p


@settings(deadline=None)
@given(band=st.floats(0.0, 5.0), ratio=st.floats(0.0, 3.0),
       load=st.floats(0.0, 30.0), more=st.floats(0.0, 30.0))
def test_the_band_widens_as_the_load_grows(
        band: float, ratio: float, load: float, more: float) -> None:
    p = ControllerParams(band_n=band, band_ratio=ratio)
    f_min, f_max = p.band(load)
    assert f_min == p.gain * load + p.force_offset_n
    heavier_min, heavier_max = p.band(load + more)
    assert heavier_min >= f_min  # a heavier load asks for at least the squeeze of a lighter
    assert heavier_max - heavier_min >= f_max - f_min - 1e-12  # and never narrows the room
    assert f_max - f_min >= band - 1e-12  # the fixed part is the least width


def test_the_default_band_is_narrow_for_the_empty_cup_and_wide_for_the_bottle() -> None:
    """The tuned band's width at the load of the cup (10 g) and of the bottle (380 g), each
    carried by three fingers."""
    p = ControllerParams()
    width = {kg: p.band(kg * 9.81 / 3)[1] - p.band(kg * 9.81 / 3)[0] for kg in (0.010, 0.380)}
    assert width[0.010] < 0.13  # less than one 20 g lot raises f_min
    assert width[0.380] > 1.0
    # A fixed width (the paper's form) with band_ratio 0; 1.0 N was this SDK's earlier default.
    assert ControllerParams(band_n=1.0, band_ratio=0.0).band(1.0) == pytest.approx((2.3, 3.3))


def test_save_and_load_a_file(tmp_path: Path) -> None:
    p = ControllerParams(k_grasp_m_per_n=0.0005, support_debounce=3)
    path = tmp_path / "params.json"
    p.save(path)
    assert ControllerParams.load(path) == p
    (tmp_path / "partial.json").write_text('{"band_n": 0.25}')
    partial = ControllerParams.load(tmp_path / "partial.json")
    assert partial.band_n == 0.25 and partial.gain == 2.0  # missing keys take defaults


@pytest.mark.parametrize(("text", "field"), [
    ('{"gain": -1}', "gain"),
    ('{"alpha_normal": 0}', "alpha_normal"),
    ('{"alpha_tangential": 1.5}', "alpha_tangential"),
    ('{"k_grasp_m_per_n": 0}', "k_grasp_m_per_n"),
    ('{"support_debounce": 0}', "support_debounce"),
    ('{"support_angle_rad": 4}', "support_angle_rad"),
    ('{"stale_after_s": -0.1}', "stale_after_s"),
    ('{"size_limits_m": [0.1, 0.05]}', "size_limits_m"),
    ('{"gravity_world": [0, 0, 0]}', "gravity_world"),
    ('{"band_n": "wide"}', "band_n"),
    ('{"band_ratio": -0.5}', "band_ratio"),
    ('{"kk": 1}', "kk"),
    ('{"gain": NaN}', "gain"),
    ('{"gain": 2.0', "json"),
])
def test_invalid_values_are_refused_with_a_message(text: str, field: str) -> None:
    with pytest.raises(ParamsError, match=field):
        ControllerParams.from_json(text)


def test_invalid_keyword_values_are_refused() -> None:
    with pytest.raises(ValidationError, match="force_offset_n"):
        ControllerParams(force_offset_n=-0.05)
    with pytest.raises(ValidationError, match="support_min_n"):
        ControllerParams(support_min_n=math.inf)


def test_params_are_immutable() -> None:
    with pytest.raises(ValidationError):
        ControllerParams().gain = 3.0


def test_decoder_range_fills_only_unset_limits() -> None:
    assert ControllerParams().with_size_range((0.03, 0.11)).size_range_m == (0.03, 0.11)
    mine = ControllerParams(size_limits_m=(0.04, 0.1))
    assert mine.with_size_range((0.03, 0.11)).size_range_m == (0.04, 0.1)
    with pytest.raises(ValidationError):
        ControllerParams().with_size_range((0.11, 0.03))


def test_every_default_is_pinned_as_a_literal() -> None:
    """The paper, Sec. IV-B (Parameter tuning), gives G = 2.0, f_offset = 50 mN (its sign
    convention writes -50 mN; the default is 0.3 N, ``paper()`` keeps 50 mN), alpha_t = 0.7
    and alpha_n = 0.5; the other values are this SDK's documented tuning
    (controller.params). Written out, not read from the class."""
    assert ControllerParams().model_dump() == {
        "gain": 2.0,
        "force_offset_n": 0.3,
        "band_n": 0.075,
        "band_ratio": 0.5,
        "k_grasp_m_per_n": 0.002,
        "k_release_m_per_n": 0.001,
        "max_step_m": 0.001,
        "alpha_tangential": 0.7,
        "alpha_normal": 0.5,
        "size_limits_m": None,
        "support_angle_rad": 1.5707963267948966,
        "support_min_n": 0.3,
        "carry_min_n": 0.05,
        "support_debounce": 5,
        "force_model": "net_load",
        "carry_frames": 25,
        "stale_after_s": 0.1,
        "max_force_n": 50.0,
        "gravity_world": (0.0, 0.0, -1.0),
        "contact_n": 0.05,
        "close_until_all_touch": True,
        "hold_on_outside_push": True,
        "touch_max_n": 1.0,
        "carry_angle_rad": 0.7853981633974483,
        "approach_step_m": 0.002,
        "contact_step_m": 0.0005,
        "max_force_rate_n_per_s": 10.0,
        "max_normal_n": None,
        "hand_max_normal_n": 12.0,
        "slip_gain_max": 4.0,
        "slip_drop_ratio": 0.15,
        "slip_gain_step": 0.25,
        "slip_safety": 1.3,
        "load_rate_s": 0.05,
        "light_load_n": 0.005,
        "load_alpha": 0.1,
        "support_floor_n": 0.03,
        "support_ratio": 0.25,
        "release_min_step_m": 0.0005,
        "relief_ratio": 0.25,
        "offset_cap_ratio": 0.5,
        "ready_frames": 10,
    }


def test_the_default_band_in_numbers() -> None:
    """f_min = 2.0 * 1.5 + 0.3 = 3.3 N; width 0.075 + 0.5 * 2.0 * 1.5 = 1.575 N (the part
    proportional to what the load asks for, the least grip left out)."""
    f_min, f_max = ControllerParams().band(1.5)
    assert f_min == pytest.approx(3.3)
    assert f_max == pytest.approx(4.875)


@pytest.mark.parametrize(
    "field", ["k_grasp_m_per_n", "k_release_m_per_n", "max_step_m", "stale_after_s",
              "max_force_n", "alpha_tangential", "alpha_normal"],
)
def test_zero_is_refused_where_only_positive_values_make_sense(field: str) -> None:
    with pytest.raises(ValidationError):
        ControllerParams(**{field: 0.0})


def test_size_limits_and_gravity_relations_are_checked() -> None:
    for limits in [(0.0, 0.1), (0.1, 0.1), (0.1, 0.05)]:
        with pytest.raises(ValidationError, match="size_limits_m"):
            ControllerParams(size_limits_m=limits)
    with pytest.raises(ValidationError, match="gravity_world"):
        ControllerParams(gravity_world=(0.0, 0.0, 0.0))
    assert ControllerParams(size_limits_m=(0.001, 0.002)).size_range_m == (0.001, 0.002)
