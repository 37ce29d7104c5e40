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


FACING = np.stack([np.diag([-1.0, -1.0, 1.0])] + [np.eye(3)] * 4)  # the thumb opposes


def _pinch(lift_n: float, squeeze_n: float = 0.08, rng: np.random.Generator | None = None,
           noise_n: float = 0.0) -> Observation:
    """Thumb and index squeezing ``squeeze_n`` each and carrying ``lift_n`` together (a
    negative ``lift_n`` is a support pushing up), each reading with Gaussian noise."""
    normal = np.array([squeeze_n, squeeze_n, 0.0, 0.0, 0.0])
    tangential = np.zeros((5, 3))
    tangential[:2, 2] = -lift_n / 2
    if rng is not None:
        normal[:2] += rng.normal(0.0, noise_n, 2)
        tangential[:2, 1:] += rng.normal(0.0, noise_n, (2, 2))
    return Observation(normal, tangential, FACING, UP, 0.02)


RELATIVE = PARAMS.model_copy(update={"light_load_n": 0.005, "support_floor_n": 0.03})


def test_a_1_g_object_in_the_sensors_noise_is_carried_and_a_light_touch_sets_it_down() -> None:
    """1 g (9.8 mN) under 5 mN of noise on every axis of both pads: the raw load never
    passes carry_min_n for long, its low-pass does; 3000 frames (a minute) carried in the
    noise never release it; a 60 mN push from the table does, within the debounce."""
    rng = np.random.default_rng(7)
    for params, carried in ((RELATIVE, True), (PARAMS, False)):
        state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04)
        armed = []
        for _ in range(3000):
            state, cmd = step(state, _pinch(0.0098, rng=rng, noise_n=0.005), params)
            armed.append(cmd.support_armed)
            assert cmd.mode is Mode.GRASP
        assert armed[-1] is carried and any(armed) is carried
        frames = 0
        while cmd.mode is Mode.GRASP and frames < 12:
            state, cmd = step(state, _pinch(-0.06, rng=rng, noise_n=0.005), params)
            frames += 1
        assert (cmd.mode is Mode.RELEASE) is carried
        if carried:
            assert frames <= params.support_debounce + 1


@pytest.mark.parametrize("pushed", [True, False])
def test_a_carried_object_that_leaves_the_grasp_is_let_go(pushed: bool) -> None:
    """No finger touching a carried object any more: pushed out by the support, taken by a
    person, or fallen; counted towards the release (with hold_on_outside_push the grasp
    holds meanwhile), where the paper's law closes on the empty hand."""
    holding = RELATIVE.model_copy(update={"hold_on_outside_push": True})
    for params, released in ((holding, True), (PARAMS, False)):
        state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04, carried_count=99)
        if pushed:
            state, cmd = step(state, _pinch(-0.4), params)
            assert cmd.support_count == 1
        frames = params.support_debounce - pushed
        sizes = []
        for _ in range(frames):
            state, cmd = step(state, _pinch(0.0, squeeze_n=0.0), params)
            sizes.append(cmd.grasp_size_m)
        assert (cmd.mode is Mode.RELEASE) is released
        if released:
            assert min(sizes) >= 0.04  # never closed on the empty hand


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.005, 0.3), st.floats(0.05, 2.0))
def test_the_relative_support_test_releases_no_later_than_the_absolute_one(
    grasp_type: GraspType, obs: list[Observation], floor_n: float, ratio: float
) -> None:
    """The push it needs lies between the floor and support_min_n, and the other frames
    run the law unchanged: on any sequence, a carried object is released at the same frame
    as with support_min_n alone or earlier, with the same grasp sizes until then."""
    relative = PARAMS.model_copy(update={"support_floor_n": floor_n, "support_ratio": ratio})
    start = ControllerState(Mode.GRASP, grasp_type, HIGH - 0.05, carried_count=99)
    plain, rel = _run(PARAMS, start, obs), _run(relative, start, obs)

    def first_release(run: list[tuple[ControllerState, ControllerState, Command]]) -> int:
        return next((i for i, (_, _, c) in enumerate(run) if c.mode is not Mode.GRASP),
                    len(run))

    end = first_release(rel)
    assert end <= first_release(plain)
    assert [c.grasp_size_m for _, _, c in rel[:end]] == \
        [c.grasp_size_m for _, _, c in plain[:end]]


@settings(deadline=None, max_examples=150)
@given(st.lists(st.tuples(st.floats(0.0, 0.0299), st.floats(0.06, 3.0)), min_size=1,
                max_size=40))
