"""Where the arm puts the open hand so that a decoded grasp closes on a catalog object.

Grasp placement for the virtual experiments: the pads around the object's upper part.

The grasp axis (thumb to fingers) runs along world x. The tripods grasp from the side
(``SIDE_GRASP``: palm facing +y, finger row upright, index on top): the
fingers then close in a horizontal plane, so pads that keep closing on a standing object
slide across its side instead of pushing it down into the table (the table's reaction
would read as load on the pads, and the controller would squeeze harder after it), and
the object's weight runs along the row, where the tripod's thumb sits between index and
middle. An object deep enough along the palm's normal to meet the ring or little finger
from the side (the 9.5 cm deep bottle; their contacts are unsensed, so the grasp would
limit-cycle on them), or too short for the upright row's lower fingers to clear the table
(the apple, the tennis ball, the paper cup), is grasped from above (``TOP_GRASP``: palm
facing down), as is every pinch.

The hand is placed so that, at the decoder's posture for the object's width, the pads'
centroid (the thumb counted as often as the fingers it opposes) sits on the object's axis,
``below_top_m`` under its top (the thumb-index line through the axis, so the weight does
not twist the object about the grasp axis). In a tripod the hand is then moved along
the grasp axis until the open thumb's nearest link is ``THUMB_GAP_M`` off the object's
side: the thumb hardly moves as the grasp closes, and a thumb placed on the side scrapes
it on the approach. The open hand approaches from ``APPROACH_M`` back along the palm's
normal. A rotation whose open hand would reach into the object is not used.

A sphere is grasped at or under its equator: pads above it press it down and out of the
grasp (friction holds that only while the contact's angle above the equator has a tangent
under the friction coefficient), and pads under it carry part of its weight with the
squeeze. The pads' centroid goes ``SPHERE_BELOW_EQUATOR_M`` under the equator where the
closing fingers still meet the sphere with their pads first, else at the equator (a big
sphere meets the tripod's medial phalanges first lower down: they carry no sensor). On the
table a pad that touches a sphere alone rolls it away, so every active pad meets it at
about one grasp size: a tripod's thumb is set ``SPHERE_THUMB_GAP_M`` off it at the width's
posture, where the thumb has stopped moving (the fingers roll the sphere onto it), rather
than at the open one; a pinch's thumb and index are moved along the grasp axis until they
reach it at the same size. The hand opens ``SPHERE_PREGRASP_MARGIN_M`` beyond the diameter,
so that the thumb passes the sphere's widest part on the way down.

A thin cylinder (radius up to ``THIN_RADIUS_M``: a marker, a pen) is held between the thumb
and index alone: at the sizes that fit it the lateral tripod's middle curls in behind the
pair, short of it. The pair is centred on its axis and moved along the grasp axis until
both reach it at the same size (a tall thin object that one pad touches first tips over).
Their pads meet it with their rims, on opposite sides, so that the contact normals are
opposed; laid flat against it they would form a V (their normals are 50-65 degrees from
opposed) that squeezes the cylinder out unless the friction coefficient exceeds the
tangent of half that angle, about 0.6. A pair is then moved across the grasp axis until
the two places where the fingers first touch lie on opposite sides of the object's axis
(their contact normals, found as the directions in which moving the hand clears each
finger fastest, opposed): two pads on a round object push along one line through its
axis, and any angle between their normals squeezes it sideways, out of the grasp, once
the tangent of half that angle nears the friction coefficient.

The lateral tripod's thumb closes on the side of the index: its thumb-index line runs
35-50 degrees off the fingers' direction over the sizes it grasps. A lateral tripod held
as a pair from above (palm facing down) is therefore turned about the palm's normal until
that line runs along the grasp axis (the pair is moved along that axis). Its middle curls
deeper than the index, in towards the thumb and the palm: on an object that reaches
further across the grasp axis than the middle's offset from the thumb-index line (about
30 mm), the middle lands inside it at the widths where the index reaches it, and the open
middle is already in it with either rotation (the 35 mm wide, 90 mm long box). Where
neither rotation clears the object, the lateral tripod is held as a pair from above,
turned so: the middle then sits over the pair, by the object's top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handsim.physics import PhysicsWorld
from handsim.rotations import FloatArray, matrix_from_quat, quat_from_matrix, rotate_about_world
from rh8d.description import FINGERS, PAD_DIAMETER, PAD_THICKNESS
from synergy import PostureDecoder

#: World-from-base rotation of a top grasp: fingers along world +x, palm facing down.
TOP_GRASP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: World-from-base rotation of a side grasp: fingers along world +x, palm facing +y, the
#: finger row upright with the index on top (the top grasp turned 90 degrees about x).
SIDE_GRASP = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])

#: Depth of the pads' centroid under the object's top, m.
BELOW_TOP_M = 0.02
#: Least height of the pads' centroid over the table, m.
MIN_HEIGHT_M = 0.02
#: The pads' opening at the start of a grasp, beyond the object's width, m.
PREGRASP_MARGIN_M = 0.03
#: The open tripod thumb's clearance off the object's side, m (the fingers bring the object
#: onto it).
THUMB_GAP_M = 0.001
#: Distance of the approach from the grasp pose, back along the palm's normal, m.
APPROACH_M = 0.08
#: Least clearance of the ring and little fingers off the object in a side grasp, m.
RING_CLEARANCE_M = 0.002
#: Least clearance of every finger off the table in a side grasp, open or closed, m.
TABLE_CLEARANCE_M = 0.005
#: Depth of the pads' centroid under a sphere's equator where the pads meet it first, m
#: (the thumb's contact then lies well under the equator and the fingers' near it: their
#: squeeze carries part of the weight).
SPHERE_BELOW_EQUATOR_M = 0.004
#: How far a finger's pad may be from a sphere when the finger first reaches it, m.
PAD_TOUCH_M = 0.0003
#: A sphere's open hand: the pads' opening beyond its diameter, m.
SPHERE_PREGRASP_MARGIN_M = 0.05
#: A tripod thumb's clearance off a sphere at the width's posture, m (the fingers roll the
#: sphere onto it).
SPHERE_THUMB_GAP_M = 0.002
#: The largest radius of a thin cylinder (held between thumb and index alone), m.
THIN_RADIUS_M = 0.015
#: Least clearance of every finger of the open hand off the object, m.
OPEN_CLEARANCE_M = 0.0
#: Most times a pair is moved across the grasp axis to oppose its contact normals.
OPPOSE_ITERATIONS = 8
#: Largest sideways component of the sum of a pair's contact normals (unit vectors) that
#: counts as opposed (about 1 degree each).
OPPOSED_TOLERANCE = 0.02
#: Step of the finite differences that find a contact normal, m.
NORMAL_STEP_M = 1e-4
#: World-from-base rotations to try per grasp type, in order of preference.
GRASP_ROTATIONS: dict[str, tuple[FloatArray, ...]] = {
    "tripod": (SIDE_GRASP, TOP_GRASP),
    "lateral_tripod": (SIDE_GRASP, TOP_GRASP),
    "pinch": (TOP_GRASP,),
}
#: The fingers that close on a sphere, whose pads must meet it first.
_CLOSING = {"tripod": ("index", "middle"), "lateral_tripod": ("index", "middle"),
            "pinch": ("thumb", "index")}
#: Pads whose centroid is put on the object's axis (0 thumb, 1 index, 2 middle).
_CENTRED_PADS = {"tripod": (0, 0, 1, 2), "lateral_tripod": (0, 0, 1, 2), "pinch": (0, 1)}


@dataclass(frozen=True)
class GraspPlacement:
    """Flange pose for the grasp, the grasp size to start from (m), and the approach."""

    flange_pos: FloatArray
    flange_quat: FloatArray
    pregrasp_size_m: float
    approach_pos: FloatArray


def half_extents(world: PhysicsWorld) -> FloatArray:
    """Half the object's extents along world x and y as it stands now, m."""
    spec = world.spec
    if spec.shape != "box":
        return np.full(2, spec.size[0])
    rot = np.abs(world.object_pose().rotation[:2, :2])
    return np.asarray(rot @ np.array(spec.size[:2]), dtype=np.float64)


