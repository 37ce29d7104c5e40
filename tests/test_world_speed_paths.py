# The world's fast paths give the bits of the plain computations they replace.
"""The speed paths of the physics side against straightforward references, bit for bit.

Each reference is the plain numpy computation the fast path replaced (``np.cross``,
``np.linalg.norm``, one step at a time); equality is exact (``tobytes``), since the five
experiments' outcomes are pinned to the last digit.
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any

import mujoco
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments import measure
from experiments.scripted import TRIPOD_FIRM, TRIPOD_OPEN, place_open_hand, scripted_grasp
from handsim.model import STALL_CURRENT_MA
from handsim.physics_plant import PhysicsPlant, _to_int
from handsim.rotations import quat_from_rpy, slerp
from handsim.world import TIMESTEP_S, World
from rh8d import description as desc
from rh8d.calibration import Calibration
from rh8d.emulator.plant import TICK_MAX, ServoCommand, ServoReading, ThermalModel

unit = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.lists(unit, min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 1e-3)


def _unit(q: list[float]) -> np.ndarray:
    arr = np.array(q)
    out: np.ndarray = arr / np.linalg.norm(arr)
    return out


def _slerp_reference(q0: np.ndarray, q1: np.ndarray, s: float | np.ndarray) -> np.ndarray:
    """Slerp as first written: the relative rotation by MuJoCo, then numpy with np.cross."""
    q1 = q1 if float(np.dot(q0, q1)) >= 0.0 else -q1
    dq = np.zeros(4)
    mujoco.mju_negQuat(dq, q0)
    rel = np.zeros(4)
    mujoco.mju_mulQuat(rel, dq, q1)
    axis_angle = np.zeros(3)
    mujoco.mju_quat2Vel(axis_angle, rel, 1.0)
    angle = float(np.linalg.norm(axis_angle))
    axis = axis_angle / (angle or 1.0)
    half = 0.5 * angle * np.asarray(s, dtype=np.float64)[..., None]
    step = np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)
    w0, v0 = q0[0], q0[1:]
    w1, v1 = step[..., :1], step[..., 1:]
    out: np.ndarray = np.concatenate(
        [w0 * w1 - (v1 @ v0)[..., None], w0 * v1 + w1 * v0 + np.cross(v0, v1)], axis=-1)
    return out


@settings(max_examples=300, deadline=None)
@given(quats, quats, st.floats(0.0, 1.0), st.integers(0, 12), st.integers(-14, 0))
def test_slerp_gives_the_bits_of_the_np_cross_formula(
        a: list[float], b: list[float], s: float, n: int, near: int) -> None:
    q0 = _unit(a)
    # Also quaternions a hair apart (near 1e-14 .. 1): the small-angle end of the formula.
    q1 = _unit(b) if near == 0 else _unit(list(q0 + 10.0 ** near * _unit(b)))
    fractions = np.arange(1, n + 1) / n if n else np.array(s)
    for f in (s, fractions, s, 1.0 - s, fractions):  # also a second time: as kept
        got, want = slerp(q0, q1, f), _slerp_reference(q0, q1, f)
        assert got.shape == want.shape
        assert got.tobytes() == want.tobytes()
        got[:] = np.nan  # the caller's own array: what slerp keeps is untouched
    for f in (0.0, 0.5, 1.0):  # the same half-angle for another shape is another result
        assert slerp(q0, q1, np.array([f])).shape == (1, 4)
        assert slerp(q0, q1, f).shape == (4,)


# -- the world: stepping, ramps, the person, the pad forces ---------------------------------

@functools.cache
def _worlds() -> tuple[World, World]:
    """Two bottle worlds, reset by each example (building one takes most of a second)."""
    return World("bottle"), World("bottle")


def _state(world: World) -> bytes:
    """Everything of the engine's data that the stepping writes or integrates."""
    d = world.data
    return b"".join(np.asarray(a).tobytes() for a in (
        d.time, d.qpos, d.qvel, d.act, d.ctrl, d.mocap_pos, d.mocap_quat, d.xfrc_applied,
        d.qacc_warmstart, world.model.actuator_forcerange))


