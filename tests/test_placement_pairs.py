"""Grasps held between thumb and index: the lateral tripod turned onto the grasp axis, the
lateral tripod on an object its middle would reach into, and a pair's opposed touches."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from experiments import EXPERIMENTS, RunConfig, run_experiment
from experiments.placement import (
    GRASP_ROTATIONS,
    TOP_GRASP,
    GraspPlacement,
    _clear,
    _place,
    place,
    posture,
    turned_to_grasp_axis,
)
from handsim.rotations import matrix_from_quat
from handsim.world import World
from rh8d.description import FINGERS
from tests.placement_helpers import clearance as _clearance
from tests.placement_helpers import decoder as _decoder
from tests.placement_helpers import reach_size


@cache
def _world(name: str) -> World:
    return World(name)


def _thumb_index_line(world: World, rotation: np.ndarray, grasp_type: str,
                      size_m: float) -> np.ndarray:
    """The thumb-index line at a posture, world, seen from above (unit, z dropped)."""
    pads, _ = world.pad_frames_at(posture(_decoder(), grasp_type, size_m))
    line = rotation @ (pads[1] - pads[0])
    return np.asarray(line[:2] / np.linalg.norm(line[:2]))


def _yaw(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@settings(max_examples=20, deadline=None)
@given(st.floats(-np.pi, np.pi), st.sampled_from(["small_box", "marker", "bottle"]))
def test_the_turn_puts_the_thumb_index_line_on_the_grasp_axis_and_keeps_the_palm_down(
        yaw: float, name: str) -> None:
    world = _world(name)
    start = _yaw(yaw) @ TOP_GRASP
    turned = turned_to_grasp_axis(world, _decoder(), "lateral_tripod", start)
    np.testing.assert_allclose(turned.T @ turned, np.eye(3), atol=1e-12)
    assert np.linalg.det(turned) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(turned[:, 1], TOP_GRASP[:, 1], atol=1e-12)  # palm down
    width = 2 * world.spec.size[0] + 0.004
    np.testing.assert_allclose(_thumb_index_line(world, turned, "lateral_tripod", width),
                               [1.0, 0.0], atol=1e-9)


def test_the_lateral_tripods_thumb_index_line_is_far_off_the_fingers_direction() -> None:
    # Why the turn: unturned, the line runs 35-50 degrees off world x from above.
    world = _world("small_box")
    for size in (0.03, 0.04, 0.06):
        line = _thumb_index_line(world, TOP_GRASP, "lateral_tripod", size)
        assert 30.0 < abs(np.degrees(np.arctan2(line[1], line[0]))) < 55.0


def test_a_lateral_tripod_whose_middle_lands_in_the_object_is_held_as_a_pair_from_above(
        ) -> None:
    world, grasp = _world("small_box"), "lateral_tripod"
    # At 35 mm the middle curls about 20 mm into the 90 mm long box with either rotation.
    for rotation in GRASP_ROTATIONS[grasp]:
        placement, open_hand, contact = _place(world, _decoder(), grasp, 0.02, rotation)
        assert not _clear(world, placement, open_hand, contact)
        assert _clearance(world, placement, grasp, 0.035, "middle") < -0.015
    placement = place(world, _decoder(), grasp)
    rotation = matrix_from_quat(placement.flange_quat)
    np.testing.assert_allclose(rotation[:, 1], TOP_GRASP[:, 1], atol=1e-12)  # from above
    width = 2 * world.spec.size[0]
    line = _thumb_index_line(world, rotation, grasp, width + 0.004)
    assert abs(np.degrees(np.arctan2(line[1], line[0]))) < 0.5  # across the box
    for finger in FINGERS:  # the open hand clears it, and the table
        assert _clearance(world, placement, grasp, placement.pregrasp_size_m, finger) >= 0.0
    thumb, index = (reach_size(world, placement, grasp, f, 5e-5) for f in ("thumb", "index"))
    assert abs(thumb - index) < 0.001
    # Where they reach it, the middle is over the pair by the top, at most lightly on it.
    assert _clearance(world, placement, grasp, thumb, "middle") > -0.006
    for finger in ("ring", "little"):
        assert _clearance(world, placement, grasp, width - 0.004, finger) > 0.02


def _touch_normal(world: World, placement: GraspPlacement, grasp_type: str, size_m: float,
                  finger: str) -> np.ndarray:
    """Horizontal gradient of the finger's clearance over the hand's position (unit)."""
    h = 5e-5
    grad = np.array([
        (_clearance(world, placement, grasp_type, size_m, finger, h * e)
         - _clearance(world, placement, grasp_type, size_m, finger, -h * e)) / (2 * h)
        for e in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))])
    return np.asarray(grad / np.linalg.norm(grad))


@pytest.mark.parametrize(("name", "grasp_type"), [
    ("marker", "pinch"), ("marker", "lateral_tripod"), ("tennis_ball", "pinch"),
    ("cotton_ball", "pinch")])
def test_a_pairs_first_touches_lie_on_opposite_sides_of_the_objects_axis(
        name: str, grasp_type: str) -> None:
    # Unopposed, the marker's pinch met it with normals 28 degrees apart: its squeeze pushed
    # it sideways out of the grasp at friction 0.3.
    world = _world(name)
    placement = place(world, _decoder(), grasp_type)
    size = min(reach_size(world, placement, grasp_type, f, 5e-5) for f in ("thumb", "index"))
    thumb, index = (_touch_normal(world, placement, grasp_type, size, f)
                    for f in ("thumb", "index"))
    assert np.degrees(np.arccos(np.clip(thumb @ index, -1.0, 1.0))) > 177.0


@pytest.mark.slow  # physics: 10-20 s simulated each
@pytest.mark.parametrize(("name", "grasp_type", "friction"), [
    ("small_box", "lateral_tripod", 0.5), ("marker", "pinch", 0.3),
    ("marker", "lateral_tripod", 0.3)])
def test_a_pair_is_picked_up_carried_and_set_down(tmp_path: Path, name: str,
                                                  grasp_type: str, friction: float) -> None:
    outcome = run_experiment(EXPERIMENTS["pick_and_place"], RunConfig(
        object=name, grasp_type=grasp_type, friction=friction, plot=False, log=False,
        out_dir=tmp_path))
    assert outcome.success and not outcome.error, outcome
    assert not outcome.crushed