def test_a_push_under_the_floor_never_releases(pushes: list[tuple[float, float]]) -> None:
    """With nothing carried yet to scale it, the floor is the least push that counts."""
    state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04, carried_count=99)
    for push_n, squeeze_n in pushes:
        state, cmd = step(state, _pinch(-push_n, squeeze_n), RELATIVE)
        assert cmd.mode is Mode.GRASP


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.0001, 0.003))
def test_a_release_opens_at_least_the_least_step_every_frame(
    grasp_type: GraspType, obs: list[Observation], least_m: float
) -> None:
    params = PARAMS.model_copy(update={"release_min_step_m": least_m})
    state = ControllerState(Mode.RELEASE, grasp_type, LOW)
    for before, after, cmd in _run(params, state, obs):
        if before.mode is Mode.RELEASE and cmd.hold is None:
            opened = after.grasp_size_m - before.grasp_size_m
            assert opened >= min(least_m, params.max_step_m, HIGH - before.grasp_size_m) \
                - 1e-15


def test_a_light_load_arms_only_while_every_active_finger_touches() -> None:
    """A few mN along gravity while the fingers barely touch (under contact_n) is a drift
    of the sensors, not an object carried."""
    state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04)
    off = _pinch(0.0098, squeeze_n=0.9 * RELATIVE.contact_n)
    for _ in range(200):
        state, cmd = step(state, off, RELATIVE)
        assert not cmd.support_armed
    for _ in range(200):
        state, cmd = step(state, _pinch(0.0098), RELATIVE)
    assert cmd.support_armed


@settings(deadline=None, max_examples=150)
@given(st.floats(0.0, 2.0), st.floats(0.05, 10.0), st.floats(0.05, 1.0), st.floats(0.0, 1.0))
def test_a_fragile_objects_offset_keeps_part_of_its_budget_for_the_load(
    offset_n: float, cap_n: float, ratio: float, squeeze_n: float
) -> None:
    """With no load, the band's floor is f_offset, at most offset_cap_ratio of the cap."""
    params = PARAMS.model_copy(update={"force_offset_n": offset_n, "max_normal_n": cap_n,
                                       "offset_cap_ratio": ratio})
    state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04)
    _, cmd = step(state, _pinch(0.0, squeeze_n), params)
    assert cmd.f_min_n <= min(offset_n, ratio * cap_n) + 1e-12
    _, free = step(state, _pinch(0.0, squeeze_n),
                   params.model_copy(update={"max_normal_n": None}))
    assert free.f_min_n == offset_n


@settings(deadline=None, max_examples=150)
@given(grasp_types, sequences, st.floats(0.2, 8.0), st.one_of(st.none(), st.floats(0.2, 8.0)))
def test_the_hands_own_limit_is_kept_like_the_objects_and_the_lower_applies(
    grasp_type: GraspType, obs: list[Observation], hand_n: float, object_n: float | None
) -> None:
    """No closing step once the hardest-pressing active finger is at the lower of the two
    limits; the hand's alone gives the same commands as an object limit of that value."""
    params = PARAMS.model_copy(update={"hand_max_normal_n": hand_n, "max_normal_n": object_n})
    limit = hand_n if object_n is None else min(hand_n, object_n)
    state = _grasping(grasp_type)
    for o in obs:
        new, cmd = step(state, o, params)
        highest = max(o.normal_n[i] for i in ACTIVE_FINGERS[state.grasp_type])
        if highest >= limit and cmd.hold is None and new.mode is Mode.GRASP:
            assert new.grasp_size_m >= state.grasp_size_m
        state = new
    if object_n is None:
        alone = PARAMS.model_copy(update={"max_normal_n": hand_n})
        same = [c for _, _, c in _run(alone, _grasping(grasp_type), obs)]
        mine = [c for _, _, c in _run(params, _grasping(grasp_type), obs)]
        assert [c.grasp_size_m for c in mine] == [c.grasp_size_m for c in same]


RELIEF = RELATIVE.model_copy(update={"relief_ratio": 0.25})


def _carried(params: ControllerParams, lift_n: float, frames: int = 100) -> ControllerState:
    """A pinch that has carried ``lift_n`` for ``frames`` frames (armed, its load known)."""
    state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04)
    for _ in range(frames):
        state, cmd = step(state, _pinch(lift_n, squeeze_n=2.0), params)
        assert cmd.mode is Mode.GRASP
    assert cmd.support_armed
    return state


