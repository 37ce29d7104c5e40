"""The baselines: the per-finger force law's band error, and their thread's life cycle.

Properties of :func:`experiments.baselines.finger_force_error` (each finger against the band
its own load asks for); a baseline over a real virtual hand whose sensor fails hands the
sensor's error to ``check()`` and ``close()`` exactly once.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import ControllerParams, FingertipReading, ReadingCounts
from experiments.baselines import OpenLoopGrasp, finger_force_error
from handsim import VirtualHand
from rh8d.hand import RH8D
from synergy.decoder import PostureDecoder

PARAMS = ControllerParams()
forces = st.floats(0.0, 30.0)


@settings(deadline=None)
@given(forces, forces, st.floats(0.0, 2.0), st.floats(0.0, 3.0))
def test_the_error_is_the_distance_outside_the_band_and_zero_inside(
        normal: float, tangential: float, band_n: float, ratio: float) -> None:
    params = PARAMS.model_copy(update={"band_n": band_n, "band_ratio": ratio})
    f_min = params.gain * tangential + params.force_offset_n
    f_max = f_min + ratio * params.gain * tangential + band_n
    error = finger_force_error(normal, tangential, params)
    if normal < f_min:
        assert error == pytest.approx(f_min - normal) and error > 0  # flex: too little
    elif normal > f_max:
        assert error == pytest.approx(f_max - normal) and error < 0  # open: too much
    else:
        assert error == 0.0


@settings(deadline=None)
@given(forces, forces, st.floats(0.0, 5.0))
def test_more_squeeze_never_asks_for_more_flexion(
        normal: float, tangential: float, more: float) -> None:
    assert finger_force_error(normal + more, tangential, PARAMS) <= finger_force_error(
        normal, tangential, PARAMS)


def test_the_band_widens_with_the_finger_load() -> None:
    """1 N above f_min is too much for a light load, inside the band for a heavy one."""
    light, heavy = 0.1, 2.0
    assert finger_force_error(PARAMS.band(light)[0] + 1.0, light, PARAMS) < 0
    assert finger_force_error(PARAMS.band(heavy)[0] + 1.0, heavy, PARAMS) == 0.0



class SensorGone(Exception):
    pass


class FailingFingertips:
    """A fingertip sensor (no FTS3) that reads nothing for ``good`` readings, then fails."""

    faults = (SensorGone,)

    def __init__(self, good: int) -> None:
        self._left = good
        self.readers: set[str] = set()

    def wait_reading(self, timeout_s: float) -> FingertipReading:
        self.readers.add(threading.current_thread().name)
        time.sleep(0.005)
        if self._left <= 0:
            raise SensorGone("the sensor is gone")
        self._left -= 1
        return FingertipReading(np.zeros(5), np.zeros((5, 3)), np.ones(5, bool),
                                time.monotonic())

    def counts(self) -> ReadingCounts:
        return ReadingCounts(0, 0)


def test_a_baseline_hands_its_threads_error_to_check_and_close_once() -> None:
    sensors = FailingFingertips(good=3)
    with VirtualHand(paced=False, sensors=False) as virtual, \
            RH8D.open(virtual.control_port) as hand:
        baseline = OpenLoopGrasp(hand, sensors, PostureDecoder.load(), PARAMS, 0.05, "tight")
        baseline.grasp("tripod")
        before = virtual.goal_writes
        baseline.start()
        deadline = time.monotonic() + 5.0
        with pytest.raises(SensorGone, match="gone") as info:
            while time.monotonic() < deadline:
                baseline.check()
                time.sleep(0.01)
        assert virtual.goal_writes - before == 3  # one command per good reading, then none
        assert sensors.readers == {"tight-loop"}
        # The sensor's own traceback travels with it.
        assert "wait_reading" in [entry.name for entry in info.traceback]
        baseline.check()  # handed over once: quiet from now on
        baseline.close()


def test_a_closed_baseline_stops_within_a_reading_and_stays_closed() -> None:
    sensors = FailingFingertips(good=10_000)
    with VirtualHand(paced=False, sensors=False) as virtual, \
            RH8D.open(virtual.control_port) as hand:
        baseline = OpenLoopGrasp(hand, sensors, PostureDecoder.load(), PARAMS, 0.05, "tight")
        baseline.start()
        time.sleep(0.05)
        start = time.monotonic()
        baseline.close()
        assert time.monotonic() - start < 0.5
        time.sleep(0.05)  # the bus applies the last SYNC_WRITE sent before the stop
        writes = virtual.goal_writes
        baseline.close()  # twice: harmless
        baseline.start()  # a closed baseline stays stopped
        time.sleep(0.05)
        baseline.close()
        assert virtual.goal_writes == writes
