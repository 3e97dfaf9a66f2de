"""Failure modes beyond a lock: a free-swinging joint against Pinocchio's dynamics called
directly (ABA, RNEA) and a pendulum's closed form; a slowed joint between a lock and health."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import brentq

import ftarm
from ftarm.exceptions import InvalidInputError, ModelError
from ftarm.failure.modes import (
    FailureMode,
    audit_failure_mode,
    free_swinging_jacobian,
    gravity_torques,
    inertia_matrix,
    resting_angles,
    velocity_limits,
)
from ftarm.measures.capacity import zonotope_inradius

INERTIA = '<inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/>'


def _pendulum(folder: Path, *, masses: tuple[float, float] = (2.0, 1.0), v2: str = "3") -> Path:
    """A double pendulum swinging in the x-z plane: axes along y, links along x of 1 m and
    0.5 m, point masses at 1 m on link 1 and 0.5 m on link 2; gravity along -z."""
    m1, m2 = masses

    def inertial(x: float, m: float) -> str:
        if m == 0:
            return ""
        return f'<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/>{INERTIA}</inertial>'

    limit = 'lower="-3.14159" upper="3.14159" effort="1"'
    text = f"""<robot name="pendulum">
  <link name="base"/>
  <link name="l1">{inertial(1.0, m1)}</link>
  <link name="l2">{inertial(0.5, m2)}</link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit {limit} velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 1 0"/><limit {limit} velocity="{v2}"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
