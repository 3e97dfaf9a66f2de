"""Tests of ftarm.arm.arm: Jacobians against finite differences, configurations, loading, errors.

The reference Jacobian is built here from Pinocchio's forward kinematics alone (a fresh
``Data``, ``pin.integrate`` in the tangent space, central differences), never from
``computeFrameJacobian``. Small URDFs are written to ``tmp_path`` from the strings below.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ftarm.arm.arm import Arm, load_arm
from ftarm.arm.registry import get_spec, robot_names, robots_dir
from ftarm.exceptions import (
    FrameNotFoundError,
    InvalidInputError,
    JointNotFoundError,
    ModelError,
    OutsideLimitsError,
    RobotNotFoundError,
)
from ftarm.measures.locked import fault_tolerance

NAMES = robot_names()
H = 1e-6
FD_TOL = 1e-6

# Rows of each named task, written out from robots/README.md.
TASK_ROWS = {
    "position": [0, 1, 2],
    "orientation": [3, 4, 5],
    "pose": [0, 1, 2, 3, 4, 5],
    "planar": [0, 1],
    "planar-pose": [0, 1, 5],
}

# --------------------------------------------------------------------------------------------
# URDF fixtures
# --------------------------------------------------------------------------------------------

_LIMIT = '<limit lower="-2.5" upper="2.5" effort="1" velocity="1"/>'


def _revolute(name: str, parent: str, child: str, x: float, extra: str = "") -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>{_LIMIT}{extra}</joint>'
    )


def _fixed(name: str, parent: str, child: str, x: float) -> str:
    return (
        f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} 0 0" rpy="0 0 0"/></joint>'
    )


def _links(*names: str) -> str:
    return "".join(f'<link name="{n}"/>' for n in names)


# Planar 3R with links 0.4, 0.3, 0.2 m; the tool point "ee" hangs off link3 by a fixed joint.
A = (0.4, 0.3, 0.2)
PLANAR_3R = (
    '<?xml version="1.0"?>\n<robot name="three">'
    + _links("base", "link1", "link2", "link3", "ee")
    + _revolute("j1", "base", "link1", 0.0)
    + _revolute("j2", "link1", "link2", A[0])
    + _revolute("j3", "link2", "link3", A[1])
    + _fixed("ee_joint", "link3", "ee", A[2])
    + "</robot>\n"
)

# A base with two 2R chains, ending in left_tip and right_tip.
BRANCHED = (
    '<?xml version="1.0"?>\n<robot name="branched">'
    + _links("base", "l1", "l2", "left_tip", "r1", "r2", "right_tip")
    + _revolute("jl1", "base", "l1", 0.0)
    + _revolute("jl2", "l1", "l2", 0.3)
    + _fixed("left_tip_joint", "l2", "left_tip", 0.2)
    + _revolute("jr1", "base", "r1", 0.1)
    + _revolute("jr2", "r1", "r2", 0.3)
    + _fixed("right_tip_joint", "r2", "right_tip", 0.2)
    + "</robot>\n"
)

# j2 mimics j1.
MIMIC = (
    '<?xml version="1.0"?>\n<robot name="mimic">'
    + _links("base", "link1", "link2", "link3", "ee")
    + _revolute("j1", "base", "link1", 0.0)
    + _revolute("j2", "link1", "link2", 0.4, '<mimic joint="j1" multiplier="1" offset="0"/>')
    + _revolute("j3", "link2", "link3", 0.3)
    + _fixed("ee_joint", "link3", "ee", 0.2)
    + "</robot>\n"
)


def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------
# Independent references
# --------------------------------------------------------------------------------------------


def fd_spatial_jacobian(arm: Arm, q: np.ndarray, h: float = H) -> np.ndarray:
    """Central differences of Pinocchio forward kinematics, world-aligned at the tip."""
    model = arm.kin.model
    data = model.createData()
    fid = model.getFrameId(arm.tip)
    q_pin = arm.to_pinocchio(q)

    def fk(qp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.framesForwardKinematics(model, data, qp)
        M = data.oMf[fid]
        return np.array(M.translation), np.array(M.rotation)

    J = np.zeros((6, model.nv))
    for j in range(model.nv):
        e = np.zeros(model.nv)
        e[j] = h
        p_plus, R_plus = fk(pin.integrate(model, q_pin, e))
        p_minus, R_minus = fk(pin.integrate(model, q_pin, -e))
        J[:3, j] = (p_plus - p_minus) / (2 * h)
        J[3:, j] = pin.log3(R_plus @ R_minus.T) / (2 * h)
    return J


def urdf_joint_elements(path: Path) -> dict[str, ET.Element]:
    root = ET.parse(path).getroot()
    return {j.get("name", ""): j for j in root.findall("joint")}


def random_configs(arm: Arm, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(arm.lower, arm.upper, size=(count, arm.n))


def reference_task_jacobian(arm: Arm, S: np.ndarray, task: str, L: float) -> np.ndarray:
    types = urdf_joint_elements(arm.kin.urdf)
    prismatic = [types[j].get("type") == "prismatic" for j in arm.joint_names]
    rows = TASK_ROWS[task]
    out = np.empty((len(rows), arm.n))
    for a, r in enumerate(rows):
        for c in range(arm.n):
            v = S[r, c] / L if r < 3 else S[r, c]
            out[a, c] = v * L if prismatic[c] else v
    return out


# --------------------------------------------------------------------------------------------
# Jacobians of every registry arm
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_spatial_jacobian_matches_finite_differences(name: str) -> None:
    arm = load_arm(name)
    for q in random_configs(arm, 3, seed=1000 + len(name)):
        arm.check_q(q)
        J = arm.spatial_jacobian(q)
        assert J.shape == (6, arm.n)
        ref = fd_spatial_jacobian(arm, q)
        tol = FD_TOL * max(1.0, float(np.linalg.norm(ref)))
        err = float(np.max(np.abs(J - ref)))
        assert err < tol, f"{name} q={q.tolist()}: max |J - J_fd| = {err:.3g}"


@pytest.mark.parametrize("name", NAMES)
def test_spatial_jacobian_at_sobol_samples_matches_finite_differences(name: str) -> None:
    arm = load_arm(name)
    for q in arm.sample(2, seed=5):
        ref = fd_spatial_jacobian(arm, q)
        tol = FD_TOL * max(1.0, float(np.linalg.norm(ref)))
        assert np.max(np.abs(arm.spatial_jacobian(q) - ref)) < tol


@pytest.mark.parametrize("name", NAMES)
def test_task_jacobian_is_scaled_rows_of_spatial(name: str) -> None:
    arm = load_arm(name)
    spec = get_spec(name)
    rng = np.random.default_rng(77)
    for q in rng.uniform(arm.lower, arm.upper, size=(3, arm.n)):
        S = arm.spatial_jacobian(q)
        np.testing.assert_allclose(
            arm.jacobian(q),
            reference_task_jacobian(arm, S, spec.task, spec.length),
            rtol=1e-13,
            atol=1e-15,
        )
        for task, L in (("pose", 0.3), ("position", 2.0), ("planar-pose", 0.7)):
            other = arm.with_task(task, L)
            np.testing.assert_allclose(
                other.jacobian(q),
                reference_task_jacobian(arm, S, task, L),
                rtol=1e-13,
                atol=1e-15,
            )


@pytest.mark.parametrize("name", NAMES)
def test_joint_kinds_and_limits_match_urdf(name: str) -> None:
    arm = load_arm(name)
    joints = urdf_joint_elements(arm.kin.urdf)
    for i, jname in enumerate(arm.joint_names):
        kind = joints[jname].get("type")
        assert arm.kin.prismatic[i] == (kind == "prismatic"), jname
        assert arm.kin.continuous[i] == (kind == "continuous"), jname
        if kind == "continuous":
            assert arm.lower[i] == pytest.approx(-math.pi)
            assert arm.upper[i] == pytest.approx(math.pi)
        else:
            limit = joints[jname].find("limit")
            assert limit is not None
            assert arm.lower[i] == pytest.approx(float(limit.get("lower")), abs=1e-12), jname
            assert arm.upper[i] == pytest.approx(float(limit.get("upper")), abs=1e-12), jname


@pytest.mark.parametrize("name", NAMES)
def test_tip_pose_matches_full_model_with_locked_joints(name: str) -> None:
    """The reduced model must put the tip where the full model does, locked joints included."""
    arm = load_arm(name)
    full = arm.kin.full_model
    data = full.createData()
    fid = full.getFrameId(arm.tip)
    spec = get_spec(name)
    for q in random_configs(arm, 2, seed=31):
        qf = pin.neutral(full)
        values = {**spec.fixed, **dict(zip(arm.joint_names, q, strict=True))}
        for jid in range(1, full.njoints):
            joint = full.joints[jid]
            v = values.get(full.names[jid], 0.0)
            if joint.nq == 1:
                qf[joint.idx_q] = v
            else:
                qf[joint.idx_q : joint.idx_q + 2] = (math.cos(v), math.sin(v))
        pin.framesForwardKinematics(full, data, qf)
        R, p = arm.tip_pose(q)
        np.testing.assert_allclose(p, data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(R, data.oMf[fid].rotation, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_jacobians_equals_stacked_jacobian(name: str) -> None:
    arm = load_arm(name)
    Q = random_configs(arm, 4, seed=2024)
    JJ = arm.jacobians(Q)
    assert JJ.shape == (4, arm.m, arm.n)
    stacked = np.stack([arm.jacobian(q) for q in Q])
    np.testing.assert_allclose(JJ, stacked, rtol=0, atol=1e-14)
    SS = arm.spatial_jacobians(Q)
    np.testing.assert_allclose(SS, np.stack([arm.spatial_jacobian(q) for q in Q]), atol=1e-14)


def test_jacobian_does_not_depend_on_call_history() -> None:
    arm = load_arm("panda")
    q1, q2 = random_configs(arm, 2, seed=9)
    J1 = arm.jacobian(q1)
    arm.jacobian(q2)
    arm.tip_pose(q2)
    np.testing.assert_array_equal(arm.jacobian(q1), J1)


def test_tiago_torso_prismatic_column() -> None:
    arm = load_arm("tiago_torso_arm")
    assert arm.joint_names[0] == "torso_lift_joint"
    assert arm.kin.prismatic.tolist() == [True] + [False] * 7
    L = arm.length
    for q in random_configs(arm, 3, seed=4):
        S = arm.spatial_jacobian(q)
        J = arm.jacobian(q)
        # prismatic spatial column: (axis, 0), so the task column is (axis / L * L, 0)
        np.testing.assert_allclose(np.linalg.norm(S[:3, 0]), 1.0, atol=1e-12)
        np.testing.assert_allclose(S[3:, 0], 0.0, atol=1e-12)
        np.testing.assert_allclose(J[:3, 0], S[:3, 0], atol=1e-14)
        np.testing.assert_allclose(J[:3, 1:], S[:3, 1:] / L, atol=1e-14)
        np.testing.assert_allclose(J[3:, 1:], S[3:, 1:], atol=1e-14)


# --------------------------------------------------------------------------------------------
# Continuous joints (kinova)
# --------------------------------------------------------------------------------------------


def test_kinova_pinocchio_round_trip() -> None:
    arm = load_arm("kinova")
    model = arm.kin.model
    assert model.nv == 6
    assert model.nq == 9  # three continuous joints store (cos, sin)
    cont = arm.kin.continuous
    for q in random_configs(arm, 5, seed=11):
        qp = arm.to_pinocchio(q)
        assert qp.shape == (model.nq,)
        for i in range(arm.n):
            joint = model.joints[i + 1]
            if cont[i]:
                assert joint.nq == 2
                np.testing.assert_allclose(
                    qp[joint.idx_q : joint.idx_q + 2], [math.cos(q[i]), math.sin(q[i])], atol=1e-15
                )
            else:
                assert qp[joint.idx_q] == q[i]
        np.testing.assert_allclose(arm.q_from_pinocchio(qp), q, atol=1e-12)
        # a shifted angle comes back wrapped into (-pi, pi]
        shifted = q + 2 * math.pi * cont
        np.testing.assert_allclose(arm.to_pinocchio(shifted), qp, atol=1e-12)
        np.testing.assert_allclose(arm.q_from_pinocchio(arm.to_pinocchio(shifted)), q, atol=1e-12)


def test_kinova_jacobian_periodic_in_continuous_joints() -> None:
    arm = load_arm("kinova")
    cont = arm.kin.continuous.astype(float)
    for q in random_configs(arm, 3, seed=12):
        J = arm.jacobian(q)
        np.testing.assert_allclose(arm.jacobian(q + 2 * math.pi * cont), J, atol=1e-12)
        np.testing.assert_allclose(arm.jacobian(q - 4 * math.pi * cont), J, atol=1e-11)
        np.testing.assert_allclose(arm.jacobian(q + 2 * math.pi), J, atol=1e-12)
        np.testing.assert_allclose(
            arm.jacobians(np.stack([q, q + 2 * math.pi * cont])), np.stack([J, J]), atol=1e-12
        )


def test_kinova_check_q_accepts_continuous_values_beyond_pi() -> None:
    arm = load_arm("kinova")
    q = arm.pose("ready").copy()
    assert q[3] > math.pi  # the registry's own ready pose has joint_4 = 4.2
    arm.check_q(q)
    q[0], q[3], q[5] = 7.0, -9.5, 100.0
    np.testing.assert_array_equal(arm.check_q(q), q)
    bad = q.copy()
    bad[1] = arm.upper[1] + 0.1  # a revolute joint
    with pytest.raises(InvalidInputError, match="j2s6s200_joint_2"):
        arm.check_q(bad)


# --------------------------------------------------------------------------------------------
# Particular arms
# --------------------------------------------------------------------------------------------


def test_planar_3r_isotropic_pose() -> None:
    arm = load_arm("planar_3r_isotropic")
    J = arm.jacobian(arm.pose("isotropic"))
    assert J.shape == (2, 3)
    JJt = J @ J.T
    c = JJt[0, 0]
    r = 0.2
    assert c == pytest.approx(1.5 * r**2, abs=1e-12)
    np.testing.assert_allclose(JJt, c * np.eye(2), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(J, axis=0), [r, r, r], rtol=0, atol=1e-12)
    ft = fault_tolerance(J)
    assert float(ft.efficiency) == pytest.approx(1.0, abs=1e-9)


def test_planar_3r_isotropic_ready_is_not_isotropic() -> None:
    arm = load_arm("planar_3r_isotropic")
    J = arm.jacobian(arm.pose("ready"))
    s = np.linalg.svd(J, compute_uv=False)
    assert s[0] - s[1] > 1e-3


def test_ur5_pose_square_and_position() -> None:
    arm = load_arm("ur5", task="pose")
    q = arm.pose("ready")
    assert (arm.m, arm.n) == (6, 6)
    assert arm.jacobian(q).shape == (6, 6)
    pos = load_arm("ur5", task="position")
    assert (pos.m, pos.n) == (3, 6)
    assert pos.jacobian(q).shape == (3, 6)
    np.testing.assert_allclose(pos.jacobian(q), arm.jacobian(q)[:3], atol=1e-15)
    via = arm.with_task("position")
    assert via.kin is arm.kin
    assert (via.m, via.n) == (3, 6)
    assert via.length == arm.length


def test_with_task_length_only_keeps_task() -> None:
    arm = load_arm("ur5")
    other = arm.with_task(length=0.25)
    assert other.task.name == arm.task.name
    assert other.length == 0.25
    q = arm.pose("ready")
    np.testing.assert_allclose(other.jacobian(q)[:3], 2.0 * arm.jacobian(q)[:3], rtol=1e-14)
    np.testing.assert_allclose(other.jacobian(q)[3:], arm.jacobian(q)[3:], rtol=1e-14)


def test_load_arm_overrides_task_and_length() -> None:
    arm = load_arm("panda", task="x,y,wz", length=0.25)
    assert arm.task.rows == (0, 1, 5)
    assert arm.length == 0.25
    assert arm.m == 3


@pytest.mark.filterwarnings("ignore:The balance properties of Sobol")
def test_sample_inside_limits_and_seeded() -> None:
    arm = load_arm("panda")
    for count in (1, 3, 8):
        Q = arm.sample(count, seed=3)
        assert Q.shape == (count, arm.n)
        assert np.all((arm.lower <= Q) & (arm.upper >= Q))
        np.testing.assert_array_equal(Q, arm.sample(count, seed=3))
        arm.check_trajectory(Q)
    assert not np.array_equal(arm.sample(8, seed=3), arm.sample(8, seed=4))


# --------------------------------------------------------------------------------------------
# Loading a URDF file
# --------------------------------------------------------------------------------------------


def test_load_urdf_path_defaults(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R, "three.urdf")
    arm = load_arm(str(path))
    assert arm.name == "three"
    assert arm.tip == "ee"
    assert arm.joint_names == ("j1", "j2", "j3")
    assert arm.task.name == "pose"
    assert arm.length == 0.5
    assert (arm.m, arm.n) == (6, 3)
    np.testing.assert_allclose(arm.lower, [-2.5] * 3)
    np.testing.assert_allclose(arm.upper, [2.5] * 3)
    # forward kinematics of a planar 3R, written out
    rng = np.random.default_rng(42)
    for q in rng.uniform(-2.5, 2.5, size=(3, 3)):
        c = np.cumsum(q)
        p = np.array([np.sum(A * np.cos(c)), np.sum(A * np.sin(c)), 0.0])
        R, t = arm.tip_pose(q)
        np.testing.assert_allclose(t, p, atol=1e-14)
        np.testing.assert_allclose(
            R[:2, :2],
            [[math.cos(c[-1]), -math.sin(c[-1])], [math.sin(c[-1]), math.cos(c[-1])]],
            atol=1e-14,
        )
        # analytic planar Jacobian: column j is z x (p - p_j), angular part (0, 0, 1)
        S = arm.spatial_jacobian(q)
        for j in range(3):
            pj = np.array([np.sum(A[:j] * np.cos(c[:j])), np.sum(A[:j] * np.sin(c[:j])), 0.0])
            d = p - pj
            np.testing.assert_allclose(S[:, j], [-d[1], d[0], 0, 0, 0, 1], atol=1e-13)


def test_load_urdf_path_object_and_registry_file() -> None:
    path = robots_dir() / "planar_3r" / "planar_3r.urdf"
    arm = load_arm(path)
    assert arm.tip == "tip"
    assert arm.joint_names == ("joint1", "joint2", "joint3")
    reg = load_arm("planar_3r", task="pose", length=0.5)
    q = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(arm.jacobian(q), reg.jacobian(q), atol=1e-14)


def test_load_urdf_tip_subset_and_locked(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    whole = load_arm(path)
    arm = load_arm(path, tip="ee", joints=["j1", "j3"], fixed={"j2": 0.5})
    assert arm.joint_names == ("j1", "j3")
    assert arm.n == 2
    assert dict(arm.kin.fixed) == {"j2": 0.5}
    assert arm.kin.model.nq == 2
    q = np.array([0.2, -0.9])
    np.testing.assert_allclose(
        arm.spatial_jacobian(q), whole.spatial_jacobian([0.2, 0.5, -0.9])[:, [0, 2]], atol=1e-14
    )
    # joints given out of order come back in chain order
    assert load_arm(path, joints=["j3", "j1"]).joint_names == ("j1", "j3")


def test_load_urdf_inner_tip_locks_outer_joints(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    arm = load_arm(path, tip="link2")
    assert arm.joint_names == ("j1", "j2")
    assert dict(arm.kin.fixed) == {"j3": 0.0}
    # the link2 frame sits at joint j2, A[0] from the base; j3 and the last links do not count
    _, p = arm.tip_pose([0.0, 0.0])
    np.testing.assert_allclose(p, [A[0], 0, 0], atol=1e-15)
    _, p = arm.tip_pose([math.pi / 2, 0.3])
    np.testing.assert_allclose(p, [0, A[0], 0], atol=1e-15)


def test_load_branched_with_tip(tmp_path: Path) -> None:
    path = _write(tmp_path, BRANCHED)
    arm = load_arm(path, tip="left_tip")
    assert arm.joint_names == ("jl1", "jl2")
    assert set(arm.kin.fixed) == {"jr1", "jr2"}
    right = load_arm(path, tip="right_tip")
    assert right.joint_names == ("jr1", "jr2")
    _, p = right.tip_pose([0.0, 0.0])
    np.testing.assert_allclose(p, [0.6, 0, 0], atol=1e-15)


def test_mimic_joint_is_locked_by_default(tmp_path: Path) -> None:
    path = _write(tmp_path, MIMIC)
    arm = load_arm(path)
    assert arm.joint_names == ("j1", "j3")
    assert "j2" in arm.kin.fixed


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nothere.urdf"
    with pytest.raises(ModelError) as exc:
        load_arm(str(path))
    assert "nothere.urdf" in str(exc.value)
    assert "does not exist" in str(exc.value)


def test_missing_relative_file() -> None:
    with pytest.raises(ModelError, match="does not exist"):
        load_arm("definitely_missing_ftarm_robot.urdf")


def test_folder_path(tmp_path: Path) -> None:
    for value in (tmp_path, str(tmp_path)):
        with pytest.raises(ModelError, match="folder"):
            load_arm(value)


def test_malformed_xml(tmp_path: Path) -> None:
    path = _write(tmp_path, '<robot name="r"><link name="a"></robot>')
    with pytest.raises(ModelError, match="well-formed"):
        load_arm(path)


def test_root_not_robot(tmp_path: Path) -> None:
    path = _write(tmp_path, '<?xml version="1.0"?><sdf version="1.6"><model name="m"/></sdf>')
    with pytest.raises(ModelError) as exc:
        load_arm(path)
    assert "<sdf>" in str(exc.value)
    assert "<robot>" in str(exc.value)


def test_no_joints(tmp_path: Path) -> None:
    path = _write(tmp_path, '<robot name="r"><link name="a"/></robot>')
    with pytest.raises(ModelError, match="no joints"):
        load_arm(path)


def test_only_fixed_joints(tmp_path: Path) -> None:
    text = '<robot name="r">' + _links("a", "b") + _fixed("f", "a", "b", 0.1) + "</robot>"
    path = _write(tmp_path, text)
    with pytest.raises(ModelError, match="no movable joints"):
        load_arm(path)


def test_unknown_tip_suggests_close_frame(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    with pytest.raises(FrameNotFoundError) as exc:
        load_arm(path, tip="link22")
    msg = str(exc.value)
    assert "'link22'" in msg
    assert "did you mean" in msg and "'link2'" in msg


def test_unknown_tip_registry_arm() -> None:
    with pytest.raises(FrameNotFoundError) as exc:
        load_arm("panda", tip="panda_hand_tpc")
    assert "'panda_hand_tcp'" in str(exc.value)


def test_joint_not_in_model(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    with pytest.raises(JointNotFoundError) as exc:
        load_arm(path, joints=["j1", "j9"])
    assert "'j9'" in str(exc.value)


def test_joint_not_on_chain(tmp_path: Path) -> None:
    path = _write(tmp_path, BRANCHED)
    with pytest.raises(JointNotFoundError) as exc:
        load_arm(path, tip="left_tip", joints=["jl1", "jr2"])
    msg = str(exc.value)
    assert "'jr2'" in msg
    assert "chain" in msg
    assert "jl1" in msg and "jl2" in msg  # names the joints that are on the chain


def test_branched_without_tip(tmp_path: Path) -> None:
    path = _write(tmp_path, BRANCHED)
    with pytest.raises(ModelError) as exc:
        load_arm(path)
    msg = str(exc.value)
    assert "`tip`" in msg and "--" not in msg
    assert "left_tip" in msg and "right_tip" in msg


@pytest.mark.parametrize("name", ["panda", "baxter_left_arm", "talos_left_arm", "tiago_arm"])
def test_branched_robot_suggests_its_natural_end_effectors(name: str) -> None:
    """A whole robot's URDF without --tip: the suggestions name the hand and the tool point
    (the registry's tip among them), not only the fingers at the branch ends."""
    spec = get_spec(name)
    with pytest.raises(ModelError) as exc:
        load_arm(spec.urdf)
    msg = str(exc.value)
    assert "likely end effectors: " in msg
    likely = msg.split("likely end effectors: ")[1].split(";")[0].split(", ")
    assert spec.tip in likely
    assert not any("finger" in frame for frame in likely)
    if name == "panda":
        assert likely == ["panda_hand", "panda_hand_tcp"]


def test_tip_with_no_movable_joint_before_it(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    with pytest.raises(ModelError, match="no movable joints"):
        load_arm(path, tip="base")


def test_joint_named_twice(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    with pytest.raises(InvalidInputError, match="twice"):
        load_arm(path, joints=["j1", "j2", "j1"])


def test_unknown_locked_joint(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    with pytest.raises(JointNotFoundError, match="'jx'"):
        load_arm(path, joints=["j1", "j2"], fixed={"jx": 0.0})


def test_locked_value_outside_limits(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANAR_3R)
    with pytest.raises(InvalidInputError) as exc:
        load_arm(path, joints=["j1", "j2"], fixed={"j3": 3.0})
    assert "'j3'" in str(exc.value)


def test_unknown_robot_name() -> None:
    with pytest.raises(RobotNotFoundError) as exc:
        load_arm("pnda")
    assert "panda" in str(exc.value)
    with pytest.raises(RobotNotFoundError):
        load_arm("no_such_robot_anywhere")


@pytest.mark.parametrize("secret_source", ["hostname", "tmpfile"])
def test_doctype_entity_refused_without_leaking(tmp_path: Path, secret_source: str) -> None:
    if secret_source == "hostname":
        secret_file = Path("/etc/hostname")
        secret = secret_file.read_text(encoding="utf-8").strip()
    else:
        secret = "FTARM-SECRET-7f3a91c2"
        secret_file = tmp_path / "secret.txt"
        secret_file.write_text(secret + "\n", encoding="utf-8")
    assert secret
    text = (
        '<?xml version="1.0"?>\n'
        f'<!DOCTYPE robot [<!ENTITY x SYSTEM "file://{secret_file}">]>\n'
        '<robot name="r">'
        + _links("base&x;", "link1")
        + _revolute("j1", "base&x;", "link1", 0.0)
        + "</robot>\n"
    )
    path = _write(tmp_path, text, "evil.urdf")
    with pytest.raises(ModelError) as exc:
        load_arm(path)
    msg = str(exc.value)
    assert "DOCTYPE" in msg or "entit" in msg.lower()
    # the file's own path may appear; nothing of the secret's content may
    assert secret not in msg.replace(str(path), "").replace(str(path.resolve()), "")


def test_mimic_joint_requested_as_arm_joint(tmp_path: Path) -> None:
    path = _write(tmp_path, MIMIC)
    with pytest.raises(ModelError) as exc:
        load_arm(path, joints=["j1", "j2", "j3"])
    msg = str(exc.value)
    assert "'j2'" in msg
    assert "mimic" in msg


@pytest.fixture(scope="module")
def panda() -> Arm:
    return load_arm("panda")


@pytest.mark.parametrize("bad", [np.zeros(6), np.zeros(8), np.zeros((1, 7)), [], 0.0])
def test_check_q_wrong_length(panda: Arm, bad: object) -> None:
    with pytest.raises(InvalidInputError, match="7 values"):
        panda.check_q(bad)


def test_check_q_not_numbers(panda: Arm) -> None:
    with pytest.raises(InvalidInputError):
        panda.check_q(["a"] * 7)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_check_q_not_finite(panda: Arm, value: float) -> None:
    q = panda.pose("ready").copy()
    q[2] = value
    with pytest.raises(InvalidInputError, match="NaN or inf"):
        panda.check_q(q)
    with pytest.raises(InvalidInputError, match="NaN or inf"):
        panda.check_q(q, within_limits=False)


def test_check_q_outside_limits(panda: Arm) -> None:
    q = panda.pose("ready").copy()
    q[3] = panda.upper[3] + 0.05
    with pytest.raises(OutsideLimitsError) as exc:
        panda.check_q(q)
    msg = str(exc.value)
    assert panda.joint_names[3] in msg and "--" not in msg  # no command-line flag
    err = exc.value
    assert (err.joint, err.index, err.parameter) == (panda.joint_names[3], 3, "q")
    assert (err.value, err.lower, err.upper) == (q[3], panda.lower[3], panda.upper[3])
    np.testing.assert_array_equal(panda.check_q(q, within_limits=False), q)
    q[3] = panda.lower[3] - 0.05
    with pytest.raises(InvalidInputError, match=panda.joint_names[3]):
        panda.check_q(q)


def test_check_q_limit_tolerance(panda: Arm) -> None:
    q = panda.pose("ready").copy()
    q[0] = panda.upper[0] + 1e-12
    panda.check_q(q)
    q[0] = panda.upper[0] + 1e-6
    with pytest.raises(InvalidInputError):
        panda.check_q(q)


def test_check_trajectory(panda: Arm) -> None:
    Q = np.stack([panda.pose("ready"), panda.pose("middle")])
    np.testing.assert_array_equal(panda.check_trajectory(Q), Q)
    with pytest.raises(InvalidInputError):
        panda.check_trajectory(Q[:, :6])
    Q[1, 3] = panda.upper[3] + 0.1
    with pytest.raises(OutsideLimitsError, match="outside its limits"):
        panda.check_trajectory(Q)
    panda.check_trajectory(Q, within_limits=False)


def test_unknown_pose_name(panda: Arm) -> None:
    with pytest.raises(InvalidInputError) as exc:
        panda.pose("redy")
    msg = str(exc.value)
    assert "'redy'" in msg
    assert "'ready'" in msg


def test_pose_returns_a_copy(panda: Arm) -> None:
    q = panda.pose("ready")
    q[:] = 99.0
    assert panda.pose("ready")[0] != 99.0


@pytest.mark.parametrize("target", ["ur5", "urdf"])
def test_bad_task_and_length_at_load(tmp_path: Path, target: str) -> None:
    where = "ur5" if target == "ur5" else str(_write(tmp_path, PLANAR_3R))
    with pytest.raises(InvalidInputError) as exc:
        load_arm(where, task="bogus")
    assert "'bogus'" in str(exc.value)
    with pytest.raises(InvalidInputError, match="length"):
        load_arm(where, length=0)
    with pytest.raises(InvalidInputError, match="length"):
        load_arm(where, length=math.nan)
    with pytest.raises(InvalidInputError):
        load_arm(where, task="x,x")


def test_with_task_errors(panda: Arm) -> None:
    with pytest.raises(InvalidInputError):
        panda.with_task("poze")
    with pytest.raises(InvalidInputError):
        panda.with_task(length=-1.0)


# --------------------------------------------------------------------------------------------
# info
# --------------------------------------------------------------------------------------------


def test_info(tmp_path: Path) -> None:
    arm = load_arm("tiago_torso_arm", task="position", length=0.3)
    info = arm.info()
    assert info["robot"] == "tiago_torso_arm"
    assert info["tip"] == "arm_tool_link"
    assert info["task"] == "position"
    assert info["task_rows"] == ["x", "y", "z"]
    assert info["length"] == 0.3
    assert info["joint_names"] == list(get_spec("tiago_torso_arm").joints)
    other = load_arm(_write(tmp_path, PLANAR_3R, "three.urdf")).info()
    assert other["robot"] == "three"
    assert other["tip"] == "ee"
    assert other["task"] == "pose"
    assert other["length"] == 0.5
    assert other["joint_names"] == ["j1", "j2", "j3"]


def test_repr_names_the_arm(panda: Arm) -> None:
    text = repr(panda)
    assert "panda" in text and "n=7" in text
