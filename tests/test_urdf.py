"""The shipped URDF: what the description generates, loaded by MuJoCo, with the SDK's kinematics."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handsim import model
from rh8d import description as desc
from synergy.kinematics import fingertip_frames


@cache
def _urdf(side: desc.Side) -> ET.Element:
    return ET.parse(model.urdf_path(side)).getroot()


@cache
def _loaded(side: desc.Side) -> mujoco.MjModel:
    """The shipped URDF as MuJoCo's own URDF parser compiles it."""
    return mujoco.MjModel.from_xml_path(str(model.urdf_path(side)))


def _mimics(side: desc.Side) -> dict[str, tuple[str, float, float]]:
    """Each mimic joint of the URDF: the joint it follows, multiplier and offset."""
    out = {}
    for joint in _urdf(side).iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            out[joint.get("name", "")] = (mimic.get("joint", ""),
                                          float(mimic.get("multiplier", "1")),
                                          float(mimic.get("offset", "0")))
    return out


def _tensor(m: mujoco.MjModel, body: int) -> np.ndarray:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body_iquat[body])
    r = rot.reshape(3, 3)
    return np.asarray(r @ np.diag(m.body_inertia[body]) @ r.T)


@pytest.mark.parametrize("side", model.SIDES)
def test_the_shipped_urdf_is_what_the_description_generates(side: desc.Side) -> None:
    path = model.urdf_path(side)
    assert path.read_bytes() == model.hand_urdf(side).encode(), (
        f"{path} is out of date with rh8d.description: run {model.WRITE_COMMAND}")
    assert _urdf(side).get("name") == f"rh8d_{side}"


@pytest.mark.parametrize("side", model.SIDES)
def test_the_urdf_names_the_actuated_joints_as_the_sdk_and_couples_the_rest(
        side: desc.Side) -> None:
    joints = {j.get("name"): j for j in _urdf(side).iter("joint")}
    mimics = _mimics(side)
    free = [name for name, j in joints.items() if j.get("type") == "revolute"
            and name not in mimics]
    assert free == list(desc.ACTUATORS)
    expected = {}
    for finger in desc.FINGERS:
        actuator = desc.FLEXION_ACTUATOR[finger]
        coupling = desc.THUMB_COUPLING if finger == "thumb" else desc.FINGER_COUPLING
        for part, ratio in zip(("proximal", "medial", "distal"), coupling, strict=True):
            if f"{finger}_{part}" != model.ACTUATED_JOINTS[desc.ACTUATORS.index(actuator)]:
                expected[f"{finger}_{part}"] = (actuator, ratio, 0.0)
    assert mimics == expected
    loaded = _loaded(side)  # MuJoCo turns each mimic into a joint equality
    equalities = {loaded.joint(loaded.eq_obj1id[i]).name: (
        loaded.joint(loaded.eq_obj2id[i]).name, float(loaded.eq_data[i][1]),
        float(loaded.eq_data[i][0])) for i in range(loaded.neq)}
    assert equalities == expected
    pads = {str(name): j for name, j in joints.items() if j.get("type") == "fixed"}
    assert sorted(pads) == sorted(f"{f}_pad" for f in desc.FINGERS)
    for finger in desc.FINGERS:
        child = pads[f"{finger}_pad"].find("child")
        assert child is not None and child.get("link") == f"{finger}_pad"


@pytest.mark.parametrize("side", model.SIDES)
def test_the_urdf_joint_limits_are_the_description_s(side: desc.Side) -> None:
    limits = {}
    for joint in _urdf(side).iter("joint"):
        limit = joint.find("limit")
        if limit is not None:
            limits[joint.get("name", "")] = (float(limit.get("lower", "nan")),
                                         float(limit.get("upper", "nan")))
            assert float(limit.get("effort", "0")) > 0 and float(limit.get("velocity", "0")) > 0
    tree = {model.urdf_joint_name(j.name): (j.lower, j.upper)
            for j in desc.joint_tree(side) if j.axis is not None}
    assert limits == tree
    for name in desc.ACTUATORS:
        rng = desc.ACTUATOR_RANGES[name]
        assert limits[name] == (rng.lower, rng.upper)
    loaded = _loaded(side)
    for name, (lower, upper) in limits.items():
        np.testing.assert_array_equal(loaded.joint(name).range, (lower, upper))


