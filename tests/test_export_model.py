"""`rh8d export-model` writes the shipped models; an independent URDF parser (yourdfpy) reads
the URDF, and its forward kinematics is the SDK's."""

from __future__ import annotations

import subprocess
import sys
from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yourdfpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.command import main as rh8d
from handsim import model
from rh8d import description as desc
from synergy.kinematics import fingertip_frames

FORMATS = ("urdf", "mjcf")


def _shipped(fmt: str, side: desc.Side) -> Path:
    return model.urdf_path(side) if fmt == "urdf" else model.model_path(side)


@cache
def _robot(side: desc.Side) -> yourdfpy.URDF:
    """The shipped URDF as yourdfpy reads it (shapes as shapes, no meshes built)."""
    return yourdfpy.URDF.load(str(model.urdf_path(side)), load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)


def _coupling() -> dict[str, tuple[str, float]]:
    """Each coupled phalanx of the description: the actuator it follows and the ratio."""
    out = {}
    for finger in desc.FINGERS:
        actuator = desc.FLEXION_ACTUATOR[finger]
        ratios = desc.THUMB_COUPLING if finger == "thumb" else desc.FINGER_COUPLING
        for part, ratio in zip(("proximal", "medial", "distal"), ratios, strict=True):
            if f"{finger}_{part}" != model.ACTUATED_JOINTS[desc.ACTUATORS.index(actuator)]:
                out[f"{finger}_{part}"] = (actuator, ratio)
    return out


