# GraspLoop on the virtual hand through real ptys, with contact forces scripted on its FTS3 board.
"""The loop end to end: RH8D over the emulated servo bus, FTS3 over the emulated board.

The board's force source plays a simple object: an object ``width_m`` wide sits between
thumb and index; each active finger presses on it with ``stiffness * overlap``, where the
overlap is how far the goal posture (read back from the emulated servos' goal registers,
i.e. what the loop's SYNC_WRITE put there) closes past the object. A load can be added to
each finger as a world-frame vector; it reaches each sensor rotated into the pad frame of
the servos' present posture and projected onto the pad plane, as a real shear sensor sees
it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

import fts3
from controller import (
    Command,
    ControllerParams,
    FixedArmPose,
    GraspLoop,
    Hold,
    LoopStopped,
    Mode,
    read_run,
    replay,
)
from controller.runlog import same_commands
from fts3.emulator import EmptySensor, StalledStream
from handsim import VirtualHand
from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS
from rh8d.errors import HardwareFault
from rh8d.hand import RH8D
from synergy.decoder import PostureDecoder
from synergy.kinematics import fingertip_frames, grasp_size

#: Faster closing than the defaults so a grasp takes about a second of 50 Hz frames;
#: loop gain K * stiffness = 0.004 * 150 = 0.6 < 1.
#: The scripted object puts its load in the pad planes and presses every pad alike, the
#: paper's idealised contact, so the paper's tangential support test is the one to use.
PARAMS = ControllerParams(k_grasp_m_per_n=0.004, force_offset_n=0.25, support_debounce=4,
                          force_model="pad_shear")
STIFFNESS_N_PER_M = 150.0
WIDTH_M = 0.10
ACTIVE = (0, 1, 2)
IDS = {name: 31 + i for i, name in enumerate(ACTUATORS)}
CAL = Calibration()


class ScriptedObject:
    """The board's force source: squeeze from the goal registers, a load in the world frame."""

    def __init__(self, hand: VirtualHand) -> None:
        self._hand = hand
        self.load_world_n = np.zeros(3)
        self._lock = threading.Lock()

    def _registers(self, address: int) -> np.ndarray:
        ticks = [self._hand.servo(IDS[n]).registers.read(address, 2) for n in ACTUATORS]
        return np.array([CAL.joints[n].to_rad(t) for n, t in zip(ACTUATORS, ticks, strict=True)])

    def squeeze_n(self) -> float:
        overlap = WIDTH_M - float(grasp_size(self._registers(30)))  # goal position
        return STIFFNESS_N_PER_M * max(0.0, overlap)

    def set_load(self, world_n: np.ndarray) -> None:
        with self._lock:
            self.load_world_n = np.asarray(world_n, dtype=np.float64)

    def __call__(self, _t: float) -> np.ndarray:
        forces = np.full((5, 3), np.nan)
        squeeze = self.squeeze_n()
        _, pads = fingertip_frames(self._registers(36), "right", "base")  # present position
        with self._lock:
            load = self.load_world_n.copy() if squeeze > 0 else np.zeros(3)
        for i in ACTIVE:
            in_pad = pads[i].T @ load  # identity arm: world = hand base
            forces[i] = (-squeeze, in_pad[1], in_pad[2])  # pressing reads negative X
        return forces


Rig = tuple[VirtualHand, RH8D, fts3.FTS3, ScriptedObject]


@pytest.fixture
def rig(virtual_hand: VirtualHand) -> Iterator[Rig]:
    assert virtual_hand.board is not None and virtual_hand.sensor_port is not None
    scripted = ScriptedObject(virtual_hand)
    virtual_hand.board.set_force_source(scripted)
    with RH8D.open(virtual_hand.control_port) as hand, fts3.FTS3(virtual_hand.sensor_port) as s:
        yield virtual_hand, hand, s, scripted


@pytest.fixture(scope="module")
def decoder() -> PostureDecoder:
    return PostureDecoder.load()


def _in_band(cmd: Command) -> bool:
    return cmd.mode is Mode.GRASP and cmd.f_min_n <= cmd.normal_hat_n <= cmd.f_max_n


def _recorder(seen: list[Command],
              done: Callable[[], bool] = lambda: False) -> Callable[[Command], bool]:
    """An ``until`` callback that keeps every command and stops when ``done()``."""

    def until(cmd: Command) -> bool:
        seen.append(cmd)
        return done()

    return until


