"""What the placement tests measure: a finger's clearance off the object at a decoded
posture, and the grasp size at which it first reaches it."""

from __future__ import annotations

from functools import cache

import numpy as np

from experiments.placement import GraspPlacement, posture
from handsim.world import World
from synergy import PostureDecoder


@cache
def decoder() -> PostureDecoder:
    return PostureDecoder.load()


def clearance(world: World, placement: GraspPlacement, grasp_type: str, size_m: float,
              finger: str, shift: np.ndarray | None = None) -> float:
    """``finger``'s clearance off the object at the posture for ``size_m``, with the flange
    where ``placement`` puts it (moved by ``shift``), m (negative: inside it)."""
    flange = placement.flange_pos if shift is None else placement.flange_pos + shift
    return world.finger_clearance(posture(decoder(), grasp_type, size_m), flange,
                                  placement.flange_quat, finger)


def reach_size(world: World, placement: GraspPlacement, grasp_type: str, finger: str,
               tolerance_m: float = 1e-4) -> float:
    """The largest grasp size at which ``finger`` reaches the object (bisection)."""
    low, high = decoder().size_range[0], placement.pregrasp_size_m
    assert clearance(world, placement, grasp_type, high, finger) > 0.0
    assert clearance(world, placement, grasp_type, low, finger) < 0.0
    while high - low > tolerance_m:
        mid = (low + high) / 2
        if clearance(world, placement, grasp_type, mid, finger) > 0.0:
            high = mid
        else:
            low = mid
    return low
