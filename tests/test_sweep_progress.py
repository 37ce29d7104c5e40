# The sweep's progress bar: tqdm's or the text line on stderr, only where it is asked for.
"""Runs that return at once (no physics) stand in for the sweep's runs: what is checked is
the bar, which ``rh8d sweep --progress`` chooses (``auto``: only on a terminal)."""

from __future__ import annotations

import dataclasses
import io
import os
import sys
from functools import partial
from pathlib import Path

import pytest

from experiments import sweep
from experiments.command import main
from experiments.outcome import Outcome

CASES = sweep.cases(["foam_brick"], frictions=(), controllers=("synergy", "paper"))


def quick(case: sweep.Case, out_dir: Path) -> Outcome:
    """A run that returns at once; the paper's fails."""
    error = "boom" if case.controller == "paper" else ""
    return dataclasses.replace(sweep.failed(case, error), wall_s=0.0)


def run(tmp_path: Path, stream: io.StringIO | None, style: sweep.BarStyle) -> None:
    sweep.run_sweep(CASES, tmp_path, stream, runner=partial(sweep.in_process, run=quick),
                    style=style)


def test_the_tqdm_bar_counts_the_runs_and_the_failures(tmp_path: Path) -> None:
    out = io.StringIO()
    run(tmp_path, out, "tqdm")
    final = out.getvalue().split("\r")[-1]
    count = len(CASES)
    assert f"{count}/{count}" in final and "run" in final and final.endswith("\n")
    assert f"{count // 2} failed" in final and "#" * 30 not in out.getvalue()


def test_the_text_bar_and_no_stream_drawing_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = io.StringIO()
    run(tmp_path, out, "plain")
    final = out.getvalue().split("\r")[-1]
    assert f"[{'#' * 30}] {len(CASES)}/{len(CASES)} " in final and final.endswith("\n")
    run(tmp_path, None, "tqdm")
    assert capsys.readouterr().err == ""


def test_auto_draws_only_on_a_terminal_and_tqdm_only_when_installed(
        monkeypatch: pytest.MonkeyPatch) -> None:
    leader, follower = os.openpty()
    with os.fdopen(follower, "w") as terminal:
        assert sweep.choose_progress("auto", terminal) == (terminal, "tqdm")
        file = io.StringIO()
        assert sweep.choose_progress("auto", file) == (None, "plain")  # a log or a pipe
        assert sweep.choose_progress("plain", terminal) == (terminal, "plain")
        assert sweep.choose_progress("tqdm", file) == (file, "tqdm")
        assert sweep.choose_progress("none", terminal) == (None, "plain")
        monkeypatch.setitem(sys.modules, "tqdm", None)  # tqdm not installed
        assert sweep.choose_progress("auto", terminal) == (terminal, "plain")
        with pytest.raises(ValueError, match=r"rh8d-sdk\[progress\]"):
            sweep.choose_progress("tqdm", terminal)
    os.close(leader)


def test_progress_tqdm_without_tqdm_is_one_usage_line_and_runs_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "tqdm", None)
    assert main(["sweep", "--objects", "foam_brick", "--progress", "tqdm", "--out",
                 str(tmp_path / "sweep")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == ("rh8d sweep: error: --progress tqdm needs tqdm: pip install "
                    "'rh8d-sdk[progress]'")
    assert not (tmp_path / "sweep").exists()
