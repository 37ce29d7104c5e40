# Properties of the pure grasp law: band, deadband, release, limits, support, input policy.
"""Hypothesis properties of :func:`controller.step`, against docs/CONTROL_LAW.md ("The steps")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controller import (
    ACTIVE_FINGERS,
    ControllerParams,
    ControllerState,
    GraspType,
    Hold,
    Mode,
    Observation,
    Request,
    step,
)
from controller.params import EXTENSIONS_OFF

# Every property runs with deadline=None: example timing varies on a shared CI machine.
# The law as docs/CONTROL_LAW.md's steps give it; its extensions, on by default, have their
# own properties (tests/test_law_extensions.py).
PARAMS = ControllerParams.model_validate(EXTENSIONS_OFF)
LOW, HIGH = PARAMS.size_range_m
GRAVITY = np.array([0.0, 0.0, -1.0])
SHEAR = PARAMS.model_copy(update={"force_model": "pad_shear"})

forces = st.floats(-1.0, 25.0)
sizes = st.floats(LOW, HIGH)
grasp_types = st.sampled_from(list(GraspType))


@st.composite
def rotations(draw: st.DrawFn) -> np.ndarray:
    """A uniformly spread rotation matrix from a drawn unit quaternion."""
    q = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)))
    assume(np.linalg.norm(q) > 0.1)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@st.composite
def observations(draw: st.DrawFn, request: Request = Request.NONE) -> Observation:
    """Finite readings on every finger, tangential in the pad plane (x = 0), random poses."""
    normal = np.array(draw(st.lists(forces, min_size=5, max_size=5)))
    shear = np.array(draw(st.lists(st.floats(-5.0, 5.0), min_size=10, max_size=10)))
    tangential = np.column_stack((np.zeros(5), shear.reshape(5, 2)))
    pads = np.stack([draw(rotations()) for _ in range(5)])
    return Observation(normal, tangential, pads, draw(rotations()), 0.02, request)


@st.composite
def states(draw: st.DrawFn, mode: Mode | None = None) -> ControllerState:
    return ControllerState(
        mode if mode is not None else draw(st.sampled_from(list(Mode))),
        draw(grasp_types), draw(sizes), draw(forces), draw(st.floats(0.0, 10.0)),
        draw(st.integers(0, PARAMS.support_debounce - 2)),
        draw(st.integers(0, 2 * PARAMS.carry_frames)),
    )


def _net_load_world(obs: Observation, active: list[int]) -> np.ndarray:
    """The active pads' loads (-normal, t_y, t_z), rotated to the world frame and summed."""
    loads = obs.tangential_n[active].copy()
    loads[:, 0] -= obs.normal_n[active]
    return np.einsum("ij,fjk,fk->i", obs.hand_orientation, obs.pad_rotations[active], loads)


def _filtered(state: ControllerState, obs: Observation,
              params: ControllerParams = PARAMS) -> tuple[float, float, float, float]:
    """fn_hat, ft_hat, f_min, f_max as docs/CONTROL_LAW.md, steps 1-3, defines them (per model)."""
    active = list(ACTIVE_FINGERS[state.grasp_type])
    fn = float(np.mean(obs.normal_n[active]))
    if params.force_model == "net_load":
        load = _net_load_world(obs, active)
        down = np.array(params.gravity_world) / np.linalg.norm(params.gravity_world)
        if state.carried_count < params.carry_frames and load @ down < 0:
            load = load - (load @ down) * down  # a support's reaction: not the pads' load
        ft = float(np.linalg.norm(load)) / len(active)
    else:
        ft = float(np.linalg.norm(np.mean(obs.tangential_n[active], axis=0)))
    fn_hat = PARAMS.alpha_normal * fn + (1 - PARAMS.alpha_normal) * state.normal_hat_n
    ft_hat = PARAMS.alpha_tangential * ft + (1 - PARAMS.alpha_tangential) * state.tangential_hat_n
    f_min = PARAMS.gain * ft_hat + PARAMS.force_offset_n
    # The band's width grows with the load: w = band_n + band_ratio * G * ft_hat.
    return fn_hat, ft_hat, f_min, f_min + PARAMS.band_n + PARAMS.band_ratio * PARAMS.gain * ft_hat


def _clamp(size: float) -> float:
    return min(max(size, LOW), HIGH)


def _moved(size: float, change: float) -> float:
    """``size`` after a step of ``change``: at most ``max_step_m`` either way, then clamped."""
    return _clamp(size + min(max(change, -PARAMS.max_step_m), PARAMS.max_step_m))


