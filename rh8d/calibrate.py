"""Measure each joint's tick range on the user's hand and make the calibration RH8D.open loads.

Two routines, the two modes of ``rh8d calibrate``:

* :func:`record_ranges`, as LeRobot's ``record_ranges_of_motion``: torque off, the user
  moves every joint through its whole range by hand, and each joint's lowest and highest
  position reading is kept until the caller says stop (Enter, on the command line).
* :func:`find_ranges`: each joint in turn is driven slowly, under a low current limit,
  toward each end of its travel (its CW and CCW angle limits, registers 6 and 8) until it
  stops: it stalls against the hand's mechanical stop (the goal is not reached, the current
  rises to the limit) or it reaches the travel's end. Then it goes back to where it was.

:func:`calibration_from_ranges` puts the measured ticks into a
:class:`~rh8d.calibration.Calibration` (angles, current limits and each joint's sense from a
base calibration) after :func:`check_range` has refused anything implausible: reversed,
smaller than :data:`MIN_SPAN_TICKS`, or beyond the servo's travel 0-4095. Both routines
restore what they changed when they end, also on an error or Ctrl-C: every joint whose torque
was on holds where it is now (goal := present position), the others have torque off, and
every current limit is as it was.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager, suppress
from dataclasses import dataclass

from rh8d.calibration import MX_SPEED_UNIT_TICKS_S, SPEED_UNIT_MAX, TICK_MAX, Calibration
from rh8d.control_table import ACTUATOR, ACTUATOR_GOAL_BLOCK, plan_block
from rh8d.description import ACTUATORS
from rh8d.errors import CalibrationError, RH8DError, fault_names
from rh8d.hand import RH8D

#: The smallest plausible range of a joint, in ticks (about 18 degrees of the servo's shaft,
#: a twentieth of its travel): a range under it means the joint was not moved through its
#: range, or something blocked it.
MIN_SPAN_TICKS = 200

_TORQUE = (ACTUATOR["torque_enable"],)
_CURRENT_LIMIT = (ACTUATOR["current_limit"],)
_GOAL_SPEED = (ACTUATOR["goal_speed"],)
_ANGLE_LIMITS = plan_block((ACTUATOR["cw_angle_limit"], ACTUATOR["ccw_angle_limit"]))
_POSITION = (ACTUATOR["present_position"],)
#: What the drive watches: position, current and faults (one READ of 36..69).
_WATCH = plan_block((ACTUATOR["present_position"], ACTUATOR["hardware_error"],
                     ACTUATOR["present_current"]))


class RangeError(CalibrationError):
    """A measured range that cannot be right; the message names the joint and what to do."""


class CalibrationAborted(RH8DError):
    """The automatic routine stopped before it had a joint's range (a fault, a timeout)."""


@dataclass(frozen=True)
class JointRange:
    """A joint's measured ends: the ticks at its lower and upper angle, and how each was
    found (``"moved"`` by hand; ``"stalled"`` against a stop or ``"travel end"`` reached)."""

    joint: str
    tick_at_lower: int
    tick_at_upper: int
    lower_end: str = "moved"
    upper_end: str = "moved"

    @property
    def span(self) -> int:
        return abs(self.tick_at_upper - self.tick_at_lower)


@dataclass(frozen=True)
class AutoSettings:
    """How :func:`find_ranges` drives a joint.

    ``speed_ticks_s``: the drive's speed (goal-speed units of 0.114 rev/min, at least one);
    ``current_limit_ma``: the joint's current limit meanwhile (never above its own);
    a joint counts as stopped once its position stays within ``still_ticks`` for
    ``settle_s``; ``timeout_s`` bounds each drive (None: the whole travel at the speed, one
    and a half times, plus 2 s).
    """

    speed_ticks_s: float = 400.0
    current_limit_ma: int = 300
    settle_s: float = 0.3
    still_ticks: int = 2
    timeout_s: float | None = None
    poll_s: float = 0.005

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_ticks_s) and self.speed_ticks_s > 0):
            raise ValueError(f"speed_ticks_s must be a positive number, got {self.speed_ticks_s}")
        if not 1 <= self.current_limit_ma <= 32767:
            raise ValueError(f"current_limit_ma must be 1..32767 mA, got {self.current_limit_ma}")
        if not (self.settle_s > 0 and self.still_ticks >= 0 and self.poll_s >= 0
                and (self.timeout_s is None or self.timeout_s > 0)):
            raise ValueError("settle_s and timeout_s must be > 0, still_ticks and poll_s >= 0")
        if self.speed_ticks_s * self.settle_s < 2 * (self.still_ticks + 1):
            raise ValueError(
                f"at {self.speed_ticks_s:g} ticks/s a moving joint looks still within "
                f"{self.settle_s:g} s: raise the speed or settle_s")

    @property
    def speed_units(self) -> int:
        """The goal-speed register value (1..1023; 0 would mean full speed)."""
        return min(max(round(self.speed_ticks_s / MX_SPEED_UNIT_TICKS_S), 1), SPEED_UNIT_MAX)

    @property
    def drive_timeout_s(self) -> float:
        if self.timeout_s is not None:
            return self.timeout_s
        return 1.5 * (TICK_MAX + 1) / (self.speed_units * MX_SPEED_UNIT_TICKS_S) + 2.0