def posture(decoder: PostureDecoder, grasp_type: str, size_m: float) -> FloatArray:
    """The decoder's eight actuator targets (wrist rotation 0) at a grasp size."""
    targets = decoder.decode(grasp_type, size_m).targets
    return np.array([0.0, *(targets[name] for name in decoder.joint_names)])


def place(world: PhysicsWorld, decoder: PostureDecoder, grasp_type: str,
          below_top_m: float = BELOW_TOP_M) -> GraspPlacement:
    """The grasp of ``world``'s object where it stands, ``below_top_m`` under its top (a
    sphere's: at least down to its equator): the first of the grasp type's rotations whose
    open hand clears the object, that keeps ring and little clear of it and every finger
    clear of the table; where none does, a lateral tripod held between thumb and index
    from above if that clears, else the last rotation."""
    if grasp_type not in GRASP_ROTATIONS:
        raise ValueError(f"unknown grasp type {grasp_type!r}; expected one of "
                         f"{sorted(GRASP_ROTATIONS)}")
    rotations = GRASP_ROTATIONS[grasp_type]
    for rotation in rotations:
        placement, open_hand, contact = _place(world, decoder, grasp_type, below_top_m,
                                               rotation)
        if _clear(world, placement, open_hand, contact):
            return placement
    if grasp_type == "lateral_tripod":  # the middle curls into the object: a pair
        placement, open_hand, contact = _place_at(world, decoder, grasp_type, below_top_m,
                                                  TOP_GRASP, pair=True)
        if _clear(world, placement, open_hand, contact):
            return placement
    return _place(world, decoder, grasp_type, below_top_m, rotations[-1])[0]


