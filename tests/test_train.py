# cVAE training end to end on a small set: report, seeds, export + load round trip, the CLI.
from __future__ import annotations

import io
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from synergy import GraspSet, PostureDecoder
from synergy.cli import main
from synergy.export import export
from synergy.grasps import GRASP_TYPES, clip_posture, full_q, generate
from synergy.kinematics import grasp_size
from synergy.train import (
    ProgressBar,
    TrainConfig,
    TrainedDecoder,
    choose_progress,
    has_tqdm,
    train,
)

SMALL = GraspSet(*generate(200, seed=2), source="test")
QUICK = TrainConfig(epochs=40, batch_size=64, learning_rate=1e-2)


@pytest.fixture(scope="module")
def trained() -> TrainedDecoder:
    return train(SMALL, QUICK, progress=None)


def test_a_short_run_already_learns_sizes(trained: TrainedDecoder) -> None:
    report = trained.report
    assert (report.train_rows, report.holdout_rows, report.epochs) == (540, 60, 40)
    assert report.holdout_rms_rad < 0.1
    assert report.holdout_size_error_mean_mm < 5.0  # a wrong unit fold would be far off
    assert "held out 60" in report.text()
    lo, hi = trained.size_range_m
    assert 0.015 <= lo < 0.025 and 0.125 < hi <= 0.135


def test_export_then_load_round_trips(trained: TrainedDecoder, tmp_path: Path) -> None:
    export(trained, tmp_path / "m.onnx")
    decoder = PostureDecoder.load(tmp_path / "m.onnx")
    assert decoder.grasp_types == GRASP_TYPES and decoder.size_range == trained.size_range_m
    assert decoder.metadata["training_data_sha256"] == SMALL.sha256()
    assert json.loads(decoder._session.get_modelmeta().custom_metadata_map["training"])[
        "epochs"] == 40
    rng = np.random.default_rng(0)
    n = 50
    types = rng.integers(0, 3, n)
    sizes = rng.uniform(*trained.size_range_m, n)
    z = rng.standard_normal((n, 2))
    expected = clip_posture(trained.decode(z, np.eye(3)[types], sizes))  # float64 reference
    np.testing.assert_allclose(decoder.decode_batch(types, sizes, z), expected, atol=2e-5)
    achieved = grasp_size(full_q(decoder.decode_batch(types, sizes)))
    assert np.mean(np.abs(achieved - sizes)) < 0.005


def test_the_same_seed_gives_the_same_weights_and_another_does_not() -> None:
    config = replace(QUICK, epochs=2)
    a, b = train(SMALL, config, progress=None), train(SMALL, config, progress=None)
    c = train(SMALL, replace(config, seed=1), progress=None)
    np.testing.assert_array_equal(a.w1, b.w1)
    np.testing.assert_array_equal(a.w2, b.w2)
    assert not np.array_equal(a.w1, c.w1)


def test_a_single_grasp_type_set_trains_and_exports(tmp_path: Path) -> None:
    pinch = SMALL.grasp_type == 1
    data = GraspSet(SMALL.postures[pinch], np.zeros(pinch.sum(), np.int64),
                    SMALL.size_m[pinch], ("pinch",))
    export(train(data, replace(QUICK, epochs=2), progress=None), tmp_path / "p.onnx")
    decoder = PostureDecoder.load(tmp_path / "p.onnx")
    assert decoder.grasp_types == ("pinch",)
    with pytest.raises(ValueError, match="tripod"):
        decoder.decode("tripod", 0.05)


def test_the_progress_bar_draws_every_epoch_and_ends_the_line() -> None:
    out = io.StringIO()
    train(SMALL, replace(QUICK, epochs=3), progress=out)
    text = out.getvalue()
    assert text.count("\r[") == 3 and text.endswith("\n")
    assert "3/3 loss" in text and "[" + "#" * 30 + "]" in text
    ProgressBar(5, None).update(5)  # no stream: draws nothing, and does not fail


def test_bad_settings_raise() -> None:
    with pytest.raises(ValueError, match="holdout"):
        train(SMALL, replace(QUICK, holdout=0.0), progress=None)
    with pytest.raises(ValueError, match="holdout"):
        train(GraspSet(SMALL.postures[:3], SMALL.grasp_type[:3], SMALL.size_m[:3]),
              replace(QUICK, holdout=0.1), progress=None)  # rounds to no held-out row
    for changes in ({"epochs": 0}, {"batch_size": 0}, {"learning_rate": float("nan")},
                    {"kl_weight": -1.0}, {"coverage": 0.5}, {"size_range_m": (0.1, 0.03)},
                    {"size_range_m": (0.0, 0.1)}, {"size_range_m": (0.03, float("inf"))}):
        with pytest.raises(ValueError):
            replace(QUICK, **changes)
    with pytest.raises(ValueError, match="sizes are metres"):
        train(SMALL, replace(QUICK, size_range_m=(30.0, 100.0)), progress=None)


