# Speed of the virtual hand's physics: simulated seconds per wall second on one core.
"""Run: ``.venv/bin/python bench/bench_physics.py [--runs N] [--sim-seconds S]``.

Cases, each timed over several runs (median and spread printed):

* ``physics, hand free``: the world stepping with the hand open in the air (no contacts);
* ``physics, bottle held``: the 380 g bottle held 10 cm over the table in a firm tripod
  grasp (contacts, elliptic cones and noslip at work), plus one pad-force read per 20 ms
  sensor frame;
* ``simulation frames, no host``: :class:`Simulation` at full speed, so also the virtual
  servos and the FTS3 board's line per frame, but no driver or controller on the ports.

The full-stack figure (driver, controller and decoder on the ports) is measured by the
experiments' benchmark. The process is pinned to one core where the OS allows it.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS
from rh8d.virtual.simulation import Simulation
from rh8d.virtual.world import TIMESTEP_S, World

FRAME_STEPS = round(0.02 / TIMESTEP_S)


def realtime_factor(run: Callable[[float], None], sim_seconds: float) -> float:
    start = time.perf_counter()
    run(sim_seconds)
    return sim_seconds / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--sim-seconds", type=float, default=2.0, help="length of one run")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

    free = World("bottle")
    free.reset()

    def run_free(seconds: float) -> None:
        free.step(round(seconds / TIMESTEP_S))

    held = World("bottle")
    flange = held.scripted_grasp()
    for i in range(1, 501):  # lift it 10 cm in a second
        held.set_flange_pose(flange.pos + np.array([0.0, 0.0, 0.1 * i / 500]), flange.quat)
        held.step(1)

    def run_held(seconds: float) -> None:
        for _ in range(round(seconds / 0.02)):
            held.step(FRAME_STEPS)
            held.pad_forces()

    sim = Simulation(held, speed=math.inf)

    def servos_hold() -> None:
        """A host's goal write that keeps the grip below the current limit (a saturated
        servo would trip its overload protection): 0.05 rad past the contact per finger."""
        joints = Calibration.model_validate({}).joints
        goals = held.actuator_positions() + np.where(np.arange(8) >= 4, 0.05, 0.0)
        for i, name in enumerate(ACTUATORS):
            registers = sim.hand.actuators[i].registers
            registers.write(30, 2, joints[name].to_ticks(float(goals[i])))
            registers.write(24, 1, 1)

    cases: list[tuple[str, Callable[[float], None], Callable[[], None] | None]] = [
        ("physics, hand free", run_free, None),
        ("physics, bottle held", run_held, None),
        ("simulation frames, no host", sim.run, servos_hold),
    ]
    print(f"{'case':32s} {'median':>10s} {'min':>8s} {'max':>8s}  (sim s per wall s, "
          f"{args.runs} runs of {args.sim_seconds:g} s)")
    try:
        for name, run, setup in cases:
            if setup is not None:
                setup()
            run(0.2)  # warm up
            factors = [realtime_factor(run, args.sim_seconds) for _ in range(args.runs)]
            print(f"{name:32s} {statistics.median(factors):9.1f}x {min(factors):7.1f}x "
                  f"{max(factors):7.1f}x")
    finally:
        sim.close()
    lift = held.object_pose().pos[2] - held.spec.half_height
    print(f"after the runs the bottle is {lift * 1000:.0f} mm over the table (held: 100)")


if __name__ == "__main__":
    main()
