# Physics sanity of the virtual hand's MuJoCo world: resting, holding, slipping, forces, geometry.
from __future__ import annotations

import inspect
import math
import struct
import threading
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
import serial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.placement import TOP_GRASP
from experiments.scripted import (
    TRIPOD_CONTACT,
    TRIPOD_FIRM,
    TRIPOD_OPEN,
    place_open_hand,
    scripted_grasp,
)
from fts3 import FTS3
from handsim import model, objects
from handsim.model import (
    BOX_CENTER,
    BOX_HALF_SIZE,
    STALL_CURRENT_MA,
    TABLE_TOP_Z,
    TIMESTEP_S,
)
from handsim.physics import PhysicsWorld, Pose, WorldError
from handsim.physics_plant import PhysicsPlant
from handsim.simulation import Simulation, SimulationError
from handsim.world import World
from rh8d import description as desc
from rh8d import protocol
from rh8d.calibration import DEFAULT_CURRENT_LIMIT_MA, MX_SPEED_UNIT_TICKS_S, Calibration
from rh8d.emulator.plant import ServoCommand
from synergy.kinematics import fingertip_frames

OPEN, CONTACT, FIRM = TRIPOD_OPEN, TRIPOD_CONTACT, TRIPOD_FIRM


def _quat(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    return quat


def _steps(seconds: float) -> int:
    return round(seconds / TIMESTEP_S)


def _lift(world: World, flange: Pose, height: float) -> None:
    for i in range(1, 501):
        world.set_flange_pose(flange.pos + np.array([0.0, 0.0, height * i / 500]), flange.quat)
        world.step(_steps(0.002))
    world.step(_steps(1.0))


def _force_on_object(world: World) -> np.ndarray:
    """Sum of the pads' contact forces on the object, world frame (pads feel the opposite)."""
    _, rot = world.pad_frames()
    total: np.ndarray = -np.einsum("fij,fj->i", rot, world.pad_forces())
    return total


@pytest.mark.parametrize("name", sorted(objects.CATALOG))
def test_object_resting_on_table_stays_put(name: str) -> None:
    world = World(name)
    start = world.object_pose()
    world.step(_steps(2.0))
    end = world.object_pose()
    assert np.linalg.norm(end.pos - start.pos) < 5e-4
    assert abs(float(np.dot(end.quat, start.quat))) > 0.9999
    assert np.linalg.norm(world.object_velocity()) < 1e-3
    assert np.all(world.pad_forces() == 0.0)


@pytest.mark.slow
def test_firm_tripod_grasp_holds_the_bottle_without_creep() -> None:
    world = World("bottle")
    assert world.object_mass() == pytest.approx(0.380)
    flange = scripted_grasp(world, FIRM)
    z0 = world.object_pose().pos[2]
    _lift(world, flange, 0.10)
    assert world.object_pose().pos[2] - z0 > 0.09
    before = world.object_in_hand()
    world.step(_steps(30.0))
    assert np.linalg.norm(world.object_in_hand() - before) < 1e-3
    # Only the pads touch the lifted object, so their forces carry exactly its weight.
    weight = world.object_mass() * world.model.opt.gravity
    np.testing.assert_allclose(_force_on_object(world), -weight, atol=0.05)
    normal = -world.pad_forces()[:3, 0]
    assert np.all(normal > 0.5)
    # A coin's worth more: the pads carry the new weight too.
    world.add_mass("bottle", objects.COIN_MASS_KG * 10)
    world.step(_steps(1.0))
    assert world.object_mass() == pytest.approx(0.430)
    weight = world.object_mass() * world.model.opt.gravity
    np.testing.assert_allclose(_force_on_object(world), -weight, atol=0.05)


@pytest.mark.slow
def test_a_person_pushing_from_below_turns_the_pad_forces_against_gravity() -> None:
    world = World("bottle")
    flange = scripted_grasp(world, FIRM)
    _lift(world, flange, 0.10)
    weight = world.object_mass() * 9.81
    assert _force_on_object(world)[2] == pytest.approx(weight, abs=0.05)  # the pads carry it
    world.person_hold(world.object_pose().pos + np.array([0.0, 0.0, 0.01]), max_force_n=8.0)
    world.step(_steps(0.5))
    push = world.person_force()
    assert push[2] > weight + 2.0  # the person carries the weight and pushes on
    # Now the pads hold the object down: the sensors see the support (force balance).
    np.testing.assert_allclose(_force_on_object(world), -(push - [0, 0, weight]), atol=0.05)
    assert _force_on_object(world)[2] < -2.0


@pytest.mark.slow
def test_loose_grasp_lets_the_bottle_slip() -> None:
    world = World("bottle")
    flange = scripted_grasp(world, CONTACT)
    z0 = world.object_pose().pos[2]
    _lift(world, flange, 0.10)
    assert world.object_pose().pos[2] - z0 < 0.05


def test_actuators_reach_targets_and_coupled_pads_match_the_kinematics() -> None:
    world = World("cotton_ball")
    lo, hi = world.actuator_ranges()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = lo + rng.random(8) * (hi - lo)
        world.set_actuator_targets(q)
        world.step(_steps(1.5))
        np.testing.assert_allclose(world.actuator_positions(), q, atol=0.01)
        assert np.all(np.abs(world.actuator_velocities()) < 0.05)
        pos, rot = world.pad_frames()
        base = world.flange_pose()
        fk_pos, fk_rot = fingertip_frames(world.actuator_positions(), frame="base")
        np.testing.assert_allclose((pos - base.pos) @ base.rotation, fk_pos, atol=1e-3)
        np.testing.assert_allclose(np.einsum("ji,fjk->fik", base.rotation, rot), fk_rot,
                                   atol=0.02)


_WORLD = World("cotton_ball")
_LEFT_WORLD = World("cotton_ball", side="left")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8),
       st.sampled_from(["right", "left"]))
