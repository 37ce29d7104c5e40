"""The sweep's cases, its table (written row by row, read back typed, in case order at the
end) and a tiny sweep on the virtual hand with the baselines beside the controller."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments import sweep, sweep_table
from experiments.command import main as rh8d_main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_cases_cover_every_suitable_grasp_friction_and_controller() -> None:
    selected = sweep.cases(["foam_brick", "marker"], frictions=(0.4,))
    # foam brick: pinch and tripod at 0.4 and its own 1.0; marker: pinch and lateral
    # tripod at 0.4 and its own 0.3; each with all four controllers.
    assert len(selected) == (2 * 2 + 2 * 2) * len(sweep.CONTROLLERS)
    assert {c.grasp_type for c in selected if c.object == "marker"} == {"pinch",
                                                                      "lateral_tripod"}
    assert {c.friction for c in selected if c.object == "foam_brick"} == {0.4, 1.0}
    with pytest.raises(KeyError, match="catalog has"):
        sweep.cases(["piano"])


def test_sweep_refuses_an_unknown_controller(capsys: pytest.CaptureFixture[str]) -> None:
    assert rh8d_main(["sweep", "--objects", "foam_brick", "--controllers", "magic"]) == 2
    assert "magic" in capsys.readouterr().err


@pytest.mark.slow
def test_tiny_sweep_writes_the_table_and_chart_with_the_baselines(tmp_path: Path) -> None:
    selected = [c for c in sweep.cases(["foam_brick", "tennis_ball"], frictions=())
                if c.grasp_type == "pinch"]
    progress = io.StringIO()
    rows = sweep.run_sweep(selected, tmp_path, stream=progress)
    final = progress.getvalue().split("\r")[-1]
    assert f"] {len(selected)}/{len(selected)} " in final and "#" * 30 in final
    with (tmp_path / "sweep.csv").open() as f:
        table = list(csv.DictReader(f))
    assert tuple(table[0]) == sweep.COLUMNS
    assert len(table) == len(selected) == len(rows)
    assert {r["controller"] for r in table} == set(sweep.CONTROLLERS)
    assert {r["object"] for r in table} == {"foam_brick", "tennis_ball"}
    assert (tmp_path / "sweep.png").read_bytes()[:8] == PNG_MAGIC
    summary = sweep.summarize(rows)
    assert set(summary) == set(sweep.CONTROLLERS)
    for figures in summary.values():
        assert 0.0 <= figures["success_rate"] <= figures["held_rate"] <= 1.0
    # Squeezing to 15 mm under the width presses harder than touching it.
    tight = {r["object"]: float(str(r["peak_normal_n"])) for r in rows
             if r["controller"] == "open_loop_tight"}
    loose = {r["object"]: float(str(r["peak_normal_n"])) for r in rows
             if r["controller"] == "open_loop_loose"}
    assert all(tight[name] > loose[name] for name in tight)


# The table: what the sweep writes it reads back, typed, and a half-written last line is
# left out (a sweep killed while writing it).

#: Any one-line text (every row is one line: the sweep writes errors as one line).
TEXTS = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\r\n"),
                max_size=12)
NUMBERS = st.floats(allow_nan=True, allow_infinity=True) | st.just(0.028)


@st.composite
def table_rows(draw: st.DrawFn) -> dict[str, object]:
    row: dict[str, object] = {}
    for name in sweep.COLUMNS:
        if name in sweep_table.TEXT:
            row[name] = draw(TEXTS if name == "error" else TEXTS.filter(bool))
        elif name in sweep_table.FLAGS:
            row[name] = draw(st.booleans())
        else:
            row[name] = draw(NUMBERS)
    return row


def same(a: object, b: object) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and a != a and b != b)


def same_rows(a: list[dict[str, object]], b: list[dict[str, object]]) -> bool:
    return len(a) == len(b) and all(
        set(x) == set(y) and all(same(x[k], y[k]) for k in x) for x, y in zip(a, b, strict=True))


@given(st.lists(table_rows(), max_size=6), st.data())
@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_the_table_reads_back_what_was_written_and_drops_a_half_written_line(
        tmp_path: Path, rows: list[dict[str, object]], data: st.DataObject) -> None:
    path = tmp_path / "sweep.csv"
    sweep.write_csv(rows, path)
    assert same_rows(sweep_table.read_csv(path), rows)
    # Cut anywhere: what is read back is the rows written in full before the cut.
    text = path.read_bytes()
    cut = data.draw(st.integers(0, len(text)))
    path.write_bytes(text[:cut])
    kept = sweep_table.read_csv(path)
    complete = text[:cut].count(b"\n") - 1  # lines ended before the cut, less the header
    assert same_rows(kept, rows[:max(0, complete)])


def test_rows_are_appended_one_by_one_and_put_in_case_order_at_the_end(tmp_path: Path) -> None:
    selected = sweep.cases(["foam_brick"], frictions=())
    path = tmp_path / "sweep.csv"

    def backwards(todo: Sequence[sweep.Case], runs_dir: Path) -> Iterator[sweep.Finished]:
        for i, case in enumerate(reversed(todo)):
            # Each row is on disk as soon as the runner hands it over.
            assert len(sweep_table.read_csv(path)) == i
            yield sweep.Finished(case, sweep.row(case, sweep.failed(case, f"run {i}")))

    rows = sweep.run_sweep(selected, tmp_path, io.StringIO(), runner=backwards)
    assert [sweep_table.key(r) for r in rows] == [c.key for c in selected]
    assert same_rows(sweep_table.read_csv(path), rows)


def test_a_file_that_is_not_a_sweep_table_is_refused_for_resume(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "sweep.csv").write_text("name,score\nbob,3\n")
    assert rh8d_main(["sweep", "--objects", "foam_brick", "--resume", "--out",
                      str(tmp_path)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("rh8d sweep: error: argument --resume: ") and "sweep.csv" in line
    assert (tmp_path / "sweep.csv").read_text() == "name,score\nbob,3\n"  # left alone
