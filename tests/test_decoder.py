# PostureDecoder on the shipped model: limits, clamping, batch == single, quality by FK, bad files.
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from onnx import TensorProto, helper

from rh8d.description import ACTUATOR_RANGES, POSTURE_ACTUATORS
from synergy import ModelError, PostureDecoder
from synergy import decoder as decoder_module
from synergy.cli import main
from synergy.dataset import GraspSet
from synergy.evaluate import evaluate
from synergy.grasps import GRASP_TYPES, full_q, generate
from synergy.kinematics import fingertip_frames, grasp_size

SHIPPED = Path(__file__).parents[1] / "synergy" / "models" / "rh8d_right.onnx"
LOWER = np.array([ACTUATOR_RANGES[n].lower for n in POSTURE_ACTUATORS])
UPPER = np.array([ACTUATOR_RANGES[n].upper for n in POSTURE_ACTUATORS])
DECODER = PostureDecoder.load()

finite = st.floats(allow_nan=False, allow_infinity=False)
latents = st.tuples(finite, finite)


def test_the_shipped_model_describes_itself() -> None:
    assert DECODER.grasp_types == GRASP_TYPES
    assert DECODER.joint_names == POSTURE_ACTUATORS
    lo, hi = DECODER.size_range
    assert 0.015 <= lo <= 0.020 and 0.130 <= hi <= 0.135
    assert DECODER.latent_dim == 2 and DECODER.side == "right"
    assert json.loads(DECODER.metadata["units"])["grasp_size_m"] == "m"
    assert DECODER._session.get_session_options().intra_op_num_threads == 1


def test_the_shipped_model_was_trained_on_the_data_model_md_names() -> None:
    q, types, sizes = generate(3000, seed=0)
    digest = GraspSet(q, types, sizes).sha256()
    assert digest == DECODER.metadata["training_data_sha256"]
    notes = (SHIPPED.parent / "MODEL.md").read_text()
    assert "--per-type 3000 --seed 0" in notes and digest in notes
    assert hashlib.sha256(SHIPPED.read_bytes()).hexdigest() in notes


@pytest.mark.parametrize("name", ["tripod", "lateral_tripod"])
def test_shipped_tripods_keep_ring_little_back_and_the_thumb_facing_the_index(name: str) -> None:
    lo, hi = DECODER.size_range
    q = DECODER.decode_batch([name] * 50, np.linspace(lo, hi, 50))
    middle, ring = q[:, POSTURE_ACTUATORS.index("middle_flexion")], q[:, -1]
    assert np.all(ring <= 0.35 * middle + 0.03)  # the rule: 0.3 of the middle's angle
    _, rot = fingertip_frames(full_q(DECODER.decode_batch([name] * 7, np.linspace(0.04, 0.07, 7))))
    cos = np.einsum("ni,ni->n", rot[:, 0, :, 0], -rot[:, 1, :, 0])
    limit = {"tripod": 57, "lateral_tripod": 52}[name]  # the rules' limits (test_grasps)
    assert np.all(np.degrees(np.arccos(cos)) < limit)


def test_the_shipped_tripod_keeps_the_middle_level_and_the_thumb_between() -> None:
    pos, _ = fingertip_frames(full_q(DECODER.decode_batch(["tripod"] * 11,
                                                          np.linspace(0.04, 0.09, 11))))
    across = pos[:, 1] - pos[:, 0]
    across[:, 2] = 0.0
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    gap = np.einsum("ni,ni->n", pos[:, 2] - pos[:, 1], across)
    assert np.all(np.abs(gap) < 0.0015)  # the rule: level (the model within 1.5 mm)
    row = pos[:, :3, 2]
    share = (row[:, 0] - row[:, 2]) / (row[:, 1] - row[:, 2])
    assert np.all((share > 0.35) & (share < 0.8))


@pytest.mark.parametrize("name", GRASP_TYPES)
def test_every_grasp_type_decodes_to_the_requested_size(name: str) -> None:
    for size in (0.03, 0.06, 0.1):
        posture = DECODER.decode(name, size)
        assert list(posture.targets) == list(POSTURE_ACTUATORS)
        assert (posture.size_m, posture.clamped) == (size, False)
        q = np.array(list(posture.targets.values()))
        assert grasp_size(full_q(q)) == pytest.approx(size, abs=0.003)