def turned_to_grasp_axis(world: PhysicsWorld, decoder: PostureDecoder, grasp_type: str,
                         rotation: FloatArray) -> FloatArray:
    """``rotation`` turned about the palm's normal so that the thumb-index line at the
    posture for the object's width, seen along the normal, runs along world +x (the grasp
    axis, from thumb to index)."""
    size = 2 * float(half_extents(world)[0]) + 0.004
    pads, _ = world.pad_frames_at(posture(decoder, grasp_type, size))
    normal = rotation[:, 1]
    line = rotation @ (pads[1] - pads[0])
    line = line - (line @ normal) * normal
    axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    angle = float(np.arctan2(np.cross(line, axis) @ normal, line @ axis))
    return matrix_from_quat(rotate_about_world(quat_from_matrix(rotation), normal, angle))


def _clear(world: PhysicsWorld, placement: GraspPlacement, open_hand: FloatArray,
           contact: FloatArray) -> bool:
    """Whether the open hand clears the object, ring and little stay off it at contact,
    and every finger off the table both open and at contact (an upright finger row reaches
    low beside a short object; a finger pressed on the table trips its servo's overload
    cut-off)."""
    pose = (placement.flange_pos, placement.flange_quat)
    if min(world.finger_clearance(open_hand, *pose, finger)
           for finger in FINGERS) < OPEN_CLEARANCE_M:
        return False
    if min(world.finger_clearance(contact, *pose, finger)
           for finger in ("ring", "little")) < RING_CLEARANCE_M:
        return False
    return min(world.finger_clearance(q, *pose, finger, to="table")
               for q in (open_hand, contact) for finger in FINGERS) >= TABLE_CLEARANCE_M


def _place(world: PhysicsWorld, decoder: PostureDecoder, grasp_type: str, below_top_m: float,
           rotation: FloatArray) -> tuple[GraspPlacement, FloatArray, FloatArray]:
    """The placement with one hand rotation, and the open and the width's postures: a
    sphere's ``SPHERE_BELOW_EQUATOR_M`` under its equator if the closing fingers meet it
    with their pads there, else at its equator."""
    if world.spec.shape != "sphere":
        return _place_at(world, decoder, grasp_type, below_top_m, rotation)
    radius = world.spec.size[0]
    placed = _place_at(world, decoder, grasp_type,
                       max(below_top_m, radius + SPHERE_BELOW_EQUATOR_M), rotation)
    if below_top_m >= radius + SPHERE_BELOW_EQUATOR_M or all(
            _pad_meets_first(world, decoder, grasp_type, placed[0], finger)
            for finger in _CLOSING[grasp_type]):
        return placed
    return _place_at(world, decoder, grasp_type, max(below_top_m, radius), rotation)


def _pad_meets_first(world: PhysicsWorld, decoder: PostureDecoder, grasp_type: str,
                     placement: GraspPlacement, finger: str) -> bool:
    """Whether ``finger`` meets the sphere with its pad as the grasp closes: at the largest
    grasp size where the finger reaches the sphere (bisection to 0.1 mm), its pad disc is
    within ``PAD_TOUCH_M`` of it (a medial phalanx that meets the sphere first carries no
    sensor, and pushes it before the pads feel it)."""
    pose = (placement.flange_pos, placement.flange_quat)
    low, high = decoder.size_range[0], placement.pregrasp_size_m
    if world.finger_clearance(posture(decoder, grasp_type, high), *pose, finger) <= 0.0:
        return False
    if world.finger_clearance(posture(decoder, grasp_type, low), *pose, finger) > 0.0:
        return False  # it never reaches the sphere
    while high - low > 1e-4:
        mid = (low + high) / 2
        if world.finger_clearance(posture(decoder, grasp_type, mid), *pose, finger) > 0.0:
            high = mid
        else:
            low = mid
    f = FINGERS.index(finger)
    pads, frames = world.pad_frames_at(posture(decoder, grasp_type, low))
    rotation = matrix_from_quat(placement.flange_quat)
    offset = rotation.T @ (world.object_pose().pos - placement.flange_pos) - pads[f]
    along = float(offset @ frames[f][:, 0])  # along the pad normal, from the pad frame
    across = float(np.linalg.norm(offset - along * frames[f][:, 0]))
    out = np.hypot(along - min(max(along, 0.0), PAD_THICKNESS),
                   across - min(across, PAD_DIAMETER / 2))
    return bool(out - world.spec.size[0] <= PAD_TOUCH_M)


