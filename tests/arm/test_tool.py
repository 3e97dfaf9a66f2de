"""Tests of a tool on the tip (``load_arm(tool=)``, ``Arm.with_tool``, ``--tool``): the tool
point's Jacobian against the closed form from the tip's, everywhere the arm travels."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import run, run_json

import ftarm
from ftarm.arm.model import TOOL_FRAME
from ftarm.arm.portable import PortableArm
from ftarm.exceptions import InvalidInputError


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@pytest.mark.parametrize("tool", [(0.0, 0.0, 0.1), (0.05, -0.02, 0.12, 0.3, -0.2, 1.0)])
def test_the_tool_points_jacobian_is_the_tips_moved(tool: tuple[float, ...]) -> None:
    """v_tool = v_tip + w x r with r the tip-to-tool vector in world axes; w is the same."""
    bare = ftarm.load_arm("panda", task="pose")
    tooled = ftarm.load_arm("panda", task="pose", tool=tool)
    assert tooled.tip == TOOL_FRAME and tooled.kin.tool_on == bare.tip
    offset = np.array(tool[:3])
    for q in bare.sample(16, seed=5):
        R, p = bare.tip_pose(q)
        Rt, pt = tooled.tip_pose(q)
        r = R @ offset
        np.testing.assert_allclose(pt, p + r, atol=1e-12)
        rpy = tool[3:] if len(tool) == 6 else (0, 0, 0)
        np.testing.assert_allclose(Rt, R @ pin.rpy.rpyToMatrix(*rpy), atol=1e-12)
        J, Jt = bare.spatial_jacobian(q), tooled.spatial_jacobian(q)
        np.testing.assert_allclose(Jt[3:], J[3:], atol=1e-12)
        np.testing.assert_allclose(Jt[:3], J[:3] - _skew(r) @ J[3:], atol=1e-12)
    Q = bare.sample(8, seed=6)
    batched = tooled.jacobians(Q)  # the compiled kernels see the tool frame too
    np.testing.assert_allclose(batched, np.stack([tooled.jacobian(q) for q in Q]), atol=1e-12)


def test_a_tool_travels_to_other_processes() -> None:
    arm = ftarm.load_arm("planar_3r", tool=(0.1, 0.0, 0.0))
    back = PortableArm.of(arm).build()
    assert back.tip == TOOL_FRAME and back.kin.tool == (0.1, 0.0, 0.0)
    q = arm.pose("middle")
    np.testing.assert_allclose(back.jacobian(q), arm.jacobian(q), atol=1e-14)


def test_a_tool_changes_the_position_answer_of_an_srs_arm() -> None:
    """On the S-R-S arm the position task's worst case is set by the flange's offset from
    the wrist point; a 0.1 m tool moves the tip and the answer with it."""
    q = ftarm.load_arm("srs_7r").pose("middle") + 0.3
    bare = ftarm.fault_tolerance(ftarm.load_arm("srs_7r", task="position").jacobian(q))
    tooled = ftarm.load_arm("srs_7r", task="position", tool=(0, 0, 0.1))
    assert float(ftarm.fault_tolerance(tooled.jacobian(q)).worst_case) > float(bare.worst_case)


def test_a_toml_entry_brings_its_tool(tmp_path: Path) -> None:
    from ftarm.arm.registry import robots_dir

    shutil.copytree(robots_dir() / "planar_3r", tmp_path / "planar_3r")
    text = (robots_dir() / "planar_3r.toml").read_text(encoding="utf-8")
    toml = tmp_path / "mine.toml"
    text = text.replace('name = "planar_3r"', 'name = "mine"\ntool = [0.2, 0, 0]')
    toml.write_text(text)  # the key before any [table]
    arm = ftarm.load_arm(toml)
    assert arm.tip == TOOL_FRAME and arm.kin.tool == (0.2, 0.0, 0.0)
    override = ftarm.load_arm(toml, tool=(0.0, 0.0, 0.0))
    assert override.kin.tool == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("tool", [(1.0, 2.0), (0, 0, float("nan")), ("a", 0, 0), (0,) * 7])
def test_a_bad_tool_is_refused(tool: tuple) -> None:
    with pytest.raises(InvalidInputError, match="`tool` is x,y,z"):
        ftarm.load_arm("planar_3r", tool=tool)


def test_cli_tool(capsys: pytest.CaptureFixture[str]) -> None:
    d = run_json(capsys, "audit", "panda", "--task", "position", "--tool", "0,0,0.1", "--json")
    arm = ftarm.load_arm("panda", task="position", tool=(0, 0, 0.1))
    assert d["tip"] == TOOL_FRAME
    assert d["worst_case"] == pytest.approx(
        float(ftarm.fault_tolerance(arm.jacobian(arm.pose("ready"))).worst_case)
    )
    code, out, err = run(capsys, "audit", "panda", "--tool", "0,0")
    assert code == 2 and "--tool is x,y,z" in err and err.count("\n") == 1


def test_a_tool_longer_than_the_arm_gets_a_note(capsys: pytest.CaptureFixture[str]) -> None:
    """A tool in millimetres (0,0,100 for 10 cm) ran as a 100 m tool without a word."""
    assert ftarm.load_arm("panda", tool=(0, 0, 0.1)).notes == ()
    (note,) = ftarm.load_arm("panda", tool=(0, 0, 100)).notes
    assert note.startswith("the tool is 100 m long, longer than the arm (1.09 m")
    assert "millimetres" in note and "metres" in note
    code, _, err = run(capsys, "audit", "panda", "--task", "position", "--tool", "0,0,100")
    assert code == 0 and "ftarm: note: the tool is 100 m long" in err