def test_quality_targets_hold_over_the_valid_range() -> None:
    for result in evaluate(DECODER, points=221, prior_draws=0):
        assert result.mean_abs_error_m <= 0.003, result.grasp_type
        assert result.max_abs_error_m <= 0.008, result.grasp_type
        # the thumb-index distance falls strictly as the requested size falls
        assert np.all(np.diff(result.achieved_m) > 0), result.grasp_type


def test_sizes_outside_the_range_are_clamped_and_reported() -> None:
    lo, hi = DECODER.size_range
    wide, narrow = DECODER.decode("pinch", 0.5), DECODER.decode("pinch", -1.0)
    assert (wide.size_m, wide.clamped) == (hi, True)
    assert (narrow.size_m, narrow.clamped) == (lo, True)
    assert wide.targets == DECODER.decode("pinch", hi).targets
    clamped, outside = DECODER.clamp_sizes([0.0, 0.05, 1.0])
    assert clamped.tolist() == [lo, 0.05, hi] and outside.tolist() == [True, False, True]


@settings(max_examples=80, deadline=None)
@given(st.sampled_from(GRASP_TYPES), finite, latents)
def test_any_finite_request_gives_finite_targets_within_limits(
    name: str, size: float, latent: tuple[float, float]
) -> None:
    posture = DECODER.decode(name, size, latent)
    q = np.array(list(posture.targets.values()))
    assert np.all(np.isfinite(q)) and np.all(q >= LOWER) and np.all(q <= UPPER)
    lo, hi = DECODER.size_range
    assert lo <= posture.size_m <= hi and posture.clamped == (not lo <= size <= hi)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(GRASP_TYPES), st.floats(0.0, 0.2), latents),
                min_size=1, max_size=20))
def test_batch_decoding_agrees_with_single_decoding(
    requests: list[tuple[str, float, tuple[float, float]]]
) -> None:
    types, sizes, zs = zip(*requests, strict=True)
    batch = DECODER.decode_batch(list(types), list(sizes), np.array(zs))
    single = [list(DECODER.decode(t, s, z).targets.values()) for t, s, z in requests]
    np.testing.assert_allclose(batch, single, atol=1e-5)
    by_index = DECODER.decode_batch([GRASP_TYPES.index(t) for t in types], sizes, np.array(zs))
    np.testing.assert_array_equal(by_index, batch)


def _session_targets(name: str, size: float, latent: tuple[float, float] | None) -> list[float]:
    """What decode must give: one run of the session on freshly made inputs, clamped."""
    lo, hi = DECODER.size_range
    z = [0.0, 0.0] if latent is None else [min(max(v, -5.0), 5.0) for v in latent]
    feed = {"latent": np.array([z], np.float32),
            "grasp_type_onehot": np.eye(len(GRASP_TYPES), dtype=np.float32)[
                [DECODER.grasp_types.index(name)]],
            "grasp_size_m": np.array([[min(max(size, lo), hi)]], np.float32)}
    row = DECODER._session.run(["posture_rad"], feed)[0][0].tolist()
    return [min(max(v, a), b) for v, a, b in zip(row, LOWER.tolist(), UPPER.tolist(), strict=True)]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(GRASP_TYPES), st.floats(0.0, 0.2),
                          st.none() | latents | st.sampled_from([(0.0, -0.0), (-0.0, 0.0)])),
                min_size=1, max_size=12),
       st.integers(1, 4))
def test_decoding_again_gives_exactly_what_the_session_gives(
    requests: list[tuple[str, float, tuple[float, float] | None]], limit: int
) -> None:
    """Kept results (every request twice, the keep limit small enough to be reached and
    cleared) are the session's own, to the bit, for every input including signed zeros."""
    fresh = PostureDecoder.load()
    saved, decoder_module.DECODE_CACHE = decoder_module.DECODE_CACHE, limit
    try:
        # Each request twice, and at a size 0.2 mm on: a near input is not the same input.
        near = [(name, size + 2e-4, latent) for name, size, latent in requests]
        for name, size, latent in requests + near + requests:
            got = fresh.decode(name, size, latent)
            assert list(got.targets.values()) == _session_targets(name, size, latent)
            assert list(got.targets) == list(POSTURE_ACTUATORS)
            assert len(fresh._decoded) <= limit
    finally:
        decoder_module.DECODE_CACHE = saved


