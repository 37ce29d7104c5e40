"""The paper's grasp law as one pure function, ``step(state, observation, params)``:
force-feedback grasp-size control with a GRASP/RELEASE state machine (docs/CONTROL_LAW.md).

Pure and deterministic: no I/O, no clock, no globals. Forces are compression-positive.

Per step, over the active fingers of the grasp type:

1. ``fn`` = mean normal force. ``ft`` = the tangential load per finger: by default
   (``force_model="net_load"``) the magnitude of the pads' summed load in the world frame
   divided by the number of active fingers; with ``force_model="pad_shear"`` (the paper's
   reading) the magnitude of the mean tangential vector of the pad frames.
   Why the default: a squeeze is internal to the grasp and cancels in the summed load, which
   is exactly what friction has to carry; read as pad shear on the RH8D, whose thumb pad
   faces the index off-axis, part of every squeeze raises f_min, which squeezes harder
   (docs/TUNING.md).
   Until the object has been carried (support detection not yet armed, see 7), the part of
   the summed load that points against gravity is left out of ``ft``: it is a support's
   reaction to the fingers pushing the object into it (the table under a grasp from
   above), which the support carries, not the pads' friction; counted, it raised f_min
   (docs/TUNING.md). Once carried, an upward load is a support or a person, and counts in
   full until support detection lets go.
2. Low-pass: ``x_hat <- a*x + (1-a)*x_hat`` with ``a_n`` for ``fn`` and ``a_t`` for ``ft``.
3. Band (:meth:`ControllerParams.band`): ``f_min = G*ft_hat + f_offset``,
   ``f_max = f_min + w`` with a width that grows with the load,
   ``w = band_n + band_ratio*G*ft_hat``, the part that the load asks for (``band_ratio =
   0`` is a fixed width, the paper's form; why not fixed: docs/TUNING.md).
4. GRASP: ``g -= K*(f_min - fn_hat)`` below the band, ``g += K*(fn_hat - f_max)`` above
   it, unchanged inside it.
5. RELEASE: ``g += K_release*max(fn_hat, 0)`` (never closes).
6. A step changes ``g`` by at most ``max_step`` (the fingers' speed: a force spike at first
   contact must not slam them shut); ``g`` is clamped to the size limits and starts at the
   maximum.
7. Support: the pad forces, rotated to the world frame and summed, point more than
   ``support_angle`` away from gravity with at least ``support_min`` newtons for
   ``support_debounce`` consecutive frames: GRASP becomes RELEASE. The sum is of the whole
   pad forces by default (``force_model="net_load"``): by Newton it is exactly the load the
   object puts on the hand, gravity plus whatever supports or pulls it. The paper sums the
   tangential parts only (``force_model="pad_shear"``), which equals the load only when
   the pads face each other squarely, as the RH8D's thumb does not (docs/TUNING.md).
   Support detection is armed only after the load has pulled along gravity (within
   ``support_angle``, at least ``carry_min``) for ``carry_frames`` consecutive frames in
   GRASP: an object still resting on the table, or nudged while the fingers close on it,
   is never mistaken for one being set down.

Modes and transitions (requests come from the operator):

- OPEN: the hand is open at the largest grasp size. GRASP request -> GRASP.
- GRASP: the force loop holds the object. Support detected -> RELEASE;
  RELEASE request -> RELEASE; OPEN request -> OPEN.
- RELEASE: the grasp opens in proportion to the squeeze. It is latched (gravity seen
  again while letting go does not close the hand). Grasp size reaching its maximum
  -> OPEN; GRASP request -> GRASP (from the present size); OPEN request -> OPEN.

Input policy: an active finger's reading that is NaN (missing), infinite or beyond
``max_force_n`` (corrupt: the FTS3 reads up to about 30 N), a
non-finite hand orientation or pad rotation, or a frame whose ``dt_s`` is not a
finite, non-negative number within ``stale_after_s`` is not used. The step then
returns the state unchanged (grasp size held: never loosened, never tightened;
filters, counters and mode untouched, the request not consumed) and the command's
``hold`` says why. Deciding when to stop is the caller's job (see GraspLoop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller.params import ControllerParams

FloatArray = NDArray[np.float64]


class Mode(StrEnum):
    """The state machine's modes."""

    OPEN = "open"
    GRASP = "grasp"
    RELEASE = "release"