def test_model_pad_frames_match_forward_kinematics(
    fractions: list[float], side: desc.Side
) -> None:
    world = _WORLD if side == "right" else _LEFT_WORLD
    lo, hi = world.actuator_ranges()
    q = lo + np.array(fractions) * (hi - lo)
    pos, rot = world.pad_frames_at(q)
    fk_pos, fk_rot = fingertip_frames(q, side=side, frame="base")
    np.testing.assert_allclose(pos, fk_pos, atol=1e-6)
    np.testing.assert_allclose(rot, fk_rot, atol=1e-6)


def test_pad_force_at_the_default_current_limit_is_that_of_the_real_hand() -> None:
    at_default_limit = DEFAULT_CURRENT_LIMIT_MA / STALL_CURRENT_MA
    for finger in ("thumb", "index", "middle"):
        assert 10.0 <= _WORLD.stall_pad_force(finger, 0.5) * at_default_limit <= 15.0


def test_effort_fraction_caps_the_actuator_torque_and_zero_makes_it_limp() -> None:
    world = World("cotton_ball")
    full = world.actuator_force_limits()
    world.set_effort_fractions(np.full(8, 0.25))
    world.set_actuator_targets(world.actuator_ranges()[1])
    world.step(2)
    np.testing.assert_allclose(world.actuator_force_limits(), full * 0.25)
    assert np.all(np.abs(world.actuator_forces()) <= full * 0.25 + 1e-9)
    assert np.any(np.abs(world.actuator_forces()) > full * 0.2)
    world.step(_steps(1.0))
    world.set_effort_fractions(np.zeros(8))
    start = world.actuator_positions()
    world.step(_steps(0.5))
    np.testing.assert_array_equal(world.actuator_forces(), np.zeros(8))
    np.testing.assert_allclose(world.actuator_positions(), start, atol=0.01)
    with pytest.raises(WorldError, match=r"0\.\.1"):
        world.set_effort_fractions(np.full(8, 1.5))


@pytest.mark.parametrize("name", ["cotton_ball", "paper_cup", "foam_brick", "chips_can"])
def test_a_person_holds_a_light_object_still_in_the_air(name: str) -> None:
    """1 g to 205 g held 5 cm over the table by a 4 N hand: it settles at the target, and
    the hand's force settles at the object's weight, not chattering at the cap (the explicit
    spring-damper's gains are bounded by the object's mass and inertia)."""
    world = World(name)
    target = world.object_pose().pos + np.array([0.0, 0.0, 0.05])
    world.person_hold(target, max_force_n=4.0)
    world.step(_steps(1.5))
    forces = []
    for _ in range(50):
        world.step(1)
        forces.append(np.linalg.norm(world.person_force()))
    weight = world.object_mass() * 9.81
    assert np.linalg.norm(world.object_pose().pos - target) < 0.002 + weight / 300.0
    assert max(forces) < weight + 0.05 and min(forces) > weight - 0.05


