"""``ftarm audit --failure MODE``: the table and JSON agree with the library, and bad input is
one line with status 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import IDENTITY_KEYS, assert_one_line_error, run, run_json

import ftarm
from ftarm.failure.modes import audit_failure_mode


@pytest.mark.parametrize("mode", ["free", "slow:0.5", "locked"])
def test_json_is_the_librarys(capsys: pytest.CaptureFixture[str], mode: str) -> None:
    out = run_json(capsys, "audit", "panda", "--failure", mode, "--json")
    arm = ftarm.load_arm("panda")
    expected = audit_failure_mode(arm, arm.pose("ready"), mode).to_dict()
    assert set(out) >= IDENTITY_KEYS
    assert out["failure"] == mode
    assert out["worst_case"] == pytest.approx(expected["worst_case"], abs=1e-12)
    assert out["velocity_capacity"]["healthy"] == pytest.approx(
        expected["velocity_capacity"]["healthy"]
    )
    assert [j["name"] for j in out["joints"]] == list(arm.joint_names)
    assert ("drift" in out["joints"][0]) == (mode == "free")


def test_text_names_units_and_speeds(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(
        capsys, "audit", "panda", "--failure", "free", "--q", "0,-0.3,0,-2.2,0,2,0.8"
    )
    assert status == 0, err
    assert "failure free" in out and "m/s" in out and "rad/s" in out and "rests at" in out
    assert "velocity limits (from the description): 2.175 rad/s" in out
    arm = ftarm.load_arm("panda")
    audit = audit_failure_mode(arm, [0, -0.3, 0, -2.2, 0, 2, 0.8], "free")
    assert f"worst case {audit.worst_case:.4f} ({audit.worst_joint})" in out


def test_given_velocity_limits(capsys: pytest.CaptureFixture[str]) -> None:
    base = run_json(capsys, "audit", "panda", "--failure", "locked", "--json")
    doubled = run_json(
        capsys,
        "audit",
        "panda",
        "--failure",
        "locked",
        "--json",
        "--velocity-limits",
        ",".join(str(2 * v) for v in base["velocity_limits"]),
    )
    assert doubled["velocity_capacity"]["healthy"]["linear"] == pytest.approx(
        2 * base["velocity_capacity"]["healthy"]["linear"]
    )


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--failure", "slow:2"], "between 0 and 1"),
        (["--failure", "limp"], "locked, free or slow:ALPHA"),
        (["--failure", "free", "--velocity-limits", "1,2"], "7 positive velocity limits"),
        (["--failure", "free", "--velocity-limits", "a,b"], "comma-separated numbers"),
        (["--velocity-limits", "1,1,1,1,1,1,1"], "--velocity-limits goes with --failure"),
        (["--failure", "free", "--samples", "10"], "one pose"),
        (["--failure", "free", "--failures", "2"], "one failed joint at a time"),
    ],
)
def test_bad_input(capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    status, out, err = run(capsys, "audit", "panda", *argv)
    assert status == 2
    assert needle in err
    assert_one_line_error(err)
    assert out == ""


def _pendulum(tmp_path: Path, mass: str, velocity: str) -> str:
    inertial = (
        f'<inertial><mass value="{mass}"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" '
        'ixz="0" iyz="0"/></inertial>'
        if mass != "0"
        else ""  # no <inertial>: nothing for a free joint to move
    )
    limit = f'<limit lower="-3" upper="3" effort="1" velocity="{velocity}"/>'
    text = f"""<robot name="pendulum">
  <link name="base"/><link name="l1">{inertial}</link><link name="l2">{inertial}</link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 1 0"/>{limit}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 1 0"/>{limit}</joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>"""
    path = tmp_path / "pendulum.urdf"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("mass", "velocity", "mode", "needle"),
    [
        ("0", "2", "free", "moves no inertia"),
        ("1", "0", "locked", "no velocity limit for j1, j2; give --velocity-limits"),
    ],
)
def test_description_without_what_the_mode_needs(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    mass: str,
    velocity: str,
    mode: str,
    needle: str,
) -> None:
    urdf = _pendulum(tmp_path, mass, velocity)
    argv = ["audit", "--urdf", urdf, "--task", "x,z", "--q", "0.1,0.2", "--failure", mode]
    status, out, err = run(capsys, *argv)
    assert status == 2 and needle in err and out == ""
    assert_one_line_error(err)
    # With what was missing given, it runs.
    if velocity == "0":
        status, out, err = run(capsys, *argv, "--velocity-limits", "1,1")
        assert status == 0, err
