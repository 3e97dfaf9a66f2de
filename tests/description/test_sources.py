"""Tests of the ways in: a Pinocchio model or RobotWrapper, xacro files, MJCF files.

Each way in must give the same arm as the equivalent URDF: the same joints, Jacobians and
fault-tolerance measures at seeded random poses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import run, run_json

from ftarm import Arm, fault_tolerance, load_arm
from ftarm.arm.registry import get_spec
from ftarm.exceptions import FrameNotFoundError, InvalidInputError, ModelError

# A spatial 3R arm: j1 about z, j2 about z after a quarter turn about x, j3 about y.
URDF = """<?xml version="1.0"?>
<robot name="arm3">
  <link name="world"/><link name="link1"/><link name="link2"/><link name="link3"/>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0.25 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="link3"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>
"""

# The same arm in xacro: one macro for a revolute joint, the last link's length an argument.
XACRO = """<?xml version="1.0"?>
<robot name="arm3" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="reach" default="0.5"/>
  <xacro:property name="reach" value="$(arg reach)"/>
  <xacro:macro name="rev" params="name parent child xyz rpy:='0 0 0' axis lo hi">
    <link name="${child}"/>
    <joint name="${name}" type="revolute"><parent link="${parent}"/><child link="${child}"/>
      <origin xyz="${xyz}" rpy="${rpy}"/><axis xyz="${axis}"/>
      <limit lower="${lo}" upper="${hi}" effort="1" velocity="1"/></joint>
  </xacro:macro>
  <link name="world"/>
  <xacro:rev name="j1" parent="world" child="link1" xyz="0 0 0.1" axis="0 0 1" lo="-2.5" hi="2.5"/>
  <xacro:rev name="j2" parent="link1" child="link2" xyz="0 0 0.3" rpy="${pi/2} 0 0"
             axis="0 0 1" lo="-2" hi="2"/>
  <xacro:rev name="j3" parent="link2" child="link3" xyz="0.25 0 0" axis="0 1 0" lo="-1.5" hi="1.5"/>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="link3"/><child link="tip"/>
    <origin xyz="${reach} 0 0"/></joint>
</robot>
"""

MJCF = """<mujoco model="arm3">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2.5 2.5" limited="true"/>
      <geom type="capsule" size="0.02" fromto="0 0 0 0 0 0.3"/>
      <body name="link2" pos="0 0 0.3" quat="0.7071067811865476 0.7071067811865476 0 0">
        <joint name="j2" type="hinge" axis="0 0 1" range="-2 2" limited="true"/>
        <geom type="capsule" size="0.02" fromto="0 0 0 0.25 0 0"/>
        <body name="link3" pos="0.25 0 0">
          <joint name="j3" type="hinge" axis="0 1 0" range="-1.5 1.5" limited="true"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0.2 0 0"/>
          <body name="tip" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def assert_same_arm(a: Arm, b: Arm, seed: int = 0, count: int = 8) -> None:
    """Same joints, limits, Jacobians and fault-tolerance measures at seeded random poses."""
    assert a.joint_names == b.joint_names
    np.testing.assert_allclose(a.lower, b.lower, atol=1e-12)
    np.testing.assert_allclose(a.upper, b.upper, atol=1e-12)
    rng = np.random.default_rng(seed)
    Q = rng.uniform(a.lower, a.upper, size=(count, a.n))
    np.testing.assert_allclose(a.jacobians(Q), b.jacobians(Q), atol=1e-12)
    for q in Q[:3]:
        np.testing.assert_allclose(a.jacobian(q), b.jacobian(q), atol=1e-12)
    fa, fb = fault_tolerance(a.jacobians(Q)), fault_tolerance(b.jacobians(Q))
    np.testing.assert_allclose(fa.locked_sigma_min, fb.locked_sigma_min, atol=1e-12)
    np.testing.assert_allclose(fa.worst_case, fb.worst_case, atol=1e-12)
    np.testing.assert_array_equal(fa.critical_joint, fb.critical_joint)


