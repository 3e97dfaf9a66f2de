r"""Tests of the motion planned for recoverability (ftarm.failure.recoverability, ``ftarm plan
--recoverability``): never fewer recoverable failures than the minimum-norm motion, strictly
more where the closed form says it must, the tip still on the path, the search's own count
equal to the failure injection's, and bad options.

The closed form (as tests/failure/test_reach.py). The planar 3R has links l = 1/3. With joint 2
locked at beta, joints 1 and 3 are d apart, d = |l1 + l2 e^{i beta}| = (2/3) cos(beta / 2),
so the tip reaches at most d + l3 from the base; with joint 3 locked at gamma the tip reaches
at most l1 + (2/3) cos(gamma / 2). A path out to r = 0.97 is therefore unrecoverable after
joint 2 or joint 3 locks at an angle with (2/3) cos(angle / 2) + 1/3 < 0.97, that is beyond
about 0.60 rad, whatever the other joints do.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.arm import load_arm
from ftarm.arm.ik import Goals, tip_errors
from ftarm.cell.constraints import UNCONSTRAINED, resolve
from ftarm.failure.plan import (
    PlanSettings,
    circle_path,
    line_path,
    plan_motion,
    recover,
    start_on_path,
)
from ftarm.failure.recoverability import JUMP, self_motion_poses
from ftarm.search.optimize import optimize_pose

L = 1.0 / 3.0


def _reach_after_lock(angle: np.ndarray) -> np.ndarray:
    """Farthest tip distance of the planar 3R with joint 2 or 3 locked at ``angle`` [m]."""
    return 2 * L * np.cos(np.asarray(angle) / 2) + L


def _radial(waypoints: int = 21) -> tuple:
    arm = load_arm("planar_3r")
    path = line_path(arm, [0.785, 0.0, 0.0], 0.37, direction=[1, 0, 0], waypoints=waypoints)
    q0 = start_on_path(arm, path, np.array([-0.6, 0.6, 0.6]))
    return arm, path, q0


def _check_motion(arm, path, result, constraints=UNCONSTRAINED) -> None:
    """The recoverability motion: on the path, in the bounds, continuous, counted right."""
    motion, search = result.recoverability, result.search
    np.testing.assert_array_equal(motion.q[0], result.minimum_norm.q[0])  # the same start
    _, ep, _ = tip_errors(arm, path.goals, motion.q)  # recomputed: the tip is on the path
    assert ep.max() < 1e-4 and motion.tracking_error < 1e-4
    active = resolve(arm, constraints)
    assert np.all(motion.q >= active.lower - 1e-12) and np.all(motion.q <= active.upper + 1e-12)
    steps = [np.linalg.norm(np.diff(m.q, axis=0), axis=1).max() for m in result.motions.values()]
    # A lane moves at most JUMP times the two motions' largest step; a lane change adds at most
    # one self-motion step.
    assert steps[-1] <= JUMP * max(steps[:-1]) + result.settings.step + 1e-12
    # The search's own count is the failure injection's: the scores are exact on the grid.
    assert search.recoverable == int(motion.recovery.recoverable.sum())


def test_a_radial_line_needs_the_recoverability_motion() -> None:
    """Out to 97 % of the reach: a joint that locks bent shortens the arm. The minimum-norm
    motion bends joints 2 and 3 alike until the end; the recoverability motion straightens
    joint 2 early, so its lock keeps the reach."""
    arm, path, q0 = _radial()
    result = plan_motion(
        arm,
        path,
        q0,
        settings=PlanSettings(failure_times=5),
        constraints=UNCONSTRAINED,
        recoverability=True,
    )
    plain, best = result.minimum_norm, result.recoverability
    assert best is not None
    assert best.recoverable_share > plain.recoverable_share
    assert best.recoverable_share >= result.planned.recoverable_share
    _check_motion(arm, path, result)
    for motion in result.motions.values():
        rec = motion.recovery
        for joint in (1, 2):  # recoverable only within the closed form's reach
            far = _reach_after_lock(rec.locked_at[joint]) >= 0.97 - 1e-3
            assert np.all(far[rec.recoverable[joint]])
    # The minimum-norm motion's joint 2 is beyond the bound at the middle failure times (no
    # motion after the lock can recover); the recoverability motion's is within and recovers.
    middle = slice(1, 4)
    assert np.all(_reach_after_lock(plain.recovery.locked_at[1, middle]) < 0.97 - 1e-3)
    assert np.all(best.recovery.recoverable[1, middle])


@pytest.mark.parametrize(
    ("q0", "angle", "length"),
    [
        ((0.047, 1.802, -1.423), 5.961, 0.387),
        ((-1.674, 1.421, 1.445), 5.507, 0.483),
        ((0.615, -0.275, 1.469), 3.972, 0.686),
        ((-0.307, 1.311, -0.363), 3.453, 0.217),
    ],
)
def test_never_fewer_recoverable_failures(q0, angle, length) -> None:
    """Lines of the planar 3R: at least the minimum-norm and the planned motion's count."""
    arm = load_arm("planar_3r")
    q = np.array(q0)
    _, p = arm.tip_pose(q)
    d = np.array([np.cos(angle), np.sin(angle), 0.0])
    path = line_path(arm, p + 0.5 * length * d, length, direction=d, waypoints=31)
    result = plan_motion(
        arm,
        path,
        q,
        settings=PlanSettings(failure_times=6),
        constraints=UNCONSTRAINED,
        recoverability=True,
    )
    best = result.recoverability
    assert best is not None
    assert best.recoverable_share >= result.minimum_norm.recoverable_share
    assert best.recoverable_share >= result.planned.recoverable_share
    _check_motion(arm, path, result)


