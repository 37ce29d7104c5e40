"""The standard Foxglove channels: what the run log writes decodes with foxglove-sdk's schemas,
the frames are the hand's kinematics, the arrows are the forces."""

from __future__ import annotations

import io
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from controller import ControllerParams, ControllerState
from controller.law import Command, GraspType, Mode
from controller.runlog import RunLogWriter, read_run
from controller.scene import (
    ARROW_MIN_N,
    FINGERTIPS,
    FORCES,
    GRASP,
    JOINT_STATES,
    OBJECT,
    ROBOT_DESCRIPTION,
    SCHEMAS,
    TRANSFORMS,
    Decimator,
    GroundTruth,
    ObjectShape,
    SceneEncoder,
    SceneSample,
    matrix_quat,
    urdf_joint_names,
)
from handsim.model import urdf_joint_name, urdf_path
from rh8d.description import ACTUATOR_RANGES, ACTUATORS, FINGERS
from synergy.kinematics import fingertip_frames

foxglove_messages = pytest.importorskip("foxglove.messages")
from google.protobuf import descriptor_pb2, descriptor_pool  # noqa: E402 (after the skip)

_WELL_KNOWN = {"google.protobuf.Timestamp": "Timestamp", "google.protobuf.Duration": "Duration"}


def _descriptor(schema_name: str) -> Any:
    """The protobuf descriptor of a foxglove schema, from the SDK's own schema definition."""
    schema = getattr(foxglove_messages, schema_name.removeprefix("foxglove.")).get_schema()
    assert schema.name == schema_name
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    return pool.FindMessageTypeByName(schema_name)


def _build(descriptor: Any, data: dict[str, Any]) -> Any:
    """The foxglove-sdk message a JSON object stands for: every key must be a field of the
    schema, every nested object of the field's type (a KeyError or TypeError otherwise)."""
    name = descriptor.full_name
    if name in _WELL_KNOWN:  # foxglove's JSON writes times as {sec, nsec}
        assert set(data) == {"sec", "nsec"}, data
        return getattr(foxglove_messages, _WELL_KNOWN[name])(**data)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        field = descriptor.fields_by_name[key]
        if field.message_type is not None:
            kwargs[key] = ([_build(field.message_type, v) for v in value] if field.is_repeated
                           else _build(field.message_type, value))
        else:
            kwargs[key] = value
    return getattr(foxglove_messages, descriptor.name)(**kwargs)


def decode_standard(schema_name: str, data: bytes) -> Any:
    """A message of a foxglove schema decoded with the SDK's classes (and encoded again)."""
    message = _build(_descriptor(schema_name), json.loads(data))
    assert message.encode()
    return message


def _command(mode: Mode = Mode.GRASP) -> Command:
    return Command(grasp_type=GraspType.TRIPOD, mode=mode, hold=None, grasp_size_m=0.05,
                   normal_hat_n=1.5, tangential_hat_n=0.2, f_min_n=1.0, f_max_n=2.0,
                   angle_to_gravity_rad=0.0, net_force_world_n=(0.0, 0.0, 0.0),
                   support_count=0, support_armed=False)


SHAPE = ObjectShape("cylinder", (0.03, 0.1), "bottle")
TRUTH = GroundTruth((0.0, -0.25, 0.35), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1),
                    (0.9238795, 0.0, 0.3826834, 0.0))


def _sample(q: np.ndarray, time_s: float = 1.25) -> SceneSample:
    normal = np.array([2.0, 1.0, 0.01, math.nan, 0.5])  # the middle finger: noise
    tangential = np.array([[0, 0.3, -0.1], [0, 0, 0], [0, 0, 0], [0, 1, 1], [0, -0.2, 0]],
                          dtype=float)
    return SceneSample(time_s, q, normal, tangential, np.eye(3), _command(), TRUTH)


def _q(fractions: list[float]) -> np.ndarray:
    return np.array([ACTUATOR_RANGES[a].lower + f * (ACTUATOR_RANGES[a].upper
                                                     - ACTUATOR_RANGES[a].lower)
                     for a, f in zip(ACTUATORS, fractions, strict=True)])


@pytest.mark.parametrize("shape", [SHAPE, ObjectShape("box", (0.02, 0.03, 0.04)),
                                   ObjectShape("sphere", (0.035,), "ball")])