def _settle(loop: GraspLoop, max_cycles: int = 250) -> list[Command]:
    """Run until the force sat in the band for 10 frames in a row; every command."""
    seen: list[Command] = []

    def settled(cmd: Command) -> bool:
        seen.append(cmd)
        return len(seen) >= 10 and all(_in_band(c) for c in seen[-10:])

    loop.run(max_cycles=max_cycles, until=settled)
    assert all(_in_band(c) for c in seen[-10:]), seen[-1]
    return seen


@pytest.mark.slow
def test_grasp_closes_until_the_band_is_reached(rig: Rig, decoder: PostureDecoder) -> None:
    virtual, hand, sensors, scripted = rig
    open_goal = virtual.servo(IDS["index_flexion"]).registers.read(30, 2)
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS) as loop:
        loop.run(max_cycles=3)
        assert loop.mode is Mode.OPEN
        loop.grasp("tripod")
        seen = _settle(loop)
    sizes = [c.grasp_size_m for c in seen]
    assert sizes[0] < decoder.size_range[1] and sizes[-1] < WIDTH_M  # closed onto the object
    assert np.all(np.diff(sizes[: sizes.index(min(sizes))]) <= 0)  # closing, never opening
    assert sizes[-10:] == [sizes[-1]] * 10  # inside the band the size stays put
    assert scripted.squeeze_n() >= PARAMS.force_offset_n
    assert virtual.servo(IDS["index_flexion"]).registers.read(30, 2) > open_goal
    stats = loop.stats()
    assert stats.cycles == len(seen) + 3 and stats.held == 0
    assert 0 < stats.latency_median_s < 0.02 and stats.cpu_median_s > 0


@pytest.mark.slow
def test_pad_frames_follow_the_hand_and_stay_put_at_rest(
    rig: Rig, decoder: PostureDecoder, tmp_path: Path
) -> None:
    """Pad frames come from the positions read every ``state_every`` cycles: they change
    while the hand closes and are those of the resting hand once it has settled."""
    _, hand, sensors, _ = rig
    log = tmp_path / "run.mcap"
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS, log=log,
                   state_every=1) as loop:
        loop.grasp("tripod")
        _settle(loop)
        loop.run(max_cycles=15)  # the servos reach their last goals
    pads = read_run(log).array("pad_rotations")
    q = np.array([hand.read_state().positions_rad[name] for name in ACTUATORS])
    assert not np.array_equal(pads[0], pads[-1])
    np.testing.assert_array_equal(pads[-1], fingertip_frames(q, "right", "base")[1])


@pytest.mark.slow
def test_a_rising_load_tightens_the_grasp(rig: Rig, decoder: PostureDecoder) -> None:
    _, hand, sensors, scripted = rig
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS) as loop:
        loop.grasp("tripod")
        before = _settle(loop)[-1]
        scripted.set_load(np.array([0.0, 0.0, -0.6]))  # the object's weight pulls down
        after = _settle(loop)[-1]
    assert after.mode is Mode.GRASP
    assert after.angle_to_gravity_rad < np.pi / 2
    assert after.f_min_n > before.f_min_n + 0.3
    assert after.grasp_size_m < before.grasp_size_m - 0.002
    assert _in_band(after)


@pytest.mark.slow
def test_an_upward_push_releases(rig: Rig, decoder: PostureDecoder) -> None:
    virtual, hand, sensors, scripted = rig
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS) as loop:
        loop.grasp("tripod")
        held = _settle(loop)[-1]
        scripted.set_load(np.array([0.0, 0.0, -0.5]))  # lifted: the weight pulls down
        carried: list[Command] = []
        loop.run(max_cycles=PARAMS.carry_frames + 3, until=_recorder(carried))
        assert carried[-1].support_armed and carried[-1].mode is Mode.GRASP
        closed_goal = virtual.servo(IDS["index_flexion"]).registers.read(30, 2)
        scripted.set_load(np.array([0.0, 0.0, 1.0]))  # a person pushes the object up
        seen: list[Command] = []
        loop.run(max_cycles=60, until=_recorder(seen, lambda: scripted.squeeze_n() == 0.0))
    modes = [c.mode for c in seen]
    first = modes.index(Mode.RELEASE)
    assert first < PARAMS.support_debounce + 3  # a frame or two of filter and pipeline lag
    assert all(m is Mode.GRASP for m in modes[:first])
    assert seen[first - 1].support_count == PARAMS.support_debounce - 1
    assert seen[-1].grasp_size_m > held.grasp_size_m and scripted.squeeze_n() == 0.0
    assert np.all(np.diff([c.grasp_size_m for c in seen[first:]]) >= 0)
    assert virtual.servo(IDS["index_flexion"]).registers.read(30, 2) < closed_goal


