"""Speed of the full virtual stack against bare MuJoCo on the same world, in one run.

Run: ``.venv/bin/python bench/bench_full_stack.py [--runs N] [--json]``.

Every case is timed in wall-clock seconds, as a user sees it, interleaved run by run so that
their ratios hold while this VM's speed drifts; the process is pinned to one core where the
OS allows it. Each row is a real-time factor (simulated seconds per wall second) and its
ratio to the first row, the median over ``--runs``:

* ``bare mj_step``: ``mujoco.mj_step`` alone on the held-bottle world (the 380 g bottle in
  a scripted tripod grasp, four contacts), ten steps a 20 ms frame: the reference;
* ``physics alone``: :meth:`World.step` and one pad-force read a frame on that world;
* ``full stack, in process``: the README's first command, ``examples/pick_and_place.py``:
  the pick-and-place experiment on the default transport with its log and plot, set-up
  included (the outcome's own ``sim_s / wall_s``);
* ``full stack, in process, no plot``: the same without drawing the PNG;
* ``README's first command, fresh``: ``examples/pick_and_place.py --json`` in a process of
  its own, its ``sim_s / wall_s``: as the other in-process row, but the first run of its
  process (matplotlib's import and the first drawing in its wall time, as a user sees it);
* ``full stack, ptys``: the same as the first over two ptys (``--transport pty``), the
  drivers' and the controller's threads at work, no plot;
* ``five experiments``: all five in a row on the default transport with their logs and
  plots, once: the wall time the README promises.

Memory: the peak resident size of this process is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco

from experiments import EXPERIMENTS, RunConfig, run_experiment
from experiments.scripted import scripted_grasp
from handsim.world import TIMESTEP_S, World

FRAME_STEPS = round(0.02 / TIMESTEP_S)
FRAME_S = FRAME_STEPS * TIMESTEP_S


def held_bottle() -> World:
    world = World("bottle")
    scripted_grasp(world)
    return world


def bare_mj_step(frames: int) -> float:
    """Real-time factor of ``mj_step`` alone on the held bottle."""
    world = held_bottle()
    m, d = world.model, world.data
    start = time.perf_counter()
    for _ in range(frames):
        mujoco.mj_step(m, d, nstep=FRAME_STEPS)
    return frames * FRAME_S / (time.perf_counter() - start)


def physics_alone(frames: int) -> float:
    """Real-time factor of the world's own stepping and one pad-force read a frame."""
    world = held_bottle()
    start = time.perf_counter()
    for _ in range(frames):
        world.step(FRAME_STEPS)
        world.pad_forces()
    return frames * FRAME_S / (time.perf_counter() - start)


def pick_and_place(out: Path, **config: object) -> float:
    """The outcome's own real-time factor of one pick and place (set-up included)."""
    outcome = run_experiment(EXPERIMENTS["pick_and_place"],
                             RunConfig(out_dir=out, **config))  # type: ignore[arg-type]
    if not outcome.success:
        raise SystemExit(f"the benchmark's run failed: {outcome.summary()}")
    return outcome.sim_s / outcome.wall_s


def readme_command(out: Path) -> float:
    """The README's first command in a fresh process: its own ``sim_s / wall_s``."""
    script = Path(__file__).resolve().parent.parent / "examples" / "pick_and_place.py"
    done = subprocess.run([sys.executable, str(script), "--json", "--out", str(out)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the README's first command failed: {done.stderr.strip()}")
    outcome = json.loads(done.stdout)
    return float(outcome["sim_s"]) / float(outcome["wall_s"])


def five_experiments(out: Path) -> tuple[float, float]:
    """Simulated and wall seconds of the five experiments in a row."""
    sim = 0.0
    start = time.perf_counter()
    for name, experiment in EXPERIMENTS.items():
        sim += run_experiment(experiment, RunConfig(out_dir=out / name)).sim_s
    return sim, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--frames", type=int, default=500,
                        help="20 ms frames per bare / physics-alone run (default 500: 10 s)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON "
                        "document on stdout instead of the table")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cases: dict[str, Callable[[], float]] = {
            "bare mj_step": lambda: bare_mj_step(args.frames),
            "physics alone": lambda: physics_alone(args.frames),
            "full stack, in process": lambda: pick_and_place(out / "memory"),
            "full stack, in process, no plot": lambda: pick_and_place(out / "noplot",
                                                                       plot=False),
            "full stack, ptys": lambda: pick_and_place(out / "pty", plot=False,
                                                       transport="pty"),
            "README's first command, fresh": lambda: readme_command(out / "readme"),
        }
        pick_and_place(out / "warm-up")  # imports, the decoder's session, matplotlib
        factors: dict[str, list[float]] = {name: [] for name in cases}
        for _ in range(args.runs):
            for name, case in cases.items():
                factors[name].append(case())
        sim_s, wall_s = five_experiments(out / "five")
    bare = factors["bare mj_step"]
    rows = {name: {"x_real_time": statistics.median(values),
                   "x_bare": statistics.median(v / b for v, b in zip(values, bare, strict=True)),
                   "min": min(values), "max": max(values)}
            for name, values in factors.items()}
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if args.json:
        print(json.dumps({"runs": args.runs, "cases": rows,
                          "five_experiments": {"sim_s": sim_s, "wall_s": wall_s},
                          "peak_rss_mb": peak_mb}))
        return
    print(f"{'case':34s} {'x real time':>11s} {'x bare':>7s}   (min-max, {args.runs} runs, "
          "interleaved, one core)")
    for name, row in rows.items():
        print(f"{name:34s} {row['x_real_time']:11.1f} {row['x_bare']:7.2f}   "
              f"({row['min']:.1f}-{row['max']:.1f})")
    print(f"five experiments: {sim_s:.1f} s simulated in {wall_s:.1f} s of wall time "
          f"({sim_s / wall_s:.1f} x real time)")
    print(f"peak resident memory: {peak_mb:.0f} MB")


if __name__ == "__main__":
    main()
