"""Where the arm puts the open hand on spheres and thin cylinders: depth, thumb, first touch."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from experiments import EXPERIMENTS, RunConfig, run_experiment
from experiments.placement import (
    APPROACH_M,
    SIDE_GRASP,
    SPHERE_BELOW_EQUATOR_M,
    SPHERE_PREGRASP_MARGIN_M,
    SPHERE_THUMB_GAP_M,
    TOP_GRASP,
    GraspPlacement,
    place,
    posture,
)
from handsim.rotations import matrix_from_quat
from handsim.world import World
from rh8d.description import FINGERS
from tests.placement_helpers import clearance as _clearance
from tests.placement_helpers import decoder as _decoder
from tests.placement_helpers import reach_size as _reach_size


def _centroid_height(world: World, placement: GraspPlacement, grasp_type: str,
                     size_m: float, pads: tuple[int, ...]) -> float:
    """World height of the centroid of ``pads`` at the posture for ``size_m``, m."""
    base, _ = world.pad_frames_at(posture(_decoder(), grasp_type, size_m))
    rotation = matrix_from_quat(placement.flange_quat)
    return float((placement.flange_pos + rotation @ base[list(pads)].mean(axis=0))[2])


@pytest.mark.parametrize(("name", "grasp_type", "depth_m"), [
    ("apple", "tripod", 0.0),  # 4 mm lower its index's medial phalanx meets it first
    ("tennis_ball", "tripod", SPHERE_BELOW_EQUATOR_M),
    ("tennis_ball", "pinch", SPHERE_BELOW_EQUATOR_M),
])
def test_a_sphere_is_grasped_under_its_equator_where_the_pads_meet_it_first(
        name: str, grasp_type: str, depth_m: float) -> None:
    world = World(name)
    radius = world.spec.size[0]
    placement = place(world, _decoder(), grasp_type)  # asked for 20 mm under the top
    pads = (0, 0, 1, 2) if grasp_type == "tripod" else (0, 1)
    centre = world.object_pose().pos[2]
    height = _centroid_height(world, placement, grasp_type, 2 * radius + 0.004, pads)
    assert height == pytest.approx(centre - depth_m, abs=1e-9)
    np.testing.assert_allclose(matrix_from_quat(placement.flange_quat), TOP_GRASP, atol=1e-12)
    assert placement.pregrasp_size_m == pytest.approx(2 * radius + SPHERE_PREGRASP_MARGIN_M)
    # A grasp asked for deeper still gets it.
    deeper = place(world, _decoder(), grasp_type, below_top_m=radius + 0.01)
    assert _centroid_height(world, deeper, grasp_type, 2 * radius + 0.004, pads) == \
        pytest.approx(centre - 0.01, abs=1e-9)


@pytest.mark.parametrize("name", ["apple", "tennis_ball"])
def test_a_sphere_tripod_touches_with_every_active_finger_at_about_one_size(name: str) -> None:
    world = World(name)
    radius = world.spec.size[0]
    placement = place(world, _decoder(), "tripod")
    # The thumb has stopped moving at the width's posture and waits just off the sphere:
    # the fingers roll it the last 2 mm; it is clear of it open (it does not push it away
    # while it swings in).
    for size in (2 * radius + 0.004, 2 * radius - 0.01):
        assert _clearance(world, placement, "tripod", size, "thumb") == pytest.approx(
            SPHERE_THUMB_GAP_M, abs=3e-4)
    assert _clearance(world, placement, "tripod", placement.pregrasp_size_m, "thumb") > \
        SPHERE_THUMB_GAP_M
    index, middle = (_reach_size(world, placement, "tripod", f) for f in ("index", "middle"))
    assert abs(index - middle) < 0.002
    # Ring and little never reach it.
    for finger in ("ring", "little"):
        assert _clearance(world, placement, "tripod", 2 * radius - 0.01, finger) > 0.002


@pytest.mark.parametrize(("name", "grasp_type"), [
    ("tennis_ball", "pinch"), ("cotton_ball", "pinch"),
    ("marker", "pinch"), ("marker", "lateral_tripod"),
])
def test_a_pinched_sphere_or_thin_cylinder_meets_thumb_and_index_together(
        name: str, grasp_type: str) -> None:
    world = World(name)
    placement = place(world, _decoder(), grasp_type)
    reach = [_reach_size(world, placement, grasp_type, f) for f in ("thumb", "index")]
    assert abs(reach[0] - reach[1]) < 0.001


def test_a_thin_cylinders_lateral_tripod_is_from_above_as_its_open_middle_would_reach_in(
        ) -> None:
    # From the side (the rotation a lateral tripod prefers) the open middle is in the marker;
    # from above, the palm faces down (the hand turned about the vertical, see
    # test_placement_pairs).
    world = World("marker")
    placement = place(world, _decoder(), "lateral_tripod")
    np.testing.assert_allclose(matrix_from_quat(placement.flange_quat)[:, 1],
                               TOP_GRASP[:, 1], atol=1e-12)
    open_hand = posture(_decoder(), "lateral_tripod", placement.pregrasp_size_m)
    for finger in FINGERS:
        assert world.finger_clearance(open_hand, placement.flange_pos, placement.flange_quat,
                                      finger) >= 0.0


@pytest.mark.parametrize(("name", "grasp_type"), [
    ("apple", "tripod"), ("tennis_ball", "tripod"), ("tennis_ball", "pinch"),
    ("marker", "pinch"), ("marker", "lateral_tripod")])
def test_the_open_hand_clears_the_object_all_the_way_down(name: str, grasp_type: str) -> None:
    world = World(name)
    placement = place(world, _decoder(), grasp_type)
    np.testing.assert_allclose(placement.approach_pos - placement.flange_pos,
                               APPROACH_M * matrix_from_quat(placement.flange_quat)[:, 1],
                               atol=1e-12)
    open_hand = posture(_decoder(), grasp_type, placement.pregrasp_size_m)
    for a in np.linspace(0.0, 1.0, 9):
        flange = placement.approach_pos + a * (placement.flange_pos - placement.approach_pos)
        for finger in FINGERS:
            assert world.finger_clearance(open_hand, flange, placement.flange_quat,
                                          finger) > 0.001


def test_a_tall_cylinder_a_tripod_fits_is_still_grasped_from_the_side() -> None:
    # The chips can's open hand clears it from the side: the open-hand check keeps it there.
    world = World("chips_can")
    placement = place(world, _decoder(), "tripod")
    np.testing.assert_allclose(matrix_from_quat(placement.flange_quat), SIDE_GRASP, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "grasp_type", "friction"), [
    ("apple", "tripod", None), ("tennis_ball", "tripod", 0.4)])
def test_a_sphere_is_picked_up_and_carried(tmp_path: Path, name: str, grasp_type: str,
                                          friction: float | None) -> None:
    outcome = run_experiment(EXPERIMENTS["pick_and_place"], RunConfig(
        object=name, grasp_type=grasp_type, friction=friction, plot=False, log=False,
        out_dir=tmp_path))
    assert outcome.lifted and not outcome.dropped, outcome
    assert outcome.slip_mm is not None and outcome.slip_mm < 5.0