def test_person_pushes_and_holds_the_object() -> None:
    world = World("foam_brick")
    z0 = world.object_pose().pos[2]
    world.person_hold(world.object_pose().pos + np.array([0.0, 0.0, 0.05]), max_force_n=2.0)
    world.step(_steps(2.0))
    assert world.object_pose().pos[2] - z0 == pytest.approx(0.05, abs=0.005)
    assert np.linalg.norm(world.person_force()) <= 2.0 + 1e-9
    world.person_let_go()
    world.step(_steps(1.0))
    assert world.object_pose().pos[2] == pytest.approx(z0, abs=1e-3)
    world.person_push((0.0, 0.0, 0.5 * world.object_mass() * 9.81))
    world.step(_steps(1.0))
    assert world.object_pose().pos[2] == pytest.approx(z0, abs=1e-3)  # half its weight: stays
    world.person_push((0.0, 0.0, 2.0 * world.object_mass() * 9.81))
    world.step(_steps(0.2))
    assert world.object_pose().pos[2] - z0 > 0.1  # twice its weight: rises at about g


def test_the_arm_flange_carries_the_hand_to_commanded_poses() -> None:
    world = World("cotton_ball")
    rot = TOP_GRASP
    world.set_flange_pose((0.1, -0.2, 0.4), _quat(rot))
    world.step(_steps(1.0))
    pose = world.flange_pose()
    np.testing.assert_allclose(pose.pos, (0.1, -0.2, 0.4), atol=1e-3)
    np.testing.assert_allclose(world.hand_orientation(), rot, atol=1e-3)
    np.testing.assert_allclose(world.flange_target().pos, (0.1, -0.2, 0.4))


def test_reset_changes_object_mass_and_friction() -> None:
    world = World("bottle")
    world.reset("chips_can", mass_kg=0.3, friction=0.9, position=(0.1, 0.0, 0.2))
    assert world.spec.name == "chips_can"
    assert world.object_mass() == pytest.approx(0.3)
    geom = world.model.geom("chips_can")
    assert geom.friction[0] == pytest.approx(0.9)
    np.testing.assert_allclose(world.object_pose("chips_can").pos, (0.1, 0.0, 0.2))
    world.step(_steps(1.0))  # it falls onto the table and stands there
    assert world.object_pose().pos[2] == pytest.approx(TABLE_TOP_Z + 0.125, abs=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"position": (0.0, math.nan, 0.1)}, "finite"), ({"yaw": math.inf}, "yaw"),
     ({"flange_quat": (0, 0, 0, 0)}, "zero"), ({"flange_pos": (0.0, 0.0)}, "shape"),
     ({"q8": np.zeros(7)}, "shape"), ({"mass_kg": math.nan}, "positive")],
)
def test_a_reset_with_a_bad_argument_leaves_the_world_as_it_was(
    kwargs: dict[str, object], message: str
) -> None:
    world = World("foam_brick")
    world.set_actuator_targets(TRIPOD_CONTACT)
    world.step(_steps(0.1))
    before = (world.time, np.array(world.data.qpos), world.actuator_targets())
    with pytest.raises(ValueError, match=message):
        world.reset(**kwargs)  # type: ignore[arg-type]
    assert world.time == before[0]
    np.testing.assert_array_equal(world.data.qpos, before[1])
    np.testing.assert_array_equal(world.actuator_targets(), before[2])


