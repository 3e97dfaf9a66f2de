"""Tests of ftarm.cell.misplaced: collision meshes far from their links are named (rtb-data's
IRB140 ships its meshes in the world frame of a larger robot, metres from their links)."""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin
import pytest
from cli_helpers import run

from ftarm.arm.arm import load_arm
from ftarm.cell.collision import arm_collision_model
from ftarm.cell.misplaced import misplaced_meshes, robot_size

LINK = """<link name="{name}"><collision><origin xyz="{xyz}"/>
  <geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>"""
JOINT = """<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>
  <origin xyz="0 0 {z}"/><axis xyz="{axis}"/>
  <limit lower="-2.9" upper="2.9" effort="1" velocity="1"/></joint>"""


def _arm(folder: Path, far: str) -> Path:
    """A 4-joint arm of 0.95 m; link ``far``'s collision box is 3 m up from its frame."""
    parts = [LINK.format(name="base", xyz="0 0 0.02")]
    for i in range(1, 5):
        parent = "base" if i == 1 else f"l{i - 1}"
        axis = "0 0 1" if i % 2 else "0 1 0"
        parts.append(JOINT.format(i=i, parent=parent, z=0.05 if i == 1 else 0.3, axis=axis))
        parts.append(LINK.format(name=f"l{i}", xyz="0 0 3.0" if f"l{i}" == far else "0 0 0.15"))
    path = folder / "far.urdf"
    path.write_text(f'<robot name="far">{"".join(parts)}</robot>', encoding="utf-8")
    return path


def test_a_mesh_far_from_its_link_is_named(tmp_path: Path) -> None:
    arm = load_arm(str(_arm(tmp_path, "l3")), task="position")
    geom = arm.kin.geometry_model(pin.GeometryType.COLLISION)
    assert robot_size(arm.kin.full_model) == pytest.approx(0.95)
    text = misplaced_meshes(arm.kin.full_model, geom)
    assert text is not None and "l3 (its box, 2.85 m)" in text and "l2" not in text
    assert arm_collision_model(arm).misplaced == text
    healthy = load_arm(str(_arm(tmp_path, "none")), task="position")
    assert arm_collision_model(healthy).misplaced is None


@pytest.mark.parametrize("name", ["panda", "z1", "baxter_left_arm", "so101"])
def test_registry_arms_have_no_misplaced_mesh(name: str) -> None:
    """The largest ratios of the registry (z1 0.35, baxter's sonar ring and so101 0.2)."""
    arm = load_arm(name)
    geom = arm.kin.geometry_model(pin.GeometryType.COLLISION)
    assert misplaced_meshes(arm.kin.full_model, geom) is None


def test_audit_and_inspect_warn(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = str(_arm(tmp_path, "l3"))
    status, out, err = run(
        capsys, "audit", "--urdf", urdf, "--task", "position", "--q", "0.1,0.5,0.3,0.7"
    )
    assert status == 0, err
    assert "warning: collision meshes lie farther from their links' frames" in out
    status, out, err = run(capsys, "inspect", "--urdf", urdf)
    assert status == 0, err
    assert "warning: collision meshes lie farther" in out and "l3 (its box" in out
