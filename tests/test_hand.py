# Tests of rh8d.hand.RH8D against the virtual hand on a pty, and of the calibration model.
from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handsim import VirtualHand
from rh8d.calibration import Calibration, JointCalibration
from rh8d.control_table import ACTUATOR
from rh8d.description import ACTUATOR_RANGES, ACTUATORS
from rh8d.errors import (
    BusTimeoutError,
    CalibrationError,
    HardwareAlert,
    HardwareFault,
    LinkLostError,
    PortNotFoundError,
    RH8DError,
)
from rh8d.hand import RH8D

CAL = Calibration()


def register(hand: VirtualHand, id: int, name: str) -> int:
    r = ACTUATOR[name]
    return hand.servo(id).registers.read(r.address, r.size, signed=r.signed)


def settle(rh8d: RH8D) -> None:
    """The emulator answers in order: after this reply, every earlier write is applied."""
    rh8d.bus.ping(rh8d.board_id)


def wait_still(rh8d: RH8D, timeout: float = 3.0) -> None:
    """Until no joint moves and each is at its goal (right after a command, none moves yet)."""
    deadline = time.monotonic() + timeout
    while True:
        state = rh8d.read_state()
        if not any(state.moving.values()) and all(
            abs(state.positions_rad[n] - state.goals_rad[n]) < 0.005 for n in ACTUATORS
        ):
            return
        assert time.monotonic() < deadline, "joints did not settle"
        time.sleep(0.02)


@pytest.fixture
def rh8d(virtual_hand: VirtualHand) -> Iterator[RH8D]:
    hand = RH8D.open(virtual_hand.control_port)
    yield hand
    hand.close()