def test_a_support_that_takes_the_weight_while_the_load_still_points_down_is_felt() -> None:
    """A 4 N load set down: the table takes it while the sliding pads still feel 0.4 N
    pulling down (the bottle at friction 0.8 in add_weight). The load never points up, so
    only the relief counts it: released once the load's low-pass has fallen under a quarter
    (17 frames at load_alpha 0.1) and the debounce has passed, within half a second; never
    without it."""
    for params, released in ((RELIEF, True), (RELATIVE, False)):
        state = _carried(params, 4.0)
        modes = []
        for _ in range(50):
            state, cmd = step(state, _pinch(0.4, squeeze_n=2.0), params)
            modes.append(cmd.mode)
        assert (Mode.RELEASE in modes) is released
        if released:
            assert 17 + params.support_debounce - 2 <= modes.index(Mode.RELEASE) <= 24


@settings(deadline=None, max_examples=150)
@given(st.floats(0.2, 6.0), st.lists(st.floats(1.0, 3.0), min_size=1, max_size=60))
def test_a_load_that_stays_over_its_share_of_the_most_carried_is_never_relief(
    lift_n: float, factors: list[float]
) -> None:
    """Carried at ``lift_n``, then loads between it and three times it (coins falling in, an
    arm accelerating): the most carried is at most three times ``lift_n``, a quarter of
    which is under every load, so the relief changes nothing, frame for frame."""
    with_relief, without = _carried(RELIEF, lift_n), _carried(RELATIVE, lift_n)
    for factor in factors:
        with_relief, a = step(with_relief, _pinch(factor * lift_n, squeeze_n=2.0), RELIEF)
        without, b = step(without, _pinch(factor * lift_n, squeeze_n=2.0), RELATIVE)
        assert a == b and a.mode is Mode.GRASP


@settings(deadline=None, max_examples=150)
@given(st.floats(0.0, 0.02), st.sampled_from([0.0, 0.005]), st.integers(0, 2**32 - 1))
def test_a_light_object_set_down_without_a_push_is_not_relief(lift_n: float, noise_n: float,
                                                               seed: int) -> None:
    """Up to 2 g carried, steadily or in 5 mN of noise, then nothing carried (set down
    gently, no push): the fall is under the floor of the push a release needs, so the relief
    never counts it; a light object is let go by its push (or by leaving the grasp)."""
    rng = np.random.default_rng(seed)
    state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04, carried_count=99)
    for lift in [lift_n] * 300 + [0.0] * 100:
        state, cmd = step(state, _pinch(lift, rng=rng, noise_n=noise_n), RELIEF)
        assert cmd.mode is Mode.GRASP


def test_a_grasp_chattering_on_the_table_is_never_relieved() -> None:
    """Loads jumping between 3 N and 0.5 N frame by frame (a tripod chattering on a chips
    can at friction 0.8, pressing it into the table) arm the support test but are no steady
    carry, nor is a calm stretch well under what the chatter's low-pass reached; when the
    load then falls, the relief does not count it: the same commands as without it."""
    with_relief = ControllerState(Mode.GRASP, GraspType.PINCH, 0.04)
    without = with_relief
    for lift in [3.0, 0.5] * 100 + [1.2] * 60 + [0.3] * 30:
        with_relief, a = step(with_relief, _pinch(lift, squeeze_n=2.0), RELIEF)
        without, b = step(without, _pinch(lift, squeeze_n=2.0), RELATIVE)
        assert a == b and a.mode is Mode.GRASP
    assert a.support_armed and with_relief.steady_count == 0


@settings(deadline=None, max_examples=150)
@given(st.floats(0.2, 6.0), st.floats(0.0, 1.0), st.integers(1, 16), st.floats(0.3, 1.0))
def test_a_short_dip_or_a_lasting_part_of_the_load_is_never_relief(
    lift_n: float, depth: float, frames: int, kept: float
) -> None:
    """After a steady carry: the load dipping to any part of it for up to 16 frames (an arm
    that decelerates, a bump) and coming back, or 0.3 of it or more for good, never releases;
    the low-pass takes about 14 frames to fall under a quarter even to nothing."""
    state = _carried(RELIEF, lift_n)
    assert state.steady_count >= RELIEF.carry_frames
    for lift in [depth * lift_n] * frames + [lift_n] * 60 + [kept * lift_n] * 200:
        state, cmd = step(state, _pinch(lift, squeeze_n=2.0), RELIEF)
        assert cmd.mode is Mode.GRASP
