# The grasp generator: labels by forward kinematics, limits, the documented rules per type, seeds.
from __future__ import annotations

import numpy as np
import pytest

from rh8d.description import ACTUATOR_RANGES, POSTURE_ACTUATORS
from synergy.grasps import GRASP_TYPES, family, full_q, generate, nominal_curve
from synergy.kinematics import fingertip_frames, grasp_size

Data = tuple[np.ndarray, np.ndarray, np.ndarray]
J = {name: i for i, name in enumerate(POSTURE_ACTUATORS)}


@pytest.fixture(scope="module")
def data() -> Data:
    return generate(600, seed=3)


def rows(data: Data, name: str) -> tuple[np.ndarray, np.ndarray]:
    q, types, sizes = data
    mask = types == GRASP_TYPES.index(name)
    return q[mask], sizes[mask]


def test_every_posture_is_labelled_with_its_forward_kinematics_size(data: Data) -> None:
    q, types, sizes = data
    assert q.shape == (1800, 7) and types.shape == sizes.shape == (1800,)
    np.testing.assert_array_equal(sizes, grasp_size(full_q(q)))
    assert np.bincount(types).tolist() == [600, 600, 600]


def test_postures_stay_inside_the_actuator_ranges(data: Data) -> None:
    q = data[0]
    for name, j in J.items():
        r = ACTUATOR_RANGES[name]
        assert np.all((q[:, j] >= r.lower) & (q[:, j] <= r.upper)), name


@pytest.mark.parametrize("name", GRASP_TYPES)
def test_each_family_spans_20_to_130_mm_and_closes_monotonically(name: str) -> None:
    closure, sizes = nominal_curve(name)
    assert sizes[0] >= 0.130 and sizes[-1] <= 0.020
    assert np.all(np.diff(sizes) < 0)
    q = family(name, closure)
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.005  # smooth: no jumps between neighbours


@pytest.mark.parametrize("name", GRASP_TYPES)
def test_sizes_cover_the_range_evenly(data: Data, name: str) -> None:
    _, sizes = rows(data, name)
    counts, _ = np.histogram(sizes, bins=5, range=(0.02, 0.13))
    assert counts.min() > 0.5 * counts.mean()


def across_row_gap(pos: np.ndarray) -> np.ndarray:
    """How far the middle pad is beyond the index pad from the thumb, across the row (m)."""
    across = pos[:, 1] - pos[:, 0]
    across[:, 2] = 0.0  # palm z runs along the finger row
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    return np.einsum("ni,ni->n", pos[:, 2] - pos[:, 1], across)


def test_tripod_middle_pad_is_level_with_the_index_pad(data: Data) -> None:
    pos, _ = sweep("tripod", np.linspace(0.025, 0.11, 35))
    assert np.all(np.abs(across_row_gap(pos)) < 1e-4)
    q, _ = rows(data, "tripod")  # a person's variation on top: +-0.05 rad on the middle
    gap = q[:, J["middle_flexion"]] - q[:, J["index_flexion"]]
    assert np.all(np.abs(gap) < 0.25)


def test_tripod_thumb_pad_sits_between_index_and_middle_along_the_row() -> None:
    pos, _ = sweep("tripod", np.linspace(0.04, 0.09, 11))
    row = pos[:, :3, 2]  # palm z: thumb, index, middle
    share = (row[:, 0] - row[:, 2]) / (row[:, 1] - row[:, 2])  # 0 at the middle, 1 at the index
    assert np.all((share > 0.4) & (share < 0.75))
    pos_lat, _ = sweep("lateral_tripod", np.linspace(0.04, 0.09, 11))
    assert np.all(pos_lat[:, 0, 2] > pos_lat[:, 1, 2])  # the lateral thumb: beyond the index


TRIPODS = ("tripod", "lateral_tripod")


@pytest.mark.parametrize("name", TRIPODS)
def test_tripod_ring_and_little_stay_less_flexed_than_the_middle(data: Data, name: str) -> None:
    q, _ = rows(data, name)
    middle, ring = q[:, J["middle_flexion"]], q[:, J["ring_little_flexion"]]
    closed = middle > 0.5
    assert closed.sum() > 100 and np.all(ring[closed] < middle[closed])
    assert np.mean(ring[middle > 0.3] - middle[middle > 0.3]) < -0.2