@pytest.mark.parametrize("side", model.SIDES)
def test_the_urdf_masses_and_inertias_are_the_mjcf_s_and_sum_to_the_description_s(
        side: desc.Side) -> None:
    m = desc.LINK_MASS
    per_finger = m["finger_proximal"] + m["finger_medial"] + m["distal"] + m["pad"]
    thumb = m["thumb_base"] + m["thumb_proximal"] + m["thumb_medial"] + m["distal"] + m["pad"]
    hand = m["forearm"] + m["palm_axis"] + m["palm"] + thumb + 4 * per_finger
    masses = [float(e.get("value", "nan")) for e in _urdf(side).iter("mass")]
    assert len(masses) == len(list(_urdf(side).iter("link")))
    assert math.fsum(masses) == pytest.approx(hand + model.FLANGE_ADAPTER[0], abs=1e-12)
    urdf, mjcf = _loaded(side), mujoco.MjModel.from_xml_path(str(model.model_path(side)))
    for b in range(1, mjcf.nbody):
        name = mjcf.body(b).name
        u = urdf.body(name).id
        assert urdf.body_mass[u] == pytest.approx(mjcf.body_mass[b], abs=1e-12), name
        np.testing.assert_allclose(urdf.body_ipos[u], mjcf.body_ipos[b], atol=1e-9)
        np.testing.assert_allclose(_tensor(urdf, u), _tensor(mjcf, b), rtol=1e-6, atol=1e-13)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8),
       st.sampled_from(["right", "left"]))
def test_the_urdf_pad_frames_are_the_sdk_s_forward_kinematics(
        fractions: list[float], side: desc.Side) -> None:
    lo = np.array([desc.ACTUATOR_RANGES[a].lower for a in desc.ACTUATORS])
    hi = np.array([desc.ACTUATOR_RANGES[a].upper for a in desc.ACTUATORS])
    q = lo + np.array(fractions) * (hi - lo)
    loaded = _loaded(side)
    data = mujoco.MjData(loaded)
    angle = dict(zip(desc.ACTUATORS, q, strict=True))
    for name, (leader, multiplier, offset) in _mimics(side).items():  # MuJoCo's FK ignores them
        angle[name] = multiplier * angle[leader] + offset
    assert len(angle) == loaded.njnt
    for name, value in angle.items():
        data.qpos[loaded.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(loaded, data)
    pos = np.array([data.body(f"{f}_pad").xpos for f in desc.FINGERS])
    rot = np.array([data.body(f"{f}_pad").xmat.reshape(3, 3) for f in desc.FINGERS])
    fk_pos, fk_rot = fingertip_frames(q, side=side, frame="base")
    np.testing.assert_allclose(pos, fk_pos, atol=1e-4)  # 0.1 mm
    np.testing.assert_allclose(rot, fk_rot, atol=1e-6)


def test_the_model_command_checks_and_rewrites_the_urdf_files(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(model, "MODELS_DIR", tmp_path / "models")
    assert model.main(["--write"]) == 0
    assert model.urdf_path("right").read_text() == model.hand_urdf("right")
    model.urdf_path("right").write_text(model.hand_urdf("right").replace('"0.008"', '"0.009"'))
    capsys.readouterr()
    assert model.main(["--check"]) == 1
    err = capsys.readouterr().err
    assert "rh8d_right.urdf" in err and "rh8d_left.urdf" not in err and ".xml" not in err
    model.urdf_path("left").unlink()
    model.main(["--check"])
    assert "rh8d_left.urdf" in capsys.readouterr().err


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["sphere", "box", "cylinder", "capsule"]), st.floats(0.001, 2.0),
       st.lists(st.floats(0.002, 0.2), min_size=3, max_size=3),
       st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
           lambda v: float(np.linalg.norm(v)) > 0.1))
def test_solid_inertia_is_what_mujoco_computes_from_the_geom(
        kind: str, mass: float, dims: list[float], axis: list[float]) -> None:
    """The URDF's inertias come from model.solid_inertia, no MuJoCo needed: for each shape
    the writers use, its tensor is the one MuJoCo computes for the same geom and mass."""
    a = np.asarray(axis) / np.linalg.norm(axis)
    if kind == "sphere":
        geom, args = f'size="{dims[0]!r}"', (dims[0],)
    elif kind == "box":
        geom, args = f'size="{dims[0]!r} {dims[1]!r} {dims[2]!r}"', tuple(dims)
    else:
        ends = " ".join(repr(float(v)) for v in (*(-a * dims[1] / 2), *(a * dims[1] / 2)))
        geom, args = f'size="{dims[0]!r}" fromto="{ends}"', (dims[0], dims[1])
    compiled = mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><body><freejoint/><geom type="{kind}" mass="{mass!r}" {geom}/>'
        "</body></worldbody></mujoco>")
    expected = _tensor(compiled, 1)
    tensor = model.solid_inertia(kind, mass, args, axis=a)
    np.testing.assert_allclose(tensor, expected, rtol=1e-9, atol=1e-12 * float(np.trace(expected)))
