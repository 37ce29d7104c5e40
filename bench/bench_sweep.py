"""The sweep's wall time on one worker and on N, their ratio, and each worker's peak memory.

Run: ``.venv/bin/python bench/bench_sweep.py [--cases K | --full] [--workers N]
[--repeats R] [--soak S] [--json]``.

The same cases go through ``rh8d sweep``'s own path (:func:`experiments.sweep.run_sweep` on
:func:`experiments.sweep_pool.run_pool`, table and chart included) on one worker and on N
(default: the usable cores), alternately, R times (default 2), so that both see the
machine's load alike. The cases are K of the default runs (``rh8d sweep``'s), evenly spread
over them so that every object comes up, or all of them with ``--full``. Printed: each wall time and
runs per minute and the CPU time of the runs (against the wall time: the share of the cores
the sweep got), the median of N workers' speed over one worker's, whether the tables agree
in every column but the wall times, the load average before and after, and per worker
process its runs and its peak resident memory after its first run and after its last (a
worker is replaced after ``sweep_pool.RUNS_PER_WORKER`` runs). ``--soak S`` then runs S
runs more (the cases over and over) on N workers and prints the same memory figures for
them: the figures of a long sweep. ``--json`` prints the figures as one JSON document
instead.

Wall times are as a user sees them on a machine shared with other work: compare the two in
the same run, not with another day's.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import math
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Generator, Sequence
from pathlib import Path
from typing import TextIO

from experiments import sweep, sweep_pool


def spread(count: int) -> list[sweep.Case]:
    """``count`` of the default cases, evenly spaced in case order."""
    everything = sweep.cases()
    step = max(1, len(everything) // count)
    return everything[::step][:count]


def timed(selected: Sequence[sweep.Case], workers: int, out: Path,
          progress: TextIO | None) -> tuple[float, list[dict[str, object]],
                                                   list[sweep.Finished]]:
    """The sweep's wall time on ``workers``, its rows, and each run as its worker gave it."""
    seen: list[sweep.Finished] = []

    def runner(todo: Sequence[sweep.Case], runs_dir: Path) -> Generator[sweep.Finished]:
        for finished in sweep_pool.run_pool(todo, runs_dir, workers=workers):
            seen.append(finished)
            yield finished

    started = time.perf_counter()
    rows = sweep.run_sweep(selected, out, stream=progress or io.StringIO(), runner=runner)
    return time.perf_counter() - started, rows, seen


def by_worker(runs: Sequence[sweep.Finished]) -> list[dict[str, float]]:
    """Per worker process, in the order they started: runs, peak RSS after its first and
    its last run, MB."""
    out: dict[int, dict[str, float]] = {}
    for finished in runs:
        if not finished.worker:
            continue
        entry = out.setdefault(finished.worker, {"pid": float(finished.worker), "runs": 0.0,
                                                 "first_peak_mb": finished.peak_rss_mb})
        entry["runs"] += 1
        entry["last_peak_mb"] = finished.peak_rss_mb
    return list(out.values())


def same_but_wall(a: Sequence[dict[str, object]], b: Sequence[dict[str, object]]) -> bool:
    def clean(rows: Sequence[dict[str, object]]) -> list[list[str]]:
        return [[repr(v) for k, v in row.items() if k != "wall_s"] for row in rows]
    return clean(a) == clean(b)