def sweep(name: str, sizes_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pad positions and rotations of the nominal family at the given grasp sizes."""
    closure, sizes = nominal_curve(name)
    c = np.interp(sizes_m, sizes[::-1], closure[::-1])
    return fingertip_frames(full_q(family(name, c)))


@pytest.mark.parametrize("name", TRIPODS)
def test_tripod_ring_and_little_pads_stay_away_from_the_object(name: str) -> None:
    pos, _ = sweep(name, np.linspace(0.02, 0.13, 23))
    centre = (pos[:, 0] + pos[:, 1]) / 2  # the object sits between thumb and index pads
    reach = np.linalg.norm(pos - centre[:, None], axis=-1)
    assert np.all(reach[:, 3:].min(axis=1) > reach[:, 2] + 0.015)


#: Largest angle (degrees) from anti-parallel between the thumb and index pad normals at
#: 40-70 mm. A straight-line closure: 51-60. The tripod trades some facing (52-56) for a
#: thumb between index and middle along the row; the lateral tripod faces better (34-49).
FACING_LIMIT_DEG = {"tripod": 57, "lateral_tripod": 52}


@pytest.mark.parametrize("name", TRIPODS)
def test_tripod_thumb_pad_opposes_the_index_pad_at_mid_sizes(name: str) -> None:
    _, rot = sweep(name, np.linspace(0.04, 0.07, 13))
    cos = np.einsum("ni,ni->n", rot[:, 0, :, 0], -rot[:, 1, :, 0])
    assert np.all(np.degrees(np.arccos(cos)) < FACING_LIMIT_DEG[name])


def test_pinch_keeps_middle_ring_and_little_open(data: Data) -> None:
    q, sizes = rows(data, "pinch")
    assert np.all(q[:, J["middle_flexion"]] < 0.25)
    assert np.all(q[:, J["ring_little_flexion"]] < 0.25)
    small = sizes < 0.05
    assert np.all(q[small, J["index_flexion"]] > 0.4)  # the index does close


def test_lateral_tripod_swings_the_thumb_and_curls_the_middle_deeper(data: Data) -> None:
    q_lat, s_lat = rows(data, "lateral_tripod")
    q_tri, s_tri = rows(data, "tripod")
    small_lat, small_tri = s_lat < 0.05, s_tri < 0.05
    adduction = J["thumb_adduction"]
    assert q_lat[small_lat, adduction].mean() < q_tri[small_tri, adduction].mean() - 0.1
    deeper = q_lat[small_lat, J["middle_flexion"]] - q_lat[small_lat, J["index_flexion"]]
    assert deeper.mean() > 0.2


@pytest.mark.parametrize("name", GRASP_TYPES)
def test_thumb_and_index_pads_face_each_other_when_closing(name: str) -> None:
    closure, sizes = nominal_curve(name)
    pick = (sizes <= 0.05) & (sizes >= 0.02)
    pos, rot = fingertip_frames(full_q(family(name, closure[pick])))
    line = pos[:, 1] - pos[:, 0]
    line /= np.linalg.norm(line, axis=1, keepdims=True)
    assert np.all(np.einsum("ni,ni->n", rot[:, 0, :, 0], line) > 0.5)
    assert np.all(np.einsum("ni,ni->n", rot[:, 1, :, 0], -line) > 0.5)


def test_variation_is_small_and_human_like(data: Data) -> None:
    q, sizes = rows(data, "tripod")
    band = (sizes > 0.06) & (sizes < 0.07)
    spread = q[band].std(axis=0)
    assert np.all(spread[[J["wrist_adduction"], J["thumb_adduction"]]] > 0.01)
    assert np.all(spread < 0.12)


def test_the_seed_reproduces_the_data_and_another_seed_does_not() -> None:
    a, b, c = generate(20, seed=5), generate(20, seed=5), generate(20, seed=6)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="n_per_type"):
        generate(0)
    for min_size in (20.0, float("nan")):  # millimetres by mistake, or nothing
        with pytest.raises(ValueError, match="sizes are metres"):
            generate(5, min_size_m=min_size)
    with pytest.raises(ValueError, match="unknown grasp type"):
        family("power", np.zeros(3))
