"""``PhysicsWorld``: what the simulation, arm, person and experiments need of a physics engine.

The RH8D on an arm flange over a table and a box with one catalog object, stepped by the
caller. :class:`handsim.world.World` (MuJoCo) is one implementation; the simulation,
the servo plant and the experiments type against this protocol, so another engine can
stand in. All quantities are SI: actuator coordinates in radians (a flexion actuator's
coordinate is its proximal joint's angle), torques in N m, forces in N, time in seconds,
quaternions (w, x, y, z), world z up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from handsim.objects import ObjectSpec
from handsim.rotations import FloatArray, Vec, matrix_from_quat
from rh8d import description as desc


class WorldError(ValueError):
    """A bad argument to the world (shape, non-finite value, unknown name), or diverged physics."""


@dataclass(frozen=True)
class Pose:
    """A rigid pose in the world: position (3,) m and quaternion (w, x, y, z)."""

    pos: FloatArray
    quat: FloatArray

    @property
    def rotation(self) -> FloatArray:
        """The 3x3 world-from-body rotation."""
        return matrix_from_quat(self.quat)


class PhysicsWorld(Protocol):
    """The hand, its arm flange, one object, the supports and a person, in simulated time."""

    side: desc.Side
    #: The object in the world now (its catalog entry with any mass or friction override).
    spec: ObjectSpec

    # -- time and resetting ---------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated seconds since the last reset."""
        ...
    @property
    def timestep_s(self) -> float:
        """The length of one :meth:`step`, seconds."""
        ...
    def reset(self, obj: str | ObjectSpec | None = None, *, position: Vec | None = None,
              yaw: float = 0.0, mass_kg: float | None = None, friction: float | None = None,
              flange_pos: Vec = ..., flange_quat: Vec = ..., q8: Vec | None = None) -> None:
        """Start over: the object upright on the table (or at ``position``), the hand at the
        flange pose holding posture ``q8``; a bad argument changes nothing."""
        ...
    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of :attr:`timestep_s`."""
        ...

    # -- the actuators ----------------------------------------------------------------------
    def set_actuator_targets(self, q8: Vec, ramp_s: float = 0.0) -> None:
        """Position targets of the eight actuators (clipped), ramped over ``ramp_s``."""
        ...
    def actuator_targets(self) -> FloatArray:
        """The eight position targets the actuators track now, radians."""
        ...
    def actuator_positions(self) -> FloatArray:
        """The eight actuator coordinates, radians."""
        ...
    def actuator_velocities(self) -> FloatArray:
        """Their speeds, rad/s."""
        ...
    def actuator_forces(self) -> FloatArray:
        """The torque each actuator applies now, N m."""
        ...
    def actuator_force_limits(self) -> FloatArray:
        """Each actuator's present torque limit, N m."""
        ...
    def stall_torques(self) -> FloatArray:
        """Each actuator's full stall torque, N m."""
        ...
    def set_effort_fractions(self, fractions: Vec) -> None:
        """Limit each actuator to a fraction 0..1 of its stall torque (0 = limp)."""
        ...
    def actuator_ranges(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of the actuator coordinates, radians."""
        ...
    def stall_pad_force(self, finger: str = "index", closure: float = 0.5) -> float:
        """Pad-normal force (N) a finger presses at full stall at a closure fraction."""
        ...

    # -- the arm flange and the hand's geometry ---------------------------------------------
    def set_flange_pose(self, pos: Vec, quat: Vec, ramp_s: float = 0.0) -> None:
        """Command the arm flange to a world pose (at constant speed over ``ramp_s``)."""
        ...
    def flange_target(self) -> Pose:
        """The commanded flange pose."""
        ...
    def flange_pose(self) -> Pose:
        """Where the hand's base actually is."""
        ...
    def hand_orientation(self) -> FloatArray:
        """World-from-hand-base rotation (3, 3): what the controller's ArmPose reads."""
        ...
    def pad_frames(self) -> tuple[FloatArray, FloatArray]:
        """Pad frames in the world: positions (5, 3) m and rotations (5, 3, 3)."""
        ...
    def pad_frames_at(self, q8: Vec, frame: str = "base") -> tuple[FloatArray, FloatArray]:
        """Pad frames at a posture, relative to the base (or the world); nothing moves."""
        ...
    def flange_position_for(self, q8: Vec, target: Vec, rotation: FloatArray,
                            fingers: Sequence[int] = (0, 1, 2)) -> FloatArray:
        """The flange position that puts the centroid of ``fingers``' pads at ``target``."""
        ...
    def finger_clearance(self, q8: Vec, flange_pos: Vec, flange_quat: Vec, finger: str,
                         to: str = "object") -> float:
        """Least distance, m, from a finger to the object (or ``to="table"``) at a flange
        pose and posture; nothing moves."""
        ...

    # -- the object, the supports, the person and the sensors -------------------------------
    def object_pose(self, name: str | None = None) -> Pose:
        """The object's world pose."""
        ...
    def object_in_hand(self) -> FloatArray:
        """The object's position in the hand-base frame, m: it moves only when it slips."""
        ...
    def object_velocity(self) -> FloatArray:
        """The object's linear velocity in the world, m/s."""
        ...
    def object_mass(self) -> float:
        """The object's mass now, kg."""
        ...
    def object_weight_n(self) -> float:
        """The object's weight now, N (its mass under the world's gravity)."""
        ...
    def add_mass(self, name: str, kg: float) -> None:
        """Add ``kg`` to the object at run time (a coin falls into the cup)."""
        ...
    def support_gap(self) -> float:
        """Least distance from the object to the table or the box, m (0 when it rests)."""
        ...
    def object_touches_support(self) -> bool:
        """The object is in contact with the table or the box now."""
        ...
    def support_top(self, name: str) -> FloatArray:
        """The centre of a support's top face (``"table"`` or ``"box"``), world, m."""
        ...
    def person_push(self, force_n: Vec) -> None:
        """A person pushes the object with a constant world force, N."""
        ...
    def person_hold(self, target: Vec, max_force_n: float = 8.0) -> None:
        """A person holds the object near ``target`` with a force capped at ``max_force_n``."""
        ...
    def person_let_go(self) -> None:
        """The person stops touching the object."""
        ...
    def person_force(self) -> FloatArray:
        """The force the person applies now, N (world)."""
        ...
    def pad_forces(self) -> FloatArray:
        """The contact force on each pad (5, 3) N in its pad frame (pressing = -x)."""
        ...
