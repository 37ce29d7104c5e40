"""The live view: a Foxglove WebSocket server on loopback streaming the virtual hand.

A client speaking the ``foxglove.sdk.v1`` subprotocol sees the standard channels advertised,
receives joint states and fingertip forces read through the drivers from a physics-backed
virtual hand, and calls the tare service; the server listens on 127.0.0.1 by default.
"""

from __future__ import annotations

import json
import struct
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from controller.scene import (
    FINGERTIPS,
    FORCES,
    GRASP,
    JOINT_STATES,
    OBJECT,
    ROBOT_DESCRIPTION,
    SCHEMAS,
)
from experiments.command import build_parser, main
from fts3 import FTS3
from handsim.model import urdf_path
from handsim.simulation import Simulation
from rh8d.description import FINGERS
from rh8d.hand import RH8D
from viewer.errors import INSTALL_HINT, ViewerError
from viewer.live import LiveView, import_foxglove, urdf_asset_uri
from viewer.stream import CLEAR_ERRORS, TARE, hand_services, stream_hand

pytest.importorskip("foxglove")
sync_client = pytest.importorskip("websockets.sync.client")

_MESSAGE_DATA, _SERVICE_RESPONSE = 0x01, 0x03


@pytest.fixture(scope="module")
def live() -> Iterator[LiveView]:
    """The virtual hand streamed to a server on a free loopback port."""
    with Simulation("bottle", speed=1.0, transport="memory") as sim:
        sim.start()
        with RH8D.open(sim.control_port) as hand, \
                FTS3(sim.sensor_port, stale_after_s=1.0) as sensors, \
                LiveView(host="127.0.0.1", port=0, urdf=urdf_path("right").read_text(),
                         services=hand_services(hand, sensors)) as view:
            stop = threading.Event()
            streamer = threading.Thread(target=stream_hand, args=(hand, sensors, view.publish),
                                        kwargs={"stop": stop}, daemon=True)
            streamer.start()
            try:
                yield view
            finally:
                stop.set()
                streamer.join(5.0)


def _receive_json(ws: Any, op: str, timeout_s: float = 5.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        frame = ws.recv(timeout=deadline - time.monotonic())
        if isinstance(frame, str) and json.loads(frame).get("op") == op:
            return dict(json.loads(frame))
    raise AssertionError(f"no {op!r} from the server")


def test_the_server_advertises_and_streams_the_virtual_hand(live: LiveView) -> None:
    assert live.url.startswith("ws://127.0.0.1:")
    with sync_client.connect(live.url, subprotocols=["foxglove.sdk.v1"]) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        channels: dict[str, dict[str, Any]] = {}
        services: dict[str, int] = {}
        deadline = time.monotonic() + 5.0
        while (len(channels) < len(SCHEMAS) or len(services) < 2) \
                and time.monotonic() < deadline:
            frame = ws.recv(timeout=5.0)
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "advertise":
                    channels |= {c["topic"]: c for c in message["channels"]}
                elif message["op"] == "advertiseServices":
                    services |= {s["name"]: s["id"] for s in message["services"]}
        assert set(channels) == set(SCHEMAS)
        for topic, (name, _) in SCHEMAS.items():
            assert channels[topic]["schemaName"] == name
            assert channels[topic]["encoding"] == "json"
        assert set(services) == {TARE, CLEAR_ERRORS}
        wanted = {JOINT_STATES: 1, FINGERTIPS: 2, FORCES: 3, ROBOT_DESCRIPTION: 4}
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub, "channelId": channels[topic]["id"]} for topic, sub in wanted.items()]}))
        got: dict[int, dict[str, Any]] = {}
        deadline = time.monotonic() + 10.0
        while len(got) < len(wanted) and time.monotonic() < deadline:
            frame = ws.recv(timeout=10.0)
            if isinstance(frame, bytes) and frame[0] == _MESSAGE_DATA:
                (sub,) = struct.unpack_from("<I", frame, 1)
                got[sub] = json.loads(frame[13:])
        assert set(got) == set(wanted.values())
        joints = {j["name"]: j["position"] for j in got[1]["joints"]}
        assert set(joints) >= {"index_flexion", "thumb_flexion", "wrist_rotation"}
        assert len(got[2]["normal_n"]) == 5
        assert [e["frame_id"] for e in got[3]["entities"]] == [f"{f}_pad" for f in FINGERS]
        assert "<robot" in got[4]["data"]
        # the tare service: a binary call, a binary response with our JSON
        payload = b"{}"
        ws.send(struct.pack("<BIII", 0x02, services[TARE], 7, 4) + b"json" + payload)
        deadline = time.monotonic() + 10.0
        response = None
        while response is None and time.monotonic() < deadline:
            frame = ws.recv(timeout=10.0)
            if isinstance(frame, bytes) and frame[0] == _SERVICE_RESPONSE:
                service, call, length = struct.unpack_from("<III", frame, 1)
                assert (service, call) == (services[TARE], 7)
                response = json.loads(frame[13 + length:])
            elif isinstance(frame, str) and json.loads(frame)["op"] == "serviceCallFailure":
                raise AssertionError(frame)
        assert response is not None and response["success"] and "tared" in response["message"]


def test_the_server_serves_the_urdf_as_an_asset(live: LiveView) -> None:
    assert live._asset(urdf_asset_uri("right")) == urdf_path("right").read_bytes()
    assert live._asset("package://rh8d/other.urdf") is None