class Request(StrEnum):
    """What the operator asks for on this step."""

    NONE = "none"
    GRASP = "grasp"
    RELEASE = "release"
    OPEN = "open"


class GraspType(StrEnum):
    """Grasp types of the posture decoder (the values are the decoder's names)."""

    TRIPOD = "tripod"
    PINCH = "pinch"
    LATERAL_TRIPOD = "lateral_tripod"


#: Finger indices (thumb 0, index 1, middle 2, ring 3, little 4) each grasp type uses.
ACTIVE_FINGERS: dict[GraspType, tuple[int, ...]] = {
    GraspType.TRIPOD: (0, 1, 2),
    GraspType.PINCH: (0, 1),
    GraspType.LATERAL_TRIPOD: (0, 1, 2),
}


class Hold(StrEnum):
    """Why a step held the grasp instead of running the law."""

    MISSING = "missing"  # an active finger's reading is NaN
    NON_FINITE = "non_finite"  # an active finger's reading is infinite
    OUT_OF_RANGE = "out_of_range"  # an active finger's reading exceeds max_force_n
    BAD_POSE = "bad_pose"  # hand orientation or an active pad rotation is not finite
    STALE = "stale"  # dt_s is not finite, negative or above the staleness limit


@dataclass(frozen=True)
class Observation:
    """What one sensor frame tells the law.

    ``normal_n`` (5,) compression-positive newtons and ``tangential_n`` (5, 3) newtons in
    each pad frame (the load the object puts on the pad), from the fingertip sensors
    (:class:`controller.sensing.FingertipReading`; for the FTS3, :func:`fts3.decompose`);
    ``pad_rotations`` (5, 3, 3) hand-base-from-pad, from
    :func:`synergy.kinematics.fingertip_frames`; ``hand_orientation`` (3, 3)
    world-from-hand-base, from the arm; ``dt_s`` seconds since the previous frame.
    """

    normal_n: FloatArray
    tangential_n: FloatArray
    pad_rotations: FloatArray
    hand_orientation: FloatArray
    dt_s: float
    request: Request = Request.NONE
    grasp_type: GraspType | None = None  # with a GRASP request; None keeps the present type


class ControllerState(NamedTuple):
    """Everything the law remembers between steps (a NamedTuple: built every step, and a
    frozen dataclass's field-by-field ``__init__`` cost a third of the step)."""

    mode: Mode
    grasp_type: GraspType
    grasp_size_m: float
    normal_hat_n: float = 0.0
    tangential_hat_n: float = 0.0
    support_count: int = 0
    carried_count: int = 0  # frames the load has pulled along gravity (arms support detection)
    # The extensions' memory (controller.params; unused while they are off):
    gain_boost: float = 1.0  # the margin now, over params.gain (slip raises it, never < 1)
    slip_ref_n: float = 0.0  # the filtered normal force a fall is measured from
    ready_count: int = 0  # frames every active finger has touched with the mean in the band
    load_hat_n: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the summed load, low-passed
    carried_ref_n: float = 0.0  # the largest low-passed load carried (within the carry angle)
    steady_count: int = 0  # steady carried frames in this grasp (relief; kept at carry_frames)

    @classmethod
    def initial(
        cls, params: ControllerParams, grasp_type: GraspType = GraspType.TRIPOD
    ) -> ControllerState:
        """OPEN at the largest grasp size, filters at zero."""
        return cls(Mode.OPEN, grasp_type, params.size_range_m[1])