def _pad_forces_reference(world: World) -> np.ndarray:
    """The pad forces as first written: a loop over the contacts with numpy's sums."""
    m, d = world.model, world.data
    finger_of = np.full(m.ngeom, -1)
    for i, finger in enumerate(desc.FINGERS):
        for link in (f"{finger}_tip", f"{finger}_pad"):
            finger_of[m.geom_bodyid == mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link)] = i
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{f}_pad") for f in desc.FINGERS]
    out, wrench = np.zeros((5, 3)), np.zeros(6)
    for i in range(d.ncon):
        contact = d.contact[i]
        f1, f2 = finger_of[contact.geom1], finger_of[contact.geom2]
        if f1 < 0 and f2 < 0:
            continue
        mujoco.mj_contactForce(m, d, i, wrench)
        on_geom2 = contact.frame.reshape(3, 3).T @ wrench[:3]
        if f2 >= 0:
            out[f2] += on_geom2
        if f1 >= 0:
            out[f1] -= on_geom2
    rot = d.site_xmat[sites].reshape(5, 3, 3)
    result: np.ndarray = np.einsum("fji,fj->fi", rot, out)
    return result


def _touches_support_reference(world: World) -> bool:
    """Contact of the object with the table or the box, contact by contact."""
    m, d = world.model, world.data
    own = {g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body("object").id}
    supports = {m.geom("table").id, m.geom("box").id}
    return any({int(d.contact[i].geom1), int(d.contact[i].geom2)} & own
               and {int(d.contact[i].geom1), int(d.contact[i].geom2)} & supports
               for i in range(d.ncon))


def _person_force_reference(world: World, target: np.ndarray, cap: float) -> np.ndarray:
    """The held object's force and torque (6,) as first written (np.cross, np.linalg.norm)."""
    d, body = world.data, world.model.body("object").id
    adr = world.model.jnt_qposadr[world.model.joint("object").id]
    vadr = world.model.jnt_dofadr[world.model.joint("object").id]
    weight = -world.object_mass() * world.model.opt.gravity
    force = weight + 300.0 * (target - d.qpos[adr:adr + 3]) - 20.0 * d.qvel[vadr:vadr + 3]
    norm = float(np.linalg.norm(force))
    if norm > cap:
        force = force * (cap / norm)
    rot = d.xmat[body].reshape(3, 3)
    spin = rot @ d.qvel[vadr + 3:vadr + 6]
    torque = 0.05 * np.cross(rot[:, 2], (0.0, 0.0, 1.0)) - 0.002 * spin
    size = float(np.linalg.norm(torque))
    if size > cap * 0.03:
        torque = torque * (cap * 0.03 / size)
    return np.concatenate([force, torque])


ramps = st.sampled_from([0.0, TIMESTEP_S, 2 * TIMESTEP_S, 0.01, 0.02, 0.05])
commands = st.one_of(
    st.tuples(st.just("targets"), st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8),
              ramps),
    st.tuples(st.just("flange"), st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3),
              st.floats(-0.3, 0.3), ramps),
    # The same pose again (a held arm: rows that repeat what the flange holds), or one a
    # hair away (the first rows round to where it is, the last ones do not).
    st.tuples(st.just("flange again"), st.booleans(), ramps),
    st.tuples(st.just("hold"), st.floats(-0.01, 0.02), st.floats(0.5, 10.0)),
    st.tuples(st.just("push"), st.floats(-5.0, 5.0)),
    st.tuples(st.just("let_go")),
    st.tuples(st.just("step"), st.integers(0, 30)),
)


