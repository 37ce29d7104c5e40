"""The sweep's report from its table alone: which objects each controller holds, and why each
failed run failed.

Built from ``sweep.csv``'s rows and nothing else (no run log): ``sweep_table.md``, the
held-and-placed successes per object and controller with a total row and each controller's
crushes, servo trips, drops, early releases and median peak force; ``sweep_heatmap.png``,
the same successes as colours; ``sweep_failures.md``, every failed run with its one cause
(:func:`cause`). ``rh8d sweep`` writes them when it ends, ``rh8d sweep --report-only DIR``
rebuilds them from a table already there.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from experiments.outcome import SLIP_LIMIT_MM
from experiments.runner import LIFT_M
from experiments.sweep_table import Row
from handsim import objects

TABLE = "sweep_table.md"
HEATMAP = "sweep_heatmap.png"
FAILURES = "sweep_failures.md"

#: The kinds of cause, in the order :func:`cause` tries them (the first the row shows wins).
SERVO_TRIP = "servo trip"
STOPPED = "stopped"
CRUSHED = "crushed"
DROPPED_IN_LIFT = "dropped during lift"
NEVER_LIFTED = "never lifted"
RELEASED_EARLY = "released early"
DROPPED_IN_TRANSPORT = "dropped in transport"
NOT_RELEASED = "not released at the support"
SLIPPED = "slipped"
UNEXPLAINED = "not a success, though no figure says why"
KINDS = (SERVO_TRIP, STOPPED, CRUSHED, DROPPED_IN_LIFT, NEVER_LIFTED, RELEASED_EARLY,
         DROPPED_IN_TRANSPORT, NOT_RELEASED, SLIPPED, UNEXPLAINED)

#: What a servo trip's error says (the grasp loop's check of the hardware-error registers,
#: or a driver's hardware alert).
TRIP_MARK = "hardware error"
#: The run rose with the hand when its lift ended this high, mm (the runner's ``lifted``).
LIFTED_MM = 500 * LIFT_M
_REGISTERS = re.compile(r"'([A-Za-z_]\w*)':\s*\d+")
_ALERT = re.compile(r"hardware alert on servo \d+ \((\w+)\)")


@dataclass(frozen=True)
class Cause:
    """Why a run failed: its kind (one of :data:`KINDS`) and the line the report shows."""

    kind: str
    text: str


def _flag(row: Row, name: str) -> bool:
    return bool(row.get(name))


def _number(row: Row, name: str) -> float:
    value = row.get(name)
    return float(value) if isinstance(value, int | float) else math.nan


def is_trip(row: Row) -> bool:
    """The run stopped on a servo's hardware error (its overload cut-off, for one)."""
    return TRIP_MARK in str(row.get("error") or "")


def tripped_joints(error: str) -> list[str]:
    """The joints whose hardware error stopped the run, as the error names them."""
    head, _, registers = error.partition("registers")
    joints = _REGISTERS.findall(registers) if registers else []
    return joints or _ALERT.findall(head)


def cause(row: Row) -> Cause | None:
    """Why the run of ``row`` failed, from the row alone; None if it succeeded.

    The first that the row shows of: a servo trip, any other error, a crush (peak force over
    the object's crush limit), lost in the lift (it did not rise with the hand: dropped
    during lift, or never lifted if not seen to drop), an early release, a drop in
    transport, no release at the support, slip over the acceptance."""
    if _flag(row, "success"):
        return None
    error = str(row.get("error") or "")
    if TRIP_MARK in error:
        joints = tripped_joints(error)
        return Cause(SERVO_TRIP, f"servo trip ({', '.join(joints) or 'joint not named'})")
    if error:
        return Cause(STOPPED, f"stopped: {error}")
    if _flag(row, "crushed"):
        spec = objects.CATALOG.get(str(row.get("object")))
        peak = f"peak {_number(row, 'peak_normal_n'):.2f} N"
        limit = f" > limit {spec.crush_limit_n:g} N" if spec is not None else ""
        return Cause(CRUSHED, f"crushed ({peak}{limit})")
    # A dropped run is never "lifted" in the outcome, so its lift height tells whether it
    # rose with the hand; a run not dropped rose only if the outcome says lifted.
    rose = _flag(row, "lifted") or (_flag(row, "dropped")
                                    and _number(row, "lift_mm") > LIFTED_MM)
    if not rose:
        if _flag(row, "dropped"):
            return Cause(DROPPED_IN_LIFT, DROPPED_IN_LIFT)
        return Cause(NEVER_LIFTED, NEVER_LIFTED)
    if _flag(row, "early_release"):
        return Cause(RELEASED_EARLY, RELEASED_EARLY)
    if _flag(row, "dropped"):
        return Cause(DROPPED_IN_TRANSPORT, DROPPED_IN_TRANSPORT)
    if not _flag(row, "released"):
        return Cause(NOT_RELEASED, NOT_RELEASED)
    slip = _number(row, "slip_mm")
    if slip >= SLIP_LIMIT_MM:
        return Cause(SLIPPED, f"slipped {slip:.1f} mm")
    return Cause(UNEXPLAINED, UNEXPLAINED)


