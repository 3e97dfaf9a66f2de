"""Tests of ftarm.failure.lock: a URDF with one joint fixed must move exactly like the arm with it
locked.

The check is kinematic: reload the written file with Pinocchio (through ``load_arm`` on the
file, with the other joints as the arm) and compare, at random configurations of the joints
that are left, its tip Jacobian and tip pose with the healthy arm's at the same configuration
with the locked value put back in.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run

import ftarm.failure.lock
from ftarm.arm.arm import Arm, load_arm
from ftarm.description.urdf import read_urdf
from ftarm.exceptions import InvalidInputError, JointNotFoundError, OutputError
from ftarm.failure.lock import joint_motion, locked_urdf, write_locked_urdf

TOL = 1e-9

CASES = [
    ("panda", "panda_joint4", -1.2),
    ("planar_3r", "joint2", 0.8),
    ("kinova", "j2s6s200_joint_1", 0.7),  # continuous
    ("tiago_torso_arm", "torso_lift_joint", 0.2),  # prismatic
]


def reload_locked(arm: Arm, path: Path, joint: str) -> Arm:
    """Load the written file with the remaining arm joints, other joints as in ``arm``."""
    movable = set(read_urdf(path).movable)
    assert joint not in movable
    fixed = {k: v for k, v in arm.kin.fixed.items() if k in movable}
    rest = [j for j in arm.joint_names if j != joint]
    return load_arm(str(path), tip=arm.tip, joints=rest, fixed=fixed)


def joint_elements(path: Path) -> dict[str, ET.Element]:
    return {j.get("name", ""): j for j in ET.parse(path).getroot().findall("joint")}


@pytest.mark.parametrize(("robot", "joint", "value"), CASES)
def test_locked_urdf_moves_like_the_locked_arm(tmp_path, robot: str, joint: str, value: float):
    arm = load_arm(robot)
    out = tmp_path / f"{robot}_locked.urdf"
    written = write_locked_urdf(arm, joint, value, out)
    assert Path(written) == out and out.is_file()

    reloaded = reload_locked(arm, out, joint)
    i = arm.joint_names.index(joint)
    assert reloaded.joint_names == tuple(j for j in arm.joint_names if j != joint)
    assert reloaded.n == arm.n - 1

    rng = np.random.default_rng(2024)
    lower = np.delete(arm.lower, i)
    upper = np.delete(arm.upper, i)
    for _ in range(5):
        q_rest = rng.uniform(lower, upper)
        q_full = np.insert(q_rest, i, value)
        expected = np.delete(arm.spatial_jacobian(q_full), i, axis=1)
        np.testing.assert_allclose(reloaded.spatial_jacobian(q_rest), expected, atol=TOL, rtol=0)
        R0, p0 = arm.tip_pose(q_full)
        R1, p1 = reloaded.tip_pose(q_rest)
        np.testing.assert_allclose(p1, p0, atol=TOL, rtol=0)
        np.testing.assert_allclose(R1, R0, atol=TOL, rtol=0)


@pytest.mark.parametrize(("robot", "joint", "value"), CASES)
def test_locked_urdf_only_fixes_that_joint(tmp_path, robot: str, joint: str, value: float):
    arm = load_arm(robot)
    out = write_locked_urdf(arm, joint, value, tmp_path / "locked.urdf")
    before = joint_elements(arm.kin.urdf)
    after = joint_elements(out)
    assert set(before) == set(after)
    assert before[joint].get("type") != "fixed"
    assert after[joint].get("type") == "fixed"
    for name, element in before.items():
        if name != joint:
            assert after[name].get("type") == element.get("type"), name
    assert set(read_urdf(out).movable) == set(read_urdf(arm.kin.urdf).movable) - {joint}


def test_locked_urdf_at_another_value_differs(tmp_path):
    arm = load_arm("planar_3r")
    a = reload_locked(arm, write_locked_urdf(arm, "joint2", 0.8, tmp_path / "a.urdf"), "joint2")
    b = reload_locked(arm, write_locked_urdf(arm, "joint2", -0.3, tmp_path / "b.urdf"), "joint2")
    q = np.array([0.1, 0.2])
    assert not np.allclose(a.tip_pose(q)[1], b.tip_pose(q)[1], atol=1e-6)


def test_reload_keeps_the_locked_values_of_other_joints(tmp_path):
    """The registry locks TIAGo's continuous wheels at 0 rad; a reload must agree."""
    arm = load_arm("tiago_torso_arm")
    stated = {
        "head_1_joint": 0.0,
        "head_2_joint": 0.0,
        "wheel_left_joint": 0.0,
        "wheel_right_joint": 0.0,
    }
    assert dict(arm.kin.fixed) == pytest.approx(stated, abs=1e-12)
    out = write_locked_urdf(arm, "torso_lift_joint", 0.2, tmp_path / "tiago_locked.urdf")
    reloaded = reload_locked(arm, out, "torso_lift_joint")
    assert dict(reloaded.kin.fixed) == pytest.approx(stated, abs=1e-12)