@pytest.mark.parametrize("missing", [False, True])
def test_every_channel_decodes_with_the_foxglove_schemas(shape: ObjectShape,
                                                         missing: bool) -> None:
    """Each standard channel's message builds the foxglove-sdk's message of its schema, for
    every object shape, with every finger read or one missing (NaN, written as null)."""
    encoder = SceneEncoder("right", shape)
    sample = _sample(_q([0.5] * 8))
    if not missing:
        sample.normal_n[3] = 0.25
    messages = dict(encoder.messages(sample))
    assert set(messages) == {TRANSFORMS, JOINT_STATES, FORCES, FINGERTIPS, OBJECT, GRASP}
    for topic, data in messages.items():
        name = SCHEMAS[topic][0]
        if name.startswith("foxglove."):
            decode_standard(name, data)
    grasp = json.loads(messages[GRASP])
    assert grasp["mode"] == "grasp" and grasp["grasp_size_mm"] == pytest.approx(50.0)
    assert (grasp["f_min_n"], grasp["f_max_n"]) == (1.0, 2.0) and grasp["held"] is False
    tips = json.loads(messages[FINGERTIPS])
    assert tips["fingers"] == list(FINGERS)
    assert tips["normal_n"][3] == (None if missing else 0.25)
    assert tips["total_normal_n"] == pytest.approx(3.51 if missing else 3.76)
    assert tips["tangential_n"][3] == pytest.approx(math.sqrt(2))
    (entity,) = json.loads(messages[OBJECT])["entities"]
    assert entity["id"] == shape.name
    (primitive,) = entity.get("cubes", []) + entity.get("cylinders", []) \
        + entity.get("spheres", [])
    assert primitive["pose"]["position"] == {"x": 0.0, "y": 0.0, "z": 0.1}
    assert primitive["pose"]["orientation"]["y"] == pytest.approx(0.3826834)


def test_a_non_finite_estimate_is_written_as_null() -> None:
    sample = _sample(_q([0.5] * 8))
    command = _command()._replace(normal_hat_n=math.nan)
    messages = dict(SceneEncoder().messages(SceneSample(
        sample.time_s, sample.q, sample.normal_n, sample.tangential_n, command=command)))
    assert json.loads(messages[GRASP])["normal_hat_n"] is None
    assert OBJECT not in messages  # no ground truth, no object


def test_a_broken_message_does_not_decode() -> None:
    """The decoding check is strict: a misspelt field or a wrong type is refused."""
    with pytest.raises(KeyError):
        decode_standard("foxglove.FrameTransforms", b'{"transforms":[{"child_frame":"a"}]}')
    with pytest.raises(TypeError):
        decode_standard("foxglove.JointStates", b'{"joints":[{"name":"a","position":"x"}]}')


def _compose(transforms: list[dict[str, Any]]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every frame's pose in ``base`` from the parent-child transforms."""
    def matrix(q: dict[str, float]) -> np.ndarray:
        x, y, z, w = q["x"], q["y"], q["z"], q["w"]
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    poses = {"base": (np.zeros(3), np.eye(3))}
    for t in transforms:  # parents come before children
        if t["parent_frame_id"] == "world":
            continue
        p, r = poses[t["parent_frame_id"]]
        v = t["translation"]
        poses[t["child_frame_id"]] = (p + r @ np.array([v["x"], v["y"], v["z"]]),
                                      r @ matrix(t["rotation"]))
    return poses


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8), st.sampled_from(["right", "left"]))
def test_the_frames_put_every_pad_where_the_kinematics_does(fractions: list[float],
                                                            side: str) -> None:
    """Composing the published transforms gives the SDK's pad frames to 1e-9 m."""
    q = _q(fractions)
    messages = SceneEncoder(side).messages(_sample(q))  # type: ignore[arg-type]
    transforms = [t for topic, data in messages if topic == TRANSFORMS
                  for t in json.loads(data)["transforms"]]
    poses = _compose(transforms)
    pos, rot = fingertip_frames(q, side, "base")  # type: ignore[arg-type]
    for i, finger in enumerate(FINGERS):
        p, r = poses[f"{finger}_pad"]
        np.testing.assert_allclose(p, pos[i], atol=1e-9)
        np.testing.assert_allclose(r, rot[i], atol=1e-9)


def test_joint_names_and_frames_are_the_urdfs() -> None:
    """The joint states name every moving joint of the shipped URDF, the transforms every
    link; the names are handsim.model's."""
    for side in ("right", "left"):
        tree = ET.parse(urdf_path(side)).getroot()  # type: ignore[arg-type]
        moving = {j.get("name") for j in tree.iter("joint") if j.get("type") != "fixed"}
        links = {link.get("name") for link in tree.iter("link")}
        names = urdf_joint_names(side)
        assert all(urdf_joint_name(k) == v for k, v in names.items())
        messages = SceneEncoder(side).messages(_sample(_q([0.3] * 8)))
        states = json.loads(dict(messages)[JOINT_STATES])
        assert {j["name"] for j in states["joints"]} == moving
        frames = {t["child_frame_id"] for topic, data in messages if topic == TRANSFORMS
                  for t in json.loads(data)["transforms"]}
        assert frames == links  # the base's parent: world


