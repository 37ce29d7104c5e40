"""The RH8D as eight named joints in radians: one SYNC_READ for the state, one SYNC_WRITE a command.

``RH8D``: the hand over a :class:`~rh8d.bus.Bus`, in joint names and SI units.

IDs: right hand main board 30, actuators 31-38; left hand 40 and 41-48, in the order of
:data:`rh8d.description.ACTUATORS`. Angles go through the :class:`~rh8d.calibration.Calibration`.

Safe state: :meth:`RH8D.close` only closes the port. It writes nothing: goals and torque stay
as they are, so a hand that holds an object keeps squeezing it (a new goal would take the
squeeze away and drop it) and no motion is started. Ask for more explicitly: :meth:`RH8D.hold`
stops every joint where it is (goal := present position), :meth:`RH8D.relax` switches torque
off (the hand goes limp and lets go), :meth:`RH8D.torque` has torque off when a block ends.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import serial

from rh8d.bus import Bus
from rh8d.calibration import Calibration
from rh8d.control_table import (
    ACTUATOR,
    ACTUATOR_GOAL_BLOCK,
    ACTUATOR_STATE_BLOCK,
    MAIN_BOARD,
    plan_block,
)
from rh8d.description import ACTUATORS, MAIN_BOARD_ID, Side
from rh8d.errors import BusTimeoutError

_TORQUE = (ACTUATOR["torque_enable"],)
_ERROR = (ACTUATOR["hardware_error"],)
_CURRENT_LIMIT = (ACTUATOR["current_limit"],)
_PALM = plan_block(
    (MAIN_BOARD["palm_ir_distance"], MAIN_BOARD["capacitive_1"], MAIN_BOARD["capacitive_2"])
)


@dataclass(frozen=True)
class HandState:
    """One reading of all eight actuators, by joint name; ``time_s`` is time.monotonic()."""

    time_s: float
    positions_rad: dict[str, float]
    goals_rad: dict[str, float]
    speeds_rad_s: dict[str, float]
    currents_ma: dict[str, int]
    temperatures_c: dict[str, int]
    moving: dict[str, bool]
    hardware_errors: dict[str, int]


@dataclass(frozen=True)
class PalmSensors:
    """Main-board sensors as raw counts (their physical units are not documented)."""

    ir_distance: int
    capacitive: tuple[int, int]


class RH8D:
    """A Seed Robotics RH8D on a bus. Use :meth:`open`; a context manager closes it."""

    def __init__(
        self, bus: Bus, side: Side = "right", *, calibration: Calibration | None = None
    ) -> None:
        if side not in MAIN_BOARD_ID:
            raise ValueError(f"side must be 'right' or 'left', got {side!r}")
        self.bus = bus
        self.side = side
        self.calibration = calibration if calibration is not None else Calibration()
        self.board_id = MAIN_BOARD_ID[side]
        self.ids: dict[str, int] = {n: self.board_id + 1 + i for i, n in enumerate(ACTUATORS)}
        self._id_list = list(self.ids.values())
        self._closed = False
        #: The last command's (calibration, speed, targets, SYNC_WRITE packet, angles sent).
        self._last_command: tuple[Calibration, float | None, tuple[tuple[str, float], ...],
                                  bytes, dict[str, float]] | None = None

    @classmethod
    def open(
        cls,
        port: str | serial.SerialBase,
        side: Side = "right",
        *,
        calibration: Calibration | str | Path | None = None,
        baudrate: int = 1_000_000,
        retries: int = 3,
    ) -> RH8D:
        """Open the hand on ``port``; ``calibration`` may be a model or a JSON file's path."""
        if isinstance(calibration, str | Path):
            calibration = Calibration.load(calibration)
        return cls(Bus(port, baudrate=baudrate, retries=retries), side, calibration=calibration)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ACTUATORS

    def read_state(self) -> HandState:
        """All actuators with one SYNC_READ of the 40-byte block from address 30.

        Hardware faults are reported in ``hardware_errors`` rather than raised, so the state
        can always be read; a failed read raises a :class:`~rh8d.errors.BusError`.
        """
        raw = self.bus.sync_read(self._id_list, ACTUATOR_STATE_BLOCK, alerts=False)
        state = HandState(time.monotonic(), {}, {}, {}, {}, {}, {}, {})
        joints, unit = self.calibration.joints, self.calibration.speed_unit_ticks_s
        for name, id in self.ids.items():
            r = raw[id]
            # JointCalibration.to_rad and Calibration.units_to_speed, with the numbers at hand
            lower, _, tick_at_lower, rad_per_tick = joints[name].linear
            state.positions_rad[name] = lower + (r["present_position"] - tick_at_lower) \
                * rad_per_tick
            state.goals_rad[name] = lower + (r["goal_position"] - tick_at_lower) * rad_per_tick
            state.speeds_rad_s[name] = r["present_speed"] * unit * rad_per_tick
            state.currents_ma[name] = r["present_current"]
            state.temperatures_c[name] = r["present_temperature"]
            state.moving[name] = bool(r["moving"])
            state.hardware_errors[name] = r["hardware_error"]
        return state

    def command(self, targets: Mapping[str, float], speed: float | None = None) -> dict[str, float]:
        """Move the named joints to ``targets`` (radians) with one SYNC_WRITE of goal and speed.

        Targets are clamped to each joint's limits; ``speed`` (rad/s, None = the servos'
        maximum) applies to every joint. Returns the angle each joint was sent, after clamping
        and rounding to a tick. ValueError for an unknown joint or a non-finite number, in
        which case nothing is sent.
        """
        calibration = self.calibration
        items = tuple(targets.items())
        last = self._last_command
        # A held grasp sends the same targets frame after frame: the same packet and angles
        # (the calibration is immutable; equal targets give equal ticks, and a target or
        # speed that is refused, NaN included, is never kept).
        if last is not None and last[0] is calibration and last[1] == speed \
                and last[2] == items:
            request, sent = last[3], last[4]
        else:
            self._check_names(targets)
            ids = self.ids
            ticks = calibration.goal_ticks(targets)
            if speed is None:
                rows = {ids[n]: {"goal_position": t, "goal_speed": 0} for n, t in ticks.items()}
            else:
                rows = {ids[n]: {"goal_position": t,
                                 "goal_speed": calibration.speed_to_units(n, speed)}
                        for n, t in ticks.items()}
            request = self.bus._sync_write_request(ACTUATOR_GOAL_BLOCK, rows) if rows else b""
            sent = calibration.angles(ticks)
            self._last_command = (calibration, speed, items, request, sent)
        if request:
            self.bus._send_unanswered(request)
        return dict(sent)

    def clear_errors(self, joints: Iterable[str] | None = None) -> None:
        """Zero the hardware-error register of ``joints`` (default: all) with one SYNC_WRITE.

        Torque stays off after a shutdown until the next goal or torque-enable write. This
        clears unconditionally; :class:`rh8d.recovery.RecoveryPolicy` clears only when the
        cause is gone, and rarely. ValueError for an unknown joint (nothing is sent).
        """
        names = list(self.ids) if joints is None else list(joints)
        self._check_names(dict.fromkeys(names))
        self.bus.sync_write(_ERROR, {self.ids[n]: {"hardware_error": 0} for n in names})

    def reboot(self, joint: str, *, timeout_s: float = 1.0) -> None:
        """Restart one actuator and wait until it answers again (at most ``timeout_s``).

        As on ROBOTIS firmware, a reboot clears the hardware error and sets every RAM
        register (24 and above) back to its default: torque off, the goal where the joint
        is, and the current limit at the firmware's default; call :meth:`set_current_limits`
        again if you had set it. EEPROM (return delay, limits) is kept.
        BusTimeoutError if it is not back in time.
        """
        self._check_names({joint: None})
        if not (math.isfinite(timeout_s) and timeout_s >= 0):
            raise ValueError(f"timeout_s must be a finite time >= 0 seconds, got {timeout_s!r}")
        id = self.ids[joint]
        self.bus.reboot(id)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.bus.ping(id)
                return
            except BusTimeoutError:
                if time.monotonic() >= deadline:
                    raise

    def reconnect(self) -> None:
        """Open the port again after the link was lost (:class:`~rh8d.errors.LinkLostError`),
        once the hand is back; raises the port's open errors while it is not."""
        self.bus.reopen()

    def set_torque(self, enabled: bool) -> None:
        """Switch every actuator's torque on or off (one SYNC_WRITE)."""
        self.bus.sync_write(_TORQUE, {id: {"torque_enable": int(enabled)} for id in self._id_list})

    @contextmanager
    def torque(self) -> Iterator[RH8D]:
        """Torque on for the block, off when it ends (also on an exception)."""
        self.set_torque(True)
        try:
            yield self
        finally:
            self.set_torque(False)

    def set_current_limits(self, limits_ma: Mapping[str, int] | None = None) -> None:
        """Write current limits in mA (default: the calibration's) with one SYNC_WRITE."""
        if limits_ma is None:
            limits_ma = {n: j.current_limit_ma for n, j in self.calibration.joints.items()}
        self._check_names(limits_ma)
        self.bus.sync_write(_CURRENT_LIMIT,
                            {self.ids[n]: {"current_limit": int(v)} for n, v in limits_ma.items()})

    def read_palm_sensors(self) -> PalmSensors:
        """Palm IR distance and the two capacitive sensors, with one READ of the main board."""
        values = self.bus.read_many(self.board_id, _PALM)
        return PalmSensors(values["palm_ir_distance"],
                           (values["capacitive_1"], values["capacitive_2"]))

    def hold(self) -> dict[str, float]:
        """Stop every joint where it is now (goal := present position); the angles held.

        A joint pressing on an object is then at its goal and stops pressing.
        """
        state = self.read_state()
        return self.command(state.positions_rad)

    def relax(self) -> None:
        """Switch every actuator's torque off: the hand goes limp and lets go of what it holds."""
        self.set_torque(False)

    def close(self) -> None:
        """Close the bus and leave goals and torque as they are (see the module docstring)."""
        if not self._closed:
            self._closed = True
            self.bus.close()

    def __enter__(self) -> RH8D:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_names(self, names: Mapping[str, object]) -> None:
        unknown = [n for n in names if n not in self.ids]
        if unknown:
            raise ValueError(f"unknown joint name(s) {unknown}; the joints are {list(ACTUATORS)}")
