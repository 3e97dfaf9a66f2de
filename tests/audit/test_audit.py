"""Tests of ftarm.audit.audit: one pose, the workspace, trajectories, and their command lines.

The reference measures are computed here from scratch: the tip Jacobian straight from
Pinocchio (a fresh ``Data``, ``pin.computeFrameJacobian`` in ``LOCAL_WORLD_ALIGNED``), the
linear rows divided by ``L``, then one numpy SVD per removed column. Nothing of
:mod:`ftarm.measures.locked` is used for the reference.
"""

from __future__ import annotations

import csv
import itertools
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import CONTRACT_KEYS, IDENTITY_KEYS, assert_one_line_error, run, run_json

from ftarm.arm.arm import Arm, load_arm
from ftarm.audit.audit import (
    PERCENTILES,
    PoseAudit,
    TrajectoryAudit,
    WorkspaceAudit,
    audit_pose,
    audit_trajectory,
    audit_workspace,
    read_trajectory,
)
from ftarm.exceptions import InvalidInputError
from ftarm.measures.locked import fault_tolerance, ideal_worst_case

TOL = 1e-10
ZERO = 1e-12  # reference singular values below this count as 0 (ftarm clips rank deficiency)


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def reference_pose_jacobian(arm: Arm, q: np.ndarray) -> np.ndarray:
    """Task Jacobian of a revolute-only arm in the pose task, from Pinocchio directly."""
    assert not arm.kin.prismatic.any() and not arm.kin.continuous.any()
    model = arm.kin.model
    data = model.createData()
    fid = model.getFrameId(arm.tip)
    J = np.array(pin.computeFrameJacobian(model, data, np.asarray(q), fid, pin.LOCAL_WORLD_ALIGNED))
    J[0:3] /= arm.length
    return J


def reference_measures(J: np.ndarray) -> dict:
    """sigma, locked sigma_min, worst case, critical joint and index of J by plain SVDs."""
    m, n = J.shape
    sigma = np.linalg.svd(J, compute_uv=False)
    locked = []
    for f in range(n):
        s = np.linalg.svd(np.delete(J, f, 1), compute_uv=False)
        value = s[m - 1] if len(s) >= m else 0.0
        locked.append(0.0 if value < ZERO else value)
    locked = np.array(locked)
    worst = float(locked.min())
    order = np.sort(locked)
    unique = n < 2 or order[1] - order[0] > 1e-9
    return {
        "sigma": sigma,
        "locked": locked,
        "worst": worst,
        "critical": int(np.argmin(locked)) if unique else None,
        "index": worst / sigma[0],
    }


def assert_matches_reference(measures: dict, ref: dict) -> None:
    np.testing.assert_allclose(measures["sigma"], ref["sigma"], atol=TOL, rtol=0)
    np.testing.assert_allclose(measures["locked_sigma_min"], ref["locked"], atol=TOL, rtol=0)
    assert measures["worst_case"] == pytest.approx(ref["worst"], abs=TOL)
    assert measures["index"] == pytest.approx(ref["index"], abs=TOL)
    if ref["critical"] is not None:
        assert measures["critical_index"] == ref["critical"]
    else:  # a tie: the reported joint must be one of the minimisers
        assert ref["locked"][measures["critical_index"]] <= ref["worst"] + 1e-9
    names = measures.get("joint_names") or [str(j + 1) for j in range(len(ref["locked"]))]
    assert measures["critical_joint"] == names[measures["critical_index"]]


def panda_ready() -> tuple[Arm, np.ndarray]:
    arm = load_arm("panda")
    return arm, arm.pose("ready")


# --------------------------------------------------------------------------------------------
# One pose
# --------------------------------------------------------------------------------------------


def test_audit_pose_panda_ready_matches_independent_svds() -> None:
    arm, q = panda_ready()
    result = audit_pose(arm, q)
    assert isinstance(result, PoseAudit)
    ref = reference_measures(reference_pose_jacobian(arm, q))
    # At 'ready' locking joint 2, 4 or 6 leaves the panda singular (a three-way tie at 0).
    np.testing.assert_array_equal(ref["locked"][[1, 3, 5]], 0.0)
    d = result.to_dict()
    assert_matches_reference(d, ref)
    np.testing.assert_allclose(result.jacobian, reference_pose_jacobian(arm, q), atol=1e-12)
    assert d["ideal"] == pytest.approx(math.sqrt(1 / 7), abs=1e-15)
    assert d["efficiency"] == pytest.approx(ref["index"] / math.sqrt(1 / 7), abs=1e-9)


