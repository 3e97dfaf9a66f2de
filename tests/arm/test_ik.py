"""Tests of ftarm.arm.ik and its kernels: tip placements and errors against Pinocchio and NumPy,
batched solutions checked by forward kinematics, locked joints, limits, independence of the
batch."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ftarm.arm.arm import load_arm
from ftarm.arm.ik import (
    Goals,
    IKSettings,
    goal_columns,
    placement_errors,
    rpy_matrices,
    solve_ik,
    tip_errors,
)
from ftarm.arm.registry import robot_names
from ftarm.arm.tasks import resolve_task
from ftarm.exceptions import InvalidInputError


@pytest.mark.parametrize("name", robot_names())
def test_compiled_tip_kinematics_match_pinocchio(name: str) -> None:
    arm = load_arm(name)
    Q = arm.sample(40, seed=2)
    R, p, J = arm.tip_kinematics(Q, method="compiled")
    Rd, pd, Jd = arm.tip_kinematics(Q, method="direct")
    np.testing.assert_allclose(R, Rd, atol=1e-12)
    np.testing.assert_allclose(p, pd, atol=1e-12)
    np.testing.assert_allclose(J, Jd, atol=1e-12)
    np.testing.assert_array_equal(J, arm.spatial_jacobians(Q, method="compiled"))
    R0, p0 = arm.tip_pose(Q[0])
    np.testing.assert_allclose(R[0], R0, atol=1e-12)
    np.testing.assert_allclose(p[0], p0, atol=1e-12)


def test_goal_columns_of_the_tasks() -> None:
    assert goal_columns(resolve_task("planar", 1)) == ("x", "y")
    assert goal_columns(resolve_task("position", 1)) == ("x", "y", "z")
    assert goal_columns(resolve_task("x,z", 1)) == ("x", "z")
    assert goal_columns(resolve_task("pose", 1)) == ("x", "y", "z", "roll", "pitch", "yaw")
    assert goal_columns(resolve_task("orientation", 1)) == ("roll", "pitch", "yaw")
    with pytest.raises(InvalidInputError, match="part of the orientation"):
        goal_columns(resolve_task("planar-pose", 1))


def test_rpy_matrices_are_pinocchios() -> None:
    rpy = np.random.default_rng(1).uniform(-3, 3, (20, 3))
    for r, R in zip(rpy, rpy_matrices(rpy), strict=True):
        np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(*r), atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(
    axis=st.tuples(*(st.floats(-1, 1) for _ in range(3))).filter(
        lambda a: np.linalg.norm(a) > 1e-3
    ),
    angle=st.one_of(st.floats(0, np.pi), st.floats(np.pi - 1e-3, np.pi), st.floats(0, 1e-5)),
)
def test_rotation_error_is_log3(axis: tuple[float, float, float], angle: float) -> None:
    task = resolve_task("pose", 0.5)
    w = np.array(axis) / np.linalg.norm(axis) * angle
    R = Rotation.from_rotvec(w).as_matrix()[None]
    goals = Goals.of(task, [[0.1, 0.2, 0.3, 0.0, 0.0, 0.0]])
    e, ep, eo = placement_errors(goals, R, np.array([[0.2, 0.2, 0.3]]))
    log = pin.log3(R[0])
    if angle > np.pi - 1e-6:  # a half turn: w and -w are the same rotation
        assert min(np.linalg.norm(e[0, 3:] - log), np.linalg.norm(e[0, 3:] + log)) < 1e-8
    else:
        np.testing.assert_allclose(e[0, 3:], log, atol=1e-10)
    np.testing.assert_allclose(e[0, :3], [0.2, 0.0, 0.0])  # 0.1 m over L = 0.5 m
    assert ep[0] == pytest.approx(0.1) and eo[0] == pytest.approx(np.linalg.norm(log))


@pytest.mark.slow
@pytest.mark.parametrize("task", ["position", "pose"])
def test_solutions_reach_their_goals_by_forward_kinematics(task: str) -> None:
    arm = load_arm("panda", task=task)
    Qt = arm.sample(200, seed=5)
    R, p, _ = arm.tip_kinematics(Qt)
    values = p if task == "position" else np.hstack([p, Rotation.from_matrix(R).as_euler("xyz")])
    goals = Goals.of(arm.task, values)
    sol = solve_ik(arm, goals, arm.sample(200, seed=9))
    assert sol.solved.mean() > 0.5  # from random starts
    for q, ok, target in zip(sol.q, sol.solved, values, strict=True):
        if not ok:
            continue
        Rq, pq = arm.tip_pose(q)  # Pinocchio, not the compiled kernel
        assert np.linalg.norm(pq - target[:3]) <= 1e-4
        if task == "pose":
            assert np.linalg.norm(pin.log3(Rq @ pin.rpy.rpyToMatrix(*target[3:]).T)) <= 1e-3
        assert np.all(q >= arm.kin.lower) and np.all(q <= arm.kin.upper)
    _, ep, eo = tip_errors(arm, goals, sol.q)
    np.testing.assert_allclose(ep, sol.position_error, atol=1e-15)
    np.testing.assert_allclose(eo, sol.orientation_error, atol=1e-15)


def test_a_locked_joint_never_moves_and_limits_hold() -> None:
    arm = load_arm("panda", task="position")
    rng = np.random.default_rng(0)
    goals = Goals.of(arm.task, rng.uniform([-0.8, -0.8, -0.2], [0.8, 0.8, 1.2], (300, 3)))
    Q0 = arm.sample(300, seed=3)
    lock = rng.integers(-1, arm.n, 300)
    sol = solve_ik(arm, goals, Q0, locked=lock)
    rows = np.flatnonzero(lock >= 0)
    np.testing.assert_array_equal(sol.q[rows, lock[rows]], Q0[rows, lock[rows]])
    assert np.all(sol.q >= arm.kin.lower) and np.all(sol.q <= arm.kin.upper)
    assert 0 < sol.solved.mean() < 1  # some goals are out of reach


def test_an_answer_does_not_depend_on_the_rest_of_the_batch() -> None:
    arm = load_arm("panda", task="pose")
    Qt = arm.sample(64, seed=7)
    R, p, _ = arm.tip_kinematics(Qt)
    goals = Goals.of(arm.task, np.hstack([p, Rotation.from_matrix(R).as_euler("xyz")]))
    Q0 = arm.sample(64, seed=8)
    whole = solve_ik(arm, goals, Q0)
    for part in (np.arange(5), np.arange(30, 64), np.array([63, 0, 17])):
        alone = solve_ik(arm, goals.take(part), Q0[part])
        np.testing.assert_array_equal(alone.q, whole.q[part])
        np.testing.assert_array_equal(alone.solved, whole.solved[part])


def test_unreachable_goals_stop_early_and_say_so() -> None:
    arm = load_arm("planar_3r")
    goals = Goals.of(arm.task, [[1.5, 0.0], [0.5, 0.2]])
    sol = solve_ik(arm, goals, [[0.3, 0.4, 0.5]] * 2, settings=IKSettings(iterations=200))
    assert not sol.solved[0] and sol.solved[1]
    assert sol.position_error[0] == pytest.approx(0.5, abs=1e-6)  # the nearest point, r = 1
    assert sol.iterations[0] < 200  # it stalled and stopped


def test_bad_goals_and_settings() -> None:
    task = resolve_task("position", 1)
    with pytest.raises(InvalidInputError, match="3 values"):
        Goals.of(task, [[1.0, 2.0]])
    with pytest.raises(InvalidInputError, match="finite"):
        Goals.of(task, [[1.0, np.nan, 2.0]])
    with pytest.raises(InvalidInputError, match="iterations"):
        IKSettings(iterations=0)
    with pytest.raises(InvalidInputError, match="position_tolerance"):
        IKSettings(position_tolerance=0.0)
    arm = load_arm("planar_3r")
    with pytest.raises(InvalidInputError, match="one start"):
        solve_ik(arm, Goals.of(arm.task, [[0.1, 0.1]]), np.zeros((2, 3)))
