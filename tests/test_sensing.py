# The sensor seam: the FTS3 as one FingertipSensors, and a second sensor driving the grasp loop.
""":mod:`controller.sensing`: FTS3 frames as readings (a property test of the conversion),
the automatic wrap of an :class:`fts3.FTS3` over a real pty, and a sensor that is no FTS3
at all (a synthetic one written here, replacing the whole sensor above any serial port)
driving :class:`controller.GraspLoop` and the per-finger baseline on the virtual hand.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import fts3
from controller import (
    Command,
    ControllerParams,
    FingertipReading,
    FingertipSensors,
    FixedArmPose,
    FTS3Fingertips,
    GraspLoop,
    Hold,
    LoopStopped,
    Mode,
    ReadingCounts,
    fingertip_sensors,
    read_run,
)
from controller.sensing import reading_from_frame
from experiments.baselines import PerFingerForce
from fts3.emulator import EmptySensor, VirtualFTS3Board
from handsim import VirtualHand
from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS, FLEXION_ACTUATOR
from rh8d.hand import RH8D
from synergy.decoder import PostureDecoder
from synergy.kinematics import grasp_size

#: The paper's idealised contact (every active pad pressed alike, loads in the pad planes),
#: so the paper's tangential force model; loop gain K * stiffness = 0.004 * 150 = 0.6 < 1.
PARAMS = ControllerParams(k_grasp_m_per_n=0.004, force_offset_n=0.25, force_model="pad_shear")
STIFFNESS_N_PER_M = 150.0
WIDTH_M = 0.10
ACTIVE = [0, 1, 2]  # tripod: thumb, index, middle
GOAL_POSITION = 30  # register address (2 bytes)
IDS = {name: 31 + i for i, name in enumerate(ACTUATORS)}


class SensorGone(Exception):
    """The synthetic sensor's own fault type."""


class SyntheticFingertips:
    """A fingertip sensor that is no FTS3: each reading presses the active pads with
    ``stiffness * overlap`` of an object ``WIDTH_M`` wide against the goal posture the
    hand's servos hold (what the loop's SYNC_WRITE put in their registers), plus
    ``shear_n`` along each pad's y axis. A reading comes ``period_s`` after the last one
    is asked for, stamped ``period_s`` later on its own clock."""

    faults = (SensorGone,)

    def __init__(self, hand: VirtualHand, period_s: float = 0.005) -> None:
        self._hand = hand
        self._period_s = period_s
        self._k = 0
        self.shear_n = 0.0
        self.invalid: list[int] = []  # fingers it reports as unread (with finite numbers)
        self.broken = False

    def squeeze_n(self) -> float:
        ticks = [self._hand.servo(IDS[n]).registers.read(GOAL_POSITION, 2) for n in ACTUATORS]
        cal = Calibration()
        q = np.array([cal.joints[n].to_rad(t) for n, t in zip(ACTUATORS, ticks, strict=True)])
        return STIFFNESS_N_PER_M * max(0.0, WIDTH_M - float(grasp_size(q)))

    def wait_reading(self, timeout_s: float) -> FingertipReading:
        if self.broken:
            raise SensorGone("the synthetic sensor is gone")
        self._k += 1
        time.sleep(self._period_s)
        normal, tangential = np.zeros(5), np.zeros((5, 3))
        squeeze = self.squeeze_n()
        normal[ACTIVE] = squeeze
        tangential[ACTIVE, 1] = self.shear_n if squeeze > 0 else 0.0
        valid = np.ones(5, dtype=bool)
        valid[self.invalid] = False
        return FingertipReading(normal, tangential, valid, time.monotonic(),
                                self._k * self._period_s)

    def counts(self) -> ReadingCounts:
        return ReadingCounts(self._k, 0)


@pytest.fixture
def synthetic() -> Iterator[tuple[VirtualHand, RH8D, SyntheticFingertips]]:
    with VirtualHand(paced=False, sensors=False) as virtual, \
            RH8D.open(virtual.control_port) as hand:
        yield virtual, hand, SyntheticFingertips(virtual)


@pytest.fixture(scope="module")
def decoder() -> PostureDecoder:
    return PostureDecoder.load()


# -- the FTS3 as one implementation -------------------------------------------------------

raw_forces = hnp.arrays(np.float64, (5, 3), elements=st.one_of(
    st.floats(-30.0, 30.0), st.just(np.nan)))
conventions = st.builds(fts3.SensorConvention, normal_axis=st.sampled_from([0, 1, 2]),
                        pressing_sign=st.sampled_from([-1, 1]),
                        tangent_signs=st.tuples(st.sampled_from([-1, 1]),
                                                st.sampled_from([-1, 1])))
sensor_settings = st.builds(fts3.SensorSettings,
                            sensors=st.tuples(*[conventions] * 5))


@settings(deadline=None)
@given(raw_forces, st.one_of(st.none(), st.floats(0.0, 1e6)), st.floats(0.0, 1e6),
       sensor_settings)