def test_a_reset_takes_away_the_added_mass() -> None:
    world = World("plastic_cup")
    world.add_mass("plastic_cup", 4 * objects.COIN_MASS_KG)
    assert world.object_mass() == pytest.approx(0.030)
    world.reset()
    assert world.object_mass() == pytest.approx(0.010)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda w: w.set_actuator_targets([0.0] * 7), "shape"),
        (lambda w: w.set_actuator_targets([np.nan] * 8), "finite"),
        (lambda w: w.set_flange_pose((0, 0, 0), (0, 0, 0, 0)), "zero"),
        (lambda w: w.object_pose("apple"), "no object"),
        (lambda w: w.add_mass("cotton_ball", -1.0), "cannot add"),
        (lambda w: w.person_hold((0, 0, 0), max_force_n=0.0), "positive"),
        (lambda w: w.pad_frames_at(np.zeros(8), frame="palm"), "frame"),
        (lambda w: w.set_actuator_targets(np.ones(8), ramp_s=-1.0), "ramp_s"),
    ],
)
def test_bad_input_is_a_typed_error_and_changes_nothing(call: object, message: str) -> None:
    world = World("cotton_ball")
    before = (world.actuator_targets(), world.object_mass(), world.flange_target().quat)
    with pytest.raises(WorldError, match=message):
        call(world)  # type: ignore[operator]
    np.testing.assert_array_equal(world.actuator_targets(), before[0])
    assert world.object_mass() == before[1]
    np.testing.assert_array_equal(world.flange_target().quat, before[2])


def test_the_catalog_spans_the_papers_objects_from_1_g_to_380_g() -> None:
    masses = [spec.mass_kg for spec in objects.CATALOG.values()]
    assert len(masses) == 10
    assert min(masses) == pytest.approx(0.001)
    assert max(masses) == pytest.approx(0.380)
    for name in ("bottle", "chips_can", "foam_brick", "plastic_cup"):
        assert name in objects.CATALOG
    for spec in objects.CATALOG.values():
        assert 0.3 <= spec.friction <= 1.0
        assert spec.grasps
    assert objects.get("plastic_cup").crush_limit_n < objects.get("bottle").crush_limit_n


@given(st.sampled_from(["box", "cylinder", "sphere"]), st.integers(0, 4),
       st.floats(-1.0, 1.0), st.floats(-1.0, 3.0))
def test_object_specs_refuse_impossible_shapes_masses_and_friction(
    shape: objects.Shape, n_sizes: int, mass: float, friction: float
) -> None:
    valid = (n_sizes == {"box": 3, "cylinder": 2, "sphere": 1}[shape] and mass > 0
             and 0 < friction <= 2)
    def make() -> objects.ObjectSpec:
        return objects.ObjectSpec("thing", shape, (0.02,) * n_sizes, mass, friction, 1.0,
                                  ("pinch",))

    if valid:
        assert make().mass_kg == mass
    else:
        with pytest.raises(ValueError):
            make()


@pytest.mark.parametrize("field", ["size", "mass_kg", "crush_limit_n"])
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_object_specs_refuse_non_finite_sizes_and_masses(field: str, value: float) -> None:
    good = {"size": (0.02,), "mass_kg": 0.01, "crush_limit_n": 1.0}
    bad = {**good, field: (value,) if field == "size" else value}
    with pytest.raises(ValueError, match="positive"):
        objects.ObjectSpec("thing", "sphere", friction=0.5, grasps=("pinch",), **bad)  # type: ignore[arg-type]


def test_unknown_catalog_object_is_named_in_the_error() -> None:
    with pytest.raises(KeyError, match="catalog has"):
        World("piano")


def test_a_flange_ramp_moves_the_flange_at_constant_speed_and_turns_it_by_slerp() -> None:
    world = World("cotton_ball")
    start = world.flange_target()
    goal_pos = start.pos + np.array([0.02, 0.0, -0.01])
    goal_quat = _quat(TOP_GRASP)
    world.set_flange_pose(goal_pos, goal_quat, ramp_s=0.1)
    world.step(_steps(0.05))
    half = world.flange_target()
    np.testing.assert_allclose(half.pos, (start.pos + goal_pos) / 2, atol=1e-12)
    angle = 2 * math.acos(min(1.0, abs(float(np.dot(start.quat, goal_quat)))))
    assert 2 * math.acos(min(1.0, abs(float(np.dot(half.quat, goal_quat))))) == pytest.approx(
        angle / 2, abs=1e-9)
    world.step(_steps(0.1))
    np.testing.assert_allclose(world.flange_target().pos, goal_pos, atol=1e-12)
    np.testing.assert_allclose(world.flange_target().quat, goal_quat, atol=1e-12)
    with pytest.raises(WorldError, match="ramp_s"):
        world.set_flange_pose(goal_pos, goal_quat, ramp_s=math.nan)


