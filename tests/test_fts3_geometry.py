# Tests of fts3.geometry: conventions as settings, decomposition, software tare.
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pydantic
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fts3 import (
    FingertipForces,
    ForceFrame,
    SensorConvention,
    SensorSettings,
    apply_tare,
    decompose,
    pad_from_sensor,
    sensor_from_pad,
    tare_offsets,
)

conventions = st.builds(
    SensorConvention,
    normal_axis=st.sampled_from([0, 1, 2]),
    pressing_sign=st.sampled_from([-1, 1]),
    tangent_signs=st.tuples(st.sampled_from([-1, 1]), st.sampled_from([-1, 1])),
)
sensor_settings = st.builds(
    SensorSettings, sensors=st.lists(conventions, min_size=5, max_size=5).map(tuple)
)
forces = hnp.arrays(np.float64, (5, 3), elements=st.floats(-50, 50))


@settings(max_examples=100, deadline=None)
@given(sensor_settings, forces)
def test_pad_frame_mapping_is_a_signed_permutation(conv: SensorSettings, raw: np.ndarray) -> None:
    pad = pad_from_sensor(raw, conv)
    np.testing.assert_array_equal(sensor_from_pad(pad, conv), raw)
    np.testing.assert_allclose(np.linalg.norm(pad, axis=1), np.linalg.norm(raw, axis=1))


@settings(max_examples=100, deadline=None)
@given(sensor_settings, forces)
def test_normal_is_compression_positive_under_any_convention(
    conv: SensorSettings, raw: np.ndarray
) -> None:
    parts = decompose(raw, conv)
    for i, sensor in enumerate(conv.sensors):
        assert parts.normal_n[i] == sensor.pressing_sign * raw[i, sensor.normal_axis]
    assert (parts.tangential_n[:, 0] == 0).all()
    pad = pad_from_sensor(raw, conv)
    np.testing.assert_array_equal(parts.tangential_n[:, 1:], pad[:, 1:])


def test_defaults_pressing_makes_raw_x_negative_and_normal_positive() -> None:
    raw = np.zeros((5, 3))
    raw[1] = [-2.0, 0.3, -0.1]  # the object pushes the index pad inwards and shears it
    parts = decompose(ForceFrame(None, 0.0, raw))
    assert parts.normal_n[1] == 2.0
    np.testing.assert_array_equal(parts.tangential_n[1], [0.0, 0.3, -0.1])
    assert parts.tangential_magnitude_n[1] == pytest.approx(math.hypot(0.3, 0.1))
    np.testing.assert_array_equal(pad_from_sensor(raw), raw)  # sensor frame = pad frame


def test_vendor_z_normal_convention() -> None:
    vendor = SensorSettings(sensors=(SensorConvention(normal_axis=2),) * 5)
    raw = np.zeros((5, 3))
    raw[0] = [0.4, -0.2, -1.5]
    parts = decompose(raw, vendor)
    assert parts.normal_n[0] == 1.5
    np.testing.assert_array_equal(parts.tangential_n[0], [0.0, 0.4, -0.2])


def test_absent_axes_stay_absent_and_never_mix() -> None:
    raw = np.full((5, 3), math.nan)
    raw[2] = [math.nan, math.nan, -0.8]  # a Z-only sensor
    raw[3] = [-1.0, 0.1, 0.2]
    default = decompose(raw)
    assert math.isnan(default.normal_n[2]) and math.isnan(default.normal_n[0])
    np.testing.assert_array_equal(default.tangential_n[2], [0.0, math.nan, -0.8])
    assert np.isnan(default.tangential_n[0]).all()
    assert default.normal_n[3] == 1.0
    vendor = decompose(raw, SensorSettings(sensors=(SensorConvention(normal_axis=2),) * 5))
    assert vendor.normal_n[2] == pytest.approx(0.8)
    assert np.isnan(vendor.tangential_n[2]).all()


def test_decompose_refuses_wrong_shape() -> None:
    with pytest.raises(ValueError):
        decompose(np.zeros((3, 5)))
    with pytest.raises(ValueError):
        FingertipForces(normal_n=np.zeros(4), tangential_n=np.zeros((5, 3)))


