"""``ftarm plan --ik pink`` on a user's own URDF (a name no registry knows): the plan records
who moved the arm and the tool it was made with, so ``show --plan`` refuses another tool."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run

pytest.importorskip("pink")
pytest.importorskip("daqp")


@pytest.mark.slow
def test_a_pink_plan_records_its_tool_and_its_ik(capsys, tmp_path: Path) -> None:
    from ftarm.arm.registry import get_spec

    urdf = tmp_path / "my_srs.urdf"
    shutil.copy(get_spec("srs_7r").urdf, urdf)
    arm = ["--urdf", str(urdf), "--task", "position"]
    out = tmp_path / "plan"
    code, text, err = run(capsys, "plan", *arm, "--tool", "0,0,0.1", "--path", "circle",
                          "--size", "0.03", "--effort", "0.3", "--waypoints", "20",
                          "--failure-times", "1", "--ik", "pink", "--out", str(out))  # fmt: skip
    assert code == 0, err
    assert "motions by pink" in text
    d = json.loads((out / "my_srs_plan.json").read_text())
    assert (d["ik"], d["tip"], d["tool"], d["tool_on"]) == ("pink", "ftarm_tool", [0, 0, 0.1],
                                                          "flange")  # fmt: skip
    # replayed with another tool (the tip is ftarm_tool either way): refused in one line
    page = tmp_path / "p.html"
    code, text, err = run(capsys, "show", *arm, "--tool", "0,0,0.2", "--plan",
                          str(out / "my_srs_plan.json"), "--html", str(page))  # fmt: skip
    assert code == 2 and text == ""
    assert_one_line_error(err)
    assert "tool 0,0,0.1 (here 0,0,0.2)" in err and not page.exists()


@pytest.mark.parametrize(
    ("task", "match"),
    [("planar", "--ik pink follows a path in the position or pose task"),
     ("x,y,z,wz", "holds part of the orientation")],
)  # fmt: skip
def test_a_task_pink_cannot_follow_is_refused_before_any_work(capsys, tmp_path, task, match):
    from ftarm.arm.registry import get_spec

    out = tmp_path / "plan"
    code, text, err = run(capsys, "plan", "--urdf", str(get_spec("srs_7r").urdf), "--task", task,
                          "--path", "circle", "--ik", "pink", "--out", str(out))  # fmt: skip
    assert code == 2 and text == ""  # no "start at its best pose" line: nothing was searched
    assert_one_line_error(err)
    assert match in err and not out.exists()