def test_a_target_ramp_moves_the_setpoint_linearly_over_its_time() -> None:
    world = World("cotton_ball")
    goal = np.array([0.0, 0.0, 0.0, 0.5, 0.4, 1.0, 1.0, 1.0])
    world.set_actuator_targets(goal, ramp_s=0.1)
    world.step(_steps(0.05))
    np.testing.assert_allclose(world.actuator_targets(), goal / 2, atol=1e-12)
    world.step(_steps(0.1))
    np.testing.assert_allclose(world.actuator_targets(), goal, atol=1e-12)


def test_targets_beyond_the_range_are_clipped() -> None:
    world = World("cotton_ball")
    lo, hi = world.actuator_ranges()
    world.set_actuator_targets(hi + 1.0)
    np.testing.assert_array_equal(world.actuator_targets(), hi)
    world.set_actuator_targets(lo - 1.0)
    np.testing.assert_array_equal(world.actuator_targets(), lo)


# -- the full product: PhysicsPlant behind the virtual bus, pad forces on the sensor port --


def _goal_packet(q: np.ndarray) -> bytes:
    """SYNC_WRITE of goal position (speed 0 = full) to the eight right-hand actuators."""
    joints = Calibration.model_validate({}).joints
    data = {31 + i: struct.pack("<HH", joints[name].to_ticks(float(q[i])), 0)
            for i, name in enumerate(desc.ACTUATORS)}
    return protocol.encode_sync_write(30, 4, data)


def _sync_read(port: serial.Serial, address: int, fmt: str) -> list[int]:
    """One SYNC_READ of a 2-byte register from all eight actuators, decoded from the wire."""
    port.reset_input_buffer()
    port.write(protocol.encode_sync_read(list(range(31, 39)), address, 2))
    decoder = protocol.Decoder()
    packets: list[protocol.StatusPacket] = []
    deadline = time.monotonic() + 2.0
    while len(packets) < 8 and time.monotonic() < deadline:
        packets += [p for p in decoder.feed(port.read(port.in_waiting or 1))
                    if isinstance(p, protocol.StatusPacket)]
    assert [p.id for p in packets] == list(range(31, 39))
    return [struct.unpack(fmt, p.params)[0] for p in packets]


@pytest.mark.slow
def test_pad_forces_on_the_sensor_port_match_the_contact_forces() -> None:
    world = World("bottle")
    start = place_open_hand(world)
    with Simulation(world, speed=math.inf, sensor_noise_n=0.0) as sim, \
            serial.Serial(sim.control_port, 1_000_000, timeout=0.05) as port, \
            FTS3(sim.sensor_port, stale_after_s=10.0) as sensors:
        port.write(_goal_packet(OPEN))
        sim.run(0.3)
        for i in range(1, 41):  # close over 0.8 s, as a host would
            port.write(_goal_packet(OPEN + (FIRM - OPEN) * i / 40))
            sim.run(0.02)
        sim.run(0.5)
        sim.on_frame(lambda t: world.set_flange_pose(
            start.pos + np.array([0.0, 0.0, min(0.05, 0.1 * (t - 1.6))]), start.quat))
        while sensors.stats.frames < sim.board.frames_sent:  # the driver has caught up
            time.sleep(0.001)
        frames = sensors.frames()  # every frame from here on, in order
        for _ in range(25):
            sim.step_frame()
            np.testing.assert_allclose(next(frames).forces_n, sim.pad_forces(), atol=1.1e-3)
        assert world.object_pose().pos[2] > TABLE_TOP_Z + world.spec.half_height + 0.02
        assert np.all(-sim.pad_forces()[:3, 0] > 0.5)
        # The servo registers report the world: positions in ticks and current from torque.
        joints = Calibration.model_validate({}).joints
        ticks = [joints[n].to_ticks(float(q)) for n, q in
                 zip(desc.ACTUATORS, world.actuator_positions(), strict=True)]
        np.testing.assert_allclose(_sync_read(port, 36, "<H"), ticks, atol=2)
        expected_ma = world.actuator_forces() / world.stall_torques() * STALL_CURRENT_MA
        np.testing.assert_allclose(_sync_read(port, 68, "<h"), expected_ma, atol=15)
        assert _sync_read(port, 68, "<h")[5] > 100  # index flexion pressing on the bottle


