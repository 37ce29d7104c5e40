# The world's fast paths give the bits of the plain computations they replace.
"""The speed paths of the physics side against straightforward references, bit for bit.

Each reference is the plain numpy computation the fast path replaced (``np.cross``,
``np.linalg.norm``, one step at a time); equality is exact (``tobytes``), since the five
experiments' outcomes are pinned to the last digit.
"""

from __future__ import annotations

import mujoco
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handsim.rotations import slerp

unit = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.lists(unit, min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 1e-3)


def _unit(q: list[float]) -> np.ndarray:
    arr = np.array(q)
    out: np.ndarray = arr / np.linalg.norm(arr)
    return out


def _slerp_reference(q0: np.ndarray, q1: np.ndarray, s: float | np.ndarray) -> np.ndarray:
    """Slerp as first written: the relative rotation by MuJoCo, then numpy with np.cross."""
    q1 = q1 if float(np.dot(q0, q1)) >= 0.0 else -q1
    dq = np.zeros(4)
    mujoco.mju_negQuat(dq, q0)
    rel = np.zeros(4)
    mujoco.mju_mulQuat(rel, dq, q1)
    axis_angle = np.zeros(3)
    mujoco.mju_quat2Vel(axis_angle, rel, 1.0)
    angle = float(np.linalg.norm(axis_angle))
    axis = axis_angle / (angle or 1.0)
    half = 0.5 * angle * np.asarray(s, dtype=np.float64)[..., None]
    step = np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)
    w0, v0 = q0[0], q0[1:]
    w1, v1 = step[..., :1], step[..., 1:]
    out: np.ndarray = np.concatenate(
        [w0 * w1 - (v1 @ v0)[..., None], w0 * v1 + w1 * v0 + np.cross(v0, v1)], axis=-1)
    return out


@settings(max_examples=300, deadline=None)
@given(quats, quats, st.floats(0.0, 1.0), st.integers(0, 12), st.integers(-14, 0))
def test_slerp_gives_the_bits_of_the_np_cross_formula(
        a: list[float], b: list[float], s: float, n: int, near: int) -> None:
    q0 = _unit(a)
    # Also quaternions a hair apart (near 1e-14 .. 1): the small-angle end of the formula.
    q1 = _unit(b) if near == 0 else _unit(list(q0 + 10.0 ** near * _unit(b)))
    fractions = np.arange(1, n + 1) / n if n else np.array(s)
    for f in (s, fractions):
        got, want = slerp(q0, q1, f), _slerp_reference(q0, q1, f)
        assert got.shape == want.shape
        assert got.tobytes() == want.tobytes()
