# The virtual servos' mechanics and the fingertip sensors' forces, taken from the MuJoCo world.
"""A :class:`~rh8d.virtual.plant.ServoPlant` backed by a :class:`~rh8d.virtual.world.World`.

The firmware's goal registers become the world's actuator targets, in radians through the
calibration's tick map (:class:`rh8d.calibration.Calibration`, linear by default). Like the
servo's own profile, a target runs toward the goal at the commanded speed, capped at the
no-load speed of :mod:`rh8d.virtual.plant` (the world ramps it step by step); the
actuator's torque is capped at its effort (current limit x torque limit / 1023) over the
stall current. Readings come back from the
world: position and speed in wire units, current = actuator torque / stall torque x
``STALL_CURRENT_MA`` (the motor's current is proportional to its torque), temperature from
the plant module's thermal model.

:class:`PadForceSource` is the virtual FTS3 board's force source: the world's pad contact
forces, in newtons, mapped from the pad frame to the sensor's columns by the fts3 sensor
conventions (by default the same axes, pressing negative); the board adds noise and
writes millinewtons.

:meth:`PhysicsPlant.advance` does not step the physics: the simulation steps the world and
then advances the hand, which advances this plant.
"""

from __future__ import annotations

import math

import numpy as np

from fts3.geometry import DEFAULT_SETTINGS, SensorSettings, sensor_from_pad
from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS
from rh8d.virtual.plant import (
    NO_LOAD_SPEED_TICKS_S,
    ServoCommand,
    ServoReading,
    ThermalModel,
)
from rh8d.virtual.world import STALL_CURRENT_MA, FloatArray, World


class PhysicsPlant:
    """Eight servos whose motion is the world's: commanded in ticks, simulated in radians."""

    def __init__(self, world: World, calibration: Calibration | None = None) -> None:
        self.world = world
        cal = calibration or Calibration.model_validate({})
        joints = [cal.joints[name] for name in ACTUATORS]
        self._rad_per_tick = np.array([j.rad_per_tick for j in joints])
        self._joints = joints
        self._speed_unit_ticks_s = cal.speed_unit_ticks_s
        self._commands: list[ServoCommand | None] = [None] * len(ACTUATORS)
        self._thermal = [ThermalModel() for _ in ACTUATORS]
        self.sync()

    def sync(self) -> None:
        """Take the world's posture as the servos' setpoints (after a world reset)."""
        self._setpoint = self.world.actuator_positions()
        self._readings = self._read(0.0)

    def command(self, index: int, command: ServoCommand) -> None:
        """Actuator ``index``'s goal registers; applied at the next :meth:`advance`."""
        self._commands[index] = command

    def advance(self, dt: float) -> None:
        """Move the targets ``dt`` along their speed profiles, then read the world."""
        position = self.world.actuator_positions()
        effort = np.zeros(len(ACTUATORS))
        for i, cmd in enumerate(self._commands):
            if cmd is None or not cmd.torque_enabled:
                self._setpoint[i] = position[i]
                continue
            effort[i] = min(cmd.effort_cap_ma / STALL_CURRENT_MA, 1.0)
            goal = self._joints[i].to_rad(cmd.goal_ticks)
            top = min(cmd.speed_raw * self._speed_unit_ticks_s or math.inf, NO_LOAD_SPEED_TICKS_S)
            reach = top * abs(self._rad_per_tick[i]) * dt
            self._setpoint[i] += float(np.clip(goal - self._setpoint[i], -reach, reach))
        if not np.array_equal(effort * self.world.stall_torques(),
                              self.world.actuator_force_limits()):
            self.world.set_effort_fractions(effort)  # only on a change: it is not free
        self.world.set_actuator_targets(self._setpoint, ramp_s=dt)
        self._readings = self._read(dt)

    def reading(self, index: int) -> ServoReading:
        """What actuator ``index``'s sensors measured at the last :meth:`advance`."""
        return self._readings[index]

    def _read(self, dt: float) -> list[ServoReading]:
        world = self.world
        current = world.actuator_forces() / world.stall_torques() * STALL_CURRENT_MA
        speed = world.actuator_velocities() / self._rad_per_tick / self._speed_unit_ticks_s
        position = world.actuator_positions()
        return [
            ServoReading(
                position_ticks=joint.to_ticks(float(position[i])),
                speed_raw=round(float(speed[i])),
                current_ma=round(float(current[i])),
                temperature_c=round(thermal.advance(float(current[i]), dt)),
            )
            for i, (joint, thermal) in enumerate(zip(self._joints, self._thermal, strict=True))
        ]


class PadForceSource:
    """``fn(t_s) -> (5, 3)`` N for the virtual FTS3 board: the pad forces in sensor columns."""

    def __init__(self, world: World, settings: SensorSettings = DEFAULT_SETTINGS) -> None:
        self.world = world
        self.settings = settings

    def __call__(self, t_s: float) -> FloatArray:
        """The forces now; ``t_s`` is the board's clock, which the simulation keeps in step."""
        return sensor_from_pad(self.world.pad_forces(), self.settings)