def test_joint_motion_is_a_rigid_transform():
    axis = np.array([1.0, 2.0, -2.0])
    T = joint_motion("revolute", axis, 0.9)
    R = T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(R @ (axis / 3), axis / 3, atol=1e-14)  # axis is fixed
    np.testing.assert_allclose(T[:3, 3], 0.0)
    assert math.acos((np.trace(R) - 1) / 2) == pytest.approx(0.9, abs=1e-12)
    P = joint_motion("prismatic", axis, 0.3)
    np.testing.assert_allclose(P[:3, :3], np.eye(3))
    np.testing.assert_allclose(P[:3, 3], 0.3 * axis / 3, atol=1e-15)


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


def test_unknown_joint_lists_the_joints(tmp_path):
    arm = load_arm("panda")
    with pytest.raises(JointNotFoundError) as info:
        write_locked_urdf(arm, "panda_joint9", 0.0, tmp_path / "x.urdf")
    for name in arm.joint_names:
        assert name in str(info.value)
    assert not (tmp_path / "x.urdf").exists()


def test_finger_joint_is_not_an_arm_joint():
    arm = load_arm("panda")
    with pytest.raises(JointNotFoundError):
        locked_urdf(arm, "panda_finger_joint1", 0.01)


@pytest.mark.parametrize("value", [0.0, -3.5, float("nan"), float("inf")])
def test_value_outside_limits_is_refused(tmp_path, value: float):
    arm = load_arm("panda")  # panda_joint4 lies in [-3.0718, -0.0698]
    with pytest.raises(InvalidInputError):
        write_locked_urdf(arm, "panda_joint4", value, tmp_path / "x.urdf")
    assert not list(tmp_path.iterdir())


def test_existing_output_needs_force(tmp_path):
    arm = load_arm("panda")
    out = tmp_path / "locked.urdf"
    out.write_text("keep me", encoding="utf-8")
    with pytest.raises(OutputError, match="force"):
        write_locked_urdf(arm, "panda_joint4", -1.2, out)
    assert out.read_text(encoding="utf-8") == "keep me"
    write_locked_urdf(arm, "panda_joint4", -1.2, out, force=True)
    assert out.read_text(encoding="utf-8") != "keep me"
    assert "fixed" in out.read_text(encoding="utf-8")
    reload_locked(arm, out, "panda_joint4")  # a valid URDF now
    assert sorted(p.name for p in tmp_path.iterdir()) == ["locked.urdf"]


def test_missing_output_folder(tmp_path):
    arm = load_arm("panda")
    with pytest.raises(OutputError):
        write_locked_urdf(arm, "panda_joint4", -1.2, tmp_path / "no" / "such" / "x.urdf")
    assert not (tmp_path / "no").exists()


def test_output_that_is_a_folder(tmp_path):
    arm = load_arm("panda")
    with pytest.raises(OutputError):
        write_locked_urdf(arm, "panda_joint4", -1.2, tmp_path, force=True)


