# Forward kinematics of the RH8D fingertip pad frames, vectorised over postures with numpy.
"""Forward kinematics from :mod:`rh8d.description`.

``q`` is always the eight actuator positions in ``ACTUATORS`` order (radians); the
flexion actuators drive their phalanges through the proportional coupling of the
description. Positions are metres, fingers ordered thumb, index, middle, ring, little.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from rh8d.description import (
    ACTUATORS,
    FINGER_COUPLING,
    FINGERS,
    FLEXION_ACTUATOR,
    THUMB_COUPLING,
    JointSpec,
    Side,
    joint_tree,
)

Frame = Literal["palm", "base"]
FloatArray = NDArray[np.float64]

_WRIST = ("wrist_rotation", "wrist_adduction", "wrist_flexion")


def _rpy_matrix(rpy: tuple[float, float, float]) -> FloatArray:
    """URDF roll-pitch-yaw (fixed axes x, y, z): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return np.asarray(rz @ ry @ rx, dtype=np.float64)


def _axis_rotation(axis: tuple[float, float, float], angle: FloatArray) -> FloatArray:
    """Rotations (..., 3, 3) by ``angle`` (...) about a fixed unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.asarray(np.eye(3) + s * kx + (1 - c) * (kx @ kx), dtype=np.float64)


def joint_angles(q: FloatArray) -> dict[str, FloatArray]:
    """Every joint's angle from the eight actuator positions, through the coupling."""
    index = {name: i for i, name in enumerate(ACTUATORS)}
    angles = {name: q[..., index[name]] for name in (*_WRIST, "thumb_adduction")}
    for finger in FINGERS:
        drive = q[..., index[FLEXION_ACTUATOR[finger]]]
        coupling = THUMB_COUPLING if finger == "thumb" else FINGER_COUPLING
        for phalanx, ratio in zip(("proximal", "medial", "distal"), coupling, strict=True):
            angles[f"{finger}_{phalanx}"] = drive * ratio
    return angles


def _chain_to_pad(tree: tuple[JointSpec, ...], finger: str) -> list[JointSpec]:
    """The joints from the palm to one finger's pad, palm first."""
    by_child = {j.child: j for j in tree}
    chain = []
    link = f"{finger}_pad"
    while link != "palm":
        joint = by_child[link]
        chain.append(joint)
        link = joint.parent
    return chain[::-1]


def _compose(
    tree_chain: list[JointSpec], angles: dict[str, FloatArray], shape: tuple[int, ...]
) -> tuple[FloatArray, FloatArray]:
    """Position (..., 3) and rotation (..., 3, 3) at the end of a chain of joints."""
    rot = np.broadcast_to(np.eye(3), (*shape, 3, 3)).copy()
    pos = np.zeros((*shape, 3))
    for joint in tree_chain:
        pos = pos + np.einsum("...ij,j->...i", rot, np.asarray(joint.xyz, dtype=np.float64))
        rot = rot @ _rpy_matrix(joint.rpy)
        if joint.axis is not None:
            rot = rot @ _axis_rotation(joint.axis, angles[joint.name])
    return pos, rot


def _as_postures(q: object) -> FloatArray:
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != len(ACTUATORS):
        raise ValueError(
            f"q must have shape (..., {len(ACTUATORS)}) in ACTUATORS order, got {arr.shape}"
        )
    return arr


def fingertip_frames(
    q: FloatArray, side: Side = "right", frame: Frame = "palm"
) -> tuple[FloatArray, FloatArray]:
    """Pad frames of the five fingers: positions (..., 5, 3) m, rotations (..., 5, 3, 3).

    A rotation's columns are the pad axes in ``frame``; column 0 (x) is the outward pad
    normal. ``frame="base"`` also applies the three wrist joints.
    """
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    if frame not in ("palm", "base"):
        raise ValueError(f"frame must be 'palm' or 'base', got {frame!r}")
    arr = _as_postures(q)
    shape = arr.shape[:-1]
    tree = joint_tree(side)
    angles = joint_angles(arr)
    pads = [_compose(_chain_to_pad(tree, f), angles, shape) for f in FINGERS]
    pos = np.stack([p for p, _ in pads], axis=-2)
    rot = np.stack([r for _, r in pads], axis=-3)
    if frame == "base":
        wrist = [j for j in tree if j.name in _WRIST]
        w_pos, w_rot = _compose(wrist, angles, shape)
        pos = w_pos[..., None, :] + np.einsum("...ij,...fj->...fi", w_rot, pos)
        rot = w_rot[..., None, :, :] @ rot
    return pos, rot


def grasp_size(q: FloatArray, side: Side = "right") -> FloatArray:
    """Thumb-pad to index-pad frame-origin distance (...), metres."""
    pos, _ = fingertip_frames(q, side)
    return np.asarray(np.linalg.norm(pos[..., 0, :] - pos[..., 1, :], axis=-1))