@settings(deadline=None)
@given(states(Mode.GRASP), observations())
def test_grasp_moves_the_size_by_the_stated_amount(
    state: ControllerState, obs: Observation
) -> None:
    new, cmd = step(state, obs, PARAMS)
    fn_hat, ft_hat, f_min, f_max = _filtered(state, obs)
    assert (cmd.normal_hat_n, cmd.tangential_hat_n) == pytest.approx((fn_hat, ft_hat), abs=1e-12)
    assert cmd.mode is Mode.GRASP and cmd.hold is None
    if fn_hat < f_min:
        expected = _moved(state.grasp_size_m, -PARAMS.k_grasp_m_per_n * (f_min - fn_hat))
        assert cmd.grasp_size_m <= state.grasp_size_m
    elif fn_hat > f_max:
        expected = _moved(state.grasp_size_m, PARAMS.k_grasp_m_per_n * (fn_hat - f_max))
        assert cmd.grasp_size_m >= state.grasp_size_m
    else:
        expected = state.grasp_size_m
    assert cmd.grasp_size_m == pytest.approx(expected, abs=1e-12)
    assert new.grasp_size_m == cmd.grasp_size_m


EDGES = st.sampled_from([-1e-3, 0.0, 1e-3, 0.5, 1 - 1e-3, 1.0, 1 + 1e-3])


@settings(deadline=None)
@given(states(Mode.GRASP), observations(), st.one_of(EDGES, st.floats(-1.0, 2.0)))
def test_the_band_edges_decide_the_update(
    state: ControllerState, obs: Observation, where: float
) -> None:
    """The filtered normal force placed ``where`` band widths above f_min (near the edges).

    With the pad-shear model the band does not depend on the normal forces, so placing them
    leaves it where it was (with the net-load model they are part of the load).
    """
    _, _, f_min, f_max = _filtered(state, obs, SHEAR)
    target = f_min + where * (f_max - f_min)
    fn = (target - (1 - PARAMS.alpha_normal) * state.normal_hat_n) / PARAMS.alpha_normal
    placed = Observation(np.full(5, fn), obs.tangential_n, obs.pad_rotations,
                         obs.hand_orientation, obs.dt_s)
    _, cmd = step(state, placed, SHEAR)
    assert (cmd.normal_hat_n, cmd.f_min_n, cmd.f_max_n) == pytest.approx(
        (_filtered(state, placed, SHEAR)[0], f_min, f_max), abs=1e-12)
    # At an edge the two roundings of the same sum may differ in the last bit: classify by
    # the values the law itself reports, so the check is exact.
    fn_hat, f_min, f_max = cmd.normal_hat_n, cmd.f_min_n, cmd.f_max_n
    if fn_hat < f_min:
        expected = _moved(state.grasp_size_m, -PARAMS.k_grasp_m_per_n * (f_min - fn_hat))
    elif fn_hat > f_max:
        expected = _moved(state.grasp_size_m, PARAMS.k_grasp_m_per_n * (fn_hat - f_max))
    else:
        expected = state.grasp_size_m
        assert cmd.grasp_size_m == state.grasp_size_m  # exactly: the deadband
    assert cmd.grasp_size_m == pytest.approx(expected, rel=0, abs=1e-15)


@settings(deadline=None)
@given(states(Mode.GRASP), observations(), st.floats(0.0, 2.0), st.floats(0.0, 3.0),
       st.floats(0.0, 3.0))
def test_any_band_setting_reports_its_band_and_holds_still_inside_it(
    state: ControllerState, obs: Observation, band_n: float, ratio: float, more: float
) -> None:
    """f_max = f_min + band_ratio G ft + band_n for any setting; inside it the size stays
    exactly; a wider band (larger band_ratio) never opens the grasp further."""
    params = PARAMS.model_copy(update={"band_n": band_n, "band_ratio": ratio})
    wider = params.model_copy(update={"band_ratio": ratio + more})
    _, cmd = step(state, obs, params)
    _, cmd_wider = step(state, obs, wider)
    asked = cmd.f_min_n - params.force_offset_n
    assert cmd.f_max_n == pytest.approx(cmd.f_min_n + ratio * asked + band_n, abs=1e-12)
    if cmd.f_min_n <= cmd.normal_hat_n <= cmd.f_max_n:
        assert cmd.grasp_size_m == state.grasp_size_m
    assert cmd_wider.grasp_size_m <= cmd.grasp_size_m + 1e-15


@settings(max_examples=30, deadline=None)
@given(states(), st.lists(st.tuples(observations(), st.sampled_from(list(Request))),
                          max_size=25))