def test_a_decoded_posture_is_the_callers_to_change() -> None:
    first = DECODER.decode("tripod", 0.061)
    first.targets["thumb_flexion"] = 99.0
    assert DECODER.decode("tripod", 0.061).targets["thumb_flexion"] != 99.0


def test_bad_requests_raise_value_errors() -> None:
    with pytest.raises(ValueError, match="unknown grasp type 'power'"):
        DECODER.decode("power", 0.05)
    with pytest.raises(ValueError, match="finite"):
        DECODER.decode("tripod", float("nan"))
    with pytest.raises(ValueError, match="finite"):
        DECODER.decode("tripod", 0.05, [0.0, float("inf")])
    with pytest.raises(ValueError, match="latent must hold 1 x 2"):
        DECODER.decode("tripod", 0.05, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="one grasp type per size"):
        DECODER.decode_batch(["tripod"], [0.05, 0.06])
    with pytest.raises(ValueError, match="indices"):
        DECODER.decode_batch([3], [0.05])
    with pytest.raises(ValueError, match=r"latents must have shape \(2, 2\)"):
        DECODER.decode_batch(["tripod", "pinch"], [0.05, 0.06], np.zeros((2, 2)).T.ravel())
    with pytest.raises(ValueError, match=r"latents must have shape \(3, 2\)"):
        DECODER.decode_batch(["tripod"] * 3, [0.05] * 3, np.zeros((2, 3)))  # transposed


def _shipped_with(path: Path, **props: str) -> Path:
    model = onnx.load(str(SHIPPED))
    meta = {p.key: p.value for p in model.metadata_props}
    meta.update(props)
    helper.set_model_props(model, meta)
    onnx.save_model(model, str(path))
    return path


@pytest.mark.parametrize(("props", "message"), [
    ({"rh8d.model": "resnet"}, "not an RH8D synergy decoder"),
    ({"rh8d.format_version": "9"}, "format '9' is not supported"),
    ({"joint_names": json.dumps(list(POSTURE_ACTUATORS[::-1]))}, "joints"),
    ({"grasp_types": json.dumps(["power", "pinch", "tripod"])}, "grasp types"),
    ({"size_range_m": json.dumps([0.1, 0.05])}, "size range"),
    ({"size_range_m": "twenty"}, "malformed metadata"),
    ({"latent_dim": "3"}, "input latent"),
])
def test_wrong_metadata_is_refused(tmp_path: Path, props: dict[str, str], message: str) -> None:
    with pytest.raises(ModelError, match=message):
        PostureDecoder.load(_shipped_with(tmp_path / "m.onnx", **props))


