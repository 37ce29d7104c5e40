# `rh8d doctor` against the virtual hand it checks over a real pty: healthy, and each fault named.
from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from experiments.doctor import (
    SENSOR_STALE_S,
    latency_timer_check,
    round_trip_check,
    sensor_checks,
)
from fts3.emulator import EmptySensor, StalledStream, VirtualFTS3Board
from handsim.hand import VirtualHand
from rh8d.bus import Bus
from rh8d.emulator.servo_bus import Faults
from rh8d.errors import HardwareFault
from seriallink.port import open_port

RH8D = [sys.executable, "-m", "experiments.command"]


def doctor(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*RH8D, "doctor", "--pings", "20", *args], capture_output=True,
                          text=True, timeout=60)


@pytest.fixture
def hand() -> Iterator[VirtualHand]:
    with VirtualHand(paced=False) as running:
        yield running


def test_a_healthy_hand_with_its_sensors_passes(hand: VirtualHand) -> None:
    assert hand.sensor_port is not None
    result = doctor("--port", hand.control_port, "--sensor-port", hand.sensor_port,
                    "--sensor-seconds", "0.5")
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert lines[-1].startswith("healthy")
    assert not any(line.startswith("FAIL") for line in lines)
    for id in range(30, 39):  # every device of the right hand answered, with its model
        assert any(f"(id {id})" in line and "model" in line for line in lines), id
    for finger in ("thumb", "index", "middle", "ring", "little"):
        assert any(f"fingertip      {finger}" in line for line in lines), finger
    assert result.stderr == ""
    assert any(line.startswith("OK      exclusive") for line in lines)
    assert sum("30 C (limit 80 C); 12.0 V (limits 6.0-16.0 V)" in line for line in lines) == 8


def test_a_port_another_client_holds_is_one_failure_naming_it(hand: VirtualHand) -> None:
    with open_port(hand.control_port, baudrate=1_000_000, timeout=0):
        result = doctor("--port", hand.control_port)
    assert result.returncode == 1
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"rh8d doctor: {hand.control_port}: ")
    assert f"already open by pid {os.getpid()}" in line


def test_a_silent_servo_is_named_by_its_joint(hand: VirtualHand) -> None:
    hand.set_faults(Faults(silent_ids=frozenset({33})))
    result = doctor("--port", hand.control_port)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        "rh8d doctor: wrist_flexion (id 33): does not answer (check its cable and power, and "
        "that it has id 33 at 1000000 bps)"]
    assert "NOT healthy: 1 failed" in result.stdout


def test_an_overloaded_servo_is_named_with_its_fault(hand: VirtualHand) -> None:
    hand.raise_alert(34, HardwareFault.OVERLOAD)  # what `rh8d sim --alert 34:32` starts with
    result = doctor("--port", hand.control_port)
    assert result.returncode == 1
    (line,) = result.stderr.splitlines()
    assert line.startswith("rh8d doctor: thumb_adduction (id 34): hardware fault OVERLOAD")


def test_json_is_one_document_with_the_failures(hand: VirtualHand) -> None:
    hand.set_faults(Faults(silent_ids=frozenset({33})))
    hand.raise_alert(34, 0x20)
    result = doctor("--port", hand.control_port, "--json")
    assert result.returncode == 1
    report = json.loads(result.stdout)  # json.loads refuses a second document ("Extra data")
    assert report["healthy"] is False
    assert [f.split(":")[0] for f in report["failures"]] == [
        "wrist_flexion (id 33)", "thumb_adduction (id 34)"]
    servo = next(c for c in report["checks"] if c["subject"] == "thumb_adduction (id 34)")
    assert servo["faults"] == ["OVERLOAD"] and servo["hardware_error"] == 0x20
    assert servo["model_number"] > 0 and servo["return_delay_us"] == 4  # register 5 = 2


