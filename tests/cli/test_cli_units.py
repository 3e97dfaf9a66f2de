"""The worst case in physical units, and the note when the tip offset caps it.

The physical figures are checked against a direct SVD of Pinocchio's own (unnormalised) tip
Jacobian; the offset cap against its defining inequality at random poses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import rtbdata
from cli_helpers import run, run_json

from ftarm import load_arm
from ftarm.arm.registry import get_spec
from ftarm.audit.offset import offset_cap

#: srs_7r's best position-task pose (ftarm optimize srs_7r --task position, seed 0): its
#: worst case is the 0.126 m wrist-centre-to-flange offset over L = 0.5 m.
SRS_BEST = (
    -2.608058354381606,
    -0.31596485204896385,
    1.644590656380426,
    1.275896925926686,
    -1.251883000227175,
    -1.5707963272403789,
    0.5474818052087698,
)

#: The KUKA iiwa 14 of rtb-data's ROS descriptions, and its best position-task pose.
IIWA = (
    Path(rtbdata.__file__).parent
    / "xacro"
    / "kuka_description"
    / "kuka_lbr_iiwa"
    / "urdf"
    / "lbr_iiwa_14_r820.xacro"
)
IIWA_BEST = (-0.845324, -0.216155, 1.494820, -1.994200, 1.905462, -1.570796, 0.099797)


def _q(values: tuple[float, ...]) -> str:
    return ",".join(repr(float(v)) for v in values)


def _pinocchio_jacobian(robot: str, q: tuple[float, ...]) -> np.ndarray:
    """The tip's 6 x n Jacobian [m/rad, rad/rad] of the arm joints, from Pinocchio itself (the
    other joints, a gripper's fingers, at 0)."""
    spec = get_spec(robot)
    names = load_arm(robot).joint_names
    model = pin.buildModelFromUrdf(str(spec.urdf))
    data = model.createData()
    full = pin.neutral(model)
    joints = [model.joints[model.getJointId(name)] for name in names]
    for joint, value in zip(joints, q, strict=True):
        full[joint.idx_q] = value
    J = pin.computeFrameJacobian(
        model, data, full, model.getFrameId(spec.tip), pin.LOCAL_WORLD_ALIGNED
    )
    return J[:, [joint.idx_v for joint in joints]]


def _locked_min(J: np.ndarray) -> float:
    """min over f of the smallest singular value of J without column f (brute force)."""
    n = J.shape[1]
    return min(np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[-1] for f in range(n))


def test_position_worst_case_in_m_per_s_matches_pinocchio(capsys: pytest.CaptureFixture) -> None:
    payload = run_json(
        capsys, "audit", "srs_7r", "--task", "position", "--q", _q(SRS_BEST), "--json"
    )
    phys = payload["worst_case_physical"]
    J = _pinocchio_jacobian("srs_7r", SRS_BEST)[:3]  # m/s of tip per rad/s, no L anywhere
    assert phys["unit"] == "m/s per rad/s"
    assert phys["angular"] is None
    assert phys["value"] == pytest.approx(_locked_min(J), rel=1e-9)
    assert phys["value"] == pytest.approx(payload["worst_case"] * payload["length"], rel=1e-12)
    status, out, _ = run(capsys, "audit", "srs_7r", "--task", "position", "--q", _q(SRS_BEST))
    assert status == 0
    assert "(x L = 0.5 m: 0.126 m/s of tip speed per rad/s of joint speed" in out


def test_physical_does_not_depend_on_l_for_position(capsys: pytest.CaptureFixture) -> None:
    a = run_json(capsys, "audit", "srs_7r", "--task", "position", "--length", "0.2", "--json")
    b = run_json(capsys, "audit", "srs_7r", "--task", "position", "--length", "2", "--json")
    assert a["worst_case"] != pytest.approx(b["worst_case"])
    assert a["worst_case_physical"]["value"] == pytest.approx(b["worst_case_physical"]["value"])


