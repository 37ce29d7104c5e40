"""Two baselines for the sweep: open-loop grasping at a fixed size, and per-finger force control.

They are what the synergy controller is compared with, on the same hand, sensors and objects.

* :class:`OpenLoopGrasp`: closes the synergy posture to a fixed grasp size and holds it,
  whatever the fingertips feel (the sweep runs a too-tight and a too-loose size).
* :class:`PerFingerForce`: no synergy; each active finger's flexion actuator is driven by
  its own force error, with the law's band per finger (``f_min_i = G |t_i| + f_offset``,
  ``f_max_i`` from :meth:`ControllerParams.band`) and low-pass filters; thumb adduction
  and the other joints stay at the pre-grasp posture.

Neither detects a support: the experiment script releases them when the object touches the
support or the person takes it (an oracle the synergy controller does not get). Both run
one step per sensor reading in their own thread, over the real drivers, like ``GraspLoop``,
and take the same sensors (any :class:`controller.sensing.FingertipSensors`, or an
:class:`fts3.FTS3`, wrapped).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from controller.law import ACTIVE_FINGERS, GraspType, Mode, band_error
from controller.loop import HandLike
from controller.params import ControllerParams
from controller.sensing import FingertipReading, Sensors, fingertip_sensors
from rh8d.description import ACTUATOR_RANGES, FINGERS, FLEXION_ACTUATOR
from seriallink import Worker
from synergy import PostureDecoder

#: Grasp-size change per frame of the open-loop closing and opening, m.
OPEN_LOOP_STEP_M = 0.001
#: Flexion change per newton of force error per frame of the per-finger controller, rad/N.
PER_FINGER_GAIN_RAD_PER_N = 0.01
#: Wall seconds to wait for a sensor reading.
FRAME_TIMEOUT_S = 2.0


class _FrameLoop:
    """One command per sensor reading in a thread; subclasses say what to command."""

    name = "baseline"

    def __init__(self, hand: HandLike, sensors: Sensors, decoder: PostureDecoder,
                 params: ControllerParams, grasp_type: GraspType = GraspType.TRIPOD) -> None:
        self._hand, self._decoder, self.params = hand, decoder, params
        self._sensors = fingertip_sensors(sensors)
        self._lock = threading.Lock()
        self._mode = Mode.OPEN
        self._grasp_type = grasp_type  # also the open hand's posture family
        self._stop = threading.Event()  # set once: a closed loop stays stopped
        self._worker: Worker | None = None

    @property
    def mode(self) -> Mode:
        with self._lock:
            return self._mode

    def grasp(self, grasp_type: GraspType | str) -> None:
        with self._lock:
            self._grasp_type = GraspType(grasp_type)
            self._mode = Mode.GRASP

    def release(self) -> None:
        with self._lock:
            if self._mode is Mode.GRASP:
                self._mode = Mode.RELEASE

    def detects_support(self) -> bool:
        return False

    def check(self) -> None:
        """Raise what stopped the thread (closing the loop), if it stopped on an error."""
        if self._worker is not None and self._worker.error is not None:
            self.close()

    def start(self) -> None:
        self._worker = Worker(self._run, name=f"{self.name}-loop", stop=self._stop).start()

    def close(self) -> None:
        """Stop the thread (waiting at most 5 s); raise what stopped it, if it stopped on an
        error. A thread that does not end in time is waited for again by the next call."""
        self._stop.set()
        worker, self._worker = self._worker, None
        if worker is not None and not worker.stop(5.0):
            self._worker = worker

    def _run(self, stop: threading.Event) -> None:
        """One command per reading until ``stop``; an error ends it, kept for close()."""
        while not stop.is_set():
            self.cycle()

    def cycle(self) -> None:
        """The next reading in, its command out, in this thread (what the thread repeats)."""
        reading = self._sensors.wait_reading(FRAME_TIMEOUT_S)
        with self._lock:
            targets = self._step(reading)
        self._hand.command(targets)

    def _posture(self, size_m: float) -> dict[str, float]:
        return dict(self._decoder.decode(self._grasp_type.value, size_m).targets)

    def _step(self, reading: FingertipReading) -> Mapping[str, float]:
        raise NotImplementedError


class OpenLoopGrasp(_FrameLoop):
    """Close the synergy posture to ``size_m`` and hold it (open again on release)."""

    def __init__(self, hand: HandLike, sensors: Sensors, decoder: PostureDecoder,
                 params: ControllerParams, size_m: float, name: str,
                 grasp_type: GraspType = GraspType.TRIPOD) -> None:
        super().__init__(hand, sensors, decoder, params, grasp_type)
        self.name = name
        self._open = params.size_range_m[1]
        self._target = float(np.clip(size_m, *params.size_range_m))
        self._size = self._open

    def holding(self) -> bool:
        with self._lock:
            return self._mode is Mode.GRASP and self._size <= self._target

    def _step(self, reading: FingertipReading) -> Mapping[str, float]:
        if self._mode is Mode.GRASP:
            self._size = max(self._size - OPEN_LOOP_STEP_M, self._target)
        elif self._mode is Mode.RELEASE:
            self._size = min(self._size + OPEN_LOOP_STEP_M, self._open)
            if self._size >= self._open:
                self._mode = Mode.OPEN
        return self._posture(self._size)


def finger_force_error(normal_n: float, tangential_n: float, params: ControllerParams) -> float:
    """How far one finger's filtered normal force lies outside the band its own tangential
    load asks for, N: positive below ``f_min`` (flex), negative above ``f_max``, else 0."""
    return band_error(normal_n, *params.band(tangential_n))


class PerFingerForce(_FrameLoop):
    """Each active finger's flexion follows its own force error (no synergy, no support)."""

    name = "per_finger"

    def __init__(self, hand: HandLike, sensors: Sensors, decoder: PostureDecoder,
                 params: ControllerParams, grasp_type: GraspType = GraspType.TRIPOD) -> None:
        super().__init__(hand, sensors, decoder, params, grasp_type)
        self._open = self._posture(params.size_range_m[1])
        self._targets = dict(self._open)
        self._fn = np.zeros(len(FINGERS))
        self._ft = np.zeros(len(FINGERS))
        self._in_band = False

    def holding(self) -> bool:
        with self._lock:
            return self._mode is Mode.GRASP and self._in_band

    def _step(self, reading: FingertipReading) -> Mapping[str, float]:
        p = self.params
        active = list(ACTIVE_FINGERS[self._grasp_type])
        normal_n, tangential_n = reading.usable()  # an invalid finger reads 0
        fn = np.nan_to_num(normal_n)
        ft = np.linalg.norm(np.nan_to_num(tangential_n), axis=1)
        self._fn = p.alpha_normal * fn + (1 - p.alpha_normal) * self._fn
        self._ft = p.alpha_tangential * ft + (1 - p.alpha_tangential) * self._ft
        if self._mode is Mode.GRASP:
            in_band = True
            for i in active:
                joint = FLEXION_ACTUATOR[FINGERS[i]]
                error = finger_force_error(float(self._fn[i]), float(self._ft[i]), p)
                in_band = in_band and error <= 0.0
                rng = ACTUATOR_RANGES[joint]
                self._targets[joint] = float(np.clip(
                    self._targets[joint] + PER_FINGER_GAIN_RAD_PER_N * error,
                    rng.lower, rng.upper))
            self._in_band = in_band
        elif self._mode is Mode.RELEASE:
            opened = True
            for joint, angle in self._open.items():
                step = float(np.clip(angle - self._targets[joint], -0.02, 0.02))
                self._targets[joint] += step
                opened = opened and abs(angle - self._targets[joint]) < 1e-9
            if opened:
                self._mode = Mode.OPEN
        return self._targets


def open_loop_factory(size_m: float, name: str) -> Callable[..., OpenLoopGrasp]:
    """A controller factory for the experiment rig: open loop at ``size_m``."""
    def make(hand: HandLike, sensors: Sensors, decoder: PostureDecoder, arm: object,
             params: ControllerParams, log: Path | None, grasp_type: GraspType) -> OpenLoopGrasp:
        return OpenLoopGrasp(hand, sensors, decoder, params, size_m, name, grasp_type)
    return make


def per_finger_factory(hand: HandLike, sensors: Sensors, decoder: PostureDecoder,
                       arm: object, params: ControllerParams,
                       log: Path | None, grasp_type: GraspType) -> PerFingerForce:
    """A controller factory for the experiment rig: per-finger force control."""
    return PerFingerForce(hand, sensors, decoder, params, grasp_type)