def _lockstep_run(speed: float) -> tuple[np.ndarray, int]:
    """A host closes the hand one goal write per sensor frame; the final posture."""
    world = World("cotton_ball")
    with Simulation(world, speed=speed, lockstep=True, sensor_noise_n=0.0) as sim, \
            serial.Serial(sim.control_port, 1_000_000, timeout=0.05) as port, \
            FTS3(sim.sensor_port, stale_after_s=10.0) as sensors:
        frames = sensors.frames()

        def host() -> None:
            for k in range(1, 21):
                next(frames)
                port.write(_goal_packet(OPEN + (FIRM - OPEN) * k / 20))

        thread = threading.Thread(target=host)
        thread.start()
        port.write(_goal_packet(OPEN))
        while sim.hand.goal_writes < 1:
            time.sleep(0.001)
        sim.run(0.4)
        thread.join()
        return world.actuator_positions(), sim.stats.lockstep_timeouts


@pytest.mark.slow
def test_lockstep_gives_the_same_motion_at_any_speed() -> None:
    fast, fast_timeouts = _lockstep_run(math.inf)
    paced, paced_timeouts = _lockstep_run(4.0)
    assert fast_timeouts == paced_timeouts == 0
    np.testing.assert_array_equal(fast, paced)
    assert fast[5] > 0.3  # the index finger really moved toward FIRM


def test_lockstep_without_a_controller_times_out_each_frame() -> None:
    with Simulation("cotton_ball", speed=math.inf, lockstep=True,
                    lockstep_timeout_s=0.01) as sim:
        sim.run(0.06)
        assert sim.stats.frames == 3
        assert sim.stats.lockstep_timeouts == 3


def test_real_time_pacing_sleeps_to_the_frame_deadlines() -> None:
    for speed in (1.0, 4.0):
        with Simulation("cotton_ball", speed=speed) as sim:
            start = time.perf_counter()
            sim.run(0.2)
            assert time.perf_counter() - start >= 0.2 / speed - 0.021 / speed
            assert sim.time == pytest.approx(0.2)


def test_frame_callbacks_see_sim_time_and_their_errors_stop_the_thread() -> None:
    with Simulation("cotton_ball", speed=math.inf) as sim:
        seen: list[float] = []
        sim.on_frame(seen.append)
        sim.run(0.1)
        np.testing.assert_allclose(seen, [0.0, 0.02, 0.04, 0.06, 0.08], atol=1e-9)

        def fail(t: float) -> None:
            if t > 0.15:
                raise RuntimeError("arm script broke")

        sim.on_frame(fail)
        sim.start()
        with pytest.raises(SimulationError, match="arm script broke"):
            sim.wait_until(10.0, timeout_s=5.0)
        with pytest.raises(SimulationError, match="arm script broke"):
            sim.stop()
        assert sim.time == pytest.approx(0.16, abs=0.021)


def test_run_until_stops_at_the_condition_or_the_time_limit() -> None:
    with Simulation("cotton_ball", speed=math.inf) as sim:
        assert sim.run_until(lambda: sim.time >= 0.1 - 1e-9, max_s=1.0)
        assert sim.time == pytest.approx(0.1)
        assert not sim.run_until(lambda: False, max_s=0.06)
        assert sim.time == pytest.approx(0.16)
        assert sim.stats.frames == 8


@pytest.mark.parametrize(
    "kwargs", [{"speed": 0.0}, {"lockstep_timeout_s": -1.0}, {"sensor_noise_n": math.nan},
               {"servo_update_s": 0.0}])
def test_bad_simulation_settings_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        Simulation("cotton_ball", **kwargs)  # type: ignore[arg-type]


# -- PhysicsPlant on its own: ticks in, the world's motion out --

_JOINTS = Calibration.model_validate({}).joints


def _command(ticks: int, *, speed_raw: int = 0, torque: bool = True,
             torque_limit_raw: int = 1023) -> ServoCommand:
    return ServoCommand(goal_ticks=ticks, speed_raw=speed_raw, torque_enabled=torque,
                        torque_limit_raw=torque_limit_raw,
                        current_limit_ma=DEFAULT_CURRENT_LIMIT_MA)