def test_an_fts3_frame_reads_as_its_decomposition_valid_where_every_axis_came(
        forces: np.ndarray, board_time: float | None, host_time: float,
        conventions: fts3.SensorSettings) -> None:
    frame = fts3.ForceFrame(board_time, host_time, forces)
    reading = reading_from_frame(frame, conventions)
    expected = fts3.decompose(frame, conventions)
    np.testing.assert_array_equal(reading.normal_n, expected.normal_n)
    np.testing.assert_array_equal(reading.tangential_n, expected.tangential_n)
    assert reading.valid.tolist() == [not np.isnan(row).any() for row in forces]
    assert reading.host_time_s == host_time and reading.sensor_time_s == board_time


finite = st.floats(-30.0, 30.0)


@given(hnp.arrays(np.float64, 5, elements=finite), hnp.arrays(np.float64, (5, 3),
       elements=finite), hnp.arrays(np.bool_, 5))
def test_usable_forces_hide_every_invalid_finger_and_keep_the_others(
        normal: np.ndarray, tangential: np.ndarray, valid: np.ndarray) -> None:
    reading = FingertipReading(normal, tangential, valid, 0.0)
    fn, ft = reading.usable()
    np.testing.assert_array_equal(fn[valid], normal[valid])
    np.testing.assert_array_equal(ft[valid], tangential[valid])
    assert np.isnan(fn[~valid]).all() and np.isnan(ft[~valid]).all()
    if valid.all():
        assert fn is reading.normal_n and ft is reading.tangential_n  # no copy per cycle


@pytest.mark.parametrize(("normal", "tangential", "valid", "name"), [
    (np.zeros(4), np.zeros((5, 3)), np.ones(5, bool), "normal_n"),
    (np.zeros(5), np.zeros((5, 2)), np.ones(5, bool), "tangential_n"),
    (np.zeros(5), np.zeros((5, 3)), np.ones(3, bool), "valid"),
])
def test_a_reading_of_the_wrong_shape_is_refused(normal: np.ndarray, tangential: np.ndarray,
                                                 valid: np.ndarray, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        FingertipReading(normal, tangential, valid, 0.0)


def test_an_fts3_driver_is_wrapped_and_reads_through_the_pty() -> None:
    load = np.tile([-1.5, 0.2, -0.1], (5, 1))  # pressing reads negative X
    with VirtualFTS3Board(paced=False, force_source=load) as board, \
            fts3.FTS3(board.path, stale_after_s=2.0) as driver:
        sensors = fingertip_sensors(driver)
        assert isinstance(sensors, FTS3Fingertips) and sensors.driver is driver
        assert isinstance(sensors, FingertipSensors)
        driver.enable_time()
        board.inject(EmptySensor(sensor=3, frames=1))
        board.emit()
        reading = sensors.wait_reading(1.0)
        assert reading.valid.tolist() == [True, True, True, False, True]
        np.testing.assert_allclose(reading.normal_n[[0, 1, 2, 4]], 1.5)
        np.testing.assert_allclose(reading.tangential_n[0], [0.0, 0.2, -0.1])
        assert reading.sensor_time_s == pytest.approx(0.02, abs=1e-9)  # the board clock: 1 period
        assert sensors.counts() == ReadingCounts(driver.stats.frames, 0) == (1, 0)
        with pytest.raises(sensors.faults) as info:
            sensors.wait_reading(0.05)  # nothing new: the driver's timeout, one of the faults
        assert isinstance(info.value, fts3.FTS3TimeoutError)


def test_an_implementation_is_taken_as_it_is_and_anything_else_refused(
        synthetic: tuple[VirtualHand, RH8D, SyntheticFingertips],
        decoder: PostureDecoder) -> None:
    _, hand, sensors = synthetic
    assert fingertip_sensors(sensors) is sensors
    with pytest.raises(TypeError, match="FingertipSensors"):
        fingertip_sensors(object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"fts3\.FTS3"):
        GraspLoop(hand, np.zeros((5, 3)), decoder, FixedArmPose())  # type: ignore[arg-type]


# -- a second implementation driving the controllers -----------------------------------------

def _in_band(cmd: Command) -> bool:
    return cmd.mode is Mode.GRASP and cmd.f_min_n <= cmd.normal_hat_n <= cmd.f_max_n


def _settle(loop: GraspLoop) -> list[Command]:
    """Run until the force sat in the band for 10 readings in a row; every command."""
    seen: list[Command] = []

    def settled(cmd: Command) -> bool:
        seen.append(cmd)
        return len(seen) >= 10 and all(_in_band(c) for c in seen[-10:])

    loop.run(max_cycles=300, until=settled)
    assert all(_in_band(c) for c in seen[-10:]), seen[-1]
    return seen


def test_a_synthetic_sensor_drives_a_grasp_on_the_virtual_hand(
        synthetic: tuple[VirtualHand, RH8D, SyntheticFingertips],
        decoder: PostureDecoder, tmp_path: Path) -> None:
    """The loop closes until the synthetic forces reach the band, tightens when their shear
    rises, holds on a finger the sensor calls invalid (its numbers finite), and stops in its
    safe state on the sensor's own fault type; intervals and log stamps are the sensor's
    clock, not the arrival times."""
    virtual, hand, sensors = synthetic
    open_goal = virtual.servo(IDS["index_flexion"]).registers.read(GOAL_POSITION, 2)
    log = tmp_path / "run.mcap"
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS, max_held=5,
                   log=log) as loop:
        loop.run(max_cycles=3)
        assert loop.mode is Mode.OPEN and sensors.squeeze_n() == 0.0
        loop.grasp("tripod")
        seen = _settle(loop)
        sizes = [c.grasp_size_m for c in seen]
        assert sizes[-1] < WIDTH_M < decoder.size_range[1]  # closed onto the object
        assert np.all(np.diff(sizes[: sizes.index(min(sizes))]) <= 0)  # never opening
        assert seen[-1].normal_hat_n >= PARAMS.force_offset_n and seen[-1].f_min_n == \
            pytest.approx(PARAMS.force_offset_n)
        assert virtual.servo(IDS["index_flexion"]).registers.read(GOAL_POSITION, 2) > open_goal

        sensors.shear_n = 0.5
        tighter = _settle(loop)[-1]
        assert tighter.f_min_n == pytest.approx(PARAMS.band(0.5)[0], abs=0.01)
        assert tighter.grasp_size_m < sizes[-1] - 0.002 and tighter.mode is Mode.GRASP

        sensors.invalid = [1]  # index unread, though its numbers are still there
        held: list[Command] = []

        def keep(cmd: Command) -> bool:
            held.append(cmd)
            return False

        with pytest.raises(LoopStopped, match="6 consecutive frames held"):
            loop.run(max_cycles=20, until=keep)  # the sixth held reading stops it
        assert [c.hold for c in held] == [Hold.MISSING] * 5
        assert all(c.grasp_size_m == tighter.grasp_size_m for c in held)

        sensors.invalid = []
        loop.run(max_cycles=3)
        sensors.broken = True
        writes = virtual.goal_writes
        with pytest.raises(LoopStopped, match="holds its last posture") as info:
            loop.run(max_cycles=3)
        assert isinstance(info.value.__cause__, SensorGone)
        assert virtual.goal_writes == writes  # nothing sent after the fault
    assert loop.stats().sensor_missed_frames == 0 and loop.stats().missed_frames == 0
    run = read_run(log)
    np.testing.assert_allclose(np.diff(run.time_s), 0.005, atol=1e-9)
    np.testing.assert_allclose(run.array("dt_s")[1:], 0.005, atol=1e-9)


