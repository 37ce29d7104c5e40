"""`rh8d ros2` against the virtual hand, in separate processes, seen by a ROS 2 client written here.

The client's types are written in this file from the ROS 2 ``.msg`` definitions, apart from
:mod:`ros2bridge.msgs`; the bridge runs as `rh8d ros2 --sim` (and once against `rh8d sim`
on ptys, to be killed). Network: every process runs Cyclone DDS on the loopback interface
alone (multicast off, 127.0.0.1 the only peer) in a domain private to this test run; the
bridge's discovery trace is checked for any other address.
"""


import math
import os
import re
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import pytest

cyclonedds = pytest.importorskip("cyclonedds")

from cyclonedds.core import Policy  # noqa: E402
from cyclonedds.domain import Domain, DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.qos import Qos  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

from rh8d.description import ACTUATORS  # noqa: E402
from ros2bridge import msgs  # noqa: E402
from ros2bridge.dds import loopback_config  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: A domain of this run's own (ports 7400 + 250 * id: below the ephemeral range).
DOMAIN = 20 + os.getpid() % 80
FINGERS = ("thumb", "index", "middle", "ring", "little")


# -- the client's own types, from the .msg files (ROS 2's DDS type names) ---------------------

@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_ = field(default_factory=Time_)
    frame_id: str = ""