def test_settings_load_from_json(tmp_path: Path) -> None:
    custom = SensorSettings(
        sensors=(
            SensorConvention(normal_axis=2, pressing_sign=1, tangent_signs=(-1, 1)),
            *(SensorConvention(),) * 4,
        ),
        max_abs_n=35.0,
    )
    path = tmp_path / "sensors.json"
    path.write_text(custom.model_dump_json(indent=2))
    assert SensorSettings.load(path) == custom
    assert SensorSettings.load(path).sensors[0].columns() == (2, 0, 1)


@pytest.mark.parametrize(
    "text",
    [
        '{"sensors": [{"normal_axis": 0}]}',  # four sensors missing
        '{"max_abs_n": -1}',
        '{"sensors": [' + ",".join(['{"pressing_sign": 0}'] * 5) + "]}",
        '{"sensors": [' + ",".join(['{"normal_axis": 3}'] * 5) + "]}",
        '{"max_abs_newtons": 30}',  # a typo is an error, not a silent default
    ],
)
def test_bad_settings_files_are_refused(tmp_path: Path, text: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(pydantic.ValidationError):
        SensorSettings.load(path)


def test_software_tare_averages_and_skips_absent_axes() -> None:
    first = np.full((5, 3), 0.1)
    second = np.full((5, 3), 0.3)
    second[4] = math.nan  # the little sensor vanished in one frame
    first[3] = math.nan
    second[3] = math.nan  # and ring was never there
    frames = [ForceFrame(None, 0.0, first), ForceFrame(None, 0.02, second)]
    offsets = tare_offsets(frames)
    np.testing.assert_allclose(offsets[:3], 0.2)
    np.testing.assert_array_equal(offsets[3], 0.0)
    np.testing.assert_allclose(offsets[4], 0.1)
    tared = apply_tare(frames[1], offsets)
    np.testing.assert_allclose(tared.forces_n[0], 0.1)
    assert np.isnan(tared.forces_n[3:]).all()
    assert tared.host_time_s == 0.02
    with pytest.raises(ValueError):
        tare_offsets([])


def expected_decomposition(raw: np.ndarray, conv: SensorSettings) -> tuple[list[float], list]:
    """decompose() spelled out per sensor from the module notes, without the module's code."""
    normals, tangents = [], []
    for row, sensor in zip(raw, conv.sensors, strict=True):
        c = sensor.normal_axis
        pad_y = sensor.tangent_signs[0] * row[(c + 1) % 3]
        pad_z = sensor.tangent_signs[1] * row[(c + 2) % 3]
        normals.append(sensor.pressing_sign * row[c])
        both_absent = math.isnan(pad_y) and math.isnan(pad_z)
        tangents.append([math.nan if both_absent else 0.0, pad_y, pad_z])
    return normals, tangents


@settings(max_examples=200, deadline=None)
@given(
    sensor_settings,
    hnp.arrays(np.float64, (5, 3), elements=st.floats(-50, 50) | st.just(math.nan)),
)
def test_decompose_matches_the_documented_convention_computed_here(
    conv: SensorSettings, raw: np.ndarray
) -> None:
    normals, tangents = expected_decomposition(raw, conv)
    parts = decompose(raw, conv)
    np.testing.assert_array_equal(parts.normal_n, normals)
    np.testing.assert_array_equal(parts.tangential_n, tangents)


def test_swapped_tangent_signs_in_literal_numbers() -> None:
    """Normal on Y, pressing positive, pad y = -Z column, pad z = +X column."""
    conv = SensorConvention(normal_axis=1, pressing_sign=1, tangent_signs=(-1, 1))
    assert conv.columns() == (1, 2, 0)
    assert conv.signs() == (-1, -1, 1)
    raw = np.zeros((5, 3))
    raw[4] = [0.5, 2.0, -0.25]
    parts = decompose(raw, SensorSettings(sensors=(SensorConvention(),) * 4 + (conv,)))
    assert parts.normal_n[4] == 2.0
    np.testing.assert_array_equal(parts.tangential_n[4], [0.0, 0.25, 0.5])
    np.testing.assert_array_equal(pad_from_sensor(raw, SensorSettings(sensors=(conv,) * 5))[4],
                                  [-2.0, 0.25, 0.5])
    flipped = SensorConvention(tangent_signs=(1, -1))
    raw[4] = [-1.0, 0.3, 0.7]
    parts = decompose(raw, SensorSettings(sensors=(flipped,) * 5))
    np.testing.assert_array_equal(parts.tangential_n[4], [0.0, 0.3, -0.7])


@pytest.mark.parametrize(
    ("row", "tangent"),
    [
        ([math.nan, 0.1, 0.2], [0.0, 0.1, 0.2]),  # no normal reading: the shear is still there
        ([-1.0, math.nan, 0.2], [0.0, math.nan, 0.2]),  # one tangent absent: x is still 0
        ([-1.0, 0.1, math.nan], [0.0, 0.1, math.nan]),
        ([-1.0, math.nan, math.nan], [math.nan, math.nan, math.nan]),  # no shear at all
    ],
)
def test_the_tangent_is_absent_only_when_both_pad_plane_axes_are(
    row: list[float], tangent: list[float]
) -> None:
    raw = np.zeros((5, 3))
    raw[2] = row
    np.testing.assert_array_equal(decompose(raw).tangential_n[2], tangent)


def test_settings_defaults_and_bounds_in_numbers() -> None:
    default = SensorSettings()
    assert (default.max_abs_n, default.max_line_bytes) == (50.0, 256)
    assert default.sensors == (SensorConvention(normal_axis=0, pressing_sign=-1,
                                                tangent_signs=(1, 1)),) * 5
    assert SensorSettings(max_line_bytes=64).max_line_bytes == 64  # a timestamped line fits
    for bad in ({"max_line_bytes": 63}, {"max_abs_n": 0.0}):
        with pytest.raises(pydantic.ValidationError):
            SensorSettings(**bad)  # type: ignore[arg-type]


def test_a_tare_over_frames_that_never_saw_an_axis_is_zero_without_warnings() -> None:
    import warnings

    absent = np.full((5, 3), math.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        offsets = tare_offsets([ForceFrame(None, 0.0, absent)] * 3)
    np.testing.assert_array_equal(offsets, np.zeros((5, 3)))


def test_a_tare_of_no_frames_says_what_it_needs() -> None:
    with pytest.raises(ValueError, match="a software tare needs at least one frame"):
        tare_offsets([])


def _bits(a: np.ndarray) -> list[int]:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64).ravel().tolist()


def _numpy_decomposition(raw: np.ndarray, conv: SensorSettings) -> tuple[np.ndarray, np.ndarray]:
    """The decomposition as whole-array numpy operations: what decompose must give, bit for
    bit (its loop on Python floats is only faster)."""
    pad = pad_from_sensor(raw, conv)
    normal = 0.0 - pad[:, 0]
    pad[:, 0] = np.where(np.isnan(pad[:, 1]) & np.isnan(pad[:, 2]), np.nan, 0.0)
    return normal, pad


odd = st.sampled_from([math.nan, -math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, 1e308])


@settings(max_examples=300, deadline=None)
@given(sensor_settings, hnp.arrays(np.float64, (5, 3), elements=st.floats(-50, 50) | odd))
def test_decompose_is_the_numpy_decomposition_to_the_bit(
    conv: SensorSettings, raw: np.ndarray
) -> None:
    normal, tangential = _numpy_decomposition(raw, conv)
    for settings_object in (conv, conv.model_copy()):  # the one seen last, and an equal one
        parts = decompose(ForceFrame(None, 0.0, raw), settings_object)
        assert _bits(parts.normal_n) == _bits(normal)
        assert _bits(parts.tangential_n) == _bits(tangential)
        assert not parts.normal_n.flags.writeable and not parts.tangential_n.flags.writeable


def test_settings_changed_between_frames_are_the_ones_used() -> None:
    raw = np.arange(15.0).reshape(5, 3)
    vendor = SensorSettings(sensors=(SensorConvention(normal_axis=2),) * 5)
    for conv in (SensorSettings(), vendor, SensorSettings(), vendor):
        normal, _ = _numpy_decomposition(raw, conv)
        assert _bits(decompose(raw, conv).normal_n) == _bits(normal)


def test_forces_taken_over_must_be_what_a_frame_holds() -> None:
    with pytest.raises(ValueError, match="normal_n"):
        FingertipForces.owning(np.zeros(4), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="tangential_n"):
        FingertipForces.owning(np.zeros(5), np.zeros((5, 3), dtype=np.float32))
    with pytest.raises(ValueError, match="forces_n"):
        ForceFrame.owning(None, 0.0, np.zeros((3, 5)))
    forces = np.zeros((5, 3))
    frame = ForceFrame.owning(1.0, 2.0, forces)
    assert frame.forces_n is forces and not forces.flags.writeable
    assert (frame.board_time_s, frame.host_time_s) == (1.0, 2.0)
