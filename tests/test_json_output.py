"""Every program with ``--json`` prints exactly one JSON document on stdout, the rest on stderr.

Each program runs as a child process, as ``prog --json | jq .`` would run it, and the whole of
its stdout must parse as one document (``json.loads`` refuses a second one or a summary line:
"Extra data"); the human summary and the operator's prompts must be on stderr. The five
experiments share one command line (``experiments.cli``): one runs in the fast set, the other
four are slow.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from experiments.hardware import instructions
from handsim import VirtualHand

ROOT = Path(__file__).resolve().parent.parent
RH8D = [sys.executable, "-m", "experiments.command"]


def run(command: list[str], stdin: str | None = None,
        timeout: float = 240) -> tuple[subprocess.CompletedProcess[str], Any]:
    """Run ``command`` from the repository root; the result and its stdout as one document."""
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=ROOT,
                            input=stdin, stdin=None if stdin is not None else subprocess.DEVNULL)
    assert "Traceback" not in result.stderr, result.stderr
    return result, json.loads(result.stdout)


@pytest.mark.parametrize("name", [
    "pick_and_place",
    pytest.param("rotate_and_place", marks=pytest.mark.slow),
    pytest.param("handover", marks=pytest.mark.slow),
    pytest.param("pinch_handover", marks=pytest.mark.slow),
    pytest.param("add_weight", marks=pytest.mark.slow),
])
def test_an_experiment_prints_its_outcome_alone_and_the_summary_on_stderr(
        name: str, tmp_path: Path) -> None:
    result, outcome = run([sys.executable, f"examples/{name}.py", "--json",
                           "--out", str(tmp_path)])
    assert outcome["experiment"] == name
    assert result.returncode == (0 if outcome["success"] else 1)
    (summary,) = result.stderr.splitlines()
    assert summary.startswith(f"{name} [OK]: " if outcome["success"] else f"{name} [FAILED]: ")
    assert summary.endswith(f"; plot: {outcome['plot']}")


def test_a_real_hand_run_asks_the_operator_on_stderr(virtual_hand: VirtualHand,
                                                    tmp_path: Path) -> None:
    """The virtual hand without physics stands in for a real one, an operator on a terminal
    (a pty on stdin) presses Enter three times; what matters is where the instructions went."""
    assert virtual_hand.sensor_port is not None
    operator, terminal = os.openpty()
    try:
        os.write(operator, b"\n\n\n")
        result = subprocess.run([sys.executable, "examples/pick_and_place.py", "--json",
                                 "--port", virtual_hand.control_port,
                                 "--sensor-port", virtual_hand.sensor_port,
                                 "--out", str(tmp_path)],
                                capture_output=True, text=True, timeout=120, cwd=ROOT,
                                stdin=terminal)
    finally:
        os.close(terminal)
        os.close(operator)
    assert "Traceback" not in result.stderr, result.stderr
    outcome = json.loads(result.stdout)
    assert outcome["experiment"] == "pick_and_place" and outcome["lift_mm"] is None
    for step in instructions("pick_and_place", "bottle", "tripod"):
        assert f"{step} [Enter] " in result.stderr
    assert result.stderr.splitlines()[-1].split("[Enter] ")[-1].startswith("pick_and_place [")


def test_a_real_hand_run_without_a_terminal_says_what_it_needs(virtual_hand: VirtualHand,
                                                               tmp_path: Path) -> None:
    """Refused before the hand is touched: one usage line, exit 2, nothing on stdout."""
    assert virtual_hand.sensor_port is not None
    result = subprocess.run([sys.executable, "examples/pick_and_place.py", "--json",
                             "--port", virtual_hand.control_port,
                             "--sensor-port", virtual_hand.sensor_port, "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=120, cwd=ROOT,
                            stdin=subprocess.DEVNULL)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.splitlines() == [
        "pick_and_place.py: error: stdin is not a terminal: run it interactively or give "
        "--step-s S"]
    assert not (tmp_path / "pick_and_place.mcap").exists()


def test_doctor_of_a_healthy_hand_prints_one_document_and_nothing_else(
        virtual_hand: VirtualHand) -> None:
    assert virtual_hand.sensor_port is not None
    result, report = run([*RH8D, "doctor", "--json", "--pings", "20",
                          "--port", virtual_hand.control_port,
                          "--sensor-port", virtual_hand.sensor_port, "--sensor-seconds", "0.3"])
    assert result.returncode == 0 and report["healthy"] is True
    assert result.stderr == ""


def test_doctor_of_a_missing_port_prints_one_document_and_the_failure_on_stderr() -> None:
    result, report = run([*RH8D, "doctor", "--json", "--port", "/dev/nonexistent-rh8d"])
    assert result.returncode == 1 and report["healthy"] is False
    (line,) = result.stderr.splitlines()
    assert line.startswith("rh8d doctor: /dev/nonexistent-rh8d: ")


def test_the_soak_bench_prints_one_document() -> None:
    result, figures = run([sys.executable, "bench/bench_soak.py", "--json",
                           "--transactions", "200"])
    assert result.returncode == 0, result.stderr
    assert figures["transactions"] == 200 and figures["wrong_values"] == 0
    assert result.stderr == ""