def test_cli_audit_panda_ready_json_matches_independent_svds(capsys) -> None:
    arm, q = panda_ready()
    payload = run_json(capsys, "audit", "panda", "--pose", "ready", "--json")
    assert set(payload) >= IDENTITY_KEYS | CONTRACT_KEYS, set(payload)
    assert payload["robot"] == "panda"
    assert payload["tip"] == arm.tip == "panda_hand_tcp"
    assert payload["task"] == "pose"
    assert payload["length"] == arm.length
    assert payload["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert payload["m"] == 6 and payload["n"] == 7
    np.testing.assert_array_equal(payload["q"], q)
    ref = reference_measures(reference_pose_jacobian(arm, q))
    assert_matches_reference(payload, ref)
    assert len(payload["range_share"]) == len(payload["null_share"]) == 7
    np.testing.assert_allclose(
        np.array(payload["range_share"]) + np.array(payload["null_share"]), 1.0, atol=1e-12
    )


def test_audit_pose_panda_random_poses_match_independent_svds() -> None:
    arm = load_arm("panda")
    rng = np.random.default_rng(7)
    Q = rng.uniform(arm.lower, arm.upper, size=(20, arm.n))
    for q in Q:
        assert_matches_reference(
            audit_pose(arm, q).to_dict(), reference_measures(reference_pose_jacobian(arm, q))
        )


def test_ur5_pose_task_has_no_fault_tolerance() -> None:
    arm = load_arm("ur5")
    assert arm.task.name == "pose" and arm.m == 6 and arm.n == 6
    for q in arm.sample(50, seed=3):
        ft = audit_pose(arm, q).measures
        assert float(ft.worst_case) == 0.0
        assert ft.ideal == 0.0


def test_ur5_position_task_is_redundant() -> None:
    arm = load_arm("ur5", task="position")
    assert arm.m == 3
    assert ideal_worst_case(3, 6) > 0
    Q = arm.sample(200, seed=4)
    worst = np.array([float(audit_pose(arm, q).measures.worst_case) for q in Q])
    assert np.mean(worst > 0) >= 0.9
    ft = audit_pose(arm, Q[0]).measures
    assert ft.ideal == pytest.approx(math.sqrt(1 / 2), abs=1e-15)


def test_audit_pose_refuses_q_outside_limits_unless_allowed() -> None:
    arm, q = panda_ready()
    q = q.copy()
    q[3] = 0.0  # panda_joint4 upper limit is -0.0698
    with pytest.raises(InvalidInputError, match="outside its limits"):
        audit_pose(arm, q)
    result = audit_pose(arm, q, within_limits=False)
    ref = reference_measures(reference_pose_jacobian(arm, q))
    assert float(result.measures.worst_case) == pytest.approx(ref["worst"], abs=TOL)


# --------------------------------------------------------------------------------------------
# Workspace
# --------------------------------------------------------------------------------------------


class Collector:
    """A sink that keeps every chunk it receives."""

    def __init__(self) -> None:
        self.Q: list[np.ndarray] = []
        self.worst: list[np.ndarray] = []
        self.critical: list[np.ndarray] = []

    def __call__(self, Q, part) -> None:
        self.Q.append(np.array(Q, copy=True))
        self.worst.append(np.array(part.worst_case, copy=True))
        self.critical.append(np.array(part.critical, copy=True))

    @property
    def sizes(self) -> list[int]:
        return [len(q) for q in self.Q]


def test_audit_workspace_summary_is_consistent() -> None:
    arm = load_arm("panda")
    sink = Collector()
    threshold = 0.05
    result = audit_workspace(arm, 2000, seed=11, threshold=threshold, sink=sink)
    assert isinstance(result, WorkspaceAudit)
    assert result.samples == 2000
    assert result.worst_case.shape == result.index.shape == result.critical.shape == (2000,)

    dist = result.worst_case_distribution
    values = [dist.percentiles[p] for p in PERCENTILES]
    assert all(a <= b for a, b in itertools.pairwise(values))
    assert dist.percentiles[0] == float(result.worst_case.min())
    assert dist.percentiles[100] == float(result.worst_case.max())
    assert dist.mean == pytest.approx(float(result.worst_case.mean()), rel=1e-12)
    ix = result.index_distribution
    assert ix.percentiles[0] == float(result.index.min())
    assert ix.percentiles[100] == float(result.index.max())

    counts = result.critical_counts
    assert len(counts) == arm.n
    assert int(counts.sum()) == 2000

    # Recount from the chunks the sink saw.
    worst = np.concatenate(sink.worst)
    np.testing.assert_array_equal(worst, result.worst_case)
    recount = sum(1 for w in worst if w > threshold) / 2000
    assert result.above_threshold == recount
    # The critical joints the sink saw are those of independent measures of its poses.
    Q = np.concatenate(sink.Q)
    locked = fault_tolerance(arm.jacobians(Q)).locked_sigma_min
    recounted = [0] * arm.n
    for row in locked:
        recounted[int(np.argmin(row))] += 1
    assert counts.tolist() == recounted
    np.testing.assert_array_equal(np.concatenate(sink.critical), np.argmin(locked, axis=-1))

    d = result.to_dict()
    assert d["samples"] == 2000 and d["seed"] == 11 and d["threshold"] == threshold
    assert sum(d["critical_counts"].values()) == 2000
    assert set(d["critical_counts"]) == set(arm.joint_names)
    assert d["worst_case"]["p0"] == dist.percentiles[0]
    assert d["ideal"] == pytest.approx(math.sqrt(1 / 7), abs=1e-15)


def test_audit_workspace_worst_cases_match_independent_svds() -> None:
    arm = load_arm("panda")
    sink = Collector()
    result = audit_workspace(arm, 200, seed=5, sink=sink)
    Q = np.concatenate(sink.Q)
    for i in range(0, 200, 10):
        ref = reference_measures(reference_pose_jacobian(arm, Q[i]))
        assert result.worst_case[i] == pytest.approx(ref["worst"], abs=TOL)
        assert result.index[i] == pytest.approx(ref["index"], abs=TOL)


def test_audit_workspace_is_deterministic_per_seed() -> None:
    arm = load_arm("ur5", task="position")
    a = audit_workspace(arm, 500, seed=2)
    b = audit_workspace(arm, 500, seed=2)
    c = audit_workspace(arm, 500, seed=3)
    np.testing.assert_array_equal(a.worst_case, b.worst_case)
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.critical, b.critical)
    assert a.to_dict() == b.to_dict()
    assert not np.array_equal(a.worst_case, c.worst_case)
    assert a.to_dict()["worst_case"] != c.to_dict()["worst_case"]