def test_the_size_never_leaves_its_limits(
    state: ControllerState, run: list[tuple[Observation, Request]]
) -> None:
    for obs, request in run:
        state, cmd = step(state, Observation(obs.normal_n, obs.tangential_n, obs.pad_rotations,
                                             obs.hand_orientation, obs.dt_s, request), PARAMS)
        assert LOW <= cmd.grasp_size_m <= HIGH
        assert cmd.grasp_size_m == state.grasp_size_m


@settings(max_examples=50, deadline=None)
@given(states(), observations())
def test_no_step_moves_the_size_further_than_max_step(
    state: ControllerState, obs: Observation
) -> None:
    """Whatever the forces, the fingers are never asked to jump (no request pending)."""
    _, cmd = step(state, obs, PARAMS)
    assert abs(cmd.grasp_size_m - state.grasp_size_m) <= PARAMS.max_step_m + 1e-15


@settings(max_examples=30, deadline=None)
@given(states(Mode.RELEASE), st.lists(observations(), min_size=1, max_size=20))
def test_release_never_decreases_the_size(
    state: ControllerState, run: list[Observation]
) -> None:
    for obs in run:
        before = state
        state, cmd = step(before, obs, PARAMS)
        assert cmd.mode in (Mode.RELEASE, Mode.OPEN)
        assert cmd.grasp_size_m >= before.grasp_size_m
        fn_hat = _filtered(before, obs)[0]
        assert cmd.normal_hat_n == pytest.approx(fn_hat, abs=1e-12)
        opening = PARAMS.k_release_m_per_n * max(fn_hat, 0.0)
        assert cmd.grasp_size_m == pytest.approx(_moved(before.grasp_size_m, opening), abs=1e-12)
        if cmd.mode is Mode.OPEN:
            assert cmd.grasp_size_m == HIGH
            break


@st.composite
def loads(draw: st.DrawFn, upward: bool) -> Observation:
    """Per-finger world loads all pointing down (gravity) or all up (a support), posed."""
    hand = draw(rotations())
    pads = np.stack([draw(rotations()) for _ in range(5)])
    vertical = np.array(draw(st.lists(st.floats(0.5, 5.0), min_size=5, max_size=5)))
    slope = np.array(draw(st.lists(st.floats(-0.7, 0.7), min_size=10, max_size=10)))
    world = np.column_stack((slope.reshape(5, 2) * vertical[:, None], vertical))
    world[:, 2] *= 1.0 if upward else -1.0
    pad_loads = np.einsum("fji,fj->fi", pads, world @ hand)  # world -> hand base -> pad
    # A squeeze adds equal and opposite loads that cancel in the sum: thumb against index.
    squeeze = draw(st.floats(0.0, 20.0)) * hand.T @ np.array([1.0, 0.0, 0.0])
    pad_loads[0] += pads[0].T @ squeeze
    pad_loads[1] -= pads[1].T @ squeeze
    normal = -pad_loads[:, 0]  # compression pushes the pad along its -x
    tangential = pad_loads.copy()
    tangential[:, 0] = 0.0
    return Observation(normal, tangential, pads, hand, 0.02)


@settings(deadline=None)
@given(states(Mode.GRASP), loads(upward=True))
def test_before_the_object_is_carried_a_push_into_a_support_counts_only_sideways(
    state: ControllerState, obs: Observation
) -> None:
    """Pressing an object into the table (its load on the hand points up) is the table's to
    carry: until carried, only the sideways part is load; once carried, all of it is."""
    n = len(ACTIVE_FINGERS[state.grasp_type])
    fresh = state._replace(carried_count=0, tangential_hat_n=0.0)
    carried = state._replace(carried_count=PARAMS.carry_frames, tangential_hat_n=0.0)
    _, before = step(fresh, obs, PARAMS)
    _, after = step(carried, obs, PARAMS)
    x, y, z = before.net_force_world_n
    assert z > 0.0  # the drawn loads point up, against gravity
    a_t = PARAMS.alpha_tangential
    assert before.tangential_hat_n == pytest.approx(a_t * math.hypot(x, y) / n, abs=1e-12)
    assert after.tangential_hat_n == pytest.approx(a_t * math.hypot(x, y, z) / n, abs=1e-12)
    assert before.f_min_n < after.f_min_n