def test_the_per_finger_baseline_takes_the_same_sensor(
        synthetic: tuple[VirtualHand, RH8D, SyntheticFingertips],
        decoder: PostureDecoder) -> None:
    """It closes until every active finger's force is in its band; a finger the sensor calls
    invalid reads 0 N (flex on), however hard its numbers say it presses."""
    _, hand, sensors = synthetic
    baseline = PerFingerForce(hand, sensors, decoder, PARAMS)
    baseline.grasp("tripod")
    baseline.start()
    deadline = time.monotonic() + 10.0
    while not baseline.holding() and time.monotonic() < deadline:
        baseline.check()
        time.sleep(0.01)
    baseline.close()
    assert baseline.holding() and sensors.squeeze_n() >= PARAMS.force_offset_n

    index = FLEXION_ACTUATOR["index"]
    for valid, flexes in ((np.ones(5, bool), False), (np.arange(5) != 1, True)):
        fresh = PerFingerForce(hand, sensors, decoder, PARAMS)  # filters at zero
        fresh.grasp("tripod")
        before = fresh._targets[index]
        pressing = FingertipReading(np.full(5, 20.0), np.zeros((5, 3)), valid, 0.0)
        after = fresh._step(pressing)[index]
        assert (after > before) is flexes  # read: far above the band, opens; unread: flexes


def _bits(a: np.ndarray) -> list[int]:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64).ravel().tolist()


odd = st.sampled_from([math.nan, -math.nan, math.inf, -math.inf, -0.0, 5e-324])


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float64, (5, 3), elements=st.floats(-30.0, 30.0) | odd),
       sensor_settings)
def test_a_reading_is_the_numpy_rule_to_the_bit(
        forces: np.ndarray, conventions: fts3.SensorSettings) -> None:
    """Valid and usable forces as whole-array numpy operations compute them."""
    frame = fts3.ForceFrame(1.0, 2.0, forces)
    reading = reading_from_frame(frame, conventions)
    valid = ~np.isnan(frame.forces_n).any(axis=1)
    assert reading.valid.dtype == np.bool_ and reading.valid.tolist() == valid.tolist()
    fn, ft = reading.usable()
    assert _bits(fn) == _bits(np.where(valid, reading.normal_n, np.nan))
    assert _bits(ft) == _bits(np.where(valid[:, None], reading.tangential_n, np.nan))