# --------------------------------------------------------------------------------------------
# Arm.from_pinocchio
# --------------------------------------------------------------------------------------------


def test_from_pinocchio_panda_model_gives_the_registry_panda() -> None:
    spec = get_spec("panda")
    model = pin.buildModelFromUrdf(str(spec.urdf))
    arm = Arm.from_pinocchio(model, "panda_hand_tcp", task="pose", length=0.5)
    reg = load_arm("panda")
    assert arm.kin.format == "pinocchio" and arm.kin.urdf is None
    assert dict(arm.kin.fixed) == pytest.approx(dict(reg.kin.fixed))
    assert_same_arm(arm, reg)
    q = reg.pose("ready")
    assert float(fault_tolerance(arm.jacobian(q)).worst_case) == pytest.approx(
        float(fault_tolerance(reg.jacobian(q)).worst_case), abs=1e-12
    )
    model.lowerPositionLimit[:] = 0.0  # the caller's model is copied, never shared
    np.testing.assert_array_equal(arm.lower, reg.lower)


def test_from_pinocchio_robot_wrapper_takes_its_geometry() -> None:
    spec = get_spec("panda")
    robot = pin.RobotWrapper.BuildFromURDF(
        str(spec.urdf), package_dirs=[str(p) for p in spec.package_dirs]
    )
    arm = Arm.from_pinocchio(robot, "panda_hand_tcp", joints=load_arm("panda").joint_names)
    assert_same_arm(arm, load_arm("panda"))
    assert arm.kin.visual_geometry() is robot.visual_model


def test_from_pinocchio_options(tmp_path: Path) -> None:
    model = pin.buildModelFromXML(URDF)
    arm = Arm.from_pinocchio(
        model, joints=["j1", "j3"], fixed={"j2": 0.4}, task="position", name="mine",
        poses={"home": [0.1, 0.2]},
    )  # fmt: skip
    assert (arm.name, arm.tip, arm.joint_names, arm.m) == ("mine", "tip", ("j1", "j3"), 3)
    assert dict(arm.kin.fixed) == {"j2": 0.4}
    np.testing.assert_array_equal(arm.pose("home"), [0.1, 0.2])
    whole = Arm.from_pinocchio(model, task="position")
    np.testing.assert_allclose(
        arm.jacobian([0.1, 0.2]), whole.jacobian([0.1, 0.4, 0.2])[:, [0, 2]], atol=1e-14
    )
    with pytest.raises(ModelError, match="without geometry"):
        arm.kin.visual_geometry()
    with pytest.raises(FrameNotFoundError, match="did you mean 'tip'"):
        Arm.from_pinocchio(model, "tipp")
    with pytest.raises(InvalidInputError, match=r"pin\.Model or a pin\.RobotWrapper"):
        Arm.from_pinocchio("arm.urdf")  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# xacro
# --------------------------------------------------------------------------------------------


def test_xacro_with_macro_and_argument_matches_its_urdf(tmp_path: Path) -> None:
    urdf = load_arm(_write(tmp_path, "arm3.urdf", URDF))
    path = _write(tmp_path, "arm3.urdf.xacro", XACRO)
    arm = load_arm(path, xacro_args={"reach": "0.2"})
    assert (arm.name, arm.kin.format, arm.tip) == ("arm3", "xacro", "tip")
    assert_same_arm(arm, urdf)
    # the argument matters: its default puts the tip elsewhere
    longer = load_arm(path)
    _, p_long = longer.tip_pose(np.zeros(3))
    _, p = arm.tip_pose(np.zeros(3))
    assert float(np.linalg.norm(p_long - p)) == pytest.approx(0.3, abs=1e-12)


def test_xacro_errors_are_one_clear_line(tmp_path: Path) -> None:
    bad = _write(tmp_path, "bad.xacro", XACRO.replace("${reach}", "${nowhere}"))
    with pytest.raises(ModelError, match=r"xacro cannot expand bad\.xacro.*nowhere"):
        load_arm(bad)
    with pytest.raises(ModelError, match="does not exist"):
        load_arm(tmp_path / "missing.xacro")
    with pytest.raises(ModelError, match="not a xacro file"):
        load_arm(_write(tmp_path, "arm3.urdf", URDF), xacro_args={"reach": "1"})
    entity = '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/hostname">]>'
    with pytest.raises(ModelError, match="DOCTYPE"):
        load_arm(_write(tmp_path, "ent.xacro", entity + XACRO.split("?>", 1)[1]))