class Command(NamedTuple):
    """The grasp to send, and the signals a plot or log needs (forces in N, angles in rad)."""

    grasp_size_m: float
    grasp_type: GraspType
    mode: Mode
    hold: Hold | None
    normal_hat_n: float
    tangential_hat_n: float
    f_min_n: float
    f_max_n: float
    net_force_world_n: tuple[float, float, float]  # summed pad load, world frame
    angle_to_gravity_rad: float  # NaN when the net force is zero
    support_count: int
    support_armed: bool


_NAN3 = (math.nan, math.nan, math.nan)


Vector = tuple[float, float, float]


def _reading_fault(dt_s: float, readings: list[float], params: ControllerParams) -> Hold | None:
    """The input policy for the frame interval and the active fingers' readings."""
    if not (math.isfinite(dt_s) and 0.0 <= dt_s <= params.stale_after_s):
        return Hold.STALE
    # A finite sum means every term is finite (NaN and inf propagate); classify otherwise.
    if not math.isfinite(sum(readings)):
        if any(v != v for v in readings):
            return Hold.MISSING
        if not all(map(math.isfinite, readings)):
            return Hold.NON_FINITE
    if max(map(abs, readings)) > params.max_force_n:
        return Hold.OUT_OF_RANGE
    return None


def _held(state: ControllerState, params: ControllerParams, reason: Hold) -> Command:
    f_min, f_max = params.band(state.tangential_hat_n)
    return Command(state.grasp_size_m, state.grasp_type, state.mode, reason, state.normal_hat_n,
                   state.tangential_hat_n, f_min, f_max, _NAN3, math.nan,
                   state.support_count, state.carried_count >= params.carry_frames)


def _after_request(state: ControllerState, obs: Observation, params: ControllerParams,
                   grasp_type: GraspType) -> ControllerState:
    """Apply the operator's request (mode changes only; OPEN also opens the grasp)."""
    if obs.request is Request.OPEN:
        return state._replace(mode=Mode.OPEN, grasp_size_m=params.size_range_m[1],
                       support_count=0, carried_count=0)
    if obs.request is Request.GRASP:
        return state._replace(mode=Mode.GRASP, support_count=0, carried_count=0,
                       grasp_type=grasp_type, gain_boost=1.0, slip_ref_n=0.0, ready_count=0,
                       carried_ref_n=0.0, steady_count=0)
    if obs.request is Request.RELEASE and state.mode is Mode.GRASP:
        return state._replace(mode=Mode.RELEASE, support_count=0)
    return state


def _net_force_world(normal: list[float], tangential: list[list[float]],
                     pads: list[list[list[float]]], hand: list[list[float]],
                     active: tuple[int, ...], total: bool) -> Vector:
    """Sum of the active pads' loads, rotated pad -> hand base -> world.

    The load on a pad in its frame is ``(-normal, t_y, t_z)`` (compression pushes along
    -x); with ``total`` False only the tangential part ``(0, t_y, t_z)`` is summed.
    """
    x = y = z = 0.0
    for i in active:
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = pads[i]
        t0, t1, t2 = tangential[i]
        if total:
            t0 -= normal[i]
        x += r00 * t0 + r01 * t1 + r02 * t2
        y += r10 * t0 + r11 * t1 + r12 * t2
        z += r20 * t0 + r21 * t1 + r22 * t2
    (h00, h01, h02), (h10, h11, h12), (h20, h21, h22) = hand
    return (h00 * x + h01 * y + h02 * z, h10 * x + h11 * y + h12 * z,
            h20 * x + h21 * y + h22 * z)


def _relieved(along_n: float, carried_n: float, push_n: float, ratio: float) -> bool:
    """The load along gravity ``along_n`` has fallen to ``ratio`` of the most carried
    ``carried_n``, a fall of at least the push ``push_n`` a release needs: a support (or a
    person) has taken the weight. A load too light to fall that far never counts."""
    return along_n <= ratio * carried_n and (1.0 - ratio) * carried_n >= push_n


def _without_support_reaction(net: Vector, load_n: float, gravity: Vector) -> float:
    """``load_n`` (= |net|), less the part of ``net`` pointing against gravity."""
    gx, gy, gz = gravity
    g = math.hypot(gx, gy, gz)
    along = (net[0] * gx + net[1] * gy + net[2] * gz) / g
    if along >= 0.0:
        return load_n
    return math.hypot(net[0] - along * gx / g, net[1] - along * gy / g,
                      net[2] - along * gz / g)