def test_no_partial_file_when_building_fails(tmp_path, monkeypatch):
    arm = load_arm("panda")

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(ftarm.failure.lock, "locked_urdf", boom)
    out = tmp_path / "x.urdf"
    with pytest.raises(RuntimeError):
        write_locked_urdf(arm, "panda_joint4", -1.2, out)
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_no_partial_file_when_writing_fails(tmp_path, monkeypatch):
    """The content goes to a temporary file first; a failure while saving it leaves nothing."""
    arm = load_arm("panda")

    def fail(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", fail)
    out = tmp_path / "x.urdf"
    with pytest.raises(OutputError, match="No space left on device"):
        write_locked_urdf(arm, "panda_joint4", -1.2, out)
    assert not out.exists()
    assert not list(tmp_path.glob("*.part"))
    assert not list(tmp_path.iterdir())

    # And an existing file survives a failed forced replacement unchanged.
    out.write_text("old", encoding="utf-8")
    with pytest.raises(OutputError, match="No space left on device"):
        write_locked_urdf(arm, "panda_joint4", -1.2, out, force=True)
    assert out.read_text(encoding="utf-8") == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.urdf"]


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def test_cli_lock_then_refuse_without_force(capsys, tmp_path):
    out = tmp_path / "panda_j4.urdf"
    argv = ["lock", "panda", "--joint", "panda_joint4", "--at", "-1.2", "--out", str(out)]
    status, stdout, err = run(capsys, *argv)
    assert status == 0, err
    assert "wrote" in stdout
    assert "Traceback" not in err
    assert out.is_file()
    arm = load_arm("panda")
    reloaded = reload_locked(arm, out, "panda_joint4")
    q_rest = np.array([0.1, -0.5, 0.2, 0.3, 1.5, 0.4])
    np.testing.assert_allclose(
        reloaded.tip_pose(q_rest)[1], arm.tip_pose(np.insert(q_rest, 3, -1.2))[1], atol=TOL
    )
    content = out.read_bytes()

    status, stdout, err = run(capsys, *argv)
    assert status == 2
    assert stdout == ""
    assert_one_line_error(err)
    assert "--force" in err
    assert out.read_bytes() == content

    status, stdout, err = run(capsys, *argv, "--at", "-1.0", "--force")
    assert status == 0, err
    assert out.read_bytes() != content


@pytest.mark.parametrize(
    "extra",
    [
        ["--joint", "panda_joint9", "--at", "0"],
        ["--joint", "panda_joint4", "--at", "0.5"],
        ["--joint", "panda_joint4", "--at", "abc"],
    ],
)
def test_cli_lock_errors(capsys, tmp_path, extra):
    out = tmp_path / "x.urdf"
    status, stdout, err = run(capsys, "lock", "panda", *extra, "--out", str(out))
    assert status == 2
    assert stdout == ""
    assert_one_line_error(err)
    assert not out.exists()


def test_cli_lock_continuous_joint(capsys, tmp_path):
    out = tmp_path / "kinova_j1.urdf"
    argv = ["lock", "kinova", "--joint", "j2s6s200_joint_1", "--at", "0.7", "--out", str(out)]
    status, stdout, err = run(capsys, *argv)
    assert status == 0, err
    assert "wrote" in stdout
    assert err.strip() == ""
    arm = load_arm("kinova")
    reloaded = reload_locked(arm, out, "j2s6s200_joint_1")
    q_rest = arm.pose("ready")[1:]
    np.testing.assert_allclose(
        reloaded.tip_pose(q_rest)[1], arm.tip_pose(np.insert(q_rest, 0, 0.7))[1], atol=TOL
    )


def test_locked_panda_elsewhere_loads_audits_and_shows(tmp_path, capsys):
    """The output in another folder: its meshes are the absolute paths ftarm found, so
    ``load_arm`` and ``audit`` work there, and its meshes load with their folder named."""
    import pinocchio as pin

    from ftarm.arm.registry import get_spec
    from ftarm.audit.audit import audit_pose

    arm = load_arm("panda")
    out = tmp_path / "elsewhere" / "deeper" / "panda_locked.urdf"
    out.parent.mkdir(parents=True)
    write_locked_urdf(arm, "panda_joint4", -1.2, out)
    text = out.read_text()
    assert text.count("\n") > 50  # pretty-printed, one element a line
    meshes = [m.get("filename") for m in ET.fromstring(text.encode()).iter("mesh")]
    assert meshes and all(Path(m).is_absolute() and Path(m).is_file() for m in meshes)
    original = arm.kin.visual_geometry()  # its paths are those ftarm's resolver checked
    assert set(meshes) >= {g.meshPath for g in original.geometryObjects}
    locked = load_arm(out, tip=arm.tip, joints=[j for j in arm.joint_names if j != "panda_joint4"])
    q = locked.pose("middle")
    assert np.isfinite(audit_pose(locked, q).measures.locked_sigma_min).all()
    status, _, err = run(capsys, "audit", "--urdf", str(out), "--tip", arm.tip)
    assert status == 2 and "--package-dir" in err  # the mesh rule: name the mesh folder
    root = str(get_spec("panda").package_dirs[0])
    given = ("--tip", arm.tip, "--package-dir", root)
    status, _, err = run(capsys, "audit", "--urdf", str(out), *given)
    assert status == 0, err
    shown = load_arm(out, tip=arm.tip, package_dirs=get_spec("panda").package_dirs)
    assert shown.kin.geometry_model(pin.GeometryType.VISUAL).ngeoms == original.ngeoms


def _mimic_urdf(multiplier: str, offset: str) -> str:
    """A planar 3R whose third joint follows the second (``<mimic>``), with a transmission,
    and a gazebo block that a locked file must keep."""
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
        f'<origin xyz="{0.3 if i > 1 else 0} 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
        + (f'<mimic joint="j2" multiplier="{multiplier}" offset="{offset}"/>' if i == 3 else "")
        + "</joint>"
        for i in (1, 2, 3)
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(4))
    extra = (
        '<transmission name="t2"><type>transmission_interface/SimpleTransmission</type>'
        '<joint name="j2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
        '<actuator name="m2"><mechanicalReduction>50</mechanicalReduction></actuator>'
        "</transmission>"
        '<gazebo reference="l2"><material>Gazebo/Grey</material></gazebo>'
    )
    return f'<?xml version="1.0"?><robot name="mim">{links}{joints}{extra}</robot>'