</robot>"""
    path = folder / "pendulum.urdf"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory: pytest.TempPathFactory) -> ftarm.Arm:
    return ftarm.load_arm(str(_pendulum(tmp_path_factory.mktemp("p"))), task="x,z", length=1.0)


@pytest.fixture(scope="module")
def panda() -> ftarm.Arm:
    return ftarm.load_arm("panda")


def _hanging(angle_in_link: float) -> float:
    """The joint angle that points a direction at ``angle_in_link`` (rotation sense about +y,
    from the link's x axis) straight down: rotating x by pi/2 about +y gives -z."""
    return math.remainder(math.pi / 2 - angle_in_link, 2 * math.pi)


@pytest.mark.parametrize("q", [(0.3, 0.2), (-1.0, 2.5), (2.0, -0.4)])
def test_pendulum_rests_hanging_down(pendulum: ftarm.Arm, q: tuple[float, float]) -> None:
    q1, q2 = q
    # Joint 2 free, joint 1 held: link 2 hangs, q1 + q2 = pi/2.
    rest, stable = resting_angles(pendulum, q, 1)
    assert stable == pytest.approx((_hanging(q1),), abs=1e-12)
    assert rest == pytest.approx(_hanging(q1), abs=1e-12)
    # Joint 1 free, joint 2 held: the two masses' centre hangs below joint 1.
    x = (2.0 * 1.0 + 1.0 * (1.0 + 0.5 * math.cos(q2))) / 3.0
    z = (1.0 * -0.5 * math.sin(q2)) / 3.0
    rest, stable = resting_angles(pendulum, q, 0)
    assert stable == pytest.approx((_hanging(math.atan2(-z, x)),), abs=1e-12)
    assert rest == pytest.approx(stable[0], abs=1e-12)


def test_a_free_joint_falls_to_the_limit_in_its_way(tmp_path: Path) -> None:
    text = (
        _pendulum(tmp_path)
        .read_text()
        .replace(
            'lower="-3.14159" upper="3.14159" effort="1" velocity="3"',
            'lower="-0.5" upper="0.5" effort="1" velocity="3"',
        )
    )
    path = tmp_path / "short.urdf"
    path.write_text(text)
    arm = ftarm.load_arm(str(path), task="x,z", length=1.0)
    # Link 2 horizontal with link 1 horizontal: it falls towards +q2 (down) and stops at 0.5.
    rest, stable = resting_angles(arm, [0.0, 0.0], 1)
    assert rest == pytest.approx(0.5) and stable == ()
    # Held at q1 = 1.2 the hanging angle 0.37 is inside the range: it stops there, from
    # either side.
    for start in (-0.4, 0.45):
        rest, stable = resting_angles(arm, [1.2, start], 1)
        assert rest == pytest.approx(math.pi / 2 - 1.2, abs=1e-12)


def _gravity_zeros(arm: ftarm.Arm, q: np.ndarray, f: int) -> list[float]:
    """Stable zeros of the free joint's generalized gravity on a dense grid, by brentq on
    Pinocchio's RNEA directly (not ftarm's two-point sinusoid)."""
    model = arm.kin.model
    data = model.createData()

    def g(theta: float) -> float:
        x = q.copy()
        x[f] = theta
        return float(pin.rnea(model, data, x, np.zeros(model.nv), np.zeros(model.nv))[f])

    grid = np.linspace(arm.lower[f], arm.upper[f], 2001)
    values = [g(t) for t in grid]
    return [
        brentq(g, a, b, xtol=1e-14)
        for a, b, ga, gb in zip(grid, grid[1:], values, values[1:], strict=False)
        if ga < 0 < gb
    ]


def test_panda_free_joint_against_pinocchio(panda: ftarm.Arm) -> None:
    model = panda.kin.model
    data = model.createData()
    rng = np.random.default_rng(7)
    for q in panda.sample(4, seed=3):
        audit = audit_failure_mode(panda, q, "free")
        M = inertia_matrix(panda, q)
        assert np.array_equal(M, M.T)
        assert np.allclose(np.triu(M), np.triu(pin.crba(model, data, q)), rtol=0, atol=1e-15)
        J6 = panda.spatial_jacobian(q)
        for f, joint in enumerate(audit.joints):
            # Forward dynamics (ABA, not CRBA) with the free joint's torque zero, for n + 1
            # random torques of the others: the tip's and the free joint's accelerations are
            # affine in the others' accelerations; fit the map exactly and compare its slope
            # with J~ and its intercept (the others held still) with the drift.
            others = [i for i in range(panda.n) if i != f]
            tau = rng.normal(size=(panda.n + 1, panda.n)) * 5
            tau[:, f] = 0.0
            qdd = np.array([pin.aba(model, data, q, np.zeros(panda.n), t) for t in tau])
            design = np.hstack([np.ones((panda.n + 1, 1)), qdd[:, others]])
            fit = np.linalg.lstsq(design, np.hstack([qdd @ J6.T, qdd[:, [f]]]), rcond=None)[0]
            drift = np.concatenate([joint.drift_linear, joint.drift_angular])
            assert np.allclose(fit[0, :6], drift, rtol=0, atol=1e-9)
            assert np.allclose(fit[1:, :6].T, free_swinging_jacobian(J6, M, f), atol=1e-9)
            assert fit[0, 6] == pytest.approx(joint.acceleration, abs=1e-9)
            # Resting angles against RNEA's zeros on a grid.
            zeros = _gravity_zeros(panda, q, f)
            assert len(joint.rest_angles) == len(zeros)
            assert np.allclose(joint.rest_angles, zeros, atol=1e-9)


def test_free_sigma_min_is_the_m_th_singular_value_of_j_tilde(panda: ftarm.Arm) -> None:
    q = panda.sample(1, seed=11)[0]
    audit = audit_failure_mode(panda, q, "free")
    J, M = panda.jacobian(q), inertia_matrix(panda, q)
    for f, joint in enumerate(audit.joints):
        s = np.linalg.svd(free_swinging_jacobian(J, M, f), compute_uv=False)
        assert joint.sigma_min == pytest.approx(s[-1], rel=1e-10, abs=1e-14)
        # Braked where it stops: the locked measure at the resting angle.
        at_rest = q.copy()
        at_rest[f] = joint.rest
        locked = ftarm.fault_tolerance(panda.jacobian(at_rest)).locked_sigma_min[f]
        assert joint.sigma_min_at_rest == pytest.approx(locked, abs=1e-12)
    assert audit.worst_case == min(j.sigma_min for j in audit.joints)


def test_slow_joint_between_a_lock_and_health(panda: ftarm.Arm) -> None:
    q = panda.sample(1, seed=2)[0]
    locked = audit_failure_mode(panda, q, "locked")
    assert [j.sigma_min for j in locked.joints] == pytest.approx(
        ftarm.audit_pose(panda, q).measures.locked_sigma_min.tolist(), abs=1e-12
    )
    stopped = audit_failure_mode(panda, q, FailureMode("slow", 0.0))
    for a, b in zip(locked.joints, stopped.joints, strict=True):
        assert a.sigma_min == pytest.approx(b.sigma_min, abs=1e-12)
        assert a.capacity.linear == pytest.approx(b.capacity.linear, rel=1e-12)
    full = audit_failure_mode(panda, q, "slow:1")
    sigma_6 = np.linalg.svd(panda.jacobian(q), compute_uv=False)[-1]
    assert all(j.sigma_min == pytest.approx(sigma_6, rel=1e-12) for j in full.joints)
    assert full.worst_capacity().linear == pytest.approx(full.healthy.linear, rel=1e-12)
    # More speed left, never less dexterity or capacity.
    previous = stopped
    for alpha in (0.25, 0.5, 0.75, 1.0):
        now = audit_failure_mode(panda, q, f"slow:{alpha}")
        for a, b in zip(previous.joints, now.joints, strict=True):
            assert b.sigma_min >= a.sigma_min - 1e-12
            assert b.capacity.angular >= a.capacity.angular - 1e-12
        previous = now


def test_capacity_uses_the_velocity_limits_in_physical_units(panda: ftarm.Arm) -> None:
    q = panda.pose("ready")
    audit = audit_failure_mode(panda, q, "locked")
    v = velocity_limits(panda)
    assert v.tolist() == pytest.approx([2.175] * 4 + [2.61] * 3)
    J6 = panda.spatial_jacobian(q)
    assert audit.healthy.linear == pytest.approx(zonotope_inradius(J6[:3], v), rel=1e-12)
    assert audit.healthy.angular == pytest.approx(zonotope_inradius(J6[3:], v), rel=1e-12)
    doubled = audit_failure_mode(panda, q, "locked", velocity_limits=2 * v)
    assert doubled.healthy.linear == pytest.approx(2 * audit.healthy.linear, rel=1e-12)
    position = audit_failure_mode(panda.with_task("position"), q, "locked").to_dict()
    assert position["velocity_capacity"]["healthy"]["angular"] is None
    assert set(position["velocity_capacity"]["per_joint"]) == set(panda.joint_names)


def test_json_keys(pendulum: ftarm.Arm) -> None:
    out = audit_failure_mode(pendulum, [0.3, 0.2], "free").to_dict()
    assert out["failure"] == "free"
    assert {"name", "sigma_min", "drift", "rest_angles", "velocity_capacity"} <= set(
        out["joints"][0]
    )
    assert set(out["velocity_capacity"]) == {"healthy", "per_joint", "worst"}
    # The drift of the pendulum's joint 2, by hand: a point mass of 1 kg at 0.5 m with
    # inertia 1e-6, held at q1 = 0.3: qdd2 = -g2 / M22.
    g2 = gravity_torques(pendulum, [0.3, 0.2])[1]
    M22 = inertia_matrix(pendulum, [0.3, 0.2])[1, 1]
    assert pytest.approx(0.25 + 1e-6, rel=1e-12) == M22
    assert out["joints"][1]["acceleration"] == pytest.approx(-g2 / M22, rel=1e-12)
    assert g2 == pytest.approx(-9.81 * 0.5 * math.cos(0.5), rel=1e-9)


@pytest.mark.parametrize("text", ["slow:2", "slow:-0.1", "slow:nan", "slow", "free:1", "limp"])
def test_bad_modes(text: str) -> None:
    with pytest.raises(InvalidInputError):
        FailureMode.parse(text)


def test_no_inertia_no_free_failure(tmp_path: Path) -> None:
    arm = ftarm.load_arm(str(_pendulum(tmp_path, masses=(0, 0))), task="x,z", length=1.0)
    with pytest.raises(ModelError, match="inertia"):
        audit_failure_mode(arm, [0.1, 0.2], "free")
    audit_failure_mode(arm, [0.1, 0.2], "slow:0.5")  # a slow failure needs none


def test_no_velocity_limit(tmp_path: Path) -> None:
    arm = ftarm.load_arm(str(_pendulum(tmp_path, v2="0")), task="x,z", length=1.0)
    with pytest.raises(ModelError, match="--velocity-limits"):
        audit_failure_mode(arm, [0.1, 0.2], "locked")
    audit_failure_mode(arm, [0.1, 0.2], "locked", velocity_limits=[1.0, 1.0])
    with pytest.raises(InvalidInputError, match="2 positive velocity limits"):
        audit_failure_mode(arm, [0.1, 0.2], "locked", velocity_limits=[1.0])


def _slider(folder: Path) -> Path:
    """A prismatic joint along x carrying a 2R planar arm (axes along y) with point masses:
    the task Jacobian's prismatic column is scaled by L, so M must be too."""
    limit = 'lower="-1" upper="1" effort="1" velocity="1"'
    mass = '<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/>' + INERTIA + "</inertial>"
    text = f"""<robot name="slider">
  <link name="base"/>
  <link name="cart">{mass.format(x=0.0, m=3.0)}</link>
  <link name="l1">{mass.format(x=0.6, m=2.0)}</link>
  <link name="l2">{mass.format(x=0.4, m=1.0)}</link>
  <link name="tip"/>
  <joint name="s" type="prismatic"><parent link="base"/><child link="cart"/>
    <axis xyz="1 0 0"/><limit {limit}/></joint>
  <joint name="j1" type="revolute"><parent link="cart"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit {limit}/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.6 0 0"/>
    <axis xyz="0 1 0"/><limit {limit}/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>"""
    path = folder / "slider.urdf"
    path.write_text(text)
    return path


def test_free_joint_of_a_prismatic_arm_in_the_task_jacobians_units(tmp_path: Path) -> None:
    """J~ from the physical J and M, then normalised as ftarm normalises J: the audit's
    sigma_min (it was off by L for the prismatic joint's coupling before M was scaled)."""
    arm = ftarm.load_arm(str(_slider(tmp_path)), task="x,z", length=2.5)
    q = np.array([0.2, 0.7, -0.9])
    audit = audit_failure_mode(arm, q, "free")
    J6, M = arm.spatial_jacobian(q), inertia_matrix(arm, q)
    for f in range(arm.n):
        others = [i for i in range(arm.n) if i != f]
        tilde = np.zeros((6, arm.n))
        tilde[:, others] = free_swinging_jacobian(J6, M, f)
        J = arm.task.apply(tilde, arm.kin.prismatic)[:, others]
        s = np.linalg.svd(J, compute_uv=False)[arm.m - 1]
        assert audit.joints[f].sigma_min == pytest.approx(s, rel=1e-12)