def _apply(world: World, command: tuple[Any, ...], single_steps: bool) -> None:
    kind = command[0]
    if kind == "targets":
        lo, hi = world.actuator_ranges()
        world.set_actuator_targets(lo + np.array(command[1]) * (hi - lo), ramp_s=command[2])
    elif kind == "flange":
        here = world.flange_target()
        turn = np.zeros(4)
        mujoco.mju_mulQuat(turn, quat_from_rpy((0.0, 0.0, command[2])), here.quat)
        world.set_flange_pose(here.pos + np.array(command[1]), turn, ramp_s=command[3])
    elif kind == "flange again":
        here = world.flange_target()
        pos = np.nextafter(here.pos, np.inf) if command[1] else here.pos
        world.set_flange_pose(pos, here.quat, ramp_s=command[2])
    elif kind == "hold":
        world.person_hold(world.object_pose().pos + np.array([0.0, 0.0, command[1]]),
                          max_force_n=command[2])
    elif kind == "push":
        world.person_push((0.0, 0.0, command[1]))
    elif kind == "let_go":
        world.person_let_go()
    elif single_steps:
        for _ in range(command[1]):
            world.step(1)
    else:
        world.step(command[1])


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(commands, min_size=1, max_size=14))
def test_stepping_n_at_once_gives_the_bits_of_n_single_steps(
        program: list[tuple[Any, ...]]) -> None:
    """Ramps of any length, started and cut off anywhere, the person holding, pushing or
    not: ``step(n)`` (rows written in one loop, ramp-free steps in one MuJoCo call) is
    ``step(1)`` n times, to the bit."""
    at_once, one_by_one = _worlds()
    for world in (at_once, one_by_one):
        place_open_hand(world)
        world.set_actuator_targets(TRIPOD_FIRM, ramp_s=0.04)  # closing on the bottle
    for command in program:
        _apply(at_once, command, single_steps=False)
        _apply(one_by_one, command, single_steps=True)
        assert _state(at_once) == _state(one_by_one), command
        assert at_once.pad_forces().tobytes() == one_by_one.pad_forces().tobytes()


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8),
       st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3), st.floats(-0.5, 0.5),
       st.integers(2, 25), st.integers(2, 25))
def test_a_ramp_writes_its_rows_one_per_step(
        q: list[float], offset: list[float], yaw: float, target_steps: int,
        flange_steps: int) -> None:
    """Each step first writes the ramps' next rows: ``start + (goal - start) k/steps`` for
    the targets and the flange position, ``slerp(start, goal, k/steps)`` for its turn."""
    world, _ = _worlds()
    world.reset()
    lo, hi = world.actuator_ranges()
    goal = lo + np.array(q) * (hi - lo)
    start_q, start = world.actuator_targets(), world.flange_target()
    turn = quat_from_rpy((0.0, 0.0, yaw))
    turn = turn / np.linalg.norm(turn)  # the world takes the unit quaternion
    world.set_actuator_targets(goal, ramp_s=target_steps * TIMESTEP_S)
    world.set_flange_pose(start.pos + np.array(offset), turn, ramp_s=flange_steps * TIMESTEP_S)
    fq = np.arange(1, target_steps + 1) / target_steps
    ff = np.arange(1, flange_steps + 1) / flange_steps
    quats = slerp(start.quat, turn, ff)
    for k in range(max(target_steps, flange_steps) + 2):
        world.step(1)
        want_q = start_q + (goal - start_q) * fq[min(k, target_steps - 1)]
        want_pos = start.pos + (start.pos + np.array(offset) - start.pos) * ff[
            min(k, flange_steps - 1)]
        assert world.actuator_targets().tobytes() == want_q.tobytes()
        assert world.flange_target().pos.tobytes() == want_pos.tobytes()
        assert world.flange_target().quat.tobytes() == quats[min(k, flange_steps - 1)].tobytes()


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3), st.floats(-0.5, 0.5),
       st.integers(1, 6))
def test_a_held_flange_ramps_from_where_it_is_each_frame(
        offset: list[float], yaw: float, moves: int) -> None:
    """An arm script commands the same pose frame after frame (a hold, a pure translation):
    each frame's ramp starts where the last one ended, its rows the formula's (slerp as
    first written), however often the same ramp is asked for."""
    world, _ = _worlds()
    world.reset()
    goal = world.flange_target().pos + np.array(offset)
    turn = quat_from_rpy((0.0, 0.0, yaw))
    turn = turn / np.linalg.norm(turn)
    fractions = np.arange(1, 11) / 10
    for frame in range(3 * moves):
        start = world.flange_target()
        if frame % 3 == 0:  # a new pose now and then, then held
            goal = goal + 0.001
        world.set_flange_pose(goal, turn, ramp_s=10 * TIMESTEP_S)
        quats = _slerp_reference(start.quat, turn, fractions)
        for k in range(10):
            world.step(1)
            here = world.flange_target()
            assert here.pos.tobytes() == (start.pos + (goal - start.pos) * fractions[k]).tobytes()
            assert here.quat.tobytes() == quats[k].tobytes()


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-0.02, 0.03), st.floats(0.3, 10.0), st.integers(1, 40))
def test_the_persons_hold_is_the_np_cross_formula_each_step(
        dz: float, cap: float, steps: int) -> None:
    """The spring-damper force and the upright torque written before each held step are
    the first formula's (with np.cross and np.linalg.norm), to the bit."""
    world, _ = _worlds()
    scripted_grasp(world)
    target = world.object_pose().pos + np.array([0.0, 0.0, dz])
    world.person_hold(target, max_force_n=cap)
    for _ in range(steps):
        want = _person_force_reference(world, target, cap)
        world.step(1)
        assert world.data.xfrc_applied[world.model.body("object").id].tobytes() == want.tobytes()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8), st.integers(0, 300),
       st.floats(-6.0, 6.0))
