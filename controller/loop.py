"""GraspLoop: runs :func:`controller.step` on a hand, paced by its fingertip sensors' readings.

It is the controller's one impure piece: one law step per sensor reading, reading in to
SYNC_WRITE out.

Each cycle: wait for the next reading of the fingertip sensors (any
:class:`controller.sensing.FingertipSensors`; an :class:`fts3.FTS3` is wrapped in
:class:`controller.sensing.FTS3Fingertips`) -> pad frames by forward kinematics of the
hand's present positions -> ``step`` -> the posture decoder -> one ``RH8D.command`` (one
SYNC_WRITE) -> the run log. There is no sleep and no clock of its own: the readings pace
it, and their intervals come from the sensor's clock when both readings carry it (for the
FTS3: ``FTS3.enable_time()``), from their arrival times otherwise.

Safe state. When the loop stops on a fault it stops sending and raises
:class:`LoopStopped` (its ``__cause__`` is the original error). Every servo keeps its
last goal, so a held object stays held, neither dropped nor squeezed harder; torque is
left as the firmware has it (a servo that raised a hardware alert has switched itself
off). Faults that stop it: a stalled or failed sensor stream (one of the sensors'
``faults``: no reading within their staleness limit or ``frame_timeout_s``), a lost link
to either port (the cable pulled, the emulator gone: ``LinkLostError``), a bus error or
hardware alert (also any non-zero hardware-error register, checked every ``state_every``
cycles), and more than ``max_held`` consecutive readings that the law's input policy held
(an invalid finger reads as missing).

A grasp in a few lines (``rh8d sim`` or a real hand; ``rh8d plot run.mcap`` draws it)::

    with RH8D.open(control_port) as hand, FTS3(sensor_port) as sensors, \
            GraspLoop(hand, sensors, PostureDecoder.load(), FixedArmPose(),
                      log="run.mcap") as loop:
        loop.grasp("tripod")
        loop.run(max_cycles=500)      # ten seconds of 50 Hz frames, in this thread

What Foxglove draws. The run log also carries the standard channels of
:mod:`controller.scene` (joints, frames, fingertip forces, grasp), at most
:data:`~controller.scene.SCENE_RATE_HZ` a second on the sensor's clock; the same messages go
to every :meth:`GraspLoop.add_scene_listener` (the live view). :meth:`GraspLoop.describe_scene`
adds the hand's URDF to the log and, in simulation, the object and the ground truth.
"""

from __future__ import annotations

import math
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controller.law import Command, ControllerState, GraspType, Mode, Observation, Request, step
from controller.params import ControllerParams
from controller.runlog import Run, RunLogWriter
from controller.scene import (
    Decimator,
    GroundTruth,
    ObjectShape,
    SceneEncoder,
    SceneListener,
    SceneSample,
)
from controller.sensing import FingertipReading, Sensors, fingertip_sensors
from rh8d.description import ACTUATORS, Side
from rh8d.errors import RH8DError
from seriallink import LinkError, Worker
from synergy.kinematics import fingertip_frames

FloatArray = NDArray[np.float64]
_T = TypeVar("_T")

#: Cycles of timing kept for the statistics (about three minutes at 50 Hz).
_TIMING_WINDOW = 10_000


class ArmPose(Protocol):
    """Where the hand is: whatever carries it (an arm, a table, a simulation)."""

    def hand_orientation(self) -> FloatArray:
        """World-from-hand-base rotation, (3, 3)."""
        ...


class FixedArmPose:
    """A hand that does not move, e.g. on a table; identity = forearm along world +z (up)."""

    def __init__(self, rotation: ArrayLike | None = None) -> None:
        r = np.eye(3) if rotation is None else np.array(rotation, dtype=np.float64)
        if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6) \
                or not np.isclose(np.linalg.det(r), 1.0, atol=1e-6):
            raise ValueError("rotation must be a 3x3 proper rotation matrix")
        self._rotation = r
        self._rotation.flags.writeable = False

    def hand_orientation(self) -> FloatArray:
        return self._rotation


class HandStateLike(Protocol):
    @property
    def positions_rad(self) -> Mapping[str, float]: ...
    @property
    def hardware_errors(self) -> Mapping[str, int]: ...