@pytest.mark.parametrize(
    ("multiplier", "offset", "follower"),
    [("0", "0.5", 0.5), ("0.0", "-0.25", -0.25), ("2", "0.1", 2 * 0.3 + 0.1), ("-1", "0", -0.3)],
)
def test_mimic_follower_frozen_by_its_law(
    tmp_path: Path, multiplier: str, offset: str, follower: float
) -> None:
    """j3 = multiplier * j2 + offset, with j2 locked at 0.3; a multiplier of 0 freezes j3 at
    its offset (it used to be read as 1)."""
    path = tmp_path / "mim.urdf"
    path.write_text(_mimic_urdf(multiplier, offset))
    arm = load_arm(path, joints=["j1", "j2"], task="planar")
    root = ET.fromstring(locked_urdf(arm, "j2", 0.3))
    j3 = root.find("joint[@name='j3']")
    assert j3 is not None and j3.get("type") == "fixed" and j3.find("mimic") is None
    origin = j3.find("origin")
    assert origin is not None
    yaw = float(str(origin.get("rpy")).split()[2])
    assert math.isclose(yaw, follower, abs_tol=1e-12), (yaw, follower)


def test_lock_keeps_transmissions_and_gazebo(tmp_path: Path) -> None:
    path = tmp_path / "mim.urdf"
    path.write_text(_mimic_urdf("1", "0"))
    arm = load_arm(path, joints=["j1", "j2"], task="planar")
    text = locked_urdf(arm, "j1", 0.2)
    root = ET.fromstring(text)
    reduction = root.find("transmission/actuator/mechanicalReduction")
    assert reduction is not None and reduction.text == "50"
    assert root.find("transmission/joint/hardwareInterface") is not None
    material = root.find("gazebo[@reference='l2']/material")
    assert material is not None and material.text == "Gazebo/Grey"
    j1 = root.find("joint[@name='j1']")
    assert j1 is not None and j1.get("type") == "fixed"
    assert j1.find("axis") is None and j1.find("limit") is None