@pytest.mark.slow
def test_a_stalled_sensor_stops_the_loop_holding_the_grasp(
    rig: Rig, decoder: PostureDecoder
) -> None:
    virtual, hand, sensors, _ = rig
    assert virtual.board is not None
    loop = GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS)
    loop.grasp("tripod")
    _settle(loop)
    goals = [virtual.servo(i).registers.read(30, 2) for i in IDS.values()]
    loop.start()
    time.sleep(0.1)
    with pytest.raises(RuntimeError, match="already running"):
        loop.run(max_cycles=1)  # one loop at a time
    virtual.board.inject(StalledStream())
    deadline = time.monotonic() + 2.0
    while loop.running and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not loop.running  # it stopped on its own
    writes = virtual.goal_writes
    with pytest.raises(LoopStopped, match="holds its last posture") as info:
        loop.stop()
    assert isinstance(info.value.__cause__, fts3.StaleStreamError)
    time.sleep(0.1)
    assert virtual.goal_writes == writes  # nothing sent after the stop
    assert [virtual.servo(i).registers.read(30, 2) for i in IDS.values()] == goals
    loop.close()


@pytest.mark.slow
def test_a_missing_finger_holds_then_stops(rig: Rig, decoder: PostureDecoder) -> None:
    virtual, hand, sensors, _ = rig
    assert virtual.board is not None
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS, max_held=5) as loop:
        loop.grasp("tripod")
        size = _settle(loop)[-1].grasp_size_m
        virtual.board.inject(EmptySensor(sensor=1, frames=3))  # index sensor drops out briefly
        seen: list[Command] = []
        loop.run(max_cycles=12, until=_recorder(seen))
        held = [c for c in seen if c.hold is not None]
        assert 1 <= len(held) <= 3 and all(c.hold is Hold.MISSING for c in held)
        assert all(c.grasp_size_m == size for c in held)
        virtual.board.inject(EmptySensor(sensor=0))  # the thumb sensor is gone for good
        with pytest.raises(LoopStopped, match="6 consecutive frames held"):
            loop.run(max_cycles=50)


@pytest.mark.slow
def test_a_hardware_alert_stops_the_loop(rig: Rig, decoder: PostureDecoder) -> None:
    virtual, hand, sensors, _ = rig
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS, state_every=2) as loop:
        loop.grasp("tripod")
        loop.run(max_cycles=4)
        virtual.raise_alert(IDS["index_flexion"], HardwareFault.OVERLOAD)
        with pytest.raises(LoopStopped, match=r"index_flexion|36"):
            loop.run(max_cycles=10)


@pytest.mark.slow
def test_a_few_lines_grasp_log_replay_and_plot(virtual_hand: VirtualHand, tmp_path: Path) -> None:
    """A user's whole script: open hand and sensors, grasp with a tripod, log and plot."""
    from controller.plot import plot_run

    assert virtual_hand.board is not None and virtual_hand.sensor_port is not None
    virtual_hand.board.set_force_source(ScriptedObject(virtual_hand))
    log = tmp_path / "run.mcap"
    with RH8D.open(virtual_hand.control_port) as hand, fts3.FTS3(virtual_hand.sensor_port) as s, \
            GraspLoop(hand, s, PostureDecoder.load(), FixedArmPose(), params=PARAMS,
                      log=log) as loop:
        loop.grasp("tripod")
        loop.run(max_cycles=60)
    run = read_run(log)
    assert len(run.commands) == 60 and not run.truncated
    assert same_commands(replay(log), run.commands)
    assert run.modes[-1] is Mode.GRASP and run.array("grasp_size_m")[-1] < WIDTH_M
    assert plot_run(log).stat().st_size > 10_000