def test_audit_workspace_chunking_does_not_change_results() -> None:
    arm = load_arm("panda")
    small = Collector()
    a = audit_workspace(arm, 300, seed=9, chunk=7, sink=small)
    b = audit_workspace(arm, 300, seed=9)
    np.testing.assert_array_equal(a.worst_case, b.worst_case)
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.critical, b.critical)
    assert small.sizes == [7] * 42 + [6]


def test_audit_workspace_sink_sees_every_pose_once_within_limits() -> None:
    arm = load_arm("kinova")
    sink = Collector()
    done: list[int] = []
    audit_workspace(arm, 2000, seed=1, chunk=300, sink=sink, progress=done.append)
    assert sum(sink.sizes) == 2000
    assert done == sink.sizes
    Q = np.concatenate(sink.Q)
    assert Q.shape == (2000, arm.n)
    assert len(np.unique(Q, axis=0)) == 2000  # no pose handed over twice
    assert np.all(arm.lower <= Q)
    assert np.all(arm.upper >= Q)


def test_audit_workspace_rejects_bad_arguments() -> None:
    arm = load_arm("planar_3r")
    with pytest.raises(InvalidInputError):
        audit_workspace(arm, 0)
    with pytest.raises(InvalidInputError):
        audit_workspace(arm, 10, threshold=float("nan"))


