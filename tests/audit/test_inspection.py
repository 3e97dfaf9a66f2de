"""Tests of ftarm.audit.inspection and ``ftarm inspect``: the first look at an arm.

The numbers are recomputed independently: the suggested pose's worst case by one SVD per
locked column, the reach against the tip's distance at random poses (the chain of joint
origins is never shorter), the joints against the URDF text itself.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import run, run_json

from ftarm import load_arm
from ftarm.arm.registry import get_spec
from ftarm.audit.inspection import POSE_MARGIN, inspect_robot, suggest_pose
from ftarm.cell.collision import arm_collision_model
from ftarm.viewer.joints import full_configuration

BRANCHED = """<?xml version="1.0"?>
<robot name="branchy" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="side" default="left"/>
  <xacro:arg name="reach" default=""/>
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="hand"/><link name="finger_a"/><link name="finger_b"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1.5"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1.5"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="2"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="2"/></joint>
  <joint name="wrist" type="revolute"><parent link="l4"/><child link="hand"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="3"/></joint>
  <joint name="fa" type="prismatic"><parent link="hand"/><child link="finger_a"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="0.2"/></joint>
  <joint name="fb" type="prismatic"><parent link="hand"/><child link="finger_b"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="1" velocity="0.2"/></joint>
</robot>
"""


def test_registry_panda_joints_match_its_urdf() -> None:
    found = inspect_robot("panda")
    arm = load_arm("panda")
    assert found.chain == arm.joint_names and found.tip == "panda_hand_tcp"
    root = ET.parse(get_spec("panda").urdf).getroot()
    movable = {j.get("name"): j for j in root.iter("joint") if j.get("type") not in ("fixed", None)}
    listed = {j.name: j for j in found.joints}
    assert set(listed) == {name for name in movable if name is not None}
    for name, joint in movable.items():
        limit = joint.find("limit")
        assert limit is not None
        info = listed[str(name)]
        assert info.lower == pytest.approx(float(limit.get("lower", 0)))
        assert info.upper == pytest.approx(float(limit.get("upper", 0)))
        assert info.velocity == pytest.approx(float(limit.get("velocity", 0)))
        assert info.kind == joint.get("type") and info.in_chain == (name in arm.joint_names)
    assert "panda_hand_tcp" in found.tips[:3]
    assert found.collision_geometry and found.srdf is not None and found.dead_end is None


def test_the_suggested_pose_is_inside_the_margins_and_its_worst_case_is_true() -> None:
    found = inspect_robot("panda")
    arm = load_arm("panda")
    q = found.nominal
    span = arm.upper - arm.lower
    assert np.all(q >= arm.lower + POSE_MARGIN * span - 1e-12)
    assert np.all(q <= arm.upper - POSE_MARGIN * span + 1e-12)
    J = arm.jacobian(q)
    locked = [np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[-1] for f in range(7)]
    assert found.nominal_worst_case == pytest.approx(min(locked), rel=1e-9)
    assert found.nominal_worst_case > 0.01  # non-singular after any one failure


def test_the_reach_bounds_the_tip_distance_at_random_poses(rng: np.random.Generator) -> None:
    found = inspect_robot("panda")
    arm = load_arm("panda")
    first = found.joints[0].name
    assert first == arm.joint_names[0]
    model = arm.kin.full_model
    data = model.createData()
    for q in arm.sample(64, seed=3):
        pin.forwardKinematics(model, data, full_configuration(arm, q))
        origin = data.oMi[model.getJointId(first)].translation
        tip = arm.tip_pose(q)[1]
        assert np.linalg.norm(tip - origin) <= found.reach + 1e-9
    assert found.suggested_length == pytest.approx(found.reach / 2, rel=0.02)


def test_a_branched_xacro_gets_a_tool_like_tip_and_its_arguments(tmp_path: Path) -> None:
    path = tmp_path / "branchy.urdf.xacro"
    path.write_text(BRANCHED)
    found = inspect_robot(path)
    assert found.tip == "hand" and "tool point" in found.tip_note
    assert found.chain == ("j1", "j2", "j3", "j4", "wrist")
    assert dict(found.xacro_args) == {"side": "left", "reach": ""}
    kinds = {j.name: (j.kind, j.unit) for j in found.joints}
    assert kinds["fa"] == ("prismatic", "m") and kinds["j1"] == ("revolute", "rad")
    assert not found.collision_geometry  # no <collision> elements: collisions not checked


@pytest.mark.parametrize("name", ["tiago_torso_arm", "ur10"])
def test_the_suggested_pose_is_clear_where_the_best_drawn_one_is_not(name: str) -> None:
    # The best of the poses drawn puts TIAGo's first arm link into its torso column and the
    # UR10's upper arm through its table; the suggestion is the best pose clear of both.
    found = inspect_robot(name)
    arm = load_arm(name, task=found.task)
    model = arm_collision_model(arm)
    unchecked = suggest_pose(arm)[0]
    assert model.check(unchecked).min_distance < 0.01  # what the old suggestion was
    exact = model.check(found.nominal)  # the exact meshes, not the hulls the choice used
    assert exact.min_distance >= 0.01 and not exact.in_collision
    assert found.nominal_clearance.startswith("clear of the arm's links and its cell")
    assert f"{name} default cell" in found.nominal_clearance


def test_without_collision_geometry_the_suggested_pose_is_not_called_clear(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "branchy.urdf.xacro"
    path.write_text(BRANCHED)
    assert inspect_robot(path).nominal_clearance == "not checked: no collision geometry"
    status, out, _ = run(capsys, "inspect", "--urdf", str(path))
    assert status == 0 and "\n  not checked: no collision geometry\n" in out


def test_a_dead_end_suggests_the_position_task_and_its_commands_run(
    capsys: pytest.CaptureFixture[str],
) -> None:
    found = inspect_robot("ur5")
    assert found.dead_end is not None and "--task position" in found.dead_end
    assert found.task == "position" and found.nominal_worst_case > 0
    audit = found.commands[0]
    assert audit.startswith("ftarm audit ur5 --task position --q ")
    assert all("--task position" in command for command in found.commands)  # show too
    result = run_json(capsys, *audit.split()[1:], "--json")
    assert result["worst_case"] == pytest.approx(found.nominal_worst_case, abs=1e-3)


def test_cli_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "inspect", "srs_7r")
    assert code == 0, err
    assert "structurally intolerant" in out and "next:" in out
    assert "collisions: not checked" in out
    payload = run_json(capsys, "inspect", "panda", "--json")
    assert payload["chain"][0] == "panda_joint1" and payload["reach"] > 0.9
    assert json.dumps(payload)  # plain JSON
    code, out, err = run(capsys, "inspect")
    assert code == 2 and "give a ROBOT name" in err


def test_the_commands_load_the_arm_as_it_was_inspected(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A tool, packages and a task given to inspect reach its suggested commands, at the
    description's tip (not the tool's frame, which --tool makes again)."""
    import shlex
    import shutil

    spec = get_spec("panda")
    copy = tmp_path / "my arm.urdf"  # a space: the commands quote the path
    shutil.copy(spec.urdf, copy)
    found = inspect_robot(
        str(copy),
        tip="panda_hand_tcp",
        task="position",
        tool=(0, 0, 0.1),
        packages={"example-robot-data": Path(spec.package_dirs[0]) / "example-robot-data"},
    )
    audit = found.commands[0]
    assert "--tool 0,0,0.1" in audit and "--task position" in audit
    assert "--tip panda_hand_tcp" in audit and "ftarm_tool" not in audit
    argv = shlex.split(audit)[1:]
    assert argv[argv.index("--package") + 1].startswith("example-robot-data=")
    result = run_json(capsys, *argv, "--json")
    assert result["tip"] == "ftarm_tool"
    assert result["worst_case"] == pytest.approx(found.nominal_worst_case, abs=1e-3)


@pytest.mark.parametrize(
    "namespace",
    ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro", "http://wiki.ros.org/xacro"],
)
def test_xacro_arguments_are_found_under_each_namespace_xacro_accepts(
    tmp_path: Path, namespace: str
) -> None:
    """Files in the wild spell xacro's namespace three ways (rtb-data's vx300s, irb140, iiwa)."""
    path = tmp_path / "branchy.urdf.xacro"
    path.write_text(BRANCHED.replace("http://www.ros.org/wiki/xacro", namespace))
    assert dict(inspect_robot(path).xacro_args) == {"side": "left", "reach": ""}
