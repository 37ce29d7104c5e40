"""The hand's state as standard Foxglove messages: joints, frames, fingertip forces, object, grasp.

JSON messages under the schema names Foxglove recognises (``foxglove.JointStates``,
``foxglove.FrameTransforms``, ``foxglove.SceneUpdate``), so Foxglove's 3D panel draws the
hand from its URDF, the fingertip forces as arrows on the ``<finger>_pad`` frames and, in
simulation, the object; the grasp and the per-finger forces are plain numeric channels for
its plots. The run log (:mod:`controller.runlog`) writes these bytes, and the live view
(:mod:`viewer`) sends the same bytes over its WebSocket, so nothing here needs the
foxglove-sdk.

Frames: ``world`` (the simulation's world, or the hand's base rotated by the arm's
orientation on a real hand), ``base`` and every link of :func:`rh8d.description.joint_tree`
under its own name, as in the shipped URDF. Joint names are the URDF's: an actuated joint is
named after its actuator, a coupled phalanx after itself.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic_core import to_json

from controller.law import Command, Mode
from rh8d.description import ACTUATORS, FINGERS, FLEXION_ACTUATOR, Side, joint_tree
from synergy.kinematics import joint_angles

FloatArray = NDArray[np.float64]
_EYE = np.eye(3)
_EYE.flags.writeable = False

JOINT_STATES = "/hand/joint_states"
TRANSFORMS = "/tf"
FORCES = "/hand/forces"
FINGERTIPS = "/hand/fingertips"
OBJECT = "/world/object"
GRASP = "/grasp"
ROBOT_DESCRIPTION = "/robot_description"

#: The hand's 3D channels are written at most this often, on the sensor's clock (the loop
#: runs once per sensor frame; a viewer needs no more than its display's rate): every other
#: frame of the FTS3's 50 Hz.
SCENE_RATE_HZ = 25.0
#: The joints' transforms and states, which change only when a position does, are sent again
#: at least this often, s (for a viewer that joins late or seeks).
KEYFRAME_S = 1.0
#: An arrow's length per newton of fingertip force, m/N (1 N draws 1 cm).
ARROW_M_PER_N = 0.01
#: Forces below this draw no arrow, N (a fifth of a millimetre: sensor noise on a finger
#: that touches nothing).
ARROW_MIN_N = 0.02
#: The modes in the order the grasp channel's ``mode_index`` numbers them (for plots).
MODES: tuple[Mode, ...] = tuple(Mode)

_FINGER_COLOURS = {"thumb": (0.90, 0.30, 0.20), "index": (0.95, 0.65, 0.10),
                   "middle": (0.30, 0.75, 0.30), "ring": (0.20, 0.55, 0.90),
                   "little": (0.65, 0.35, 0.85)}
_COLOUR_TEXT = {finger: json.dumps({"r": r, "g": g, "b": b, "a": 1.0}, separators=(",", ":"))
                for finger, (r, g, b) in _FINGER_COLOURS.items()}


def _object_schema(props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "properties": props}


_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}
_TIME = _object_schema({"sec": _INT, "nsec": _INT})
_VEC = _object_schema({"x": _NUM, "y": _NUM, "z": _NUM})
_QUAT = _object_schema({"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM})
_POSE = _object_schema({"position": _VEC, "orientation": _QUAT})
_COLOR = _object_schema({"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM})
_SHAPE = _object_schema({"pose": _POSE, "size": _VEC, "color": _COLOR})


def _array(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


#: Each channel's schema: name (what Foxglove recognises) and JSON schema (its fields).
SCHEMAS: dict[str, tuple[str, dict[str, Any]]] = {
    JOINT_STATES: ("foxglove.JointStates", _object_schema({
        "timestamp": _TIME, "joints": _array(_object_schema(
            {"name": _STR, "position": _NUM, "velocity": _NUM, "effort": _NUM}))})),
    TRANSFORMS: ("foxglove.FrameTransforms", _object_schema({
        "transforms": _array(_object_schema({
            "timestamp": _TIME, "parent_frame_id": _STR, "child_frame_id": _STR,
            "translation": _VEC, "rotation": _QUAT}))})),
    FORCES: ("foxglove.SceneUpdate", _object_schema({
        "deletions": _array(_object_schema({"timestamp": _TIME, "type": _INT, "id": _STR})),
        "entities": _array(_object_schema({
            "timestamp": _TIME, "frame_id": _STR, "id": _STR, "lifetime": _TIME,
            "frame_locked": _BOOL,
            "arrows": _array(_object_schema({
                "pose": _POSE, "shaft_length": _NUM, "shaft_diameter": _NUM,
                "head_length": _NUM, "head_diameter": _NUM, "color": _COLOR})),
            "cubes": _array(_SHAPE), "spheres": _array(_SHAPE),
            "cylinders": _array(_object_schema({
                "pose": _POSE, "size": _VEC, "bottom_scale": _NUM, "top_scale": _NUM,
                "color": _COLOR}))}))})),
    FINGERTIPS: ("rh8d.Fingertips", _object_schema({
        "time_s": _NUM, "fingers": _array(_STR), "normal_n": _array(_NUM),
        "tangential_n": _array(_NUM), "total_normal_n": _NUM})),
    GRASP: ("rh8d.Grasp", _object_schema({
        "time_s": _NUM, "mode": _STR, "mode_index": _INT, "grasp_type": _STR,
        "grasp_size_mm": _NUM, "f_min_n": _NUM, "f_max_n": _NUM, "normal_hat_n": _NUM,
        "tangential_hat_n": _NUM, "support_count": _INT, "held": _BOOL})),
    ROBOT_DESCRIPTION: ("std_msgs/msg/String", _object_schema({"data": _STR})),
}
SCHEMAS[OBJECT] = SCHEMAS[FORCES]


def schema_bytes(topic: str) -> bytes:
    """A channel's JSON schema as the bytes a schema record carries."""
    return json.dumps(SCHEMAS[topic][1], separators=(",", ":")).encode()