def test_cli_xacro_and_mjcf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    xacro_file = _write(tmp_path, "arm3.urdf.xacro", XACRO)
    mjcf = _write(tmp_path, "arm3.xml", MJCF)
    urdf = _write(tmp_path, "arm3.urdf", URDF)
    q = ["--q", "0.3,-0.4,0.5", "--task", "x,z", "--json"]
    ref = run_json(capsys, "audit", "--urdf", str(urdf), *q)
    via_xacro = run_json(
        capsys, "audit", "--urdf", str(xacro_file), "--xacro-arg", "reach:=0.2", *q
    )
    via_mjcf = run_json(capsys, "audit", "--mjcf", str(mjcf), "--tip", "tip", *q)
    for other in (via_xacro, via_mjcf):
        assert other["robot"] == "arm3"
        np.testing.assert_allclose(other["jacobian"], ref["jacobian"], atol=1e-12)
        np.testing.assert_allclose(other["locked_sigma_min"], ref["locked_sigma_min"], atol=1e-12)
    code, _, err = run(capsys, "audit", "--urdf", str(xacro_file), "--xacro-arg", "reach")
    assert code == 2 and "NAME:=VALUE" in err
    code, _, err = run(capsys, "audit", "--urdf", str(urdf), "--mjcf", str(mjcf))
    assert code == 2 and "--mjcf PATH, not both" in err


# --------------------------------------------------------------------------------------------
# MJCF
# --------------------------------------------------------------------------------------------


def test_mjcf_matches_its_urdf(tmp_path: Path) -> None:
    urdf = load_arm(_write(tmp_path, "arm3.urdf", URDF))
    arm = load_arm(_write(tmp_path, "arm3.xml", MJCF), format="mjcf", tip="tip")
    assert arm.kin.format == "mjcf" and arm.kin.xml is None
    assert_same_arm(arm, urdf, seed=1)
    geometry = arm.kin.visual_geometry()
    assert geometry.ngeoms == 3


def test_mjcf_errors(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="no <mujoco> element"):
        load_arm(_write(tmp_path, "arm3.urdf", URDF), format="mjcf")
    with pytest.raises(ModelError, match="does not exist"):
        load_arm(tmp_path / "none.xml", format="mjcf")
    with pytest.raises(ModelError, match="unknown description format"):
        load_arm(tmp_path / "none.xml", format="sdf")


@pytest.mark.parametrize("form", ["$(env FTARM_TEST_LINK)", "$(optenv FTARM_TEST_LINK other)"])
def test_environment_values_are_named_where_they_are_copied(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    form: str,
) -> None:
    """A xacro that copies an environment variable's value into the description names the
    variable: a note on stderr, and a comment in the locked URDF that carries the value."""
    monkeypatch.setenv("FTARM_TEST_LINK", "envlink")
    text = XACRO.replace('child="link3"', f'child="{form}"').replace(
        '<parent link="link3"/>', f'<parent link="{form}"/>'
    )
    path = _write(tmp_path, f"env{len(form)}.urdf.xacro", text)
    out = tmp_path / "locked.urdf"
    status, _, err = run(
        capsys, "lock", "--urdf", str(path), "--joint", "j1", "--at", "0", "--out", str(out)
    )
    assert status == 0, err
    assert "environment variables FTARM_TEST_LINK" in err
    locked = out.read_text()
    assert 'name="envlink"' in locked
    assert "<!-- ftarm: " in locked and "environment variables FTARM_TEST_LINK" in locked
    plain = _write(tmp_path, "plain.urdf.xacro", XACRO)
    assert not any("environment" in n for n in load_arm(plain).notes)
