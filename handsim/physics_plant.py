"""The virtual servos' mechanics and the fingertip sensors' forces, taken from the physics world.

A :class:`~rh8d.emulator.plant.ServoPlant` backed by a physics world (``PhysicsWorld``).

The firmware's goal registers become the world's actuator targets, in radians through the
calibration's tick map (:class:`rh8d.calibration.Calibration`, linear by default). Like the
servo's own profile, a target runs toward the goal at the commanded speed, capped at the
no-load speed of :mod:`rh8d.emulator.plant` (the world ramps it step by step); the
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
from handsim.model import STALL_CURRENT_MA
from handsim.physics import PhysicsWorld, WorldError
from handsim.rotations import FloatArray
from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS
from rh8d.emulator.plant import (
    NO_LOAD_SPEED_TICKS_S,
    TICK_MAX,
    ServoCommand,
    ServoReading,
    ThermalModel,
)


class PhysicsPlant:
    """Eight servos whose motion is the world's: commanded in ticks, simulated in radians.

    The clock calls :meth:`advance` for every servo update, so the work is done on arrays of
    all eight: the goal registers become arrays only when a command changes, and the
    readings are converted in one pass.
    """

    def __init__(self, world: PhysicsWorld, calibration: Calibration | None = None) -> None:
        self.world = world
        cal = calibration or Calibration.model_validate({})
        joints = [cal.joints[name] for name in ACTUATORS]
        self._speed_unit_ticks_s = cal.speed_unit_ticks_s
        # Per servo, as floats for the per-servo arithmetic: (lower rad, upper rad, tick at
        # lower, rad per tick), and the size of its rad per tick.
        self._servo_constants = [
            (float(j.lower_rad), float(j.upper_rad), float(j.tick_at_lower), float(j.rad_per_tick))
            for j in joints]
        self._abs_per_tick = [abs(per_tick) for *_, per_tick in self._servo_constants]
        # The hand's stall torques: the same after any world reset.
        self._stall_list: list[float] = world.stall_torques().tolist()
        self._commands: list[ServoCommand | None] = [None] * len(ACTUATORS)
        self._plan_commands()
        self._thermal = [ThermalModel() for _ in ACTUATORS]
        self.sync()

    def sync(self) -> None:
        """Take the world's posture as the servos' setpoints (after a world reset)."""
        position = self.world.actuator_positions()
        self._setpoint: list[float] = position.tolist()
        self._readings = self._read(0.0, position)

    def command(self, index: int, command: ServoCommand) -> None:
        """Actuator ``index``'s goal registers; applied at the next :meth:`advance`."""
        if command != self._commands[index]:
            self._commands[index] = command
            self._planned = False

    def _plan_commands(self) -> None:
        """The commands per servo: torque on, goal (rad), top setpoint speed (rad/s), effort.

        In floats, servo by servo: the operations numpy did on the arrays, in its order, so
        the same numbers.
        """
        enabled, goal_rad, reach_rad_s, effort = [], [], [], []
        unit = self._speed_unit_ticks_s
        for cmd, (lower, _, at_lower, per_tick), abs_per_tick in zip(
                self._commands, self._servo_constants, self._abs_per_tick, strict=True):
            if cmd is None or not cmd.torque_enabled:
                on, ticks, top, fraction = False, 0.0, 0.0, 0.0
            else:
                on, ticks = True, float(cmd.goal_ticks)
                top = min(cmd.speed_raw * unit or math.inf, NO_LOAD_SPEED_TICKS_S)
                fraction = min(cmd.effort_cap_ma / STALL_CURRENT_MA, 1.0)
            enabled.append(on)
            goal_rad.append(lower + (ticks - at_lower) * per_tick)
            reach_rad_s.append(top * abs_per_tick)
            effort.append(fraction)
        self._enabled = enabled
        self._goal_rad: list[float] = goal_rad
        self._reach_rad_s: list[float] = reach_rad_s
        self._effort = effort
        # The torque limits the efforts ask for.
        self._effort_torque = [e * stall for e, stall in zip(effort, self._stall_list, strict=True)]
        self._planned = True

    def advance(self, dt: float) -> None:
        """Move the targets ``dt`` along their speed profiles, then read the world."""
        if not self._planned:
            self._plan_commands()
        world = self.world
        position = world.actuator_positions()  # nothing below moves the joints
        setpoint = self._setpoints(dt, position)
        if self._effort_torque != world.actuator_force_limits().tolist():
            world.set_effort_fractions(np.array(self._effort))  # only on a change: not free
        world.set_actuator_targets(np.array(setpoint), ramp_s=dt)  # a NaN dt: nothing kept
        self._setpoint = setpoint
        self._readings = self._read(dt, position)

    def _setpoints(self, dt: float, position: FloatArray) -> list[float]:
        """Each target ``dt`` further toward its goal at its speed (the joint's position where
        torque is off): setpoint + minimum(maximum(goal - setpoint, -reach), reach).

        For ``dt > 0`` in floats, numpy's operations in its order: ``reach`` is then never
        zero, so maximum and minimum meet no tie of a zero and its negative (where numpy's
        vector loops and a comparison may pick different zeros), and keep a NaN as they do.
        """
        if not dt > 0:  # a standstill (or a bad dt the world refuses): numpy's own
            reach = np.array(self._reach_rad_s) * dt
            last = np.array(self._setpoint)
            moved = last + np.minimum(np.maximum(np.array(self._goal_rad) - last, -reach),
                                      reach)
            out: list[float] = np.where(self._enabled, moved, position).tolist()
            return out
        setpoint = []
        for last_f, goal, top, enabled, at in zip(self._setpoint, self._goal_rad,
                                                  self._reach_rad_s, self._enabled,
                                                  position.tolist(), strict=True):
            if not enabled:
                setpoint.append(at)
                continue
            reach_f = top * dt
            step = goal - last_f
            low = -reach_f
            step = step if step >= low or step != step else low
            step = step if step <= reach_f or step != step else reach_f
            setpoint.append(last_f + step)
        return setpoint

    def reading(self, index: int) -> ServoReading:
        """What actuator ``index``'s sensors measured at the last :meth:`advance`."""
        return self._readings[index]

    def _read(self, dt: float, position: FloatArray) -> list[ServoReading]:
        """All eight readings in wire units; a diverged world is an error, never a value.

        Servo by servo in floats: the same operations numpy did on the arrays, so the same
        numbers, without a numpy call per step of the conversion.
        """
        world = self.world
        positions: list[float] = position.tolist()
        currents = [f / stall * STALL_CURRENT_MA for f, stall
                    in zip(world.actuator_forces().tolist(), self._stall_list, strict=True)]
        unit = self._speed_unit_ticks_s
        speeds = [v / k[3] / unit for v, k
                  in zip(world.actuator_velocities().tolist(), self._servo_constants, strict=True)]
        # A NaN or inf in any of them. Their sum is finite only if each one is: the one sum
        # first, each servo's only when it is not (a finite sum that overflowed).
        if not math.isfinite(sum(positions) + sum(currents) + sum(speeds)) and not all(
                math.isfinite(p + c + v)
                for p, c, v in zip(positions, currents, speeds, strict=True)):
            raise WorldError(f"the physics diverged: positions {position}, speeds "
                             f"{np.array(speeds)}, currents {np.array(currents)} (mA)")
        readings = []
        new = tuple.__new__  # ServoReading's fields without its __new__'s call
        factor, factor_tau = 0.0, math.nan  # ThermalModel.advance's decay, once per tau
        for p, c, v, (lower, upper, at_lower, per_tick), thermal in zip(
                positions, currents, speeds, self._servo_constants, self._thermal, strict=True):
            angle = lower if p < lower else upper if p > upper else p
            ticks = round(at_lower + (angle - lower) / per_tick)
            ticks = 0 if ticks < 0 else TICK_MAX if ticks > TICK_MAX else ticks
            # ThermalModel.advance(c, dt), its operations in its order.
            tau = thermal.tau_s
            if tau != factor_tau:
                factor, factor_tau = -math.expm1(-dt / tau), tau
            steady = thermal.ambient_c + thermal.rise_c_per_a2 * (c / 1000.0) ** 2
            temperature = thermal.temperature_c
            temperature += (steady - temperature) * factor
            thermal.temperature_c = temperature
            readings.append(new(ServoReading, (
                ticks, round(v) if -_INT_SAFE < v < _INT_SAFE else _to_int(v),
                round(c) if -_INT_SAFE < c < _INT_SAFE else _to_int(c),
                round(temperature))))
        return readings


#: Beyond this a value is rounded the way numpy casts it to int64 (see _to_int).
_INT_SAFE = 2.0 ** 62


def _to_int(value: float) -> int:
    """``value`` rounded half to even, as numpy's ``rint(...).astype(int64)`` gives it (which
    wraps a value beyond int64 where Python's ``round`` would not)."""
    if abs(value) < _INT_SAFE:
        return round(value)
    return int(np.rint(np.array([value])).astype(np.int64)[0])


class PadForceSource:
    """``fn(t_s) -> (5, 3)`` N for the virtual FTS3 board: the pad forces in sensor columns."""

    def __init__(self, world: PhysicsWorld, settings: SensorSettings = DEFAULT_SETTINGS) -> None:
        self.world = world
        self.settings = settings

    def __call__(self, t_s: float) -> FloatArray:
        """The forces now; ``t_s`` is the board's clock, which the simulation keeps in step."""
        return sensor_from_pad(self.world.pad_forces(), self.settings)
