"""Hypothesis properties of the law's extensions beyond the paper (docs/CONTROL_LAW.md).

Each extension is a :class:`ControllerParams` setting (on by default; ``EXTENSIONS_OFF``
turns them off); these properties hold
for any drawn observation sequence: the paper's law is recovered bit for bit with the
extensions neutral, slip raises the margin and never lowers it below G, the force-rate
limit and ``max_normal_n`` are never crossed by a closing step, and the grasp keeps closing
until every active finger touches.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import (
    ACTIVE_FINGERS,
    ControllerParams,
    ControllerState,
    GraspType,
    Mode,
    Observation,
    Request,
    step,
)
from controller.law import Command
from controller.params import EXTENSIONS_OFF

PARAMS = ControllerParams.model_validate(EXTENSIONS_OFF)  # the law without its extensions
LOW, HIGH = PARAMS.size_range_m
UP = np.eye(3)  # forearm up: gravity along the hand's -z

forces = st.floats(-0.5, 12.0)


@st.composite
def observations(draw: st.DrawFn) -> Observation:
    """Finite readings, pads facing along x, the hand upright; a load of any direction."""
    normal = np.array(draw(st.lists(forces, min_size=5, max_size=5)))
    shear = np.array(draw(st.lists(st.floats(-4.0, 4.0), min_size=10, max_size=10)))
    tangential = np.column_stack((np.zeros(5), shear.reshape(5, 2)))
    pads = np.stack([np.eye(3)] * 5)
    dt = draw(st.sampled_from([0.02, 0.02, 0.02, 0.04, 0.0]))
    return Observation(normal, tangential, pads, UP, dt)


sequences = st.lists(observations(), min_size=1, max_size=40)
grasp_types = st.sampled_from(list(GraspType))


def _grasping(grasp_type: GraspType, size: float = HIGH) -> ControllerState:
    return ControllerState(Mode.GRASP, grasp_type, size)


def _run(params: ControllerParams, state: ControllerState,
         obs: list[Observation]) -> list[tuple[ControllerState, ControllerState, Command]]:
    """(before, after, command) of each step."""
    out = []
    for o in obs:
        new, cmd = step(state, o, params)
        out.append((state, new, cmd))
        state = new
    return out


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences)
def test_neutral_extensions_are_the_paper_law_bit_for_bit(grasp_type: GraspType,
                                                          obs: list[Observation]) -> None:
    """The extended path with every extension at a neutral value gives the plain law's
    commands: the same floats, to the last bit."""
    neutral = PARAMS.model_copy(update={"approach_step_m": PARAMS.max_step_m,
                                        "contact_step_m": PARAMS.max_step_m})
    assert neutral.extended and not PARAMS.extended
    plain = _run(PARAMS, _grasping(grasp_type), obs)
    extended = _run(neutral, _grasping(grasp_type), obs)
    for (_, a, ca), (_, b, cb) in zip(plain, extended, strict=True):
        assert ca == cb
        assert a[:7] == b[:7]  # the paper's state; the rest is the extensions' memory


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.5, 6.0))
def test_slip_raises_the_margin_and_never_lowers_it_below_g(
    grasp_type: GraspType, obs: list[Observation], gain_max: float
) -> None:
    params = PARAMS.model_copy(update={"slip_gain_max": gain_max})
    boost = 1.0
    for _before, after, cmd in _run(params, _grasping(grasp_type), obs):
        assert 1.0 <= after.gain_boost <= max(gain_max / params.gain, 1.0) + 1e-12
        assert after.gain_boost >= boost  # within one grasp the margin only rises
        boost = after.gain_boost
        if cmd.hold is None:  # the band's floor is at least the paper's
            paper_floor = params.gain * cmd.tangential_hat_n + params.force_offset_n
            assert cmd.f_min_n >= paper_floor - 1e-12


def test_a_squeeze_that_falls_while_carried_is_a_slip_that_raises_the_margin() -> None:
    """Every finger touches, the load pulls along gravity, the normal force falls by a
    third at a steady grasp: the margin rises, and the band's floor with it."""
    params = PARAMS.model_copy(update={"slip_gain_max": 4.0})
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.06, 2.0, 0.6,
                            carried_count=params.carry_frames)

    def frame(normal: float) -> Observation:
        tangential = np.zeros((5, 3))
        tangential[:3, 2] = -0.6  # each active pad carries 0.6 N downwards (hand's -z)
        return Observation(np.array([normal] * 3 + [0.0, 0.0]), tangential,
                           np.stack([np.eye(3)] * 5), UP, 0.02)

    for _ in range(5):
        state, _ = step(state, frame(2.0), params)
    assert state.gain_boost == 1.0
    for _ in range(5):
        state, cmd = step(state, frame(1.2), params)
    assert state.gain_boost > 1.0
    assert cmd.f_min_n > params.gain * cmd.tangential_hat_n + params.force_offset_n


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.5, 50.0))
def test_no_closing_step_while_the_force_rises_faster_than_the_limit(
    grasp_type: GraspType, obs: list[Observation], rate: float
) -> None:
    params = PARAMS.model_copy(update={"max_force_rate_n_per_s": rate,
                                       "close_until_all_touch": True})
    for (before, after, cmd), o in zip(_run(params, _grasping(grasp_type), obs), obs,
                                       strict=True):
        if cmd.hold is None and after.mode is Mode.GRASP and o.dt_s > 0 \
                and (after.normal_hat_n - before.normal_hat_n) / o.dt_s > rate:
            assert after.grasp_size_m >= before.grasp_size_m


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.2, 8.0))
def test_no_closing_step_past_max_normal_and_the_band_stays_under_it(
    grasp_type: GraspType, obs: list[Observation], cap: float
) -> None:
    params = PARAMS.model_copy(update={"max_normal_n": cap, "close_until_all_touch": True})
    active = list(ACTIVE_FINGERS[grasp_type])
    for (before, after, cmd), o in zip(_run(params, _grasping(grasp_type), obs), obs,
                                       strict=True):
        if cmd.hold is not None:
            continue
        assert cmd.f_max_n <= cap and cmd.f_min_n <= cmd.f_max_n
        if after.mode is Mode.GRASP and max(o.normal_n[active]) >= cap:
            assert after.grasp_size_m >= before.grasp_size_m  # never closes; opens above


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.2, 8.0))
def test_the_band_never_asks_for_a_mean_that_would_press_the_hardest_finger_past_the_cap(
    grasp_type: GraspType, obs: list[Observation], cap: float
) -> None:
    """The band is on the mean, the cap on one finger: at the fingers' present shares of the
    squeeze, the band's top is where the hardest-pressing finger reaches the cap."""
    params = PARAMS.model_copy(update={"max_normal_n": cap})
    active = list(ACTIVE_FINGERS[grasp_type])
    for (_, _, cmd), o in zip(_run(params, _grasping(grasp_type), obs), obs, strict=True):
        if cmd.hold is not None:
            continue
        mean, highest = float(np.mean(o.normal_n[active])), float(max(o.normal_n[active]))
        if 0.0 < mean < highest:
            assert cmd.f_max_n <= cap * mean / highest * (1 + 1e-12)
        assert cmd.f_min_n <= cmd.f_max_n


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.2, 8.0), st.floats(0.0001, 0.002))
def test_a_closing_step_shrinks_with_the_hardest_fingers_headroom_under_the_cap(
    grasp_type: GraspType, obs: list[Observation], cap: float, contact_step: float
) -> None:
    """Once a finger touches, a closing step is at most the contact step times the share of
    the cap the hardest-pressing finger has left: none at the cap."""
    params = PARAMS.model_copy(update={"max_normal_n": cap, "contact_step_m": contact_step,
                                       "close_until_all_touch": True})
    active = list(ACTIVE_FINGERS[grasp_type])
    for (before, after, cmd), o in zip(_run(params, _grasping(grasp_type), obs), obs,
                                       strict=True):
        highest = float(max(o.normal_n[active]))
        if cmd.hold is None and after.mode is Mode.GRASP and highest >= params.contact_n:
            closed = before.grasp_size_m - after.grasp_size_m
            assert closed <= contact_step * max(cap - highest, 0.0) / cap + 1e-12


