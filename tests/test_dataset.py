# The .npz grasp-set format: exact round trips, content hash, a clear error for every broken rule.
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rh8d.description import POSTURE_ACTUATORS
from synergy.dataset import DatasetError, GraspSet
from synergy.grasps import GRASP_TYPES, generate

Q, TYPES, SIZES = generate(40, seed=1)


def good() -> GraspSet:
    return GraspSet(Q, TYPES, SIZES, source="test")


def fields() -> dict[str, Any]:
    return {
        "schema": np.str_("rh8d-grasps"), "version": np.int64(1), "side": np.str_("right"),
        "joint_names": np.array(POSTURE_ACTUATORS), "grasp_types": np.array(GRASP_TYPES),
        "postures": Q.copy(), "grasp_type": TYPES.copy(), "size_m": SIZES.copy(),
        "source": np.str_("test"),
    }


def write(path: Path, **changes: Any) -> Path:
    arrays = fields()
    for key, value in changes.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    np.savez(path, **arrays)
    return path


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(0, len(Q) - 1), min_size=1, max_size=30), st.sampled_from(["a", "é"]))
def test_save_then_load_round_trips_exactly(tmp_path_factory: pytest.TempPathFactory,
                                            rows: list[int], source: str) -> None:
    data = GraspSet(Q[rows], TYPES[rows], SIZES[rows], source=source)
    path = tmp_path_factory.mktemp("grasps") / "g.npz"
    data.save(path)
    back = GraspSet.load(path)
    np.testing.assert_array_equal(back.postures, data.postures)
    np.testing.assert_array_equal(back.grasp_type, data.grasp_type)
    np.testing.assert_array_equal(back.size_m, data.size_m)
    assert (back.grasp_types, back.side, back.source) == (GRASP_TYPES, "right", source)
    assert back.sha256() == data.sha256()


def test_the_hash_follows_the_content() -> None:
    changed = Q.copy()
    changed[0, 0] += 1e-9
    assert good().sha256() == GraspSet(Q.copy(), TYPES.copy(), SIZES.copy()).sha256()
    assert GraspSet(changed, TYPES, SIZES).sha256() != good().sha256()


def test_a_subset_of_grasp_types_is_a_valid_set(tmp_path: Path) -> None:
    pinch = TYPES == 1
    data = GraspSet(Q[pinch], np.zeros(pinch.sum(), np.int64), SIZES[pinch], ("pinch",))
    data.save(tmp_path / "p.npz")
    assert GraspSet.load(tmp_path / "p.npz").grasp_types == ("pinch",)


degrees = np.degrees(Q)
millimetres = SIZES * 1000
nan_posture = Q.copy()
nan_posture[3, 2] = np.nan
bad_type = TYPES.copy()
bad_type[7] = 3


@pytest.mark.parametrize(("changes", "message"), [
    ({"postures": None}, "missing arrays"),
    ({"schema": np.str_("other")}, "schema"),
    ({"version": np.int64(2)}, "version 2 is not supported"),
    ({"version": np.array([1, 1])}, "not one integer"),
    ({"version": np.str_("one")}, "not one integer"),
    ({"joint_names": np.str_("thumb_adduction")}, "joint_names"),
    ({"joint_names": np.array(POSTURE_ACTUATORS[::-1])}, "joint_names"),
    ({"grasp_types": np.array(["tripod", "pinch", "power"])}, "grasp_types"),
    ({"grasp_types": np.array(["pinch", "pinch", "tripod"])}, "distinct"),
    ({"side": np.str_("middle")}, "side"),
    ({"postures": degrees}, "rad"),
    ({"postures": Q[:, :6]}, r"shape \(N>0, 7\)"),
    ({"postures": nan_posture}, r"non-finite values in rows \[3\]"),
    ({"postures": Q.astype(np.int64)}, "floating point"),
    ({"grasp_type": bad_type}, r"rows \[7\]"),
    ({"grasp_type": TYPES.astype(np.float64)}, "integer"),
    ({"grasp_type": TYPES[:-1]}, "one per posture"),
    ({"size_m": millimetres}, "sizes are metres"),
    ({"size_m": SIZES + 0.001}, "forward-kinematics"),
])
def test_every_broken_rule_is_named(tmp_path: Path, changes: dict[str, Any], message: str) -> None:
    path = write(tmp_path / "bad.npz", **changes)
    with pytest.raises(DatasetError, match=message) as info:
        GraspSet.load(path)
    assert str(path) in str(info.value)


def test_a_file_that_is_not_an_npz_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "bad.npz"
    path.write_bytes(b"timestamp,thumb\n1,2\n")
    with pytest.raises(DatasetError, match=r"not a readable \.npz"):
        GraspSet.load(path)
    with pytest.raises(FileNotFoundError):
        GraspSet.load(tmp_path / "missing.npz")


def test_building_a_set_in_memory_validates_too() -> None:
    with pytest.raises(DatasetError, match="size_m"):
        GraspSet(Q, TYPES, SIZES * 2)