def check_range(joint: str, tick_at_lower: int, tick_at_upper: int, *, sense: int = 1) -> None:
    """RangeError unless both ticks lie in the servo's travel (0..4095), the upper one lies on
    the ``sense`` side of the lower one (+1: ticks grow toward the upper angle) and they are at
    least :data:`MIN_SPAN_TICKS` apart."""
    for tick in (tick_at_lower, tick_at_upper):
        if not 0 <= tick <= TICK_MAX:
            raise RangeError(
                f"{joint}: tick {tick} lies beyond the servo's travel 0-{TICK_MAX}; check that "
                "the hand on the port is the --side given and calibrate again")
    direction = "above" if sense > 0 else "below"
    if (tick_at_upper - tick_at_lower) * sense < 0:
        raise RangeError(
            f"{joint}: reversed range, its upper end (tick {tick_at_upper}) is not {direction} "
            f"its lower end (tick {tick_at_lower}) as the base calibration has it; give a "
            "--base calibration with this joint's ticks the other way round, or check its servo")
    span = abs(tick_at_upper - tick_at_lower)
    if span < MIN_SPAN_TICKS:
        low, high = sorted((tick_at_lower, tick_at_upper))
        raise RangeError(
            f"{joint}: range {low}..{high} is only {span} ticks (at least {MIN_SPAN_TICKS}); "
            "move the joint through its whole range (with --auto: make sure nothing blocks "
            "it, or raise --current-limit) and calibrate again")


def sense(calibration: Calibration, joint: str) -> int:
    """+1 if ``joint``'s ticks grow toward its upper angle in ``calibration``, else -1."""
    return 1 if calibration.joints[joint].rad_per_tick > 0 else -1


def calibration_from_ranges(base: Calibration, ranges: Iterable[JointRange]) -> Calibration:
    """``base`` with each measured joint's ticks replaced (its angles and current limit kept);
    RangeError for the first implausible range (see :func:`check_range`)."""
    joints = dict(base.joints)
    for r in ranges:
        if r.joint not in joints:
            raise ValueError(f"unknown joint {r.joint!r}; the joints are {list(ACTUATORS)}")
        check_range(r.joint, r.tick_at_lower, r.tick_at_upper, sense=sense(base, r.joint))
        joints[r.joint] = joints[r.joint].model_validate(
            {**joints[r.joint].model_dump(), "tick_at_lower": r.tick_at_lower,
             "tick_at_upper": r.tick_at_upper})
    return Calibration(joints=joints, speed_unit_ticks_s=base.speed_unit_ticks_s)


def _check_joints(joints: Iterable[str]) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(joints))
    unknown = [n for n in names if n not in ACTUATORS]
    if unknown:
        raise ValueError(f"unknown joint name(s) {unknown}; the joints are {list(ACTUATORS)}")
    if not names:
        raise ValueError("no joints to calibrate")
    return names


@contextmanager
def restoring(hand: RH8D) -> Iterator[None]:
    """Torque, goal speeds and current limits of every joint put back as they were when the
    block ends (an error or Ctrl-C too); a joint whose torque was on holds where it is then.

    When the block failed, a failure to restore does not hide its error."""
    bus, ids = hand.bus, list(hand.ids.values())
    torque = bus.sync_read(ids, _TORQUE, alerts=False)
    speed = bus.sync_read(ids, _GOAL_SPEED, alerts=False)
    limits = bus.sync_read(ids, _CURRENT_LIMIT, alerts=False)

    def restore() -> None:
        present = bus.sync_read(ids, _POSITION, alerts=False)
        on = [id for id in ids if torque[id]["torque_enable"]]
        if on:  # a goal write enables torque: the joint holds where it is
            bus.sync_write(ACTUATOR_GOAL_BLOCK, {
                id: {"goal_position": min(present[id]["present_position"], TICK_MAX),
                     "goal_speed": speed[id]["goal_speed"]} for id in on})
        off = [id for id in ids if id not in on]
        if off:
            bus.sync_write(_TORQUE, {id: {"torque_enable": 0} for id in off})
        bus.sync_write(_CURRENT_LIMIT, limits)

    try:
        yield
    except BaseException:
        with suppress(RH8DError, OSError):  # the block's own error says what went wrong
            restore()
        raise
    restore()