@pytest.mark.slow  # the panda's meshes load for the clearance
def test_pose_task_gives_both_parts_and_bounds_every_linear_speed(
    capsys: pytest.CaptureFixture,
) -> None:
    q = _q(tuple(load_arm("panda").sample(1, seed=5)[0]))
    payload = run_json(capsys, "audit", "panda", "--q", q, "--json")
    assert payload["worst_case"] > 0.01  # not singular: every twist reachable
    s, L = payload["worst_case"], payload["length"]
    phys = payload["worst_case_physical"]
    assert phys["linear"] == {"value": pytest.approx(s * L), "unit": "m/s per rad/s"}
    assert phys["angular"] == {"value": pytest.approx(s), "unit": "rad/s per rad/s"}
    # Meaning: with the worst joint locked, any pure tip translation of v m/s (no rotation)
    # needs at most v / (s L) rad/s of joint speed; any pure rotation at most w / s.
    J = _pinocchio_jacobian("panda", tuple(payload["q"]))
    f = payload["joint_names"].index(payload["critical_joint"])
    locked = np.delete(J, f, axis=1)
    rng = np.random.default_rng(0)
    for _ in range(50):
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        for twist, per in ((np.r_[e, 0, 0, 0], s * L), (np.r_[0, 0, 0, e], s)):
            qdot = np.linalg.lstsq(locked, twist, rcond=None)[0]
            assert np.allclose(locked @ qdot, twist, atol=1e-9)
            assert 1 / np.linalg.norm(qdot) >= per * (1 - 1e-9)
    status, out, _ = run(capsys, "audit", "panda", "--q", q)
    assert status == 0
    assert "m/s of tip speed (x L = 0.5 m) or" in out and "rad/s of tip rotation" in out


def test_optimize_json_and_text_carry_the_physical_worst_case(
    capsys: pytest.CaptureFixture,
) -> None:
    args = ("optimize", "planar_3r", "--effort", "0.05", "--no-collisions")
    payload = run_json(capsys, *args, "--json")
    assert payload["worst_case_physical"]["value"] == pytest.approx(
        payload["worst_case"] * payload["length"]
    )
    status, out, _ = run(capsys, *args)
    assert status == 0
    assert "m/s of tip speed per rad/s of joint speed, in the weakest direction" in out


@pytest.mark.parametrize(("robot", "task"), [("planar_3r", "planar"), ("spatial_4r", "position")])
def test_the_offset_cap_is_a_bound_on_other_arms(robot: str, task: str) -> None:
    arm = load_arm(robot, task=task)
    for q in arm.sample(64, seed=4):
        cap = offset_cap(arm, q)
        if cap is not None:
            assert cap.worst_case == pytest.approx(_locked_min(arm.jacobian(q)), rel=1e-12)
            assert cap.worst_case <= cap.cap * (1 + 1e-9)


def test_the_offset_cap_bounds_the_worst_case_at_random_poses() -> None:
    arm = load_arm("srs_7r", task="position")
    found = 0
    for q in arm.sample(64, seed=3):
        cap = offset_cap(arm, q)
        if cap is None:
            continue
        found += 1
        J = arm.jacobian(q)
        keep = [j for j in range(arm.n) if j not in cap.subset]
        assert cap.worst_case == pytest.approx(_locked_min(J), rel=1e-12)
        assert cap.worst_case <= cap.cap * (1 + 1e-9)
        # the cap is ||fJ^T u|| for its unit direction u
        assert np.linalg.norm(cap.direction) == pytest.approx(1)
        assert cap.cap == pytest.approx(np.linalg.norm(J[:, keep].T @ cap.direction), abs=1e-12)
        assert cap.offset == pytest.approx(0.126)  # wrist centre to flange: 0.081 + 0.045
        assert cap.wrist_joints == (4, 5, 6)
    assert found > 10


def test_the_note_names_the_offset_and_a_tool_lifts_it(capsys: pytest.CaptureFixture) -> None:
    args = ("audit", "srs_7r", "--task", "position", "--q", _q(SRS_BEST))
    status, out, _ = run(capsys, *args)
    assert status == 0
    assert "capped by the 0.126 m offset from the point where the last axes meet" in out
    assert "with joint4 locked" in out and "--tool" in out
    bare = run_json(capsys, *args, "--json")["worst_case"]
    status, out, _ = run(capsys, *args, "--tool", "0,0,0.1")
    assert status == 0
    assert "capped by the" not in out
    assert run_json(capsys, *args, "--tool", "0,0,0.1", "--json")["worst_case"] > 1.3 * bare