def _run_plant(plant: PhysicsPlant, seconds: float) -> None:
    for _ in range(round(seconds / 0.02)):
        plant.world.step(_steps(0.02))
        plant.advance(0.02)


_PLANT = PhysicsPlant(World("cotton_ball"))


@settings(max_examples=8, deadline=None)
@given(st.lists(st.integers(0, 4095), min_size=8, max_size=8))
def test_plant_servos_reach_their_goal_ticks(goals: list[int]) -> None:
    for i, goal in enumerate(goals):
        _PLANT.command(i, _command(goal))
    _run_plant(_PLANT, 1.2)
    for i, (goal, name) in enumerate(zip(goals, desc.ACTUATORS, strict=True)):
        reading = _PLANT.reading(i)
        assert abs(reading.position_ticks - goal) <= 12, name
        assert abs(reading.speed_raw) <= 5, name
        assert abs(_JOINTS[name].to_rad(reading.position_ticks)
                   - _PLANT.world.actuator_positions()[i]) < 1e-3


def test_plant_follows_the_goal_speed_and_reports_it() -> None:
    plant = PhysicsPlant(World("cotton_ball"))
    index = desc.ACTUATORS.index("index_flexion")
    start = plant.reading(index).position_ticks
    plant.command(index, _command(4095, speed_raw=50))
    speeds = []
    for _ in range(25):
        _run_plant(plant, 0.02)
        speeds.append(plant.reading(index).speed_raw)
    moved = plant.reading(index).position_ticks - start
    assert moved == pytest.approx(0.5 * 50 * MX_SPEED_UNIT_TICKS_S, rel=0.1)
    assert np.mean(speeds[5:]) == pytest.approx(50, abs=3)  # it steps once a frame


def test_plant_current_follows_torque_up_to_the_effort_cap() -> None:
    world = World("bottle")
    place_open_hand(world)
    plant = PhysicsPlant(world)
    for i, q in enumerate(TRIPOD_FIRM):
        plant.command(i, _command(_JOINTS[desc.ACTUATORS[i]].to_ticks(float(q)),
                                  torque_limit_raw=512))
    _run_plant(plant, 1.5)
    thumb = desc.ACTUATORS.index("thumb_flexion")
    cap = DEFAULT_CURRENT_LIMIT_MA * 512 / 1023
    assert plant.reading(thumb).current_ma == pytest.approx(cap, abs=2)  # pressing: saturated
    np.testing.assert_allclose(world.actuator_force_limits(),
                               world.stall_torques() * cap / STALL_CURRENT_MA)
    plant.command(thumb, _command(0, torque=False))
    _run_plant(plant, 0.1)
    assert world.actuator_force_limits()[thumb] == 0.0
    assert plant.reading(thumb).current_ma == 0


def test_a_diverged_world_is_an_error_and_never_a_reading() -> None:
    plant = PhysicsPlant(World("cotton_ball"))
    before = [plant.reading(i) for i in range(8)]
    plant.world.data.qvel[:] = math.nan  # what an exploding contact leaves behind
    with pytest.raises(WorldError, match="diverged"):
        plant.advance(0.02)
    assert [plant.reading(i) for i in range(8)] == before


def test_a_plant_step_of_no_time_is_refused_and_the_servos_still_follow() -> None:
    plant = PhysicsPlant(World("cotton_ball"))
    index = desc.ACTUATORS.index("index_flexion")
    plant.command(index, _command(2000))
    with pytest.raises(WorldError, match="finite"):
        plant.advance(math.nan)
    _run_plant(plant, 1.0)
    assert abs(plant.reading(index).position_ticks - 2000) <= 12


def test_simulation_reset_puts_the_servos_at_the_new_posture() -> None:
    with Simulation("cotton_ball", speed=math.inf) as sim:
        sim.run(0.04)
        sim.reset("foam_brick", q8=TRIPOD_CONTACT)
        assert sim.world.spec.name == "foam_brick"
        for i, name in enumerate(desc.ACTUATORS):
            assert sim.plant.reading(i).position_ticks == _JOINTS[name].to_ticks(
                float(TRIPOD_CONTACT[i]))
        sim.run(0.1)
        np.testing.assert_allclose(sim.world.actuator_positions(), TRIPOD_CONTACT, atol=0.01)