def test_a_foreign_onnx_model_or_a_non_model_is_refused(tmp_path: Path) -> None:
    graph = helper.make_graph(
        [helper.make_node("Relu", ["x"], ["y"])], "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 7])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 7])],
    )
    foreign = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    foreign.ir_version = 8
    onnx.save_model(foreign, str(tmp_path / "foreign.onnx"))
    with pytest.raises(ModelError, match="not an RH8D synergy decoder"):
        PostureDecoder.load(tmp_path / "foreign.onnx")
    # right metadata, wrong graph
    model = onnx.load(str(SHIPPED))
    foreign.metadata_props.extend(model.metadata_props)
    onnx.save_model(foreign, str(tmp_path / "disguised.onnx"))
    with pytest.raises(ModelError, match="inputs"):
        PostureDecoder.load(tmp_path / "disguised.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"\x00garbage" * 10)
    with pytest.raises(ModelError, match="not a loadable ONNX model"):
        PostureDecoder.load(tmp_path / "junk.onnx")
    with pytest.raises(FileNotFoundError):
        PostureDecoder.load(tmp_path / "missing.onnx")


def test_decoding_never_imports_torch_or_onnx() -> None:
    code = ("import sys, synergy; synergy.PostureDecoder.load().decode('tripod', 0.05); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'onnx')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_synergy_evaluate_prints_the_table_and_writes_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["evaluate", "--out-dir", str(tmp_path), "--points", "41", "--check"]) == 0
    out = capsys.readouterr().out
    for name in GRASP_TYPES:
        assert name in out
    assert "MISSED" not in out
    for png in ("size_error.png", "joint_targets.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_synergy_evaluate_reports_a_bad_model_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "m.onnx").write_text("not a model")
    assert main(["evaluate", str(tmp_path / "m.onnx")]) == 2
    assert "not a loadable ONNX model" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--points", "2"], ["--prior-draws", "-3"]])
def test_synergy_evaluate_refuses_bad_sweep_settings(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["evaluate", "--out-dir", str(tmp_path), *argv]) == 2
    assert "need at least 3 sweep points and >= 0 prior draws" in capsys.readouterr().err


def test_the_latent_is_clamped_to_plus_minus_five() -> None:
    """The prior is a unit Gaussian: beyond 5 standard deviations it has no mass."""
    for name in GRASP_TYPES:
        edge = DECODER.decode(name, 0.06, [5.0, -5.0]).targets
        assert DECODER.decode(name, 0.06, [7.5, -1e6]).targets == edge
        assert DECODER.decode(name, 0.06, [4.0, -4.0]).targets != edge
        batch = DECODER.decode_batch([name] * 2, [0.06] * 2, [[7.5, -1e6], [5.0, -5.0]])
        np.testing.assert_array_equal(batch[0], batch[1])
        np.testing.assert_allclose(batch[1], list(edge.values()), atol=1e-5)


def test_the_default_latent_is_the_prior_mean() -> None:
    assert DECODER.decode("pinch", 0.05).targets == DECODER.decode("pinch", 0.05, [0, 0]).targets
    np.testing.assert_array_equal(DECODER.decode_batch(["pinch"], [0.05]),
                                  DECODER.decode_batch(["pinch"], [0.05], [[0.0, 0.0]]))


@pytest.mark.parametrize(("props", "message"), [
    ({"latent_dim": "0"}, "latent_dim 0"),
    ({"latent_dim": "1"}, "input latent is"),  # a valid size, only not this graph's
    ({"side": "up"}, "side 'up'"),
    ({"size_range_m": json.dumps([0.0, 0.1])}, "size range"),
    ({"size_range_m": json.dumps([0.05, 0.05])}, "size range"),
    ({"size_range_m": json.dumps([0.01, "Infinity"])}, "size range"),
    ({"grasp_types": json.dumps([])}, "grasp types"),
    ({"grasp_types": json.dumps(["pinch", "pinch", "tripod"])}, "grasp types"),
    ({"rh8d.format_version": "0"}, "format '0' is not supported"),
])
def test_metadata_edges_are_refused(tmp_path: Path, props: dict[str, str], message: str) -> None:
    with pytest.raises(ModelError, match=message):
        PostureDecoder.load(_shipped_with(tmp_path / "m.onnx", **props))


def test_the_shipped_metadata_in_literal_values() -> None:
    from synergy import decoder as d

    assert (d.MODEL_KIND, d.FORMAT_VERSION, d.LATENT_LIMIT) == (
        "rh8d-synergy-posture-decoder", 1, 5.0)
    assert d.INPUTS == ("latent", "grasp_type_onehot", "grasp_size_m")
    assert d.OUTPUT == "posture_rad" and DECODER.latent_dim == 2 and DECODER.side == "right"


def _nan_model(path: Path) -> Path:
    """The exporter's signature and metadata around a graph that outputs -inf everywhere."""
    ones = helper.make_tensor("ones", TensorProto.FLOAT, [1, 7], [1.0] * 7)
    graph = helper.make_graph(
        [
            helper.make_node("MatMul", ["grasp_size_m", "ones"], ["wide"]),
            helper.make_node("Sub", ["wide", "wide"], ["zero"]),
            helper.make_node("Log", ["zero"], ["posture_rad"]),
        ],
        "nan",
        [
            helper.make_tensor_value_info("latent", TensorProto.FLOAT, ["N", 2]),
            helper.make_tensor_value_info("grasp_type_onehot", TensorProto.FLOAT, ["N", 3]),
            helper.make_tensor_value_info("grasp_size_m", TensorProto.FLOAT, ["N", 1]),
        ],
        [helper.make_tensor_value_info("posture_rad", TensorProto.FLOAT, ["N", 7])],
        [ones],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    model.metadata_props.extend(onnx.load(str(SHIPPED)).metadata_props)
    onnx.save_model(model, str(path))
    return path


def test_a_model_that_outputs_non_finite_targets_is_an_error(tmp_path: Path) -> None:
    broken = PostureDecoder.load(_nan_model(tmp_path / "nan.onnx"))
    with pytest.raises(ModelError, match="non-finite joint targets"):
        broken.decode("tripod", 0.05)
    with pytest.raises(ModelError, match="non-finite joint targets"):
        broken.decode_batch(["tripod"], [0.05])