@settings(max_examples=30, deadline=None)
@given(states(Mode.GRASP), st.lists(loads(upward=False), min_size=1, max_size=20))
def test_a_load_along_gravity_never_releases(
    state: ControllerState, run: list[Observation]
) -> None:
    for obs in run:
        state, cmd = step(state, obs, PARAMS)
        assert cmd.mode is Mode.GRASP
        assert cmd.angle_to_gravity_rad < math.pi / 2
        assert cmd.support_count == 0


@settings(max_examples=30, deadline=None)
@given(states(Mode.GRASP), st.data())
def test_a_sustained_upward_push_releases_within_the_debounce_count(
    state: ControllerState, data: st.DataObject
) -> None:
    state = ControllerState(Mode.GRASP, state.grasp_type, LOW, state.normal_hat_n,
                            state.tangential_hat_n, 0, PARAMS.carry_frames)
    modes = []
    for _ in range(PARAMS.support_debounce):
        obs = data.draw(loads(upward=True))
        state, cmd = step(state, obs, PARAMS)
        modes.append(cmd.mode)
        net = np.array(cmd.net_force_world_n)
        assert np.linalg.norm(net) >= PARAMS.support_min_n
        assert cmd.angle_to_gravity_rad > math.pi / 2
    assert modes == [Mode.GRASP] * (PARAMS.support_debounce - 1) + [Mode.RELEASE]


@settings(max_examples=30, deadline=None)
@given(states(Mode.GRASP), st.lists(loads(upward=True), min_size=1, max_size=6),
       loads(upward=False))
def test_one_gravity_frame_resets_the_debounce(
    state: ControllerState, pushes: list[Observation], pull: Observation
) -> None:
    state = ControllerState(Mode.GRASP, state.grasp_type, LOW, carried_count=PARAMS.carry_frames)
    for obs in pushes[: PARAMS.support_debounce - 1]:
        state, _ = step(state, obs, PARAMS)
    state, cmd = step(state, pull, PARAMS)
    assert cmd.support_count == 0 and cmd.mode is Mode.GRASP


def test_a_weak_upward_push_below_the_minimum_never_releases() -> None:
    pads = np.stack([np.eye(3)] * 5)
    tangential = np.zeros((5, 3))
    tangential[:3, 2] = PARAMS.support_min_n / 4  # net 0.75 of the minimum, straight up
    obs = Observation(np.zeros(5), tangential, pads, np.eye(3), 0.02)
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05, carried_count=PARAMS.carry_frames)
    for _ in range(3 * PARAMS.support_debounce):
        state, cmd = step(state, obs, PARAMS)
        assert cmd.mode is Mode.GRASP
    assert cmd.angle_to_gravity_rad == pytest.approx(math.pi)


@settings(deadline=None)
@given(states(), observations(), st.sampled_from(list(Request)))
def test_identical_inputs_give_identical_outputs(
    state: ControllerState, posed: Observation, request: Request
) -> None:
    obs = Observation(posed.normal_n, posed.tangential_n, posed.pad_rotations,
                      posed.hand_orientation, posed.dt_s, request)
    copies = [a.copy() for a in (obs.normal_n, obs.tangential_n, obs.pad_rotations,
                                 obs.hand_orientation)]
    first = step(state, obs, PARAMS)
    second = step(state, obs, PARAMS)
    assert repr(first) == repr(second)
    for before, after in zip(copies, (obs.normal_n, obs.tangential_n, obs.pad_rotations,
                                      obs.hand_orientation), strict=True):
        assert np.array_equal(before, after)  # the inputs are not mutated


BAD_VALUES = st.sampled_from([(math.nan, Hold.MISSING), (math.inf, Hold.NON_FINITE),
                              (-math.inf, Hold.NON_FINITE), (1e300, Hold.OUT_OF_RANGE),
                              (-PARAMS.max_force_n * 1.01, Hold.OUT_OF_RANGE)])


@settings(deadline=None)
@given(states(), observations(), BAD_VALUES, st.integers(0, 2), st.booleans(),
       st.sampled_from(list(Request)))
def test_a_bad_reading_holds_everything(
    state: ControllerState, obs: Observation, bad: tuple[float, Hold], slot: int,
    in_normal: bool, request: Request,
) -> None:
    finger = ACTIVE_FINGERS[state.grasp_type][slot % len(ACTIVE_FINGERS[state.grasp_type])]
    normal, tangential = obs.normal_n.copy(), obs.tangential_n.copy()
    if in_normal:
        normal[finger] = bad[0]
    else:
        tangential[finger, 1] = bad[0]
    new, cmd = step(state, Observation(normal, tangential, obs.pad_rotations,
                                       obs.hand_orientation, obs.dt_s, request), PARAMS)
    assert new is state
    assert cmd.hold is bad[1]
    assert (cmd.grasp_size_m, cmd.mode) == (state.grasp_size_m, state.mode)
    # A held step still reports the band of the load it last saw.
    f_min = PARAMS.gain * state.tangential_hat_n + PARAMS.force_offset_n
    assert (cmd.f_min_n, cmd.f_max_n) == pytest.approx(
        (f_min, f_min + PARAMS.band_ratio * (f_min - PARAMS.force_offset_n) + PARAMS.band_n),
        abs=1e-12)


