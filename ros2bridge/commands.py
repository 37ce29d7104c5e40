"""What the bridge accepts from ROS 2: joint commands, checked before anything is sent; grasps.

Kept apart from DDS so the rules are plain functions: a joint command is refused as a whole,
and nothing of it sent, when it is malformed (no names, or arrays whose lengths do not
match), names a joint the hand does not have, carries a number that is not finite, or is
stamped more than ``max_age_s`` away from now (an unstamped command, time 0, is that too).
Its targets are then clamped by :meth:`rh8d.hand.RH8D.command` as for any caller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from controller.law import GraspType


class Refusal(StrEnum):
    """Why a command was not sent (the diagnostics count each)."""

    MALFORMED = "malformed"
    UNKNOWN_JOINT = "unknown_joint"
    NON_FINITE = "non_finite"
    STALE = "stale"
    CONTROLLER_ACTIVE = "controller_active"  # the grasp controller owns the hand
    HAND_UNAVAILABLE = "hand_unavailable"  # the link is lost, or the write failed


@dataclass(frozen=True)
class JointCommand:
    """A checked command: targets in rad by joint, and one speed (rad/s, None: the servos'
    maximum), since the hand's SYNC_WRITE carries one speed for every joint."""

    targets: dict[str, float]
    speed: float | None


def check_joint_command(names: Sequence[str], positions: Sequence[float],
                        velocities: Sequence[float], stamp_s: float, now_s: float,
                        joints: Sequence[str], max_age_s: float) -> JointCommand | Refusal:
    """The command a sensor_msgs/JointState asks for, or why it is refused.

    ``stamp_s`` is its header's stamp and ``now_s`` the wall clock, both seconds since the
    epoch. Velocities may be empty; given, the largest magnitude is the speed (all zero:
    the servos' maximum).
    """
    if not names or len(positions) != len(names) or len(velocities) not in (0, len(names)) \
            or len(set(names)) != len(names):
        return Refusal.MALFORMED
    known = set(joints)
    if any(name not in known for name in names):
        return Refusal.UNKNOWN_JOINT
    if not all(math.isfinite(v) for v in (*positions, *velocities)):
        return Refusal.NON_FINITE
    if not (math.isfinite(stamp_s) and stamp_s > 0 and abs(now_s - stamp_s) <= max_age_s):
        return Refusal.STALE
    speed = max((abs(v) for v in velocities), default=0.0)
    return JointCommand(dict(zip(names, map(float, positions), strict=True)),
                        speed if speed > 0 else None)


class GraspVerb(StrEnum):
    """What a /rh8d/grasp/command string asks of the grasp controller."""

    GRASP = "grasp"  # start it (if stopped) and close with a grasp type
    RELEASE = "release"  # let go in proportion to the squeeze
    OPEN = "open"  # open fully
    STOP = "stop"  # stop the controller; the hand keeps its last posture


@dataclass(frozen=True)
class GraspRequest:
    verb: GraspVerb
    grasp_type: GraspType


def parse_grasp_command(text: str) -> GraspRequest | None:
    """``grasp [tripod|pinch|lateral_tripod]`` (default tripod), ``release``, ``open`` or
    ``stop``, case and surrounding blanks ignored; None for anything else."""
    words = text.strip().lower().split()
    if not words or len(words) > 2:
        return None
    try:
        verb = GraspVerb(words[0])
        kind = GraspType(words[1]) if len(words) == 2 else GraspType.TRIPOD
    except ValueError:
        return None
    if verb is not GraspVerb.GRASP and len(words) == 2:
        return None
    return GraspRequest(verb, kind)