def test_registers_against_their_limits(hand: VirtualHand) -> None:
    """Return delay above the bus's per-reply allowance, voltage outside its limits, a hot
    servo: each a finding on its joint (written straight into the emulated registers)."""
    slow = hand.servo(31).registers
    slow.write(5, 1, 254)  # 508 us, above the bus's 500 us
    power = hand.servo(35).registers
    power.write(12, 1, 60)  # limits 6.0-16.0 V (0.1 V units), the servo at 5.0 V
    power.write(13, 1, 160)
    power.write(42, 1, 50)
    surge = hand.servo(37).registers
    surge.write(12, 1, 60)
    surge.write(13, 1, 160)
    surge.write(42, 1, 170)  # 17.0 V, above its limit
    warm = hand.servo(36).registers
    warm.write(11, 1, warm.read(43, 1) + 5)  # 5 C below its temperature limit
    report = json.loads(doctor("--port", hand.control_port, "--json").stdout)
    by_subject = {c["subject"]: c for c in report["checks"]}
    assert by_subject["wrist_rotation (id 31)"]["status"] == "fail"
    assert "return delay 508 us" in by_subject["wrist_rotation (id 31)"]["detail"]
    assert by_subject["thumb_flexion (id 35)"]["status"] == "fail"
    assert "5.0 V (limits 6.0-16.0 V): outside" in by_subject["thumb_flexion (id 35)"]["detail"]
    assert "17.0 V (limits 6.0-16.0 V): outside" in by_subject["middle_flexion (id 37)"]["detail"]
    assert by_subject["index_flexion (id 36)"]["status"] == "warn"
    assert "within 10 C of its limit" in by_subject["index_flexion (id 36)"]["detail"]
    assert len(report["failures"]) == 3  # a warning alone leaves the hand healthy


def test_a_port_that_does_not_open_is_one_failure() -> None:
    result = doctor("--port", "/dev/nonexistent-rh8d", "--json")
    assert result.returncode == 1
    report = json.loads(result.stdout)
    assert report["checks"][0]["check"] == "port" and report["checks"][0]["status"] == "fail"
    (line,) = result.stderr.splitlines()
    assert line.startswith("rh8d doctor: /dev/nonexistent-rh8d: ") and "Traceback" not in line


def test_unanswered_pings_fail_the_round_trip(hand: VirtualHand) -> None:
    hand.set_faults(Faults(silent_ids=frozenset({33})))
    with Bus(hand.control_port, retries=0) as bus:
        half = round_trip_check(bus, [31, 33], 10)  # every other ping goes to the silent one
        healthy = round_trip_check(bus, [31, 32], 10)
        lost = round_trip_check(bus, [33], 4)
    assert half.status == "fail" and half.detail.startswith("5 of 10 pings unanswered; median")
    assert healthy.status in ("ok", "warn") and healthy.data["lost"] == 0  # warn: a busy host
    assert lost.status == "fail" and lost.detail == "all 4 pings unanswered"


def test_the_latency_timer_and_its_fix(tmp_path: Path) -> None:
    port = "/dev/ttyUSB7"  # named like an FTDI adapter; its sysfs is a directory of ours
    (tmp_path / "ttyUSB7").mkdir()
    fix = f"echo 1 | sudo tee {tmp_path}/ttyUSB7/latency_timer"
    slow = latency_timer_check(port, 16, 16, tmp_path)
    assert slow.status == "fail" and slow.detail.endswith(fix) and "16 ms" in slow.detail
    fixed_while_open = latency_timer_check(port, 16, 1, tmp_path)
    assert fixed_while_open.status == "warn" and fixed_while_open.data["fix"] == fix
    assert latency_timer_check(port, 1, 1, tmp_path).status == "ok"
    assert latency_timer_check("/dev/pts/3", None, None).status == "ok"


#: The stream's gap limit in the tests of the fingertips' data, not of the stream's timing: the
#: virtual board's thread on a loaded two-core machine can miss 0.1 s (the doctor's limit).
LOADED_STALE_S = 1.0


def test_a_missing_fingertip_is_named() -> None:
    present = np.ones((5, 3), dtype=bool)
    present[4] = False  # no little-finger sensor fitted
    with VirtualFTS3Board(present=present) as board:
        stream, *tips = sensor_checks(board.path, 0.3, stale_s=LOADED_STALE_S)
    assert stream.status == "ok" and 40 < stream.data["rate_hz"] < 60  # 50 Hz board
    assert [t.status for t in tips] == ["ok"] * 4 + ["fail"]
    assert tips[4].subject == "little" and "no valid data" in tips[4].detail


def test_a_fingertip_with_gaps_in_its_data_is_named() -> None:
    with VirtualFTS3Board() as board:
        board.inject(EmptySensor(sensor=1, frames=5))  # index: five empty lines, then data
        _, *tips = sensor_checks(board.path, 0.4, stale_s=LOADED_STALE_S)
    assert [t.status for t in tips] == ["ok", "fail", "ok", "ok", "ok"]
    assert tips[1].subject == "index" and "valid data in only" in tips[1].detail
    assert tips[1].data["frames"] - tips[1].data["valid_frames"] == 5


def test_a_stalling_stream_fails() -> None:
    with VirtualFTS3Board() as board:
        board.inject(StalledStream())  # no line until the fault is cleared
        (stream,) = sensor_checks(board.path, 0.5)
    assert stream.status == "fail" and stream.subject == board.path
    assert "no FTS3 frame for 0.1" in stream.detail
    assert f"(limit {SENSOR_STALE_S:.3f} s)" in stream.detail
