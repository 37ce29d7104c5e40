"""The RH8D's model files (MJCF and URDF) and its MuJoCo scene, written from rh8d.description.

The one writer of both: :func:`hand_mjcf` (shipped as ``models/rh8d_<side>.xml``),
:func:`hand_urdf` (the same links, masses, inertias, shapes and joints as
``models/rh8d_<side>.urdf``, for tools that load URDF) and :func:`scene_mjcf` (table, box,
one object and the arm flange around the shipped hand).

A model is a data file, as in MuJoCo Menagerie: ``python -m handsim.model --write``
regenerates the shipped files from :mod:`rh8d.description`, ``--check`` fails when they
differ, and a test does the same; ``rh8d export-model`` writes any one of them. Both
writers are plain text and numpy: writing a model needs no MuJoCo. Model choices, here
because no datasheet gives them:

* **Coupling.** Each flexion actuator drives its finger's proximal joint; the medial and
  distal joints follow through stiff equality constraints in the proportional map of
  ``FINGER_COUPLING`` / ``THUMB_COUPLING``; the little finger follows the ring finger.
* **Strength.** Each finger is an MX-28-class servo (stall torque
  ``SERVO_STALL_TORQUE_NM`` = 2.5 N m at ``STALL_CURRENT_MA`` = 1.4 A, 12 V) reeling a
  tendon; the spool ratio and tendon friction are lumped into ``FLEXION_TRANSMISSION``
  = 0.8, so the flexion coordinate sees at most 2.0 N m: 16-20 N at the pad of a
  half-closed finger at full stall current, inside the 10-15 N the real RH8D gives at the
  firmware's default current limit. A position actuator saturates at its force range (the
  current limit) after ``STALL_ERROR_RAD`` of position error, so the grip force follows
  from how far the target overshoots the contact.
* **Contacts.** Elliptic cones, impedance ratio 10, Newton solver, 10 noslip iterations,
  implicitfast, 2 ms steps, condim 4, solref 0.005 1, solimp 0.95 0.99 0.001, object
  friction priority and joint armature on the light finger links.
* **Shapes.** Phalanges are capsules of the description's 8 mm radius; the palm is a box
  spanning the finger roots, the forearm a capsule (the description gives neither).
* **Masses and inertias.** Each link's mass is the description's ``LINK_MASS`` (the public
  URDF's), the base's the flange adapter's; its inertia is that of its one massive shape
  filled uniformly with that mass (:func:`solid_inertia`), which is what MuJoCo computes
  from the MJCF's geoms, so the URDF states the same numbers.
* **Pads.** An 11 mm x 2 mm disc on each pad frame, its outer face 2 mm out along the
  pad normal (+x), so it protrudes 1 mm beyond the distal capsule; a site marks the pad
  frame.
* **Arm.** In the scene the hand's base body has a free joint (``arm``) welded to a mocap
  body (``flange``); the hand's own links are gravity compensated, objects are not.
* **URDF.** Each actuated joint carries its actuator's name (``index_flexion`` is the index
  proximal joint), each coupled phalanx is a ``<mimic>`` of it; URDF has no capsule, so a
  capsule is a cylinder with a sphere on each end.

Frames: world z is up, the table top is at ``TABLE_TOP_Z``; quaternions are (w, x, y, z).
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handsim.objects import ObjectSpec
from rh8d import description as desc
from rh8d.calibration import TICK_MAX
from rh8d.emulator.plant import NO_LOAD_SPEED_TICKS_S

FloatArray = NDArray[np.float64]
#: Any numeric vector the writers take: a sequence or an array.
Vec = Sequence[float] | NDArray[np.float64]

#: Where the shipped hand models live: ``rh8d_right.xml`` and ``rh8d_left.xml``.
MODELS_DIR = Path(__file__).resolve().parent / "models"
#: The sides a model is shipped for.
SIDES: tuple[desc.Side, ...] = ("right", "left")
#: The command that regenerates them.
WRITE_COMMAND = "python -m handsim.model --write"

TIMESTEP_S = 0.002
TABLE_TOP_Z = 0.0
TABLE_HALF_SIZE = (0.6, 0.6, 0.025)
#: The box of experiment 2 (centre and half-extents, metres), standing on the table.
BOX_CENTER = (0.0, 0.30, 0.05)
BOX_HALF_SIZE = (0.08, 0.08, 0.05)
#: The geoms an object can be set down on, with their centres and half-extents.
SUPPORT_BOXES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "table": ((0.0, 0.0, TABLE_TOP_Z - TABLE_HALF_SIZE[2]), TABLE_HALF_SIZE),
    "box": (BOX_CENTER, BOX_HALF_SIZE),
}
SUPPORTS = tuple(SUPPORT_BOXES)
#: Where the object stands when no position is given.
DEFAULT_OBJECT_XY = (0.0, 0.0)
#: The flange pose the hand starts at: 30 cm above the table, clear of the object.
DEFAULT_FLANGE_POS = (0.0, -0.25, 0.35)
DEFAULT_FLANGE_QUAT = (1.0, 0.0, 0.0, 0.0)

SERVO_STALL_TORQUE_NM = 2.5
STALL_CURRENT_MA = 1400.0
FLEXION_TRANSMISSION = 0.8
#: Position error at which a servo reaches its current limit (like an MX P gain of ~32).
STALL_ERROR_RAD = 0.15
#: Servo damping as a fraction of critical damping of the coupled finger.
DAMPING_RATIO = 0.7
FINGER_ARMATURE = 5e-4
WRIST_ARMATURE = 5e-3
HAND_GEOM_FRICTION = 1.0
TORSIONAL_FRICTION_M = 0.005
JOINT_DAMPING = 0.002  # N m s/rad, bearing friction; the servos' damping is in the actuators
#: Forearm collision capsule (radius, from and to along the base z axis), metres; the
#: description gives no shape for it.
FOREARM_CAPSULE = (0.035, 0.03, 0.14)
#: The flange adapter under the forearm (mass kg, radius m, half-thickness m): an assumption.
FLANGE_ADAPTER = (0.05, 0.03, 0.01)
#: The URDF's visual colours (red, green, blue, alpha): the shell, and the pads.
SHELL_RGBA = (0.75, 0.75, 0.75, 1.0)
PAD_RGBA = (0.2, 0.4, 0.8, 1.0)
#: The sphere that carries the wrist axis's mass (no collision shape), metres.
WRIST_SPHERE_RADIUS = 0.015

_SOLREF = "0.005 1"
_SOLIMP = "0.95 0.99 0.001"
_EQ_SOLREF = "0.004 1"


def _actuated_joint(actuator: str) -> str:
    """The joint an actuator drives: itself, or the first finger's proximal joint it flexes."""
    fingers = [f for f, a in desc.FLEXION_ACTUATOR.items() if a == actuator]
    return f"{fingers[0]}_proximal" if fingers else actuator