@dataclass(frozen=True)
class ObjectShape:
    """The object's shape as MuJoCo sizes it: ``box`` three half-extents, ``cylinder``
    (radius, half-height) along its z axis, ``sphere`` (radius,)."""

    kind: Literal["box", "cylinder", "sphere"]
    size: tuple[float, ...]
    name: str = "object"


@dataclass(frozen=True)
class GroundTruth:
    """What only a simulation knows: the hand's base and the object in the world (m, and
    unit quaternions w, x, y, z as MuJoCo writes them)."""

    base_pos: Sequence[float]
    base_quat: Sequence[float]
    object_pos: Sequence[float] | None = None
    object_quat: Sequence[float] | None = None


@dataclass(frozen=True)
class SceneSample:
    """One moment of the hand: the eight actuator positions (rad, ``ACTUATORS`` order), the
    fingertip forces (``normal_n`` (5,), ``tangential_n`` (5, 3) in the pad frames), the
    world-from-base rotation, and what the controller commanded and the simulation knows
    (None when there is none)."""

    time_s: float
    q: FloatArray
    normal_n: FloatArray
    tangential_n: FloatArray
    hand_orientation: FloatArray = field(default_factory=lambda: _EYE)
    command: Command | None = None
    truth: GroundTruth | None = None


def _quat_mul(a: tuple[float, float, float, float],
              b: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Hamilton product of two (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _rpy_quat(rpy: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """URDF roll-pitch-yaw (Rz Ry Rx) as an (x, y, z, w) quaternion."""
    r, p, y = (v / 2 for v in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def matrix_quat(m: FloatArray) -> tuple[float, float, float, float]:
    """A rotation matrix as an (x, y, z, w) quaternion (Shepperd's method)."""
    r = np.asarray(m, dtype=np.float64)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = (s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def urdf_joint_names(side: Side = "right") -> dict[str, str]:
    """Each moving joint of the tree and its URDF name: the first joint a flexion actuator
    drives (the proximal phalanx) is named after the actuator, as are the wrist and thumb
    adduction joints; a coupled phalanx keeps its own name."""
    names, taken = {}, set()
    for joint in joint_tree(side):
        if joint.axis is None:
            continue
        finger, _, part = joint.name.partition("_")
        actuator = (FLEXION_ACTUATOR[finger] if finger in FLEXION_ACTUATOR
                    and part in ("proximal", "medial", "distal") else joint.name)
        if actuator in ACTUATORS and part in ("proximal", "adduction", "rotation", "flexion")\
                and actuator not in taken:
            names[joint.name] = actuator
            taken.add(actuator)
        else:
            names[joint.name] = joint.name
    return names


@dataclass(frozen=True)
class _Joint:
    """One joint as the transforms write it: the text up to its rotation, its fixed rotation
    (the origin's rpy), and for a moving joint its axis, actuator (an index into the eight
    positions) and coupling ratio, and its state's text up to the angle."""

    head: str
    fixed: tuple[float, float, float, float]
    axis: tuple[float, float, float] | None
    source: int
    ratio: float
    state_head: str


_JOINT_HEAD = ('{"timestamp":"@stamp@","parent_frame_id":%s,"child_frame_id":%s,'
               '"translation":{"x":%r,"y":%r,"z":%r},"rotation":{"x":')
_ROTATION = '%s%s,"y":%s,"z":%s,"w":%s}}'
_STATE_HEAD = '{"name":%s,"position":'


def _joints(side: Side) -> list[_Joint]:
    names = urdf_joint_names(side)
    sources: dict[str, tuple[int, float]] = {}
    for k in range(len(ACTUATORS)):  # each actuator's joints and ratios, from the coupling
        for joint, angle in joint_angles(np.eye(len(ACTUATORS))[k]).items():
            if float(angle) != 0.0:
                sources[joint] = (k, float(angle))
    out = []
    for spec in joint_tree(side):
        x, y, z = (float(v) for v in spec.xyz)
        head = _JOINT_HEAD % (json.dumps(spec.parent), json.dumps(spec.child), x, y, z)
        source, ratio = sources.get(spec.name, (0, 0.0))
        out.append(_Joint(head, _rpy_quat(spec.rpy), spec.axis, source, ratio,
                          _STATE_HEAD % json.dumps(names.get(spec.name, ""))))
    return out


#: One pad's force entity; its arrow, when the finger reads a force, goes in the brackets.
_FORCE_ENTITY = ('{"timestamp":%s,"frame_id":"%s_pad","id":"%s_force",'
                 '"lifetime":{"sec":0,"nsec":0},"frame_locked":true,"arrows":[%s]}')
_ARROW = ('{"pose":{"position":{"x":%.7g,"y":%.7g,"z":%.7g},"orientation":{"x":0.0,'
          '"y":%.9g,"z":%.9g,"w":%.9g}},"shaft_length":%.7g,"shaft_diameter":0.0015,'
          '"head_length":%.7g,"head_diameter":0.004,"color":%s}')


def _arrow(finger: str, normal: float, ty: float, tz: float) -> str:
    """The force on a pad (the object pushing it: -normal along the pad's x, the tangential
    part as measured) as an arrow ending at the pad, outside the finger ("" if not read or
    below :data:`ARROW_MIN_N`)."""
    fx = -normal
    magnitude = math.sqrt(fx * fx + ty * ty + tz * tz)
    if not magnitude >= ARROW_MIN_N or magnitude == math.inf:
        return ""
    dx, dy, dz = fx / magnitude, ty / magnitude, tz / magnitude
    w, vy, vz = 1.0 + dx, -dz, dy  # the rotation turning +x onto the force's direction
    norm = math.sqrt(w * w + vy * vy + vz * vz)
    qy, qz, qw = (0.0, 1.0, 0.0) if norm < 1e-9 else (vy / norm, vz / norm, w / norm)
    length = magnitude * ARROW_M_PER_N
    head = min(0.004, 0.4 * length)
    return _ARROW % (-dx * length, -dy * length, -dz * length, qy, qz, qw, length - head,
                     head, _COLOUR_TEXT[finger])


def _object_template(shape: ObjectShape) -> str:
    """The object's entity with ``%s`` for its timestamp and for each number of its pose
    (position, then the quaternion x, y, z, w)."""
    colour = '"color":{"r":0.6,"g":0.6,"b":0.65,"a":0.6}'
    pose = ('"pose":{"position":{"x":%s,"y":%s,"z":%s},'
            '"orientation":{"x":%s,"y":%s,"z":%s,"w":%s}}')
    if shape.kind == "box":
        x, y, z = (2 * v for v in shape.size)
        primitive = f'"cubes":[{{{pose},"size":{{"x":{x!r},"y":{y!r},"z":{z!r}}},{colour}}}]'
    elif shape.kind == "cylinder":
        d, h = 2 * shape.size[0], 2 * shape.size[1]
        primitive = (f'"cylinders":[{{{pose},"size":{{"x":{d!r},"y":{d!r},"z":{h!r}}},'
                     f'"bottom_scale":1.0,"top_scale":1.0,{colour}}}]')
    else:
        d = 2 * shape.size[0]
        primitive = f'"spheres":[{{{pose},"size":{{"x":{d!r},"y":{d!r},"z":{d!r}}},{colour}}}]'
    return ('{"entities":[{"timestamp":%s,"frame_id":"world","id":' + json.dumps(shape.name)
            + ',"lifetime":{"sec":0,"nsec":0},"frame_locked":false,' + primitive + "}]}")


def _numbers(*values: float) -> list[str]:
    """Each value as JSON text, NaN and the infinities as null, all in one call of
    pydantic-core's serializer: the shortest digits that read back to the same float, as
    repr's, for a fraction of repr's cost (the exponent may be written otherwise)."""
    text = to_json(values, inf_nan_mode="null").decode()[1:-1]
    return text.split(",") if text else []


_GRASP = ('{"time_s":%s,"mode":"%s","mode_index":%d,"grasp_type":"%s","grasp_size_mm":%s,'
          '"f_min_n":%s,"f_max_n":%s,"normal_hat_n":%s,"tangential_hat_n":%s,'
          '"support_count":%d,"held":%s}')
_FINGERTIPS = ('{"time_s":%s,"fingers":["thumb","index","middle","ring","little"],'
               '"normal_n":[%s,%s,%s,%s,%s],"tangential_n":[%s,%s,%s,%s,%s],'
               '"total_normal_n":%s}')
_MODE_INDEX = {mode: index for index, mode in enumerate(MODES)}


_STAMP_MARK = b'"@stamp@"'
_STAMP = '{"sec":%d,"nsec":%d}'
_BASE = ('{"transforms":[{"timestamp":%s,"parent_frame_id":"world","child_frame_id":"base",'
         '"translation":{"x":%s,"y":%s,"z":%s},"rotation":{"x":%s,"y":%s,"z":%s,"w":%s}}]}')


class SceneEncoder:
    """Turns :class:`SceneSample` into (topic, JSON bytes) messages of the standard channels.

    The joints' transforms and states are made and sent only when a position changes (the
    loop reads the hand every few cycles, and a hand at rest reads the same ticks) or
    :data:`KEYFRAME_S` has passed; the hand's base and the forces every time.
    """

    def __init__(self, side: Side = "right", object_shape: ObjectShape | None = None) -> None:
        self.side: Side = side
        self._object_shape = object_shape
        self._joints = _joints(side)
        self._q_key = b""
        self._joint_text = b""  # the joints' transforms, their timestamps marked
        self._joint_states = b""
        self._joints_sent_s = -math.inf
        self._object_text = None if object_shape is None else _object_template(object_shape)

    @property
    def object_shape(self) -> ObjectShape | None:
        """The object drawn on ``/world/object`` (None: none)."""
        return self._object_shape

    @object_shape.setter
    def object_shape(self, shape: ObjectShape | None) -> None:
        self._object_shape = shape
        self._object_text = None if shape is None else _object_template(shape)

    def _joints_json(self, q: FloatArray) -> bool:
        """Render the joints anew if a position changed; whether one did."""
        key = q.tobytes()
        if key == self._q_key:
            return False
        positions = q.tolist()
        transforms, state_heads, angles = [], [], []
        for joint in self._joints:
            rotation = joint.fixed
            if joint.axis is not None:
                theta = positions[joint.source] * joint.ratio
                (ax, ay, az), half = joint.axis, theta / 2
                s = math.sin(half)
                rotation = _quat_mul(rotation, (ax * s, ay * s, az * s, math.cos(half)))
                state_heads.append(joint.state_head)
                angles.append(theta)
            transforms.append(_ROTATION % (joint.head, *_numbers(*rotation)))
        states = [f"{head}{angle}}}" for head, angle
                  in zip(state_heads, _numbers(*angles), strict=True)]
        self._q_key = key
        self._joint_text = ('{"transforms":[' + ",".join(transforms) + "]}").encode()
        self._joint_states = ("[" + ",".join(states) + "]").encode()
        return True

    def messages(self, sample: SceneSample) -> list[tuple[str, bytes]]:
        """The standard channels' messages at this moment."""
        ns = max(0, round(sample.time_s * 1e9))
        stamp_str = _STAMP % divmod(ns, 1_000_000_000)
        stamp_text = stamp_str.encode()
        out: list[tuple[str, bytes]] = []
        if self._joints_json(np.asarray(sample.q, dtype=np.float64)) or \
                not sample.time_s - self._joints_sent_s < KEYFRAME_S:
            self._joints_sent_s = sample.time_s
            out += [(TRANSFORMS, self._joint_text.replace(_STAMP_MARK, stamp_text)),
                    (JOINT_STATES, b'{"timestamp":' + stamp_text + b',"joints":'
                     + self._joint_states + b"}")]
        truth = sample.truth
        if truth is not None:
            (x, y, z), (qw, qx, qy, qz) = truth.base_pos, truth.base_quat
        else:
            x = y = z = 0.0
            qx, qy, qz, qw = matrix_quat(sample.hand_orientation)
        out.append((TRANSFORMS, (_BASE % (stamp_str, *_numbers(
            float(x), float(y), float(z), float(qx), float(qy), float(qz), float(qw)))).encode()))
        normal = np.asarray(sample.normal_n, dtype=np.float64)
        tangential = np.asarray(sample.tangential_n, dtype=np.float64)
        normals, shear = normal.tolist(), tangential.tolist()
        entities = ",".join(
            _FORCE_ENTITY % (stamp_str, finger, finger,
                             _arrow(finger, normals[i], shear[i][1], shear[i][2]))
            for i, finger in enumerate(FINGERS))
        shears = [math.hypot(t[1], t[2]) for t in shear]
        total = sum(f for f in normals if f == f)
        out += [(FORCES, b'{"entities":[' + entities.encode() + b"]}"),
                (FINGERTIPS, (_FINGERTIPS % tuple(_numbers(sample.time_s, *normals, *shears,
                                                           total))).encode())]
        if (truth is not None and truth.object_pos is not None
                and truth.object_quat is not None and self._object_text is not None):
            (x, y, z), (qw, qx, qy, qz) = truth.object_pos, truth.object_quat
            out.append((OBJECT, (self._object_text % (stamp_str, *_numbers(
                float(x), float(y), float(z), float(qx), float(qy), float(qz), float(qw)))
            ).encode()))
        cmd = sample.command
        if cmd is not None:
            time_s, size_mm, f_min, f_max, normal_hat, tangential_hat = _numbers(
                sample.time_s, 1000 * cmd.grasp_size_m, cmd.f_min_n, cmd.f_max_n,
                cmd.normal_hat_n, cmd.tangential_hat_n)
            out.append((GRASP, (_GRASP % (
                time_s, cmd.mode.value, _MODE_INDEX[cmd.mode], cmd.grasp_type.value, size_mm,
                f_min, f_max, normal_hat, tangential_hat, cmd.support_count,
                "true" if cmd.hold is not None else "false")).encode()))
        return out


def robot_description(urdf: str) -> bytes:
    """The ``/robot_description`` message carrying the URDF's text."""
    return to_json({"data": urdf})


class Decimator:
    """Says which moments to publish: at most ``rate_hz`` a second on the given clock
    (the first moment always; a moment a microsecond early counts as on time, so that
    frames at exactly twice the rate are taken every other one)."""

    def __init__(self, rate_hz: float = SCENE_RATE_HZ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz!r}")
        self.period_s = 1.0 / rate_hz
        self._due = -math.inf

    def __call__(self, time_s: float) -> bool:
        if time_s < self._due - 1e-6:
            return False
        due = self._due + self.period_s  # on a regular schedule, unless it fell behind
        self._due = due if due > time_s else time_s + self.period_s
        return True


#: What receives the standard channels' messages as they are made: (time s, messages).
SceneListener = Callable[[float, list[tuple[str, bytes]]], None]