def band_error(normal_n: float, f_min_n: float, f_max_n: float) -> float:
    """How far a normal force lies outside the band, N: positive below ``f_min`` (squeeze
    more), negative above ``f_max`` (squeeze less), 0 inside it (the deadband)."""
    if normal_n < f_min_n:
        return f_min_n - normal_n
    if normal_n > f_max_n:
        return f_max_n - normal_n
    return 0.0


def _angle(a: Vector, b: Vector) -> float:
    """Angle between two vectors, rad; NaN if either is zero."""
    cross = math.hypot(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                       a[0] * b[1] - a[1] * b[0])
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    if cross == 0.0 and dot == 0.0:
        return math.nan
    return math.atan2(cross, dot)


# Enum member lookups cost about 0.15 us each on Python 3.11; the hot path uses aliases.
_OPEN, _GRASP, _RELEASE = Mode.OPEN, Mode.GRASP, Mode.RELEASE
_ASK_GRASP = Request.GRASP


def step(state: ControllerState, obs: Observation,
         params: ControllerParams) -> tuple[ControllerState, Command]:
    """Advance the controller by one sensor frame; see the module docstring for the law."""
    grasp_type = state.grasp_type
    if obs.request is _ASK_GRASP and obs.grasp_type is not None:
        grasp_type = obs.grasp_type
    active = ACTIVE_FINGERS[grasp_type]
    normal, tangential = obs.normal_n.tolist(), obs.tangential_n.tolist()
    readings = [normal[i] for i in active]
    for i in active:
        readings += tangential[i]
    reason = _reading_fault(obs.dt_s, readings, params)
    if reason is None:
        net = _net_force_world(normal, tangential, obs.pad_rotations.tolist(),
                               obs.hand_orientation.tolist(), active,
                               params.force_model == "net_load")
        # With finite readings, a non-finite pose entry makes the net force non-finite.
        if not math.isfinite(net[0] + net[1] + net[2]):
            reason = Hold.BAD_POSE
    if reason is not None:
        return state, _held(state, params, reason)

    state = _after_request(state, obs, params, grasp_type)
    n = len(active)
    normals = readings[:n]
    fn = sum(normals) / n
    load_n = math.hypot(*net)
    mode, count, carried = state.mode, state.support_count, state.carried_count
    armed = carried >= params.carry_frames  # carried before this frame
    if params.force_model == "net_load":
        ft = (load_n if armed else
              _without_support_reaction(net, load_n, params.gravity_world)) / n
    else:
        tx, ty, tz = map(sum, zip(*[tangential[i] for i in active], strict=True))
        ft = math.hypot(tx / n, ty / n, tz / n)
    fn_hat = params.alpha_normal * fn + (1.0 - params.alpha_normal) * state.normal_hat_n
    ft_hat = params.alpha_tangential * ft + (1.0 - params.alpha_tangential) * state.tangential_hat_n
    f_min, f_max = params.band(ft_hat)

    angle = _angle(net, params.gravity_world)
    load_hat, ref, steady = state.load_hat_n, state.carried_ref_n, state.steady_count
    relative = params.light_load_n is not None or params.support_floor_n is not None
    if relative:
        a = params.load_alpha
        load_hat = (a * net[0] + (1.0 - a) * load_hat[0], a * net[1] + (1.0 - a) * load_hat[1],
                    a * net[2] + (1.0 - a) * load_hat[2])
    support_n = params.support_min_n
    if params.support_floor_n is not None:
        support_n = min(support_n, max(params.support_floor_n, params.support_ratio * ref))
    strong = load_n >= support_n
    if mode is _GRASP:
        carry_angle = params.carry_limit_rad
        light_carried = False
        along_hat = 0.0  # the filtered load's part along gravity
        if relative:
            # The filtered load, along gravity: what the hand carries, however light.
            carried_n = math.hypot(*load_hat)
            hat_angle = _angle(load_hat, params.gravity_world) if carried_n > 0.0 else math.pi
            along_hat = carried_n * math.cos(hat_angle)
            if carried_n > 0.0 and hat_angle < carry_angle:
                ref = max(ref, carried_n)
                light_carried = (params.light_load_n is not None
                                 and carried_n >= params.light_load_n
                                 and min(normals) >= params.contact_n)
        relief = params.relief_ratio
        if relief is not None and armed and steady < params.carry_frames:
            # A carry is steady while the low-passed load along gravity is near the most
            # carried and the raw one near it, within the relief's share of the most carried:
            # not a grasp chattering on the table. Steady for carry_frames frames, the grasp
            # has carried the object, and stays counted so until the next grasp.
            near = (along_hat >= (1.0 - relief) * ref
                    and abs(load_n * math.cos(angle) - along_hat) <= relief * ref)
            steady = steady + 1 if near else 0
        if not armed:
            count = 0
            carrying = (load_n >= params.carry_min_n and angle < carry_angle) or light_carried
            carried = carried + 1 if carrying else 0
            armed = carried >= params.carry_frames
        elif strong and angle > params.support_angle_rad:
            count += 1
        elif params.support_floor_n is not None and max(normals) < params.contact_n:
            count += 1  # no finger touches: pushed out by the support, taken, or fallen
        elif relief is not None and steady >= params.carry_frames \
                and _relieved(along_hat, ref, support_n, relief):
            count += 1  # carried once, and something else now carries what the hand carried
        else:
            count = 0
        if count >= params.support_debounce:
            mode, count, carried = _RELEASE, 0, 0

    if params.extended:
        return _extended(state, obs, params, normals, fn_hat, ft_hat, net, angle,
                         mode, count, carried, armed, load_hat, ref, steady)

    change = 0.0
    if mode is _GRASP:
        change = -params.k_grasp_m_per_n * band_error(fn_hat, f_min, f_max)
    elif mode is _RELEASE:
        change = params.k_release_m_per_n * max(fn_hat, 0.0)
    size = state.grasp_size_m + min(max(change, -params.max_step_m), params.max_step_m)
    low, high = params.size_range_m
    size = min(max(size, low), high)
    if mode is _RELEASE and size >= high:
        mode = _OPEN

    new = ControllerState(mode, state.grasp_type, size, fn_hat, ft_hat, count, carried)
    return new, Command(size, state.grasp_type, mode, None, fn_hat, ft_hat, f_min, f_max,
                        net, angle, count, armed and mode is _GRASP)