def test_without_lanes_it_chooses_between_the_two_motions() -> None:
    arm, path, q0 = _radial()
    result = plan_motion(
        arm,
        path,
        q0,
        settings=PlanSettings(failure_times=5, lanes=0),
        constraints=UNCONSTRAINED,
        recoverability=True,
    )
    assert result.search is not None and result.search.lanes == 2
    shares = [result.planned.recoverable_share, result.minimum_norm.recoverable_share]
    assert result.recoverability is not None
    assert result.recoverability.recoverable_share >= max(shares)


def test_giving_up_early_keeps_every_verdict() -> None:
    """recover(give_up=True) stops a lost recovery; recoverable or not stays the same."""
    arm, path, q0 = _radial()
    settings = PlanSettings(failure_times=5)
    Q = plan_motion(arm, path, q0, settings=settings, constraints=UNCONSTRAINED).minimum_norm.q
    N = len(path.time)
    joints = np.repeat(np.arange(3), 6)
    at = np.tile([0, 4, 8, 12, 16, 19], 3)
    verdicts = []
    for give_up in (False, True):
        motions = recover(arm, path, Q, joints, at, settings=settings, give_up=give_up)
        ok = []
        for p, k in enumerate(at):
            _, ep, _ = tip_errors(arm, path.goals.take(np.arange(k + 1, N)), motions[p, k + 1 :])
            ok.append(bool(ep.max() <= settings.recovery_tolerance))
        verdicts.append(ok)
    assert verdicts[0] == verdicts[1]
    assert 0 < sum(verdicts[0]) < len(at)  # both kinds are there


