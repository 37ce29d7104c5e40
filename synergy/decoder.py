"""PostureDecoder: the exported cVAE decoder on onnxruntime, (type, size, latent) -> 7 targets.

Decoding postures at run time with onnxruntime alone (no torch, no onnx package).

A file is accepted only if its metadata says it is an RH8D synergy decoder of a format this
SDK reads, its joints are ``POSTURE_ACTUATORS`` in order, its grasp types are known and its
inputs and outputs have the expected names and shapes. Sizes outside the model's range are
clamped (``Posture.clamped``); the latent is clamped to +-``LATENT_LIMIT`` (the prior has no
mass to speak of beyond it); every target is clamped into ``ACTUATOR_RANGES``.
"""

from __future__ import annotations

import json
import math
import struct
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime as ort
from numpy.typing import ArrayLike, NDArray

from rh8d.description import ACTUATOR_RANGES, POSTURE_ACTUATORS
from synergy.grasps import GRASP_TYPES, clip_posture

MODEL_KIND = "rh8d-synergy-posture-decoder"
FORMAT_VERSION = 1
INPUTS = ("latent", "grasp_type_onehot", "grasp_size_m")
OUTPUT = "posture_rad"
LATENT_LIMIT = 5.0
DEFAULT_MODEL = "rh8d_right.onnx"
#: How many distinct inputs ``PostureDecoder.decode`` keeps the targets of.
DECODE_CACHE = 1024


class ModelError(ValueError):
    """A model file that is not a usable RH8D synergy decoder; the message says why."""


@dataclass(frozen=True)
class Posture:
    """Joint targets (rad, by actuator name), the size actually decoded (m), and whether the
    requested size had to be clamped into the model's range."""

    targets: dict[str, float]
    size_m: float
    clamped: bool


