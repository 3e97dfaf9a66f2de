"""Every example in the README and docs/ runs.

Python blocks are executed as they are written. Each ``ftarm ...`` line of a bash block runs
in-process in a scratch folder that holds the files the examples name (``arm.urdf``,
``motion.csv``); shell pipes and redirections are dropped. The few commands that cannot run
here are listed in :data:`NOT_RUN` with the test that covers them instead, and a listed
command that no document shows any more fails the suite. Paths under ``/tmp/`` are moved
into the scratch folder.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from ftarm.cli import main

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "robots" / "README.md"]

#: Commands shown in the docs that this test does not run, and why.
NOT_RUN = {
    "ftarm limits panda --region 0.3:0.6,-0.15:0.15,0.2:0.5 --start panda_joint4=-2.5:-1.5 "
    "--out limits/": "216 cubes, five reach sweeps (minutes); scripts/bench/bench_limits.py "
    "--panda runs it, test_cli_limits_spatial runs a small region",
    "ftarm show panda --limits limits/panda_limits.json --html limits.html": "needs the limits "
    "run above; test_viewer_limits runs show --limits on a design it writes",
    "ftarm limits planar_3r --region -1:1,-1:1 --cube-size 0.01 --out limits/": "40000 squares "
    "(a minute on a loaded machine); test_cli_limits runs the command on coarser grids",
    "ftarm atlas --force": "rewrites the committed docs/atlas.md; test_atlas checks it",
    "ftarm atlas --check": "all 15 arms in every task (minutes); test_atlas checks a subset",
    "ftarm show panda --lock 4 --open": "a live server until Ctrl-C; test_viewer covers it",
    "ftarm audit panda --samples 4000000 --workers 2": "4M poses on a local cluster (a minute); "
    "test_executor runs the same path on a small audit",
    "ftarm audit panda --samples 100000000 --scheduler tcp://10.0.0.5:8786": "needs a running "
    "cluster at that address; test_executor starts dask scheduler and dask worker itself",
    "ftarm atlas --force --workers 2": "rewrites the committed docs/atlas.md on a local cluster; "
    "test_executor compares the cluster's atlas rows with the embedded ones",
    "ftarm audit arm7/arm.toml --pose nominal": "needs the arm the synthesize example writes; "
    "test_synthesis loads written arms back through their TOML and the audit command",
    "ftarm show arm7/arm.urdf --lock joint4 --scale 0.4 --html arm7.html": "needs the arm the "
    "synthesize example writes; test_synthesis draws a written arm",
    "ftarm map panda --task position --out maps/": "the Panda's whole reach (minutes); "
    "scripts/bench/bench_map.py measures it, test_workmap runs the same command on a region",
    "ftarm map panda --task position --region -0.1:0.9,-0.6:0.6,0:0.9 --cube-size 0.1 "
    "--out maps/": (
        "the README's figure, 1080 cubes in the cell (minutes); test_workmap runs the command on "
        "a region, notebooks/04 the map in the cell"
    ),
    "ftarm show panda --task position --map maps/panda_map.csv --html map.html": "needs the CSV "
    "of an earlier command; test_workmap draws the map of the issue's command",
    "ftarm audit panda --samples 100000000 --scheduler tls://scheduler.example.org:8786": "needs "
    "a running TLS cluster; test_executor starts dask scheduler and dask worker itself",
    "ftarm reach panda --region 0.3:0.6,-0.15:0.15,0.2:0.5 --cube-size 0.05 --out reach/": "216 "
    "targets in the cell (a minute on a loaded machine); scripts/bench/bench_reach.py times it, "
    "test_cli_reach runs regions",
    "ftarm show panda --plan plan/panda_plan.json --fail panda_joint4 --at-time 3 --html "
    "recovery.html": "needs the JSON of an earlier command; test_viewer_plan plays a plan and a "
    "failure",
    "ftarm audit --urdf rtbdata/xacro/kuka_description/kuka_kr6/urdf/kr6r700sixx.xacro": "a "
    "path inside rtb-data's installed folder; test_ros_descriptions loads that very file",
    "ftarm audit --urdf my_ws/src/arm_description/urdf/arm.urdf.xacro --package-dir my_ws/src": (
        "a user's workspace; test_packages builds one and loads it with --package-dir"
    ),
    "ftarm audit --urdf arm.urdf.xacro --package arm_support=/opt/vendor/arm_support": "a "
    "vendor's folder; test_packages gives --package NAME=DIR",
}

#: A small arm with the frame and joint names the docs' URDF examples use.
ARM_URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/><link name="upper"/><link name="fore"/><link name="hand"/><link name="tool0"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist" type="revolute"><parent link="fore"/><child link="hand"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="roll" type="revolute"><parent link="hand"/><child link="tool0"/>
    <origin xyz="0.1 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def _blocks(lang: str) -> list[tuple[str, str]]:
    out = []
    for doc in DOCS:
        for match in re.finditer(r"```(\w+)\n(.*?)```", doc.read_text(encoding="utf-8"), re.S):
            if match.group(1) == lang:
                out.append((doc.relative_to(ROOT).as_posix(), match.group(2)))
    return out


def _commands() -> list[tuple[str, str]]:
    commands = []
    for doc, body in _blocks("bash"):
        for line in body.splitlines():
            line = line.split(" #")[0].strip()
            for part in line.split("&&"):
                part = re.split(r"\s[|>]\s?", part.strip())[0].strip()
                if part.startswith("ftarm ") or part == "ftarm":
                    commands.append((doc, part))
    return commands


COMMANDS = _commands()
RUN = [(doc, command) for doc, command in COMMANDS if command not in NOT_RUN]


def test_the_docs_show_examples() -> None:
    assert len(_blocks("python")) >= 2
    assert len(COMMANDS) >= 25
    shown = {command for _, command in COMMANDS}
    assert set(NOT_RUN) <= shown, f"stale NOT_RUN entries: {set(NOT_RUN) - shown}"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("doc", "code"), _blocks("python"), ids=lambda v: v if v.endswith(".md") else ""
)
def test_python_example_runs(
    doc: str, code: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    exec(compile(code, doc, "exec"), {"__name__": "__docs__"})


@pytest.fixture
def scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder holding the files the docs' commands name."""
    import ftarm

    (tmp_path / "arm.urdf").write_text(ARM_URDF, encoding="utf-8")
    arm = ftarm.load_arm("panda")
    Q = arm.sample(40, seed=0)
    rows = [",".join(["time", *arm.joint_names])]
    rows += [",".join(f"{v:.6f}" for v in (0.1 * i, *q)) for i, q in enumerate(Q)]
    (tmp_path / "motion.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    (tmp_path / "cell.toml").write_text(
        '[[obstacle]]\nname = "table"\ntype = "plane"\nnormal = [0, 0, 1]\n\n'
        '[[obstacle]]\nname = "fixture"\ntype = "box"\nsize = [0.3, 0.4, 0.1]\n'
        "position = [0.55, 0, 0.05]\n",
        encoding="utf-8",
    )
    (tmp_path / "targets.csv").write_text(
        "x,y,z\n0.45,0.0,0.4\n0.5,0.1,0.3\n0.3,-0.2,0.6\n", encoding="utf-8"
    )
    planar = ftarm.load_arm("planar_4r")
    _, tip = planar.tip_pose(np.array([0.2, 0.8, 0.6, 0.5]))
    steps = [f"{0.1 * k:.1f},{tip[0] + 0.005 * k:.6f},{tip[1]:.6f}" for k in range(11)]
    (tmp_path / "path.csv").write_text("t,x,y\n" + "\n".join(steps) + "\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.slow
@pytest.mark.parametrize(("doc", "command"), RUN, ids=[c for _, c in RUN])
def test_command_example_runs(
    doc: str, command: str, scratch: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [a.replace("/tmp/", f"{scratch}/") for a in shlex.split(command)[1:]]
    status = main(args)
    out, err = capsys.readouterr()
    assert status == 0, f"{doc}: {command!r} exited {status}: {err}"
    assert out.strip() or err.strip()
    assert np.isfinite(status)
