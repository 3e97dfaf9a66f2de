"""Tests of ftarm.failure.plan and ``ftarm plan``: paths, both motions, failure injection, the JSON
keys and bad input."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.arm import load_arm
from ftarm.arm.ik import tip_errors
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.exceptions import InvalidInputError, PathNotFollowedError
from ftarm.failure.plan import (
    PlanSettings,
    Recovery,
    circle_path,
    line_path,
    plan_motion,
    recover,
)
from ftarm.search.optimize import optimize_pose


@pytest.fixture(scope="module")
def panda_start() -> np.ndarray:
    """A fault-tolerant Panda pose (a short search, no cell: these tests are about motions)."""
    arm = load_arm("panda")
    return optimize_pose(arm, effort=0.3, constraints=UNCONSTRAINED).q


def test_circle_and_line_paths() -> None:
    arm = load_arm("panda", task="position")
    c = circle_path(arm, [0.4, 0.0, 0.5], 0.1, plane="xz", waypoints=41, duration=4.0)
    np.testing.assert_allclose(c.goals.values[0], [0.5, 0.0, 0.5])
    np.testing.assert_allclose(c.goals.values[-1], c.goals.values[0], atol=1e-12)  # closed
    np.testing.assert_allclose(np.linalg.norm(c.goals.values - [0.4, 0, 0.5], axis=1), 0.1)
    assert np.all(c.goals.values[:, 1] == 0.0) and c.time[-1] == 4.0
    line = line_path(arm, [0.4, 0.0, 0.5], 0.2, direction=[0, 2, 0], waypoints=5)
    np.testing.assert_allclose(line.goals.values[:, 1], [-0.1, -0.05, 0, 0.05, 0.1])
    pose = load_arm("panda")
    held = circle_path(pose, [0.4, 0, 0.5], 0.05, orientation=[3.1, 0.0, 0.2], waypoints=3)
    assert held.goals.values.shape == (3, 6) and np.all(held.goals.values[:, 3:] == [3.1, 0, 0.2])
    with pytest.raises(InvalidInputError, match="needs an orientation"):
        circle_path(pose, [0.4, 0, 0.5], 0.05)
    with pytest.raises(InvalidInputError, match="positive number of metres"):
        circle_path(arm, [0.4, 0, 0.5], 0.0)
    with pytest.raises(InvalidInputError, match="at least 2 waypoints"):
        line_path(arm, [0.4, 0, 0.5], 0.1, waypoints=1)


def test_the_planned_motion_keeps_the_worst_case_higher(panda_start) -> None:
    """The issue's Done-when, on the library: a Panda circle in the pose task."""
    arm = load_arm("panda")
    R, p = arm.tip_pose(panda_start)
    path = circle_path(arm, p - np.array([0.05, 0, 0]), 0.05, orientation=pin.rpy.matrixToRpy(R))
    result = plan_motion(
        arm, path, panda_start, settings=PlanSettings(failure_times=6), constraints=UNCONSTRAINED
    )
    planned, plain = result.planned, result.minimum_norm
    assert planned.worst_case_min > plain.worst_case_min
    np.testing.assert_array_equal(planned.q[0], plain.q[0])  # the same start
    for m in (planned, plain):
        assert m.tracking_error < 1e-4 and m.orientation_error.max() < 1e-3
        _, ep, _ = tip_errors(arm, path.goals, m.q)  # recomputed: the tip is on the path
        assert ep.max() < 1e-4
        assert 0.0 <= m.recoverable_share <= 1.0
        assert m.recovery.error.shape == (7, 6)
        ok = (m.recovery.error <= 1e-3) & (m.recovery.orientation_error <= 1e-2)
        np.testing.assert_array_equal(m.recovery.recoverable, ok)
    d = result.to_dict()
    for key in ("planned", "minimum_norm"):
        assert {"worst_case_min", "worst_case_mean", "tracking_error", "recoverable_share"} <= set(
            d[key]
        )
    assert d["path"]["kind"] == "circle" and len(d["path"]["targets"]) == 100


def test_a_recovery_keeps_the_failed_joint_where_it_locked() -> None:
    arm = load_arm("planar_4r")
    q0 = np.array([0.2, 0.8, 0.6, 0.5])
    _, p = arm.tip_pose(q0)
    path = line_path(arm, p + np.array([0.05, 0, 0]), 0.1, waypoints=21)
    result = plan_motion(
        arm, path, q0, settings=PlanSettings(failure_times=4), constraints=UNCONSTRAINED
    )
    Q = result.minimum_norm.q
    motions = recover(arm, path, Q, [1, 3], [5, 10])
    np.testing.assert_array_equal(motions[0, :6], Q[:6])  # untouched before the failure
    assert np.all(motions[0, 5:, 1] == Q[5, 1]) and np.all(motions[1, 10:, 3] == Q[10, 3])
    _, ep, _ = tip_errors(arm, path.goals, motions[0])
    assert ep.max() < 1e-4  # a planar 4R with one joint locked still follows a short line
    assert result.planned.recoverable_share == 1.0


def test_a_path_out_of_reach_says_where_it_fails() -> None:
    arm = load_arm("planar_3r")
    q0 = np.array([0.0, 0.3, 0.3])
    _, p = arm.tip_pose(q0)
    path = line_path(arm, p + np.array([0.6, 0, 0]), 1.2, waypoints=25)  # runs out to r = 1.55 m
    with pytest.raises(PathNotFollowedError, match=r"at waypoint \d+ of 25") as err:
        plan_motion(arm, path, q0, constraints=UNCONSTRAINED)
    assert 0 < err.value.waypoint < 24 and err.value.error > 1e-4
    assert "--" not in str(err.value)