@settings(deadline=None)
@given(states(), observations(),
       st.one_of(st.floats(PARAMS.stale_after_s, 1e6, exclude_min=True),
                 st.floats(max_value=-1e-9), st.just(math.nan), st.just(math.inf)))
def test_a_stale_frame_holds_everything(
    state: ControllerState, obs: Observation, dt_s: float
) -> None:
    new, cmd = step(state, Observation(obs.normal_n, obs.tangential_n, obs.pad_rotations,
                                       obs.hand_orientation, dt_s), PARAMS)
    assert new is state and cmd.hold is Hold.STALE
    assert cmd.grasp_size_m == state.grasp_size_m


@settings(deadline=None)
@given(states(), observations(), st.sampled_from([math.nan, math.inf]), st.booleans(),
       st.integers(0, 2), st.integers(0, 2), st.integers(0, 2))
def test_a_bad_pose_holds_everything(
    state: ControllerState, obs: Observation, bad: float, in_hand: bool, slot: int, row: int,
    col: int,
) -> None:
    hand, pads = obs.hand_orientation.copy(), obs.pad_rotations.copy()
    if in_hand:
        hand[row, col] = bad
    else:
        active = ACTIVE_FINGERS[state.grasp_type]
        pads[active[slot % len(active)], row, col] = bad
    new, cmd = step(state, Observation(obs.normal_n, obs.tangential_n, pads, hand, obs.dt_s),
                    PARAMS)
    assert new is state and cmd.hold is Hold.BAD_POSE


@settings(deadline=None)
@given(states(Mode.GRASP), observations())
def test_an_absent_inactive_finger_is_ignored(state: ControllerState, obs: Observation) -> None:
    normal, tangential = obs.normal_n.copy(), obs.tangential_n.copy()
    normal[3:], tangential[3:] = math.nan, math.nan
    if state.grasp_type is GraspType.PINCH:
        normal[2], tangential[2] = math.nan, math.nan
    full = step(state, obs, PARAMS)
    absent = step(state, Observation(normal, tangential, obs.pad_rotations,
                                     obs.hand_orientation, obs.dt_s), PARAMS)
    assert absent[1].hold is None
    assert repr(absent) == repr(full)


def _quiet(request: Request = Request.NONE, grasp_type: GraspType | None = None) -> Observation:
    pads = np.stack([np.eye(3)] * 5)
    return Observation(np.zeros(5), np.zeros((5, 3)), pads, np.eye(3), 0.02, request,
                       grasp_type)


def test_requests_drive_the_documented_transitions() -> None:
    state = ControllerState.initial(PARAMS)
    assert (state.mode, state.grasp_size_m) == (Mode.OPEN, HIGH)
    state, cmd = step(state, _quiet(Request.RELEASE), PARAMS)
    assert cmd.mode is Mode.OPEN  # nothing to release while open
    state, cmd = step(state, _quiet(Request.GRASP, GraspType.PINCH), PARAMS)
    assert (cmd.mode, cmd.grasp_type) == (Mode.GRASP, GraspType.PINCH)
    assert cmd.grasp_size_m < HIGH  # no contact: below the band, so it closes
    closing_steps = (HIGH - LOW) / (PARAMS.k_grasp_m_per_n * PARAMS.force_offset_n)
    for _ in range(math.ceil(closing_steps) + 1):
        state, cmd = step(state, _quiet(), PARAMS)
    assert cmd.grasp_size_m == LOW and cmd.f_min_n == PARAMS.force_offset_n
    state, cmd = step(state, _quiet(Request.RELEASE), PARAMS)
    assert cmd.mode is Mode.RELEASE and cmd.grasp_size_m == LOW  # no squeeze: no opening
    state, cmd = step(state, _quiet(Request.GRASP), PARAMS)
    assert (cmd.mode, cmd.grasp_type) == (Mode.GRASP, GraspType.PINCH)
    state, cmd = step(state, _quiet(Request.OPEN), PARAMS)
    assert (cmd.mode, cmd.grasp_size_m) == (Mode.OPEN, HIGH)