#: The joint each actuator drives, in bus order (desc.ACTUATORS).
ACTUATED_JOINTS: tuple[str, ...] = tuple(_actuated_joint(a) for a in desc.ACTUATORS)


def stall_torque(actuator: str) -> float:
    """The largest torque (N m) an actuator gives at its coordinate: the current limit."""
    if actuator.endswith("_flexion") and not actuator.startswith("wrist"):
        return SERVO_STALL_TORQUE_NM * FLEXION_TRANSMISSION
    return SERVO_STALL_TORQUE_NM


def _coordinate_inertia(actuator: str) -> float:
    """Armature the actuator's coordinate carries, through the coupling (sets the damping)."""
    if actuator.startswith("wrist"):
        return WRIST_ARMATURE
    if actuator == "thumb_adduction":
        return FINGER_ARMATURE
    coupling = desc.THUMB_COUPLING if actuator == "thumb_flexion" else desc.FINGER_COUPLING
    fingers = 2 if actuator == "ring_little_flexion" else 1
    return FINGER_ARMATURE * fingers * sum(c * c for c in coupling)


def _mul_quat(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """The Hamilton product ``a b`` of two (w, x, y, z) quaternions, its terms in the order
    of MuJoCo's ``mju_mulQuat``, so the same bits without importing MuJoCo."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def quat_from_rpy(rpy: Sequence[float]) -> tuple[float, float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a (w, x, y, z) quaternion: the same
    numbers as :func:`handsim.rotations.quat_from_rpy`, in plain Python."""
    roll, pitch, yaw = (0.5 * float(a) for a in rpy)
    qx = (math.cos(roll), math.sin(roll), 0.0, 0.0)
    qy = (math.cos(pitch), 0.0, math.sin(pitch), 0.0)
    qz = (math.cos(yaw), 0.0, 0.0, math.sin(yaw))
    return _mul_quat(_mul_quat(qz, qy), qx)


def _vec(values: Vec) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


def _link_mass(link: str) -> float:
    """The description's placeholder mass of one link of the joint tree."""
    m = desc.LINK_MASS
    if link.endswith("_pad"):
        return m["pad"]
    if link.endswith("_tip"):
        return m["distal"]
    if link.startswith("thumb_"):
        key = {"thumb_base": "thumb_base", "thumb_proximal_link": "thumb_proximal",
               "thumb_middle_link": "thumb_medial"}[link]
        return m[key]
    if link.endswith("_proximal_link"):
        return m["finger_proximal"]
    if link.endswith("_middle_link"):
        return m["finger_medial"]
    return m[link]


def _palm_box(tree: Sequence[desc.JointSpec]) -> tuple[Vec, Vec]:
    """A palm box spanning the finger and thumb bases, its face flush with the finger roots:
    its centre and half-extents."""
    roots = np.array([j.xyz for j in tree if j.parent == "palm"])
    r = desc.PHALANX_RADIUS
    lo = np.array([roots[:, 0].max(), 0.0, roots[:, 2].min() - r / 2])
    hi = np.array([lo[0] + 0.025, roots[:, 1].max() - r, roots[:, 2].max() + r / 2])
    return tuple((lo + hi) / 2), tuple((hi - lo) / 2)


class _HandBuilder:
    """Writes the hand's bodies, equality constraints and actuators as MJCF text."""

    def __init__(self, side: desc.Side) -> None:
        self.tree = desc.joint_tree(side)
        self.by_parent: dict[str, list[desc.JointSpec]] = {}
        for joint in self.tree:
            self.by_parent.setdefault(joint.parent, []).append(joint)

    def body(self, link: str, indent: str) -> str:
        lines = [self.geoms(link, indent)]
        for joint in self.by_parent.get(link, []):
            pos, quat = _vec(joint.xyz), _vec(quat_from_rpy(joint.rpy))
            lines.append(f'{indent}<body name="{joint.child}" pos="{pos}" quat="{quat}" '
                         f'gravcomp="1">')
            if joint.axis is not None:
                armature = WRIST_ARMATURE if joint.name.startswith("wrist") else FINGER_ARMATURE
                lines.append(f'{indent}  <joint name="{joint.name}" axis="{_vec(joint.axis)}" '
                             f'range="{joint.lower:.10g} {joint.upper:.10g}" '
                             f'armature="{armature:g}" damping="{JOINT_DAMPING:g}"/>')
            lines.append(self.body(joint.child, indent + "  "))
            lines.append(f"{indent}</body>")
        return "\n".join(line for line in lines if line)

    def geoms(self, link: str, indent: str) -> str:
        """Collision shapes of one link (capsules of the phalanx radius; pad disc; palm box)."""
        adapter_mass, adapter_radius, adapter_half = FLANGE_ADAPTER
        mass = _link_mass(link) if link != "base" else adapter_mass
        hand = f'class="hand" mass="{mass:g}"'
        if link == "base":
            return (f'{indent}<geom {hand} type="cylinder" '
                    f'size="{adapter_radius:g} {adapter_half:g}" pos="0 0 {-adapter_half:g}"/>')
        if link == "forearm":
            radius, z0, z1 = FOREARM_CAPSULE
            return (f'{indent}<geom {hand} type="capsule" size="{radius:g}" '
                    f'fromto="0 0 {z0:g} 0 0 {z1:g}"/>')
        if link == "palm_axis":  # the wrist's mass, no shape of its own
            return (f'{indent}<geom class="ghost" mass="{mass:g}" type="sphere" '
                    f'size="{WRIST_SPHERE_RADIUS:g}"/>')
        if link == "palm":
            centre, extents = _palm_box(self.tree)
            return (f'{indent}<geom {hand} type="box" pos="{_vec(centre)}" '
                    f'size="{_vec(extents)}"/>')
        if link.endswith("_pad"):
            half = desc.PAD_THICKNESS / 2
            return (f'{indent}<geom {hand} name="{link}" type="cylinder" '
                    f'size="{desc.PAD_DIAMETER / 2:g} {half:g}" pos="{half:g} 0 0" '
                    f'quat="{_vec(quat_from_rpy((0, math.pi / 2, 0)))}"/>\n'
                    f'{indent}<site name="{link}" size="0.002"/>')
        return (f'{indent}<geom {hand} type="capsule" size="{desc.PHALANX_RADIUS:g}" '
                f'fromto="0 0 0 {_vec(self.phalanx_end(link))}"/>')

    def phalanx_end(self, link: str) -> Vec:
        """Where a phalanx's capsule ends (it starts at the link's origin): at the next joint,
        or for a distal phalanx ``DISTAL_REACH`` less the capsule's cap along -y."""
        if link.endswith("_tip"):
            return (0.0, -(desc.DISTAL_REACH - desc.PHALANX_RADIUS), 0.0)
        return next(j for j in self.by_parent[link] if j.axis is not None).xyz

    def equalities(self) -> str:
        """Medial and distal joints follow the proximal one; the little finger follows ring."""
        lines = []
        for finger in desc.FINGERS:
            coupling = desc.THUMB_COUPLING if finger == "thumb" else desc.FINGER_COUPLING
            for part, coef in zip(("medial", "distal"), coupling[1:], strict=True):
                lines.append(self._follow(f"{finger}_{part}", f"{finger}_proximal", coef))
        lines.append(self._follow("little_proximal", "ring_proximal", 1.0))
        return "\n".join(lines)

    @staticmethod
    def _follow(joint: str, leader: str, coef: float) -> str:
        return (f'    <joint joint1="{joint}" joint2="{leader}" polycoef="0 {coef:.10g} 0 0 0" '
                f'solref="{_EQ_SOLREF}" solimp="{_SOLIMP}"/>')

    def actuators(self) -> str:
        lines = []
        for name, joint in zip(desc.ACTUATORS, ACTUATED_JOINTS, strict=True):
            rng = desc.ACTUATOR_RANGES[name]
            tau = stall_torque(name)
            kp = tau / STALL_ERROR_RAD
            kv = 2.0 * DAMPING_RATIO * math.sqrt(kp * _coordinate_inertia(name))
            lines.append(f'    <position name="{name}" joint="{joint}" kp="{kp:.6g}" '
                         f'kv="{kv:.6g}" ctrlrange="{rng.lower:.10g} {rng.upper:.10g}" '
                         f'forcerange="{-tau:.6g} {tau:.6g}"/>')
        return "\n".join(lines)


def hand_mjcf(side: desc.Side = "right") -> str:
    """The hand alone as an MJCF document: its base fixed to the world, open in a viewer.

    Bodies, coupling constraints, position actuators, the contact options and the geom
    classes ``hand`` and ``ghost``; the text of ``models/rh8d_<side>.xml``.
    """
    hand = _HandBuilder(side)
    return f"""<mujoco model="rh8d_{side}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP_S}" integrator="implicitfast" cone="elliptic" impratio="10"
          noslip_iterations="10" solver="Newton" iterations="50" tolerance="1e-8"/>
  <default>
    <geom solref="{_SOLREF}" solimp="{_SOLIMP}"/>
    <default class="hand">
      <geom contype="2" conaffinity="1" condim="4" friction="{HAND_GEOM_FRICTION:g} 0.005 0.0001"/>
    </default>
    <default class="ghost"><geom contype="0" conaffinity="0"/></default>
  </default>
  <worldbody>
    <body name="base" gravcomp="1">
{hand.body("base", "      ")}
    </body>
  </worldbody>
  <equality>
{hand.equalities()}
  </equality>
  <actuator>
{hand.actuators()}
  </actuator>
</mujoco>
"""


def model_path(side: desc.Side) -> Path:
    """The shipped hand model of one side."""
    return MODELS_DIR / f"rh8d_{side}.xml"


@functools.cache
def shipped_hand(side: desc.Side) -> str:
    """The text of the shipped hand model of one side (read once)."""
    return model_path(side).read_text(encoding="utf-8")


def _object_geom(spec: ObjectSpec) -> str:
    fric = f"{spec.friction:g} {TORSIONAL_FRICTION_M:g} 0.0001"
    return (f'<geom name="{spec.name}" class="object" type="{spec.shape}" '
            f'size="{_vec(spec.size)}" mass="{spec.mass_kg:g}" friction="{fric}"/>')


def scene_mjcf(spec: ObjectSpec, side: desc.Side = "right", hand: str | None = None) -> str:
    """The world as MJCF: table, box, ``spec``'s object, the arm flange and the hand.

    ``hand`` is the hand's MJCF (default: the shipped file of ``side``); the scene adds the
    object and support classes, the static geoms and the object before the hand, a free
    joint on the hand's base welded to the flange (mocap) body, both at
    ``DEFAULT_FLANGE_POS``.
    """
    root = ET.fromstring(shipped_hand(side) if hand is None else hand)
    root.set("model", "rh8d_world")
    defaults = _child(root, "default")
    defaults.extend(ET.fromstring(text) for text in (
        '<default class="object"><geom contype="1" conaffinity="3" condim="4" priority="1"/>'
        '</default>',
        '<default class="static"><geom contype="1" conaffinity="3" condim="3" friction="0.6"/>'
        '</default>'))
    worldbody = _child(root, "worldbody")
    base = _child(worldbody, "body")
    flange = {"pos": _vec(DEFAULT_FLANGE_POS), "quat": _vec(DEFAULT_FLANGE_QUAT)}
    base.attrib.update(flange)
    base.insert(0, ET.Element("freejoint", name="arm"))
    z = TABLE_TOP_Z + spec.half_height
    statics = [f'<geom name="{name}" class="static" type="box" pos="{_vec(centre)}" '
               f'size="{_vec(half)}"/>' for name, (centre, half) in SUPPORT_BOXES.items()]
    scene = [*statics,
             f'<body name="object" pos="{_vec((*DEFAULT_OBJECT_XY, z))}">'
             f'<freejoint name="object"/>{_object_geom(spec)}</body>',
             f'<body name="flange" mocap="true" pos="{flange["pos"]}" quat="{flange["quat"]}"/>']
    for i, text in enumerate(scene):
        worldbody.insert(i, ET.fromstring(text))
    _child(root, "equality").insert(0, ET.Element(
        "weld", body1="flange", body2="base", relpose="0 0 0 1 0 0 0", solref=_EQ_SOLREF,
        solimp=_SOLIMP))
    return ET.tostring(root, encoding="unicode")


def _child(parent: ET.Element, tag: str) -> ET.Element:
    found = parent.find(tag)
    if found is None:
        raise ValueError(f"the hand's MJCF has no <{tag}> under <{parent.tag}>")
    return found


# -- the URDF: the same links, masses, shapes and joints, for tools that load URDF ----------


def _urdf_sources() -> dict[str, tuple[str, float]]:
    """Each moving joint of the tree: the actuator that drives it and its coupling ratio."""
    sources = {name: (name, 1.0) for name in desc.ACTUATORS if name in ACTUATED_JOINTS}
    for finger in desc.FINGERS:
        coupling = desc.THUMB_COUPLING if finger == "thumb" else desc.FINGER_COUPLING
        for part, ratio in zip(("proximal", "medial", "distal"), coupling, strict=True):
            sources[f"{finger}_{part}"] = (desc.FLEXION_ACTUATOR[finger], ratio)
    return sources


def urdf_joint_name(joint: str) -> str:
    """A tree joint's URDF name: its actuator's (``desc.ACTUATORS``) if it is the one the
    actuator drives, else the tree's own (a coupled phalanx, a pad frame)."""
    return dict(zip(ACTUATED_JOINTS, desc.ACTUATORS, strict=True)).get(joint, joint)


def _axial_tensor(axis: Vec, axial: float, transverse: float) -> FloatArray:
    """The inertia tensor of a solid of revolution about ``axis``: ``axial`` about the axis,
    ``transverse`` about every axis through its centre across it."""
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    along = np.outer(u, u)
    tensor: FloatArray = axial * along + transverse * (np.eye(3) - along)
    return tensor


def solid_inertia(kind: str, mass: float, dims: Vec, axis: Vec = (0.0, 0.0, 1.0),
                  ) -> FloatArray:
    """The inertia tensor (kg m^2, about the centre of mass) of a uniform solid of ``mass``.

    ``kind`` and ``dims``: ``sphere`` (radius), ``box`` (half-extents along x, y, z),
    ``cylinder`` (radius, length) and ``capsule`` (radius, length of its cylinder; a
    hemisphere on each end), both about ``axis``. The textbook formulas; a capsule is its
    cylinder plus the two hemispheres moved out by the parallel-axis theorem, the mass
    shared in proportion to their volumes.
    """
    if kind == "sphere":
        return np.eye(3) * (0.4 * mass * dims[0] ** 2)
    if kind == "box":
        x, y, z = (2.0 * float(d) for d in dims)
        return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * (mass / 12.0)
    r, h = (float(d) for d in dims)
    if kind == "cylinder":
        return _axial_tensor(axis, mass * r * r / 2.0, mass * (3.0 * r * r + h * h) / 12.0)
    if kind != "capsule":
        raise ValueError(f"no inertia formula for a {kind!r}")
    cylinder_volume, sphere_volume = math.pi * r * r * h, 4.0 / 3.0 * math.pi * r ** 3
    mc = mass * cylinder_volume / (cylinder_volume + sphere_volume)
    ms = mass - mc  # the two hemispheres: one sphere's mass
    axial = mc * r * r / 2.0 + ms * 0.4 * r * r
    transverse = (mc * (r * r / 4.0 + h * h / 12.0)
                  + ms * (0.4 * r * r + h * h / 4.0 + 3.0 * h * r / 8.0))
    return _axial_tensor(axis, axial, transverse)


def _inertials(side: desc.Side) -> dict[str, tuple[float, FloatArray, FloatArray]]:
    """Each link's mass, centre of mass and inertia tensor (about the centre, in the link
    frame): its mass (the description's, the flange adapter's) filling its one massive
    shape of the MJCF uniformly, as MuJoCo computes a body's inertia from such a geom."""
    builder = _HandBuilder(side)
    out = {}
    for link in ("base", *(j.child for j in builder.tree)):
        mass = FLANGE_ADAPTER[0] if link == "base" else _link_mass(link)
        centre, tensor = _solid(builder, link, mass)
        out[link] = (mass, np.asarray(centre, dtype=float), tensor)
    return out


def _solid(builder: _HandBuilder, link: str, mass: float) -> tuple[Vec, FloatArray]:
    """The centre and inertia tensor of a link's massive geom in the MJCF (see
    :meth:`_HandBuilder.geoms`)."""
    if link == "base":
        radius, half = FLANGE_ADAPTER[1:]
        return (0.0, 0.0, -half), solid_inertia("cylinder", mass, (radius, 2 * half))
    if link == "palm_axis":
        return (0.0, 0.0, 0.0), solid_inertia("sphere", mass, (WRIST_SPHERE_RADIUS,))
    if link == "palm":
        centre, half_extents = _palm_box(builder.tree)
        return centre, solid_inertia("box", mass, half_extents)
    if link.endswith("_pad"):
        dims = (desc.PAD_DIAMETER / 2, desc.PAD_THICKNESS)
        return ((desc.PAD_THICKNESS / 2, 0.0, 0.0),
                solid_inertia("cylinder", mass, dims, axis=(1.0, 0.0, 0.0)))
    if link == "forearm":
        radius, z0, z1 = FOREARM_CAPSULE
        a, b = np.array([0.0, 0.0, z0]), np.array([0.0, 0.0, z1])
    else:
        radius = desc.PHALANX_RADIUS
        a, b = np.zeros(3), np.asarray(builder.phalanx_end(link), dtype=float)
    return ((a + b) / 2, solid_inertia("capsule", mass, (radius, float(np.linalg.norm(b - a))),
                                       axis=b - a))


def _num(value: float, decimals: int) -> str:
    """``value`` rounded to ``decimals`` places, at most 10 significant digits, no -0."""
    return f"{round(float(value), decimals) + 0.0:.10g}"


def _nums(values: Vec, decimals: int = 12) -> str:
    """Numbers for an XML attribute, each as :func:`_num` writes it."""
    return " ".join(_num(v, decimals) for v in values)


def _rpy_along(direction: Vec) -> Vec:
    """The rpy that turns a URDF cylinder's z axis onto ``direction``."""
    dx, dy, dz = (float(v) for v in direction)
    return (math.atan2(-dy, math.hypot(dx, dz)), math.atan2(dx, dz), 0.0)


def _urdf_capsule(radius: float, start: Vec, end: Vec) -> list[tuple[Vec, Vec, str]]:
    """A capsule as URDF allows it: a cylinder between the two points and a sphere on each."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    sphere = f'<sphere radius="{radius:g}"/>'
    return [((a + b) / 2, _rpy_along(b - a),
             f'<cylinder radius="{radius:g}" length="{_num(float(np.linalg.norm(b - a)), 12)}"/>'),
            (a, (0.0, 0.0, 0.0), sphere), (b, (0.0, 0.0, 0.0), sphere)]


class _UrdfBuilder:
    """Writes the hand's links (inertial, visual and collision) and joints as URDF text."""

    def __init__(self, side: desc.Side) -> None:
        self.hand = _HandBuilder(side)
        self.inertials = _inertials(side)

    def shapes(self, link: str) -> list[tuple[Vec, Vec, str]]:
        """The link's collision shapes (origin, rpy, geometry): those of the MJCF, a capsule
        as a cylinder and two spheres; the wrist axis has none."""
        adapter_radius, adapter_half = FLANGE_ADAPTER[1:]
        if link == "base":
            return [((0.0, 0.0, -adapter_half), (0.0, 0.0, 0.0),
                     f'<cylinder radius="{adapter_radius:g}" length="{2 * adapter_half:g}"/>')]
        if link == "forearm":
            radius, z0, z1 = FOREARM_CAPSULE
            return _urdf_capsule(radius, (0.0, 0.0, z0), (0.0, 0.0, z1))
        if link == "palm_axis":
            return []
        if link == "palm":
            centre, half = _palm_box(self.hand.tree)
            return [(centre, (0.0, 0.0, 0.0), f'<box size="{_nums(2 * np.asarray(half))}"/>')]
        if link.endswith("_pad"):
            return [((desc.PAD_THICKNESS / 2, 0.0, 0.0), (0.0, math.pi / 2, 0.0),
                     f'<cylinder radius="{desc.PAD_DIAMETER / 2:g}" '
                     f'length="{desc.PAD_THICKNESS:g}"/>')]
        return _urdf_capsule(desc.PHALANX_RADIUS, (0.0, 0.0, 0.0), self.hand.phalanx_end(link))

    def link(self, name: str) -> str:
        """A link with its inertial and its shapes, each once as visual and once as collision."""
        mass, com, tensor = self.inertials[name]
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = tensor
        inertia = " ".join(f'{k}="{_num(v, 14)}"' for k, v in (
            ("ixx", ixx), ("ixy", ixy), ("ixz", ixz), ("iyy", iyy), ("iyz", iyz), ("izz", izz)))
        lines = [f'  <link name="{name}">',
                 "    <inertial>",
                 f'      <origin xyz="{_nums(com)}" rpy="0 0 0"/>',
                 f'      <mass value="{mass:.10g}"/>',
                 f"      <inertia {inertia}/>",
                 "    </inertial>"]
        material = "rh8d_pad" if name.endswith("_pad") else "rh8d_shell"
        for xyz, rpy, geometry in self.shapes(name):
            for tag in ("visual", "collision"):
                lines += [f"    <{tag}>", f'      <origin xyz="{_nums(xyz)}" rpy="{_nums(rpy)}"/>',
                          f"      <geometry>{geometry}</geometry>"]
                if tag == "visual":
                    lines.append(f'      <material name="{material}"/>')
                lines.append(f"    </{tag}>")
        return "\n".join([*lines, "  </link>"])

    def joint(self, joint: desc.JointSpec) -> str:
        """A revolute joint with its limits (a mimic one if coupled), or the fixed pad frame.

        Effort is the driving actuator's stall torque; velocity is its servo's no-load speed
        over the default tick map (4096 ticks over the actuator's range), times the ratio.
        """
        name = urdf_joint_name(joint.name)
        kind = "fixed" if joint.axis is None else "revolute"
        lines = [f'  <joint name="{name}" type="{kind}">',
                 f'    <parent link="{joint.parent}"/>', f'    <child link="{joint.child}"/>',
                 f'    <origin xyz="{_vec(joint.xyz)}" rpy="{_vec(joint.rpy)}"/>']
        if joint.axis is not None:
            actuator, ratio = _urdf_sources()[joint.name]
            rng = desc.ACTUATOR_RANGES[actuator]
            speed = NO_LOAD_SPEED_TICKS_S * (rng.upper - rng.lower) / TICK_MAX * ratio
            lines += [f'    <axis xyz="{_vec(joint.axis)}"/>',
                      f'    <limit lower="{joint.lower:.10g}" upper="{joint.upper:.10g}" '
                      f'effort="{stall_torque(actuator):.6g}" velocity="{speed:.6g}"/>']
            if name != actuator:
                lines.append(f'    <mimic joint="{actuator}" multiplier="{ratio:.10g}" '
                             'offset="0"/>')
        return "\n".join([*lines, "  </joint>"])


def hand_urdf(side: desc.Side = "right") -> str:
    """The hand as a URDF document, robot ``rh8d_<side>``: the text of
    ``models/rh8d_<side>.urdf``.

    The MJCF's links with their masses and inertias, the eight actuated joints under the
    actuators' names with their ranges, every coupled phalanx a ``<mimic>`` of its actuator's
    joint at the description's ratio, a fixed ``<finger>_pad`` frame at each pad, the MJCF's
    collision shapes (also as visuals, the shell grey and the pads, where the FTS3 sensors
    sit, blue). The ``<mujoco>`` element keeps MuJoCo from fusing the fixed pad frames into
    their phalanges; other URDF readers ignore it.
    """
    builder = _UrdfBuilder(side)
    parts = [builder.link("base")]
    for joint in builder.hand.tree:
        parts += [builder.joint(joint), builder.link(joint.child)]
    body = "\n".join(parts)
    return f"""<?xml version="1.0"?>
<robot name="rh8d_{side}">
  <mujoco><compiler fusestatic="false"/></mujoco>
  <material name="rh8d_shell"><color rgba="{_vec(SHELL_RGBA)}"/></material>
  <material name="rh8d_pad"><color rgba="{_vec(PAD_RGBA)}"/></material>
{body}
</robot>
"""


def joint_positions(q: Sequence[float] | Mapping[str, float]) -> dict[str, float]:
    """Every revolute joint of the URDF and its angle (rad) at the eight actuator positions
    ``q`` (in ``desc.ACTUATORS`` order, or by name), the coupled phalanges by their mimics.

    For a joint-state message: a viewer that does not apply ``<mimic>`` itself draws the
    fingers right only when it is given the coupled joints too.
    """
    by_name = dict(q) if isinstance(q, Mapping) else dict(zip(desc.ACTUATORS, q, strict=True))
    return {urdf_joint_name(joint): float(by_name[actuator]) * ratio
            for joint, (actuator, ratio) in _urdf_sources().items()}


def urdf_path(side: desc.Side) -> Path:
    """The shipped URDF of one side."""
    return MODELS_DIR / f"rh8d_{side}.urdf"


def main(argv: Sequence[str] | None = None) -> int:
    """``--write`` regenerates the shipped models, ``--check`` exits 1 when one differs."""
    parser = argparse.ArgumentParser(prog="python -m handsim.model", description=(
        "Write or check the shipped hand models (MJCF and URDF)."))
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", action="store_true", help="regenerate the model files")
    action.add_argument("--check", action="store_true",
                        help="exit 1 if a model file differs from the description")
    args = parser.parse_args(argv)
    stale = []
    files = [(path(side), write(side)) for side in SIDES
             for path, write in ((model_path, hand_mjcf), (urdf_path, hand_urdf))]
    for path, text in files:
        if args.write:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
        elif not path.is_file() or path.read_text(encoding="utf-8") != text:
            stale.append(str(path))
    if stale:
        print(f"out of date: {', '.join(stale)}; run {WRITE_COMMAND}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