def test_no_note_for_a_pose_task_or_an_uncapped_pose(capsys: pytest.CaptureFixture) -> None:
    status, out, _ = run(capsys, "audit", "srs_7r", "--q", _q(SRS_BEST))  # pose task
    assert status == 0 and "capped by the" not in out
    assert offset_cap(load_arm("srs_7r"), SRS_BEST) is None


def test_the_iiwa_of_a_ros_xacro_is_capped_by_its_flange(capsys: pytest.CaptureFixture) -> None:
    status, out, _ = run(
        capsys, "audit", "--urdf", str(IIWA), "--task", "position", "--q", _q(IIWA_BEST)
    )
    assert status == 0
    assert "worst case 0.2520" in out
    assert "capped by the 0.126 m offset" in out


def test_joint_values_carry_their_units(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    status, out, _ = run(capsys, "audit", "tiago_torso_arm")  # a prismatic torso, then 7 revolute
    assert status == 0
    assert "q = [0.1500 m, 0.7000 rad, " in out
    status, out, _ = run(capsys, "audit", "srs_7r")
    assert status == 0
    assert "q = [0.0000, 0.6000, 0.0000, 1.4000, 0.0000, -0.9000, 0.0000] rad" in out
    status, out, _ = run(capsys, "inspect", "tiago_torso_arm")
    assert status == 0
    assert "suggested nominal pose (pose task): q = [" in out and " m, " in out
    status, out, _ = run(
        capsys,
        "lock",
        "srs_7r",
        "--joint",
        "joint2",
        "--at",
        "0.3",
        "--out",
        str(tmp_path / "x.urdf"),
    )
    assert status == 0 and "joint2 fixed at 0.3 rad" in out
    status, out, _ = run(capsys, "optimize", "planar_3r", "--effort", "0.05", "--no-collisions")
    assert status == 0
    assert "rad or m" not in out
    assert next(line for line in out.splitlines() if line.startswith("q = [")).endswith("] rad")


def test_workspace_and_trajectory_give_physical_units(
    capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    args = ("audit", "spatial_4r", "--samples", "256")
    payload = run_json(capsys, *args, "--json")
    median = payload["worst_case"]["p50"]
    assert payload["worst_case_median_physical"]["value"] == pytest.approx(median * 0.5)
    status, out, _ = run(capsys, *args)
    assert status == 0 and f"median worst case {median:.4f} (x L = 0.5 m: " in out
    steps = tmp_path / "steps.csv"
    steps.write_text("time,joint1,joint2,joint3,joint4\n0,0.1,0.2,0.3,0.4\n1,0.2,0.3,0.4,0.5\n")
    payload = run_json(capsys, "audit", "spatial_4r", "--trajectory", str(steps), "--json")
    phys = payload["weakest_worst_case_physical"]
    assert phys["value"] == pytest.approx(payload["weakest_worst_case"] * 0.5)
    assert phys["unit"] == "m/s per rad/s"


def test_the_note_says_when_its_joint_is_near_tied_with_the_critical_one(
    capsys: pytest.CaptureFixture,
) -> None:
    """ur5 at a pose where locking shoulder_pan is capped (0.1473) and the critical joint is
    elbow (0.1464): the note said 'with shoulder_pan locked' beside 'critical: elbow'."""
    q = "3.9035,3.7783,-0.618,-4.4852,5.172,6.2108"
    status, out, err = run(capsys, "audit", "ur5", "--task", "position", "--q", q)
    assert status == 0, err
    arm = load_arm("ur5", task="position")
    cap = offset_cap(arm, np.array([float(v) for v in q.split(",")]))
    assert cap is not None and cap.active and cap.critical != cap.subset
    locked, critical = arm.joint_names[cap.subset[0]], arm.joint_names[cap.critical[0]]
    assert (
        f"with {locked} locked (near-tied with the critical {critical}: 0.1473 against 0.1464)"
        in out
    )
