"""Tests of ``ftarm show --plan``: the planned motion, a failure and its recovery in a scene."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm import viewer
from ftarm.arm.arm import load_arm
from ftarm.exceptions import InvalidInputError
from ftarm.failure.plan import read_plan
from ftarm.viewer.plan import animate_plan, plan_failure


@pytest.fixture(scope="module")
def plan_json(tmp_path_factory) -> Path:
    """A plan of the planar 4R along a short line (ftarm plan --out)."""
    out = tmp_path_factory.mktemp("plan")
    from ftarm.cli import main

    status = main(
        [
            "plan",
            "planar_4r",
            "--path",
            "line",
            "--size",
            "0.1",
            "--waypoints",
            "31",
            "--duration",
            "3",
            "--start",
            "0.2,0.8,0.6,0.5",
            "--failure-times",
            "4",
            "--out",
            str(out),
        ]
    )
    assert status == 0
    return out / "planar_4r_plan.json"


def _commands(viz: object) -> list[dict]:
    return viz.window.commands()  # type: ignore[attr-defined]


def test_a_failure_locks_the_joint_and_the_others_finish_the_path(plan_json) -> None:
    arm = load_arm("planar_4r")
    plan = read_plan(plan_json, arm)
    assert plan.planned.shape == (31, 4) and plan.path.kind == "line"
    scene = plan_failure(plan, "joint2", 1.05)
    assert scene.at == 10 and scene.joint == "joint2"
    np.testing.assert_array_equal(scene.q[:11], plan.planned[:11])
    assert np.all(scene.q[10:, 1] == plan.planned[10, 1])  # locked from the failure on
    assert scene.recoverable and scene.error < 1e-3  # a 4R with one joint locked: 3 for 2-D
    viz = viewer.offline_visualizer()
    animate_plan(viz, plan, scene)
    objects = {c["path"] for c in _commands(viz) if c["type"] == "set_object"}
    assert "/meshcat/ftarm/target" in objects and "/meshcat/ftarm/tip" in objects
    assert any(p.startswith("/meshcat/ftarm/healthy/") for p in objects)
    assert any(p.startswith("/meshcat/ftarm/failure/joint2/link/") for p in objects)
    (anim,) = [c for c in _commands(viz) if c["type"] == "set_animation"]
    paths = {a["path"] for a in anim["animations"]}
    assert "/meshcat/ftarm/tip" in paths
    text = " ".join(scene.legend_text())
    assert "joint2 fails at t = 1" in text and "it recovers" in text


def test_show_plan_writes_pages(plan_json, tmp_path, capsys) -> None:
    page = tmp_path / "plan.html"
    code, out, err = run(capsys, "show", "planar_4r", "--plan", str(plan_json), "--html", str(page))
    assert code == 0, err
    assert "the planned motion along its path" in out and page.stat().st_size > 50_000
    page2 = tmp_path / "fail.html"
    code, out, err = run(
        capsys,
        "show",
        "planar_4r",
        "--plan",
        str(plan_json),
        "--fail",
        "3",
        "--at-time",
        "2",
        "--html",
        str(page2),
    )
    assert code == 0, err
    assert "joint3 fails at t = 2" in out and "healthy arm (faint)" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--fail", "joint2"), "--fail and --at-time go with --plan"),
        (("--plan", "PLAN", "--at-time", "1"), "--at-time goes with --fail"),
        (("--plan", "PLAN", "--lock", "joint1"), "leave out --lock"),
        (("--plan", "PLAN", "--fail", "joint9"), "is not a joint of planar_4r"),
    ],
)
def test_show_plan_bad_input(plan_json, tmp_path, capsys, args, message) -> None:
    page = tmp_path / "x.html"
    argv = [str(plan_json) if a == "PLAN" else a for a in args]
    code, out, err = run(capsys, "show", "planar_4r", *argv, "--html", str(page))
    assert code == 2 and out == ""
    assert_one_line_error(err)
    assert message in err and not page.exists()


def test_a_plan_for_another_arm_or_not_a_plan_is_refused(plan_json, tmp_path) -> None:
    with pytest.raises(InvalidInputError, match="is for planar_4r"):
        read_plan(plan_json, load_arm("planar_3r"))
    with pytest.raises(InvalidInputError, match=r"another arm: tool none \(here 0.1,0,0\)"):
        read_plan(plan_json, load_arm("planar_4r", tool=(0.1, 0, 0)))  # made without the tool
    data = json.loads(plan_json.read_text())
    assert data["tool"] is None and "tool_on" in data  # None: no tool
    # a plan made with one tool, replayed with another: the tip frame is ftarm_tool in both
    tooled = tmp_path / "tooled.json"
    tool = {"tip": "ftarm_tool", "tool": [0.2, 0, 0], "tool_on": "tip"}
    tooled.write_text(json.dumps({**data, **tool}))
    with pytest.raises(InvalidInputError, match=r"tool 0.2,0,0 \(here 0.1,0,0\).*--tool 0.2,0,0"):
        read_plan(tooled, load_arm("planar_4r", tool=(0.1, 0, 0)))
    read_plan(tooled, load_arm("planar_4r", tool=(0.2, 0, 0)))
    # a plan written before plans recorded their tool: the tip frame is all it can check
    old = {k: v for k, v in data.items() if k not in ("tool", "tool_on")}
    tooled.write_text(json.dumps(old))
    with pytest.raises(InvalidInputError, match=r"was made for the tip 'tip'.*--tool"):
        read_plan(tooled, load_arm("planar_4r", tool=(0.1, 0, 0)))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"robot": "planar_4r"}))
    with pytest.raises(InvalidInputError, match="is not a plan's JSON"):
        read_plan(bad, load_arm("planar_4r"))
    bad.write_text("{")
    with pytest.raises(InvalidInputError, match="cannot read the plan"):
        read_plan(bad, load_arm("planar_4r"))


def test_the_plan_json_is_the_printed_one(plan_json, capsys) -> None:
    saved = json.loads(plan_json.read_text())
    assert saved["file"] == str(plan_json)
    d = run_json(
        capsys,
        "plan",
        "planar_4r",
        "--path",
        "line",
        "--size",
        "0.1",
        "--waypoints",
        "31",
        "--duration",
        "3",
        "--start",
        "0.2,0.8,0.6,0.5",
        "--failure-times",
        "4",
        "--json",
    )
    assert d["planned"] == saved["planned"] and d["minimum_norm"] == saved["minimum_norm"]