def failures(rows: Sequence[Row]) -> list[tuple[Row, Cause]]:
    """Every failed run with its cause, in the table's order."""
    return [(row, c) for row in rows if (c := cause(row)) is not None]


def cause_counts(rows: Sequence[Row]) -> dict[str, int]:
    """How many failed runs each kind of cause explains, in :data:`KINDS` order (kinds
    with none left out)."""
    kinds = [c.kind for _, c in failures(rows)]
    return {kind: kinds.count(kind) for kind in KINDS if kind in kinds}


def _names(rows: Sequence[Row], column: str) -> list[str]:
    return list(dict.fromkeys(str(row[column]) for row in rows))


def _median(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


@dataclass(frozen=True)
class Tally:
    """How many of some runs succeeded, of how many."""

    successes: int
    runs: int

    @property
    def rate(self) -> float:
        return self.successes / self.runs if self.runs else math.nan

    def __str__(self) -> str:
        return f"{self.successes}/{self.runs}" if self.runs else "-"


def tally(rows: Sequence[Row]) -> Tally:
    """Held-and-placed successes of ``rows``."""
    return Tally(sum(_flag(row, "success") for row in rows), len(rows))


def controller_order(rows: Sequence[Row]) -> list[str]:
    """The rows' controllers, the sweep's in its order first, then any other as it comes."""
    from experiments.sweep import CONTROLLERS  # the sweep imports this module

    seen = _names(rows, "controller")
    return [c for c in CONTROLLERS if c in seen] + [c for c in seen if c not in CONTROLLERS]


def grid(rows: Sequence[Row]) -> tuple[list[str], list[str], list[list[Tally]]]:
    """Objects (by name), controllers (:func:`controller_order`), and each object's tally per
    controller."""
    names, controllers = sorted(_names(rows, "object")), controller_order(rows)
    cells = [[tally([r for r in rows if r["object"] == name and r["controller"] == c])
              for c in controllers] for name in names]
    return names, controllers, cells


def _markdown(header: Sequence[str], body: Sequence[Sequence[str]],
              align: Sequence[str] | None = None) -> list[str]:
    """A Markdown table (``|`` in a cell escaped), one line per row."""
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"
    rule = ["---" if a == "l" else "---:" for a in align or ["l"] * len(header)]
    return [line(header), "|" + "|".join(rule) + "|", *map(line, body)]


def table_markdown(rows: Sequence[Row]) -> str:
    """Rows objects, columns controllers, cells held-and-placed successes of the runs, then
    the totals and each controller's crushes, servo trips, other stops, drops (of runs that
    ended without an error), early releases and median peak normal force."""
    names, controllers, cells = grid(rows)
    mine = {c: [r for r in rows if r["controller"] == c] for c in controllers}
    body = [[name, *map(str, line)] for name, line in zip(names, cells, strict=True)]

    def per(label: str, count: Callable[[list[Row]], object]) -> list[str]:
        return [label, *(str(count(mine[c])) for c in controllers)]

    total = [tally(mine[c]) for c in controllers]
    body.append(["**total**", *(f"**{t} ({t.rate:.0%})**" for t in total)])
    body.append(per("crushes", lambda rs: sum(_flag(r, "crushed") for r in rs)))
    body.append(per("servo trips", lambda rs: sum(map(is_trip, rs))))
    body.append(per("other stops", lambda rs: sum(bool(r.get("error")) and not is_trip(r)
                                                    for r in rs)))
    body.append(per("drops", lambda rs: sum(_flag(r, "dropped") and not r.get("error")
                                              for r in rs)))
    body.append(per("early releases", lambda rs: sum(_flag(r, "early_release") for r in rs)))
    body.append(per("median peak normal force (N)",
                    lambda rs: f"{_median([_number(r, 'peak_normal_n') for r in rs]):.2f}"))
    lines = _markdown(["object", *controllers], body, ["l", *"r" * len(controllers)])
    title = (f"Pick and place sweep, {len(rows)} runs: held and placed with slip under "
             f"{SLIP_LIMIT_MM:g} mm (successes/runs per object and controller)")
    note = ("Drops count runs that ended without an error; a servo trip is a run stopped on a "
            "hardware error register.")
    return "\n".join([f"# {title}", "", *lines, "", note, ""])


def failures_markdown(rows: Sequence[Row]) -> str:
    """How many failed runs each kind of cause explains, then every failed run: object,
    grasp, friction, controller, cause."""
    failed = failures(rows)
    counts = _markdown(["cause", "runs"], [[k, str(n)] for k, n in cause_counts(rows).items()],
                       ["l", "r"])
    runs = _markdown(["object", "grasp", "friction", "controller", "cause"],
                     [[str(r["object"]), str(r["grasp_type"]), f"{_number(r, 'friction'):g}",
                       str(r["controller"]), c.text] for r, c in failed])
    return "\n".join([f"# Failed runs: {len(failed)} of {len(rows)}", "", *counts, "",
                      *runs, ""])


def heatmap(rows: Sequence[Row], path: Path) -> Path:
    """Objects by controllers, coloured by success rate, each cell marked successes/runs."""
    names, controllers, cells = grid(rows)
    rates = np.ma.masked_invalid([[t.rate for t in line] for line in cells])
    fig = Figure(figsize=(2.0 + 1.3 * len(controllers), 1.6 + 0.45 * len(names)),
                 layout="constrained")
    ax = fig.subplots()
    cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="lightgray")
    image = ax.imshow(rates, cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
    for i, line in enumerate(cells):
        for j, t in enumerate(line):
            dark = t.runs > 0 and not 0.2 <= t.rate <= 0.8
            ax.text(j, i, str(t), ha="center", va="center", fontsize="small",
                    color="white" if dark else "black")
    totals = [tally([r for r in rows if r["controller"] == c]) for c in controllers]
    ax.set_xticks(range(len(controllers)),
                  [f"{c}\n{t} ({t.rate:.0%})" for c, t in zip(controllers, totals, strict=True)],
                  rotation=30, ha="right", fontsize="small")
    ax.set_yticks(range(len(names)), names, fontsize="small")
    fig.colorbar(image, ax=ax, label="success rate")
    fig.suptitle(f"pick and place sweep: held and placed, slip < {SLIP_LIMIT_MM:g} mm "
                 f"({len(rows)} runs)", fontsize="medium")
    fig.savefig(path, format="png", dpi=100)
    return path


@dataclass(frozen=True)
class Report:
    """The report's files."""

    table: Path
    heatmap: Path
    failures: Path


def write_report(rows: Sequence[Row], out_dir: Path) -> Report:
    """Write the table, the heatmap and the failures into ``out_dir`` (beside sweep.csv)."""
    table = out_dir / TABLE
    table.write_text(table_markdown(rows), encoding="utf-8")
    failed = out_dir / FAILURES
    failed.write_text(failures_markdown(rows), encoding="utf-8")
    return Report(table, heatmap(rows, out_dir / HEATMAP), failed)


def printed(rows: Sequence[Row]) -> str:
    """What the command prints of the report: the table, then the count per cause."""
    counts = cause_counts(rows)
    lines = [table_markdown(rows), f"failed runs: {sum(counts.values())} of {len(rows)}"]
    lines += [f"  {n:4d}  {kind}" for kind, n in counts.items()]
    return "\n".join(lines)
