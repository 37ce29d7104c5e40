"""The README's status table is what ``rh8d report`` makes of the five experiments' outcomes.

The slow test runs the five experiments once, for real, and compares the table between the
README's markers with :func:`experiments.report.status_table` of their outcomes, at the
precision the table prints; the fast ones check the same against the outcomes that
``tests/test_outcomes_unchanged.py`` pins, and the command's reading, writing and refusals.
Regenerate the table with ``rh8d report --write README.md``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from experiments.outcome import Outcome
from experiments.report import (
    BEGIN,
    END,
    ROWS,
    outcome_from_json,
    status_table,
    table_in,
)
from tests.test_outcomes_unchanged import PINNED

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
RH8D = [sys.executable, "-m", "experiments.command"]


def pinned(name: str, **changes: Any) -> dict[str, Any]:
    """The pinned outcome of ``name`` as its program's ``--json`` prints it, with changes."""
    return {**PINNED[name], "wall_s": 9.9, "log": "", "plot": "", **changes}


def outcomes(**changed: dict[str, Any]) -> dict[str, Outcome]:
    return {name: outcome_from_json(json.dumps(changed.get(name, pinned(name))), name)
            for name in ROWS}


def report(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*RH8D, "report", *args], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)


def write_outcomes(directory: Path) -> None:
    for name in ROWS:
        (directory / f"{name}.json").write_text(json.dumps(pinned(name), indent=2))


@pytest.mark.slow
def test_the_readme_table_is_the_report_of_the_five_experiments_run_now(
    experiment_outcomes: dict[str, Outcome],
) -> None:
    assert table_in(README.read_text()) == status_table(experiment_outcomes)


def test_the_readme_table_is_the_report_of_the_pinned_outcomes() -> None:
    assert table_in(README.read_text()) == status_table(outcomes())


def test_each_figure_comes_from_its_outcome_at_the_printed_precision() -> None:
    base = status_table(outcomes()).splitlines()
    moved = status_table(outcomes(
        rotate_and_place=pinned("rotate_and_place", slip_mm=6.04, peak_normal_n=5.46),
        add_weight=pinned("add_weight", details={**PINNED["add_weight"]["details"],
                                                 "size_after_step3_mm": 78.50000000000001,
                                                 "tightened_steps": 2}),
    )).splitlines()
    assert [i for i, (a, b) in enumerate(zip(base, moved, strict=True)) if a != b] == [3, 6]
    assert "slip 6.0 mm, peak 5.5 N" in moved[3] and moved[3].endswith("| **not met** |")
    assert "78.2 → 78.5 mm, 2 of the 3 lots tightened it" in moved[6]
    assert "lifted 92 mm, carried 25 cm, slip 0.1 mm, peak 10.0 N, let go 0.44 s" in base[2]


def test_write_replaces_only_the_table_between_the_markers(tmp_path: Path) -> None:
    write_outcomes(tmp_path)
    page = tmp_path / "PAGE.md"
    before, after = "# Title\n\ntext **Status:**\n\n", "\n\nMore text.\n"
    page.write_text(f"{before}{BEGIN}\n| old | table |\n{END}{after}")
    result = report("--from", str(tmp_path), "--write", str(page))
    assert result.returncode == 0, result.stderr
    table = status_table(outcomes())
    assert result.stdout == table + "\n"
    assert page.read_text() == f"{before}{BEGIN}\n{table}\n{END}{after}"
    assert result.stderr == f"rh8d report: {page}: status table updated\n"
    again = report("--from", str(tmp_path), "--write", str(page))
    assert again.stderr == f"rh8d report: {page}: status table already up to date\n"


def test_a_page_without_its_markers_is_one_line_and_left_alone(tmp_path: Path) -> None:
    write_outcomes(tmp_path)
    page = tmp_path / "PAGE.md"
    page.write_text(f"{BEGIN}\n| table |\n{BEGIN}\n")
    result = report("--from", str(tmp_path), "--write", str(page))
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr == (f"rh8d report: {page}: needs exactly one {BEGIN} and one {END} "
                             f"line around the status table\n")
    assert page.read_text() == f"{BEGIN}\n| table |\n{BEGIN}\n"


def test_a_missing_or_broken_outcome_file_is_one_line_that_says_how_to_write_it(
        tmp_path: Path) -> None:
    write_outcomes(tmp_path)
    (tmp_path / "handover.json").unlink()
    result = report("--from", str(tmp_path))
    missing = tmp_path / "handover.json"
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr == (f"rh8d report: {missing}: missing (write it with python "
                             f"examples/handover.py --json > {missing})\n")
    missing.write_text("{}\nhandover [OK]: chips_can ...\n")
    result = report("--from", str(tmp_path))
    assert result.returncode == 1
    assert result.stderr.startswith(f"rh8d report: {missing}: not one JSON document (")
    missing.write_text(json.dumps({"experiment": "handover"}))
    result = report("--from", str(tmp_path))
    assert result.stderr == f"rh8d report: {missing}: not an outcome (no 'object')\n"


def test_null_figures_read_back_as_nan() -> None:
    outcome = outcome_from_json(json.dumps(pinned("handover", slip_mm=None)), "handover")
    assert outcome.slip_mm != outcome.slip_mm and outcome.lift_mm == PINNED["handover"]["lift_mm"]