def _place_at(world: PhysicsWorld, decoder: PostureDecoder, grasp_type: str, below_top_m: float,
              rotation: FloatArray, pair: bool = False,
              ) -> tuple[GraspPlacement, FloatArray, FloatArray]:
    """The placement with one hand rotation at one depth, and the open and the width's
    postures; ``pair``: held between thumb and index alone, whatever the object."""
    spec = world.spec
    sphere = spec.shape == "sphere"
    thin = spec.shape == "cylinder" and spec.size[0] <= THIN_RADIUS_M
    # Only the thumb and index meet the object: their centroid goes on its axis.
    pair = pair or (grasp_type == "pinch" and (sphere or thin)) or (
        grasp_type == "lateral_tripod" and thin)
    if pair and grasp_type == "lateral_tripod" and abs(rotation[2, 1]) > 0.999:
        # From above (palm normal vertical): the turn keeps the hand over the table.
        rotation = turned_to_grasp_axis(world, decoder, grasp_type, rotation)
    if sphere:
        below_top_m = max(below_top_m, spec.size[0])
    obj = world.object_pose().pos
    top = obj[2] + world.spec.half_height
    lowest = world.support_top("table")[2] + MIN_HEIGHT_M
    centre = np.array([obj[0], obj[1], max(top - below_top_m, lowest)])
    half_x = float(half_extents(world)[0])
    contact = posture(decoder, grasp_type, 2 * half_x + 0.004)
    flange = world.flange_position_for(contact, centre, rotation,
                                       fingers=(0, 1) if pair else _CENTRED_PADS[grasp_type])
    low, high = decoder.size_range
    margin = SPHERE_PREGRASP_MARGIN_M if sphere else PREGRASP_MARGIN_M
    pregrasp = float(min(max(2 * half_x + margin, low), high))
    quat = quat_from_matrix(rotation)
    open_hand = posture(decoder, grasp_type, pregrasp)
    if pair:  # the thumb and index reach it together: both just touch at one size
        size = _reach_together(world, decoder, grasp_type, flange, quat, 2 * half_x + 0.004, 4)
        for _ in range(OPPOSE_ITERATIONS):  # ... on opposite sides of its axis
            at = posture(decoder, grasp_type, size)
            across = sum(_touch_normal(world, at, flange, quat, finger)[1]
                         for finger in ("thumb", "index"))
            if abs(across) < OPPOSED_TOLERANCE:
                break
            flange[1] -= half_x * across / 2  # the touches' midpoint off the axis
            size = _reach_together(world, decoder, grasp_type, flange, quat, size, 2)
    elif grasp_type != "pinch":  # the pinch is already clear of it
        at, gap = (contact, SPHERE_THUMB_GAP_M) if sphere else (open_hand, THUMB_GAP_M)
        for _ in range(3):
            flange[0] += world.finger_clearance(at, flange, quat, "thumb") - gap
    approach: FloatArray = flange + APPROACH_M * rotation[:, 1]  # base +y: away from the palm
    return GraspPlacement(flange, quat, pregrasp, approach), open_hand, contact


def _reach_together(world: PhysicsWorld, decoder: PostureDecoder, grasp_type: str,
                    flange: FloatArray, quat: FloatArray, size: float, steps: int) -> float:
    """Move ``flange`` (in place) along world x until thumb and index reach the object at
    one grasp size, ``steps`` Newton steps from ``size``; that size, m."""
    low, high = decoder.size_range
    for _ in range(steps):
        thumb, index = (world.finger_clearance(posture(decoder, grasp_type, size), flange,
                                               quat, finger)
                        for finger in ("thumb", "index"))
        flange[0] += (thumb - index) / 2
        size = min(max(size - (thumb + index), low), high)  # closing shortens both
    return size


def _touch_normal(world: PhysicsWorld, q8: FloatArray, flange: FloatArray, quat: FloatArray,
                  finger: str) -> FloatArray:
    """The horizontal direction in which moving the hand takes ``finger`` off the object
    fastest (where it touches: the contact normal, object to finger), unit (central
    differences of the clearance)."""
    grad = np.zeros(3)
    for k in (0, 1):
        shift = np.zeros(3)
        shift[k] = NORMAL_STEP_M
        grad[k] = (world.finger_clearance(q8, flange + shift, quat, finger)
                   - world.finger_clearance(q8, flange - shift, quat, finger)) / (2 * NORMAL_STEP_M)
    out: FloatArray = grad / (float(np.linalg.norm(grad)) or 1.0)
    return out