def test_read_state_is_one_sync_read_matching_the_servos(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    rh8d.command({"index_flexion": 0.785, "wrist_rotation": -0.4})
    wait_still(rh8d)  # the emulator's clock rewrites present registers; still, they hold
    before = virtual_hand.bus_stats.instructions
    state = rh8d.read_state()
    assert virtual_hand.bus_stats.instructions == before + 1
    assert list(state.positions_rad) == list(ACTUATORS)
    for i, name in enumerate(ACTUATORS):
        id, joint = 31 + i, CAL.joints[name]
        position = register(virtual_hand, id, "present_position")
        assert state.positions_rad[name] == joint.to_rad(position)
        assert state.goals_rad[name] == joint.to_rad(register(virtual_hand, id, "goal_position"))
        assert state.currents_ma[name] == register(virtual_hand, id, "present_current")
        assert state.temperatures_c[name] == register(virtual_hand, id, "present_temperature")
        assert state.speeds_rad_s[name] == 0.0 and state.moving[name] is False
    assert state.positions_rad["index_flexion"] == pytest.approx(0.785, abs=0.01)
    assert state.hardware_errors == dict.fromkeys(ACTUATORS, 0)


def test_speeds_are_signed_in_rad_per_second(rh8d: RH8D) -> None:
    rh8d.command({"wrist_rotation": -1.5, "index_flexion": 1.5}, speed=1.0)
    time.sleep(0.2)
    state = rh8d.read_state()
    assert state.speeds_rad_s["wrist_rotation"] == pytest.approx(-1.0, rel=0.05)
    assert state.speeds_rad_s["index_flexion"] == pytest.approx(1.0, rel=0.05)
    assert state.moving["wrist_rotation"] and state.moving["index_flexion"]


def test_command_is_one_sync_write_of_goal_and_speed(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    before = virtual_hand.bus_stats.instructions
    sent = rh8d.command({"index_flexion": 0.785, "wrist_rotation": -0.5}, speed=1.0)
    settle(rh8d)
    assert virtual_hand.bus_stats.instructions == before + 2  # the command and the ping
    assert register(virtual_hand, 36, "goal_position") == round(0.785 / 1.57 * 4095)
    wrist, index = CAL.joints["wrist_rotation"], CAL.joints["index_flexion"]
    assert register(virtual_hand, 31, "goal_position") == wrist.to_ticks(-0.5)
    assert register(virtual_hand, 36, "goal_speed") == CAL.speed_to_units("index_flexion", 1.0)
    assert sent["index_flexion"] == pytest.approx(0.785, abs=index.rad_per_tick)
    untouched = register(virtual_hand, 37, "goal_position")
    rh8d.command({"middle_flexion": 0.3})
    settle(rh8d)
    assert register(virtual_hand, 37, "goal_speed") == 0  # None: full speed
    assert register(virtual_hand, 37, "goal_position") != untouched


def test_a_repeated_command_sends_the_same_packet_again(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    """The same targets again (a held grasp) are written again, byte for byte, and answer
    the same angles; another speed, target or calibration is encoded afresh."""
    targets = {"index_flexion": 0.5, "middle_flexion": 0.25}
    packets: list[bytes] = []
    send = rh8d.bus._send_unanswered
    rh8d.bus._send_unanswered = lambda request: (packets.append(request), send(request))[1]
    writes = virtual_hand.servo(36).goal_writes
    first = rh8d.command(targets)
    first["index_flexion"] = 9.0  # the caller's own copy
    again = rh8d.command(dict(targets))
    slower = rh8d.command(targets, speed=1.0)
    moved = rh8d.command({"index_flexion": 0.5, "middle_flexion": 0.3})
    rh8d.calibration = Calibration(joints={**CAL.joints, "index_flexion": JointCalibration(
        lower_rad=0.0, upper_rad=1.57, tick_at_lower=4095, tick_at_upper=0)})
    flipped = rh8d.command({"index_flexion": 0.5, "middle_flexion": 0.3})
    settle(rh8d)
    assert packets[0] == packets[1] and len(set(packets)) == 4
    assert again == CAL.angles(CAL.goal_ticks(targets)) != first
    assert slower == again and moved["middle_flexion"] != again["middle_flexion"]
    assert flipped["index_flexion"] == pytest.approx(0.5, abs=0.001)
    assert register(virtual_hand, 36, "goal_position") == round(4095 - 0.5 / 1.57 * 4095)
    assert virtual_hand.servo(36).goal_writes == writes + 5


def test_command_clamps_to_limits(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    sent = rh8d.command({"thumb_flexion": 5.0, "thumb_adduction": -3.0})
    settle(rh8d)
    assert sent == {"thumb_flexion": 0.8, "thumb_adduction": -0.6}
    assert register(virtual_hand, 35, "goal_position") == 4095
    assert register(virtual_hand, 34, "goal_position") == 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_targets_are_refused_and_nothing_is_sent(
    rh8d: RH8D, virtual_hand: VirtualHand, bad: float
) -> None:
    before = rh8d.bus.stats.sent
    with pytest.raises(ValueError, match="finite"):
        rh8d.command({"index_flexion": 0.5, "middle_flexion": bad})
    with pytest.raises(ValueError, match="speed"):
        rh8d.command({"index_flexion": 0.5}, speed=bad)
    assert rh8d.bus.stats.sent == before


def test_unknown_joint_names_are_refused(rh8d: RH8D) -> None:
    with pytest.raises(ValueError, match="index_flexion"):
        rh8d.command({"index": 0.5})
    with pytest.raises(ValueError, match="unknown joint"):
        rh8d.set_current_limits({"pinky": 100})
    assert rh8d.bus.stats.sent == 0


def test_joints_reach_their_targets(rh8d: RH8D) -> None:
    targets = {"index_flexion": 1.2, "wrist_flexion": 0.4, "thumb_adduction": 0.2}
    rh8d.command(targets)
    wait_still(rh8d)
    state = rh8d.read_state()
    for name, angle in targets.items():
        assert state.positions_rad[name] == pytest.approx(angle, abs=0.01)
        assert state.goals_rad[name] == pytest.approx(angle, abs=0.001)


def test_hardware_faults_are_reported_and_cleared(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    virtual_hand.raise_alert(36, HardwareFault.OVERLOAD | HardwareFault.OVERHEATING)
    state = rh8d.read_state()
    assert state.hardware_errors["index_flexion"] == 0x24
    with pytest.raises(HardwareAlert) as alert:
        rh8d.bus.read(36, ACTUATOR["goal_position"])
    assert (alert.value.servo_id, alert.value.joint) == (36, "index_flexion")
    assert alert.value.faults == ["OVERHEATING", "OVERLOAD"]
    assert "index_flexion" in str(alert.value) and "OVERLOAD" in str(alert.value)
    rh8d.clear_errors()
    assert rh8d.read_state().hardware_errors == dict.fromkeys(ACTUATORS, 0)
    rh8d.bus.read(36, ACTUATOR["goal_position"])  # no alert any more


def test_clear_errors_of_some_joints_leaves_the_others(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    virtual_hand.raise_alert(33, HardwareFault.OVERLOAD)
    virtual_hand.raise_alert(36, HardwareFault.OVERLOAD)
    rh8d.clear_errors(["index_flexion"])
    errors = rh8d.read_state().hardware_errors
    assert (errors["wrist_flexion"], errors["index_flexion"]) == (HardwareFault.OVERLOAD, 0)
    with pytest.raises(ValueError, match="pinky"):
        rh8d.clear_errors(["pinky"])
    assert rh8d.read_state().hardware_errors["wrist_flexion"] == HardwareFault.OVERLOAD


def test_reboot_clears_the_fault_and_torque_and_resets_ram(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    rh8d.set_current_limits({"index_flexion": 350})
    rh8d.command({"index_flexion": 1.0, "thumb_flexion": 0.5})
    settle(rh8d)
    virtual_hand.raise_alert(36, HardwareFault.OVERLOAD)
    rh8d.reboot("index_flexion")
    assert register(virtual_hand, 36, "hardware_error") == 0
    assert register(virtual_hand, 36, "torque_enable") == 0
    assert register(virtual_hand, 36, "current_limit") == 1000  # the firmware's default again
    rh8d.bus.read(36, ACTUATOR["goal_position"])  # no alert any more
    assert register(virtual_hand, 35, "torque_enable") == 1  # its neighbours untouched
    with pytest.raises(ValueError, match="unknown joint"):
        rh8d.reboot("pinky")


def test_reboot_returns_once_the_restarted_servo_answers(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    virtual_hand.servo(36).boot_s = 0.3  # deaf for 0.3 s after its reply to REBOOT
    start = time.monotonic()
    rh8d.reboot("index_flexion", timeout_s=2.0)
    assert time.monotonic() - start >= 0.3
    rh8d.bus.ping(36)


def test_reboot_says_when_the_servo_never_comes_back(
    rh8d: RH8D, virtual_hand: VirtualHand
) -> None:
    virtual_hand.servo(36).boot_s = 5.0
    start = time.monotonic()
    with pytest.raises(BusTimeoutError):
        rh8d.reboot("index_flexion")  # waits 1 s by default
    assert 1.0 <= time.monotonic() - start < 4.0


@pytest.mark.parametrize("timeout_s", [-0.1, math.nan, math.inf])
def test_reboot_refuses_a_wait_that_is_no_time_and_sends_nothing(
    rh8d: RH8D, virtual_hand: VirtualHand, timeout_s: float
) -> None:
    before = virtual_hand.bus_stats.instructions
    with pytest.raises(ValueError, match="timeout_s"):
        rh8d.reboot("index_flexion", timeout_s=timeout_s)
    assert virtual_hand.bus_stats.instructions == before


def test_reboot_with_no_wait_returns_once_the_servo_answers_at_once(rh8d: RH8D) -> None:
    rh8d.reboot("index_flexion", timeout_s=0.0)  # the emulated servo is back at once


def test_open_defaults_to_1_mbps_and_3_retries(virtual_hand: VirtualHand) -> None:
    with RH8D.open(virtual_hand.control_port) as hand:
        assert (hand.bus.baudrate, hand.bus.retries) == (1_000_000, 3)


def test_readings_are_frozen(rh8d: RH8D) -> None:
    state = rh8d.read_state()
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.time_s = 0.0  # type: ignore[misc]
    palm = rh8d.read_palm_sensors()
    with pytest.raises(dataclasses.FrozenInstanceError):
        palm.ir_distance = 0  # type: ignore[misc]


def test_reconnect_reopens_the_port_once_the_hand_is_back(tmp_path: Path) -> None:
    name = str(tmp_path / "rh8d-control")  # a stable name, as /dev/serial/by-id/... is
    with VirtualHand(paced=False, sensors=False, stable_path=name) as virtual, \
            RH8D.open(name) as hand:
        virtual.unplug()
        with pytest.raises(LinkLostError):
            hand.read_state()
        with pytest.raises(PortNotFoundError):  # still unplugged: the open error, typed
            hand.reconnect()
        virtual.replug()
        hand.reconnect()
        assert set(hand.read_state().positions_rad) == set(ACTUATORS)


def test_torque_context_switches_torque_on_then_off(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    with pytest.raises(RuntimeError), rh8d.torque():
        settle(rh8d)
        assert all(register(virtual_hand, id, "torque_enable") == 1 for id in range(31, 39))
        raise RuntimeError("the block failed")
    settle(rh8d)
    assert all(register(virtual_hand, id, "torque_enable") == 0 for id in range(31, 39))


def test_current_limits(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    rh8d.set_current_limits({"index_flexion": 350, "wrist_rotation": 1200})
    settle(rh8d)
    assert register(virtual_hand, 36, "current_limit") == 350
    assert register(virtual_hand, 31, "current_limit") == 1200
    rh8d.set_current_limits()
    settle(rh8d)
    default = CAL.joints["index_flexion"].current_limit_ma
    assert register(virtual_hand, 36, "current_limit") == default


def test_palm_sensors(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    board = virtual_hand.servo(30).registers
    board.write(94, 2, 812)
    board.write(98, 2, 17)
    board.write(100, 2, 40000)
    palm = rh8d.read_palm_sensors()
    assert (palm.ir_distance, palm.capacitive) == (812, (17, 40000))


def test_close_leaves_goals_and_torque_as_they_are(virtual_hand: VirtualHand) -> None:
    """The documented safe state: close() writes nothing, so a held object stays squeezed."""
    hand = RH8D.open(virtual_hand.control_port)
    sent = hand.command({"index_flexion": 1.57, "wrist_rotation": 1.5}, speed=0.5)
    settle(hand)
    def snapshot(name: str) -> dict[int, int]:
        return {id: register(virtual_hand, id, name) for id in range(31, 39)}

    goals, torque = snapshot("goal_position"), snapshot("torque_enable")
    instructions = virtual_hand.bus_stats.instructions
    hand.close()
    hand.close()  # idempotent
    time.sleep(0.3)  # still moving toward the goals it had
    assert virtual_hand.bus_stats.instructions == instructions
    assert snapshot("goal_position") == goals and snapshot("torque_enable") == torque
    assert CAL.joints["index_flexion"].to_ticks(sent["index_flexion"]) == goals[36]
    assert torque[31] == torque[36] == 1  # a goal write switched them on; close left them on
    with pytest.raises(RH8DError):  # typed, whatever the closed port says
        hand.read_state()


def test_hold_stops_every_joint_where_it_is(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    rh8d.command({"index_flexion": 1.57, "wrist_rotation": 1.5}, speed=0.5)
    time.sleep(0.3)
    held = rh8d.hold()
    time.sleep(0.3)
    for i, name in enumerate(ACTUATORS):
        goal = register(virtual_hand, 31 + i, "goal_position")
        assert goal == CAL.joints[name].to_ticks(held[name])
        assert abs(register(virtual_hand, 31 + i, "present_position") - goal) <= 2
    assert 0 < held["index_flexion"] < 1.2  # stopped on the way, not at its target
    assert all(register(virtual_hand, id, "torque_enable") == 1 for id in range(31, 39))


def test_relax_switches_torque_off(rh8d: RH8D, virtual_hand: VirtualHand) -> None:
    rh8d.command({"index_flexion": 0.5})
    settle(rh8d)
    assert register(virtual_hand, 36, "torque_enable") == 1
    rh8d.relax()
    settle(rh8d)
    assert all(register(virtual_hand, id, "torque_enable") == 0 for id in range(31, 39))


def test_left_hand_uses_ids_40_to_48() -> None:
    with VirtualHand("left", paced=False, sensors=False) as virtual, \
            RH8D.open(virtual.control_port, "left") as hand:
        assert hand.ids["wrist_rotation"] == 41 and hand.board_id == 40
        hand.command({"ring_little_flexion": 0.5})
        settle(hand)
        assert register(virtual, 48, "goal_position") == round(0.5 / 1.57 * 4095)


def test_side_is_checked() -> None:
    with pytest.raises(ValueError, match="side"):
        RH8D.open("loop://", "up")  # type: ignore[arg-type]


# Calibration.


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(ACTUATORS), st.floats(-10, 10))
def test_ticks_and_radians_round_trip_within_half_a_tick(name: str, angle: float) -> None:
    joint = CAL.joints[name]
    ticks = joint.to_ticks(angle)
    assert 0 <= ticks <= 4095
    clamped = joint.clamp(angle)
    assert ACTUATOR_RANGES[name].lower <= clamped <= ACTUATOR_RANGES[name].upper
    assert abs(joint.to_rad(ticks) - clamped) <= abs(joint.rad_per_tick) / 2 + 1e-12


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 4095), st.integers(0, 4095), st.integers(0, 4095))
def test_an_inverted_map_is_monotonic_and_exact_at_its_ends(lo: int, hi: int, t: int) -> None:
    if lo == hi:
        return
    joint = JointCalibration(lower_rad=-0.5, upper_rad=1.0, tick_at_lower=lo, tick_at_upper=hi)
    assert joint.to_rad(lo) == pytest.approx(-0.5) and joint.to_rad(hi) == pytest.approx(1.0)
    assert joint.to_ticks(-0.5) == lo and joint.to_ticks(1.0) == hi
    assert joint.to_ticks(joint.to_rad(t)) == t or not (min(lo, hi) <= t <= max(lo, hi))


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(ACTUATORS), st.floats(1e-3, 1e3))
def test_speed_units_are_positive_and_bounded(name: str, speed: float) -> None:
    units = CAL.speed_to_units(name, speed)
    assert 1 <= units <= 1023
    if 1 < units < 1023:
        half_unit = abs(CAL.units_to_speed(name, 1)) / 2
        assert abs(CAL.units_to_speed(name, units) - speed) <= half_unit * (1 + 1e-9)


def test_calibration_file_round_trip(tmp_path: Path, virtual_hand: VirtualHand) -> None:
    joints = dict(CAL.joints)
    joints["index_flexion"] = JointCalibration(lower_rad=0.0, upper_rad=1.0, tick_at_lower=4095,
                                               tick_at_upper=0, current_limit_ma=400)
    path = tmp_path / "cal.json"
    Calibration(joints=joints).save(path)
    assert Calibration.load(path).joints["index_flexion"].current_limit_ma == 400
    with RH8D.open(virtual_hand.control_port, calibration=path) as hand:
        hand.command({"index_flexion": 0.25})
        settle(hand)
        assert register(virtual_hand, 36, "goal_position") == round(0.75 * 4095)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "not valid JSON"),
        (json.dumps({"joints": {"index_flexion": {"lower_rad": 0, "upper_rad": 1}}}), "missing"),
        (json.dumps({"joints": {**{n: {"lower_rad": 0, "upper_rad": 1} for n in ACTUATORS},
                                "index_flexion": {"lower_rad": 1, "upper_rad": 0}}}), "below"),
        (json.dumps({"speed_unit_ticks_s": -1}), "speed_unit_ticks_s"),
        (json.dumps({"joints": {n: {"lower_rad": 0, "upper_rad": 1, "tick_at_upper": 5000}
                                for n in ACTUATORS}}), "tick_at_upper"),
    ],
)
def test_bad_calibration_files_say_what_is_wrong(
    tmp_path: Path, content: str, message: str
) -> None:
    path = tmp_path / "cal.json"
    path.write_text(content)
    with pytest.raises(CalibrationError, match=message):
        Calibration.load(path)


def test_missing_calibration_file() -> None:
    with pytest.raises(CalibrationError, match="cannot read"):
        Calibration.load("/nonexistent/cal.json")


@st.composite
def calibrations(draw: st.DrawFn) -> Calibration:
    """Any valid map per joint: either direction, any tick span, ranges round or not."""
    joints = {}
    for name in ACTUATORS:
        lower = draw(st.floats(-3.0, 2.9))
        upper = draw(st.floats(lower + 1e-3, 3.0))
        lo, hi = draw(st.lists(st.integers(0, 4095), min_size=2, max_size=2, unique=True))
        joints[name] = JointCalibration(lower_rad=lower, upper_rad=upper, tick_at_lower=lo,
                                        tick_at_upper=hi)
    return Calibration(joints=joints)


def _reference_ticks(joint: JointCalibration, angle: float) -> int:
    """The map as its docstring says, with min and max."""
    clamped = min(max(angle, joint.lower_rad), joint.upper_rad)
    ticks = joint.tick_at_lower + (clamped - joint.lower_rad) / joint.rad_per_tick
    return min(max(round(ticks), 0), 4095)


@settings(max_examples=150, deadline=None)
@given(calibrations(),
       st.lists(st.floats(-10, 10) | st.sampled_from([-0.0, 0.0]) | st.integers(-3, 3),
                min_size=8, max_size=8),
       st.lists(st.integers(-100, 5000), min_size=8, max_size=8))
def test_the_calibrations_conversions_of_all_joints_are_each_joints(
    cal: Calibration, angles: list[float], ticks: list[int]
) -> None:
    targets = dict(zip(ACTUATORS, angles, strict=True))
    goal = cal.goal_ticks(targets)
    assert goal == {n: _reference_ticks(cal.joints[n], a) for n, a in targets.items()}
    assert goal == {n: cal.joints[n].to_ticks(a) for n, a in targets.items()}
    for n, a in targets.items():
        want = min(max(a, cal.joints[n].lower_rad), cal.joints[n].upper_rad)
        assert repr(cal.joints[n].clamp(a)) == repr(want)  # -0.0 and ints kept as min/max keep
    readings = dict(zip(ACTUATORS, ticks, strict=True))
    angles_back = cal.angles(readings)
    assert angles_back == {n: cal.joints[n].lower_rad + (t - cal.joints[n].tick_at_lower)
                           * cal.joints[n].rad_per_tick for n, t in readings.items()}
    assert angles_back == {n: cal.joints[n].to_rad(t) for n, t in readings.items()}


def test_a_command_refuses_a_target_that_is_no_finite_angle_and_sends_nothing() -> None:
    with pytest.raises(ValueError, match="finite angle"):
        CAL.goal_ticks({"index_flexion": 0.1, "thumb_flexion": math.nan})
    with pytest.raises(KeyError):
        CAL.goal_ticks({"elbow": 0.1})


def test_a_clamped_angle_at_a_limit_is_what_min_and_max_return() -> None:
    """At a limit the angle itself comes back, as min/max return it: -0.0 stays -0.0, an int
    stays an int (the ticks are the same either way)."""
    joint = JointCalibration(lower_rad=0.0, upper_rad=1.0)
    for angle in (-0.0, 0, 1, 1.0, 0.0):
        assert repr(joint.clamp(angle)) == repr(min(max(angle, 0.0), 1.0))
