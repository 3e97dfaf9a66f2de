"""The cell on the command line: optimize's clearance keys, audit and show, and bad input."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run, run_json

SELF_COLLIDING = [0.737, -0.303, 1.314, -2.939, 0.172, 1.034, 1.145]  # link 1 meets a finger

CELL_KEYS = {
    "min_distance",
    "closest_pair",
    "witness_points",
    "limit_margin",
    "tip_position",
    "clearance_check",
    "constraints",
}


def test_optimize_reports_the_cell(capsys, tmp_path: Path) -> None:
    payload = run_json(
        capsys,
        *("optimize", "panda", "--effort", "0.05", "--clearance", "0.02", "--limit-margin"),
        *("0.1", "--out", str(tmp_path), "--json"),
    )
    assert set(payload) >= CELL_KEYS
    assert {"q", "value", "confirmed_value", "convergence", "worst_case"} <= set(payload)
    assert payload["min_distance"] >= 0.02 and payload["limit_margin"] >= 0.1 - 1e-12
    assert payload["clearance_check"] == {
        "geometry": "mesh",
        "clearance": 0.02,
        "min_distance": payload["min_distance"],
        "hull_min_distance": payload["clearance_check"]["hull_min_distance"],
        "clear": True,
    }
    info = payload["constraints"]
    assert info["pair_source"] == "srdf" and info["cell"]["source"] == "panda default cell"
    assert (tmp_path / "panda_best_pose.json").exists()


def test_optimize_text_and_no_collisions(capsys) -> None:
    status, out, err = run(capsys, "optimize", "panda", "--effort", "0.02", "--no-collisions")
    assert status == 0, err
    assert "clearance" in out and "not constraints of this search" in out
    assert "tip at [" in out


def test_audit_reports_clearance_at_a_pose_and_along_a_trajectory(capsys, tmp_path) -> None:
    q = ",".join(str(v) for v in SELF_COLLIDING)
    payload = run_json(capsys, "audit", "panda", "--q", q, "--json")
    assert payload["in_collision"] and payload["min_distance"] < 0
    status, out, _ = run(capsys, "audit", "panda", "--q", q)
    assert "IN CONTACT" in out
    path = tmp_path / "t.csv"
    names = [f"panda_joint{i}" for i in range(1, 8)]
    ready = "0,-0.785,0,-2.356,0,1.571,0.785"
    path.write_text(",".join(names) + f"\n{ready}\n{q}\n", encoding="utf-8")
    payload = run_json(capsys, "audit", "panda", "--trajectory", str(path), "--json")
    assert payload["closest_step"] == 1 and payload["colliding_steps"] == 1
    assert len(payload["min_distance"]) == 2 and payload["min_distance"][0] > 0.1


def test_workspace_audit_collision_free(capsys) -> None:
    payload = run_json(capsys, "audit", "panda", "--samples", "256", "--collision-free", "--json")
    free = payload["collision_free"]
    assert free["drawn"] == 256 and 0 < free["rejected"] < 256
    assert payload["samples"] == 256 - free["rejected"]


def test_optimize_text_without_srdf_says_so(capsys) -> None:
    status, out, err = run(capsys, "optimize", "ur10", "--effort", "0.02")
    assert status == 0, err
    assert "no SRDF" in out and "MoveIt's rule" in out and "pairs with the cell" in out


def test_planar_arm_has_nothing_to_test(capsys) -> None:
    status, out, err = run(capsys, "optimize", "planar_3r", "--effort", "0.02")
    assert status == 0, err
    assert out.count("collisions: not checked") == 1 and "no collision geometry" in out
    payload = run_json(capsys, "optimize", "planar_3r", "--effort", "0.02", "--json")
    assert payload["min_distance"] is None and payload["closest_pair"] is None
    assert payload["clearance_check"]["clear"] is None  # never "clear" unchecked
    assert payload["constraints"]["collisions"] == "not checked"


NO_COLLISION_URDF = """<robot name="bare">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def test_urdf_without_collision_elements_is_not_checked(capsys, tmp_path: Path) -> None:
    path = tmp_path / "bare.urdf"
    path.write_text(NO_COLLISION_URDF, encoding="utf-8")
    args = ("optimize", str(path), "--task", "position", "--effort", "0.02")
    status, out, err = run(capsys, *args)
    assert status == 0, err
    assert out.count("collisions: not checked") == 1 and " clear" not in out
    payload = run_json(capsys, *args, "--json")
    assert payload["constraints"]["collisions"] == "not checked"
    assert payload["clearance_check"]["clear"] is None
    audit = run_json(capsys, "audit", str(path), "--task", "position", "--pose", "middle", "--json")
    assert audit["collisions"] == "not checked"