class HandLike(Protocol):
    """What the loop needs of :class:`rh8d.hand.RH8D`."""

    def read_state(self) -> HandStateLike: ...
    def command(self, targets: Mapping[str, float],
                speed: float | None = None) -> dict[str, float]: ...


class PostureLike(Protocol):
    @property
    def targets(self) -> dict[str, float]: ...


class DecoderLike(Protocol):
    """What the loop needs of :class:`synergy.PostureDecoder`."""

    size_range: tuple[float, float]
    grasp_types: tuple[str, ...]

    def decode(self, grasp_type: str, grasp_size_m: float,
               latent: ArrayLike | None = None) -> PostureLike: ...


class LoopStopped(RuntimeError):
    """The loop stopped on a fault and left the hand in its safe state (see the module)."""


@dataclass(frozen=True)
class LoopStats:
    """Cycle timing. Latency: reading arrival to SYNC_WRITE sent; CPU: this thread's CPU time
    per cycle from the reading's return to the logged cycle (the hand read every
    ``state_every`` cycles included); jitter: standard deviation of the intervals between
    writes (all seconds)."""

    cycles: int
    held: int
    missed_frames: int  # readings that arrived but were skipped (the loop fell behind)
    sensor_missed_frames: int  # readings the sensor's clock says never arrived
    latency_median_s: float
    latency_p99_s: float
    latency_max_s: float
    cpu_median_s: float
    jitter_s: float

    def summary(self) -> str:
        return (f"{self.cycles} cycles, {self.held} held, {self.missed_frames} frames missed "
                f"(+{self.sensor_missed_frames} lost by the sensor); latency median "
                f"{self.latency_median_s * 1e3:.2f} ms, p99 {self.latency_p99_s * 1e3:.2f} ms, "
                f"max {self.latency_max_s * 1e3:.2f} ms; CPU median "
                f"{self.cpu_median_s * 1e3:.3f} ms; jitter {self.jitter_s * 1e3:.2f} ms")


def _stopped_by(cause: object) -> LoopStopped:
    """What the loop raises when ``cause`` (a fault, or what it saw) stopped it."""
    return LoopStopped(f"grasp loop stopped, hand holds its last posture: {cause}")


def _median(values: deque[float]) -> float:
    return statistics.median(values) if values else math.nan