@pytest.mark.parametrize("squeeze_n", [0.8, 10.0])
def test_release_opens_fully_and_then_reports_open(squeeze_n: float) -> None:
    """In proportion to the squeeze (0.8 mm a step at 0.8 N), at most max_step a step."""
    squeeze = Observation(np.full(5, squeeze_n), np.zeros((5, 3)), np.stack([np.eye(3)] * 5),
                          np.eye(3), 0.02)
    state = ControllerState(Mode.RELEASE, GraspType.TRIPOD, LOW, squeeze_n)
    sizes = [state.grasp_size_m]
    while state.mode is Mode.RELEASE:
        state, cmd = step(state, squeeze, PARAMS)
        sizes.append(cmd.grasp_size_m)
    assert (cmd.mode, cmd.grasp_size_m) == (Mode.OPEN, HIGH)
    rate = min(PARAMS.k_release_m_per_n * squeeze_n, PARAMS.max_step_m)
    assert np.diff(sizes)[:-1] == pytest.approx(rate)
    assert abs(len(sizes) - 1 - (HIGH - LOW) / rate) <= 1


@settings(max_examples=30, deadline=None)
@given(states(Mode.GRASP), st.lists(loads(upward=True), min_size=1, max_size=30))
def test_a_push_before_the_object_was_carried_never_releases(
    state: ControllerState, run: list[Observation]
) -> None:
    """An object still on the table (or nudged while closing) is not being set down."""
    state = state._replace(carried_count=0)
    for obs in run:
        state, cmd = step(state, obs, PARAMS)
        assert cmd.mode is Mode.GRASP and not cmd.support_armed


@settings(max_examples=30, deadline=None)
@given(states(Mode.GRASP), st.lists(loads(upward=False), min_size=1, max_size=4),
       st.lists(loads(upward=True), min_size=1, max_size=4))
def test_carrying_arms_support_detection_after_carry_frames(
    state: ControllerState, pulls: list[Observation], pushes: list[Observation]
) -> None:
    """A few drawn loads, cycled over the carry and the debounce (25 draws each would make
    hypothesis reject most examples in the pose strategy's filter)."""
    # Room to open: a release that reaches the largest size in its first steps ends OPEN,
    # and a squeeze above the band opens the grasp by up to max_step a frame while carried.
    room = 0.01 + PARAMS.carry_frames * PARAMS.max_step_m
    state = state._replace(carried_count=0, support_count=0,
                           grasp_size_m=min(state.grasp_size_m, HIGH - room))
    armed = []
    for i in range(PARAMS.carry_frames):
        state, cmd = step(state, pulls[i % len(pulls)], PARAMS)
        armed.append(cmd.support_armed)
    assert armed == [False] * (PARAMS.carry_frames - 1) + [True]
    for i in range(PARAMS.support_debounce):
        state, cmd = step(state, pushes[i % len(pushes)], PARAMS)
    assert cmd.mode is Mode.RELEASE


def test_the_paper_tangential_sum_is_a_setting() -> None:
    """Squeezing pads that face each other off-axis: the tangential sum sees a phantom load."""
    tilt = math.radians(30)
    c, s = math.cos(tilt), math.sin(tilt)
    # Thumb pad normal tilted 30 degrees from +y; index pad normal along -y (hand = world).
    thumb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    index = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    pads = np.stack([thumb, index, index, np.eye(3), np.eye(3)])
    squeeze = np.array([0.0, 4.0, 0.0])  # the object pushes the thumb pad along +y ...
    loads = np.zeros((5, 3))
    loads[0] = thumb.T @ squeeze
    loads[1] = index.T @ -squeeze  # ... and the index pad along -y: no net load at all
    normal = -loads[:, 0]
    tangential = loads.copy()
    tangential[:, 0] = 0.0
    obs = Observation(normal, tangential, pads, np.eye(3), 0.02)
    state = ControllerState(Mode.GRASP, GraspType.PINCH, 0.05)
    _, total = step(state, obs, PARAMS)
    _, paper = step(state, obs, PARAMS.model_copy(update={"force_model": "pad_shear"}))
    assert np.linalg.norm(total.net_force_world_n) == pytest.approx(0.0, abs=1e-9)
    assert np.linalg.norm(paper.net_force_world_n) == pytest.approx(4.0 * s, rel=1e-9)


