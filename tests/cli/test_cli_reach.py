"""Tests of ``ftarm reach`` on the command line: targets files, regions, maps, outputs, the JSON
keys, and bad input (one line, exit 2, nothing written)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import click
import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.arm import load_arm

FAST = ("--angles", "4", "--bisections", "2", "--starts", "4")


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def run_error(capsys, *argv: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    assert out == ""
    assert_one_line_error(err)
    return err


def test_panda_targets_json_has_the_documented_keys(capsys, tmp_path) -> None:
    arm = load_arm("panda")
    _, p = arm.tip_pose(arm.pose("ready"))
    targets = write(
        tmp_path / "t.csv",
        f"z,x,y\n{p[2]},{p[0]},{p[1]}\n0.4,0.45,0.1\n2.0,0,0\n",  # columns in any order
    )
    d = run_json(capsys, "reach", "panda", "--targets", str(targets), *FAST, "--json")
    assert d["task"] == "position" and d["columns"] == ["x", "y", "z"]  # from the header
    assert [t["target"] for t in d["targets"]] == [
        [p[0], p[1], p[2]],
        [0.45, 0.1, 0.4],
        [0.0, 0.0, 2.0],
    ]
    keys = {"target", "reachable", "tolerant", "verdict", "stranded_by", "witness"}
    assert keys == set(d["targets"][0])
    assert [t["reachable"] for t in d["targets"]] == [True, True, False]
    # 2 m above the base is beyond the Panda's reach at all: a proof, not a search
    assert d["targets"][2]["verdict"] == {"verdict": "certified", "by": "distance bound"}
    assert d["targets"][0]["verdict"] is None
    effort = {
        "starts": 4,
        "bisection_starts": 4,
        "angles": d["angles"],
        "bisections": d["bisections"],
        "iterations": 100,
    }
    for t in d["targets"]:
        for s in t["stranded_by"]:
            assert set(s) == {"joint", "intervals", "verdicts"} and s["joint"] in arm.joint_names
            assert all(len(iv) == 2 and iv[0] <= iv[1] for iv in s["intervals"])
            assert len(s["verdicts"]) == len(s["intervals"])
            for v in s["verdicts"]:
                assert v == {"verdict": "search", **effort} or v["verdict"] == "certified"
    assert d["tolerant_share"] == d["tolerant_count"] / 2
    assert d["search"]["starts"] == 4 and d["witness_check"]["ok"]
    assert d["tolerance"] == {"position": 1e-4, "orientation": None}
    assert len(d["lock_ranges"]) == 7 and d["strands_most"] in (None, *arm.joint_names)


def test_a_pose_header_selects_the_pose_task(capsys, tmp_path) -> None:
    import pinocchio as pin

    arm = load_arm("panda")
    R, p = arm.tip_pose(arm.pose("ready"))
    rpy = pin.rpy.matrixToRpy(R)
    header = "x,y,z,roll,pitch,yaw"
    targets = write(tmp_path / "t.csv", f"{header}\n" + ",".join(map(str, [*p, *rpy])) + "\n")
    d = run_json(capsys, "reach", "panda", "--targets", str(targets), *FAST, "--json")
    assert d["task"] == "pose" and d["targets"][0]["reachable"]
    assert d["tolerance"]["orientation"] == 1e-3


def test_region_writes_its_files_and_refuses_to_overwrite(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    args = ("reach", "planar_3r", "--region", "0.2:0.6,-0.1:0.1", "--cell-size", "0.1", *FAST)
    d = run_json(capsys, *args, "--lock-range", "joint1=-0.3:0.3", "--out", str(out), "--json")
    files = sorted(p.name for p in out.iterdir())
    assert files == [
        "planar_3r_reach.csv",
        "planar_3r_reach.json",
        "planar_3r_reach.png",
        "planar_3r_reach_witnesses.csv",
    ]
    assert d["region"]["shape"] == [4, 2] and d["count"] == 8
    assert json.loads((out / "planar_3r_reach.json").read_text())["targets"] == d["targets"]
    with (out / "planar_3r_reach.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 8 and rows[0]["reachable"] == "true"
    assert set(rows[0]) >= {"x", "y", "tolerant", "stranded_by", "joint1_stranded", "joint3"}
    for row, t in zip(rows, d["targets"], strict=True):
        assert row["tolerant"] == str(t["tolerant"]).lower()
        names = [s["joint"] for s in t["stranded_by"]]
        assert row["stranded_by"].split() == names
    before = {p: p.stat().st_mtime_ns for p in out.iterdir()}
    err = run_error(capsys, *args, "--out", str(out))
    assert "exists; pass --force" in err
    assert {p: p.stat().st_mtime_ns for p in out.iterdir()} == before
    code, _, err = run(capsys, *args, "--out", str(out), "--force")
    assert code == 0, err


def test_a_map_csv_gives_the_targets_and_first_guesses(capsys, tmp_path) -> None:
    """A map as ftarm map writes it (docs/cli.md: x,y,z, reachable, worst_case, index,
    critical_joint, the joints, value, converged)."""
    arm = load_arm("panda")
    q = arm.pose("ready")
    _, p = arm.tip_pose(q)
    names = ",".join(arm.joint_names)
    pose = ",".join(repr(float(v)) for v in q)
    blank = ",".join([""] * 7)
    rows = [
        f"{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},1,0.01,0.002,panda_joint4,{pose},0.01,1",
        f"0.450000,0.050000,0.400000,0,,,,{blank},,",
        f"3.000000,0.000000,0.000000,0,,,,{blank},,",
    ]
    path = write(
        tmp_path / "panda_map.csv",
        f"x,y,z,reachable,worst_case,index,critical_joint,{names},value,converged\n"
        + "\n".join(rows)
        + "\n",
    )
    d = run_json(capsys, "reach", "panda", "--map", str(path), *FAST, "--json")
    assert d["source"] == "map" and d["task"] == "position" and d["count"] == 3
    assert [t["reachable"] for t in d["targets"]] == [True, True, False]
    np.testing.assert_allclose(d["targets"][0]["witness"], q, atol=1e-5)  # the map's pose
    assert "tolerant_volume" not in d  # three scattered rows are no grid: no volumes
    grid_rows = [rows[1].replace("0.450000,0.050000", "0.550000,0.000000"), rows[1]]
    grid_rows[1] = grid_rows[1].replace("0.450000,0.050000", "0.450000,0.000000")
    whole = write(
        tmp_path / "grid_map.csv",
        f"x,y,z,reachable,worst_case,index,critical_joint,{names},value,converged\n"
        + "\n".join(sorted(grid_rows))
        + "\n",
    )
    g = run_json(capsys, "reach", "panda", "--map", str(whole), *FAST, "--json")
    assert g["region"]["shape"] == [2, 1, 1] and g["region"]["cell_size"] == pytest.approx(0.1)
    assert g["tolerant_volume"] == pytest.approx(g["tolerant_count"] * 0.001)
    bad = write(tmp_path / "bad_map.csv", "x,y,z\n0,0,0\n")
    err = run_error(capsys, "reach", "panda", "--map", str(bad))
    assert "is not a map's CSV" in err


def test_text_output_names_the_joint_that_strands_most(capsys, tmp_path) -> None:
    targets = write(tmp_path / "t.csv", "x,y\n0.5,0.2\n0.8,0.0\n1.5,0.0\n")
    code, out, err = run(capsys, "reach", "planar_3r", "--targets", str(targets), *FAST)
    assert code == 0, err
    assert "strands most: joint" in out and "failure tolerant: 0" in out
    assert "witnesses:" in out and "checked by Pinocchio" in out
    assert "are search verdicts" in out and "certified by a distance bound" in out
    assert "(not reachable: certified)" in out  # 1.5 m is beyond the 1 m of the links
    assert "] rad search" in out  # every stranding interval: its unit and how it is known


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--lock-range", "panda_joint4=-3.5:-1"), "leaves the joint's limits"),
        (("--lock-range", "panda_joint4=-1:-2"), "lowest above its highest"),
        (("--lock-range", "panda_joint44=-2:-1"), "did you mean 'panda_joint4'"),
        (("--lock-range", "panda_joint4=-2"), "JOINT=LO:HI"),
        (("--lock-range", "panda_joint4=-2:-1", "--lock-range", "panda_joint4=-2:-1"), "twice"),
        (("--angles", "0"), "lock angles must be at least 1"),
        (("--starts", "0"), "starts must be at least 1"),
        (("--tolerance", "0"), "position_tolerance must be a positive"),
    ],
)
def test_bad_options_are_one_line_and_write_nothing(capsys, tmp_path, extra, message) -> None:
    targets = write(tmp_path / "t.csv", "x,y,z\n0.4,0.0,0.4\n")
    out = tmp_path / "out"
    err = run_error(capsys, "reach", "panda", "--targets", str(targets), "--out", str(out), *extra)
    assert message in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x,y\n0.4,0.0\n", "task position needs x, y, z"),
        ("x,y,z\n0.4,nan,0.4\n", "line 2, column 'y': nan is not a finite number"),
        ("x,y,z\n0.4,inf,0.4\n", "not a finite number"),
        ("x,y,z\n0.4,a,0.4\n", "'a' is not a number"),
        ("x,y,z,w\n0.4,0,0.4,1\n", "unknown column 'w'"),
        ("x,y,z\n", "has a header but no rows"),
        ("a,b\n1,2\n", "names no x, y or z column"),
        ("x,y,z\n0.4,0\n", "line 2: 2 cells"),
    ],
)
def test_bad_targets_files(capsys, tmp_path, text, message) -> None:
    targets = write(tmp_path / "t.csv", text)
    out = tmp_path / "out"
    err = run_error(
        capsys,
        "reach",
        "panda",
        "--task",
        "position",
        "--targets",
        str(targets),
        "--out",
        str(out),
    )
    assert message in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((), "one of --targets, --map or --region"),
        (("--region", "0.6:0.3,0:1,0:1"), "x range 0.6:0.3 is empty"),
        (("--region", "0:1,0:1,0:1", "--cell-size", "0"), "cell size must be a positive"),
        (("--region", "0:1,0:1,0:1", "--cell-size", "0.001"), "raise max_cells (--max-cells)"),
        (("--region", "0:1,0:1,0:1", "--cell-size", "1e-300"), "raise max_cells (--max-cells)"),
        (("--region", "0:1;0:1"), "x0:x1,y0:y1"),
        (("--region", "0:1,0:1,0:1", "--task", "pose"), "needs an orientation"),
        (("--region", "0:1,0:1,0:1", "--orientation", "1,2"), "three numbers"),
        (("--map", "/nonexistent/panda_map.csv"), "cannot read the map"),
        (("--region", "0:1,0:1,0:1", "--limit-margin", "2"), "leaves no room"),
        (("--region", "0:1,0:1,0:1", "--clearance", "-1"), "must be >= 0"),
    ],
)
def test_bad_regions_and_maps(capsys, args, message) -> None:
    err = run_error(capsys, "reach", "panda", *args)
    assert message in err


def test_cube_size_is_the_name_and_cell_size_an_alias(capsys) -> None:
    """Map cubes are cubes: --cube-size in the help; --cell-size still works for a release."""
    from ftarm.cli import cli

    for command in ("map", "reach"):
        help_text = cli.commands[command].get_help(click.Context(cli.commands[command]))
        assert "--cube-size" in help_text and "--cell-size" not in help_text
    args = ("reach", "planar_3r", "--region", "0.2:1.2,-0.4:0.4", *FAST, "--json")
    new = run_json(capsys, *args, "--cube-size", "0.4")
    old = run_json(capsys, *args, "--cell-size", "0.4")
    assert new["region"] == old["region"] and new["region"]["cell_size"] == 0.4
