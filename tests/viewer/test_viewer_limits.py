"""Tests of a limits design in a 3-D scene (``ftarm.viewer.limits``, ``ftarm show --limits``):
the tolerant cells are solid, the stranded ones points, the panel gives every range inside its
limits, and the arm stands at a tolerant cell's healthy pose."""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run

from ftarm import viewer
from ftarm.arm.arm import load_arm


def _design(folder: Path, tolerant: int = 1, **identity: object) -> Path:
    """A limits JSON and CSV of the Panda's form: three cells, two tolerant (none with
    ``tolerant=0``), one stranded; ``identity`` adds keys such as ``tip`` and ``tool``."""
    arm = load_arm("panda")
    q = arm.pose("ready")
    names = arm.joint_names
    limits = {j: [float(a) - 0.1, float(a) + 0.1] for j, a in zip(names, q, strict=True)}
    limits["panda_joint4"] = [-2.5, -1.5]
    limits["panda_joint3"] = [float(q[2]) - 0.01, float(q[2]) + 0.01]  # the most narrowed
    rows = [(0.4, 0.0, 0.4, 1, tolerant), (0.45, 0.0, 0.4, 1, tolerant), (0.5, 0.0, 0.4, 1, 0)]
    lines = [",".join(["x", "y", "z", "healthy", "tolerant", "stranded_by"]
                      + [f"q_{j}" for j in names])]  # fmt: skip
    for x, y, z, h, t in rows:
        lines.append(",".join([f"{x}", f"{y}", f"{z}", str(h), str(t), ""]
                              + [repr(float(v)) for v in q]))  # fmt: skip
    csv_path = folder / "panda_limits.csv"
    csv_path.write_text("\n".join(lines) + "\n")
    path = folder / "panda_limits.json"
    path.write_text(json.dumps({"robot": "panda", "limits": limits, "csv": str(csv_path),
                                "cube_size": 0.05, **identity}))  # fmt: skip
    return path


def test_show_draws_the_tolerant_cells_and_the_ranges(tmp_path: Path, capsys) -> None:
    page = tmp_path / "limits.html"
    code, out, err = run(capsys, "show", "panda", "--limits", str(_design(tmp_path)), "--html",
                         str(page))  # fmt: skip
    assert code == 0, err
    assert "2 failure-tolerant cells (green cubes), 1 reachable inside the box but stranded" in out
    assert "panda_joint4 -2.500:-1.500" in out
    assert "locked: panda_joint3" in out  # the most narrowed joint (0.02 of 5.8 rad)
    commands = viewer.decode_page_commands(page.read_text(encoding="utf-8"))
    paths = {c["path"] for c in commands if c["type"] == "set_object"}
    assert "/meshcat/ftarm/limits/tolerant" in paths and "/meshcat/ftarm/limits/stranded" in paths
    (panel,) = [c["value"] for c in commands if c.get("property") == "ftarm_colorbar"]
    text = html.unescape(panel)
    assert text.count("panda_joint") == 7 and "-2.500:-1.500" in text


def test_the_panel_places_each_range_inside_its_limits() -> None:
    boxes = [viewer.JointBox("j1", -1.0, 0.0, -2.0, 2.0), viewer.JointBox("j2", -2, 2, -2, 2)]
    text = viewer.ranges_html(boxes, 3, 5)
    assert "left: 25.00%; width: 25.00%" in text and "left: 0.00%; width: 100.00%" in text
    assert "3 failure tolerant" in text and "2 reachable" in text
    assert boxes[0].narrowed and not boxes[1].narrowed
    viz = viewer.offline_visualizer()
    centres = np.array([[0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]])
    drawn = viewer.draw_limits(viz, centres, np.array([1, 0, 0], bool), np.ones(3, bool), 0.05,
                               boxes)  # fmt: skip
    assert (drawn.tolerant, drawn.stranded) == (1, 2)


