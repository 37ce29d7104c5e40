"""The physics-backed virtual hand as a product: owns simulated time and paces it by sensor frames.

``Simulation`` binds a physics world, a :class:`VirtualHand` driven by it, and an FTS3 board.

::

    with Simulation("bottle", speed=5.0) as sim:
        sim.on_frame(arm_script)            # fn(t_s) each frame, in the simulation thread
        sim.start()                         # frames in a background thread
        hand = RH8D.open(sim.control_port)  # any host, byte for byte over ptys
        sensors = FTS3(sim.sensor_port)
        ...
        sim.stop()

Every sensor period (the board's, 20 ms unless the host sends ``setperiod``) a frame runs
the frame callbacks with the simulated time, steps the physics in substeps of the world's
``timestep_s`` (advancing the virtual servos every ``servo_update_s``), and emits one
sensor line with the pad forces at that instant. Then it paces:

* ``speed=1`` (default) sleeps to the real-time deadline, ``speed=k`` runs k times faster,
  ``speed=math.inf`` as fast as the CPU allows;
* ``lockstep=True`` also waits, after each frame, until a goal write (the controller's
  SYNC_WRITE) that arrived after the frame was emitted has been applied, at most
  ``lockstep_timeout_s`` of wall time. A controller that answers every frame then sees
  the same physics at any speed.

Transport. On ptys (``transport="pty"``) any host, in this process or another, opens
``control_port`` and ``sensor_port`` and answers from its own threads, as above. In process
(``"memory"``, :mod:`seriallink.memory`) the ports are ``mem://`` names that only this
process can open, and a host that owns the simulation's thread hands it its per-frame
answer with :meth:`answer_with`: called right after each frame's sensor line, in the
simulation's thread, it reads the line and writes its goals, which the emulated servos
apply before the call returns. The bytes and the order of events are those of the lockstep
on ptys; what is gone is the kernel, the thread hops and the waiting.

The bus replies at the wire speed only at ``speed <= 1`` (``bus_paced`` overrides), since
wire pacing at 1 Mbaud would cap a fast simulation. Pose accessors (:meth:`object_pose`,
:meth:`flange_pose`, :meth:`hand_orientation`) take the simulation's lock, so an arm-pose
source for the controller can call them from its own thread. Change the world (flange
poses, the person, added mass) from a frame callback, or while holding ``sim.lock``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from fts3.emulator import VirtualFTS3Board
from handsim.hand import VirtualHand
from handsim.objects import ObjectSpec
from handsim.physics import PhysicsWorld, Pose
from handsim.physics_plant import PadForceSource, PhysicsPlant
from handsim.rotations import FloatArray
from handsim.world import World
from rh8d.calibration import Calibration
from seriallink.endpoint import TRANSPORTS, Transport
from seriallink.worker import Worker

#: Standard deviation of the board's noise per axis, N (an assumption: a few mN).
DEFAULT_SENSOR_NOISE_N = 0.003
#: How often the virtual servos take a new goal and report, seconds of simulated time: once
#: a frame, since a host reads and writes them once a frame (the world's position actuators
#: are the servos' fast inner loop).
DEFAULT_SERVO_UPDATE_S = 0.02
#: A frame later than this behind its real-time deadline resets the schedule (no catch-up).
_MAX_LAG_S = 0.1

FrameCallback = Callable[[float], None]
#: A host's answer to one frame (see :meth:`Simulation.answer_with`).
FrameAnswer = Callable[[], object]


@dataclass
class SimulationStats:
    """What the pacing did: frames run, lockstep waits that timed out (or, with a host
    answering in this thread, frames its answer wrote no goal for), late frames."""

    frames: int = 0
    lockstep_timeouts: int = 0
    late_frames: int = 0
    wall_s: float = 0.0
    sim_s: float = 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second so far."""
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


class SimulationError(RuntimeError):
    """The simulation thread stopped on an error (a frame callback's, or the physics')."""


