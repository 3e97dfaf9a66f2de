"""Tests of ``ftarm limits`` on the command line: the JSON keys, the files, the reported area
against an evaluation of the limits it returns, and bad input (one line, exit 2, nothing
written)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.failure.tolerant_workspace import PlanarChain

FAST = ("--samples", "10", "--polish", "1", "--cube-size", "0.1")
REGION = "--region=-1:1,-1:1"
CHAIN = PlanarChain((1 / 3,) * 3, (-math.pi,) * 3, (math.pi,) * 3)


def run_error(capsys, *argv: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    assert out == ""
    assert_one_line_error(err)
    return err


@pytest.mark.slow
def test_json_keys_files_and_area(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    fast = ("--samples", "30", "--polish", "1", "--cube-size", "0.05")
    d = run_json(capsys, "limits", "planar_3r", REGION, *fast, "--out", str(out), "--json")
    for key in ("limits", "area", "cubes", "targets", "healthy", "tolerant_share"):
        assert key in d
    assert {"probability", "seconds", "failure_probability"} <= set(d)
    assert set(d["limits"]) == {"joint1", "joint2", "joint3"}
    assert d["targets"] == 40 * 40
    assert d["area"] == pytest.approx(d["cubes"] * 0.05**2)
    assert d["tolerant_share"] == pytest.approx(d["cubes"] / d["healthy"]["cubes"])
    lo = [d["limits"][j][0] for j in ("joint1", "joint2", "joint3")]
    hi = [d["limits"][j][1] for j in ("joint1", "joint2", "joint3")]
    with open(out / "planar_3r_limits.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == d["targets"]
    targets = np.array([[float(r["x"]), float(r["y"])] for r in rows])
    again = CHAIN.evaluate(targets, lo, hi)
    assert sum(int(r["tolerant"]) for r in rows) == d["cubes"] == int(again.tolerant.sum())
    assert (out / "planar_3r_limits.json").is_file()
    assert (out / "planar_3r_limits.png").stat().st_size > 1000
    assert d["area"] > 0.15


def test_fix_and_probability(capsys) -> None:
    d = run_json(
        capsys,
        "limits",
        "planar_3r",
        REGION,
        *FAST,
        "--fix",
        "joint1=-0.5:0.5",
        "--failure-probability",
        "joint2=0.2",
        "--objective",
        "probability",
        "--json",
    )
    assert d["limits"]["joint1"] == [-0.5, 0.5]
    assert d["failure_probability"] == {"joint1": 0.0, "joint2": 0.2, "joint3": 0.0}
    assert 0.0 < d["probability"] <= 1.0


def test_targets_file_counts(capsys, tmp_path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("x,y\n0.4,0.1\n0.3,-0.2\n5,5\n")
    d = run_json(capsys, "limits", "planar_3r", "--targets", str(path), "--samples", "20",
                 "--polish", "1", "--json")  # fmt: skip
    assert d["area"] is None and d["targets"] == 3
    assert d["healthy"]["targets"] <= 2


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--fix", "joint2=-4:0"), "limits"),
        (("--fix", "joint2=1:0"), "range"),
        (("--failure-probability", "joint2=1.5"), "[0, 1]"),
        (("--failure-probability", "joint2=-0.1"), "[0, 1]"),
        (("--failure-probability", "joint1=0.6", "--failure-probability", "joint2=0.6"), "sum"),
        (("--failure-probability", "joint9=0.1"), "joint9"),
        (("--fix", "joint2"), "JOINT=LO:HI"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(capsys, tmp_path, args, match) -> None:
    out = tmp_path / "out"
    err = run_error(capsys, "limits", "planar_3r", REGION, *FAST, *args, "--out", str(out))
    assert match in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("region", ["--region=1:0,-1:1", "--region=5:6,5:6"])
def test_empty_region(capsys, tmp_path, region: str) -> None:
    out = tmp_path / "out"
    run_error(capsys, "limits", "planar_3r", region, *FAST, "--out", str(out))
    assert not out.exists() or not any(out.iterdir())


def test_two_failures_allow_a_sum_past_one(capsys) -> None:
    d = run_json(capsys, "limits", "planar_3r", REGION, *FAST, "--failures", "2",
                 "--failure-probability", "joint1=0.6", "--failure-probability", "joint2=0.6",
                 "--json")  # fmt: skip
    assert d["failures"] == 2


def test_not_planar(capsys) -> None:
    err = run_error(capsys, "limits", "panda", REGION, "--cube-size", "0.1")
    assert "spatial arm" in err and "3-D region" in err  # not a task the user never gave
    err = run_error(capsys, "limits", "panda", "--task", "planar", REGION, "--cube-size", "0.1")
    assert "spatial arm" in err  # the same answer whatever the task


@pytest.mark.parametrize(
    ("robot", "args", "match"),
    [
        ("planar_3r", ("--start", "joint2=0:1"), "--start set the reach sweeps of a spatial"),
        ("planar_3r", ("--angles", "3", "--rounds", "1"), "--angles, --rounds set the reach"),
        ("planar_3r", ("--search-starts", "4"), "--search-starts set the reach sweeps"),
        ("panda", ("--samples", "10", "--polish", "1"), "--samples, --polish set the exact"),
        ("panda", ("--failures", "2"), "--failures set the exact search of a planar 3R"),
        ("panda", ("--method", "random"), "this arm has 7 joints"),
        # a planar design has no collision model: a cell it would not test is refused
        ("planar_3r", ("--cell", "{cell}"), "--cell set the collision checks of a spatial"),
        ("planar_3r", ("--clearance", "0.02", "--limit-margin", "0.1"), "--clearance, --limit"),
    ],
)
def test_the_other_kinds_options_are_refused(capsys, tmp_path, robot, args, match) -> None:
    """An option the design of this kind of arm would ignore is refused, not ignored."""
    out = tmp_path / "out"
    region = REGION if robot == "planar_3r" else "--region=0.4:0.5,-0.05:0.05,0.3:0.4"
    cell = tmp_path / "cell.toml"
    cell.write_text('[[obstacle]]\ntype = "sphere"\nradius = 0.1\nposition = [0.5, 0, 0]\n')
    args = tuple(a.format(cell=cell) for a in args)
    err = run_error(capsys, "limits", robot, region, "--cube-size", "0.1", *args, "--out", str(out))
    assert match in err
    assert not out.exists() or not any(out.iterdir())
    err = run_error(capsys, "limits", "planar_3r", "--task", "position", REGION, *FAST)
    assert "the task is position" in err and "--task planar" in err


def test_written_files_are_not_overwritten(capsys, tmp_path: Path) -> None:
    out = tmp_path / "out"
    run_json(capsys, "limits", "planar_3r", REGION, *FAST, "--out", str(out), "--json")
    run_error(capsys, "limits", "planar_3r", REGION, *FAST, "--out", str(out))


@pytest.mark.slow
def test_reach_failure_probability_matches_the_exact_planar_shares(capsys, tmp_path) -> None:
    """``reach --failure-probability`` (batched IK, bisected lock angles) against the closed form
    (arc shares of the exact evaluator), target by target."""
    from ftarm.failure.completion import completion_probability

    points = np.array([[0.3, 0.2], [-0.45, 0.1], [0.1, -0.6], [0.05, 0.02], [0.8, 0.3]])
    path = tmp_path / "t.csv"
    path.write_text("x,y\n" + "".join(f"{x},{y}\n" for x, y in points))
    ranges = {"joint1": (-0.4, 0.4), "joint2": (-2.0, 1.5), "joint3": (-1.0, 2.0)}
    p = (0.1, 0.2, 0.3)
    args = [f"--lock-range={j}={lo}:{hi}" for j, (lo, hi) in ranges.items()]
    args += [f"--failure-probability=joint{i + 1}={v}" for i, v in enumerate(p)]
    d = run_json(capsys, "reach", "planar_3r", "--targets", str(path), "--no-collisions",
                 "--limit-margin", "0", *args, "--json")  # fmt: skip
    got = np.array([t["probability"] for t in d["targets"]])
    lo = [r[0] for r in ranges.values()]
    hi = [r[1] for r in ranges.values()]
    healthy = CHAIN.box_reach(points, CHAIN.lower, CHAIN.upper)
    expected = completion_probability(healthy, CHAIN.shares(points, lo, hi), p)
    assert np.abs(got - expected).max() < 0.01
    assert d["probability"] == pytest.approx(got.mean())
    assert len(set(np.round(expected, 3))) >= 3  # targets that tell the joints apart


def test_reach_refuses_bad_probabilities(capsys, tmp_path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("x,y\n0.3,0.2\n")
    out = tmp_path / "out"
    err = run_error(capsys, "reach", "planar_3r", "--targets", str(path),
                    "--failure-probability", "joint2=2", "--out", str(out))  # fmt: skip
    assert "--failure-probability" in err
    assert not out.exists() or not any(out.iterdir())