BAD_CELL = '[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]\ncolor = "red"\n'


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--clearance", "-0.01"], "--clearance"),
        (["--limit-margin", "2"], "leaves no room for panda_joint2"),
        (["--limit-margin", "-1"], "--limit-margin"),
        (["--cell", "CELL"], "unknown key 'color'"),
        (["--cell", "MISSING"], "does not exist"),
        (["--srdf", "SRDF"], "names link 'nope'"),
        (["--cell", "CELL", "--no-cell"], "not both"),
        (["--cell", "BALL"], "no sampled pose of panda"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(capsys, tmp_path, args, needle) -> None:
    (tmp_path / "cell.toml").write_text(BAD_CELL, encoding="utf-8")
    (tmp_path / "ball.toml").write_text(
        '[[obstacle]]\ntype = "sphere"\nradius = 3.0\n', encoding="utf-8"
    )
    (tmp_path / "bad.srdf").write_text(
        '<robot name="p"><disable_collisions link1="nope" link2="panda_link1"/></robot>',
        encoding="utf-8",
    )
    files = {
        "CELL": tmp_path / "cell.toml",
        "BALL": tmp_path / "ball.toml",
        "MISSING": tmp_path / "missing.toml",
        "SRDF": tmp_path / "bad.srdf",
    }
    args = [str(files.get(a, a)) for a in args]
    out_dir = tmp_path / "out"
    status, out, err = run(
        capsys, "optimize", "panda", "--effort", "0.02", *args, "--out", str(out_dir)
    )
    assert status == 2, err
    assert_one_line_error(err)
    assert needle in err
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_workspace_audit_in_a_cell_with_no_clear_pose(capsys, tmp_path) -> None:
    ball = tmp_path / "ball.toml"
    ball.write_text('[[obstacle]]\ntype = "sphere"\nradius = 3.0\n', encoding="utf-8")
    status, out, err = run(
        capsys, "audit", "panda", "--samples", "64", "--collision-free", "--cell", str(ball)
    )
    assert status == 2 and out == ""
    assert_one_line_error(err)
    assert "no sampled pose of panda" in err


def test_a_urdf_by_path_announces_its_default_floor(
    capsys, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ftarm.arm.registry import get_spec

    spec = get_spec("panda")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(spec.package_dirs[0]))
    urdf = tmp_path / "my_panda.urdf"
    urdf.write_text(spec.urdf.read_text(encoding="utf-8"), encoding="utf-8")
    args = ("optimize", str(urdf), "--tip", spec.tip, "--task", "position", "--effort", "0.02")
    status, out, err = run(capsys, *args)
    assert status == 0, err
    note = "cell: default floor through the base (z = 0); --cell FILE for yours, --no-cell for none"
    assert out.count(note) == 1
    assert "pairs with the cell (default floor through the base (z = 0): floor (plane))" in out
    payload = run_json(capsys, *args, "--json")
    assert payload["constraints"]["cell"]["obstacles"][0]["name"] == "floor"
    assert payload["tip_position"][2] > 0
    status, out, err = run(capsys, *args, "--no-cell")
    assert status == 0, err
    assert note not in out and "(none: no obstacles)" in out


LOW_HOUSING = """<robot name="low">
  <link name="base"/>
  <link name="a"><collision><geometry><cylinder radius="0.05" length="0.1"/></geometry>
  </collision></link>
  <link name="b"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.05 0.05"/>
  </geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def test_a_floor_that_cuts_the_first_link_names_the_way_out(capsys, tmp_path: Path) -> None:
    """The first joint's housing reaches below the base frame: no pose clears the default
    floor, and the error names --cell and --no-cell."""
    path = tmp_path / "low.urdf"
    path.write_text(LOW_HOUSING, encoding="utf-8")
    args = ("optimize", str(path), "--task", "position", "--effort", "0.02")
    status, _, err = run(capsys, *args)
    assert status == 2
    assert_one_line_error(err)
    assert "the default floor through the base (z = 0)" in err and "--cell FILE or --no-cell" in err
    status, out, err = run(capsys, *args, "--no-cell")
    assert status == 0, err
