"""Cost of the run log's standard Foxglove channels: pick and place with and without them.

Run: ``.venv/bin/python bench/bench_scene.py [--pairs N]``.

The pick-and-place experiment (default transport, no plot) runs in pairs, once without the
channels of :mod:`controller.scene` (the loop's decimator never due) and once with them,
alternately so that the machine's drift falls on both; each pair's ratio of process CPU
time (with / without) and of real-time factor, the medians printed with the log sizes.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import controller.loop as loop
from controller.scene import Decimator
from experiments import EXPERIMENTS, RunConfig, run_experiment


class _Never(Decimator):
    """A decimator that is never due: the loop writes no standard channel."""

    def __call__(self, time_s: float) -> bool:
        return False


def one_run(out: Path, scene: bool) -> tuple[float, float, int]:
    """Process CPU seconds, real-time factor and log size of one pick and place."""
    setattr(loop, "Decimator", Decimator if scene else _Never)  # noqa: B010 (the loop's own name)
    cpu = time.process_time()
    outcome = run_experiment(EXPERIMENTS["pick_and_place"], RunConfig(out_dir=out, plot=False))
    cpu = time.process_time() - cpu
    if not outcome.success:
        raise SystemExit(f"the benchmark's run failed: {outcome.summary()}")
    return cpu, outcome.sim_s / outcome.wall_s, Path(outcome.log).stat().st_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=7)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        one_run(Path(tmp) / "warm-up", True)
        runs: dict[bool, list[tuple[float, float, int]]] = {False: [], True: []}
        for i in range(args.pairs):
            for scene in (False, True):
                runs[scene].append(one_run(Path(tmp) / f"{scene}-{i}", scene))
    pairs = list(zip(runs[True], runs[False], strict=True))
    cpu = statistics.median(a[0] / b[0] for a, b in pairs)
    rtf = statistics.median(a[1] / b[1] for a, b in pairs)
    print(f"CPU with / without the standard channels: {cpu:.3f} (median of {args.pairs} pairs)")
    print(f"real-time factor with / without: {rtf:.3f}")
    print(f"log size: {runs[True][0][2]} bytes with, {runs[False][0][2]} without")


if __name__ == "__main__":
    main()