def test_an_arrow_ends_at_its_pad_along_the_force() -> None:
    """Each arrow points along the force on the pad (-normal on x, shear on y, z) and ends
    at the pad's origin; a finger without a reading has none."""
    messages = SceneEncoder().messages(_sample(_q([0.5] * 8)))
    entities = [e for topic, data in messages if topic == FORCES
                for e in json.loads(data)["entities"]]
    assert [e["frame_id"] for e in entities] == [f"{f}_pad" for f in FINGERS]
    sample = _sample(_q([0.5] * 8))
    for i, entity in enumerate(entities):
        force = np.array([-sample.normal_n[i], *sample.tangential_n[i][1:]])
        if not np.all(np.isfinite(force)) or np.linalg.norm(force) < ARROW_MIN_N:
            assert entity["arrows"] == []
            continue
        (arrow,) = entity["arrows"]
        o = arrow["pose"]["orientation"]
        x_axis = np.array([1 - 2 * (o["y"] ** 2 + o["z"] ** 2), 2 * (o["x"] * o["y"] + o["z"]
                           * o["w"]), 2 * (o["x"] * o["z"] - o["y"] * o["w"])])
        np.testing.assert_allclose(x_axis, force / np.linalg.norm(force), atol=1e-8)
        length = arrow["shaft_length"] + arrow["head_length"]
        assert length == pytest.approx(0.01 * np.linalg.norm(force), rel=1e-6)
        start = np.array([arrow["pose"]["position"][k] for k in "xyz"])
        np.testing.assert_allclose(start + length * x_axis, 0.0, atol=1e-8)  # 10 nm


def test_the_joints_are_sent_when_they_move_and_once_a_second() -> None:
    encoder = SceneEncoder()
    q = _q([0.5] * 8)
    topics = [[t for t, _ in encoder.messages(_sample(q, t_s))] for t_s in (0.0, 0.04, 1.0)]
    assert topics[0].count(TRANSFORMS) == 2 and JOINT_STATES in topics[0]
    assert topics[1].count(TRANSFORMS) == 1 and JOINT_STATES not in topics[1]  # at rest
    assert JOINT_STATES in topics[2]  # the keyframe
    moved = [t for t, _ in encoder.messages(_sample(_q([0.6] * 8), 1.04))]
    assert JOINT_STATES in moved


def test_the_decimator_takes_every_other_50_hz_frame() -> None:
    due = Decimator(25.0)
    assert [due(i * 0.02) for i in range(6)] == [True, False, True, False, True, False]
    late = Decimator(25.0)
    assert [late(t) for t in (0.0, 0.5, 0.51, 0.54)] == [True, True, False, True]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1))
def test_matrix_quat_round_trips(v: list[float]) -> None:
    q = np.array(v) / np.linalg.norm(v)
    w, x, y, z = q
    m = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    got = np.array(matrix_quat(m))
    expected = np.array([x, y, z, w])
    assert min(np.abs(got - expected).max(), np.abs(got + expected).max()) < 1e-9


def test_a_run_log_carries_the_standard_channels(tmp_path: Path) -> None:
    """The mcap reader finds each standard channel under its schema (JSON schema encoding),
    every message decodes with the foxglove-sdk's, the URDF is attached and on
    /robot_description, and the controller's own channels read back as before."""
    params = ControllerParams()
    path = tmp_path / "run.mcap"
    urdf = urdf_path("right").read_text()
    encoder = SceneEncoder("right", SHAPE)
    with RunLogWriter(path, params, ControllerState.initial(params), urdf=urdf,
                      urdf_name="rh8d_right.urdf") as log:
        for k in range(3):
            log.write_scene(0.04 * k, encoder.messages(_sample(_q([0.1 * k] * 8), 0.04 * k)))
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        counts: dict[str, int] = {}
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if schema is not None and schema.name.startswith("foxglove."):
                assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
                json.loads(schema.data)
                decode_standard(schema.name, message.data)
            if channel.topic == ROBOT_DESCRIPTION:
                assert json.loads(message.data)["data"] == urdf
        (attachment,) = list(make_reader(io.BytesIO(path.read_bytes())).iter_attachments())
    assert attachment.name == "rh8d_right.urdf" and attachment.data.decode() == urdf
    assert schemas[TRANSFORMS].name == "foxglove.FrameTransforms"
    assert schemas[FORCES].name == schemas[OBJECT].name == "foxglove.SceneUpdate"
    assert schemas[JOINT_STATES].name == "foxglove.JointStates"
    assert counts[FORCES] == counts[OBJECT] == counts[GRASP] == 3
    assert counts[JOINT_STATES] == 3 and counts[ROBOT_DESCRIPTION] == 1
    assert summary.statistics is not None and summary.statistics.attachment_count == 1
    assert read_run(path).commands == ()
