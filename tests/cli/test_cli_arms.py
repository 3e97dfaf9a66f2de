"""Tests of the arm commands of the command line: ``robots`` and ``audit`` at one pose.

Run in-process through ``ftarm.cli.main(argv)``. Every ``--json`` run must print exactly one
JSON object on stdout; every error exactly one line ``ftarm: error: ...`` on stderr.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.arm import load_arm
from ftarm.arm.registry import robots_dir

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

PANDA_READY = "0,-0.785398163397448,0,-2.35619449019234,0,1.5707963267949,0.785398163397448"
PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def run_error(capsys, *argv: str, status: int = 2) -> str:
    code, out, err = run(capsys, *argv)
    assert code == status, (code, out, err)
    assert out == ""
    assert_one_line_error(err)
    return err


def registry_files() -> dict[str, dict]:
    """The registry read straight from robots/*.toml."""
    out = {}
    for path in sorted(robots_dir().glob("*.toml")):
        with path.open("rb") as handle:
            spec = tomllib.load(handle)
        out[spec["name"]] = spec
    return out


# --------------------------------------------------------------------------------------------
# robots
# --------------------------------------------------------------------------------------------


def test_robots_lists_every_registry_name(capsys):
    status, out, err = run(capsys, "robots")
    assert status == 0, err
    names = registry_files()
    assert len(names) >= 10
    listed = {line.split()[0] for line in out.splitlines() if line.strip()}
    assert set(names) <= listed


def test_robots_json(capsys):
    payload = run_json(capsys, "robots", "--json")
    assert list(payload) == ["robots"]
    files = registry_files()
    entries = {e["robot"]: e for e in payload["robots"]}
    assert set(entries) == set(files)
    assert len(entries) == len(payload["robots"])
    for name, e in entries.items():
        assert {"robot", "n", "joint_names", "tip", "task", "description"} <= set(e)
        spec = files[name]
        assert e["n"] == len(spec["joints"])
        assert e["joint_names"] == spec["joints"]
        assert e["tip"] == spec["tip"]
        assert e["task"] == spec["task"]
        assert e["description"] == spec["description"]


# --------------------------------------------------------------------------------------------
# audit at one pose
# --------------------------------------------------------------------------------------------


def test_audit_panda_text(capsys):
    status, out, err = run(capsys, "audit", "panda")
    assert status == 0, err
    for name in PANDA_JOINTS:
        assert name in out
    assert "worst case" in out
    assert "Traceback" not in err


def test_audit_panda_default_pose_is_ready(capsys):
    default = run_json(capsys, "audit", "panda", "--json")
    ready = run_json(capsys, "audit", "panda", "--pose", "ready", "--json")
    assert default == ready


def test_audit_panda_given_q(capsys):
    payload = run_json(capsys, "audit", "panda", "--q", PANDA_READY, "--json")
    ready = run_json(capsys, "audit", "panda", "--pose", "ready", "--json")
    np.testing.assert_allclose(payload["q"], ready["q"], atol=1e-15)
    assert payload["worst_case"] == pytest.approx(ready["worst_case"], abs=1e-12)
    status, out, err = run(capsys, "audit", "panda", "--q", PANDA_READY)
    assert status == 0, err
    assert "worst case" in out


def test_audit_panda_other_q_changes_result(capsys):
    q = "0.3,-0.5,0.2,-2.0,0.4,1.8,0.1"
    payload = run_json(capsys, "audit", "panda", "--q", q, "--json")
    np.testing.assert_allclose(payload["q"], [float(v) for v in q.split(",")])
    assert payload["worst_case"] > 0  # not the singular ties of 'ready'


def test_audit_unknown_pose_lists_valid_ones(capsys):
    err = run_error(capsys, "audit", "panda", "--pose", "nope")
    assert "nope" in err
    assert "ready" in err and "middle" in err


@pytest.mark.parametrize("q", ["1,2", "a,b", "1,2,3,4,5,6,7,8", "nan,0,0,-1,0,1,0"])
def test_audit_bad_q(capsys, q):
    run_error(capsys, "audit", "panda", "--q", q)


def test_audit_q_outside_limits(capsys):
    q = "0,-0.785398163397448,0,0.0,0,1.5707963267949,0.785398163397448"  # joint4 upper -0.0698
    err = run_error(capsys, "audit", "panda", "--q", q)
    assert "--allow-outside-limits" in err
    assert "panda_joint4" in err
    payload = run_json(capsys, "audit", "panda", "--q", q, "--allow-outside-limits", "--json")
    assert payload["q"][3] == 0.0
    status, out, err = run(capsys, "audit", "panda", "--q", q, "--allow-outside-limits")
    assert status == 0, err
    assert "worst case" in out


def test_audit_pose_and_q_together(capsys):
    run_error(capsys, "audit", "panda", "--pose", "ready", "--q", PANDA_READY)


def test_audit_bad_task(capsys):
    err = run_error(capsys, "audit", "panda", "--task", "bogus")
    assert "bogus" in err


def test_audit_task_position(capsys):
    payload = run_json(capsys, "audit", "panda", "--task", "position", "--json")
    assert payload["task"] == "position" and payload["m"] == 3
    assert payload["ideal"] == pytest.approx(math.sqrt(4 / 7), abs=1e-15)


@pytest.mark.parametrize("length", ["0", "-1", "nan", "inf"])
def test_audit_bad_length(capsys, length):
    run_error(capsys, "audit", "panda", "--length", length)


def test_audit_length_scales_linear_rows(capsys):
    a = run_json(capsys, "audit", "panda", "--length", "0.5", "--json")
    b = run_json(capsys, "audit", "panda", "--length", "1.0", "--json")
    assert a["length"] == 0.5 and b["length"] == 1.0
    Ja, Jb = np.array(a["jacobian"]), np.array(b["jacobian"])
    np.testing.assert_allclose(Ja[:3], 2 * Jb[:3], atol=1e-14)
    np.testing.assert_allclose(Ja[3:], Jb[3:], atol=1e-14)


@pytest.mark.parametrize("failures", ["0", "7", "-1"])
def test_audit_bad_failures(capsys, failures):
    run_error(capsys, "audit", "panda", "--failures", failures)


def test_audit_two_failures(capsys):
    payload = run_json(capsys, "audit", "panda", "--failures", "2", "--json")
    crit = payload["critical_index"]
    assert isinstance(crit, list) and len(crit) == 2
    assert all(isinstance(j, int) and 0 <= j < 7 for j in crit)
    assert crit[0] != crit[1]
    names = payload["joint_names"]
    assert payload["critical_joint"] == f"{names[crit[0]]}+{names[crit[1]]}"
    assert len(payload["locked_sigma_min"]) == math.comb(7, 2)
    assert payload["worst_case"] == pytest.approx(min(payload["locked_sigma_min"]), abs=0)
    status, out, err = run(capsys, "audit", "panda", "--failures", "2")
    assert status == 0, err
    assert "worst case" in out


def test_audit_too_many_subsets(capsys):
    err = run_error(capsys, "audit", "panda", "--failures", "3", "--max-subsets", "10")
    assert "--max-subsets" in err


def test_audit_unknown_robot_suggests(capsys):
    err = run_error(capsys, "audit", "pnda")
    assert "panda" in err


def test_audit_urdf(capsys):
    path = robots_dir() / "planar_3r" / "planar_3r.urdf"
    payload = run_json(
        capsys,
        "audit",
        "--urdf",
        str(path),
        "--tip",
        "tip",
        "--task",
        "planar",
        "--length",
        "1",
        "--q",
        "0.3,1.2,1.2",
        "--json",
    )
    assert payload["task"] == "planar" and payload["m"] == 2 and payload["n"] == 3
    assert payload["tip"] == "tip"
    assert payload["joint_names"] == ["joint1", "joint2", "joint3"]
    registry = run_json(capsys, "audit", "planar_3r", "--pose", "ready", "--json")
    assert payload["worst_case"] == pytest.approx(registry["worst_case"], abs=1e-12)
    assert payload["critical_joint"] == registry["critical_joint"]
    # Planar 3R with links 1/3 m at q = (0.3, 1.2, 1.2): Jacobian by hand.
    a = 1 / 3
    c = np.cumsum([0.3, 1.2, 1.2])
    J = np.array(
        [
            [-a * np.sin(c[i:]).sum() for i in range(3)],
            [a * np.cos(c[i:]).sum() for i in range(3)],
        ]
    )
    np.testing.assert_allclose(payload["jacobian"], J, atol=1e-12)
    locked = [np.linalg.svd(np.delete(J, f, 1), compute_uv=False)[1] for f in range(3)]
    np.testing.assert_allclose(payload["locked_sigma_min"], locked, atol=1e-10)


def test_audit_urdf_default_tip_text(capsys):
    path = robots_dir() / "planar_3r" / "planar_3r.urdf"
    status, out, err = run(capsys, "audit", "--urdf", str(path), "--task", "planar")
    assert status == 0, err
    assert "joint1" in out and "worst case" in out


def test_audit_urdf_missing_file(capsys, tmp_path):
    err = run_error(capsys, "audit", "--urdf", str(tmp_path / "missing.urdf"))
    assert "missing.urdf" in err


def test_audit_urdf_unknown_tip(capsys):
    path = robots_dir() / "planar_3r" / "planar_3r.urdf"
    err = run_error(capsys, "audit", "--urdf", str(path), "--tip", "tipp")
    assert "tipp" in err


def test_audit_needs_robot_or_urdf(capsys):
    run_error(capsys, "audit")
    path = robots_dir() / "planar_3r" / "planar_3r.urdf"
    run_error(capsys, "audit", "panda", "--urdf", str(path))


def test_audit_out_without_samples(capsys, tmp_path):
    run_error(capsys, "audit", "panda", "--out", str(tmp_path))


def test_audit_isotropic_efficiency_is_one(capsys):
    payload = run_json(capsys, "audit", "planar_3r_isotropic", "--pose", "isotropic", "--json")
    assert payload["efficiency"] == pytest.approx(1.0, abs=1e-9)
    assert payload["ideal"] == pytest.approx(math.sqrt(1 / 3), abs=1e-15)
    sigma = payload["sigma"]
    assert sigma[0] == pytest.approx(sigma[1], abs=1e-9)
    np.testing.assert_allclose(payload["locked_sigma_min"], payload["worst_case"], atol=1e-9)


def test_audit_ur5_pose_task_notes_no_redundancy(capsys):
    status, out, err = run(capsys, "audit", "ur5")
    assert status == 0, err
    assert "no redundancy" in out
    payload = run_json(capsys, "audit", "ur5", "--json")
    assert payload["worst_case"] == 0.0 and payload["ideal"] == 0.0


@pytest.mark.slow
def test_audit_json_matches_library(capsys):
    arm = load_arm("kinova")
    payload = run_json(capsys, "audit", "kinova", "--json")
    from ftarm.audit.audit import audit_pose
    from ftarm.cell.collision import arm_collision_model

    expected = audit_pose(arm, arm.pose("ready"), collisions=arm_collision_model(arm)).to_dict()
    assert set(payload) == set(expected)
    assert payload["closest_pair"] == expected["closest_pair"]
    assert payload["worst_case"] == pytest.approx(expected["worst_case"], abs=1e-14)
    assert payload["critical_joint"] == expected["critical_joint"]