def _extended(state: ControllerState, obs: Observation, params: ControllerParams,
              normals: list[float], fn_hat: float, ft_hat: float, net: Vector, angle: float,
              mode: Mode, count: int, carried: int, armed: bool,
              load_hat: Vector, carried_ref: float,
              steady: int) -> tuple[ControllerState, Command]:
    """The law with the extensions of :class:`ControllerParams` on (docs/CONTROL_LAW.md).

    ``normals`` are the active fingers' raw normal forces; the rest is what :func:`step`
    computed (mode, support and carry counts already updated for this frame).
    """
    lowest, highest = min(normals), max(normals)
    touching_all = lowest >= params.contact_n
    boost, ref, ready = state.gain_boost, state.slip_ref_n, state.ready_count
    dt = obs.dt_s
    if mode is _GRASP and params.slip_gain_max is not None:
        carrying = math.hypot(*net) >= params.carry_min_n and angle < params.carry_limit_rad
        if carrying and touching_all and fn_hat < ref * (1.0 - params.slip_drop_ratio):
            # Incipient slip: the squeeze fell while the grasp did not open. Raise the margin,
            # and to at least slip_safety over the friction the pads showed as it began.
            shown = ft_hat / fn_hat if fn_hat > 0.0 else math.inf
            needed = params.slip_safety / shown / params.gain if shown > 0.0 else 1.0
            boost = min(max(boost * (1.0 + params.slip_gain_step), needed),
                        max(params.slip_gain_max / params.gain, 1.0))
            ref = fn_hat
        else:
            ref = max(ref, fn_hat)
    floor_load = ft_hat
    if params.load_rate_s > 0.0 and armed and dt > 0.0 and ft_hat > state.tangential_hat_n:
        # Only once carried: closing on an object on the table, the load's rises are the
        # fingers' own pushes, and answering them early makes the grasp limit-cycle.
        floor_load += params.load_rate_s * (ft_hat - state.tangential_hat_n) / dt
    cap = params.max_normal_n
    if params.hand_max_normal_n is not None:
        cap = params.hand_max_normal_n if cap is None else min(cap, params.hand_max_normal_n)
    offset = params.force_offset_n if cap is None \
        else min(params.force_offset_n, params.offset_cap_ratio * cap)
    asked = params.gain * boost * floor_load
    f_min = asked + offset
    f_max = f_min + params.band_n + params.band_ratio * asked
    if cap is not None:
        # The band is on the mean, the cap on the hardest-pressing finger: on the mean, the
        # cap is where that finger reaches it at the fingers' present shares of the squeeze.
        fn = sum(normals) / len(normals)
        mean_cap = cap * fn / highest if 0.0 < fn < highest else cap
        if f_max > mean_cap:
            # Capped: hold just under it (the band's usual width would let the squeeze
            # settle far below what the load asks for).
            f_max = mean_cap
            f_min = min(f_min, f_max - params.band_n)

    change = 0.0
    closing_limit = params.max_step_m
    if mode is _GRASP:
        error = band_error(fn_hat, f_min, f_max)
        if params.close_until_all_touch and not touching_all and highest < params.touch_max_n:
            error = max(error, params.contact_n - lowest)
        if cap is not None and highest >= cap:
            error = min(error, cap - highest)  # no closing at the limit; open past it
        if params.hold_on_outside_push and (count > 0 or lowest < -params.contact_n):
            # A support pushing (counted towards a release), or a pad pushed from outside
            # (the finger's back on the table): neither is the object's load to squeeze for.
            error = min(error, 0.0)
        rate = params.max_force_rate_n_per_s
        if error > 0.0 and rate is not None and dt > 0.0 \
                and (fn_hat - state.normal_hat_n) / dt > rate:
            error = 0.0  # the force is rising fast already: let it settle first
        if error > 0.0:
            step_limit = params.approach_step_m if highest < params.contact_n \
                else params.contact_step_m
            closing_limit = params.max_step_m if step_limit is None else step_limit
            if cap is not None and highest >= params.contact_n:
                # In proportion to the hardest-pressing finger's headroom under the cap: the
                # squeeze keeps rising for a few frames after the fingers stop, and a stiff
                # object otherwise limit-cycles between the cap and the band.
                closing_limit *= min((cap - highest) / cap, 1.0)
        change = -params.k_grasp_m_per_n * error
        if change > 0.0:
            ref = fn_hat  # the grasp opens: a fall of the squeeze is no slip
        in_band = error == 0.0 and touching_all
        ready = ready + 1 if in_band else 0
    elif mode is _RELEASE:
        change = params.k_release_m_per_n * max(fn_hat, 0.0)
        if params.release_min_step_m is not None:
            # Once the squeeze is gone nothing opens the hand in proportion to it, and a light
            # object would stay among the fingers as the arm backs away.
            change = max(change, params.release_min_step_m)
        ready = 0
    size = state.grasp_size_m + min(max(change, -closing_limit), params.max_step_m)
    low, high = params.size_range_m
    size = min(max(size, low), high)
    if mode is _RELEASE and size >= high:
        mode = _OPEN

    new = ControllerState(mode, state.grasp_type, size, fn_hat, ft_hat, count, carried,
                          boost, ref, ready, load_hat, carried_ref, steady)
    return new, Command(size, state.grasp_type, mode, None, fn_hat, ft_hat, f_min, f_max,
                        net, angle, count, armed and mode is _GRASP)