def test_support_gap_is_the_objects_height_over_the_table_or_the_box() -> None:
    world = World("foam_brick")
    assert world.support_gap() == pytest.approx(0.0, abs=1e-3)  # it stands on the table
    world.reset(position=(0.0, 0.0, 0.025 + 0.07))
    assert world.support_gap() == pytest.approx(0.07, abs=1e-6)
    world.reset(position=(BOX_CENTER[0], BOX_CENTER[1], 2 * BOX_HALF_SIZE[2] + 0.025 + 0.03))
    assert world.support_gap() == pytest.approx(0.03, abs=1e-6)  # over the box: its top


# -- the shipped model files and the world's contract ---------------------------------------


@pytest.mark.parametrize("side", model.SIDES)
def test_the_shipped_hand_model_is_what_the_description_generates(side: desc.Side) -> None:
    path = model.model_path(side)
    assert path.read_bytes() == model.hand_mjcf(side).encode(), (
        f"{path} is out of date with rh8d.description: run {model.WRITE_COMMAND}")


@pytest.mark.parametrize("side", model.SIDES)
def test_the_shipped_hand_model_loads_alone_with_its_actuators_and_pad_sites(
        side: desc.Side) -> None:
    hand = mujoco.MjModel.from_xml_path(str(model.model_path(side)))
    assert [hand.actuator(i).name for i in range(hand.nu)] == list(desc.ACTUATORS)
    assert [hand.site(i).name for i in range(hand.nsite)] == [f"{f}_pad" for f in desc.FINGERS]
    assert hand.njnt == len([j for j in desc.joint_tree(side) if j.axis is not None])


def test_the_world_is_built_around_the_shipped_hand() -> None:
    spec = objects.get("bottle")
    assert model.scene_mjcf(spec) == model.scene_mjcf(spec, hand=model.shipped_hand("right"))
    altered = model.shipped_hand("right").replace('name="index_pad" size', 'name="index_x" size')
    assert 'name="index_x"' in model.scene_mjcf(spec, hand=altered)


def test_the_model_command_checks_and_rewrites_the_files(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(model, "MODELS_DIR", tmp_path / "models")
    assert model.main(["--check"]) == 1  # no files yet
    assert model.main(["--write"]) == 0
    assert model.main(["--check"]) == 0
    model.model_path("left").write_text(model.hand_mjcf("left").replace("0.002", "0.003"))
    capsys.readouterr()
    assert model.main(["--check"]) == 1
    err = capsys.readouterr().err
    assert "rh8d_left.xml" in err and "rh8d_right.xml" not in err
    assert model.WRITE_COMMAND in err


def test_the_mujoco_world_has_every_member_of_the_physics_world_protocol() -> None:
    world = World("bottle")
    members = [name for name in dir(PhysicsWorld) if not name.startswith("_")]
    members += list(PhysicsWorld.__annotations__)
    assert len(members) > 35
    for name in members:
        assert hasattr(world, name), f"World lacks {name}"
        want = getattr(PhysicsWorld, name, None)
        if callable(want):
            assert (list(inspect.signature(want).parameters)
                    == list(inspect.signature(getattr(World, name)).parameters)), name
    assert world.timestep_s == TIMESTEP_S


def test_the_object_touches_a_support_when_it_rests_and_not_in_the_air() -> None:
    world = World("bottle")
    world.step(_steps(0.1))
    assert world.object_touches_support()
    world.reset(position=(0.0, 0.0, 0.3))
    world.step(1)
    assert not world.object_touches_support()
    world.reset(position=(BOX_CENTER[0], BOX_CENTER[1], 2 * BOX_HALF_SIZE[2] + 0.12))
    world.step(_steps(0.5))
    assert world.object_touches_support()  # standing on the box


def test_a_support_top_is_the_centre_of_its_top_face() -> None:
    world = World("bottle")
    np.testing.assert_array_equal(world.support_top("table"), (0.0, 0.0, TABLE_TOP_Z))
    np.testing.assert_array_equal(world.support_top("box"),
                                  (BOX_CENTER[0], BOX_CENTER[1], 2 * BOX_HALF_SIZE[2]))
    with pytest.raises(WorldError, match="support must be one of"):
        world.support_top("floor")
