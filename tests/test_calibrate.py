# `rh8d calibrate` on the in-process virtual hand: both routines, the checks, the safe ending.
"""The servos are the emulator's kinematic ones, given a hard stop inside their travel
(``KinematicPlant.set_obstacle``: they stall against it with the current at its limit) on
one side and the travel's end on the other: what ``--auto`` finds must be those ticks."""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments.command import main
from handsim import VirtualHand
from rh8d import RH8D
from rh8d.calibrate import (
    MIN_SPAN_TICKS,
    AutoSettings,
    CalibrationAborted,
    JointRange,
    RangeError,
    calibration_from_ranges,
    check_range,
    find_ranges,
)
from rh8d.calibration import TICK_MAX, Calibration
from rh8d.description import ACTUATORS
from rh8d.emulator.firmware import ActuatorFirmware
from rh8d.emulator.plant import KinematicPlant
from rh8d.errors import HardwareFault

#: Where each servo starts and its stop: 4 above the start (range 0..stop), 4 below
#: (stop..4095); ranges of 400-600 ticks, so that a sweep at full speed is quick.
START = [300, 3800, 250, 3900, 400, 3700, 200, 3850]
STOP = [700, 3300, 800, 3400, 900, 3200, 650, 3250]
FAST = ["--speed", "6000", "--settle", "0.05"]


def expected_range(i: int) -> tuple[int, int]:
    return (0, STOP[i]) if STOP[i] > START[i] else (STOP[i], TICK_MAX)


def blocked_hand(**options: object) -> VirtualHand:
    plant = KinematicPlant(START)
    for i, stop in enumerate(STOP):
        plant.set_obstacle(i, stop)
    return VirtualHand(paced=False, sensors=False, transport="memory", plant=plant,
                       **options)  # type: ignore[arg-type]


@pytest.fixture
def hand() -> Iterator[VirtualHand]:
    with blocked_hand() as h:
        yield h


def actuator(hand: VirtualHand, i: int) -> ActuatorFirmware:
    device = hand.servo(31 + i)
    assert isinstance(device, ActuatorFirmware)
    return device


def registers(hand: VirtualHand, i: int) -> dict[str, int]:
    regs = actuator(hand, i).registers
    return {"torque": regs.read(24, 1), "limit": regs.read(71, 2), "goal": regs.read(30, 2),
            "present": regs.read(36, 2), "speed": regs.read(32, 2)}


def test_auto_finds_every_stop_and_travel_end_and_writes_a_file_that_loads(
        hand: VirtualHand, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--port", hand.control_port, "--auto", *FAST, "--out",
                 str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)  # one JSON document
    calibration = Calibration.load(out)
    with RH8D.open(hand.control_port, calibration=out) as loaded:
        assert loaded.calibration == calibration
    for i, name in enumerate(ACTUATORS):
        joint = calibration.joints[name]
        low, high = expected_range(i)
        assert abs(joint.tick_at_lower - low) <= 3 and abs(joint.tick_at_upper - high) <= 3
        stalled = "lower_end" if STOP[i] < START[i] else "upper_end"
        assert printed["joints"][name][stalled] == "stalled"
        assert (joint.lower_rad, joint.upper_rad) == (Calibration().joints[name].lower_rad,
                                                      Calibration().joints[name].upper_rad)
    for i in range(len(ACTUATORS)):  # back where it started, torque and limits as before
        assert abs(registers(hand, i)["present"] - START[i]) <= 3
        assert registers(hand, i)["limit"] == 1000 and registers(hand, i)["torque"] == 0


def test_auto_on_the_default_virtual_hand_finds_the_whole_travel(tmp_path: Path) -> None:
    with VirtualHand(paced=False, sensors=False, transport="memory") as plain:
        assert main(["calibrate", "--port", plain.control_port, "--auto", *FAST, "--joints",
                     "thumb_flexion", "--out", str(tmp_path / "cal.json")]) == 0
    joint = Calibration.load(tmp_path / "cal.json").joints["thumb_flexion"]
    assert (joint.tick_at_lower, joint.tick_at_upper) == (0, TICK_MAX)


