"""The sweep's report from a small table written and read back by the sweep's own CSV code:
the success table's counts, one cause per failed run (each kind from a row of its own, and
for any run the outcome can describe), the heatmap, well-formed Markdown, and
``rh8d sweep --report-only`` (no physics anywhere)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments import sweep, sweep_report, sweep_table
from experiments.command import main as rh8d_main
from experiments.outcome import SLIP_LIMIT_MM, Outcome
from handsim import objects

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TRIP = ("LoopStopped: grasp loop stopped, hand holds its last posture: hardware error "
        "registers {'wrist_rotation': 32, 'thumb_adduction': 32}")
ALERT = ("HardwareAlert: hardware alert on servo 35 (index_flexion): overload (hardware "
         "error 0x20); clear it with RH8D.clear_errors() once the cause is gone")


def outcome(name: str, controller: str, friction: float, **figures: object) -> Outcome:
    """A run that was held, placed and slipped 1 mm, but for ``figures``."""
    fields: dict[str, object] = {
        "lifted": True, "lift_mm": 100.0, "slip_mm": 1.0, "dropped": False,
        "peak_normal_n": 2.0, "mean_normal_n": 1.0, "released": True,
        "release_delay_s": 0.2, "early_release": False, "crushed": False, **figures}
    return Outcome(experiment="pick_and_place", object=name, grasp_type="tripod",
                   controller=controller, wall_s=1.0, sim_s=10.0, friction=friction,
                   mass_kg=objects.get(name).mass_kg, **fields)  # type: ignore[arg-type]


def row_of(result: Outcome) -> sweep_table.Row:
    case = sweep.Case(result.object, result.grasp_type, result.friction, result.controller)
    return sweep.row(case, result)


#: One run per kind of cause (and two successes), with the cause the report must give.
RUNS: list[tuple[Outcome, str | None]] = [
    (outcome("bottle", "synergy", 0.5), None),
    (outcome("bottle", "paper", 0.5, slip_mm=7.25), "slipped 7.2 mm"),
    (outcome("bottle", "synergy", 0.8, peak_normal_n=3.5), None),
    (outcome("paper_cup", "synergy", 0.6, peak_normal_n=2.17, crushed=True),
     "crushed (peak 2.17 N > limit 1.2 N)"),
    (outcome("cotton_ball", "synergy", 0.9, peak_normal_n=13.97, crushed=True, released=False,
             release_delay_s=math.nan, error=TRIP),
     "servo trip (wrist_rotation, thumb_adduction)"),
    (outcome("cotton_ball", "paper", 0.9, error=ALERT), "servo trip (index_flexion)"),
    (outcome("apple", "synergy", 0.6, lifted=False, lift_mm=-0.01, dropped=True,
             released=False, release_delay_s=math.nan), "dropped during lift"),
    (outcome("apple", "paper", 0.6, lifted=False, lift_mm=2.0, released=False,
             release_delay_s=math.nan), "never lifted"),
    (outcome("chips_can", "paper", 0.5, lifted=False, lift_mm=104.5, dropped=True,
             released=False, release_delay_s=math.nan), "dropped in transport"),
    (outcome("chips_can", "synergy", 0.5, released=False, early_release=True, dropped=True,
             lifted=False, release_delay_s=math.nan), "released early"),
    (outcome("marker", "synergy", 0.3, released=False, release_delay_s=math.nan),
     "not released at the support"),
    (sweep.failed(sweep.Case("marker", "pinch", 0.3, "paper"),
                  "worker died | exit code -9"), "stopped: worker died | exit code -9"),
]


@pytest.fixture
def table(tmp_path: Path) -> list[sweep_table.Row]:
    """The runs written as the sweep writes its table and read back as the report reads it."""
    sweep_table.write_csv([row_of(result) for result, _ in RUNS], tmp_path / "sweep.csv")
    return sweep_table.read_csv(tmp_path / "sweep.csv")


def test_each_kind_of_failure_has_its_cause(table: list[sweep_table.Row]) -> None:
    causes = [sweep_report.cause(row) for row in table]
    assert [c and c.text for c in causes] == [expected for _, expected in RUNS]
    assert sweep_report.cause_counts(table) == {
        "servo trip": 2, "stopped": 1, "crushed": 1, "dropped during lift": 1,
        "never lifted": 1, "released early": 1, "dropped in transport": 1,
        "not released at the support": 1, "slipped": 1}


def cells(markdown: str) -> list[list[str]]:
    """Every table row's cells (the rules left out, ``\\|`` unescaped), the Markdown checked
    to be well-formed: each table set off by blank lines, a header, a rule of ``---`` or
    ``---:`` per column, rows as wide as the header, each line opening and closing a cell."""
    lines = ["", *markdown.splitlines(), ""]
    found: list[list[str]] = []
    i = 0
    while i < len(lines):
        if not lines[i].startswith("|"):
            i += 1
            continue
        assert lines[i - 1] == "", f"no blank line before the table at {lines[i]!r}"
        end = i
        while lines[end].startswith("|"):
            end += 1
        assert lines[end] == "", f"no blank line after the table at {lines[i]!r}"
        block = [[p.strip().replace("\\|", "|")
                  for p in re.split(r"(?<!\\)\|", line)[1:-1]] for line in lines[i:end]]
        assert all(line.endswith("|") for line in lines[i:end])
        assert len(block) >= 2 and all(re.fullmatch(r"-{3}:?", p) for p in block[1])
        assert {len(row) for row in block} == {len(block[0])}, "a row not as wide as the header"
        found += [block[0], *block[2:]]
        i = end
    return found


def test_table_counts_successes_per_object_and_controller(
        table: list[sweep_table.Row]) -> None:
    markdown = sweep_report.table_markdown(table)
    assert markdown.startswith("# Pick and place sweep, 12 runs")
    grid = {row[0]: dict(zip(cells(markdown)[0][1:], row[1:], strict=True))
            for row in cells(markdown)[1:]}
    assert list(grid) == ["apple", "bottle", "chips_can", "cotton_ball", "marker", "paper_cup",
                          "**total**", "crushes", "servo trips", "other stops", "drops",
                          "early releases", "median peak normal force (N)"]
    assert grid["bottle"] == {"synergy": "2/2", "paper": "0/1"}
    assert grid["cotton_ball"] == {"synergy": "0/1", "paper": "0/1"}
    assert grid["paper_cup"] == {"synergy": "0/1", "paper": "-"}  # no run of that pair
    assert grid["**total**"] == {"synergy": "**2/7 (29%)**", "paper": "**0/5 (0%)**"}
    assert grid["crushes"] == {"synergy": "2", "paper": "0"}
    assert grid["servo trips"] == {"synergy": "1", "paper": "1"}
    assert grid["other stops"] == {"synergy": "0", "paper": "1"}
    # The failed run (no outcome) says dropped, but it ended on an error: not a drop.
    assert grid["drops"] == {"synergy": "2", "paper": "1"}
    assert grid["early releases"] == {"synergy": "1", "paper": "0"}
    # synergy's peaks 2, 3.5, 2.17, 13.97, 2, 2, 2; paper's 2 (x4) and the failed run's nan.
    assert grid["median peak normal force (N)"] == {"synergy": "2.00", "paper": "2.00"}


def test_failures_list_every_failed_run_with_its_cause(table: list[sweep_table.Row]) -> None:
    markdown = sweep_report.failures_markdown(table)
    assert markdown.startswith("# Failed runs: 10 of 12\n")
    rows = cells(markdown)
    counts = rows[:rows.index(["object", "grasp", "friction", "controller", "cause"])]
    assert counts[0] == ["cause", "runs"]
    assert {kind: int(n) for kind, n in counts[1:]} == sweep_report.cause_counts(table)
    listed = rows[len(counts) + 1:]
    assert listed == [[str(r.object), r.grasp_type, f"{r.friction:g}", r.controller, text]
                      for r, text in RUNS if text is not None]
    assert "worker died \\| exit code -9" in markdown  # a | in a cause is escaped


def test_heatmap_is_a_png(table: list[sweep_table.Row], tmp_path: Path) -> None:
    path = sweep_report.heatmap(table, tmp_path / "map.png")
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 300 and height > 200


def test_the_printed_report_is_the_table_then_the_count_per_cause(
        table: list[sweep_table.Row]) -> None:
    text = sweep_report.printed(table)
    assert text.startswith(sweep_report.table_markdown(table))
    assert text.splitlines()[-10:] == [
        "failed runs: 10 of 12", "     2  servo trip", "     1  stopped", "     1  crushed",
        "     1  dropped during lift", "     1  never lifted", "     1  released early",
        "     1  dropped in transport", "     1  not released at the support",
        "     1  slipped"]


# Any run the outcome can describe: a failed one has exactly one cause, and it is true of
# the row; a successful one has none.

ERRORS = st.sampled_from(["", "", "", TRIP, ALERT, "ArmError: the arm could not reach"])
FIGURES = st.floats(-10.0, 300.0) | st.just(math.nan)


@st.composite
def outcomes(draw: st.DrawFn) -> Outcome:
    name = draw(st.sampled_from(sorted(objects.CATALOG)))
    spec = objects.get(name)
    peak = draw(st.floats(0.0, 3.0 * spec.crush_limit_n) | st.just(math.nan))
    return outcome(
        name, draw(st.sampled_from(sweep.CONTROLLERS)), draw(st.sampled_from([0.4, 0.8])),
        lifted=draw(st.booleans()), lift_mm=draw(FIGURES), slip_mm=draw(FIGURES),
        dropped=draw(st.booleans()), peak_normal_n=peak, released=draw(st.booleans()),
        early_release=draw(st.booleans()), crushed=peak > spec.crush_limit_n,
        error=draw(ERRORS))


def true_of(row: sweep_table.Row, kind: str) -> bool:
    """What the row shows when ``kind`` is its cause."""
    error = str(row["error"])
    shows = {
        "servo trip": "hardware error" in error,
        "stopped": bool(error) and "hardware error" not in error,
        "crushed": bool(row["crushed"]),
        "dropped during lift": bool(row["dropped"]) and not row["lifted"],
        "never lifted": not row["lifted"] and not row["dropped"],
        "released early": bool(row["early_release"]),
        "dropped in transport": bool(row["dropped"]),
        "not released at the support": not row["released"],
        "slipped": float(str(row["slip_mm"])) >= SLIP_LIMIT_MM,
    }
    return shows[kind]


@given(outcomes())
def test_a_failed_run_has_exactly_one_cause_a_successful_one_none(result: Outcome) -> None:
    row = row_of(result)
    found = sweep_report.cause(row)
    if result.success:
        assert found is None
        return
    assert found is not None and found.kind in sweep_report.KINDS
    assert found.kind != sweep_report.UNEXPLAINED, "a failure the row shows goes unexplained"
    assert true_of(row, found.kind), (found, row)
    assert sweep_report.failures([row]) == [(row, found)]
    if found.kind == "servo trip":
        joints = re.findall(r"'(\w+)': \d+|servo \d+ \((\w+)\)", str(row["error"]))
        assert found.text == f"servo trip ({', '.join(a or b for a, b in joints)})"


@given(st.lists(outcomes(), max_size=12))
def test_counts_add_up(results: list[Outcome]) -> None:
    rows = [row_of(r) for r in results]
    markdown = sweep_report.table_markdown(rows)
    if not rows:
        return
    header, *body = cells(markdown)
    total = next(line for line in body if line[0] == "**total**")
    for column, controller in enumerate(header[1:], start=1):
        mine = [r for r in results if r.controller == controller]
        k = sum(r.success for r in mine)
        assert total[column].startswith(f"**{k}/{len(mine)} (")
        per_object = [line[column] for line in body[:body.index(total)] if line[column] != "-"]
        assert sum(int(cell.split("/")[1]) for cell in per_object) == len(mine)
    assert sum(sweep_report.cause_counts(rows).values()) == sum(not r.success for r in results)


# The command: rebuild the report from a table, nothing run; bad input is one usage line.

def test_report_only_rebuilds_the_report_from_the_table(
        table: list[sweep_table.Row], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert rh8d_main(["sweep", "--report-only", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert sweep_report.printed(table) in out
    assert out.splitlines()[-3:] == [str(tmp_path / name) for name in (
        sweep_report.TABLE, sweep_report.HEATMAP, sweep_report.FAILURES)]
    assert (tmp_path / sweep_report.TABLE).read_text() == sweep_report.table_markdown(table)
    assert (tmp_path / sweep_report.FAILURES).read_text() == \
        sweep_report.failures_markdown(table)
    assert (tmp_path / sweep_report.HEATMAP).read_bytes()[:8] == PNG_MAGIC
    assert not (tmp_path / "runs").exists() and not (tmp_path / "sweep.png").exists()
    # The table itself named instead of its folder: the same report.
    assert rh8d_main(["sweep", "--report-only", str(tmp_path / "sweep.csv")]) == 0
    assert capsys.readouterr().out == out


@pytest.mark.parametrize(("argv", "says"), [
    (["--report-only", "{missing}"], "no sweep table at"),
    (["--report-only", "{png}"], "not a sweep table (not UTF-8 text)"),
    (["--report-only", "{foreign}"], "is not a sweep table: its columns"),
    (["--report-only", "{empty}"], "holds no complete row"),
    (["--report-only", "{dir}", "--objects", "apple", "--resume"],
     "runs nothing, so --objects, --resume cannot apply"),
])
def test_report_only_refuses_bad_input_in_one_line(
        argv: list[str], says: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    sweep_table.write_csv([row_of(result) for result, _ in RUNS], tmp_path / "sweep.csv")
    (tmp_path / "map.png").write_bytes(PNG_MAGIC + bytes(range(128, 256)))
    (tmp_path / "foreign.csv").write_text("object,grasp\napple,tripod\n")
    sweep_table.write_csv([], tmp_path / "empty.csv")
    paths = {"missing": tmp_path / "nowhere", "png": tmp_path / "map.png",
             "foreign": tmp_path / "foreign.csv", "empty": tmp_path / "empty.csv",
             "dir": tmp_path}
    assert rh8d_main(["sweep", *(a.format(**paths) for a in argv)]) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.splitlines()
    assert captured.out == ""
    assert line.startswith("rh8d sweep: error: argument --report-only: ") and says in line
    assert not (tmp_path / sweep_report.TABLE).exists()


def test_columns_follow_the_sweep_and_rows_the_names_whatever_order_the_table_is_in() -> None:
    rows = [row_of(outcome(name, controller, 0.5)) for name, controller in (
        ("marker", "mine"), ("marker", "paper"), ("apple", "synergy"), ("bottle", "paper"))]
    header, *body = cells(sweep_report.table_markdown(rows))
    assert header == ["object", "synergy", "paper", "mine"]
    assert [line[0] for line in body[:3]] == ["apple", "bottle", "marker"]
