"""Speed of the virtual hand's physics: simulated seconds per wall second on one core.

Run: ``.venv/bin/python bench/bench_physics.py [--runs N] [--sim-seconds S]``.

Cases, each timed over several runs (median and spread printed). The first five run on
the same world, the 380 g bottle held 10 cm over the table in a firm tripod grasp
(contacts, elliptic cones and noslip at work):

* ``bare mj_step, bottle held``: ``mujoco.mj_step`` alone, one call of ten steps a 20 ms
  sensor frame: the reference the others are divided by;
* ``physics alone, bottle held``: :meth:`World.step` frame by frame plus one pad-force
  read per frame (what ``bench_full_stack.py`` calls physics alone);
* ``physics + ramps, arm moving``: the same, each frame also ramping the eight actuator
  targets and the flange pose over the frame to new values, as the servo plant and the arm
  script do in a run;
* ``physics + ramps, arm held``: the same with the flange commanded to the same pose every
  frame, as the arm script does while it holds;
* ``pad forces``: one :meth:`World.pad_forces` read after a frame's steps, fresh
  (printed as microseconds per read).

They take turns in slices of a few frames, each timed in this thread's CPU time, so their
ratios hold while the machine's speed changes under other jobs. The others are timed in
wall time, run after run:

* ``physics, hand free``: the world stepping with the hand open in the air (no contacts);
* ``simulation frames, no host``: :class:`Simulation` at full speed, so also the virtual
  servos and the FTS3 board's line per frame, but no driver or controller on the ports;
* ``simulation + drivers, lockstep``: the same with the RH8D and FTS3 drivers on both ptys
  and a host thread that answers every frame with one state read (SYNC_READ) and one goal
  write (SYNC_WRITE, the squeeze moving by +-0.004 rad), the frames waiting for it: the
  full stack's port and emulator work without the controller's law and decoder.

The full stack with the controller is measured by the experiments and
``bench_full_stack.py``. The process is pinned to one core where the OS allows it.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import threading
import time
from collections.abc import Callable

import mujoco
import numpy as np

from experiments.scripted import scripted_grasp
from fts3 import FTS3, FTS3TimeoutError, StaleStreamError
from handsim.physics import PhysicsWorld
from handsim.simulation import Simulation
from handsim.world import TIMESTEP_S, World
from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS
from rh8d.hand import RH8D

FRAME_STEPS = round(0.02 / TIMESTEP_S)
#: How far past the contact each finger's goal lies, rad: a grip below the current limit (a
#: saturated servo would trip its overload protection).
SQUEEZE_RAD = 0.05


def realtime_factor(run: Callable[[float], None], sim_seconds: float) -> float:
    """Simulated seconds per wall second of one ``run(sim_seconds)``."""
    start = time.perf_counter()
    run(sim_seconds)
    return sim_seconds / (time.perf_counter() - start)


#: Frames per slice: the cases take turns slice by slice, so a change of the machine's
#: speed (other jobs on the cores) falls on all of them alike.
SLICE_FRAMES = 5


def physics_cases(world: World) -> dict[str, Callable[[int], None]]:
    """The frame loops timed against bare ``mj_step`` on ``world``: each runs ``frames``
    (a frame index goes on from call to call, so the wiggles alternate)."""
    m, d = world.model, world.data
    targets, flange = world.actuator_targets(), world.flange_target()
    frame_s = FRAME_STEPS * TIMESTEP_S
    count = [0]

    def bare(frames: int) -> None:
        for _ in range(frames):
            mujoco.mj_step(m, d, nstep=FRAME_STEPS)

    def alone(frames: int) -> None:
        for _ in range(frames):
            world.step(FRAME_STEPS)
            world.pad_forces()

    def ramped(frames: int, moving: bool) -> None:
        for _ in range(frames):
            count[0] += 1
            wiggle = 1e-4 if count[0] % 2 else -1e-4  # a new target every frame, as a host
            world.set_actuator_targets(targets + wiggle, ramp_s=frame_s)
            world.set_flange_pose(flange.pos + np.array([0.0, 0.0, wiggle * 0.1 * moving]),
                                  flange.quat, ramp_s=frame_s)
            world.step(FRAME_STEPS)
            world.pad_forces()

    return {"bare mj_step, bottle held": bare, "physics alone, bottle held": alone,
            "physics + ramps, arm moving": lambda frames: ramped(frames, True),
            "physics + ramps, arm held": lambda frames: ramped(frames, False)}


def compare_physics(world: World, runs: int, sim_seconds: float) -> None:
    """Time the physics cases taking turns slice by slice, and print each one's speed, its
    ratio to bare ``mj_step`` (the median of the runs' ratios) and its cost per frame, and
    the cost of one fresh pad-force read (timed in the same turns)."""
    cases = physics_cases(world)
    frame_s = FRAME_STEPS * TIMESTEP_S
    slices = max(1, round(sim_seconds / frame_s / SLICE_FRAMES))
    for run in cases.values():
        run(SLICE_FRAMES)  # warm up
    factors: dict[str, list[float]] = {name: [] for name in cases}
    pads: list[float] = []
    names = list(cases)
    for _ in range(runs):
        spent = dict.fromkeys(names, 0.0)
        pad_spent = 0.0
        for k in range(slices):
            for name in names[k % len(names):] + names[:k % len(names)]:
                start = time.thread_time()
                cases[name](SLICE_FRAMES)
                spent[name] += time.thread_time() - start
            world.step(FRAME_STEPS)
            start = time.thread_time()
            world.pad_forces()
            pad_spent += time.thread_time() - start
        for name in names:
            factors[name].append(slices * SLICE_FRAMES * frame_s / spent[name])
        pads.append(pad_spent / slices * 1e6)
    world.set_actuator_targets(world.actuator_targets())
    bare = factors["bare mj_step, bottle held"]
    print(f"{'case (CPU time, taking turns)':32s} {'median':>10s} {'min':>8s} {'max':>8s} "
          f"{'x bare':>7s} {'us/frame':>9s}")
    for name, values in factors.items():
        ratio = statistics.median(v / b for v, b in zip(values, bare, strict=True))
        per_frame = frame_s / statistics.median(values) * 1e6
        print(f"{name:32s} {statistics.median(values):9.1f}x {min(values):7.1f}x "
              f"{max(values):7.1f}x {ratio:7.3f} {per_frame:9.0f}")
    print(f"{'pad forces, one fresh read':32s} {statistics.median(pads):9.1f} us "
          f"(min {min(pads):.1f}, max {max(pads):.1f})")


def held_bottle() -> World:
    """A world with the bottle in a firm tripod grasp, lifted 10 cm in a second."""
    world = World("bottle")
    flange = scripted_grasp(world)
    for i in range(1, 501):
        world.set_flange_pose(flange.pos + np.array([0.0, 0.0, 0.1 * i / 500]), flange.quat)
        world.step(1)
    return world


def squeeze_goals(world: PhysicsWorld) -> np.ndarray:
    """Where the servos hold the grasp: the fingers ``SQUEEZE_RAD`` past where they are."""
    goals: np.ndarray = world.actuator_positions() + np.where(np.arange(8) >= 4, SQUEEZE_RAD, 0.0)
    return goals


class Host:
    """The drivers on a lockstep simulation's ports, answering each frame from a thread."""

    def __init__(self, sim: Simulation) -> None:
        self.hand = RH8D.open(sim.control_port)
        self.sensors = FTS3(sim.sensor_port, stale_after_s=10.0)
        self._goals = squeeze_goals(sim.world)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._answer, name="bench host", daemon=True)
        self._thread.start()

    def _answer(self) -> None:
        frames = 0
        while not self._stop.is_set():
            try:
                self.sensors.wait_frame(0.2)
            except (FTS3TimeoutError, StaleStreamError):
                continue
            self.hand.read_state()
            wiggle = 0.004 if frames % 2 else -0.004
            self.hand.command({name: float(self._goals[i] + (wiggle if i >= 4 else 0.0))
                               for i, name in enumerate(ACTUATORS)})
            frames += 1

    def close(self) -> None:
        """Stop answering and close both drivers."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.hand.close()
        self.sensors.close()


def main() -> None:
    """Time every case and print its median and spread."""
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

    held = held_bottle()
    compare_physics(held, args.runs, args.sim_seconds)

    sim = Simulation(held, speed=math.inf)
    lockstep = Simulation(held_bottle(), speed=math.inf, lockstep=True, lockstep_timeout_s=0.5)
    host: list[Host] = []

    def servos_hold() -> None:
        """Goal registers that hold the grasp, written straight into the emulated servos."""
        joints = Calibration.model_validate({}).joints
        goals = squeeze_goals(held)
        for i, name in enumerate(ACTUATORS):
            registers = sim.hand.actuators[i].registers
            registers.write(30, 2, joints[name].to_ticks(float(goals[i])))
            registers.write(24, 1, 1)

    cases: list[tuple[str, Callable[[float], None], Callable[[], None] | None]] = [
        ("physics, hand free", run_free, None),
        ("simulation frames, no host", sim.run, servos_hold),
        ("simulation + drivers, lockstep", lockstep.run, lambda: host.append(Host(lockstep))),
    ]
    print(f"\n{'case (wall time)':32s} {'median':>10s} {'min':>8s} {'max':>8s}  (sim s per wall s, "
          f"{args.runs} runs of {args.sim_seconds:g} s)")
    try:
        for name, run, setup in cases:
            if setup is not None:
                setup()
            run(0.2)  # warm up
            factors = [realtime_factor(run, args.sim_seconds) for _ in range(args.runs)]
            print(f"{name:32s} {statistics.median(factors):9.1f}x {min(factors):7.1f}x "
                  f"{max(factors):7.1f}x")
        print(f"lockstep frames the host did not answer in time: "
              f"{lockstep.stats.lockstep_timeouts} of {lockstep.stats.frames}")
    finally:
        for h in host:
            h.close()
        sim.close()
        lockstep.close()
    lift = held.object_pose().pos[2] - held.spec.half_height
    print(f"after the runs the bottle is {lift * 1000:.0f} mm over the table (held: 100)")


if __name__ == "__main__":
    main()