def test_a_design_for_another_arm_is_one_line(tmp_path: Path, capsys) -> None:
    code, out, err = run(capsys, "show", "planar_3r", "--limits", str(_design(tmp_path)),
                         "--html", str(tmp_path / "x.html"))  # fmt: skip
    assert code == 2 and out == ""
    assert_one_line_error(err)
    assert "not this arm's" in err
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize("extra", [("--map", "{json}")])
def test_map_and_limits_together_are_refused(tmp_path: Path, capsys, extra) -> None:
    path = str(_design(tmp_path))
    code, out, err = run(capsys, "show", "panda", "--limits", path,
                         *[a.format(json=path) for a in extra])  # fmt: skip
    assert code == 2 and "--map or --limits" in err


#: The identity keys of a design made with ``--tool 0,0,0.1`` on the Panda.
TOOLED = {"tip": "ftarm_tool", "tool": [0.0, 0.0, 0.1], "tool_on": "panda_hand_tcp"}


def test_a_design_made_with_a_tool_needs_the_tool(tmp_path: Path, capsys) -> None:
    # its witnesses put the tool point on the cells: drawn without the tool, the arm's tip
    # would not be on them (the output said nothing)
    path = str(_design(tmp_path, **TOOLED))
    page = tmp_path / "x.html"
    code, out, err = run(capsys, "show", "panda", "--limits", path, "--html", str(page))
    assert code == 2 and out == ""
    assert_one_line_error(err)
    assert "another tip or tool" in err and "--tip panda_hand_tcp --tool 0,0,0.1" in err
    assert not page.exists()
    code, out, err = run(capsys, "show", "panda", "--tool", "0,0,0.1", "--limits", path,
                         "--html", str(page))  # fmt: skip
    assert code == 0, err
    # and a design without a tool is refused on the arm with one
    (tmp_path / "plain").mkdir()
    plain = _design(tmp_path / "plain", tip="panda_hand_tcp", tool=None, tool_on=None)
    code, out, err = run(capsys, "show", "panda", "--tool", "0,0,0.1", "--limits", str(plain),
                         "--html", str(tmp_path / "y.html"))  # fmt: skip
    assert code == 2 and "tool none (here 0,0,0.1)" in err


def test_a_design_without_tolerant_cells_says_where_the_arm_stands(tmp_path: Path, capsys) -> None:
    code, out, err = run(capsys, "show", "panda", "--limits", str(_design(tmp_path, tolerant=0)),
                         "--html", str(tmp_path / "x.html"))  # fmt: skip
    assert code == 0, err
    assert "a failure-tolerant cell's pose" not in out
    assert "a stranded cell's pose (no cell is failure tolerant)" in out
    assert "0 failure-tolerant cells (green cubes), 3 reachable inside the box" in out


def test_a_design_without_poses_is_drawn_at_the_middle_of_its_box(tmp_path: Path, capsys) -> None:
    # a planar 3R's design: its CSV has no poses, whatever it makes tolerant
    out = tmp_path / "out"
    code, _, err = run(capsys, "limits", "planar_3r", "--region", "-1:1,-1:1", "--cube-size",
                       "0.2", "--samples", "10", "--polish", "1", "--out", str(out))  # fmt: skip
    assert code == 0, err
    design = str(out / "planar_3r_limits.json")
    code, text, err = run(capsys, "show", "planar_3r", "--limits", design, "--html",
                          str(tmp_path / "x.html"))  # fmt: skip
    assert code == 0, err
    assert "at the middle of the designed box (the design records no poses)" in text


def test_the_legend_is_in_the_designs_task_unless_given(tmp_path: Path, capsys) -> None:
    # a spatial design is in the position task; the Panda loads in the pose task
    path = str(_design(tmp_path, task="position", length=0.5))
    page = str(tmp_path / "x.html")
    code, out, err = run(capsys, "show", "panda", "--limits", path, "--html", page)
    assert code == 0, err
    assert "task position (m = 3), L = 0.5 m" in out.splitlines()[0]
    code, out, err = run(capsys, "show", "panda", "--task", "pose", "--limits", path, "--html",
                         page, "--force")  # fmt: skip
    assert code == 0, err
    assert "task pose (m = 6)" in out.splitlines()[0]
