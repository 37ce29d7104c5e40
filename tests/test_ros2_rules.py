"""The ROS 2 bridge's pieces without a network: the CDR of its messages, the command rules, the
domain id, topic names, and the one-line error without Cyclone DDS."""

import math
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("cyclonedds")

from controller.law import GraspType
from rh8d.description import ACTUATORS
from ros2bridge import msgs
from ros2bridge.commands import (
    GraspVerb,
    JointCommand,
    Refusal,
    check_joint_command,
    parse_grasp_command,
)
from ros2bridge.dds import dds_topic, domain_id
from ros2bridge.errors import BridgeError

ROOT = Path(__file__).resolve().parent.parent
NOW = 1_800_000_000.0


def _cdr_joint_state(sec: int, nanosec: int, frame: str, names: list[str],
                     arrays: tuple[list[float], list[float], list[float]]) -> bytes:
    """sensor_msgs/JointState in plain little-endian CDR, written out from the .msg fields."""
    body = bytearray()

    def align(n: int) -> None:
        body.extend(b"\0" * (-len(body) % n))

    def u32(v: int) -> None:
        align(4)
        body.extend(struct.pack("<I", v))

    def string(text: str) -> None:
        data = text.encode() + b"\0"
        u32(len(data))
        body.extend(data)

    align(4)
    body.extend(struct.pack("<iI", sec, nanosec))
    string(frame)
    u32(len(names))
    for name in names:
        string(name)
    for values in arrays:
        u32(len(values))
        for v in values:
            align(8)
            body.extend(struct.pack("<d", v))
    return b"\x00\x01\x00\x00" + bytes(body)


texts = st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=12)
doubles = st.lists(st.floats(allow_nan=False), max_size=9)


@given(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1), texts,
       st.lists(texts, max_size=9), doubles, doubles, doubles)
def test_joint_state_is_the_cdr_of_its_fields(sec: int, nanosec: int, frame: str,
                                              names: list[str], pos: list[float],
                                              vel: list[float], eff: list[float]) -> None:
    sample = msgs.JointState(msgs.Header(msgs.Time(sec, nanosec), frame), names, pos, vel, eff)
    data = sample.serialize()
    assert data == _cdr_joint_state(sec, nanosec, frame, names, (pos, vel, eff))
    assert msgs.JointState.deserialize(data) == sample


def test_type_names_are_rosidls() -> None:
    for kind, name in ((msgs.JointState, "sensor_msgs::msg::dds_::JointState_"),
                       (msgs.WrenchStamped, "geometry_msgs::msg::dds_::WrenchStamped_"),
                       (msgs.DiagnosticArray, "diagnostic_msgs::msg::dds_::DiagnosticArray_"),
                       (msgs.String, "std_msgs::msg::dds_::String_")):
        assert kind.__idl_typename__ == name  # type: ignore[attr-defined]


def _check(names: list[str], positions: list[float], velocities: list[float] | None = None,
           stamp: float = NOW) -> JointCommand | Refusal:
    return check_joint_command(names, positions, velocities or [], stamp, NOW, ACTUATORS, 0.5)


def test_a_good_command_is_passed_on() -> None:
    assert _check(["index_flexion", "thumb_flexion"], [0.5, 0.2]) == JointCommand(
        {"index_flexion": 0.5, "thumb_flexion": 0.2}, None)
    assert _check(["index_flexion"], [0.5], [-1.5]) == JointCommand({"index_flexion": 0.5}, 1.5)
    assert _check(["index_flexion"], [0.5], [0.0]) == JointCommand({"index_flexion": 0.5}, None)
    assert isinstance(_check(["index_flexion"], [0.5], stamp=NOW - 0.49), JointCommand)


@pytest.mark.parametrize(("command", "why"), [
    (([], []), Refusal.MALFORMED),
    ((["index_flexion"], []), Refusal.MALFORMED),
    ((["index_flexion"], [0.1], [0.1, 0.2]), Refusal.MALFORMED),
    ((["index_flexion", "index_flexion"], [0.1, 0.2]), Refusal.MALFORMED),
    ((["index_flexion", "pinky"], [0.1, 0.2]), Refusal.UNKNOWN_JOINT),
    ((["index_flexion"], [math.nan]), Refusal.NON_FINITE),
    ((["index_flexion"], [math.inf]), Refusal.NON_FINITE),
    ((["index_flexion"], [0.1], [math.nan]), Refusal.NON_FINITE),
])
def test_a_bad_command_is_refused(command: tuple[list[str], ...], why: Refusal) -> None:
    assert _check(*command) is why  # type: ignore[arg-type]


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_a_command_is_stale_exactly_when_stamped_beyond_the_age(stamp: float) -> None:
    result = _check(["index_flexion"], [0.1], stamp=stamp)
    fresh = math.isfinite(stamp) and stamp > 0 and abs(NOW - stamp) <= 0.5
    assert (result is Refusal.STALE) == (not fresh)


def test_an_unstamped_command_is_stale() -> None:
    assert _check(["index_flexion"], [0.1], stamp=0.0) is Refusal.STALE


def test_grasp_commands() -> None:
    assert parse_grasp_command("grasp").grasp_type is GraspType.TRIPOD  # type: ignore[union-attr]
    pinch = parse_grasp_command("  GRASP pinch ")
    assert pinch is not None and (pinch.verb, pinch.grasp_type) == (GraspVerb.GRASP,
                                                                    GraspType.PINCH)
    for verb in ("release", "open", "stop"):
        assert parse_grasp_command(verb).verb is GraspVerb(verb)  # type: ignore[union-attr]
    for bad in ("", "grasp fist", "release now", "squeeze", "grasp tripod twice"):
        assert parse_grasp_command(bad) is None


def test_topic_names_and_the_domain() -> None:
    assert dds_topic("/rh8d/joint_states") == "rt/rh8d/joint_states"
    for bad in ("rh8d/x", "/rh8d/", "/a//b"):
        with pytest.raises(ValueError):
            dds_topic(bad)
    assert domain_id({}) == 0 and domain_id({"ROS_DOMAIN_ID": " 42 "}) == 42
    for bad in ("-1", "233", "x", "1.5"):
        with pytest.raises(BridgeError, match="ROS_DOMAIN_ID"):
            domain_id({"ROS_DOMAIN_ID": bad})


def test_without_cyclonedds_the_command_says_how_to_install_it() -> None:
    code = ("import sys; sys.modules['cyclonedds'] = None; "
            "from experiments.command import main; sys.exit(main(['ros2', '--sim']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert done.returncode == 1 and done.stdout == ""
    (line,) = done.stderr.splitlines()
    assert line.startswith("rh8d ros2: ") and "pip install rh8d-sdk[ros2]" in line