class PostureDecoder:
    """The synergy decoder: grasp type + grasp size (+ latent) -> seven joint targets."""

    def __init__(self, session: ort.InferenceSession, source: str) -> None:
        meta = dict(session.get_modelmeta().custom_metadata_map)
        self.source = source
        self.grasp_types, self.size_range, self.latent_dim, self.side, self.metadata = (
            _check_metadata(meta, source)
        )
        _check_signature(session, len(self.grasp_types), self.latent_dim, source)
        self.joint_names: tuple[str, ...] = POSTURE_ACTUATORS
        self._session = session
        self._output = [OUTPUT]
        self._zero_latent = [0.0] * self.latent_dim
        self._lower = [ACTUATOR_RANGES[n].lower for n in POSTURE_ACTUATORS]
        self._upper = [ACTUATOR_RANGES[n].upper for n in POSTURE_ACTUATORS]
        self._type_index = {name: i for i, name in enumerate(self.grasp_types)}
        self._onehot = np.eye(len(self.grasp_types), dtype=np.float32)
        # decode()'s session inputs, filled in place (under the lock), and its results by input.
        self._lock = threading.Lock()
        self._latent_in = np.zeros((1, self.latent_dim), np.float32)
        self._size_in = np.zeros((1, 1), np.float32)
        self._feeds = [{INPUTS[0]: self._latent_in, INPUTS[1]: self._onehot[i : i + 1],
                        INPUTS[2]: self._size_in} for i in range(len(self.grasp_types))]
        self._decoded: dict[tuple[int, float, bytes | None], tuple[float, ...]] = {}

    @classmethod
    def load(cls, path: str | Path | None = None, *, threads: int = 1) -> PostureDecoder:
        """Open a decoder file (None = the shipped right-hand model) on ``threads`` threads."""
        if path is None:
            ref = resources.files("synergy") / "models" / DEFAULT_MODEL
            with resources.as_file(ref) as shipped:
                return cls._open(Path(shipped), threads)
        return cls._open(Path(path), threads)

    @classmethod
    def _open(cls, path: Path, threads: int) -> PostureDecoder:
        if not path.is_file():
            raise FileNotFoundError(f"no model file at {path}")
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.log_severity_level = 3
        try:
            session = ort.InferenceSession(str(path), options,
                                           providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own unrelated classes
            raise ModelError(f"{path}: not a loadable ONNX model ({exc})") from exc
        return cls(session, str(path))

    def clamp_sizes(self, sizes_m: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Sizes clamped into the model's range, and which of them were outside it."""
        s = np.asarray(sizes_m, dtype=np.float64)
        if not np.all(np.isfinite(s)):
            raise ValueError("grasp sizes must be finite (metres)")
        clamped = np.clip(s, *self.size_range)
        return clamped, clamped != s

    def decode(
        self, grasp_type: str, grasp_size_m: float, latent: ArrayLike | None = None
    ) -> Posture:
        """One posture. ``latent`` defaults to the prior's mean (zeros).

        This is the control loop's per-frame call, so it works on Python floats rather
        than small numpy arrays, and it keeps the targets of the last :data:`DECODE_CACHE`
        distinct inputs (a held grasp asks for the same size frame after frame): the model
        is a pure function of its inputs, so a kept result is the one the session would
        give again. It matches ``decode_batch``.
        """
        index = self._index(grasp_type)
        size = float(grasp_size_m)
        if not math.isfinite(size):
            raise ValueError(f"grasp size must be finite (metres), got {grasp_size_m!r}")
        lo, hi = self.size_range
        used = min(max(size, lo), hi)
        values = None if latent is None else self._latent(latent)
        # The latent by its bits: -0.0 and 0.0 are one dict key but not one model input.
        key = (index, used, None if values is None else struct.pack(f"<{len(values)}d", *values))
        row = self._decoded.get(key)
        if row is None:
            row = self._infer(index, used, values)
            if len(self._decoded) >= DECODE_CACHE:
                self._decoded.clear()
            self._decoded[key] = row
        return Posture(dict(zip(POSTURE_ACTUATORS, row, strict=True)), used, used != size)

    def _infer(self, index: int, size: float, latent: list[float] | None) -> tuple[float, ...]:
        """The session's targets for one input, clamped into ``ACTUATOR_RANGES``."""
        with self._lock:  # the inputs are shared buffers
            self._latent_in[0] = self._zero_latent if latent is None else latent
            self._size_in[0, 0] = size
            row = self._session.run(self._output, self._feeds[index])[0][0].tolist()
        if not all(map(math.isfinite, row)):
            raise ModelError(f"{self.source}: the model produced non-finite joint targets")
        return tuple(min(max(value, low), high)
                     for value, low, high in zip(row, self._lower, self._upper, strict=True))

    def _latent(self, latent: ArrayLike) -> list[float]:
        values: list[float] = np.asarray(latent, dtype=np.float64).ravel().tolist()
        if len(values) != self.latent_dim:
            raise ValueError(f"latent must hold 1 x {self.latent_dim} values, got "
                             f"{np.shape(latent)}")
        if not all(map(math.isfinite, values)):
            raise ValueError("latent must be finite")
        return [min(max(v, -LATENT_LIMIT), LATENT_LIMIT) for v in values]

    def decode_batch(
        self,
        types: Sequence[str] | ArrayLike,
        sizes: ArrayLike,
        latents: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Postures (N, 7) for N grasp types (names or indices), sizes (m) and latents (N, 2).

        Sizes are clamped into the model's range as in ``decode``; ``clamp_sizes`` says which.
        """
        size, _ = self.clamp_sizes(np.atleast_1d(np.asarray(sizes, dtype=np.float64)))
        if size.ndim != 1:
            raise ValueError(f"sizes must be one-dimensional, got shape {size.shape}")
        n = size.shape[0]
        index = self._indices(types, n)
        z = np.zeros((n, self.latent_dim), np.float32) if latents is None else self._latents(
            latents, n)
        feed = {INPUTS[0]: z, INPUTS[1]: self._onehot[index],
                INPUTS[2]: size.astype(np.float32)[:, None]}
        return self._run(feed)

    def _run(self, feed: dict[str, NDArray[np.float32]]) -> NDArray[np.float64]:
        out = np.asarray(self._session.run(self._output, feed)[0], dtype=np.float64)
        if not np.all(np.isfinite(out)):
            raise ModelError(f"{self.source}: the model produced non-finite joint targets")
        return np.asarray(clip_posture(out))

    def _index(self, grasp_type: str) -> int:
        try:
            return self._type_index[grasp_type]
        except (KeyError, TypeError):
            raise ValueError(f"unknown grasp type {grasp_type!r}; this model knows "
                             f"{self.grasp_types}") from None

    def _indices(self, types: Sequence[str] | ArrayLike, n: int) -> NDArray[np.intp]:
        arr = np.atleast_1d(np.asarray(types))
        if arr.shape != (n,):
            raise ValueError(f"need one grasp type per size ({n}), got shape {arr.shape}")
        if np.issubdtype(arr.dtype, np.integer):
            if arr.size and (arr.min() < 0 or arr.max() >= len(self.grasp_types)):
                raise ValueError(f"grasp type indices must be 0..{len(self.grasp_types) - 1}")
            return arr.astype(np.intp)
        return np.array([self._index(str(t)) for t in arr], dtype=np.intp)

    def _latents(self, latents: ArrayLike, n: int) -> NDArray[np.float32]:
        z = np.asarray(latents, dtype=np.float64)
        if z.shape != (n, self.latent_dim):  # a transposed (2, N) would scramble silently
            raise ValueError(f"latents must have shape ({n}, {self.latent_dim}), got {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("latent must be finite")
        return np.clip(z, -LATENT_LIMIT, LATENT_LIMIT).astype(np.float32)


def _check_metadata(
    meta: dict[str, str], source: str
) -> tuple[tuple[str, ...], tuple[float, float], int, str, dict[str, Any]]:
    """The model's grasp types, size range (m), latent size and side, after checking them."""
    if meta.get("rh8d.model") != MODEL_KIND:
        raise ModelError(f"{source}: not an RH8D synergy decoder (metadata 'rh8d.model' is "
                         f"{meta.get('rh8d.model')!r}, expected {MODEL_KIND!r})")
    if meta.get("rh8d.format_version") != str(FORMAT_VERSION):
        raise ModelError(f"{source}: decoder format {meta.get('rh8d.format_version')!r} is not "
                         f"supported (this SDK reads {FORMAT_VERSION})")
    try:
        joints = tuple(json.loads(meta["joint_names"]))
        types = tuple(json.loads(meta["grasp_types"]))
        lo, hi = (float(v) for v in json.loads(meta["size_range_m"]))
        latent = int(meta["latent_dim"])
        side = meta["side"]
        parsed = {key: meta[key] for key in ("units", "training_data_sha256", "sdk_version")}
    except (KeyError, ValueError, TypeError) as exc:
        raise ModelError(f"{source}: incomplete or malformed metadata ({exc!r})") from None
    if joints != POSTURE_ACTUATORS:
        raise ModelError(f"{source}: joints {joints} are not {POSTURE_ACTUATORS}")
    if not types or any(t not in GRASP_TYPES for t in types) or len(set(types)) != len(types):
        raise ModelError(f"{source}: grasp types {types} are not distinct names from "
                         f"{GRASP_TYPES}")
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ModelError(f"{source}: size range {lo}..{hi} m is not a positive interval")
    if latent < 1 or side not in ("right", "left"):
        raise ModelError(f"{source}: latent_dim {latent} or side {side!r} is invalid")
    return types, (lo, hi), latent, side, parsed


def _check_signature(session: ort.InferenceSession, k: int, latent: int, source: str) -> None:
    """Input and output names, element types and widths must be the exporter's."""
    want = {INPUTS[0]: latent, INPUTS[1]: k, INPUTS[2]: 1}
    got = {i.name: i for i in session.get_inputs()}
    outputs = session.get_outputs()
    problems = [f"inputs {sorted(got)} are not {sorted(want)}"] if set(got) != set(want) else []
    for name, width in want.items():
        if name in got and (got[name].type != "tensor(float)" or len(got[name].shape) != 2
                            or got[name].shape[1] != width):
            problems.append(f"input {name} is {got[name].type}{got[name].shape}, "
                            f"expected tensor(float)[N, {width}]")
    if (len(outputs) != 1 or outputs[0].name != OUTPUT or outputs[0].type != "tensor(float)"
            or len(outputs[0].shape) != 2 or outputs[0].shape[1] != len(POSTURE_ACTUATORS)):
        problems.append(f"outputs {[(o.name, o.type, o.shape) for o in outputs]} are not "
                        f"[{OUTPUT}: tensor(float)[N, {len(POSTURE_ACTUATORS)}]]")
    if problems:
        raise ModelError(f"{source}: " + "; ".join(problems))