def test_self_motion_poses_keep_the_tip() -> None:
    arm, path, q0 = _radial()
    bounds = (arm.kin.lower, arm.kin.upper)
    goal = path.goals.take([0])
    poses = self_motion_poses(
        arm, goal, q0, spacing=0.1, count=10, settings=PlanSettings(), bounds=bounds
    )
    assert poses.shape == (10, 3)  # a 1-D self-motion: 5 poses each way
    _, ep, _ = tip_errors(arm, goal.take(np.zeros(10, np.int64)), poses)
    assert ep.max() < 1e-4
    first = np.linalg.norm(poses[[0, 1]] - q0, axis=1)  # the first step of each walk
    np.testing.assert_allclose(first, 0.1, rtol=0.05)
    # A non-redundant arm has no self-motion.
    ur5 = load_arm("ur5")
    q = np.full(6, 0.4)
    R, p = ur5.tip_pose(q)
    none = self_motion_poses(
        ur5,
        Goals.of(ur5.task, [[*p, *pin.rpy.matrixToRpy(R)]]),
        q,
        spacing=0.1,
        count=10,
        settings=PlanSettings(),
        bounds=(ur5.kin.lower, ur5.kin.upper),
    )
    assert none.shape == (0, 6)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("constraints", "size"), [(UNCONSTRAINED, 0.05), (None, 0.02)], ids=["bare", "default cell"]
)
def test_a_short_panda_circle(constraints, size) -> None:
    """The pose task, 7 joints, a circle of 30 waypoints: at least the minimum-norm count;
    in the default cell the clearance checks of the search leave its count the injection's."""
    arm = load_arm("panda")
    q = optimize_pose(arm, effort=0.3, constraints=constraints).q
    R, p = arm.tip_pose(q)
    path = circle_path(
        arm, p - [size, 0, 0], size, orientation=pin.rpy.matrixToRpy(R), waypoints=30
    )
    result = plan_motion(
        arm,
        path,
        q,
        settings=PlanSettings(failure_times=6),
        constraints=constraints,
        recoverability=True,
    )
    best = result.recoverability
    assert best is not None
    assert best.recoverable_share >= result.minimum_norm.recoverable_share
    _check_motion(arm, path, result, constraints)
    if constraints is None and result.minimum_norm.clear is not None:
        assert best.clear is not None
        assert best.clear.all() or not result.minimum_norm.clear.all()


# --------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------


RADIAL = (
    "planar_3r",
    "--path",
    "line",
    "--centre",
    "0.785,0,0",
    "--size",
    "0.37",
    "--waypoints",
    "21",
    "--failure-times",
    "5",
    "--start",
    "-0.6,0.6,0.6",
)


@pytest.mark.slow
def test_plan_recoverability_json_and_files(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    d = run_json(
        capsys,
        "plan",
        *RADIAL,
        "--recoverability",
        "--lanes",
        "40",
        "--out",
        str(out),
        "--json",
    )
    best = d["recoverability"]
    assert best["recoverable_share"] > d["minimum_norm"]["recoverable_share"]
    assert best["search"]["lanes"] <= 42 and best["lanes"] == 40 and best["lane_spacing"] == 0.1
    assert len(best["recovery"]["error"]) == 3 and len(best["q"]) == 21
    assert (out / "planar_3r_plan_recoverability.csv").exists()
    rows = (out / "planar_3r_plan_failures.csv").read_text().splitlines()
    assert sum(r.startswith("recoverability,") for r in rows) == 3 * 5


def test_plan_recoverability_text(capsys) -> None:
    code, text, err = run(capsys, "plan", *RADIAL, "--recoverability")
    assert code == 0, err
    assert "recoverability  " in text and "poses 0.1 apart" in text
    start = ("--start", "-0.6,0.6,0.6", "--waypoints", "11", "--failure-times", "2")
    plain = run_json(capsys, "plan", "planar_3r", "--path", "line", *start, "--json")
    assert plain["recoverability"] is None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--lanes", "10"), "--lanes goes with --recoverability"),
        (("--lane-spacing", "0.2"), "--lane-spacing goes with --recoverability"),
        (("--lanes", "4", "--lane-spacing", "0.2"), "--lanes and --lane-spacing go with"),
        (("--recoverability", "--lanes", "-1"), "the number of lanes must be a count"),
        (("--recoverability", "--lane-spacing", "0"), "lane_spacing must be a positive"),
    ],
)
def test_bad_recoverability_options(capsys, tmp_path, args, message) -> None:
    out = tmp_path / "out"
    code, stdout, err = run(
        capsys,
        "plan",
        "planar_3r",
        "--path",
        "line",
        "--start",
        "0.3,0.5,0.5",
        *args,
        "--out",
        str(out),
    )
    assert code == 2 and stdout == "", err
    assert_one_line_error(err)
    assert message in err
    assert not out.exists() or not any(out.iterdir())