@pytest.mark.slow
def test_cli_workspace_panda_100000_samples_writes_csv_and_png(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    payload = run_json(capsys, "audit", "panda", "--samples", "100000", "--out", str(out), "--json")
    assert payload["samples"] == 100000
    assert sum(payload["critical_counts"].values()) == 100000
    p = payload["worst_case"]
    values = [p[f"p{k}"] for k in PERCENTILES]
    assert all(a <= b for a, b in itertools.pairwise(values))
    csv_path = out / "panda_workspace.csv"
    png_path = out / "panda_workspace.png"
    assert Path(payload["csv"]) == csv_path
    assert Path(payload["figure"]) == png_path
    with csv_path.open(encoding="utf-8") as handle:
        header = handle.readline().strip().split(",")
        lines = 1 + sum(1 for _ in handle)
    assert lines == 100001
    assert header == [f"panda_joint{i}" for i in range(1, 8)] + [
        "worst_case",
        "index",
        "critical_joint",
    ]
    data = png_path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    assert len(data) > 20_000
    assert not list(out.glob("*.part"))


def test_cli_workspace_csv_rows_agree_with_library(capsys, tmp_path) -> None:
    arm = load_arm("panda")
    run_json(
        capsys, "audit", "panda", "--samples", "50", "--seed", "4", "--out", str(tmp_path), "--json"
    )
    result = audit_workspace(arm, 50, seed=4)
    with (tmp_path / "panda_workspace.csv").open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 50
    worst = np.array([float(r["worst_case"]) for r in rows])
    np.testing.assert_allclose(worst, result.worst_case, rtol=1e-8, atol=1e-12)
    crit = [r["critical_joint"] for r in rows]
    assert crit == [arm.joint_names[c] for c in result.critical]


@pytest.mark.slow
def test_cli_workspace_refuses_existing_outputs_without_force(capsys, tmp_path) -> None:
    run_json(capsys, "audit", "planar_3r", "--samples", "20", "--out", str(tmp_path), "--json")
    before = (tmp_path / "planar_3r_workspace.csv").read_bytes()
    status, out, err = run(capsys, "audit", "planar_3r", "--samples", "30", "--out", str(tmp_path))
    assert status == 2
    assert out == ""
    assert_one_line_error(err)
    assert "--force" in err
    assert (tmp_path / "planar_3r_workspace.csv").read_bytes() == before
    payload = run_json(
        capsys, "audit", "planar_3r", "--samples", "30", "--out", str(tmp_path), "--force", "--json"
    )
    assert payload["samples"] == 30
    lines = (tmp_path / "planar_3r_workspace.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 31


# --------------------------------------------------------------------------------------------
# Trajectories
# --------------------------------------------------------------------------------------------


def panda_trajectory() -> tuple[Arm, np.ndarray, np.ndarray]:
    arm = load_arm("panda")
    start = arm.pose("ready")
    end = np.array([0.6, 0.3, -0.4, -1.4, 0.5, 2.2, -0.3])
    arm.check_q(end)
    s = np.linspace(0.0, 1.0, 20)[:, None]
    Q = (1 - s) * start + s * end
    return arm, Q, 0.05 * np.arange(20)


def write_trajectory(path: Path, names, Q, time, seed: int = 0) -> list[str]:
    columns = ["time", *names]
    values = np.column_stack([time, Q])
    order = np.random.default_rng(seed).permutation(len(columns))
    header = [columns[i] for i in order]
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for row in values:
            writer.writerow([repr(float(row[i])) for i in order])
    return header


def test_read_trajectory_reorders_columns(tmp_path) -> None:
    arm, Q, time = panda_trajectory()
    path = tmp_path / "traj.csv"
    header = write_trajectory(path, arm.joint_names, Q, time, seed=3)
    assert header[1:] != list(arm.joint_names) or header[0] != "time"  # really shuffled
    Q_read, t_read = read_trajectory(path, arm.joint_names)
    np.testing.assert_array_equal(Q_read, Q)
    assert t_read is not None
    np.testing.assert_array_equal(t_read, time)


def test_read_trajectory_without_time_column(tmp_path) -> None:
    arm, Q, _ = panda_trajectory()
    path = tmp_path / "traj.csv"
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(list(reversed(arm.joint_names)))
        for q in Q:
            writer.writerow([repr(float(v)) for v in reversed(q)])
    Q_read, t_read = read_trajectory(path, arm.joint_names)
    assert t_read is None
    np.testing.assert_array_equal(Q_read, Q)
    result = audit_trajectory(arm, Q_read)
    np.testing.assert_array_equal(result.time, np.arange(20.0))
    assert result.has_time is False


def test_read_trajectory_time_column_is_explicit(tmp_path) -> None:
    """A column named ``t`` is never taken for the time: it is unknown (the time is ``time``),
    or the time column when the caller names it so."""
    arm = load_arm("planar_3r")
    path = tmp_path / "traj.csv"
    path.write_text("t,joint1,joint2,joint3\n0.5,0.1,0.2,0.3\n1.5,0.2,0.3,0.4\n")
    with pytest.raises(InvalidInputError, match="unknown column 't'"):
        read_trajectory(path, arm.joint_names)
    Q, t = read_trajectory(path, arm.joint_names, time_column="t")
    np.testing.assert_array_equal(Q, [[0.1, 0.2, 0.3], [0.2, 0.3, 0.4]])
    np.testing.assert_array_equal(t, [0.5, 1.5])
    with pytest.raises(InvalidInputError, match="named 'joint2', the name of the time column"):
        read_trajectory(path, arm.joint_names, time_column="joint2")
    with pytest.raises(InvalidInputError, match="unknown column 't'"):
        read_trajectory(path, arm.joint_names, time_column=None)


def test_read_trajectory_refuses_time_going_backwards(tmp_path) -> None:
    arm = load_arm("planar_3r")
    path = tmp_path / "traj.csv"
    path.write_text("time,joint1,joint2,joint3\n0,0,0,0\n\n2,0,0,0\n1,0,0,0\n")
    with pytest.raises(InvalidInputError, match=r"line 5: time 1 s comes after 2 s"):
        read_trajectory(path, arm.joint_names)


def test_audit_trajectory_refuses_an_empty_trajectory() -> None:
    arm = load_arm("planar_3r")
    with pytest.raises(InvalidInputError, match="at least one step"):
        audit_trajectory(arm, np.zeros((0, 3)))


def test_audit_trajectory_matches_audit_pose_at_each_step() -> None:
    arm, Q, time = panda_trajectory()
    result = audit_trajectory(arm, Q, time)
    assert isinstance(result, TrajectoryAudit)
    assert result.has_time is True
    per_step = np.array([float(audit_pose(arm, q).measures.worst_case) for q in Q])
    np.testing.assert_allclose(result.measures.worst_case, per_step, atol=1e-12, rtol=0)
    ref = np.array([reference_measures(reference_pose_jacobian(arm, q))["worst"] for q in Q])
    np.testing.assert_allclose(result.measures.worst_case, ref, atol=TOL, rtol=0)
    assert result.weakest_step == int(np.argmin(per_step))
    d = result.to_dict()
    assert d["steps"] == 20
    assert d["weakest_step"] == int(np.argmin(per_step))
    assert d["weakest_time"] == pytest.approx(time[d["weakest_step"]])
    assert d["weakest_worst_case"] == pytest.approx(per_step.min(), abs=1e-12)
    np.testing.assert_array_equal(d["weakest_q"], Q[d["weakest_step"]])
    assert all(c in arm.joint_names for c in d["critical_joint"])


def test_audit_trajectory_refuses_steps_outside_limits() -> None:
    arm, Q, time = panda_trajectory()
    Q = Q.copy()
    Q[5, 3] = 0.5
    with pytest.raises(InvalidInputError):
        audit_trajectory(arm, Q, time)
    with pytest.raises(InvalidInputError):
        audit_trajectory(arm, Q[:, :6], time)
    with pytest.raises(InvalidInputError):
        audit_trajectory(arm, Q, time[:5], within_limits=False)


def test_cli_trajectory_json_and_png(capsys, tmp_path) -> None:
    arm, Q, time = panda_trajectory()
    path = tmp_path / "traj.csv"
    write_trajectory(path, arm.joint_names, Q, time, seed=1)
    out = tmp_path / "figs"
    payload = run_json(
        capsys, "audit", "panda", "--trajectory", str(path), "--out", str(out), "--json"
    )
    per_step = np.array([float(audit_pose(arm, q).measures.worst_case) for q in Q])
    assert payload["steps"] == 20
    assert payload["weakest_step"] == int(np.argmin(per_step))
    np.testing.assert_allclose(payload["worst_case"], per_step, atol=1e-12)
    np.testing.assert_allclose(payload["time"], time)
    png = out / "panda_trajectory.png"
    assert Path(payload["figure"]) == png
    data = png.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    assert len(data) > 1000


def test_cli_trajectory_text(capsys, tmp_path) -> None:
    arm, Q, time = panda_trajectory()
    path = tmp_path / "traj.csv"
    write_trajectory(path, arm.joint_names, Q, time)
    status, out, err = run(capsys, "audit", "panda", "--trajectory", str(path))
    assert status == 0, err
    assert "weakest step" in out


def _bad_trajectories(names) -> dict[str, tuple[str, str]]:
    """name -> (file text, a fragment the error must contain)."""
    good = ",".join(["time", *names])
    row = ",".join(["0.0", "0.0", "-0.5", "0.0", "-2.0", "0.0", "1.5", "0.5"])
    return {
        "missing_joint": (
            ",".join(["time", *names[:-1]]) + "\n" + row[: row.rfind(",")] + "\n",
            names[-1],
        ),
        "unknown_column": (good + ",gripper\n" + row + ",0.0\n", "gripper"),
        "non_numeric": (good + "\n" + row + "\n" + row.replace("-2.0", "abc") + "\n", "line 3"),
        "empty": ("", "empty"),
    }


@pytest.mark.parametrize("case", ["missing_joint", "unknown_column", "non_numeric", "empty"])
def test_cli_trajectory_errors(capsys, tmp_path, case: str) -> None:
    arm = load_arm("panda")
    text, fragment = _bad_trajectories(list(arm.joint_names))[case]
    path = tmp_path / f"{case}.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InvalidInputError, match=fragment):
        read_trajectory(path, arm.joint_names)
    status, out, err = run(capsys, "audit", "panda", "--trajectory", str(path), "--json")
    assert status == 2
    assert out == ""
    assert_one_line_error(err)
    assert fragment in err


def test_cli_trajectory_missing_file(capsys, tmp_path) -> None:
    path = tmp_path / "nope.csv"
    status, out, err = run(capsys, "audit", "panda", "--trajectory", str(path))
    assert status == 2
    assert out == ""
    assert_one_line_error(err)
    assert "nope.csv" in err


# --------------------------------------------------------------------------------------------
# Structural findings
# --------------------------------------------------------------------------------------------


def test_audits_report_the_structural_finding(tmp_path) -> None:
    """Every audit of the S-R-S arm in the pose task names its elbow, with the reason."""
    arm = load_arm("srs_7r")
    q = arm.pose("ready")
    results = [
        audit_pose(arm, q),
        audit_workspace(arm, 64),
        audit_trajectory(arm, np.array([q, 0.9 * q])),
    ]
    for result in results:
        d = result.to_dict()
        assert d["structurally_intolerant"] == ["joint4"]
        assert d["structural_explanation"].startswith("locking joint4 leaves the pose task")
    # In the position task the same arm survives the elbow's failure.
    d = audit_pose(arm.with_task("position"), q).to_dict()
    assert d["structurally_intolerant"] == [] and d["structural_explanation"] is None
    # A non-redundant arm: no joint singled out, and the reason.
    d = audit_pose(load_arm("ur5"), load_arm("ur5").pose("ready")).to_dict()
    assert d["structurally_intolerant"] == []
    assert d["structural_explanation"].startswith("not redundant")


def test_cli_audit_prints_the_structural_line(capsys) -> None:
    status, out, err = run(capsys, "audit", "srs_7r")
    assert status == 0, err
    assert "structurally intolerant: joint4: locking joint4" in out
    payload = run_json(capsys, "audit", "srs_7r", "--samples", "64", "--json")
    assert payload["structurally_intolerant"] == ["joint4"]
    status, out, err = run(capsys, "audit", "panda")
    assert status == 0, err
    assert "structurally intolerant" not in out
