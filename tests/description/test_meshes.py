"""Tests of ftarm.description.meshes that need no mesh file: a description shipped without its
visual meshes (a collision-only package) still loads its collision model, and the messages of
a missing mesh name the package and the way out."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run

from ftarm.arm.arm import load_arm
from ftarm.cell.collision import arm_collision_model
from ftarm.exceptions import ModelError

LINK = """<link name="{name}">
  <visual><geometry><mesh filename="{visual}"/></geometry></visual>
  <collision><origin xyz="0 0 0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision>
</link>"""
JOINT = """<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>
  <origin xyz="0 0 {z}"/><axis xyz="{axis}"/>
  <limit lower="-2.9" upper="2.9" effort="1" velocity="1"/></joint>"""


def _arm(folder: Path, visual: str) -> Path:
    parts = [LINK.format(name="base", visual=visual)]
    for i in range(1, 5):
        parent = "base" if i == 1 else f"l{i - 1}"
        axis = "0 0 1" if i % 2 else "0 1 0"
        parts += [JOINT.format(i=i, parent=parent, z=0.05 if i == 1 else 0.3, axis=axis)]
        parts += [LINK.format(name=f"l{i}", visual=visual)]
    path = folder / "nomesh.urdf"
    path.write_text(f'<robot name="nomesh">{"".join(parts)}</robot>', encoding="utf-8")
    return path


def test_a_collision_model_needs_no_visual_mesh(tmp_path: Path) -> None:
    arm = load_arm(str(_arm(tmp_path, "meshes/visual/link.stl")), task="position")
    model = arm_collision_model(arm)  # used to refuse: the visual mesh does not exist
    assert model is not None
    with pytest.raises(ModelError, match=r"does not exist.*only drawing \(ftarm show"):
        arm.kin.visual_geometry()


def test_audit_runs_and_show_names_the_way_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    urdf = str(_arm(tmp_path, "meshes/visual/link.stl"))
    status, out, err = run(
        capsys, "audit", "--urdf", urdf, "--task", "position", "--q", "0.1,0.5,0.3,0.7"
    )
    assert status == 0, err
    assert "clearance" in out  # the collisions were checked
    status, _, err = run(
        capsys,
        "show",
        "--urdf",
        urdf,
        "--task",
        "position",
        "--lock",
        "1",
        "--html",
        str(tmp_path / "x.html"),
    )
    assert status == 2
    assert_one_line_error(err)
    assert "--package or --package-dir" in err and "only drawing" in err


def test_a_mesh_of_an_unknown_package_names_the_package(tmp_path: Path) -> None:
    arm = load_arm(str(_arm(tmp_path, "package://some_description/meshes/link.stl")))
    with pytest.raises(
        ModelError, match=r"folder of package 'some_description' as `packages` some_description=DIR"
    ):
        arm.kin.visual_geometry()
