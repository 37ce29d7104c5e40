"""The shipped sweep: its table, failures and the README's sweep figures are its CSV's.

``docs/images/sweep.csv`` is what ``rh8d sweep --out docs/images`` wrote; the Markdown files
beside it must be what the sweep's report renders from it, and every figure of the README's
sweep table must be computed from it, so that neither can drift from the runs.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from experiments import sweep_report, sweep_table
from experiments.sweep_report import is_trip, tally
from handsim.objects import CATALOG

ROOT = Path(__file__).resolve().parent.parent
IMAGES = ROOT / "docs" / "images"
#: The README's names of the sweep's controllers.
README_NAMES = {"synergy": "synergy", "paper": "paper's law",
                "open_loop_loose": "open loop, 2 mm loose",
                "open_loop_tight": "open loop, 15 mm tight",
                "per_finger": "per-finger force control"}
#: The paper's four objects (docs/OBJECTS.md).
PAPER_OBJECTS = {"bottle", "chips_can", "foam_brick", "plastic_cup"}


@pytest.fixture(scope="module")
def rows() -> list[sweep_table.Row]:
    return sweep_table.read_csv(IMAGES / "sweep.csv")


def test_the_shipped_tables_are_what_the_report_renders_from_the_csv(
        rows: list[sweep_table.Row]) -> None:
    assert (IMAGES / "sweep_table.md").read_text() == sweep_report.table_markdown(rows)
    assert (IMAGES / "sweep_failures.md").read_text() == sweep_report.failures_markdown(rows)


def test_the_shipped_sweep_covers_the_whole_catalog_with_every_controller(
        rows: list[sweep_table.Row]) -> None:
    assert {r["object"] for r in rows} == set(CATALOG)
    assert {r["controller"] for r in rows} == set(README_NAMES)
    assert len({sweep_table.key(r) for r in rows}) == len(rows)


def _readme_row(name: str) -> list[str]:
    text = (ROOT / "README.md").read_text()
    match = re.search(rf"^\| {re.escape(name)} \|(.*)\|$", text, re.MULTILINE)
    assert match, f"no row for {name!r} in the README's sweep table"
    return [cell.strip() for cell in match.group(1).split("|")]


@pytest.mark.parametrize("controller", sorted(README_NAMES))
def test_the_readme_s_sweep_row_is_computed_from_the_csv(
        rows: list[sweep_table.Row], controller: str) -> None:
    mine = [r for r in rows if r["controller"] == controller]
    every, paper = tally(mine), tally([r for r in mine if r["object"] in PAPER_OBJECTS])
    peaks = sweep_report.table_markdown(mine).splitlines()[-3].split("|")[2].strip()
    expected = [
        f"{every.rate:.0%} ({every}) / {paper.rate:.0%} ({paper})".replace("%", " %"),
        str(sum(bool(r["crushed"]) for r in mine)),
        str(sum(map(is_trip, mine))),
        f"{peaks} N",
    ]
    assert _readme_row(README_NAMES[controller]) == expected
