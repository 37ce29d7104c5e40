"""Rotation maths of the virtual world and the arm: quaternions (w, x, y, z), matrices, slerp.

Unit quaternions are (w, x, y, z), rotation matrices (3, 3) world-from-body.

The products and conversions are MuJoCo's own (``mju_*``), so poses computed here agree to
the last bit with the ones the physics engine computes from the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
#: Any numeric vector the API accepts: a sequence or an array.
Vec = Sequence[float] | NDArray[np.float64]


def quat_from_rpy(rpy: Sequence[float]) -> FloatArray:
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a (w, x, y, z) quaternion."""
    roll, pitch, yaw = (0.5 * float(a) for a in rpy)
    qx = np.array([math.cos(roll), math.sin(roll), 0.0, 0.0])
    qy = np.array([math.cos(pitch), 0.0, math.sin(pitch), 0.0])
    qz = np.array([math.cos(yaw), 0.0, 0.0, math.sin(yaw)])
    out = np.zeros(4)
    tmp = np.zeros(4)
    mujoco.mju_mulQuat(tmp, qz, qy)
    mujoco.mju_mulQuat(out, tmp, qx)
    return out


def quat_from_matrix(rotation: FloatArray) -> FloatArray:
    """A (w, x, y, z) quaternion of a 3x3 rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(rotation, dtype=np.float64).flatten())
    return quat


def matrix_from_quat(quat: Vec) -> FloatArray:
    """The 3x3 rotation matrix of a (w, x, y, z) quaternion."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64))
    return mat.reshape(3, 3)


def rotate_about_world(quat: FloatArray, axis: Vec, angle_rad: float) -> FloatArray:
    """``quat`` turned by ``angle_rad`` about a world axis (any non-zero length).

    A zero or non-finite axis is a ValueError.
    """
    a = np.asarray(axis, dtype=np.float64)
    norm = float(np.linalg.norm(a))
    if not norm > 0:
        raise ValueError(f"a rotation axis must not be zero, got {a}")
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, a / norm, angle_rad)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, turn, quat)
    return out


#: Index orders that turn numpy's cross product into two products and one difference.
_NEXT, _LAST = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross(a, b)`` of a (3,) and a (..., 3): numpy's own products and differences
    (``a1 b2 - a2 b1``, ...), so the same bits, without its axis handling."""
    out: FloatArray = a[_NEXT] * b[..., _LAST] - a[_LAST] * b[..., _NEXT]
    return out


#: Slerp's work kept for inputs seen before (a held or translating arm slerps between the
#: same two quaternions every frame): the relative rotation per pair, the result per pair
#: and half-angles. Slerp is a pure function, so a kept result is the computed one.
_RELATIVE: dict[bytes, tuple[FloatArray, float]] = {}
_RESULTS: dict[bytes, FloatArray] = {}
_KEEP = 64


def slerp(q0: FloatArray, q1: FloatArray, s: float | FloatArray) -> FloatArray:
    """Spherical interpolation between unit quaternions (w, x, y, z), the short way round:
    (4,) for one fraction ``s``, (n, 4) for an array of them (one relative rotation, then
    numpy: a flange ramp takes ten per frame)."""
    q0, q1 = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    pair = q0.tobytes() + q1.tobytes()
    relative = _RELATIVE.get(pair)
    if relative is None:
        q1 = q1 if float(np.dot(q0, q1)) >= 0.0 else -q1
        dq = np.empty(4)
        mujoco.mju_negQuat(dq, q0)
        rel = np.empty(4)
        mujoco.mju_mulQuat(rel, dq, q1)
        axis_angle = np.empty(3)
        mujoco.mju_quat2Vel(axis_angle, rel, 1.0)
        angle = math.sqrt(axis_angle.dot(axis_angle))  # np.linalg.norm's own sum and root
        relative = (axis_angle / (angle or 1.0), angle)
        if len(_RELATIVE) >= _KEEP:
            _RELATIVE.clear()
        _RELATIVE[pair] = relative
    axis, angle = relative
    half = 0.5 * angle * np.asarray(s, dtype=np.float64)[..., None]
    key = pair + half.tobytes() + bytes(half.ndim)  # the shape: (1,) for a scalar, (n, 1)
    out = _RESULTS.get(key)
    if out is None:
        w1, v1 = np.cos(half), np.sin(half) * axis  # q0^-1 q(s)
        w0, v0 = q0[0], q0[1:]
        out = np.empty((*w1.shape[:-1], 4))
        out[..., :1] = w0 * w1 - (v1 @ v0)[..., None]
        out[..., 1:] = w0 * v1 + w1 * v0 + _cross(v0, v1)
        if len(_RESULTS) >= _KEEP:
            _RESULTS.clear()
        _RESULTS[key] = out
    return out.copy()
