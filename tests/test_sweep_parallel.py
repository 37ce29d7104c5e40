"""The sweep on worker processes: a run whose worker crashes or hangs is a failed row and
the others go on, workers are replaced, ``--resume`` runs only what is missing, and the table
is the same on one worker and on two (physics, slow).

The runs that crash, hang or return at once are this module's own functions: a worker
imports them by name, as it does ``experiments.sweep.run_case``.
"""

from __future__ import annotations

import csv
import ctypes
import dataclasses
import io
import os
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest

from experiments import sweep, sweep_pool, sweep_table
from experiments.outcome import Outcome

FOAM_BRICK = sweep.cases(["foam_brick"], frictions=())  # 2 grasps, 1 friction, each controller


def _index(case: sweep.Case) -> int:
    return FOAM_BRICK.index(case)


def quick(case: sweep.Case, out_dir: Path) -> Outcome:
    """A run that returns at once, its lift the case's index (to see where its row went)."""
    return dataclasses.replace(sweep.failed(case, ""), lifted=True, lift_mm=float(_index(case)),
                               wall_s=0.0)


def faulty(case: sweep.Case, out_dir: Path) -> Outcome:
    """The pinch cases misbehave: the worker exits, segfaults or hangs; the rest are quick."""
    if case.grasp_type == "pinch":
        if case.controller == "open_loop_tight":
            os._exit(3)
        if case.controller == "open_loop_loose":
            ctypes.string_at(0)  # a null read: SIGSEGV
        if case.controller == "per_finger":
            time.sleep(600)
    return quick(case, out_dir)


def test_crashed_and_hung_runs_are_failed_rows_and_the_sweep_goes_on(tmp_path: Path) -> None:
    progress = io.StringIO()
    runner = partial(sweep_pool.run_pool, workers=2, run_timeout_s=5.0, run=faulty)
    started = time.perf_counter()
    rows = sweep.run_sweep(FOAM_BRICK, tmp_path, progress, runner=runner)
    assert time.perf_counter() - started < 60
    errors = {(r["grasp_type"], r["controller"]): r["error"] for r in rows}
    assert errors.pop(("pinch", "open_loop_tight")) == "the worker process exited with status 3"
    assert errors.pop(("pinch", "open_loop_loose")) == ("the worker process died of signal 11 "
                                                        "(SIGSEGV)")
    assert errors.pop(("pinch", "per_finger")) == ("timed out: no result after 5 s, worker "
                                                   "killed")
    assert set(errors.values()) == {""}  # the others ran, on fresh workers where needed
    # The table lists them in case order, the failures as not held.
    assert [r["lift_mm"] for r in rows if not r["error"]] == [
        float(i) for i, c in enumerate(FOAM_BRICK)
        if (c.grasp_type, c.controller) in errors]
    assert not any(r["held"] for r in rows if r["error"])
    count = len(FOAM_BRICK)
    assert f"{count}/{count}" in progress.getvalue().split("\r")[-1]
    assert "3 failed" in progress.getvalue()
    table = sweep_table.read_csv(tmp_path / "sweep.csv")
    assert [sweep_table.key(r) for r in table] == [c.key for c in FOAM_BRICK]


def test_each_worker_is_replaced_after_its_runs_and_reports_its_memory(tmp_path: Path) -> None:
    finished = list(sweep_pool.run_pool(FOAM_BRICK[:6], tmp_path, workers=1, run=quick,
                                        runs_per_worker=2))
    assert len(finished) == 6
    pids = [f.worker for f in finished]
    assert len(set(pids)) == 3 and pids == sorted(pids, key=pids.index)  # 2 runs each
    assert os.getpid() not in pids
    assert all(20 < f.peak_rss_mb < 2000 and 0 <= f.cpu_s < 5 for f in finished)


def test_the_default_is_a_worker_per_usable_core() -> None:
    assert sweep_pool.usable_cores() == len(os.sched_getaffinity(0))


def test_resume_runs_only_the_cases_missing_from_the_table(tmp_path: Path) -> None:
    full = sweep.run_sweep(FOAM_BRICK, tmp_path, io.StringIO(),
                           runner=partial(sweep.in_process, run=quick))
    path = tmp_path / "sweep.csv"
    table = path.read_bytes()
    lines = table.splitlines(keepends=True)
    # Killed after its fifth row, halfway through writing the sixth.
    path.write_bytes(b"".join(lines[:6]) + lines[6][:20])
    ran: list[sweep.Case] = []

    def recorded(case: sweep.Case, out_dir: Path) -> Outcome:
        ran.append(case)
        return quick(case, out_dir)

    progress = io.StringIO()
    resumed = sweep.run_sweep(FOAM_BRICK, tmp_path, progress, resume=True,
                              runner=partial(sweep.in_process, run=recorded))
    assert ran == FOAM_BRICK[5:]
    assert progress.getvalue().split("\r")[1].startswith(
        f"[{'#' * round(30 * 5 / len(FOAM_BRICK))}.")  # it starts at 5 done
    assert path.read_bytes() == table and len(resumed) == len(full)
    # Resuming a finished sweep runs nothing.
    ran.clear()
    sweep.run_sweep(FOAM_BRICK, tmp_path, io.StringIO(), resume=True,
                    runner=partial(sweep.in_process, run=recorded))
    assert ran == [] and path.read_bytes() == table


#: Three of the controllers, for three real runs a sweep.
CLI_CONTROLLERS = ("synergy", "open_loop_tight", "per_finger")


def _sweep_cli(out: Path, *args: str) -> list[dict[str, str]]:
    result = subprocess.run(
        [sys.executable, "-m", "experiments.command", "sweep", "--objects", "cotton_ball",
         "--frictions", "0.9", "--controllers", *CLI_CONTROLLERS, "--out", str(out), *args],
        capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[-2:] == [str(out / "sweep.csv"), str(out / "sweep.png")]
    with (out / "sweep.csv").open() as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_one_worker_and_two_give_the_same_table_but_for_the_wall_times(tmp_path: Path) -> None:
    one = _sweep_cli(tmp_path / "one", "--workers", "1")
    two = _sweep_cli(tmp_path / "two", "--workers", "2")
    # cotton ball: one grasp (pinch) at its own friction 0.9, three controllers.
    assert [(r["object"], r["controller"]) for r in one] == [
        ("cotton_ball", c) for c in CLI_CONTROLLERS]
    for a, b in zip(one, two, strict=True):
        assert float(a["wall_s"]) > 0 and float(b["wall_s"]) > 0
        del a["wall_s"], b["wall_s"]
    assert one == two