def test_the_pad_forces_are_the_numpy_sums_and_each_state_is_computed_once(
        squeeze: list[float], steps: int, push_n: float) -> None:
    """Random grasps (the firm tripod scaled anywhere between open and twice as firm), a
    person pushing, any time after: the cached pad forces are a fresh computation's bits,
    whether read once or again, after a step, a reset or a step made on ``data`` directly."""
    world, _ = _worlds()
    scripted_grasp(world, TRIPOD_OPEN + 2 * np.array(squeeze) * (TRIPOD_FIRM - TRIPOD_OPEN))
    world.person_push((0.0, 0.0, push_n))
    world.step(steps)
    first = world.pad_forces()
    assert first.tobytes() == _pad_forces_reference(world).tobytes()
    assert world.object_touches_support() == _touches_support_reference(world)
    base = world.flange_pose()
    in_base = base.rotation.T @ (world.object_pose().pos - base.pos)  # as first written
    assert world.object_in_hand().tobytes() == in_base.tobytes()
    first[:] = 99.0  # the caller's copy: the world's is untouched
    assert world.pad_forces().tobytes() == _pad_forces_reference(world).tobytes()
    mujoco.mj_step(world.model, world.data)  # behind the world's back
    assert world.pad_forces().tobytes() == _pad_forces_reference(world).tobytes()
    world.step(1)
    assert world.pad_forces().tobytes() == _pad_forces_reference(world).tobytes()
    world.reset()
    assert world.pad_forces().tobytes() == _pad_forces_reference(world).tobytes()
    assert not world.pad_forces().any()


def test_the_pad_forces_are_read_once_per_state() -> None:
    """Two reads of one state compute the sums once (the board and the recorder share them)."""
    world, _ = _worlds()
    scripted_grasp(world)
    calls = []
    real = world._sum_pad_forces

    def counting(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
        calls.append(d.time)
        return real(m, d)

    world._sum_pad_forces = counting  # type: ignore[method-assign]
    try:
        world.pad_forces()
        world.pad_forces()
        assert len(calls) == 1
        world.step(1)
        world.pad_forces()
        world.pad_forces()
        assert len(calls) == 2
        world.step(0)  # no step: the same state
        world.pad_forces()
        assert len(calls) == 2
    finally:
        del world._sum_pad_forces
    assert np.any(world.pad_forces() != 0.0)


# -- the servo plant: the readings ---------------------------------------------------------

def _readings_reference(world: World, thermals: list[ThermalModel],
                        dt: float) -> list[ServoReading]:
    """The eight readings as first written: numpy on the arrays of all eight."""
    cal = Calibration.model_validate({})
    joints = [cal.joints[name] for name in desc.ACTUATORS]
    lower = np.array([j.lower_rad for j in joints])
    upper = np.array([j.upper_rad for j in joints])
    at_lower = np.array([j.tick_at_lower for j in joints], dtype=np.float64)
    per_tick = np.array([j.rad_per_tick for j in joints])
    position = world.actuator_positions()
    current = world.actuator_forces() / world.stall_torques() * STALL_CURRENT_MA
    speed = world.actuator_velocities() / per_tick / cal.speed_unit_ticks_s
    angle = np.minimum(np.maximum(position, lower), upper)
    ticks = np.rint(at_lower + (angle - lower) / per_tick)
    ticks = np.minimum(np.maximum(ticks, 0), TICK_MAX)
    temperature = [round(t.advance(i, dt)) for t, i in zip(thermals, current.tolist(),
                                                           strict=True)]
    return [ServoReading(*r) for r in zip(
        ticks.astype(np.int64).tolist(), np.rint(speed).astype(np.int64).tolist(),
        np.rint(current).astype(np.int64).tolist(), temperature, strict=True)]


servo_commands = st.builds(
    ServoCommand, st.integers(0, 4095), st.integers(0, 1023), st.booleans(),
    st.integers(0, 1023), st.integers(0, 2000))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(servo_commands, min_size=8, max_size=8), min_size=1, max_size=4),
       st.integers(1, 12))
