# Where the arm puts the open hand so that a decoded grasp closes on a catalog object.
"""Grasp placement for the virtual experiments: a top grasp around the object's upper part.

The grasp axis (thumb to index) runs along world x, the palm faces down
(``rh8d.virtual.world.TOP_GRASP``). The hand is placed so that, at the decoder's posture for
the object's width, the thumb pad and the mean of the finger pads sit on either side of
the object's axis, ``BELOW_TOP_M`` under its top. In a tripod the hand is then moved along
the grasp axis until the open thumb's nearest link is ``THUMB_GAP_M`` off the object's
side: the thumb hardly moves as the grasp closes, and a thumb placed on the side scrapes
down it on the approach (its middle link, which has no sensor, pressed the chips can and
tipped it). Along the finger row the thumb-index line runs through the object's axis, so
the object's weight does not twist it about the grasp axis; if the ring finger would then
land on the object, the hand is shifted along the row only as far as its pad must move to
clear it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rh8d.virtual.arm import quat_from_matrix
from rh8d.virtual.world import TABLE_TOP_Z, TOP_GRASP, FloatArray, World
from synergy import PostureDecoder

#: Depth of the pads' centre under the object's top, m.
BELOW_TOP_M = 0.02
#: Least height of the pads' centre over the table (the thumb sits lower than the fingers), m.
MIN_HEIGHT_M = 0.02
#: The pads' opening at the start of a grasp, beyond the object's width, m.
PREGRASP_MARGIN_M = 0.03
#: Clearance of the ring finger beyond a box's side, m (phalanx radius and some).
RING_CLEARANCE_M = 0.005
#: The open tripod thumb's clearance off the object's side, m (the fingers bring the object
#: onto it).
THUMB_GAP_M = 0.001
#: Height of the approach above the grasp pose, m.
APPROACH_M = 0.08


@dataclass(frozen=True)
class GraspPlacement:
    """Flange pose for the grasp and the grasp size to start from (m)."""

    flange_pos: FloatArray
    flange_quat: FloatArray
    pregrasp_size_m: float

    @property
    def approach_pos(self) -> FloatArray:
        above: FloatArray = self.flange_pos + np.array([0.0, 0.0, APPROACH_M])
        return above


def half_extents(world: World) -> FloatArray:
    """Half the object's extents along world x and y as it stands now, m."""
    spec = world.spec
    if spec.shape != "box":
        return np.full(2, spec.size[0])
    rot = np.abs(world.object_pose().rotation[:2, :2])
    return np.asarray(rot @ np.array(spec.size[:2]), dtype=np.float64)


def _ring_clear_shift(shape: str, half_x: float, half_y: float, row: FloatArray,
                      fingers: tuple[int, ...]) -> float:
    """The largest shift along the finger row (from the pads' centre on the object's axis)
    that keeps the ring pad ``RING_CLEARANCE_M`` off the object's side, m."""
    ring = row[3, :2] - row[list(fingers), :2].mean(axis=0)
    if shape == "box":
        return float(-(half_y + RING_CLEARANCE_M) - ring[1])
    reach = half_x + RING_CLEARANCE_M  # a cylinder: the ring pad outside its circle
    if abs(ring[0]) >= reach:
        return math.inf
    return float(-math.sqrt(reach**2 - ring[0] ** 2) - ring[1])


def posture(decoder: PostureDecoder, grasp_type: str, size_m: float) -> FloatArray:
    """The decoder's eight actuator targets (wrist rotation 0) at a grasp size."""
    targets = decoder.decode(grasp_type, size_m).targets
    return np.array([0.0, *(targets[name] for name in decoder.joint_names)])


def place(world: World, decoder: PostureDecoder, grasp_type: str,
          below_top_m: float = BELOW_TOP_M) -> GraspPlacement:
    """The top grasp of ``world``'s object where it stands, ``below_top_m`` under its top."""
    spec = world.spec
    obj = world.object_pose().pos
    xy = obj[:2]
    top = obj[2] + spec.half_height
    z = max(top - below_top_m, TABLE_TOP_Z + MIN_HEIGHT_M)
    half_x, half_y = half_extents(world)
    contact = posture(decoder, grasp_type, 2 * half_x + 0.004)
    fingers = (0, 0, 1, 2) if grasp_type != "pinch" else (0, 1)
    pads, _ = world.pad_frames_at(contact)
    row = pads @ TOP_GRASP.T  # pad positions rotated into the world
    # Along the finger row the object's axis sits on the thumb-index line, so its weight
    # does not twist it about the grasp axis (only torsional friction would resist).
    y_shift = row[list(fingers), 1].mean() - row[:2, 1].mean()
    if grasp_type != "pinch":
        y_shift = min(y_shift, _ring_clear_shift(spec.shape, half_x, half_y, row, fingers))
    centre = np.array([xy[0], xy[1] + y_shift, z])
    flange = world.flange_position_for(contact, centre, TOP_GRASP, fingers=fingers)
    low, high = decoder.size_range
    pregrasp = float(min(max(2 * half_x + PREGRASP_MARGIN_M, low), high))
    quat = quat_from_matrix(TOP_GRASP)
    open_hand = posture(decoder, grasp_type, pregrasp)
    for _ in range(3 if grasp_type != "pinch" else 0):  # the pinch is already clear of it
        flange[0] += world.finger_clearance(open_hand, flange, quat, "thumb") - THUMB_GAP_M
    return GraspPlacement(flange, quat, pregrasp)