class Simulation:
    """A physics-backed virtual RH8D with FTS3 sensors on two ptys; time is the frames'."""

    def __init__(
        self,
        world: PhysicsWorld | str | ObjectSpec = "bottle",
        *,
        speed: float = 1.0,
        lockstep: bool = False,
        lockstep_timeout_s: float = 1.0,
        sensor_noise_n: float = DEFAULT_SENSOR_NOISE_N,
        seed: int = 0,
        calibration: Calibration | None = None,
        servo_update_s: float = DEFAULT_SERVO_UPDATE_S,
        bus_paced: bool | None = None,
        transport: Transport = "pty",
    ) -> None:
        if transport not in TRANSPORTS:
            raise ValueError(f"transport must be one of {TRANSPORTS}, got {transport!r}")
        if not speed > 0:
            raise ValueError(f"speed must be positive (math.inf: unpaced), got {speed}")
        if not lockstep_timeout_s > 0:
            raise ValueError(f"lockstep_timeout_s must be positive, got {lockstep_timeout_s}")
        if not (sensor_noise_n >= 0 and math.isfinite(sensor_noise_n)):
            raise ValueError(f"sensor_noise_n must be a finite value >= 0, got {sensor_noise_n}")
        self.world: PhysicsWorld = (World(world) if isinstance(world, str | ObjectSpec)
                                    else world)
        if not servo_update_s >= self.world.timestep_s:
            raise ValueError(f"servo_update_s must be at least one step, "
                             f"{self.world.timestep_s} s")
        self.speed = speed
        self.lockstep = lockstep
        self.lockstep_timeout_s = lockstep_timeout_s
        self._servo_steps = round(servo_update_s / self.world.timestep_s)
        self.plant = PhysicsPlant(self.world, calibration)
        self.transport: Transport = transport
        self.hand = VirtualHand(
            self.world.side, plant=self.plant, external_clock=True, sensors=False,
            paced=speed <= 1 if bus_paced is None else bus_paced, transport=transport,
        )
        try:
            self.board = VirtualFTS3Board(paced=False, force_source=PadForceSource(self.world),
                                          noise_n=sensor_noise_n, seed=seed,
                                          transport=transport)
        except BaseException:
            self.hand.close()
            raise
        self.board.start()
        self.control_port: str = self.hand.control_port
        self.sensor_port: str = self.board.path
        self.stats = SimulationStats()
        self.lock = threading.RLock()
        self._callbacks: list[FrameCallback] = []
        self._answer: FrameAnswer | None = None
        self._goal_writes = self.hand.goal_writes
        self._deadline: float | None = None
        self._worker: Worker | None = None
        self._closed = False

    # -- hooks and state for the arm script, the person and the controller's arm pose -----

    def on_frame(self, callback: FrameCallback) -> None:
        """Call ``callback(t_s)`` at the start of every frame, with the simulated time."""
        with self.lock:
            self._callbacks.append(callback)

    def answer_with(self, answer: FrameAnswer | None) -> None:
        """Call ``answer()`` after each frame's sensor line, in the frames' thread (None: stop).

        For a host in this thread on the in-process transport, e.g. ``loop.cycle`` of a
        :class:`~controller.loop.GraspLoop` whose FTS3 driver has no reader thread: it takes
        the place of the lockstep wait, so the next frame starts once it has returned. What
        it raises ends the frame (and :meth:`run_until`, or the background thread).
        """
        if answer is not None and self.transport != "memory":
            raise ValueError("answer_with needs the in-process transport: on ptys the host "
                             "answers from its own thread (lockstep)")
        with self.lock:
            self._answer = answer

    @property
    def time(self) -> float:
        """Simulated seconds."""
        with self.lock:
            return self.world.time

    def reset(self, obj: str | ObjectSpec | None = None, **kwargs: Any) -> None:
        """The world's ``reset`` between frames; the servos keep their goal registers."""
        with self.lock:
            self.world.reset(obj, **kwargs)
            self.plant.sync()

    def object_pose(self) -> Pose:
        with self.lock:
            return self.world.object_pose()

    def support_gap(self) -> float:
        """The object's least distance to the table or the box, m (the world's ``support_gap``)."""
        with self.lock:
            return self.world.support_gap()

    def object_in_hand(self) -> FloatArray:
        """The object's position in the hand-base frame (slip shows as its change), m."""
        with self.lock:
            return self.world.object_in_hand()

    def flange_pose(self) -> Pose:
        with self.lock:
            return self.world.flange_pose()

    def hand_orientation(self) -> FloatArray:
        """World-from-hand-base rotation (3, 3): an ``ArmPose`` for the controller."""
        with self.lock:
            return self.world.hand_orientation()

    def pad_forces(self) -> FloatArray:
        """The pad forces (5, 3) N in the pad frames, as the physics has them (no noise)."""
        with self.lock:
            return self.world.pad_forces()

    # -- running frames ---------------------------------------------------------------------

    def step_frame(self) -> None:
        """One sensor period: callbacks, physics and servos, one sensor line, then pacing."""
        wall_start = time.perf_counter()
        with self.lock:
            period = self.board.period_s
            for callback in self._callbacks:
                callback(self.world.time)
            remaining = round(period / self.world.timestep_s)
            while remaining > 0:
                n = min(self._servo_steps, remaining)
                self.world.step(n)
                self.hand.advance(n * self.world.timestep_s)
                remaining -= n
            self._goal_writes = self.hand.goal_writes  # the answer to this frame comes after
            self.board.emit()
            self.stats.frames += 1
            self.stats.sim_s += period
            answer = self._answer
        if answer is not None:
            answer()
            if self.hand.goal_writes == self._goal_writes:
                self.stats.lockstep_timeouts += 1
            self._goal_writes = self.hand.goal_writes
        self._pace(period, waits=answer is None)
        self.stats.wall_s += time.perf_counter() - wall_start

    def _pace(self, period: float, waits: bool) -> None:
        if self.lockstep and waits:
            seen = self.hand.wait_goal_write(self._goal_writes, self.lockstep_timeout_s)
            if seen == self._goal_writes:
                self.stats.lockstep_timeouts += 1
            self._goal_writes = seen
        if math.isinf(self.speed):
            return
        now = time.perf_counter()
        if self._deadline is None or now - self._deadline > _MAX_LAG_S:
            if self._deadline is not None:
                self.stats.late_frames += 1
            self._deadline = now
        self._deadline += period / self.speed
        delay = self._deadline - time.perf_counter()
        if delay > 0:
            time.sleep(delay)

    def run(self, duration_s: float) -> None:
        """Run frames in this thread for ``duration_s`` of simulated time."""
        end = self.time + duration_s - 1e-9
        while self.time < end:
            self.step_frame()

    def run_until(self, done: Callable[[], bool], max_s: float) -> bool:
        """Run frames until ``done()`` is true (checked after each frame) or ``max_s`` pass."""
        end = self.time + max_s
        while self.time < end:
            self.step_frame()
            if done():
                return True
        return False

    def start(self) -> Simulation:
        """Run frames in a background thread until :meth:`stop`."""
        if self._worker is None:
            self._worker = Worker(self._loop, name="rh8d-simulation").start()
        return self

    def _loop(self, stop: threading.Event) -> None:
        """Frames until ``stop``; an error ends it, kept for check() and stop()."""
        while not stop.is_set():
            self.step_frame()

    def check(self) -> None:
        """Raise :class:`SimulationError` if the background thread stopped on an error."""
        error = None if self._worker is None else self._worker.error
        if error is not None:
            raise _stopped(error) from error

    def wait_until(self, t_s: float, timeout_s: float) -> bool:
        """Block (the background thread running) until simulated time reaches ``t_s``."""
        give_up = time.monotonic() + timeout_s
        while self.time < t_s:
            self.check()
            if time.monotonic() > give_up:
                return False
            time.sleep(0.001)
        return True

    def stop(self) -> None:
        """Stop the background thread after its current frame; re-raise its error if any."""
        worker, self._worker = self._worker, None
        if worker is not None:
            try:
                worker.stop()
            except BaseException as error:
                raise _stopped(error) from error

    def close(self) -> None:
        """Stop, and close both ports. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self.stop()
        finally:
            self.hand.close()
            self.board.close()

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _stopped(error: BaseException) -> SimulationError:
    """The error :meth:`Simulation.check` and :meth:`Simulation.stop` raise for ``error``."""
    return SimulationError(f"the simulation stopped: {error!r}")
