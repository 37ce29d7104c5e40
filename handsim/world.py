"""``World``: the MuJoCo physics world of the virtual hand (RH8D on an arm flange, table, box).

It implements :class:`handsim.physics.PhysicsWorld`.

The model is :func:`handsim.model.scene_mjcf` around the shipped hand model (its
choices are documented there). At run time:

* **Arm.** :meth:`World.set_flange_pose` moves the mocap flange body and the weld pulls
  the hand's base along with real velocities, so friction carries the object.
* **Strength.** :meth:`World.stall_pad_force` gives the pad force of a finger at full
  stall current; :meth:`World.set_effort_fractions` is the servos' current limit.
* **Pads.** :meth:`World.pad_forces` sums every contact on the distal link and its pad,
  which is what the FTS3 in the fingertip feels.
* **Person.** A person acts on the object with a force: a constant push
  (:meth:`World.person_push`) or a force-limited spring that holds it at a point
  (:meth:`World.person_hold`), which is how a handover takes an object from below.
* **Added mass.** :meth:`World.add_mass` raises the object's mass at run time (coins
  falling into the cup) and scales its inertia with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from handsim.model import (
    ACTUATED_JOINTS,
    DEFAULT_FLANGE_POS,
    DEFAULT_FLANGE_QUAT,
    DEFAULT_OBJECT_XY,
    SUPPORT_BOXES,
    SUPPORTS,
    TABLE_TOP_Z,
    TIMESTEP_S,
    scene_mjcf,
    stall_torque,
)
from handsim.objects import ObjectSpec, get
from handsim.physics import Pose, WorldError
from handsim.rotations import FloatArray, Vec, quat_from_rpy, slerp
from rh8d import description as desc

__all__ = ["TIMESTEP_S", "Pose", "World", "WorldError"]

_PERSON_STIFFNESS = 300.0  # N/m
_PERSON_DAMPING = 20.0  # N s/m
# A person's grip also keeps the object upright (held at one point, a light cup tumbles);
# the torque is capped at the force cap times PERSON_GRIP_M.
_PERSON_TILT_STIFFNESS = 0.05  # N m/rad
_PERSON_TILT_DAMPING = 0.002  # N m s/rad
_PERSON_GRIP_M = 0.03
# The person's force is applied once per step, explicitly, so their spring and damper are
# stable only while k dt^2 / m and c dt / m stay small (for the tilt: over the least moment
# of inertia); for a light object (a 1 g cotton ball: c dt / m = 40) they are scaled down to
# this bound, else the object chatters in the person's hand at the force cap.
_PERSON_STABLE = 0.5


def _ramp_steps(ramp_s: float) -> int:
    """How many physics steps a ramp of ``ramp_s`` seconds takes (checked)."""
    if not (math.isfinite(ramp_s) and ramp_s >= 0):
        raise WorldError(f"ramp_s must be a finite time >= 0, got {ramp_s}")
    return round(ramp_s / TIMESTEP_S)


_FRACTIONS: dict[int, FloatArray] = {}


def _ramp_fractions(steps: int) -> FloatArray:
    """The fraction of a ramp done after each of its ``steps`` steps: 1/steps .. 1, a column
    (steps, 1) made once per length (read-only)."""
    fractions = _FRACTIONS.get(steps)
    if fractions is None:
        fractions = (np.arange(1, steps + 1) / steps)[:, None]
        fractions.flags.writeable = False
        _FRACTIONS[steps] = fractions
    return fractions


class _Ramp:
    """Rows to write into views of MuJoCo's data, one row per coming step, and how many of
    them are done: what a ramp leaves the stepping to do."""

    __slots__ = ("columns", "done", "length")

    def __init__(self, columns: list[tuple[FloatArray, FloatArray]]) -> None:
        self.columns = columns  # (view into the data, its rows)
        self.done = 0
        self.length = len(columns[0][1])


def _least_distance(m: mujoco.MjModel, d: mujoco.MjData, geoms: Sequence[int],
                    others: Sequence[int], reach: float) -> float:
    """Least distance between any of ``geoms`` and any of ``others``, m (negative: they
    overlap; ``reach`` where every pair is further apart than that)."""
    return float(min(mujoco.mj_geomDistance(m, d, g, o, reach, None)
                     for g in geoms for o in others))


def _as_array(values: Vec, shape: tuple[int, ...],
              what: str) -> FloatArray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != shape:
        raise WorldError(f"{what} must have shape {shape}, got {arr.shape}")
    if not all(map(math.isfinite, arr.ravel().tolist())):
        raise WorldError(f"{what} must be finite, got {arr}")
    return arr


def _norm(v: FloatArray) -> float:
    """``np.linalg.norm`` of a vector, computed as numpy does (its dot, then the root)."""
    return math.sqrt(v.dot(v))


def _unit_quat(quat: Vec) -> FloatArray:
    q = _as_array(quat, (4,), "quaternion")
    norm = _norm(q)
    if norm < 1e-9:
        raise WorldError("quaternion must not be zero")
    return q / norm


class World:
    """The RH8D on an arm flange over a table with one catalog object, stepped by the caller:
    a :class:`~handsim.physics.PhysicsWorld` in MuJoCo (``model`` and ``data`` are the
    engine's own, for tests and tools that look inside).
    """

    def __init__(self, obj: str | ObjectSpec = "bottle", *, side: desc.Side = "right") -> None:
        self.side: desc.Side = side
        self.spec: ObjectSpec = get(obj) if isinstance(obj, str) else obj
        self._build()

    # -- building and resetting -------------------------------------------------------------

    def _build(self) -> None:
        self.model = mujoco.MjModel.from_xml_string(scene_mjcf(self.spec, self.side))
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        m = self.model
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ACTUATED_JOINTS]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jid])
        self._ctrl_lo = m.actuator_ctrlrange[:, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[:, 1].copy()
        self._stall: FloatArray = np.array(m.actuator_forcerange[:, 1])
        self._object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self._base_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
        self._mocap = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                             "flange")])
        self._pad_sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{f}_pad")
                           for f in desc.FINGERS]
        # Every geom of a distal link or its pad counts towards that finger's sensor.
        self._geom_finger = np.full(m.ngeom, -1)
        for i, finger in enumerate(desc.FINGERS):
            for link in (f"{finger}_tip", f"{finger}_pad"):
                body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link)
                self._geom_finger[m.geom_bodyid == body] = i
        arm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "arm")
        obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object")
        self._arm_qadr = int(m.jnt_qposadr[arm])
        self._obj_qadr = int(m.jnt_qposadr[obj])
        self._obj_vadr = int(m.jnt_dofadr[obj])
        # (joint, the proximal joint it follows, coefficient); the little finger follows ring.
        self._coupled: list[tuple[int, int, float]] = []
        for finger in desc.FINGERS:
            coupling = desc.THUMB_COUPLING if finger == "thumb" else desc.FINGER_COUPLING
            leader = self._qpos_adr(f"{'ring' if finger == 'little' else finger}_proximal")
            for part, coef in zip(("proximal", "medial", "distal"), coupling, strict=True):
                self._coupled.append((self._qpos_adr(f"{finger}_{part}"), leader, coef))
        self._geom_finger_list: list[int] = self._geom_finger.tolist()
        self._push = np.zeros(3)
        self._hold: tuple[FloatArray, float] | None = None
        self._gains_of: tuple[float, tuple[float, float, float, float]] | None = None
        self._ramp: _Ramp | None = None  # the actuator targets per step
        self._flange_ramp: _Ramp | None = None  # the flange's position and quaternion per step
        self._flange_rows_of = b""  # the last flange ramp's inputs and rows
        self._flange_rows: tuple[FloatArray, FloatArray] = (np.zeros((0, 3)), np.zeros((0, 4)))
        self._mass_added = False  # add_mass changed the model: a reset rebuilds it
        self._support_geoms = frozenset(m.geom(name).id for name in SUPPORTS)
        self._own_geoms = [int(g) for g in np.flatnonzero(m.geom_bodyid == self._object_body)]
        self._own_geom_set = frozenset(self._own_geoms)
        # Views into the engine's arrays that the stepping and the readings use every frame.
        d, obj, base = self.data, self._object_body, self._base_body
        self._ctrl: FloatArray = d.ctrl
        self._qpos: FloatArray = d.qpos
        self._qvel: FloatArray = d.qvel
        self._actuator_force: FloatArray = d.actuator_force
        self._force_limits: FloatArray = m.actuator_forcerange[:, 1]
        self._mocap_pos: FloatArray = d.mocap_pos[self._mocap]
        self._mocap_quat: FloatArray = d.mocap_quat[self._mocap]
        self._xfrc: FloatArray = d.xfrc_applied[obj]
        self._obj_pos: FloatArray = d.qpos[self._obj_qadr:self._obj_qadr + 3]
        self._obj_vel: FloatArray = d.qvel[self._obj_vadr:self._obj_vadr + 3]
        self._obj_spin: FloatArray = d.qvel[self._obj_vadr + 3:self._obj_vadr + 6]
        self._obj_rot: FloatArray = d.xmat[obj].reshape(3, 3)
        self._obj_xpos: FloatArray = d.xpos[obj]
        self._obj_xquat: FloatArray = d.xquat[obj]
        self._base_xpos: FloatArray = d.xpos[base]
        self._base_xquat: FloatArray = d.xquat[base]
        self._base_rot: FloatArray = d.xmat[base].reshape(3, 3)
        self._gravity: FloatArray = m.opt.gravity
        self._wrench = np.zeros(6)
        # The pad forces of the state after the last step or reset, once computed: the
        # sensor board and the recorder both read them each frame.
        self._state = 0  # counts the changes of state: steps and resets
        self._pads_of: tuple[int, float] | None = None
        self._pads = np.zeros((5, 3))
        mujoco.mj_forward(m, d)

    def _qpos_adr(self, joint: str) -> int:
        return int(self.model.jnt_qposadr[self.model.joint(joint).id])

    def reset(
        self,
        obj: str | ObjectSpec | None = None,
        *,
        position: Vec | None = None,
        yaw: float = 0.0,
        mass_kg: float | None = None,
        friction: float | None = None,
        flange_pos: Vec = DEFAULT_FLANGE_POS,
        flange_quat: Vec = DEFAULT_FLANGE_QUAT,
        q8: Vec | None = None,
    ) -> None:
        """Start over: the object (default: the current one) upright on the table.

        ``position`` is the object's centre (default: over ``DEFAULT_OBJECT_XY``, resting on
        the table); the hand at the flange pose, its joints at ``q8`` (default: open, wrist
        centred) and holding there. Mass added with :meth:`add_mass` is gone again. A bad
        argument is a WorldError (or the catalog's ValueError) and leaves the world as it was.
        """
        spec = self.spec if obj is None else get(obj) if isinstance(obj, str) else obj
        spec = spec.with_(mass_kg=mass_kg, friction=friction)
        pos = (np.array([*DEFAULT_OBJECT_XY, TABLE_TOP_Z + spec.half_height]) if position is None
               else _as_array(position, (3,), "object position"))
        if not math.isfinite(yaw):
            raise WorldError(f"yaw must be a finite angle in radians, got {yaw}")
        flange = (_as_array(flange_pos, (3,), "flange position"), _unit_quat(flange_quat))
        q = np.zeros(8) if q8 is None else _as_array(q8, (8,), "q8")
        # Every argument is checked: from here on nothing fails half-way through.
        if spec != self.spec or self._mass_added:
            self.spec = spec
            self._build()
        else:
            mujoco.mj_resetData(self.model, self.data)
            self.set_effort_fractions(np.ones(8))
            self._push = np.zeros(3)
            self._hold = None
        d = self.data
        d.qpos[self._obj_qadr:self._obj_qadr + 3] = pos
        d.qpos[self._obj_qadr + 3:self._obj_qadr + 7] = quat_from_rpy((0.0, 0.0, yaw))
        self.set_flange_pose(*flange)
        d.qpos[self._arm_qadr:self._arm_qadr + 3] = d.mocap_pos[self._mocap]
        d.qpos[self._arm_qadr + 3:self._arm_qadr + 7] = d.mocap_quat[self._mocap]
        self.set_actuator_targets(q)
        self._set_hand_joints(d, np.clip(q, self._ctrl_lo, self._ctrl_hi))
        mujoco.mj_forward(self.model, d)
        self._state += 1

    def _set_hand_joints(self, d: mujoco.MjData, q8: FloatArray) -> None:
        """Put the hand's joints in ``d`` at a posture, coupled phalanges included."""
        d.qpos[self._qadr] = q8
        for adr, leader, coef in self._coupled:
            d.qpos[adr] = coef * d.qpos[leader]

    # -- stepping and commands --------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated time in seconds since the last reset."""
        return float(self.data.time)

    @property
    def timestep_s(self) -> float:
        """The length of one :meth:`step`: ``TIMESTEP_S``."""
        return TIMESTEP_S

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of ``TIMESTEP_S``.

        Steps go one at a time from Python only while something changes per step (a ramp's
        next row, the person's spring); the rest go to MuJoCo in one call.
        """
        if n <= 0:
            return
        self._state += 1
        ramps = [r for r in (self._ramp, self._flange_ramp) if r is not None]
        if self._hold is not None:
            self._step_each(n, ramps, self._hold)
            return
        self._xfrc[:3] = self._push  # constant while nobody holds the object
        self._xfrc[3:] = 0.0
        ramped = min(n, max((r.length - r.done for r in ramps), default=0))
        if ramped:
            self._step_each(ramped, ramps, None)
        if ramped < n:
            mujoco.mj_step(self.model, self.data, nstep=n - ramped)

    def _step_each(self, n: int, ramps: list[_Ramp],
                   hold: tuple[FloatArray, float] | None) -> None:
        """``n`` single steps, each after the person's force (with a ``hold``) and every
        ramp's next row are written; the ramps that run out are dropped."""
        m, d, step = self.model, self.data, mujoco.mj_step
        target, cap = ([], 0.0) if hold is None else (hold[0].tolist(), hold[1])
        # Rows that only repeat what the view holds now write nothing (a held flange).
        writes = [(view, rows) for r in ramps for view, all_rows in r.columns
                  if (rows := all_rows[r.done:r.done + n]).tobytes()
                  != view.tobytes() * len(rows)]
        if hold is None and not writes:
            step(m, d, nstep=n)
        elif hold is None and all(len(rows) == n for _, rows in writes):
            for i in range(n):  # the common case: every ramp has a row for every step
                for view, rows in writes:
                    view[:] = rows[i]
                step(m, d)
        else:
            for i in range(n):
                if hold is not None:
                    self._apply_person_hold(target, cap)
                for view, rows in writes:
                    if i < len(rows):
                        view[:] = rows[i]
                step(m, d)
        for r in ramps:
            r.done += n
        if self._ramp is not None and self._ramp.done >= self._ramp.length:
            self._ramp = None
        if self._flange_ramp is not None and self._flange_ramp.done >= self._flange_ramp.length:
            self._flange_ramp = None

    def set_actuator_targets(self, q8: Vec, ramp_s: float = 0.0) -> None:
        """Position targets of the eight actuators in radians (clipped to their ranges).

        With ``ramp_s`` the targets move there linearly over that much of the coming
        stepping, the way a servo's profile moves its setpoint (at most the next
        ``ramp_s``; a new call starts a new ramp from wherever the targets are).
        """
        q = _as_array(q8, (8,), "q8").clip(self._ctrl_lo, self._ctrl_hi)
        steps = _ramp_steps(ramp_s)
        if steps <= 1 or q.tolist() == self._ctrl.tolist():
            self._ramp = None
            self._ctrl[:] = q
        else:  # every step's targets at once: stepping then only copies a row
            start = np.array(self._ctrl)
            self._ramp = _Ramp([(self._ctrl, start + (q - start) * _ramp_fractions(steps))])

    def actuator_targets(self) -> FloatArray:
        """The eight position targets the actuators track now, radians."""
        return self._ctrl.copy()

    def actuator_positions(self) -> FloatArray:
        """The eight actuator coordinates, radians."""
        return self._qpos.take(self._qadr)

    def actuator_velocities(self) -> FloatArray:
        """Their speeds, rad/s."""
        return self._qvel.take(self._vadr)

    def actuator_forces(self) -> FloatArray:
        """The torque each actuator applies now, N m (its current is proportional to it)."""
        return self._actuator_force.copy()

    def actuator_force_limits(self) -> FloatArray:
        """Each actuator's present torque limit, N m (its stall torque times its effort)."""
        return self._force_limits.copy()

    def stall_torques(self) -> FloatArray:
        """Each actuator's full stall torque, N m (at ``STALL_CURRENT_MA``)."""
        return self._stall.copy()

    def set_effort_fractions(self, fractions: Vec) -> None:
        """Limit each actuator to a fraction 0..1 of its stall torque (0 = torque off, limp).

        This is the servo's current limit times its torque limit, over its stall current.
        """
        frac = _as_array(fractions, (8,), "effort fractions")
        if np.any(frac < 0) or np.any(frac > 1):
            raise WorldError(f"effort fractions must lie in 0..1, got {frac}")
        limit = self._stall * frac
        self.model.actuator_forcerange[:] = np.stack([-limit, limit], axis=1)

    def actuator_ranges(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of the actuator coordinates, radians."""
        return self._ctrl_lo.copy(), self._ctrl_hi.copy()

    # -- the arm flange and the hand's pose -------------------------------------------------

    def set_flange_pose(self, pos: Vec, quat: Vec, ramp_s: float = 0.0) -> None:
        """Command the arm flange (the hand's base) to a world pose; the hand follows.

        With ``ramp_s`` the flange moves there at constant speed (position linear, rotation
        slerped) over that much of the coming stepping, the way a robot arm's controller
        interpolates between its waypoints; a new call starts from wherever it is. Without a
        ramp the flange jumps, and the weld yanks the hand after it within a few steps: a
        1 mm jump every 20 ms frame shakes a held object at about 3 g.
        """
        target = _as_array(pos, (3,), "flange position")
        turn = _unit_quat(quat)
        steps = _ramp_steps(ramp_s)
        if steps <= 1:
            self._flange_ramp = None
            self._mocap_pos[:] = target
            self._mocap_quat[:] = turn
            return
        key = (self._mocap_pos.tobytes() + self._mocap_quat.tobytes() + target.tobytes()
               + turn.tobytes() + steps.to_bytes(8, "little"))
        if key != self._flange_rows_of:  # a held arm asks for the same ramp every frame
            start_pos = np.array(self._mocap_pos)
            fractions = _ramp_fractions(steps)
            rows = (start_pos + (target - start_pos) * fractions,
                    slerp(np.array(self._mocap_quat), turn, fractions[:, 0]))
            for r in rows:
                r.flags.writeable = False  # shared by the ramps made from them
            self._flange_rows, self._flange_rows_of = rows, key
        pos_rows, quat_rows = self._flange_rows
        self._flange_ramp = _Ramp([(self._mocap_pos, pos_rows), (self._mocap_quat, quat_rows)])

    def flange_target(self) -> Pose:
        """The commanded flange pose."""
        return Pose(self._mocap_pos.copy(), self._mocap_quat.copy())

    def flange_pose(self) -> Pose:
        """Where the hand's base actually is."""
        return Pose(self._base_xpos.copy(), self._base_xquat.copy())

    def hand_orientation(self) -> FloatArray:
        """World-from-hand-base rotation (3, 3): what the controller's ArmPose reads."""
        return self._base_rot.copy()

    def pad_frames(self) -> tuple[FloatArray, FloatArray]:
        """Pad (sensor) frames in the world: positions (5, 3) m and rotations (5, 3, 3)."""
        d = self.data
        return (np.array(d.site_xpos[self._pad_sites]),
                np.array(d.site_xmat[self._pad_sites]).reshape(5, 3, 3))

    def pad_frames_at(self, q8: Vec, frame: str = "base",
                      ) -> tuple[FloatArray, FloatArray]:
        """Pad frames of the model at a posture, relative to the hand base (or the world).

        Computed on a copy; the running simulation is untouched. This is how an arm script
        finds the flange pose that puts the pads around an object.
        """
        q = np.clip(_as_array(q8, (8,), "q8"), self._ctrl_lo, self._ctrl_hi)
        d = mujoco.MjData(self.model)  # its own data: safe beside a stepping thread
        d.qpos[:] = self.data.qpos
        d.mocap_pos[:] = self.data.mocap_pos
        d.mocap_quat[:] = self.data.mocap_quat
        self._set_hand_joints(d, q)
        mujoco.mj_kinematics(self.model, d)
        pos = np.array(d.site_xpos[self._pad_sites])
        rot = np.array(d.site_xmat[self._pad_sites]).reshape(5, 3, 3)
        base_pos = np.array(d.xpos[self._base_body])
        base_rot = np.array(d.xmat[self._base_body]).reshape(3, 3)
        if frame == "world":
            return pos, rot
        if frame != "base":
            raise WorldError(f"frame must be 'base' or 'world', got {frame!r}")
        return (pos - base_pos) @ base_rot, np.einsum("ji,fjk->fik", base_rot, rot)

    def finger_clearance(self, q8: Vec, flange_pos: Vec, flange_quat: Vec,
                         finger: str, to: str = "object") -> float:
        """Least distance from ``finger``'s links to the object (or, ``to="table"``, the
        table), m (negative: they overlap), with the hand at a flange pose and posture and
        the object where it is now.

        Computed on a copy, like :meth:`pad_frames_at`: how a script checks that the open
        hand clears the object before it closes, and that no finger will hit the table.
        """
        if finger not in desc.FINGERS:
            raise WorldError(f"finger must be one of {desc.FINGERS}, got {finger!r}")
        if to not in ("object", "table"):
            raise WorldError(f"to must be 'object' or 'table', got {to!r}")
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:] = self.data.qpos
        d.qpos[self._arm_qadr:self._arm_qadr + 3] = _as_array(flange_pos, (3,), "flange position")
        d.qpos[self._arm_qadr + 3:self._arm_qadr + 7] = _unit_quat(flange_quat)
        self._set_hand_joints(d, np.clip(_as_array(q8, (8,), "q8"), self._ctrl_lo,
                                         self._ctrl_hi))
        mujoco.mj_kinematics(m, d)
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(b)) or ""
                 for b in m.geom_bodyid]
        links = [g for g, name in enumerate(names) if name.startswith(f"{finger}_")]
        others = self._object_geoms() if to == "object" else [m.geom("table").id]
        return _least_distance(m, d, links, others, reach=0.1)

    def support_gap(self) -> float:
        """Least distance from the object to the table or the box, m (0 when it rests)."""
        m = self.model
        supports = [m.geom(name).id for name in SUPPORTS]
        return max(0.0, _least_distance(m, self.data, self._object_geoms(), supports, reach=1.0))

    def object_touches_support(self) -> bool:
        """The object is in contact with the table or the box now."""
        if not self.data.ncon:
            return False
        own, supports = self._own_geom_set, self._support_geoms
        return any((g1 in own or g2 in own) and (g1 in supports or g2 in supports)
                   for g1, g2 in self.data.contact.geom.tolist())

    def support_top(self, name: str) -> FloatArray:
        """The centre of a support's top face (``"table"`` or ``"box"``), world, m."""
        if name not in SUPPORT_BOXES:
            raise WorldError(f"support must be one of {SUPPORTS}, got {name!r}")
        centre, half = SUPPORT_BOXES[name]
        return np.array([centre[0], centre[1], centre[2] + half[2]])

    def _object_geoms(self) -> list[int]:
        return list(self._own_geoms)

    def flange_position_for(self, q8: Vec,
                            target: Vec,
                            rotation: FloatArray, fingers: Sequence[int] = (0, 1, 2),
                            ) -> FloatArray:
        """The flange position that puts the centroid of ``fingers``' pads at ``target``.

        For the hand at posture ``q8`` with world-from-base ``rotation``: how an arm script
        places an open hand around an object before closing it.
        """
        rot = _as_array(rotation, (3, 3), "rotation")
        pads, _ = self.pad_frames_at(q8)
        centre = pads[list(fingers)].mean(axis=0)
        out: FloatArray = _as_array(target, (3,), "target") - rot @ centre
        return out

    def _check_object(self, name: str) -> None:
        if name != self.spec.name:
            raise WorldError(f"no object {name!r} in this world (it holds {self.spec.name!r})")

    def object_pose(self, name: str | None = None) -> Pose:
        """The object's world pose."""
        if name is not None:
            self._check_object(name)
        return Pose(self._obj_xpos.copy(), self._obj_xquat.copy())

    def object_in_hand(self) -> FloatArray:
        """The object's position in the hand-base frame, m: it moves only when it slips."""
        # The engine's xmat of a body is mju_quat2Mat of its xquat: Pose.rotation's matrix.
        in_base: FloatArray = self._base_rot.T @ (self._obj_xpos - self._base_xpos)
        return in_base

    def object_velocity(self) -> FloatArray:
        """The object's linear velocity in the world, m/s."""
        return self._obj_vel.copy()

    def object_mass(self) -> float:
        """The object's mass now, kg (its catalog mass plus any added)."""
        return float(self.model.body_mass[self._object_body])

    def object_weight_n(self) -> float:
        """The object's weight now, N (its mass under the world's gravity)."""
        return self.object_mass() * float(np.linalg.norm(self._gravity))

    def add_mass(self, name: str, kg: float) -> None:
        """Add ``kg`` to the object at run time (a coin falls into the cup), inertia scaled."""
        self._check_object(name)
        if not math.isfinite(kg) or self.object_mass() + kg <= 0:
            raise WorldError(f"cannot add {kg} kg to {self.object_mass()} kg")
        m = self.model
        scale = (self.object_mass() + kg) / self.object_mass()
        m.body_mass[self._object_body] *= scale
        m.body_inertia[self._object_body] *= scale
        self._mass_added = True
        self._scratch.qpos[:] = self.model.qpos0
        mujoco.mj_setConst(m, self._scratch)

    def person_push(self, force_n: Vec) -> None:
        """A person pushes the object with a constant world force, N (zeros to stop)."""
        self._push = _as_array(force_n, (3,), "push force")
        self._hold = None

    def person_hold(self, target: Vec, max_force_n: float = 8.0) -> None:
        """A person's hand holds the object near ``target`` (world, m) with limited strength.

        A spring-damper towards the target that also carries the object's weight, its force
        capped at ``max_force_n``; raising the target above the object pushes it up from
        below, the way a person takes an object out of a hand.
        """
        if not (math.isfinite(max_force_n) and max_force_n > 0):
            raise WorldError(f"max_force_n must be positive, got {max_force_n}")
        self._hold = (_as_array(target, (3,), "hold target"), float(max_force_n))
        self._push = np.zeros(3)

    def person_let_go(self) -> None:
        """The person stops touching the object."""
        self._hold = None
        self._push = np.zeros(3)

    def person_force(self) -> FloatArray:
        """The force the person applies now, N (world)."""
        return self._xfrc[:3].copy()

    def _person_gains(self, mass: float) -> tuple[float, float, float, float]:
        """The person's spring and damper, for the force and the tilt, within the explicit
        step's stability bound for this object (``_PERSON_STABLE``); worked out again only
        when the mass changes (its inertia is scaled with it), not at every step."""
        if self._gains_of is not None and self._gains_of[0] == mass:
            return self._gains_of[1]
        dt = float(self.model.opt.timestep)
        inertia = float(self.model.body_inertia[self._object_body].min())
        bound = _PERSON_STABLE
        gains = (min(_PERSON_STIFFNESS, bound * mass / (dt * dt)),
                 min(_PERSON_DAMPING, bound * mass / dt),
                 min(_PERSON_TILT_STIFFNESS, bound * inertia / (dt * dt)),
                 min(_PERSON_TILT_DAMPING, bound * inertia / dt))
        self._gains_of = (mass, gains)
        return gains

    def _apply_person_hold(self, target: list[float], cap: float) -> None:
        """The held object's spring-damper force and upright torque for the coming step.

        In floats, numpy's operations in numpy's order: the norms are ``np.linalg.norm``'s
        dot of three (0.0 plus the squares in order), the spin is numpy's product.
        """
        mass = self.object_mass()
        p0, p1, p2 = self._obj_pos.tolist()
        v0, v1, v2 = self._obj_vel.tolist()
        g0, g1, g2 = self._gravity.tolist()
        k, c, kt, ct = self._person_gains(mass)
        f0 = -mass * g0 + k * (target[0] - p0) - c * v0
        f1 = -mass * g1 + k * (target[1] - p1) - c * v1
        f2 = -mass * g2 + k * (target[2] - p2) - c * v2
        norm = math.sqrt(0.0 + f0 * f0 + f1 * f1 + f2 * f2)
        if norm > cap:
            scale = cap / norm
            f0, f1, f2 = f0 * scale, f1 * scale, f2 * scale
        rot = self._obj_rot
        s0, s1, s2 = (rot @ self._obj_spin).tolist()  # world frame
        # The object's axis cross world z, as np.cross computes it (same products, same order).
        a0, a1, a2 = rot[:, 2].tolist()
        q0 = kt * (a1 * 1.0 - a2 * 0.0) - ct * s0
        q1 = kt * (a2 * 0.0 - a0 * 1.0) - ct * s1
        q2 = kt * (a0 * 0.0 - a1 * 0.0) - ct * s2
        limit = cap * _PERSON_GRIP_M
        size = math.sqrt(0.0 + q0 * q0 + q1 * q1 + q2 * q2)
        if size > limit:
            scale = limit / size
            q0, q1, q2 = q0 * scale, q1 * scale, q2 * scale
        self._xfrc[:] = (f0, f1, f2, q0, q1, q2)

    def pad_forces(self) -> FloatArray:
        """The contact force on each pad (5, 3) N, in its pad frame (x = outward normal).

        Sums the contact forces the world exerts on the distal link and pad of each finger,
        so pressing on a pad gives a negative x; tangential forces are y and z. The ring and
        little fingers report too. Computed once per physics state (the sensor board and the
        recorder read the same frame): a step or reset of the world, or another
        ``data.time``, is a new state. Each call returns its own copy.
        """
        m, d = self.model, self.data
        state = (self._state, d.time)  # the time too: a caller may step ``data`` itself
        if state != self._pads_of:
            self._pads = self._sum_pad_forces(m, d)
            self._pads_of = state
        return self._pads.copy()

    def _sum_pad_forces(self, m: mujoco.MjModel, d: mujoco.MjData) -> FloatArray:
        """The pad forces (5, 3) in their pad frames, summed in floats.

        Every sum is numpy's (``frame.T @ force`` per contact, added to its finger in
        contact order, then ``einsum("fji,fj->fi")`` into the pad frames): each starts at
        0.0 and adds the products in order, which is what those give on three terms,
        without their per-call cost.
        """
        totals: list[list[float] | None] = [None] * 5
        if d.ncon:
            contacts, wrench, finger_of = d.contact, self._wrench, self._geom_finger_list
            frames: list[list[float]] | None = None
            for i, (g1, g2) in enumerate(contacts.geom.tolist()):
                f1, f2 = finger_of[g1], finger_of[g2]
                if f1 < 0 and f2 < 0:
                    continue
                if frames is None:
                    frames = contacts.frame.tolist()
                mujoco.mj_contactForce(m, d, i, wrench)
                w0, w1, w2 = wrench[:3].tolist()
                # The frame's rows are its axes; the force acts on geom2 along +normal.
                a = frames[i]
                on0 = 0.0 + a[0] * w0 + a[3] * w1 + a[6] * w2
                on1 = 0.0 + a[1] * w0 + a[4] * w1 + a[7] * w2
                on2 = 0.0 + a[2] * w0 + a[5] * w1 + a[8] * w2
                if f2 >= 0:
                    t = totals[f2] or [0.0, 0.0, 0.0]
                    totals[f2] = [t[0] + on0, t[1] + on1, t[2] + on2]
                if f1 >= 0:
                    t = totals[f1] or [0.0, 0.0, 0.0]
                    totals[f1] = [t[0] - on0, t[1] - on1, t[2] - on2]
        out = [0.0] * 15  # a pad without contact: every product sums to 0.0
        rot: list[list[float]] | None = None
        for f, total in enumerate(totals):
            if total is not None:
                if rot is None:
                    rot = d.site_xmat.tolist()
                r, (o0, o1, o2) = rot[self._pad_sites[f]], total
                out[3 * f:3 * f + 3] = (0.0 + r[0] * o0 + r[3] * o1 + r[6] * o2,
                                        0.0 + r[1] * o0 + r[4] * o1 + r[7] * o2,
                                        0.0 + r[2] * o0 + r[5] * o1 + r[8] * o2)
        return np.array(out).reshape(5, 3)

    def stall_pad_force(self, finger: str = "index", closure: float = 0.5) -> float:
        """Pad-normal force (N) a finger's actuator presses at full stall at a closure fraction.

        Virtual work through the coupling: the flexion coordinate's torque equals the pad
        force times the pad normal's lever, d(pad position)/d(coordinate) . normal.
        """
        idx = desc.FINGERS.index(finger)
        actuator = desc.FLEXION_ACTUATOR[finger]
        k = desc.ACTUATORS.index(actuator)
        q = np.zeros(8)
        q[k] = self._ctrl_lo[k] + closure * (self._ctrl_hi[k] - self._ctrl_lo[k])
        eps = 1e-6
        q2 = q.copy()
        q2[k] += eps
        p1, rot = self.pad_frames_at(q)
        p2, _ = self.pad_frames_at(q2)
        lever = float(np.dot((p2[idx] - p1[idx]) / eps, rot[idx][:, 0]))
        return stall_torque(actuator) / lever