@pytest.mark.slow
def test_the_kept_history_is_what_the_log_reads_back(virtual_hand: VirtualHand,
                                                     tmp_path: Path) -> None:
    """What the plot draws without reading the file equals what reading it gives."""
    assert virtual_hand.board is not None and virtual_hand.sensor_port is not None
    virtual_hand.board.set_force_source(ScriptedObject(virtual_hand))
    log = tmp_path / "run.mcap"
    with RH8D.open(virtual_hand.control_port) as hand, fts3.FTS3(virtual_hand.sensor_port) as s, \
            GraspLoop(hand, s, PostureDecoder.load(), FixedArmPose(), params=PARAMS,
                      log=log, keep_history=True) as loop:
        loop.grasp("tripod")
        loop.run(max_cycles=40)
        kept = loop.history()
    read = read_run(log)
    assert same_commands(list(kept.commands), read.commands)
    assert kept.time_s.tolist() == read.time_s.tolist()
    assert kept.params == read.params and kept.initial_state == read.initial_state
    for name in ("grasp_size_m", "normal_hat_n", "f_min_n", "f_max_n", "tangential_hat_n"):
        assert kept.array(name).tolist() == read.array(name).tolist()
    with GraspLoop(hand, s, PostureDecoder.load(), FixedArmPose()) as plain, \
            pytest.raises(ValueError, match="keep_history"):
        plain.history()


@pytest.mark.slow
def test_timing_counts_frames_a_slow_caller_missed(rig: Rig, decoder: PostureDecoder) -> None:
    _, hand, sensors, _ = rig
    with GraspLoop(hand, sensors, decoder, FixedArmPose(), params=PARAMS) as loop:
        loop.run(max_cycles=5)
        assert loop.stats().missed_frames == 0
        def slow(_cmd: Command) -> bool:
            time.sleep(0.05)  # 2.5 sensor periods
            return False

        loop.run(max_cycles=8, until=slow)
        stats = loop.stats()
    assert stats.cycles == 13
    assert 8 <= stats.missed_frames <= 32  # 1.5 frames skipped per slow cycle, more if loaded
    assert stats.jitter_s > 0.005 and stats.latency_max_s >= stats.latency_median_s


def test_requests_are_checked_against_the_decoder(rig: Rig, decoder: PostureDecoder) -> None:
    _, hand, sensors, _ = rig
    loop = GraspLoop(hand, sensors, decoder, FixedArmPose())
    with pytest.raises(ValueError, match="power"):
        loop.grasp("power")
    assert loop.mode is Mode.OPEN and loop.params.size_range_m == decoder.size_range


def test_a_fixed_arm_pose_must_be_a_rotation() -> None:
    turned = FixedArmPose([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.array_equal(turned.hand_orientation(), [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    for bad in ([[1, 0, 0], [0, 1, 0], [0, 0, -1]], np.eye(3) * 2, np.eye(2)):
        with pytest.raises(ValueError, match="rotation"):
            FixedArmPose(bad)


class _WatchingHand:
    """The real driver, noting the loop's last command at the moment each command goes out."""

    def __init__(self, hand: RH8D) -> None:
        self._hand = hand
        self.loop: GraspLoop | None = None
        self.at_write: list[Command | None] = []

    def command(self, targets: dict[str, float], speed: float | None = None) -> object:
        assert self.loop is not None
        self.at_write.append(self.loop.last_command)
        return self._hand.command(targets, speed)

    def __getattr__(self, name: str) -> object:
        return getattr(self._hand, name)


def test_each_cycle_is_published_before_its_write(rig: Rig, decoder: PostureDecoder) -> None:
    """Whoever waits for the write (a lockstep simulation, then a script checking the mode)
    must see that cycle's command: if the write went first, the script's next step would
    fall one frame later or not, by thread timing (the experiments were not repeatable)."""
    _, hand, sensors, _ = rig
    watching = _WatchingHand(hand)
    with GraspLoop(watching, sensors, decoder, FixedArmPose(),  # type: ignore[arg-type]
                   params=PARAMS) as loop:
        watching.loop = loop
        loop.grasp("tripod")
        seen: list[Command] = []
        loop.run(max_cycles=5, until=_recorder(seen))
    assert len(seen) == 5 and all(
        at is cmd for at, cmd in zip(watching.at_write, seen, strict=True))
