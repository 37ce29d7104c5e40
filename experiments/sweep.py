"""``rh8d sweep``: every catalog object, every grasp that suits it, several frictions and four
controllers, picked and placed on the virtual hand, tabulated (CSV) and charted (PNG).

Each case is the pick-and-place script (``experiments.pick_and_place``) run on
one object with one grasp type and one friction, by the synergy controller and by the
baselines of :mod:`experiments.baselines` (open loop too tight, open loop too loose,
per-finger force control). A case is *held* when the object is lifted, carried without
dropping it, not crushed, and let go only at the support; it *succeeds* when, on top of
that, it slipped less than 5 mm in the hand during transport. The chart shows, per
controller, both rates, the median slip and the median peak fingertip force.

A runner runs the cases: :func:`in_process` one after another in this process,
:func:`experiments.sweep_pool.run_pool` in worker processes, and
:func:`experiments.sweep_ray.run_ray` as Ray tasks. Each run is deterministic, so the table
is the same whichever runs it, but for the wall times.
"""

from __future__ import annotations

import math
import os
import resource
import sys
import time
from collections.abc import Callable, Generator, Iterable, Sequence
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np
from matplotlib.figure import Figure

from experiments import sweep_report
from experiments.baselines import open_loop_factory, per_finger_factory
from experiments.outcome import Outcome
from experiments.pick_and_place import EXPERIMENT as PICK_AND_PLACE
from experiments.placement import half_extents
from experiments.rig import ControllerFactory, paper_factory, synergy_factory
from experiments.runner import RunConfig, run_experiment
from experiments.sweep_table import COLUMNS as COLUMNS
from experiments.sweep_table import Journal, Key, Row, in_case_order, read_csv
from experiments.sweep_table import key as row_key
from experiments.sweep_table import write_csv as write_csv
from handsim import objects
from handsim.world import World
from rh8d.cli_args import one_line

#: Friction coefficients of the sweep (the catalog's own value is added per object).
FRICTIONS = (0.4, 0.8)
#: Open-loop grasp sizes relative to the object's width, m: too tight and too loose.
TIGHT_M = -0.015
LOOSE_M = 0.002
#: The chart's bar colours, one per controller in the table's order.
COLOURS = ("tab:blue", "tab:orange", "tab:olive", "tab:gray", "tab:green", "tab:purple")
CONTROLLERS = ("synergy", "paper", "open_loop_tight", "open_loop_loose", "per_finger")


@dataclass(frozen=True)
class Case:
    object: str
    grasp_type: str
    friction: float
    controller: str

    @property
    def key(self) -> Key:
        """The case's key in the table (:func:`experiments.sweep_table.key` of its row)."""
        return self.object, self.grasp_type, float(self.friction), self.controller


def cases(names: Iterable[str] | None = None, frictions: Sequence[float] = FRICTIONS,
          controllers: Sequence[str] = CONTROLLERS) -> list[Case]:
    """Every (object, suitable grasp, friction, controller) of the sweep."""
    out: list[Case] = []
    for name in names or sorted(objects.CATALOG):
        spec = objects.get(name)
        for grasp in spec.grasps:
            for mu in sorted({*frictions, spec.friction}):
                out.extend(Case(name, grasp, mu, c) for c in controllers)
    return out


def _factory(case: Case) -> ControllerFactory:
    if case.controller == "synergy":
        return synergy_factory
    if case.controller == "paper":
        return paper_factory
    if case.controller == "per_finger":
        return per_finger_factory
    width = 2.0 * float(half_extents(World(case.object))[0])
    offset = TIGHT_M if case.controller == "open_loop_tight" else LOOSE_M
    return open_loop_factory(width + offset, case.controller)


def failed(case: Case, error: str, wall_s: float = math.nan) -> Outcome:
    """The outcome of a run that ended without one: nothing lifted, the error said."""
    nan = math.nan
    return Outcome(experiment="pick_and_place", object=case.object, grasp_type=case.grasp_type,
                   controller=case.controller, lifted=False, lift_mm=nan, slip_mm=nan,
                   dropped=True, peak_normal_n=nan, mean_normal_n=nan, released=False,
                   release_delay_s=nan, early_release=False, crushed=False, wall_s=wall_s,
                   sim_s=nan, friction=case.friction,
                   mass_kg=objects.get(case.object).mass_kg, error=error)