def record_ranges(
    hand: RH8D,
    joints: Iterable[str] = ACTUATORS,
    *,
    stop: threading.Event,
    show: Callable[[Mapping[str, tuple[int, int, int]]], None] | None = None,
    poll_s: float = 0.05,
) -> list[JointRange]:
    """Torque off; each joint's lowest and highest position until ``stop`` is set.

    ``show`` gets ``{joint: (lowest, now, highest)}`` after every reading. The ticks are
    assigned to the lower and upper angle by the sense of ``hand.calibration``.
    Torque and current limits are restored at the end (see :func:`restoring`).
    """
    names = _check_joints(joints)
    bus, ids = hand.bus, [hand.ids[n] for n in names]
    seen: dict[str, tuple[int, int, int]] = {}
    with restoring(hand):
        bus.sync_write(_TORQUE, {id: {"torque_enable": 0} for id in ids})
        while True:
            present = bus.sync_read(ids, _POSITION, alerts=False)
            for name, id in zip(names, ids, strict=True):
                tick = present[id]["present_position"]
                low, _, high = seen.get(name, (tick, tick, tick))
                seen[name] = (min(low, tick), tick, max(high, tick))
            if show is not None:
                show(seen)
            if stop.wait(poll_s):
                break
    ranges = []
    for name in names:
        low, _, high = seen[name]
        lower, upper = (low, high) if sense(hand.calibration, name) > 0 else (high, low)
        ranges.append(JointRange(name, lower, upper))
    return ranges


def find_ranges(
    hand: RH8D,
    joints: Iterable[str] = ACTUATORS,
    settings: AutoSettings = AutoSettings(),
    *,
    report: Callable[[str], None] | None = None,
) -> list[JointRange]:
    """Drive each joint to both ends of its travel in turn and back (see the module's
    docstring); ``report`` gets a line per end found.

    CalibrationAborted if a joint faults (an overload: lower the speed or the current limit)
    or does not stop in time. Torque and current limits are restored at the end.
    """
    names = _check_joints(joints)
    bus = hand.bus
    ranges = []
    with restoring(hand):
        own_limits = bus.sync_read([hand.ids[n] for n in names], _CURRENT_LIMIT, alerts=False)
        for name in names:
            id = hand.ids[name]
            limits = bus.read_many(id, _ANGLE_LIMITS, alerts=False)
            cw, ccw = limits["cw_angle_limit"], limits["ccw_angle_limit"]
            if not cw < ccw:
                raise CalibrationAborted(
                    f"{name}: its angle limits (registers 6 and 8) are {cw} and {ccw}, so it "
                    "does not take goal positions; set them to 0 and 4095 and calibrate again")
            start = bus.read(id, _POSITION[0], alerts=False)
            limit = min(settings.current_limit_ma, own_limits[id]["current_limit"])
            bus.write(id, _CURRENT_LIMIT[0], limit, alerts=False)
            ends = {}
            toward_lower = (cw, ccw) if sense(hand.calibration, name) > 0 else (ccw, cw)
            for end, goal in zip(("lower", "upper"), toward_lower, strict=True):
                tick, current, reached = _drive(hand, name, goal, settings, f"its {end} end")
                bus.write_many(id, {ACTUATOR["goal_position"]: tick,  # stop pressing
                                    ACTUATOR["goal_speed"]: settings.speed_units},
                               alerts=False)
                how = "travel end" if reached else "stalled"
                ends[end] = (tick, how)
                if report is not None:
                    report(f"{name}: {end} end at tick {tick} ("
                           + ("reached the travel's end" if reached else
                              f"stalled at {abs(current)} mA of {limit}") + ")")
            _drive(hand, name, start, settings, "where it started")
            ranges.append(JointRange(name, ends["lower"][0], ends["upper"][0],
                                     ends["lower"][1], ends["upper"][1]))
    return ranges


def _drive(hand: RH8D, name: str, goal: int, settings: AutoSettings,
           where: str) -> tuple[int, int, bool]:
    """Goal ``goal`` at the slow speed, then watch until the joint stays still for
    ``settle_s``: its position, current and whether it got there (within ``still_ticks``)."""
    bus, id = hand.bus, hand.ids[name]
    bus.write_many(id, {ACTUATOR["goal_position"]: goal,
                        ACTUATOR["goal_speed"]: settings.speed_units}, alerts=False)
    started = time.monotonic()
    deadline = started + settings.drive_timeout_s
    anchor, since = -1, started
    while True:
        values = bus.read_many(id, _WATCH, alerts=False)
        now = time.monotonic()
        if values["hardware_error"]:
            raise CalibrationAborted(
                f"{name}: {', '.join(fault_names(values['hardware_error']))} while driving "
                f"toward {where} (torque went off); once its cause is gone clear it "
                "(RH8D.clear_errors()) and calibrate again with a lower --speed or "
                "--current-limit")
        tick = values["present_position"]
        if abs(tick - anchor) > settings.still_ticks:
            anchor, since = tick, now
        elif now - since >= settings.settle_s:
            return tick, values["present_current"], abs(goal - tick) <= settings.still_ticks
        if now > deadline:
            raise CalibrationAborted(
                f"{name}: still moving toward {where} after {settings.drive_timeout_s:.0f} s "
                f"(at tick {tick}); calibrate again with a higher --speed")
        time.sleep(settings.poll_s)