class GraspLoop:
    """The force-feedback grasp controller running on a hand.

    ``sensors`` is any :class:`controller.sensing.FingertipSensors`; an :class:`fts3.FTS3`
    is wrapped in :class:`controller.sensing.FTS3Fingertips` (its ``settings`` decompose
    the frames). ``grasp(type)``, ``release()`` and ``open()`` may be called from any
    thread; the next usable reading applies them. ``run()`` works in the caller's thread
    (for a bounded number of cycles or until ``until(command)`` is true); ``start()`` runs
    it in a thread and ``stop()`` ends it, raising there what stopped it.
    """

    def __init__(
        self,
        hand: HandLike,
        sensors: Sensors,
        decoder: DecoderLike,
        arm: ArmPose,
        *,
        params: ControllerParams | None = None,
        log: str | Path | None = None,
        latent: ArrayLike | None = None,
        side: Side = "right",
        speed: float | None = None,
        state_every: int = 5,
        max_held: int = 10,
        frame_timeout_s: float = 0.5,
        initial_grasp_type: GraspType = GraspType.TRIPOD,
        keep_history: bool = False,
    ) -> None:
        if state_every < 1 or max_held < 0 or not frame_timeout_s > 0:
            raise ValueError("state_every >= 1, max_held >= 0 and frame_timeout_s > 0 required")
        self.params = (params or ControllerParams()).with_size_range(decoder.size_range)
        self._hand, self._decoder, self._arm = hand, decoder, arm
        self._sensors = fingertip_sensors(sensors)
        #: What stops the loop in its safe state: a sensor fault, a port gone, a bus error.
        self._faults: tuple[type[Exception], ...] = (
            *self._sensors.faults, RH8DError, LinkError, OSError)
        self._latent = None if latent is None else np.asarray(latent, dtype=np.float64)
        self._side: Side = side
        self._speed = speed
        self._state_every = state_every
        self._max_held = max_held
        self._frame_timeout_s = frame_timeout_s
        self._state = ControllerState.initial(self.params, initial_grasp_type)
        self._log = None if log is None else RunLogWriter(log, self.params, self._state)
        self._initial_state = self._state
        #: Every cycle's (stamp, observation, command, latency), when ``keep_history``.
        self._history: list[tuple[float, Observation, Command, float]] | None = \
            [] if keep_history else None
        self._lock = threading.Lock()
        self._pending: tuple[Request, GraspType | None] = (Request.NONE, None)
        self._last: Command | None = None
        self._pads_q = np.zeros(len(ACTUATORS))
        self._pads = fingertip_frames(self._pads_q, side, "base")[1]
        self._prev: FingertipReading | None = None
        self._held_run = 0
        self._cycles = 0
        self._held = 0
        self._frames_at_start: int | None = None
        self._frames_seen = 0
        self._sensor_missed_at_start = 0
        self._latency: deque[float] = deque(maxlen=_TIMING_WINDOW)
        self._cpu: deque[float] = deque(maxlen=_TIMING_WINDOW)
        self._write_times: deque[float] = deque(maxlen=_TIMING_WINDOW)
        self._stop = threading.Event()  # ends run(), in this thread or the background one
        self._running = threading.Lock()
        self._worker: Worker | None = None
        self._scene = SceneEncoder(side)
        self._scene_due = Decimator()
        self._scene_listeners: list[SceneListener] = []
        self._truth: Callable[[], GroundTruth] | None = None

    # -- what a viewer sees ---------------------------------------------------------------

    def describe_scene(self, *, urdf: str | None = None,
                       truth: Callable[[], GroundTruth] | None = None,
                       object_shape: ObjectShape | None = None) -> None:
        """Tell the standard channels what the loop cannot know: the hand's URDF (attached
        to the run log), and in simulation ``truth()`` (the base's and the object's poses,
        asked at the channels' rate) and the object's shape. Call it before the run."""
        if urdf is not None and self._log is not None:
            self._log.attach_urdf(0.0, urdf, f"rh8d_{self._side}.urdf")
        if truth is not None:
            self._truth = truth
        if object_shape is not None:
            self._scene.object_shape = object_shape

    def add_scene_listener(self, listener: SceneListener) -> None:
        """Hand every message of the standard channels to ``listener(time_s, messages)`` as
        it is made, in the loop's thread (it must be quick and must not raise)."""
        self._scene_listeners.append(listener)

    # -- the operator ---------------------------------------------------------------------

    def grasp(self, grasp_type: GraspType | str = GraspType.TRIPOD) -> None:
        """Close on the object with this grasp type (from the present grasp size)."""
        kind = GraspType(grasp_type)
        if kind.value not in self._decoder.grasp_types:
            raise ValueError(f"the decoder has no {kind.value!r} grasp; it has "
                             f"{self._decoder.grasp_types}")
        self._request(Request.GRASP, kind)

    def release(self) -> None:
        """Let go now (as a detected support would), opening in proportion to the squeeze."""
        self._request(Request.RELEASE, None)

    def open(self) -> None:
        """Open the hand fully."""
        self._request(Request.OPEN, None)

    def _request(self, request: Request, grasp_type: GraspType | None) -> None:
        with self._lock:
            self._pending = (request, grasp_type)

    @property
    def mode(self) -> Mode:
        """The mode of the last command sent (OPEN before the first)."""
        with self._lock:
            return self._state.mode

    @property
    def last_command(self) -> Command | None:
        with self._lock:
            return self._last

    @property
    def ready_to_lift(self) -> bool:
        """Whether the grasp holds steady: in GRASP, every active finger touching with the
        mean normal force in the band for ``params.ready_frames`` frames (counted only with
        an extension of :class:`ControllerParams` on)."""
        with self._lock:
            state = self._state
        return state.mode is Mode.GRASP and state.ready_count >= self.params.ready_frames

    # -- running --------------------------------------------------------------------------

    def run(self, max_cycles: int | None = None,
            until: Callable[[Command], bool] | None = None) -> LoopStats:
        """Run cycles in this thread until ``max_cycles``, ``until(command)``, or ``stop()``.

        Raises :class:`LoopStopped` on a fault, after putting the hand in its safe state.
        Calling it again resumes (the first frame after a pause is held as stale).
        """
        def cycles() -> None:
            done = 0
            while not self._stop.is_set() and (max_cycles is None or done < max_cycles):
                cmd = self._cycle()
                done += 1
                if until is not None and until(cmd):
                    break

        self._in_this_thread(cycles)
        return self.stats()

    def cycle(self) -> Command:
        """One cycle in this thread: the next reading in, its SYNC_WRITE out; the command.

        What :meth:`run` repeats, for a host that owns the thread, e.g. a lockstep
        simulation answering each of its frames at once. Raises :class:`LoopStopped` like
        ``run``.
        """
        return self._in_this_thread(self._cycle)

    def _in_this_thread(self, body: Callable[[], _T]) -> _T:
        """``body()`` with cycles allowed here (no other thread runs them) and faults turned
        into LoopStopped (a plain call, not a context manager: it runs once a frame)."""
        if not self._running.acquire(blocking=False):
            raise RuntimeError("the loop is already running in another thread")
        try:
            if self._frames_at_start is None:
                self._begin()
            return body()
        except LoopStopped:
            raise
        except self._faults as err:  # a port went away
            raise _stopped_by(err) from err
        finally:
            self._running.release()

    def _begin(self) -> None:
        counts = self._sensors.counts()
        self._frames_at_start = self._frames_seen = counts.received
        self._sensor_missed_at_start = counts.lost
        self._read_hand()

    def start(self) -> None:
        """Run in a background thread until :meth:`stop`."""
        if self._worker is not None:
            raise RuntimeError("the loop is already running")
        self._stop.clear()
        self._worker = Worker(lambda _stop: self.run(), name="grasp-loop", stop=self._stop)
        self._worker.start()

    def stop(self, timeout: float = 2.0) -> LoopStats:
        """End the run (waiting at most ``timeout`` s for a background one to end); raises
        what stopped the background run if it stopped on its own.

        A background run that does not end in time is still running: the next ``stop()``
        waits for it again (and raises what it ended on).
        """
        self._stop.set()
        worker, self._worker = self._worker, None
        if worker is not None and not worker.stop(timeout):
            self._worker = worker
        return self.stats()

    @property
    def running(self) -> bool:
        return self._worker is not None and self._worker.alive

    def close(self) -> None:
        """Stop a background run (if any) and finish the run log."""
        try:
            if self._worker is not None:
                self.stop()
        finally:
            if self._log is not None:
                self._log.close()

    def __enter__(self) -> GraspLoop:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # -- one cycle ------------------------------------------------------------------------

    def _cycle(self) -> Command:
        """One reading in, one SYNC_WRITE out. Errors propagate unwrapped (``run`` wraps them)."""
        reading = self._sensors.wait_reading(self._frame_timeout_s)
        cpu0 = time.thread_time()
        self._frames_seen = self._sensors.counts().received  # this one and every one before
        if self._cycles and self._cycles % self._state_every == 0:
            self._read_hand()
        normal_n, tangential_n = reading.usable()
        with self._lock:
            request, grasp_type = self._pending
        obs = Observation(normal_n, tangential_n, self._pads, self._arm.hand_orientation(),
                          self._interval(reading), request, grasp_type)
        state, cmd = step(self._state, obs, self.params)
        posture = self._decoder.decode(cmd.grasp_type.value, cmd.grasp_size_m, self._latent)
        # The new state is visible before the write goes out: whoever waits for the write (a
        # lockstep simulation, then the script's mode checks) must see this cycle's mode, not
        # the last one's, or the script's steps fall one frame later depending on timing.
        with self._lock:
            self._state, self._last = state, cmd
            if cmd.hold is None and self._pending == (request, grasp_type):
                self._pending = (Request.NONE, None)
        sent = self._hand.command(posture.targets, self._speed)
        written = time.monotonic()
        if self._log is not None or self._history is not None or self._scene_listeners:
            # stamped on the sensor's clock: simulated time at any speed
            stamp = reading.host_time_s if reading.sensor_time_s is None \
                else reading.sensor_time_s
            if self._log is not None:
                self._log.write(stamp, obs, cmd, sent, written - reading.host_time_s)
            if self._history is not None:
                self._history.append((stamp, obs, cmd, written - reading.host_time_s))
            if (self._log is not None or self._scene_listeners) and self._scene_due(stamp):
                self._publish_scene(stamp, obs, cmd)
        self._account(reading, cmd, written, time.thread_time() - cpu0)
        if self._held_run > self._max_held:
            raise _stopped_by(f"{self._held_run} consecutive frames held ({cmd.hold})")
        return cmd

    def _publish_scene(self, stamp: float, obs: Observation, cmd: Command) -> None:
        """The standard channels at this cycle, to the log and the listeners."""
        truth = None if self._truth is None else self._truth()
        messages = self._scene.messages(SceneSample(
            stamp, self._pads_q, obs.normal_n, obs.tangential_n, obs.hand_orientation, cmd,
            truth))
        if self._log is not None:
            self._log.write_scene(stamp, messages)
        for listener in self._scene_listeners:
            listener(stamp, messages)

    def history(self) -> Run:
        """The cycles so far as a :class:`~controller.runlog.Run`, what reading the run log
        back gives (with ``keep_history=True``; ValueError otherwise): a plot without the
        file."""
        if self._history is None:
            raise ValueError("the loop keeps no history: make it with keep_history=True")
        kept = list(self._history)
        return Run(self.params, self._initial_state,
                   np.array([k[0] for k in kept], dtype=np.float64),
                   tuple(k[1] for k in kept), tuple(k[2] for k in kept),
                   np.array([k[3] for k in kept], dtype=np.float64))

    def _interval(self, reading: FingertipReading) -> float:
        """Seconds since the previous reading, on the sensor's clock when both carry it (the
        first: its age, so one that waited long before the loop began counts stale)."""
        prev, self._prev = self._prev, reading
        if prev is None:
            return max(0.0, time.monotonic() - reading.host_time_s)
        if reading.sensor_time_s is not None and prev.sensor_time_s is not None:
            return reading.sensor_time_s - prev.sensor_time_s
        return reading.host_time_s - prev.host_time_s

    def _read_hand(self) -> None:
        """Pad frames from the present positions (kept until the next read, and computed
        again only if a position changed), and the hardware-error check."""
        state = self._hand.read_state()
        faulty = {joint: bits for joint, bits in state.hardware_errors.items() if bits}
        if faulty:
            raise _stopped_by(f"hardware error registers {faulty}")
        q = np.array([state.positions_rad[name] for name in ACTUATORS])
        if q.tobytes() != self._pads_q.tobytes():  # a hand at rest reads the same ticks
            self._pads_q, self._pads = q, fingertip_frames(q, self._side, "base")[1]

    def _account(self, reading: FingertipReading, cmd: Command, written: float,
                 cpu_s: float) -> None:
        self._cycles += 1
        self._held_run = self._held_run + 1 if cmd.hold is not None else 0
        self._held += cmd.hold is not None
        self._latency.append(written - reading.host_time_s)
        self._cpu.append(cpu_s)
        self._write_times.append(written)

    def stats(self) -> LoopStats:
        """Timing and counts since the loop began."""
        lost = self._sensors.counts().lost
        start = self._frames_seen if self._frames_at_start is None else self._frames_at_start
        latency = sorted(self._latency)
        intervals = np.diff(np.array(self._write_times))
        return LoopStats(
            cycles=self._cycles,
            held=self._held,
            missed_frames=max(0, self._frames_seen - start - self._cycles),
            sensor_missed_frames=lost - self._sensor_missed_at_start,
            latency_median_s=_median(self._latency),
            latency_p99_s=latency[min(len(latency) - 1, int(0.99 * len(latency)))]
            if latency else math.nan,
            latency_max_s=latency[-1] if latency else math.nan,
            cpu_median_s=_median(self._cpu),
            jitter_s=float(np.std(intervals)) if len(intervals) > 1 else math.nan,
        )
