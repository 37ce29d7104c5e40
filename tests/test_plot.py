# The signal figure and `rh8d plot`: the PNG shows the logged signals with the modes shaded.
"""Checks the figure's data against the log, and the command end to end."""

from __future__ import annotations

import gc
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from controller import ControllerParams, ControllerState, Mode, Observation, Request, step
from controller.params import EXTENSIONS_OFF
from controller.plot import (
    FINGER_COLOURS,
    MODE_COLOURS,
    _mode_spans,
    gc_paused,
    plot_run,
    signal_figure,
)
from controller.runlog import RunLogWriter, read_run
from experiments.command import main
from rh8d.description import FINGERS

# The script below is written for the plain law (a load along pad z carries, a push releases).
PARAMS = ControllerParams.model_validate({**EXTENSIONS_OFF, "k_grasp_m_per_n": 0.02,
                                          "support_debounce": 3})


#: Each finger's share of the normal force: the fingers' lines differ.
SHARES = np.array([1.4, 1.15, 0.6, 0.45, 0.3])


def _observation(normal: float, up: float, request: Request = Request.NONE) -> Observation:
    tangential = np.zeros((5, 3))
    tangential[:, 2] = up  # pad z = world z with identity poses
    return Observation(normal * SHARES, tangential, np.stack([np.eye(3)] * 5), np.eye(3),
                       0.02, request)


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Open, grasp (close, contact, hold under load), then a push up releases."""
    script = [_observation(0.0, 0.0)] * 5 + [_observation(0.0, 0.0, Request.GRASP)]
    script += [_observation(min(0.05 * i, 1.0), -0.2) for i in range(60)]
    script += [_observation(1.0, 1.0)] * 30
    path = tmp_path_factory.mktemp("plot") / "run.mcap"
    state = ControllerState.initial(PARAMS)
    with RunLogWriter(path, PARAMS, state) as writer:
        for i, obs in enumerate(script):
            state, cmd = step(state, obs, PARAMS)
            writer.write(100.0 + 0.02 * i, obs, cmd)
    return path


def test_the_run_has_every_mode(log: Path) -> None:
    modes = read_run(log).modes
    assert modes[0] is Mode.OPEN and Mode.GRASP in modes and Mode.RELEASE in modes


def test_the_figure_draws_the_logged_signals(log: Path) -> None:
    run = read_run(log)
    fig = signal_figure(run)
    forces, size = fig.axes
    lines = {line.get_label(): line for line in forces.get_lines()}
    t = run.time_s - run.time_s[0]
    for label, name in [("mean normal force", "normal_hat_n"), ("f_min", "f_min_n"),
                        ("f_max", "f_max_n"), ("mean tangential force", "tangential_hat_n")]:
        x, y = lines[label].get_data()
        assert np.array_equal(np.asarray(x), t) and np.array_equal(np.asarray(y),
                                                                    run.array(name))
    (grasp,) = size.get_lines()
    assert np.allclose(np.asarray(grasp.get_ydata()), 1000 * run.array("grasp_size_m"))
    spans = _mode_spans(t, run.modes)
    assert [m for _, _, m in spans] == [Mode.OPEN, Mode.GRASP, Mode.RELEASE]
    assert len(forces.patches) == len(size.patches) == len(spans)
    assert spans[0][0] == 0.0 and spans[-1][1] > t[-1]


def test_per_finger_draws_each_fingers_normal_force_beside_the_mean(log: Path) -> None:
    run = read_run(log)
    t = run.time_s - run.time_s[0]
    plain = {line.get_label() for line in signal_figure(run).axes[0].get_lines()}
    assert not any(str(label).endswith(" normal force") and label != "mean normal force"
                   for label in plain)
    forces = signal_figure(run, per_finger=True).axes[0]
    lines = {line.get_label(): line for line in forces.get_lines()}
    assert "mean normal force" in lines
    normals = run.array("normal_n")
    for i, finger in enumerate(FINGERS):
        x, y = lines[f"{finger} normal force"].get_data()
        assert np.array_equal(np.asarray(x), t) and np.array_equal(np.asarray(y), normals[:, i])
    assert normals[:, 0].max() > normals[:, 4].max() > 0  # five different lines, not one
    legend = forces.get_legend()
    assert legend is not None
    labels = [text.get_text() for text in legend.get_texts()]
    assert [f"{finger} normal force" for finger in FINGERS] == labels[:5]


def test_rh8d_plot_per_finger_writes_its_png(log: Path, tmp_path: Path) -> None:
    out, plain = tmp_path / "fingers.png", tmp_path / "plain.png"
    assert main(["plot", str(log), "--per-finger", "-o", str(out)]) == 0
    assert main(["plot", str(log), "-o", str(plain)]) == 0
    for finger_colour in FINGER_COLOURS:  # each finger's colour is drawn, only with the option
        rgb = np.array(to_rgb(finger_colour))
        assert (np.abs(imread(out)[..., :3] - rgb).max(axis=-1) < 0.02).sum() > 30
        assert (np.abs(imread(plain)[..., :3] - rgb).max(axis=-1) < 0.02).sum() < 10


def test_mode_spans_cover_every_cycle_without_gaps() -> None:
    t = np.arange(7) * 0.5
    modes = (Mode.OPEN, Mode.OPEN, Mode.GRASP, Mode.OPEN, Mode.OPEN, Mode.OPEN, Mode.RELEASE)
    spans = _mode_spans(t, modes)
    assert spans == [(0.0, 1.0, Mode.OPEN), (1.0, 1.5, Mode.GRASP), (1.5, 3.0, Mode.OPEN),
                     (3.0, 3.5, Mode.RELEASE)]


def test_rh8d_plot_writes_a_png(log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                ) -> None:
    out = tmp_path / "figure.png"
    assert main(["plot", str(log), "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = imread(out)
    assert image.shape[0] > 400 and image.shape[1] > 700
    grasp_shade = np.array([int(MODE_COLOURS[Mode.GRASP][i:i + 2], 16) / 255 for i in (1, 3, 5)])
    assert (np.abs(image[..., :3] - grasp_shade).max(axis=-1) < 0.01).sum() > 1000


def test_rh8d_plot_defaults_to_a_png_beside_the_log(log: Path) -> None:
    assert main(["plot", str(log)]) == 0
    assert log.with_suffix(".png").is_file()


def test_rh8d_plot_reports_a_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "junk.mcap").write_text("not a log")
    assert main(["plot", str(tmp_path / "junk.mcap")]) == 1
    assert "not an MCAP file" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.mcap")]) == 1


@pytest.mark.parametrize("enabled", [True, False])
def test_the_collector_is_paused_inside_and_left_as_it_was(enabled: bool) -> None:
    was = gc.isenabled()
    try:
        gc.enable() if enabled else gc.disable()
        with gc_paused():
            assert not gc.isenabled()
        assert gc.isenabled() is enabled
        with pytest.raises(RuntimeError), gc_paused():
            raise RuntimeError("the figure failed")
        assert gc.isenabled() is enabled
    finally:
        gc.enable() if was else gc.disable()


def test_the_figure_is_drawn_with_the_collector_paused(log: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever matplotlib's savefig does runs without automatic collections, and the
    collector is on again after."""
    from matplotlib.figure import Figure

    seen: list[bool] = []
    savefig = Figure.savefig

    def spy(self: Figure, *args: Any, **kwargs: Any) -> None:
        seen.append(gc.isenabled())
        savefig(self, *args, **kwargs)
    monkeypatch.setattr(Figure, "savefig", spy)
    assert gc.isenabled()
    plot_run(log, tmp_path / "run.png")
    assert seen == [False] and gc.isenabled()
    assert imread(tmp_path / "run.png").shape[:2] == (660, 1080)