@pytest.mark.parametrize("side", model.SIDES)
@pytest.mark.parametrize("fmt", FORMATS)
def test_export_model_writes_exactly_the_shipped_file(
        fmt: str, side: desc.Side, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    shipped = _shipped(fmt, side).read_bytes()
    out = tmp_path / f"hand.{fmt}"
    assert rh8d(["export-model", "--format", fmt, "--side", side, str(out)]) == 0
    assert out.read_bytes() == shipped
    assert capsys.readouterr().out == f"{out}\n"
    assert rh8d(["export-model", "--format", fmt, "--side", side]) == 0  # no OUT: stdout
    assert capsys.readouterr().out.encode() == shipped
    assert rh8d(["export-model", "--format", fmt, "--side", side, str(tmp_path)]) == 0
    named = tmp_path / _shipped(fmt, side).name  # a directory: the shipped file's name in it
    assert named.read_bytes() == shipped and capsys.readouterr().out == f"{named}\n"


def test_export_model_defaults_to_the_right_hand_s_urdf(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert rh8d(["export-model", "-"]) == 0
    assert capsys.readouterr().out == model.urdf_path("right").read_text()


def test_export_model_says_what_to_do_when_it_cannot_write(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "missing" / "rh8d.urdf"
    assert rh8d(["export-model", str(out)]) == 1
    captured = capsys.readouterr()
    (line,) = captured.err.splitlines()
    assert captured.out == "" and not out.exists()
    assert line == (f"rh8d export-model: cannot write {out}: No such file or directory; "
                    "create its folder first, or omit OUT to print the model")


def test_writing_a_model_needs_no_mujoco(tmp_path: Path) -> None:
    """With MuJoCo made unimportable, ``python -m handsim.cli export-model`` writes both
    formats, byte for byte the shipped files."""
    script = (
        "import runpy, sys\n"
        "sys.modules['mujoco'] = None\n"
        "runpy.run_module('handsim.cli', run_name='__main__')\n")
    for fmt in FORMATS:
        out = tmp_path / f"left.{fmt}"
        done = subprocess.run(
            [sys.executable, "-c", script, "export-model", "--format", fmt, "--side", "left",
             str(out)], capture_output=True, text=True, timeout=60, check=False)
        assert done.returncode == 0, done.stderr
        assert out.read_bytes() == _shipped(fmt, "left").read_bytes()


@pytest.mark.parametrize("side", model.SIDES)
def test_mujoco_compiles_both_files_with_the_sdk_s_actuators_and_the_coupling(
        side: desc.Side) -> None:
    mjcf = mujoco.MjModel.from_xml_path(str(model.model_path(side)))
    assert [mjcf.actuator(i).name for i in range(mjcf.nu)] == list(desc.ACTUATORS)
    follows = {mjcf.joint(mjcf.eq_obj1id[i]).name: (mjcf.joint(mjcf.eq_obj2id[i]).name,
                                                     float(mjcf.eq_data[i][1]))
               for i in range(mjcf.neq)}
    expected = {"little_proximal": ("ring_proximal", 1.0)}  # a phalanx follows its proximal
    for finger in desc.FINGERS:
        ratios = desc.THUMB_COUPLING if finger == "thumb" else desc.FINGER_COUPLING
        for part, ratio in zip(("medial", "distal"), ratios[1:], strict=True):
            expected[f"{finger}_{part}"] = (f"{finger}_proximal", ratio)
    assert follows == expected
    urdf = mujoco.MjModel.from_xml_path(str(model.urdf_path(side)))
    assert urdf.njnt == mjcf.njnt and urdf.nbody == mjcf.nbody
    assert {urdf.body(b).name for b in range(urdf.nbody)} == {
        mjcf.body(b).name for b in range(mjcf.nbody)}


@pytest.mark.parametrize("side", model.SIDES)
def test_yourdfpy_reads_the_joints_limits_mimics_and_pad_frames(side: desc.Side) -> None:
    robot = _robot(side)
    assert robot.validate() and robot.robot.name == f"rh8d_{side}"
    assert robot.base_link == "base"
    assert robot.actuated_joint_names == list(desc.ACTUATORS)
    joints = robot.joint_map
    for name in desc.ACTUATORS:
        rng = desc.ACTUATOR_RANGES[name]
        limit = joints[name].limit
        assert joints[name].type == "revolute" and joints[name].mimic is None
        assert (limit.lower, limit.upper) == (rng.lower, rng.upper)
        assert limit.effort > 0 and limit.velocity > 0
    mimics = {name: (j.mimic.joint, j.mimic.multiplier, j.mimic.offset)
              for name, j in joints.items() if j.mimic is not None}
    assert mimics == {joint: (actuator, ratio, 0.0)
                      for joint, (actuator, ratio) in _coupling().items()}
    tree = {j.child: j for j in desc.joint_tree(side)}
    for finger in desc.FINGERS:
        pad = f"{finger}_pad"
        (joint,) = (j for j in joints.values() if j.child == pad)
        assert joint.type == "fixed" and joint.parent == f"{finger}_tip"
        np.testing.assert_array_equal(joint.origin[:3, 3], tree[pad].xyz)


@pytest.mark.parametrize("side", model.SIDES)
def test_every_link_has_a_plausible_mass_and_inertia_and_the_parts_a_shape(
        side: desc.Side) -> None:
    """Positive masses, inertia tensors a rigid body can have (symmetric, positive definite,
    each principal moment at most the sum of the other two), a density between a foam-filled
    shell's and steel's, and a collision shape on every link but the wrist axis."""
    links = _robot(side).link_map
    assert set(links) == {"base", *(j.child for j in desc.joint_tree(side))}
    for name, link in links.items():
        inertial = link.inertial
        assert inertial is not None and inertial.mass > 0, name
        tensor = np.asarray(inertial.inertia)
        np.testing.assert_array_equal(tensor, tensor.T)
        moments = np.linalg.eigvalsh(tensor)
        assert moments[0] > 0 and moments[2] <= moments[0] + moments[1] + 1e-15, name
        if name == "palm_axis":
            assert not link.collisions  # its mass has no shape of its own
            continue
        assert link.collisions and all(c.geometry is not None for c in link.collisions)
    masses = {name: link.inertial.mass for name, link in links.items() if link.inertial}
    assert 1.0 < sum(masses.values()) < 1.5  # kg: the description's 1.26 and the adapter
    compiled = mujoco.MjModel.from_xml_path(str(model.model_path(side)))
    for b in range(1, compiled.nbody):  # MuJoCo's volume of the MJCF's massive geoms
        name = compiled.body(b).name
        volume = sum(_volume(compiled, g) for g in range(compiled.ngeom)
                     if compiled.geom_bodyid[g] == b and compiled.geom_contype[g] != 0)
        if volume:
            assert 300 < masses[name] / volume < 8000, name  # kg/m^3


def _volume(m: mujoco.MjModel, geom: int) -> float:
    r, h = m.geom_size[geom][0], 2 * m.geom_size[geom][1]
    kind = m.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(np.prod(2 * m.geom_size[geom]))
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return float(np.pi * r * r * h)
    assert kind == mujoco.mjtGeom.mjGEOM_CAPSULE
    return float(np.pi * r * r * h + 4 / 3 * np.pi * r ** 3)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8),
       st.sampled_from(["right", "left"]))
def test_yourdfpy_s_forward_kinematics_of_the_pads_is_the_sdk_s(
        fractions: list[float], side: desc.Side) -> None:
    """The eight actuator angles set, yourdfpy moves the coupled phalanges by the URDF's
    mimics; each pad frame, from the base and from the palm, is synergy.kinematics' to
    0.1 mm (and its axes to 1e-6)."""
    lo = np.array([desc.ACTUATOR_RANGES[a].lower for a in desc.ACTUATORS])
    hi = np.array([desc.ACTUATOR_RANGES[a].upper for a in desc.ACTUATORS])
    q = lo + np.array(fractions) * (hi - lo)
    robot = _robot(side)
    robot.update_cfg(dict(zip(desc.ACTUATORS, q, strict=True)))
    for frame in ("base", "palm"):
        poses = np.array([robot.get_transform(f"{f}_pad", frame) for f in desc.FINGERS])
        pos, rot = fingertip_frames(q, side=side, frame=frame)
        np.testing.assert_allclose(poses[:, :3, 3], pos, rtol=0, atol=1e-4)  # 0.1 mm
        np.testing.assert_allclose(poses[:, :3, :3], rot, rtol=0, atol=1e-6)


@pytest.mark.parametrize("side", model.SIDES)
def test_joint_positions_are_every_revolute_joint_as_the_urdf_s_mimics_move_it(
        side: desc.Side) -> None:
    robot = _robot(side)
    revolute = [j.name for j in robot.robot.joints if j.type == "revolute"]
    q = np.random.default_rng(7).uniform(-1.0, 1.0, (5, 8))
    for posture in q:
        positions = model.joint_positions(posture)
        assert list(positions) == revolute
        by_name = dict(zip(desc.ACTUATORS, posture, strict=True))
        assert model.joint_positions(by_name) == positions
        for name in revolute:
            mimic = robot.joint_map[name].mimic
            expected = (by_name[name] if mimic is None
                        else mimic.multiplier * by_name[mimic.joint] + mimic.offset)
            assert positions[name] == pytest.approx(expected, abs=1e-15), name
