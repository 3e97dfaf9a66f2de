"""Tests of ``ftarm limits`` for a spatial arm: the verdict is a reach sweep that an
independent ``ftarm reach`` call repeats, the healthy arm stays inside the designed box, the
probability objective pays for the likely failure and reports its verdict's P(complete), and
bad input is one line, exit 2, nothing written."""

from __future__ import annotations

import csv
import json
import shlex
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run, run_json

#: Eight cubes in front of the Panda, searched and judged at a low effort.
SMALL = ("limits", "panda", "--region", "0.4:0.5,-0.05:0.05,0.3:0.4", "--cube-size", "0.05")
LOW = ("--search-starts", "4", "--search-angles", "3", "--search-bisections", "1",
       "--angles", "4", "--bisections", "2", "--starts", "8", "--evaluations", "30",
       "--rounds", "1")  # fmt: skip


def run_error(capsys, *argv: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    assert out == ""
    assert_one_line_error(err)
    return err


@pytest.mark.slow
def test_tolerant_cubes_are_confirmed_by_reach(capsys, tmp_path: Path) -> None:
    out = tmp_path / "out"
    d = run_json(capsys, *SMALL, *LOW, "--start", "panda_joint4=-2.5:-1.5", "--out", str(out),
                 "--failure-probability", "panda_joint4=0.1", "--json")  # fmt: skip
    for key in ("limits", "volume", "cubes", "targets", "healthy", "tolerant_share", "seconds"):
        assert key in d
    assert d["targets"] == 8 and d["healthy"]["targets"] <= 8
    assert d["volume"] == pytest.approx(d["cubes"] * 0.05**3)
    assert d["verdict"]["effort"]["starts"] == 8 and d["search"]["effort"]["starts"] == 4
    with open(d["csv"], newline="") as f:
        rows = list(csv.DictReader(f))
    mine = {(r["x"], r["y"], r["z"]) for r in rows if r["tolerant"] == "1"}
    # every "no" says how it is known; a tolerant target has none
    assert all((r["verdict"] == "") == (r["tolerant"] == "1") for r in rows)
    assert {r["verdict"] for r in rows} <= {"", "search", "certified"}
    # a tolerant target finishes whatever joint 4 does: P(complete) is 1 there
    assert all(float(r["probability"]) == pytest.approx(1.0) for r in rows if r["tolerant"] == "1")
    assert 0.0 <= d["probability"] <= 1.0 and d["failure_probability"]["panda_joint4"] == 0.1
    assert len(mine) == d["cubes"] > 0
    # the command the output gives, run independently, says the same of every cube
    argv = shlex.split(d["reach_command"])[1:]
    assert "--healthy-in-lock-ranges" in argv
    again = run_json(capsys, *argv, "--json")
    theirs = {tuple(f"{v:.9g}" for v in t["target"]) for t in again["targets"] if t["tolerant"]}
    assert theirs == mine
    # before a failure the arm works inside the box: every healthy witness lies in it
    lo = [d["limits"][j][0] for j in again["joint_names"]]
    hi = [d["limits"][j][1] for j in again["joint_names"]]
    for t in again["targets"]:
        if t["reachable"]:
            assert all(
                a - 1e-9 <= q <= b + 1e-9 for q, a, b in zip(t["witness"], lo, hi, strict=True)
            )
    # and plain reach with those lock ranges (the healthy arm free) calls them tolerant too
    plain = [a for a in argv if a != "--healthy-in-lock-ranges"]
    free = run_json(capsys, *plain, "--json")
    assert {
        tuple(f"{v:.9g}" for v in t["target"]) for t in free["targets"] if t["tolerant"]
    } >= mine
    assert json.loads(Path(d["file"]).read_text())["cubes"] == d["cubes"]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--fix", "panda_joint4=-4:0"), "leaves the joint's limits"),
        (("--start", "panda_joint4=-2:-3"), "lowest above its highest"),
        (("--failure-probability", "panda_joint2=1.5"), "[0, 1]"),
        (("--failure-probability", "panda_joint2=-0.1"), "[0, 1]"),
        (("--search-starts", "100000000"), "--max-search-starts"),
        (
            (
                "--objective",
                "probability",
                "--failure-probability",
                "panda_joint2=0.6",
                "--failure-probability",
                "panda_joint4=0.6",
            ),
            "sum to 1.2 > 1",
        ),
        (("--objective", "volume"), "'volume' is not one of"),
        (("--cube-size", "0"), "positive number of metres (--cube-size)"),
        (("--lock-range", "panda_joint4=-2:-1"), "keep one as given with --fix JOINT=LO:HI"),
        # reach's message named --orientation, which limits does not have
        (("--task", "pose"), "give --task position, or a --targets file with x,y,z,roll"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(capsys, tmp_path, args, match) -> None:
    out = tmp_path / "out"
    err = run_error(capsys, *SMALL, *args, "--out", str(out))
    assert match in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("region", "match"),
    [
        ("5:6,5:6,5:6", "no target within panda's reach"),
        ("0.6:0.3,0:0.1,0:0.1", "empty"),
        ("0:1,0:1", "3-D region"),
    ],
)
def test_empty_or_flat_region(capsys, tmp_path, region: str, match: str) -> None:
    out = tmp_path / "out"
    err = run_error(capsys, "limits", "panda", "--region", region, "--out", str(out))
    assert match in err
    assert not out.exists() or not any(out.iterdir())


def test_a_flat_targets_file_is_refused(capsys, tmp_path) -> None:
    # as a 2-D region is: the header x,y chose the planar task, the tip's z left free
    flat = tmp_path / "flat.csv"
    flat.write_text("x,y\n0.45,0.0\n")
    err = run_error(capsys, "limits", "panda", "--targets", str(flat))
    assert "needs x, y and z columns (got x, y)" in err


@pytest.mark.slow
def test_a_planar_arm_that_is_not_a_3r_takes_a_flat_region(capsys) -> None:
    # planar_4r is judged by reach sweeps in its planar task: a 2-D region (refused before as
    # "a spatial arm"), its squares an area (it said m^3)
    d = run_json(capsys, "limits", "planar_4r", "--region", "0.2:0.6,0:0.4", "--cube-size",
                 "0.1", *LOW, "--json")  # fmt: skip
    assert d["task"] == "planar" and d["targets"] == 16 and "volume" not in d
    assert d["area"] == pytest.approx(d["cubes"] * 0.01) and d["healthy"]["area"] > 0
    code, out, err = run(capsys, "limits", "planar_4r", "--region", "0.2:0.6,0:0.4",
                         "--cube-size", "0.1", *LOW)  # fmt: skip
    assert code == 0 and " m^2 of " in out and "m^3" not in out


def test_out_of_memory_is_one_line(capsys, tmp_path, monkeypatch) -> None:
    from ftarm.failure import spatial_limits

    def short(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(spatial_limits, "reach_targets", short)
    out = tmp_path / "out"
    err = run_error(capsys, *SMALL, *LOW, "--out", str(out))
    assert "not enough memory for the design's 8 targets" in err and "--cube-size" in err
    assert not out.exists() or not any(out.iterdir())


#: The elbow far likelier to fail than any other joint.
ELBOW = tuple(
    a
    for j, p in [(1, 0.001), (2, 0.001), (3, 0.001), (4, 0.5), (5, 0.001), (6, 0.001), (7, 0.001)]
    for a in ("--failure-probability", f"panda_joint{j}={p}")
)


@pytest.mark.slow
def test_probability_design_pays_for_the_likely_failure(capsys) -> None:
    area = run_json(capsys, *SMALL, *LOW, *ELBOW, "--json")
    prob = run_json(capsys, *SMALL, *LOW, *ELBOW, "--objective", "probability", "--json")
    assert area["objective"] == "area" and prob["objective"] == "probability"
    assert prob["limits"] != area["limits"]
    # both means come from the verdict's sweep at the same effort: the design for probability
    # finishes at least as often
    assert prob["probability"] >= area["probability"] - 1e-12

    # it narrows the elbow and leaves the joints unlikely to fail more room than the area
    # design does (their failures weigh a thousandth)
    def room(d: dict) -> float:
        return sum(hi - lo for j, (lo, hi) in d["limits"].items() if j != "panda_joint4")

    assert room(prob) > room(area)
    width = prob["limits"]["panda_joint4"][1] - prob["limits"]["panda_joint4"][0]
    assert width < 3.0 - 0.5  # narrower than the elbow's limits


@pytest.mark.slow
def test_reported_probability_is_the_verdicts(capsys, tmp_path: Path) -> None:
    out = tmp_path / "out"
    d = run_json(capsys, *SMALL, *LOW, *ELBOW, "--objective", "probability", "--out", str(out),
                 "--json")  # fmt: skip
    with open(d["csv"], newline="") as f:
        rows = list(csv.DictReader(f))
    values = [float(r["probability"]) for r in rows]
    assert len(values) == d["targets"] == 8
    assert d["probability"] == pytest.approx(sum(values) / len(values), abs=1e-9)
    assert all(0.0 <= v <= 1.0 for v in values)
    assert all(v == 0.0 for v, r in zip(values, rows, strict=True) if r["healthy"] == "0")
    # ftarm reach with the printed command (the same probabilities in it) says the same
    argv = shlex.split(d["reach_command"])[1:]
    assert all(a in argv for a in ELBOW)
    again = run_json(capsys, *argv, "--json")
    assert again["probability"] == pytest.approx(d["probability"], abs=1e-12)
    theirs = {tuple(f"{v:.9g}" for v in t["target"]): t["probability"] for t in again["targets"]}
    for r, v in zip(rows, values, strict=True):
        assert theirs[(r["x"], r["y"], r["z"])] == pytest.approx(v, abs=1e-8)
    assert d["failure_probability"]["panda_joint4"] == 0.5
    assert json.loads(Path(d["file"]).read_text())["probability"] == d["probability"]


@pytest.mark.slow
def test_probability_and_area_part_where_full_tolerance_is_out_of_reach(capsys) -> None:
    # 96 cubes near the edge of the Panda's reach, where the area design does not make them
    # all tolerant: it counts only the ones it does, while the probability design weighs every
    # target's chance of finishing (a stranding by a joint unlikely to fail costs little)
    edge = ("limits", "panda", "--region", "0.6:0.8,-0.1:0.1,0.2:0.5", "--cube-size", "0.05")
    area = run_json(capsys, *edge, *LOW, *ELBOW, "--json")
    prob = run_json(capsys, *edge, *LOW, *ELBOW, "--objective", "probability", "--json")
    assert area["tolerant_targets"] < area["targets"] == 96
    assert prob["probability"] > area["probability"] + 0.01
    assert prob["healthy"]["targets"] >= area["healthy"]["targets"]


@pytest.mark.slow
def test_reach_command_loads_the_arm_as_the_design_did(capsys, tmp_path: Path) -> None:
    # a user's own URDF (a name no registry knows) with a tool and failure probabilities:
    # the printed command must load the same file with the same tool, or it repeats nothing
    import shutil

    from ftarm.arm.registry import get_spec

    urdf = tmp_path / "my_srs.urdf"
    shutil.copy(get_spec("srs_7r").urdf, urdf)
    d = run_json(capsys, "limits", "--urdf", str(urdf), "--tool", "0,0,0.05", "--region",
                 "0.4:0.6,-0.1:0.1,0.4:0.6", "--cube-size", "0.1", *LOW, "--start",
                 "joint4=1.2:1.6", "--failure-probability", "joint4=0.2", "--out",
                 str(tmp_path / "out"), "--json")  # fmt: skip
    assert (d["tip"], d["tool"], d["tool_on"]) == ("ftarm_tool", [0.0, 0.0, 0.05], "flange")
    argv = shlex.split(d["reach_command"])[1:]
    assert argv[:3] == ["reach", "--urdf", str(urdf)]
    assert argv[argv.index("--tool") + 1] == "0,0,0.05"
    again = run_json(capsys, *argv, "--json")
    assert again["tip"] == d["tip"] == "ftarm_tool"
    tolerant = {tuple(t["target"]) for t in again["targets"] if t["tolerant"]}
    assert len(tolerant) == d["tolerant_targets"] > 0
    # the probabilities ride along: reach reports the design's mean P(complete)
    assert again["probability"] == pytest.approx(d["probability"], abs=1e-12)
    # show --limits draws the design only on the arm with the same tool
    page = tmp_path / "design.html"
    code, out, err = run(capsys, "show", "--urdf", str(urdf), "--limits", d["file"], "--html",
                         str(page))  # fmt: skip
    assert code == 2 and "--tip flange --tool 0,0,0.05" in err and not page.exists()
    code, out, err = run(capsys, "show", "--urdf", str(urdf), "--tool", "0,0,0.05", "--limits",
                         d["file"], "--html", str(page))  # fmt: skip
    assert code == 0, err


@pytest.mark.slow
def test_text_says_collisions_are_not_checked(capsys, tmp_path: Path) -> None:
    # srs_7r has no collision geometry: the design never tested a collision, and the text,
    # as reach's, says so (it said nothing of the cell at all)
    from ftarm.arm.registry import get_spec

    code, out, err = run(capsys, "limits", "--urdf", str(get_spec("srs_7r").urdf), "--region",
                         "0.4:0.6,-0.1:0.1,0.4:0.6", "--cube-size", "0.1", *LOW)  # fmt: skip
    assert code == 0, err
    assert "collisions: not checked (this arm has no collision geometry)" in out


@pytest.mark.slow
def test_a_search_that_found_nothing_says_what_to_try(capsys) -> None:
    # spatial_4r has one joint to spare for position: no box the area search scores makes a
    # cube tolerant, and the box it returns means nothing; the text says so and what to try
    from ftarm.arm.registry import get_spec

    code, out, err = run(capsys, "limits", "--urdf", str(get_spec("spatial_4r").urdf),
                         "--region", "0.2:0.3,-0.05:0.05,0.1:0.2", "--cube-size", "0.05",
                         *LOW)  # fmt: skip
    assert code == 0, err
    assert "failure tolerant: 0 of 8" in out
    assert "no box made a target failure tolerant" in out and "--objective probability" in out
    assert "a --start box that narrows joint" in out


@pytest.mark.slow
def test_an_outside_xacro_with_a_tool_in_a_cell(capsys, tmp_path: Path) -> None:
    # rtb-data's KUKA iiwa (a xacro with package:// meshes, found with --package-dir), a tool
    # and a cell with a table and a fixture: the design, its printed reach command run again,
    # and show --limits on the arm loaded as the design was
    rtbdata = pytest.importorskip("rtbdata")
    root = Path(rtbdata.__file__).parent / "xacro"
    xacro = root / "kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.xacro"
    cell = tmp_path / "cell.toml"
    cell.write_text('[[obstacle]]\nname = "table"\ntype = "plane"\nnormal = [0, 0, 1]\n\n'
                    '[[obstacle]]\nname = "fixture"\ntype = "box"\nsize = [0.2, 0.3, 0.3]\n'
                    "position = [0.6, 0, 0.15]\n")  # fmt: skip
    arm = ("--urdf", str(xacro), "--package-dir", str(root), "--tool", "0,0,0.15")
    out = tmp_path / "out"
    d = run_json(capsys, "limits", *arm, "--cell", str(cell), "--region",
                 "0.4:0.6,-0.1:0.1,0.4:0.6", "--cube-size", "0.1", *LOW, "--out", str(out),
                 "--json")  # fmt: skip
    assert d["robot"] == "lbr_iiwa_14_r820" and d["constraints"]["collisions"] is True
    assert [o["name"] for o in d["constraints"]["cell"]["obstacles"]] == ["table", "fixture"]
    argv = shlex.split(d["reach_command"])[1:]
    assert argv[:5] == ["reach", *arm[:4]] and "--cell" in argv
    again = run_json(capsys, *argv, "--json")
    assert again["tolerant_count"] == d["tolerant_targets"]
    page = tmp_path / "design.html"
    code, text, err = run(capsys, "show", *arm, "--cell", str(cell), "--limits", d["file"],
                          "--html", str(page))  # fmt: skip
    assert code == 0, err
    assert f"{d['tolerant_targets']} failure-tolerant cells" in text and page.exists()