def test_the_cli_generates_trains_and_evaluates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data, model = tmp_path / "g.npz", tmp_path / "m.onnx"
    assert main(["generate-data", str(data), "--per-type", "100", "--seed", "4"]) == 0
    assert len(GraspSet.load(data)) == 300
    assert main(["train", str(data), "--out", str(model), "--epochs", "2", "--quiet",
                 "--size-range", "0.03", "0.1"]) == 0
    assert PostureDecoder.load(model).size_range == (0.03, 0.1)
    assert main(["evaluate", str(model), "--out-dir", str(tmp_path), "--points", "5",
                 "--prior-draws", "1"]) == 0
    out = capsys.readouterr().out
    assert "wrote" in out and "lateral_tripod" in out
    (tmp_path / "bad.npz").write_bytes(b"nonsense")
    assert main(["train", str(tmp_path / "bad.npz"), "--out", str(model)]) == 2
    assert "not a readable .npz" in capsys.readouterr().err
    millimetres = ["--size-range", "30", "100"]
    assert main(["train", str(data), "--out", str(tmp_path / "mm.onnx"), *millimetres]) == 2
    assert "sizes are metres" in capsys.readouterr().err
    assert not (tmp_path / "mm.onnx").exists()


@pytest.fixture(scope="module")
def grasp_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("progress") / "g.npz"
    GraspSet(*generate(60, seed=5), source="test").save(path)
    return path


def test_the_tqdm_bar_counts_every_epoch_and_ends_its_line() -> None:
    out = io.StringIO()
    train(SMALL, replace(QUICK, epochs=3), progress=out, style="tqdm")
    final = out.getvalue().split("\r")[-1]
    assert "3/3" in final and "epoch" in final and "loss" in final and final.endswith("\n")
    assert "[" + "#" * 30 + "]" not in out.getvalue()  # tqdm's bar, not the text one


def test_auto_draws_only_on_a_terminal_and_tqdm_only_when_installed(
        monkeypatch: pytest.MonkeyPatch) -> None:
    leader, follower = os.openpty()
    with os.fdopen(follower, "w") as terminal:
        assert choose_progress("auto", terminal) == (terminal, "tqdm")
        file = io.StringIO()
        assert choose_progress("auto", file) == (None, "plain")  # a log or a pipe: no bar
        assert choose_progress("plain", file) == (file, "plain")
        assert choose_progress("tqdm", file) == (file, "tqdm")
        assert choose_progress("none", terminal) == (None, "plain")
        monkeypatch.setitem(sys.modules, "tqdm", None)  # tqdm not installed
        assert not has_tqdm()
        assert choose_progress("auto", terminal) == (terminal, "plain")
        with pytest.raises(ValueError, match=r"rh8d-sdk\[progress\]"):
            choose_progress("tqdm", terminal)
    os.close(leader)


@pytest.mark.parametrize(("options", "drawn"), [
    ([], ""),  # stderr is not a terminal here: auto draws nothing
    (["--quiet"], ""),
    (["--progress", "none"], ""),
    (["--progress", "plain"], "[" + "#" * 30 + "] 2/2 loss"),
    (["--progress", "tqdm"], "2/2"),
])
def test_synergy_train_draws_its_bar_on_stderr_as_asked(
        options: list[str], drawn: str, grasp_file: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["train", str(grasp_file), "--out", str(tmp_path / "m.onnx"), "--epochs", "2",
                 "--size-range", "0.03", "0.1", *options]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("trained 2 epochs") and len(out.splitlines()) == 2  # the report only
    assert drawn in err if drawn else err == ""


def test_synergy_train_progress_tqdm_without_tqdm_is_one_line(
        grasp_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "tqdm", None)
    assert main(["train", str(grasp_file), "--out", str(tmp_path / "m.onnx"), "--epochs", "1",
                 "--progress", "tqdm"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == ("synergy train: error: --progress tqdm needs tqdm: pip install "
                    "'rh8d-sdk[progress]'")
    assert not (tmp_path / "m.onnx").exists()