def test_a_taken_port_is_a_typed_error(live: LiveView) -> None:
    with pytest.raises(ViewerError, match="foxglove-port"):
        LiveView(host="127.0.0.1", port=live.port)


def test_the_server_listens_on_loopback_unless_told() -> None:
    parser = build_parser()
    args = parser.parse_args(["view", "--port", "a", "--sensor-port", "b"])
    assert (args.host, args.foxglove_port) == ("127.0.0.1", 8765)
    from experiments import EXPERIMENTS
    from experiments.cli import build_parser as experiment_parser

    run = experiment_parser(EXPERIMENTS["pick_and_place"]).parse_args([])
    assert (run.foxglove, run.host, run.foxglove_port) == (False, "127.0.0.1", 8765)
    sim = parser.parse_args(["sim"])
    assert (sim.foxglove, sim.host, sim.foxglove_port) == (False, "127.0.0.1", 8765)


def test_without_the_sdk_a_one_line_error_says_what_to_install(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "foxglove", None)  # import foxglove raises ImportError
    with pytest.raises(ViewerError, match=r"pip install rh8d-sdk\[view\]"):
        import_foxglove()
    # the hand is opened first: a missing port fails before the SDK is looked for, so give
    # the command the memory ports of a simulation
    with Simulation("bottle", speed=1.0, transport="memory") as sim:
        code = main(["view", "--port", sim.control_port, "--sensor-port", sim.sensor_port,
                     "--foxglove-port", "0", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and INSTALL_HINT in err


def _count_published(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """How many messages every live view publishes per topic, from now on (counted, then
    published as usual)."""
    published: dict[str, int] = {}
    original = LiveView.publish

    def counting(self: LiveView, time_s: float, messages: Any) -> None:
        for topic, _ in messages:
            published[topic] = published.get(topic, 0) + 1
        original(self, time_s, messages)
    monkeypatch.setattr(LiveView, "publish", counting)
    return published


def test_an_experiment_with_foxglove_streams_its_loop(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        tmp_path: Any) -> None:
    """``--foxglove`` on an experiment starts a server on loopback and the grasp loop
    publishes its standard channels there, the grasp channel included."""
    from experiments import EXPERIMENTS
    from experiments.cli import main as run_program

    published = _count_published(monkeypatch)
    code = run_program(EXPERIMENTS["pick_and_place"],
                       ["--foxglove", "--foxglove-port", "0", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 0 and "foxglove: ws://127.0.0.1:" in err
    assert published[GRASP] > 100 and published[FORCES] == published[GRASP]
    assert published[OBJECT] == published[GRASP]


def test_a_real_hand_s_run_with_foxglove_streams_its_loop(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        virtual_hand: Any, tmp_path: Any) -> None:
    """``--foxglove`` with a hand's ports (the virtual hand's ptys, whose pads feel nothing):
    the hardware runner's loop publishes the hand's channels to a server on loopback."""
    from experiments import EXPERIMENTS
    from experiments.cli import main as run_program

    published = _count_published(monkeypatch)
    code = run_program(EXPERIMENTS["pick_and_place"],
                       ["--foxglove", "--foxglove-port", "0", "--port", virtual_hand.control_port,
                        "--sensor-port", virtual_hand.sensor_port, "--step-s", "0.3",
                        "--out", str(tmp_path)])
    shown = capsys.readouterr()
    assert code == 1 and "foxglove: ws://127.0.0.1:" in shown.err
    assert "not held" in shown.out, shown.out
    assert published[GRASP] > 10 and published[FORCES] == published[GRASP]
    assert published.get(JOINT_STATES, 0) >= 1 and OBJECT not in published  # no ground truth


def test_rh8d_sim_with_foxglove_streams_the_hand_it_serves(tmp_path: Any) -> None:
    """``rh8d sim --foxglove`` in its own process: a client on the URL it prints sees the
    standard channels and the tare and clear-errors services, and gets fingertip forces."""
    import subprocess

    process = subprocess.Popen(
        [sys.executable, "-m", "experiments.command", "sim", "--foxglove",
         "--foxglove-port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stderr is not None
        url = None
        deadline = time.monotonic() + 30.0
        while url is None and time.monotonic() < deadline:
            line = process.stderr.readline()
            assert line, "rh8d sim ended before it served the live view"
            if line.startswith("foxglove: "):
                url = line.split(" ", 1)[1].strip()
        assert url is not None and url.startswith("ws://127.0.0.1:")
        with sync_client.connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
            channels: dict[str, int] = {}
            services: set[str] = set()
            deadline = time.monotonic() + 10.0
            while (FINGERTIPS not in channels or len(services) < 2) \
                    and time.monotonic() < deadline:
                frame = ws.recv(timeout=10.0)
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message["op"] == "advertise":
                        channels |= {c["topic"]: c["id"] for c in message["channels"]}
                    elif message["op"] == "advertiseServices":
                        services |= {s["name"] for s in message["services"]}
            assert services == {TARE, CLEAR_ERRORS}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels[FINGERTIPS]}]}))
            data = None
            while data is None and time.monotonic() < deadline:
                frame = ws.recv(timeout=10.0)
                if isinstance(frame, bytes) and frame[0] == _MESSAGE_DATA:
                    data = json.loads(frame[13:])
            assert data is not None and len(data["normal_n"]) == 5
    finally:
        process.terminate()
        process.wait(timeout=30)
