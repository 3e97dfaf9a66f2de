"""Tests of ftarm.measures.kinematics: the Jacobian's joint derivatives, from the Jacobian alone.

Two independent references for every registry arm: Pinocchio's own kinematic derivatives
(``computeJointJacobiansTimeVariation`` with a unit joint velocity, then
``getFrameJacobianTimeVariation`` in ``LOCAL_WORLD_ALIGNED``), and central finite differences
of the Jacobian with the perturbation taken in Pinocchio's tangent space (``pin.integrate``).
The task-level derivatives of :meth:`Arm.jacobian_derivatives` are checked against finite
differences of :meth:`Arm.jacobian` in ftarm's own coordinates (angles and metres).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ftarm.arm.arm import Arm, load_arm
from ftarm.arm.registry import robot_names
from ftarm.measures.kinematics import spatial_jacobian_derivatives

NAMES = robot_names()
H = 1e-6
PIN_TOL = 1e-9
FD_TOL = 1e-6


def random_poses(arm: Arm, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(arm.lower, arm.upper, size=(count, arm.n))


def pinocchio_derivatives(arm: Arm, q: np.ndarray) -> np.ndarray:
    """dJ[j] = d J / d q_j from Pinocchio's time variation with v = e_j (fresh Data)."""
    model = arm.kin.model
    data = model.createData()
    q_pin = arm.to_pinocchio(q)
    out = np.empty((model.nv, 6, model.nv))
    for j in range(model.nv):
        v = np.zeros(model.nv)
        v[j] = 1.0
        pin.computeJointJacobiansTimeVariation(model, data, q_pin, v)
        pin.updateFramePlacements(model, data)
        out[j] = pin.getFrameJacobianTimeVariation(
            model, data, arm._tip_id, pin.LOCAL_WORLD_ALIGNED
        )
    return out


def fd_spatial_derivatives(arm: Arm, q: np.ndarray, h: float = H) -> np.ndarray:
    """Central differences of arm.spatial_jacobian, stepping in the tangent space."""
    model = arm.kin.model
    q_pin = arm.to_pinocchio(q)
    out = np.empty((model.nv, 6, model.nv))
    for j in range(model.nv):
        e = np.zeros(model.nv)
        e[j] = h
        q_plus = arm.q_from_pinocchio(pin.integrate(model, q_pin, e))
        q_minus = arm.q_from_pinocchio(pin.integrate(model, q_pin, -e))
        out[j] = (arm.spatial_jacobian(q_plus) - arm.spatial_jacobian(q_minus)) / (2 * h)
    return out


def fd_task_derivatives(arm: Arm, q: np.ndarray, h: float = H) -> np.ndarray:
    """Central differences of arm.jacobian in ftarm coordinates (rad or m per joint)."""
    out = np.empty((arm.n, arm.m, arm.n))
    for j in range(arm.n):
        e = np.zeros(arm.n)
        e[j] = h
        out[j] = (arm.jacobian(q + e) - arm.jacobian(q - e)) / (2 * h)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_spatial_derivatives_match_pinocchio(name: str) -> None:
    arm = load_arm(name)
    assert arm.kin.model.nv == arm.n
    for q in random_poses(arm, 3, seed=300 + len(name)):
        arm.check_q(q)
        J = arm.spatial_jacobian(q)
        dJ = spatial_jacobian_derivatives(J)
        assert dJ.shape == (arm.n, 6, arm.n)
        ref = pinocchio_derivatives(arm, q)
        tol = PIN_TOL * max(1.0, float(np.max(np.abs(ref))))
        err = float(np.max(np.abs(dJ - ref)))
        assert err < tol, f"{name} q={q.tolist()}: max |dJ - dJ_pin| = {err:.3g}"


@pytest.mark.parametrize("name", NAMES)
def test_spatial_derivatives_match_finite_differences(name: str) -> None:
    arm = load_arm(name)
    for q in random_poses(arm, 3, seed=700 + len(name)):
        dJ = spatial_jacobian_derivatives(arm.spatial_jacobian(q))
        ref = fd_spatial_derivatives(arm, q)
        tol = FD_TOL * max(1.0, float(np.max(np.abs(ref))))
        err = float(np.max(np.abs(dJ - ref)))
        assert err < tol, f"{name} q={q.tolist()}: max |dJ - dJ_fd| = {err:.3g}"


@pytest.mark.parametrize("name", NAMES)
def test_task_jacobian_derivatives_match_finite_differences(name: str) -> None:
    arm = load_arm(name)
    for q in random_poses(arm, 3, seed=900 + len(name)):
        J, dJ = arm.jacobian_derivatives(q)
        np.testing.assert_allclose(J, arm.jacobian(q), rtol=0, atol=1e-14)
        assert dJ.shape == (arm.n, arm.m, arm.n)
        ref = fd_task_derivatives(arm, q)
        tol = FD_TOL * max(1.0, float(np.max(np.abs(ref))))
        err = float(np.max(np.abs(dJ - ref)))
        assert err < tol, f"{name} q={q.tolist()}: max |dJ - dJ_fd| = {err:.3g}"


@pytest.mark.parametrize(("task", "length"), [("pose", 0.45), ("pose", 0.2), ("position", 1.5)])
def test_tiago_torso_task_derivatives_scale_the_prismatic_column(task: str, length: float) -> None:
    """The torso lift is in metres: its column scales by L, its derivatives are per metre."""
    arm = load_arm("tiago_torso_arm", task=task, length=length)
    assert arm.kin.prismatic[0]
    for q in random_poses(arm, 2, seed=41):
        _J, dJ = arm.jacobian_derivatives(q)
        ref = fd_task_derivatives(arm, q)
        tol = FD_TOL * max(1.0, float(np.max(np.abs(ref))))
        assert float(np.max(np.abs(dJ - ref))) < tol
        # Moving the prismatic joint translates the whole arm: no column changes.
        np.testing.assert_allclose(dJ[0], 0.0, atol=1e-12)
        # A prismatic column (axis, 0) changes only by rotation of the joints before it
        # (none here), so its derivative in every joint after it is zero too.
        np.testing.assert_allclose(dJ[:, :, 0], 0.0, atol=1e-12)


def test_derivatives_batch_equal_stacked() -> None:
    arm = load_arm("panda")
    Q = random_poses(arm, 4, seed=5)
    JJ = arm.spatial_jacobians(Q)
    batch = spatial_jacobian_derivatives(JJ)
    assert batch.shape == (4, arm.n, 6, arm.n)
    for i, q in enumerate(Q):
        np.testing.assert_allclose(
            batch[i], spatial_jacobian_derivatives(arm.spatial_jacobian(q)), atol=1e-15
        )


def test_planar_closed_form() -> None:
    """Planar 3R with equal links a: dJ/dq_1 rotates every column by 90 degrees."""
    arm = load_arm("planar_3r")
    q = np.array([0.4, -0.7, 1.1])
    J, dJ = arm.jacobian_derivatives(q)
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    # Joint 1 rotates the whole arm about z: d(column)/dq1 = z x column.
    np.testing.assert_allclose(dJ[0], rot @ J, atol=1e-14)
    # Closed form of column 1, J[:, 0] = sum_i a (-sin, cos)(q1 + ... + qi).
    a = 1.0 / 3.0
    th = np.cumsum(q)
    d_col0_dq3 = a * np.array([-np.cos(th[2]), -np.sin(th[2])])
    np.testing.assert_allclose(dJ[2][:, 0], d_col0_dq3 / arm.length, atol=1e-12)