def test_held_near_the_cap_the_grasp_stays_put_instead_of_hunting() -> None:
    """The cup's third 40 g lot in numbers: the margin raised to 4 asks for a mean of 1.77 N,
    but the thumb, pressing 1.31 times the mean, would pass the 1.75 N cap above a mean of
    1.34 N; the band sits just under that, and a squeeze inside it moves nothing."""
    params = PARAMS.model_copy(update={"max_normal_n": 1.75, "slip_gain_max": 4.0})
    normal = np.array([1.68, 1.37, 0.80, 0.0, 0.0])
    tangential = np.zeros((5, 3))
    tangential[:3, 2] = -0.43  # each active pad carries 0.43 N downwards (hand's -z)
    obs = Observation(normal, tangential, np.stack([np.eye(3)] * 5), UP, 0.02)
    mean = float(np.mean(normal[:3]))
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.078, mean + 0.02, 0.43,
                            carried_count=params.carry_frames, gain_boost=2.0,
                            slip_ref_n=mean + 0.02)
    new, cmd = step(state, obs, params)
    assert cmd.f_max_n == pytest.approx(1.75 * mean / 1.68)
    assert cmd.f_min_n == pytest.approx(cmd.f_max_n - params.band_n)
    assert cmd.f_min_n <= cmd.normal_hat_n <= cmd.f_max_n
    assert new.grasp_size_m == state.grasp_size_m
    uncapped, _ = step(state, obs, params.model_copy(update={"max_normal_n": None}))
    assert uncapped.grasp_size_m < state.grasp_size_m  # without the cap it would squeeze on