def test_the_plants_readings_are_the_numpy_conversion(
        programs: list[list[ServoCommand]], frames: int) -> None:
    """Any goals, speeds, torque on or off and current caps, then frames of stepping: every
    reading (ticks, speed, current, temperature) is the numpy conversion's, and the
    targets and torque limits the plant sets are those of the first formula."""
    world, _ = _worlds()
    scripted_grasp(world)
    plant = PhysicsPlant(world)
    thermals = [ThermalModel() for _ in range(8)]
    assert [plant.reading(i) for i in range(8)] == _readings_reference(world, thermals, 0.0)
    for commands in programs:
        for i, command in enumerate(commands):
            plant.command(i, command)
        for _ in range(frames):
            world.step(10)
            before = world.actuator_targets()
            plant.advance(0.02)
            assert [plant.reading(i) for i in range(8)] == _readings_reference(
                world, thermals, 0.02)
            effort = np.array([min(c.effort_cap_ma / STALL_CURRENT_MA, 1.0)
                               if c.torque_enabled else 0.0 for c in commands])
            assert world.actuator_force_limits().tobytes() == (
                world.stall_torques() * effort).tobytes()
            assert world.actuator_targets().tobytes() == before.tobytes()  # a ramp, not a jump


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(servo_commands, min_size=8, max_size=8),
       st.lists(st.floats(-3.0, 3.0) | st.sampled_from([0.0, -0.0]), min_size=8, max_size=8),
       st.floats(1e-6, 0.1) | st.sampled_from([0.0, 0.02]))
def test_the_plants_setpoints_are_the_numpy_formula(
        commands: list[ServoCommand], last: list[float], dt: float) -> None:
    """Each target moves at most its speed toward its goal: the plant's floats are numpy's
    setpoint + minimum(maximum(goal - setpoint, -reach), reach) to the bit, the joint's
    position where torque is off (dt 0 included)."""
    world = _shared_world()
    plant = PhysicsPlant(world)
    for i, command in enumerate(commands):
        plant.command(i, command)
    plant._plan_commands()
    plant._setpoint = list(last)
    position = world.actuator_positions()
    reach = np.array(plant._reach_rad_s) * dt
    setpoint = np.array(last)
    moved = setpoint + np.minimum(np.maximum(np.array(plant._goal_rad) - setpoint, -reach),
                                  reach)
    want = np.where([c.torque_enabled for c in commands], moved, position)
    assert np.array(plant._setpoints(dt, position)).tobytes() == want.tobytes()


@functools.cache
def _shared_world() -> World:
    return World("bottle")


@given(st.floats(allow_nan=False, allow_infinity=False) | st.floats(-1e4, 1e4)
       | st.integers(-2**70, 2**70).map(float) | st.sampled_from([0.5, 1.5, 2.5, -0.5, -2.5]))
def test_a_reading_rounds_as_numpy_does(value: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's cast beyond int64
        want = int(np.rint(np.array([value])).astype(np.int64)[0])
        got = _to_int(value)
    assert got == want
    assert math.isfinite(value)


# -- the recorder's reductions -------------------------------------------------------------

@given(st.lists(st.floats(-1e3, 1e3) | st.sampled_from([0.0, -0.0]), min_size=1, max_size=5),
       st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_the_recorders_reductions_are_numpys(values: list[float], vector: list[float]) -> None:
    """The peak and mean normal force and the slip distance, as the recorder now takes
    them, are ndarray.max, ndarray.mean and np.linalg.norm to the bit."""
    normals = -np.array(values)
    assert np.float64(np.maximum.reduce(normals)).tobytes() == normals.max().tobytes()
    assert (np.float64(np.add.reduce(normals) / normals.size).tobytes()
            == normals.mean().tobytes())
    v = np.array(vector)
    assert np.float64(measure._norm(v)).tobytes() == np.float64(np.linalg.norm(v)).tobytes()