def run_case(case: Case, out_dir: Path) -> Outcome:
    """One pick and place; a run that raises (e.g. a servo's overload cut-off) is a failure."""
    config = RunConfig(object=case.object, grasp_type=case.grasp_type, friction=case.friction,
                       controller=_factory(case), out_dir=out_dir, log=False, plot=False)
    try:
        return run_experiment(PICK_AND_PLACE, config)
    except Exception as err:  # the table records it instead of stopping the sweep
        return failed(case, f"{type(err).__name__}: {err}")


def row(case: Case, outcome: Outcome) -> Row:
    """The table's row of one run."""
    data = outcome.to_dict()
    data["friction"] = case.friction
    data["error"] = one_line(outcome.error) if outcome.error else ""
    return {name: data[name] for name in COLUMNS}


#: How one case is run: the case and the folder for its files; its outcome.
RunCase = Callable[[Case, Path], Outcome]


@dataclass(frozen=True)
class Finished:
    """One run as a runner hands it back: its row, and the process that ran it (0 if none
    answered) with that process's peak resident memory, MB, after the run and the CPU time
    the run took in it, s."""

    case: Case
    row: Row
    worker: int = 0
    peak_rss_mb: float = math.nan
    cpu_s: float = math.nan


def peak_rss_mb() -> float:
    """This process's peak resident memory so far, MB (Linux reports it in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_measured(run: RunCase, case: Case, runs_dir: Path) -> Finished:
    """Run one case where this is called (a worker's entry point): its row, memory and CPU
    time."""
    cpu0 = time.process_time()
    outcome = run(case, runs_dir)
    return Finished(case, row(case, outcome), os.getpid(), peak_rss_mb(),
                    time.process_time() - cpu0)


def lost(case: Case, error: str, wall_s: float) -> Finished:
    """A run whose worker gave no outcome (it died, hung or could not be reached)."""
    return Finished(case, row(case, failed(case, error, wall_s)))


#: How a sweep's cases are run: the cases and the folder for their files; each run as it
#: finishes, in any order.
Runner = Callable[[Sequence[Case], Path], Generator[Finished, None, None]]


def in_process(selected: Sequence[Case], runs_dir: Path,
               run: RunCase = run_case) -> Generator[Finished, None, None]:
    """Run the cases one after another in this process."""
    for case in selected:
        yield run_measured(run, case, runs_dir)


def _finite_or_zero(value: float) -> float:
    return value if math.isfinite(value) else 0.0


#: How the sweep's progress bar is drawn: tqdm's (the ``progress`` extra) or a text line.
BarStyle = Literal["tqdm", "plain"]
#: ``rh8d sweep --progress``: ``auto`` draws a bar only on a terminal (tqdm's when it is
#: installed), ``tqdm`` or ``plain`` whatever the stream, ``none`` nothing.
PROGRESS_CHOICES = ("auto", "tqdm", "plain", "none")


def choose_progress(choice: str, stream: TextIO) -> tuple[TextIO | None, BarStyle]:
    """The stream (None: no bar) and style a ``--progress`` choice gives on ``stream``;
    ValueError, saying what to install, for ``tqdm`` without tqdm."""
    if choice not in PROGRESS_CHOICES:
        raise ValueError(f"progress must be one of {', '.join(PROGRESS_CHOICES)}, got {choice!r}")
    if choice == "none" or (choice == "auto" and not stream.isatty()):
        return None, "plain"
    try:
        import tqdm  # noqa: F401
    except ImportError:
        if choice == "tqdm":
            raise ValueError("--progress tqdm needs tqdm: pip install 'rh8d-sdk[progress]'") \
                from None
        return stream, "plain"
    return stream, "plain" if choice == "plain" else "tqdm"


class _Progress:
    """A one-line progress bar on ``stream`` (None: none): [#####.....] 12/40, elapsed and
    estimated time left, failures, the largest peak memory of a worker so far; or tqdm's bar
    with the same failures and memory after it."""

    WIDTH = 30

    def __init__(self, total: int, done: int, stream: TextIO | None,
                 style: BarStyle = "plain") -> None:
        self.total, self.done, self.stream = total, done, stream
        self.started, self.ran, self.failed = time.perf_counter(), 0, 0
        self.peak_mb = math.nan
        self._tqdm: Any = None
        if stream is not None and style == "tqdm":
            from tqdm import tqdm

            self._tqdm = tqdm(total=total, initial=done, file=stream, unit="run",
                              dynamic_ncols=True)
        self.show()

    def add(self, finished: Finished) -> None:
        self.done += 1
        self.ran += 1
        self.failed += bool(finished.row.get("error"))
        self.peak_mb = max(self.peak_mb, finished.peak_rss_mb, key=_finite_or_zero)
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(", ".join(self._notes()), refresh=False)
            self._tqdm.update(1)
        self.show()

    def _notes(self) -> list[str]:
        notes = [f"{self.failed} failed"] if self.failed else []
        if math.isfinite(self.peak_mb):
            notes.append(f"worker peak {self.peak_mb:.0f} MB")
        return notes

    def show(self) -> None:
        if self.stream is None or self._tqdm is not None:
            return
        total, done = self.total, self.done
        filled = round(self.WIDTH * done / total) if total else self.WIDTH
        elapsed = time.perf_counter() - self.started
        left = elapsed / self.ran * (total - done) if self.ran else math.nan
        line = (f"\r[{'#' * filled}{'.' * (self.WIDTH - filled)}] {done}/{total} "
                f"{elapsed:5.0f} s, ~{left:4.0f} s left")
        self.stream.write("".join([line, *(f", {note}" for note in self._notes())]))
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line (tqdm's too), also when the sweep stops early."""
        if self._tqdm is not None:
            self._tqdm.close()
        elif self.stream is not None:
            self.stream.write("\n")
            self.stream.flush()


def run_sweep(selected: Sequence[Case], out_dir: Path, stream: TextIO | None = sys.stderr,
              runner: Runner = in_process, resume: bool = False,
              style: BarStyle = "plain") -> list[Row]:
    """Run the cases, write ``sweep.csv``, ``sweep.png`` and the report
    (:mod:`experiments.sweep_report`) in ``out_dir``; the table's rows.

    Each row is appended to ``sweep.csv`` as its run ends; at the end the table is
    rewritten in case order and charted. With ``resume``, the cases already in an existing
    ``sweep.csv`` are kept and not run again (rows of other cases in it are kept too).
    The progress bar goes to ``stream`` (None: no bar) in ``style``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "sweep.csv"
    kept = read_csv(path) if resume and path.exists() else []
    have = {row_key(r) for r in kept}
    todo = [case for case in selected if case.key not in have]
    rows = list(kept)
    # The runner first: one that cannot start (no cluster) leaves the table as it was.
    with closing(runner(todo, out_dir / "runs")) as results, Journal(path, kept) as journal:
        progress = _Progress(len(selected), len(selected) - len(todo), stream, style)
        try:
            for finished in results:
                journal.add(finished.row)
                rows.append(finished.row)
                progress.add(finished)
        finally:
            progress.close()
    rows = in_case_order(rows, [case.key for case in selected])
    write_csv(rows, path)
    chart(rows, out_dir / "sweep.png")
    sweep_report.write_report(rows, out_dir)
    return rows


def summarize(rows: Sequence[dict[str, object]]) -> dict[str, dict[str, float]]:
    """Per controller: held rate (all but the slip limit), success rate, median slip (mm),
    median peak normal force (N)."""
    out: dict[str, dict[str, float]] = {}
    for name in dict.fromkeys(str(r["controller"]) for r in rows):
        mine = [r for r in rows if r["controller"] == name]

        def median(key: str, rows: list[dict[str, object]] = mine) -> float:
            values = [float(str(r[key])) for r in rows]
            finite = [v for v in values if math.isfinite(v)]
            return float(np.median(finite)) if finite else math.nan
        out[name] = {"cases": float(len(mine)),
                     "held_rate": sum(bool(r["held"]) for r in mine) / len(mine),
                     "success_rate": sum(bool(r["success"]) for r in mine) / len(mine),
                     "slip_mm": median("slip_mm"), "peak_normal_n": median("peak_normal_n")}
    return out


def chart(rows: Sequence[dict[str, object]], path: Path) -> Path:
    """Four bar charts side by side: held rate, success rate (slip under 5 mm too), median
    slip, median peak force; a colour per controller."""
    summary = summarize(rows)
    names = list(summary)
    fig = Figure(figsize=(12, 3.6), layout="constrained")
    axes = fig.subplots(1, 4)
    for ax, (key, label) in zip(axes, (("held_rate", "held and placed"),
                                       ("success_rate", "success (slip < 5 mm)"),
                                       ("slip_mm", "median slip (mm)"),
                                       ("peak_normal_n", "median peak normal force (N)")),
                                strict=True):
        ax.bar(range(len(names)), [summary[n][key] for n in names],
               color=[COLOURS[i % len(COLOURS)] for i in range(len(names))])
        ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize="small")
        ax.set_title(label, fontsize="medium")
    fig.suptitle(f"pick and place sweep: {len(rows)} runs")
    fig.savefig(path, format="png", dpi=100)
    return path