def soak(selected: Sequence[sweep.Case], runs: int, workers: int,
         out: Path) -> list[sweep.Finished]:
    """``runs`` runs of the cases over and over on ``workers``."""
    repeated = list(itertools.islice(itertools.cycle(selected), runs))
    return list(sweep_pool.run_pool(repeated, out, workers=workers))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--cases", type=int, default=12,
                        help="runs of the default ones (default 12)")
    parser.add_argument("--full", action="store_true", help="all the default runs")
    parser.add_argument("--workers", type=int, default=sweep_pool.usable_cores(),
                        help="N (default: the usable cores)")
    parser.add_argument("--repeats", type=int, default=2, help="R (default 2)")
    parser.add_argument("--soak", type=int, default=0, metavar="S",
                        help="then S runs more on N workers, for their memory")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    n = args.workers
    selected = sweep.cases() if args.full else spread(args.cases)
    progress = None if args.json else sys.stderr
    load_before = os.getloadavg()[0]
    walls: dict[int, list[float]] = {1: [], n: []}
    runs: dict[int, list[sweep.Finished]] = {1: [], n: []}
    tables: list[list[dict[str, object]]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for repeat, workers in itertools.product(range(args.repeats), (1, n)):
            wall, rows, seen = timed(selected, workers, Path(tmp) / f"{workers}-{repeat}",
                                     progress)
            walls[workers].append(wall)
            runs[workers] += seen
            tables.append(rows)
        soaked = soak(selected, args.soak, n, Path(tmp) / "soak") if args.soak else []
    ratios = [one / many for one, many in zip(walls[1], walls[n], strict=True)]
    # CPU seconds of the runs per sweep: the same work on 1 and N workers; against the wall
    # time and the cores, the share of them the sweep got from a machine shared with others.
    cpus = {w: sum(f.cpu_s for f in runs[w]) / args.repeats for w in (1, n)}
    figures: dict[str, object] = {
        "cases": len(selected), "workers": n, "wall_1_s": walls[1], f"wall_{n}_s": walls[n],
        "speedup_median": statistics.median(ratios),
        "identical_but_wall": all(same_but_wall(tables[0], t) for t in tables[1:]),
        "failed_runs": sum(bool(r["error"]) for r in tables[0]),
        "cpu_1_s": cpus[1], f"cpu_{n}_s": cpus[n],
        "load_average_before": load_before, "load_average_after": os.getloadavg()[0],
        "workers_1": by_worker(runs[1]), f"workers_{n}": by_worker(runs[n])}
    if soaked:
        figures["soak_runs"] = len(soaked)
        figures["soak_workers"] = by_worker(soaked)
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    count = len(selected)
    print(f"sweep of {count} cases ({'all' if args.full else 'spread over'} the "
          f"{len(sweep.cases())} default runs), {args.repeats} times on 1 and {n} workers "
          f"alternately; load average {load_before:.1f} before, "
          f"{figures['load_average_after']:.1f} after")
    for workers in (1, n):
        label = "1 worker " if workers == 1 else f"{n} workers"
        print(f"  {label}: " + ", ".join(f"{w:6.1f} s ({60 * count / w:4.1f} runs/min)"
                                         for w in walls[workers])
              + f"; the runs' CPU time {cpus[workers]:.0f} s a sweep, "
              f"{cpus[workers] / (statistics.median(walls[workers]) * workers):.0%} of "
              f"{workers} core{'s' if workers > 1 else ''} got")
    print(f"  {n} workers over 1: " + ", ".join(f"{r:.2f}x" for r in ratios)
          + f"; median {figures['speedup_median']:.2f}x")
    print(f"  tables identical but for wall times: {figures['identical_but_wall']}; "
          f"failed runs: {figures['failed_runs']}")
    groups = [("1 worker", runs[1]), (f"{n} workers", runs[n])]
    if soaked:
        groups.append((f"soak, {len(soaked)} runs on {n} workers", soaked))
    print("  peak resident memory per worker process, MB (after its first run -> its last):")
    for label, group in groups:
        for entry in by_worker(group):
            growth = entry["last_peak_mb"] - entry["first_peak_mb"]
            print(f"    {label:>28s}, pid {entry['pid']:7.0f}: {entry['runs']:3.0f} runs, "
                  f"{entry['first_peak_mb']:6.1f} -> {entry['last_peak_mb']:6.1f} "
                  f"({growth:+.1f})")
    biggest = max((f.peak_rss_mb for _, group in groups for f in group
                   if math.isfinite(f.peak_rss_mb)), default=math.nan)
    print(f"  largest worker peak: {biggest:.0f} MB")


if __name__ == "__main__":  # the workers import this file again; only the parent runs it
    main()