# --------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_plan_panda_circle_json(capsys, tmp_path, panda_start) -> None:
    start = ",".join(repr(float(v)) for v in panda_start)
    out = tmp_path / "out"
    d = run_json(
        capsys,
        "plan",
        "panda",
        "--path",
        "circle",
        "--size",
        "0.05",
        "--start",
        start,
        "--failure-times",
        "5",
        "--no-collisions",
        "--out",
        str(out),
        "--json",
    )
    for key in ("planned", "minimum_norm"):
        m = d[key]
        assert {"worst_case_min", "worst_case_mean", "tracking_error", "recoverable_share"} <= set(
            m
        )
        assert len(m["recovery"]["error"]) == 7 and len(m["recovery"]["error"][0]) == 5
    assert d["planned"]["worst_case_min"] > d["minimum_norm"]["worst_case_min"]
    assert sorted(p.name for p in out.iterdir()) == [
        "panda_plan.csv",
        "panda_plan.json",
        "panda_plan.png",
        "panda_plan_failures.csv",
        "panda_plan_minimum_norm.csv",
    ]
    header, *rows = (out / "panda_plan_failures.csv").read_text().splitlines()
    assert header.endswith(",recoverable,reason")
    for row in rows:  # a failure that is not recoverable says why; one that is, nothing
        recoverable, reason = row.split(",")[-2:]
        assert (recoverable == "true") == (reason == "")
    saved = json.loads((out / "panda_plan.json").read_text())
    assert saved["planned"] == d["planned"]
    code, text, err = run(capsys, "audit", "panda", "--trajectory", str(out / "panda_plan.csv"))
    assert code == 0, err  # the trajectory CSV is one audit reads


def test_plan_a_path_file(capsys, tmp_path) -> None:
    arm = load_arm("planar_4r")
    q0 = [0.2, 0.8, 0.6, 0.5]
    _, p = arm.tip_pose(np.array(q0))
    lines = ["t,x,y"] + [f"{0.1 * k},{p[0] + 0.005 * k},{p[1]}" for k in range(11)]
    path = tmp_path / "path.csv"
    path.write_text("\n".join(lines) + "\n")
    start = ",".join(map(str, q0))
    d = run_json(capsys, "plan", "planar_4r", "--path", str(path), "--start", start, "--json")
    assert d["task"] == "planar" and d["path"]["kind"] == "file"
    assert d["path"]["time"][-1] == pytest.approx(1.0)
    assert d["planned"]["tracking_error"] < 1e-4


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a,b\n0.1,1\n0.2,1\n", "names no x, y or z"),
        ("x,y\n0.1,0.2\n0.1,nan\n", "line 3, column 'y': nan is not a finite number"),
        ("x,y\n0.1,0.2\n", "at least 2 waypoints"),
        ("x,y,q\n0.1,0.2,1\n0.1,0.3,1\n", "unknown column 'q'"),
        ("time,x,y\n0,0.1,0.2\n0,0.1,0.3\n", "times must increase"),
        ("x,y\n0.1,0.2\n3.0,0.2\n", "cannot follow the path"),
    ],
)
def test_bad_path_files(capsys, tmp_path, text, message) -> None:
    path = tmp_path / "path.csv"
    path.write_text(text)
    out = tmp_path / "out"
    code, stdout, err = run(
        capsys,
        "plan",
        "planar_3r",
        "--path",
        str(path),
        "--start",
        "0.3,0.5,0.5",
        "--out",
        str(out),
    )
    assert code == 2 and stdout == ""
    assert_one_line_error(err)
    assert message in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--path", "circle", "--size", "0"), "positive number of metres"),
        (("--path", "circle", "--centre", "1,2"), "three numbers"),
        (("--path", "line", "--direction", "0,0,0"), "must not be zero"),
        (("--path", "circle", "--start", "0.1,0.2"), "q must have 3 values"),
        (("--path", "circle", "--start", "nope"), "give best, a pose name"),
        (("--path", "circle", "--failure-times", "0"), "failure times must be at least 1"),
        (("--path", "circle", "--size", "2.5"), "cannot follow the path"),
    ],
)
def test_bad_plan_options(capsys, tmp_path, args, message) -> None:
    out = tmp_path / "out"
    runs = [args] if "--start" in args else [args, (*args, "--start", "0.3,0.5,0.5")]
    for given in runs:  # refused with the default start and with a given one
        code, stdout, err = run(capsys, "plan", "planar_3r", *given, "--out", str(out))
        assert code == 2 and stdout == "", (given, err)
        if "cannot follow" in message and "--start" not in given:
            # known only once the best start is found: its progress line comes first
            assert "start at its best pose" in err.splitlines()[0]
            err = err.splitlines()[-1] + "\n"
        assert_one_line_error(err)
        assert message in err, given
        assert not out.exists() or not any(out.iterdir())


def test_a_failure_that_is_not_recoverable_says_why() -> None:
    """Tip error first, then orientation, then clearance: a reviewer found rows of 4e-10 m
    error marked not recoverable with no reason (their recovery was not clear)."""
    rec = Recovery(
        index=np.array([0, 1]),
        times=np.array([0.0, 1.0]),
        locked_at=np.zeros((2, 2)),
        error=np.array([[2e-3, 4e-10], [1e-4, 1e-4]]),
        orientation_error=np.array([[0.0, 0.0], [0.5, 0.0]]),
        recoverable=np.array([[False, False], [False, True]]),
        clear=np.array([[True, False], [True, True]]),
    )
    assert rec.reasons(1e-3, 0.1) == [["tip error", "not clear"], ["orientation error", ""]]