@dataclass
class String_(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
class JointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_ = field(default_factory=Header_)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class Vector3_(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Wrench_(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3_ = field(default_factory=Vector3_)
    torque: Vector3_ = field(default_factory=Vector3_)


@dataclass
class WrenchStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header_ = field(default_factory=Header_)
    wrench: Wrench_ = field(default_factory=Wrench_)


@dataclass
class KeyValue_(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue_] = field(default_factory=list)


@dataclass
class DiagnosticArray_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header_ = field(default_factory=Header_)
    status: sequence[DiagnosticStatus_] = field(default_factory=list)


# rclpy's profiles, spelled out here, with XCDR1 alone as rmw_cyclonedds_cpp's types allow
XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
RELIABLE = Qos(Policy.Reliability.Reliable(100_000_000), Policy.Durability.Volatile,
               Policy.History.KeepLast(10), XCDR1)
SENSOR_DATA = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                  Policy.History.KeepLast(5), XCDR1)
LATCHED = Qos(Policy.Reliability.Reliable(100_000_000), Policy.Durability.TransientLocal,
              Policy.History.KeepLast(1), XCDR1)

T = TypeVar("T")


# -- CDR by hand: the wire layout the .msg definitions give -----------------------------------

class _Cdr:
    """Plain little-endian CDR after the 4-byte encapsulation header (XCDR1, CDR_LE)."""

    def __init__(self) -> None:
        self.body = b""

    def _align(self, n: int) -> None:
        self.body += b"\0" * (-len(self.body) % n)

    def put(self, fmt: str, *values: Any) -> None:
        self._align(struct.calcsize(fmt[0]))
        self.body += struct.pack("<" + fmt, *values)

    def string(self, text: str) -> None:
        data = text.encode() + b"\0"
        self.put("I", len(data))
        self.body += data

    def header(self, sec: int, nanosec: int, frame: str) -> None:
        self.put("i", sec)
        self.put("I", nanosec)
        self.string(frame)

    def bytes(self) -> bytes:
        return b"\x00\x01\x00\x00" + self.body


def test_joint_state_bytes_are_the_cdr_of_the_msg_definition() -> None:
    cdr = _Cdr()
    cdr.header(7, 9, "base")
    cdr.put("I", 2)
    cdr.string("a")
    cdr.string("bc")
    for values in ((1.5, -2.0), (0.25,), ()):
        cdr.put("I", len(values))
        for v in values:
            cdr.put("d", v)
    sample = msgs.JointState(msgs.Header(msgs.Time(7, 9), "base"), ["a", "bc"], [1.5, -2.0],
                             [0.25], [])
    assert sample.serialize() == cdr.bytes()


def test_wrench_and_diagnostics_bytes_are_the_cdr_of_the_msg_definitions() -> None:
    cdr = _Cdr()
    cdr.header(1, 2, "thumb_pad")
    cdr.put("dddddd", 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    sample = msgs.WrenchStamped(msgs.Header(msgs.Time(1, 2), "thumb_pad"), msgs.Wrench(
        msgs.Vector3(1.0, 2.0, 3.0), msgs.Vector3(4.0, 5.0, 6.0)))
    assert sample.serialize() == cdr.bytes()
    cdr = _Cdr()
    cdr.header(3, 4, "")
    cdr.put("I", 1)
    cdr.put("B", 2)
    for text in ("n", "m", "h"):
        cdr.string(text)
    cdr.put("I", 1)
    cdr.string("k")
    cdr.string("v")
    array = msgs.DiagnosticArray(msgs.Header(msgs.Time(3, 4), ""), [msgs.DiagnosticStatus(
        msgs.ERROR, "n", "m", "h", [msgs.KeyValue("k", "v")])])
    assert array.serialize() == cdr.bytes()


def test_stamp_splits_seconds_and_nanoseconds() -> None:
    assert msgs.stamp(12.5) == msgs.Time(12, 500_000_000)
    assert msgs.stamp(1.9999999999) == msgs.Time(1, 999_999_999)


def test_loopback_config_names_lo_alone_and_no_multicast() -> None:
    xml = loopback_config()
    assert re.findall(r'NetworkInterface name="(\w+)"', xml) == ["lo"]
    assert "<AllowMulticast>false</AllowMulticast>" in xml
    assert re.findall(r'Peer Address="([^"]+)"', xml) == ["127.0.0.1"]


# -- processes ---------------------------------------------------------------------------

def _env(trace: Path | None = None) -> dict[str, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), PYTHONPATH=str(ROOT),
               CYCLONEDDS_URI=loopback_config(
                   trace_file=None if trace is None else str(trace)))
    return env


def _start_bridge(*flags: str, trace: Path | None = None) -> subprocess.Popen[str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "experiments.command", "ros2", *flags],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(trace), cwd=ROOT)
    assert process.stdout is not None
    line = process.stdout.readline()
    if not line.startswith("rh8d ros2: domain"):
        process.kill()
        raise AssertionError(f"the bridge did not start: {line}{process.communicate()[1]}")
    return process


def _stop(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        raise


class Client:
    """A ROS 2 participant of the test's own, on the same loopback domain."""

    def __init__(self) -> None:
        self.domain = Domain(DOMAIN, loopback_config())
        self.dp = DomainParticipant(DOMAIN)
        self._readers: dict[str, DataReader[Any]] = {}

    def reader(self, topic: str, kind: type[T], qos: Qos = RELIABLE) -> DataReader[T]:
        if topic not in self._readers:
            self._readers[topic] = DataReader(self.dp, Topic(self.dp, "rt" + topic, kind),
                                              qos=qos)
        return self._readers[topic]

    def writer(self, topic: str, kind: type[T]) -> DataWriter[T]:
        return DataWriter(self.dp, Topic(self.dp, "rt" + topic, kind), qos=RELIABLE)

    def wait_for(self, topic: str, kind: type[T], ok: Callable[[T], bool], timeout_s: float,
                 qos: Qos = RELIABLE) -> T:
        reader = self.reader(topic, kind, qos)
        deadline = time.monotonic() + timeout_s
        last = None
        while time.monotonic() < deadline:
            for sample in reader.take(64):
                last = sample
                if ok(sample):
                    return sample
            time.sleep(0.01)
        raise AssertionError(f"nothing on {topic} as expected within {timeout_s} s; "
                             f"last {last}")


@pytest.fixture(scope="module")
def client() -> Client:
    return Client()


@pytest.fixture(scope="module")
def sim_bridge(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """`rh8d ros2 --sim` in its own process; yields its Cyclone DDS trace file."""
    trace = tmp_path_factory.mktemp("ros2") / "cyclonedds.log"
    process = _start_bridge("--sim", trace=trace)
    try:
        yield trace
    finally:
        _stop(process)


def _now() -> Time_:
    t = time.time()
    return Time_(int(t), int((t % 1) * 1e9))


def _values(status: DiagnosticStatus_) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _status(array: DiagnosticArray_, name: str) -> DiagnosticStatus_:
    return next(s for s in array.status if s.name == name)


def test_joint_states_carry_the_eight_joints(client: Client, sim_bridge: Path) -> None:
    state = client.wait_for("/rh8d/joint_states", JointState_, lambda s: True, 10.0)
    assert list(state.name) == list(ACTUATORS)
    assert len(state.position) == len(state.velocity) == len(state.effort) == 8
    assert all(math.isfinite(v) for v in (*state.position, *state.velocity))
    assert abs(state.header.stamp.sec + state.header.stamp.nanosec * 1e-9
               - time.time()) < 5.0


@pytest.mark.parametrize("finger", FINGERS)
def test_fingertip_wrenches_in_their_pad_frames(client: Client, sim_bridge: Path,
                                                finger: str) -> None:
    wrench = client.wait_for(f"/rh8d/fingertips/{finger}/wrench", WrenchStamped_,
                             lambda s: True, 5.0, qos=SENSOR_DATA)
    assert wrench.header.frame_id == f"{finger}_pad"
    force = wrench.wrench.force
    assert all(math.isfinite(v) for v in (force.x, force.y, force.z))


def test_robot_description_is_latched(client: Client, sim_bridge: Path) -> None:
    urdf = client.wait_for("/rh8d/robot_description", String_, lambda s: True, 5.0,
                           qos=LATCHED)
    assert "<robot" in urdf.data
    assert all(f'<link name="{f}_pad"' in urdf.data for f in FINGERS)


def test_bad_commands_are_refused_and_counted(client: Client, sim_bridge: Path) -> None:
    client.wait_for("/rh8d/joint_states", JointState_, lambda s: True, 10.0)
    goals_before = client.wait_for("/rh8d/joint_goals", JointState_, lambda s: True, 5.0)
    commands = client.writer("/rh8d/joint_commands", JointState_)
    time.sleep(0.3)  # matched
    stale = Time_(int(time.time()) - 10, 0)
    commands.write(JointState_(Header_(_now()), ["index_flexion"], [math.nan]))
    commands.write(JointState_(Header_(_now()), ["pinky_flexion"], [0.3]))
    commands.write(JointState_(Header_(stale), ["index_flexion"], [0.3]))
    commands.write(JointState_(Header_(_now()), ["index_flexion"], [0.3], [math.inf]))

    def counted(array: DiagnosticArray_) -> bool:
        v = _values(_status(array, "rh8d: commands"))
        return v["non_finite"] == "2" and v["unknown_joint"] == "1" and v["stale"] == "1"
    array = client.wait_for("/rh8d/diagnostics", DiagnosticArray_, counted, 3.0)
    values = _values(_status(array, "rh8d: commands"))
    assert values["sent"] == "0" and values["refused"] == "4"
    goals = client.wait_for("/rh8d/joint_goals", JointState_, lambda s: True, 2.0)
    assert list(goals.position) == pytest.approx(list(goals_before.position), abs=1e-3)


def test_a_joint_command_moves_the_virtual_joint(client: Client, sim_bridge: Path) -> None:
    """ring and little are not in the tripod the hand is staged for: moving them is safe."""
    i = ACTUATORS.index("ring_little_flexion")
    start = client.wait_for("/rh8d/joint_states", JointState_, lambda s: True, 10.0)
    target = start.position[i] + 0.6
    commands = client.writer("/rh8d/joint_commands", JointState_)
    time.sleep(0.3)
    commands.write(JointState_(Header_(_now()), ["ring_little_flexion"], [target]))
    client.wait_for("/rh8d/joint_goals", JointState_,
                    lambda s: abs(s.position[i] - target) < 0.02, 2.0)
    client.wait_for("/rh8d/joint_states", JointState_,
                    lambda s: s.position[i] > start.position[i] + 0.3, 3.0)


def test_a_grasp_command_closes_the_hand_on_the_object(client: Client,
                                                       sim_bridge: Path) -> None:
    grasp = client.writer("/rh8d/grasp/command", String_)
    time.sleep(0.3)
    grasp.write(String_("grasp tripod"))

    def holding(status: DiagnosticStatus_) -> bool:
        values = _values(status)
        return status.message == "GRASP" and float(values.get("normal_n", "0")) >= \
            float(values.get("f_min_n", "inf"))
    state = client.wait_for("/rh8d/grasp/state", DiagnosticStatus_, holding, 8.0)
    assert _values(state)["grasp_type"] == "tripod"
    # the controller owns the hand now: a joint command is refused as such
    commands = client.writer("/rh8d/joint_commands", JointState_)
    time.sleep(0.3)
    commands.write(JointState_(Header_(_now()), ["index_flexion"], [0.1]))
    client.wait_for("/rh8d/diagnostics", DiagnosticArray_, lambda a: _values(
        _status(a, "rh8d: commands"))["controller_active"] == "1", 3.0)


def test_dds_traffic_stays_on_loopback(sim_bridge: Path) -> None:
    """The bridge's own trace: lo the only interface, multicast off, every address it
    discovers or sends to 127.0.0.1 (the listing of the machine's interfaces and the
    configured but disabled multicast groups aside)."""
    text = sim_bridge.read_text(errors="replace")
    assert "selected interfaces: lo " in text.replace("\n", " ")
    assert "disabling multicast on interface lo" in text
    used = set()
    for line in text.splitlines():
        if re.search(r"interfaces: |SPDP MC: |default MC: |config: ", line):
            continue
        used.update(re.findall(r"udp/([0-9.]+)", line))
    assert used == {"127.0.0.1"}


def test_a_killed_virtual_hand_shows_in_diagnostics_within_a_second(client: Client) -> None:
    hand = subprocess.Popen([sys.executable, "-m", "handsim"], stdout=subprocess.PIPE,
                            text=True, cwd=ROOT, env=_env())
    bridge = None
    try:
        assert hand.stdout is not None
        ports = dict(hand.stdout.readline().split(": ") for _ in range(2))
        bridge = _start_bridge("--port", ports["control"].strip(), "--sensor-port",
                               ports["sensors"].strip(), "--namespace", "/killed")

        def ok(array: DiagnosticArray_) -> bool:
            return _status(array, "rh8d: hand").level == 0
        client.wait_for("/killed/diagnostics", DiagnosticArray_, ok, 10.0)
        grasp = client.writer("/killed/grasp/command", String_)
        time.sleep(0.3)
        grasp.write(String_("grasp pinch"))
        client.wait_for("/killed/grasp/state", DiagnosticStatus_,
                        lambda s: s.message == "GRASP", 5.0)
        hand.kill()
        killed = time.monotonic()

        def lost(array: DiagnosticArray_) -> bool:
            return _status(array, "rh8d: hand").level == msgs.ERROR
        array = client.wait_for("/killed/diagnostics", DiagnosticArray_, lost, 3.0)
        # within the second with room to spare: a link change is published at
        # once, not with the next 1 Hz diagnostics
        assert time.monotonic() - killed < 0.5
        assert "link lost" in _status(array, "rh8d: hand").message
        # the controller stopped in its safe state, and says why
        stopped = client.wait_for("/killed/grasp/state", DiagnosticStatus_,
                                  lambda s: s.message == "STOPPED", 1.0)
        assert stopped.level == msgs.ERROR and _values(stopped)["error"]
    finally:
        hand.kill()
        hand.wait(timeout=10)
        if bridge is not None:
            _stop(bridge)


def test_stopping_the_bridge_leaves_the_hand_as_close_does(client: Client) -> None:
    """SIGTERM: the bridge exits 0 having written nothing more; the goals it sent stay."""
    from rh8d.control_table import ACTUATOR
    from rh8d.hand import RH8D

    hand = subprocess.Popen([sys.executable, "-m", "handsim"], stdout=subprocess.PIPE,
                            text=True, cwd=ROOT, env=_env())
    try:
        assert hand.stdout is not None
        ports = {k: v.strip() for k, v in (hand.stdout.readline().split(": ")
                                           for _ in range(2))}
        bridge = _start_bridge("--port", ports["control"], "--sensor-port", ports["sensors"],
                               "--namespace", "/closing")
        i = ACTUATORS.index("index_flexion")
        commands = client.writer("/closing/joint_commands", JointState_)
        client.wait_for("/closing/joint_goals", JointState_, lambda s: True, 10.0)
        time.sleep(0.3)
        commands.write(JointState_(Header_(_now()), ["index_flexion"], [0.8]))
        client.wait_for("/closing/joint_goals", JointState_,
                        lambda s: abs(s.position[i] - 0.8) < 0.01, 2.0)
        bridge.send_signal(signal.SIGTERM)
        assert bridge.wait(timeout=10) == 0
        assert bridge.stderr is not None and "Traceback" not in bridge.stderr.read()
        with RH8D.open(ports["control"]) as after:
            state = after.read_state()
            torque = after.bus.read(after.ids["index_flexion"], ACTUATOR["torque_enable"])
        assert state.goals_rad["index_flexion"] == pytest.approx(0.8, abs=0.01)
        assert torque == 1  # not relaxed
    finally:
        hand.kill()
        hand.wait(timeout=10)