def test_a_range_too_small_is_refused_in_one_line_and_nothing_is_written(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plant = KinematicPlant([3990] * 8)
    plant.set_obstacle(2, 3950)  # wrist flexion: 3950..4095, 145 ticks
    out = tmp_path / "cal.json"
    with VirtualHand(paced=False, sensors=False, transport="memory", plant=plant) as small:
        code = main(["calibrate", "--port", small.control_port, "--auto", *FAST,
                     "--joints", "wrist_flexion", "--out", str(out)])
    assert code == 1 and not out.exists()
    err = capsys.readouterr().err.splitlines()[-1]
    assert err == ("rh8d calibrate: wrist_flexion: range 3950..4095 is only 145 ticks (at least "
                   "200); move the joint through its whole range (with --auto: make sure nothing "
                   "blocks it, or raise --current-limit) and calibrate again")


def test_ctrl_c_leaves_torque_limits_and_goals_safe(hand: VirtualHand) -> None:
    for i in range(len(ACTUATORS)):  # torque on for half of them, holding where they are
        if i % 2:
            actuator(hand, i).registers.write(24, 1, 1)
    before = [registers(hand, i) for i in range(len(ACTUATORS))]

    def interrupt(line: str) -> None:
        raise KeyboardInterrupt

    with RH8D.open(hand.control_port) as rh8d, pytest.raises(KeyboardInterrupt):
        find_ranges(rh8d, ["index_flexion"], AutoSettings(6000, settle_s=0.05),
                    report=interrupt)
    time.sleep(0.05)  # the clock applies the restored goals
    for i, was in enumerate(before):
        now = registers(hand, i)
        assert now["torque"] == was["torque"] and now["limit"] == was["limit"]
        if now["torque"]:
            assert now["goal"] == now["present"]
    index = registers(hand, 5)  # caught at its stop, and holding there (its torque was on)
    assert index["torque"] == 1 and abs(index["present"] - STOP[5]) <= 3


def test_a_fault_aborts_naming_the_joint_and_the_limits_come_back(hand: VirtualHand) -> None:
    def overload(line: str) -> None:
        hand.raise_alert(34, HardwareFault.OVERLOAD)

    with RH8D.open(hand.control_port) as rh8d, pytest.raises(CalibrationAborted) as caught:
        find_ranges(rh8d, ["thumb_adduction"], AutoSettings(6000, settle_s=0.05),
                    report=overload)
    assert str(caught.value).startswith("thumb_adduction: OVERLOAD while driving toward its "
                                        "upper end (torque went off)")
    assert registers(hand, 3)["limit"] == 1000 and registers(hand, 3)["torque"] == 0


def test_by_hand_torque_goes_off_and_the_positions_seen_are_the_range(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The interactive routine, driven through its stdin: the "user" moves the joints (the
    servos' position registers, with the clock stopped) and then presses Enter."""
    read, write = os.pipe()
    monkeypatch.setattr(sys, "stdin", os.fdopen(read, "r"))
    moves = [(1000 + 10 * i, 3000 - 10 * i) for i in range(len(ACTUATORS))]
    with VirtualHand(paced=False, sensors=False, transport="memory",
                     external_clock=True) as limp:
        servos = [actuator(limp, i).registers for i in range(len(ACTUATORS))]
        for regs, move in zip(servos, moves, strict=True):  # torque on, at one end
            regs.write(24, 1, 1)
            regs.write(36, 2, move[0])

        def user() -> None:
            while any(regs.read(24, 1) for regs in servos):  # wait for the torque to go off
                time.sleep(0.005)
            for regs, move in zip(servos, moves, strict=True):  # to the other end
                regs.write(36, 2, move[1])
            time.sleep(0.25)
            os.write(write, b"\n")

        thread = threading.Thread(target=user)
        thread.start()
        out = tmp_path / "cal.json"
        code = main(["calibrate", "--port", limp.control_port, "--out", str(out)])
        thread.join()
        for regs, move in zip(servos, moves, strict=True):  # torque back on, held where left
            assert regs.read(24, 1) == 1 and regs.read(30, 2) == move[1]
    os.close(write)
    assert code == 0, capsys.readouterr().err
    calibration = Calibration.load(out)
    for name, (low, high) in zip(ACTUATORS, moves, strict=True):
        assert (calibration.joints[name].tick_at_lower,
                calibration.joints[name].tick_at_upper) == (low, high)
    printed = capsys.readouterr()
    assert "press Enter" in printed.err and printed.out.splitlines()[-1] == f"wrote {out}"


@pytest.mark.parametrize(("args", "says"), [
    (["--speed", "0"], "argument --speed: must be > 0"),
    (["--speed", "9000"], "argument --speed: must be <= "),
    (["--current-limit", "-5"], "argument --current-limit: must be between 1 and 32767"),
    (["--joints", "pinky"], "argument --joints: invalid choice: 'pinky'"),
    (["--side", "middle"], "argument --side: invalid choice: 'middle'"),
    (["--settle", "0.2"], "argument --settle: only with --auto"),
    (["--out", "/no/such/dir/cal.json"], "argument --out: no directory /no/such/dir"),
    (["--auto", "--speed", "1", "--settle", "0.1"], "argument --speed or --settle: at 1 "),
])
def test_bad_arguments_are_one_line_and_exit_2(
        args: list[str], says: str, capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = main(["calibrate", "--port", "mem://nowhere", *args])
    except SystemExit as exit:  # argparse's own refusals
        code = exit.code  # type: ignore[assignment]
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and says in err, err


def test_a_missing_port_is_one_line_and_exit_1(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", "--port", "/dev/no-such-port", "--out",
                 str(tmp_path / "c.json")]) == 1
    assert len(capsys.readouterr().err.splitlines()) == 1


ticks = st.integers(-600, TICK_MAX + 600)


@given(ticks, ticks, st.sampled_from([1, -1]))
def test_check_range_refuses_exactly_the_implausible_ranges(lower: int, upper: int,
                                                             sense: int) -> None:
    beyond = not (0 <= lower <= TICK_MAX and 0 <= upper <= TICK_MAX)
    reversed_ = (upper - lower) * sense < 0
    small = abs(upper - lower) < MIN_SPAN_TICKS
    if beyond or reversed_ or small:
        with pytest.raises(RangeError) as caught:
            check_range("ring_little_flexion", lower, upper, sense=sense)
        message = str(caught.value)
        assert message.startswith("ring_little_flexion: ") and "\n" not in message
        what = "beyond the servo's travel" if beyond else "reversed" if reversed_ else "only"
        assert what in message
    else:
        check_range("ring_little_flexion", lower, upper, sense=sense)


@given(st.integers(0, TICK_MAX), st.integers(MIN_SPAN_TICKS, TICK_MAX))
def test_a_plausible_range_maps_its_ends_onto_the_joint_limits(start: int, span: int) -> None:
    low, high = start, min(start + span, TICK_MAX)
    base = Calibration()
    if high - low < MIN_SPAN_TICKS:
        with pytest.raises(RangeError):
            calibration_from_ranges(base, [JointRange("index_flexion", low, high)])
        return
    joint = calibration_from_ranges(base, [JointRange("index_flexion", low, high)]).joints[
        "index_flexion"]
    assert joint.to_rad(low) == joint.lower_rad
    assert joint.to_rad(high) == pytest.approx(joint.upper_rad, abs=1e-12)
    assert joint.to_ticks(joint.lower_rad) == low and joint.to_ticks(joint.upper_rad) == high
    assert joint.current_limit_ma == base.joints["index_flexion"].current_limit_ma
    with pytest.raises(RangeError, match="reversed"):  # the other sense: refused
        calibration_from_ranges(base, [JointRange("index_flexion", high, low)])


def test_by_hand_on_a_terminal_redraws_a_table_of_every_joint(tmp_path: Path) -> None:
    """stderr a terminal (a pty): the table of lowest, present and highest ticks is redrawn
    in place; stdin closed at once ends the recording."""
    from rh8d.cli import _record_by_hand

    leader, follower = os.openpty()
    read, write = os.pipe()
    os.close(write)  # the end of stdin: as Enter
    with VirtualHand(paced=False, sensors=False, transport="memory",
                     external_clock=True) as limp, RH8D.open(limp.control_port) as rh8d, \
            os.fdopen(read) as stdin, os.fdopen(follower, "w") as terminal:
        ranges = _record_by_hand(rh8d, ("index_flexion", "wrist_rotation"), stdin, terminal)
    shown = os.read(leader, 65536).decode()
    os.close(leader)
    assert [r.joint for r in ranges] == ["index_flexion", "wrist_rotation"]
    assert "press Enter" in shown
    rows = [line for line in shown.split("\x1b[2K") if line.startswith(("index", "wrist"))]
    assert rows[0].startswith("index_flexion        min    0  now    0  max    0  range    0")
    assert rows[1].startswith("wrist_rotation       min 2048  now 2048  max 2048")


def test_a_save_that_fails_leaves_no_partial_file(tmp_path: Path) -> None:
    (tmp_path / "cal.json").mkdir()  # a directory in the file's place: the rename fails
    (tmp_path / "cal.json" / "keep").write_text("")
    with pytest.raises(OSError):
        Calibration().save(tmp_path / "cal.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.json"]
    Calibration().save(tmp_path / "other.json")
    assert Calibration.load(tmp_path / "other.json") == Calibration()