@settings(max_examples=50, deadline=None)
@given(states(Mode.GRASP), loads(upward=False), st.floats(0.0, 20.0))
def test_a_squeeze_alone_never_raises_the_threshold(
    state: ControllerState, obs: Observation, squeeze_n: float
) -> None:
    """Equal and opposite pad loads are internal to the grasp: f_min must not follow them."""
    hand, pads = obs.hand_orientation, obs.pad_rotations
    squeeze_world = squeeze_n * hand @ np.array([0.0, 1.0, 0.0])
    loads = obs.tangential_n.copy()
    loads[:, 0] = -obs.normal_n
    loads[0] += pads[0].T @ hand.T @ squeeze_world
    loads[1] -= pads[1].T @ hand.T @ squeeze_world
    tangential = loads.copy()
    tangential[:, 0] = 0.0
    squeezed = Observation(-loads[:, 0], tangential, pads, hand, obs.dt_s)
    _, plain = step(state, obs, PARAMS)
    _, tight = step(state, squeezed, PARAMS)
    assert tight.f_min_n == pytest.approx(plain.f_min_n, abs=1e-9)
    assert tight.net_force_world_n == pytest.approx(plain.net_force_world_n, abs=1e-9)


@pytest.mark.parametrize(("weight_n", "arms"), [(0.27, True), (0.03, False)])
def test_a_light_object_arms_support_detection_above_the_carry_minimum(
    weight_n: float, arms: bool
) -> None:
    """A 28 g foam brick (0.27 N, under support_min_n) is felt as carried; noise is not."""
    assert PARAMS.carry_min_n < 0.27 < PARAMS.support_min_n
    tangential = np.zeros((5, 3))
    tangential[:3, 2] = -weight_n / 3  # pads = hand = world: the load straight down
    obs = Observation(np.zeros(5), tangential, np.stack([np.eye(3)] * 5), np.eye(3), 0.02)
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05)
    for _ in range(PARAMS.carry_frames):
        state, cmd = step(state, obs, PARAMS)
    assert cmd.support_armed is arms


# -- gravity off the default (0, 0, -1), computed here without the law's helpers -----------

directions = st.tuples(*[st.floats(-3.0, 3.0)] * 3).filter(lambda g: math.hypot(*g) > 0.1)


def _flat_load(load_world: tuple[float, float, float]) -> Observation:
    """Pads = hand = world: three tripod pads sharing ``load_world`` (the load on the pads)."""
    x, y, z = load_world
    tangential = np.zeros((5, 3))
    tangential[:3, 1:] = [y / 3, z / 3]
    normal = np.zeros(5)
    normal[:3] = -x / 3  # the pad load's x is -normal
    return Observation(normal, tangential, np.stack([np.eye(3)] * 5), np.eye(3), 0.02)


@settings(deadline=None)
@given(directions, st.tuples(*[st.floats(-10.0, 10.0)] * 3), st.booleans())
def test_any_gravity_direction_sets_the_angle_and_the_support_reaction(
    gravity: tuple[float, float, float], load: tuple[float, float, float], carried: bool
) -> None:
    assume(math.hypot(*load) > 1e-3)
    params = ControllerParams(gravity_world=gravity, alpha_tangential=1.0)
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05,
                            carried_count=25 if carried else 0)  # carry_frames = 25
    _, cmd = step(state, _flat_load(load), params)
    net, down = np.array(load), np.array(gravity) / np.linalg.norm(gravity)
    np.testing.assert_allclose(cmd.net_force_world_n, net, atol=1e-12)
    along = float(net @ down)
    angle = math.atan2(float(np.linalg.norm(np.cross(net, down))), along)
    assert cmd.angle_to_gravity_rad == pytest.approx(angle, abs=1e-9)
    counted = net if carried or along >= 0.0 else net - along * down
    assert cmd.tangential_hat_n == pytest.approx(float(np.linalg.norm(counted)) / 3, abs=1e-9)


def test_gravity_along_plus_x_carries_and_releases_along_x() -> None:
    params = ControllerParams(gravity_world=(2.0, 0.0, 0.0), alpha_tangential=1.0)
    hanging = _flat_load((0.9, 0.0, 0.0))  # the object pulls the pads along +x, with gravity
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05)
    for frame in range(25):  # carry_frames
        state, cmd = step(state, hanging, params)
        assert cmd.support_armed is (frame == 24)
        assert cmd.angle_to_gravity_rad == 0.0
        assert cmd.tangential_hat_n == pytest.approx(0.3)
    pushed = _flat_load((-1.2, 0.0, 0.3))  # a support pushes back along -x
    _, before = step(state._replace(carried_count=0), pushed, params)
    assert before.tangential_hat_n == pytest.approx(0.1)  # only the sideways 0.3 N, over 3
    for frame in range(5):  # support_debounce
        state, cmd = step(state, pushed, params)
        assert cmd.angle_to_gravity_rad == pytest.approx(math.pi - math.atan2(0.3, 1.2))
        assert cmd.mode is (Mode.RELEASE if frame == 4 else Mode.GRASP)