@settings(deadline=None, max_examples=150)
@given(grasp_types, st.floats(LOW + 0.002, HIGH), st.data())
def test_the_grasp_closes_until_every_active_finger_touches(
    grasp_type: GraspType, size: float, data: st.DataObject
) -> None:
    """One finger pressing hard enough for the mean to sit in the band is not enough."""
    params = PARAMS.model_copy(update={"close_until_all_touch": True})
    active = ACTIVE_FINGERS[grasp_type]
    normal = np.zeros(5)
    normal[active[-1]] = data.draw(st.floats(0.2, 0.95))  # the last finger alone presses
    obs = Observation(normal, np.zeros((5, 3)), np.stack([np.eye(3)] * 5), UP, 0.02)
    state = ControllerState(Mode.GRASP, grasp_type, size, float(np.mean(normal[list(active)])))
    new, _ = step(state, obs, params)
    assert new.grasp_size_m < size
    assert new.ready_count == 0
    plain, _ = step(state, obs, PARAMS)
    assert plain.grasp_size_m >= new.grasp_size_m
    normal[active[-1]] = 1.5  # past touch_max_n: no squeezing harder for the others
    pressed = Observation(normal, np.zeros((5, 3)), np.stack([np.eye(3)] * 5), UP, 0.02)
    alone, _ = step(state, pressed, params)
    assert alone.grasp_size_m == step(state, pressed, PARAMS)[0].grasp_size_m


def test_ready_to_lift_counts_only_steady_frames_with_every_finger_touching() -> None:
    params = PARAMS.model_copy(update={"close_until_all_touch": True})
    facing = np.stack([np.diag([-1.0, -1.0, 1.0])] + [np.eye(3)] * 4)  # thumb opposes
    squeeze = np.array([0.12, 0.06, 0.06, 0.0, 0.0])  # balanced: no net load, mean 0.08 N
    obs = Observation(squeeze, np.zeros((5, 3)), facing, UP, 0.02)
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.06, 0.08)
    for i in range(1, 6):
        state, cmd = step(state, obs, params)
        assert cmd.f_min_n <= cmd.normal_hat_n <= cmd.f_max_n
        assert state.ready_count == i
    lifted = Observation(np.array([0.12, 0.0, 0.06, 0.0, 0.0]), np.zeros((5, 3)), facing,
                         UP, 0.02)
    state, _ = step(state, lifted, params)
    assert state.ready_count == 0


def test_a_new_grasp_forgets_the_raised_margin() -> None:
    params = PARAMS.model_copy(update={"slip_gain_max": 4.0})
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.06, 1.0, gain_boost=1.8,
                            slip_ref_n=2.0, ready_count=7)
    obs = Observation(np.zeros(5), np.zeros((5, 3)), np.stack([np.eye(3)] * 5), UP, 0.02,
                      Request.GRASP, GraspType.PINCH)
    new, _ = step(state, obs, params)
    assert (new.gain_boost, new.ready_count) == (1.0, 0)
    assert math.isclose(new.slip_ref_n, 0.0, abs_tol=1.0)  # re-armed from this frame


def test_a_support_push_or_a_pad_pushed_from_outside_never_closes_the_grasp() -> None:
    params = PARAMS.model_copy(update={"hold_on_outside_push": True})
    pads = np.stack([np.eye(3)] * 5)
    backwards = Observation(np.array([0.2, -1.0, 0.2, 0.0, 0.0]), np.zeros((5, 3)), pads,
                            UP, 0.02)
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.06, 0.0)
    new, _ = step(state, backwards, params)
    assert new.grasp_size_m >= 0.06
    closes, _ = step(state, backwards, PARAMS)
    assert closes.grasp_size_m < 0.06  # the paper's law squeezes for it
