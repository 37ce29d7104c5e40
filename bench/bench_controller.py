"""Cost of the controller: one law step, its parts, and a whole cycle against the virtual hand.

Run: ``.venv/bin/python bench/bench_controller.py [--steps N] [--cycles N]``.

``step``: the pure law on a typical tripod frame (median, p99, spread over many calls).
Cycle parts: decompose, forward kinematics, posture decode, run log write, each alone.
Whole cycle: a :class:`controller.GraspLoop` on the virtual hand (FTS3 board at 50 Hz,
servo bus without pacing), frame in to SYNC_WRITE out, as this thread's CPU time per cycle
and as wall-clock latency from frame arrival, on each transport: ``memory`` (in process:
the emulated servos answer in this thread, so their firmware's work is in the figure) and
``pty`` (the servos in their own thread; this thread's system calls are in it). Targets:
step < 20 us median; cycle < 2 ms CPU median (room for a 500 Hz stream).
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

import fts3
from controller import (
    ControllerParams,
    ControllerState,
    FixedArmPose,
    GraspLoop,
    GraspType,
    Mode,
    Observation,
    step,
)
from controller.runlog import RunLogWriter
from handsim import VirtualHand
from rh8d.hand import RH8D
from seriallink.endpoint import TRANSPORTS, Transport
from synergy.decoder import PostureDecoder
from synergy.kinematics import fingertip_frames


def _report(name: str, samples_s: list[float]) -> None:
    us = sorted(s * 1e6 for s in samples_s)
    q1, med, q3 = statistics.quantiles(us, n=4)
    p99 = us[min(len(us) - 1, int(0.99 * len(us)))]
    print(f"{name:<30} median {med:9.2f} us   p99 {p99:9.2f} us   "
          f"IQR {q1:.2f}..{q3:.2f} us   (n={len(us)})")


def _time_each(work: Callable[[], object], n: int) -> list[float]:
    """Wall-clock seconds of each of ``n`` calls (includes preemption on a busy machine)."""
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        work()
        out.append(time.perf_counter() - t0)
    return out


def _cpu_per_call(work: Callable[[], object], n: int, batch: int = 500) -> list[float]:
    """This thread's CPU seconds per call, one sample per batch of ``batch`` calls."""
    out = []
    for _ in range(max(1, n // batch)):
        t0 = time.thread_time()
        for _ in range(batch):
            work()
        out.append((time.thread_time() - t0) / batch)
    return out


def _frame() -> tuple[Observation, fts3.ForceFrame]:
    rng = np.random.default_rng(0)
    raw = np.zeros((5, 3))
    raw[:3, 0] = -rng.uniform(0.5, 2.0, 3)  # pressing: negative normal column
    raw[:3, 1:] = rng.normal(0.0, 0.3, (3, 2))
    raw[3:] = np.nan
    frame = fts3.ForceFrame(None, time.monotonic(), raw)
    forces = fts3.decompose(frame)
    _, pads = fingertip_frames(np.full(8, 0.3), "right", "base")
    obs = Observation(forces.normal_n, forces.tangential_n, pads, np.eye(3), 0.02)
    return obs, frame


def bench_parts(n: int) -> None:
    # A fixed workload, to scale these figures to another machine (docs/TUNING.md).
    _report("reference [x*x for 1000 x]", _cpu_per_call(lambda: [x * x for x in range(1000)],
                                                        n // 10, batch=100))
    params = ControllerParams()
    obs, frame = _frame()
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.07, 1.0, 0.3)
    _report("step (wall, per call)", _time_each(lambda: step(state, obs, params), n))
    _report("step (CPU, batches of 500)", _cpu_per_call(lambda: step(state, obs, params), n))
    _report("fts3.decompose", _time_each(lambda: fts3.decompose(frame), n // 4))
    q = np.full(8, 0.3)
    _report("fingertip_frames (base)", _time_each(lambda: fingertip_frames(q, "right", "base"),
                                                   n // 4))
    decoder = PostureDecoder.load()
    _report("PostureDecoder.decode", _time_each(lambda: decoder.decode("tripod", 0.07), n // 4))
    cmd = step(state, obs, params)[1]
    sent = decoder.decode("tripod", 0.07).targets
    with tempfile.TemporaryDirectory() as tmp, \
            RunLogWriter(Path(tmp) / "run.mcap", params, state) as log:
        # Fresh forces every cycle, pad frames and arm pose unchanged (as between hand reads).
        fresh = (replace(obs, normal_n=obs.normal_n + k * 1e-3) for k in itertools.count())
        _report("run log write (CPU)", _cpu_per_call(
            lambda: log.write(1.0, next(fresh), cmd, sent), n // 4, batch=250))


def bench_cycle(cycles: int, runs: int, transports: tuple[Transport, ...]) -> None:
    cpu: dict[tuple[Transport, bool], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs):  # alternating, so a busy spell hits every case alike
            for transport in transports:
                with VirtualHand(paced=False, transport=transport) as hand:
                    assert hand.sensor_port is not None and hand.board is not None
                    hand.board.set_force_source(
                        np.array([[-1.0, 0.1, 0.0]] * 3 + [[np.nan] * 3] * 2))
                    with RH8D.open(hand.control_port) as rh8d, \
                            fts3.FTS3(hand.sensor_port) as sensors:
                        for log in (None, Path(tmp) / f"run{run}.mcap"):
                            loop = GraspLoop(rh8d, sensors, PostureDecoder.load(),
                                             FixedArmPose(), log=log)
                            loop.grasp("tripod")
                            with loop:
                                stats = loop.run(max_cycles=cycles)
                            cpu.setdefault((transport, log is not None), []).append(
                                stats.cpu_median_s)
                            print(f"whole cycle ({transport}, {'with' if log else 'no'} MCAP "
                                  f"log): {stats.summary()}")
    for (transport, logged), medians in cpu.items():
        us = sorted(m * 1e6 for m in medians)
        print(f"whole cycle CPU ({transport}), {'with' if logged else 'no'} MCAP log: median "
              f"of {runs} runs' medians {statistics.median(us):.0f} us, "
              f"min..max {us[0]:.0f}..{us[-1]:.0f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="law steps to time")
    parser.add_argument("--cycles", type=int, default=250, help="loop cycles (50 Hz frames)")
    parser.add_argument("--runs", type=int, default=3, help="whole-cycle runs per case")
    parser.add_argument("--transport", choices=(*TRANSPORTS, "both"), default="both",
                        help="the hand's transport for the whole cycle (default: both)")
    args = parser.parse_args()
    bench_parts(args.steps)
    transports = TRANSPORTS if args.transport == "both" else (args.transport,)
    bench_cycle(args.cycles, args.runs, transports)


if __name__ == "__main__":
    main()