def test_a_load_across_gravity_is_a_right_angle_and_does_not_carry() -> None:
    params = ControllerParams(gravity_world=(0.0, -3.0, 0.0))
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05)
    for _ in range(30):
        state, cmd = step(state, _flat_load((0.0, 0.0, 2.0)), params)
        assert cmd.angle_to_gravity_rad == math.pi / 2
    assert state.carried_count == 0 and not cmd.support_armed


def test_zero_net_force_has_no_angle_and_neither_carries_nor_supports() -> None:
    """With both thresholds at 0 N, only the undefined angle keeps a zero load inert (the
    relative support test off: with it, a carried grasp in which no finger touches any more
    lets go, tests/test_law_extensions.py)."""
    params = ControllerParams(carry_min_n=0.0, support_min_n=0.0, support_floor_n=None)
    zero = _flat_load((0.0, 0.0, 0.0))
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05)
    for _ in range(30):
        state, cmd = step(state, zero, params)
        assert math.isnan(cmd.angle_to_gravity_rad)
    assert state.carried_count == 0
    armed = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05, carried_count=25)
    for _ in range(10):
        armed, cmd = step(armed, zero, params)
        assert math.isfinite(cmd.grasp_size_m) and math.isfinite(cmd.f_min_n)
    assert armed.mode is Mode.GRASP and armed.support_count == 0


def test_the_default_step_limit_and_staleness_in_numbers() -> None:
    """Defaults written out: at most 1 mm of grasp size a step, frames 0.1 s apart at most
    (the extensions off: their own steps are tests/test_law_extensions.py's)."""
    params = PARAMS
    turns = [np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0],
                       [0.0, 0.0, 1.0]]) for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]
    pads = np.stack([*turns, np.eye(3), np.eye(3)])  # three pads 120 degrees apart
    squeeze = Observation(np.array([10.0, 10.0, 10.0, 0.0, 0.0]), np.zeros((5, 3)), pads,
                          np.eye(3), 0.02)  # 10 N a pad, no net load: far above the band
    state = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05, carried_count=25)
    _, cmd = step(state, squeeze, params)
    assert np.linalg.norm(cmd.net_force_world_n) == pytest.approx(0.0, abs=1e-12)
    assert cmd.grasp_size_m == pytest.approx(0.051, abs=1e-12)  # opened by 1 mm, not 9.75
    heavy = _flat_load((0.0, 0.0, -30.0))  # 3 kg hanging, nothing squeezed: close
    _, cmd = step(state, heavy, params)
    assert cmd.grasp_size_m == pytest.approx(0.049, abs=1e-12)  # by 1 mm, not 28 mm
    _, cmd = step(state, _flat_load((0.0, 0.0, 0.0)), params)  # nothing felt
    assert cmd.grasp_size_m == pytest.approx(0.05 - 0.002 * 0.05, abs=1e-12)  # K * f_offset
    for dt_s, hold in [(0.1, None), (0.1001, Hold.STALE), (-0.001, Hold.STALE)]:
        obs = Observation(squeeze.normal_n, squeeze.tangential_n, pads, np.eye(3), dt_s)
        assert step(state, obs, params)[1].hold is hold


def test_a_grasp_request_restarts_the_carry_count_from_zero() -> None:
    hanging = _flat_load((0.0, 0.0, -0.9))  # carried: the load pulls along gravity
    armed = ControllerState(Mode.GRASP, GraspType.TRIPOD, 0.05, support_count=3,
                            carried_count=30)
    regrasp = Observation(hanging.normal_n, hanging.tangential_n, hanging.pad_rotations,
                          hanging.hand_orientation, 0.02, Request.GRASP, GraspType.PINCH)
    state, cmd = step(armed, regrasp, PARAMS)
    assert (state.carried_count, state.support_count) == (1, 0)  # this frame counts as one
    assert not cmd.support_armed and state.grasp_type is GraspType.PINCH
    opened, cmd = step(armed, Observation(hanging.normal_n, hanging.tangential_n,
                                          hanging.pad_rotations, hanging.hand_orientation,
                                          0.02, Request.OPEN), PARAMS)
    assert (opened.mode, opened.grasp_size_m, opened.carried_count) == (Mode.OPEN, 0.13, 0)
