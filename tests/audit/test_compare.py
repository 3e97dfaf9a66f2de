"""Tests of ftarm.audit.compare (an arm against the ideal Givens designs) and the ``compare``
command.

References are recomputed here: the arm's normalised Jacobian from its own SVD, one SVD per
locked column, the range shares from a pseudo-inverse projector.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_helpers import run

from ftarm.arm.arm import Arm, load_arm
from ftarm.audit.compare import Comparison, compare_with_ideal
from ftarm.exceptions import InvalidInputError
from ftarm.measures.locked import fault_tolerance, ideal_worst_case

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def locked(J: np.ndarray) -> np.ndarray:
    m = J.shape[0]
    return np.array(
        [np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[m - 1] for f in range(J.shape[1])]
    )


def range_share(J: np.ndarray) -> np.ndarray:
    return np.diag(np.linalg.pinv(J) @ J)


@pytest.fixture(scope="module")
def panda() -> Arm:
    return load_arm("panda")


@pytest.fixture(scope="module")
def panda_ready(panda: Arm) -> Comparison:
    return compare_with_ideal(panda, panda.pose("ready"))


def test_panda_design_is_ideal(panda_ready: Comparison) -> None:
    c = panda_ready
    d = c.design
    assert (d.m, d.n) == (6, 7)
    assert d.vt.shape == (7, 7)
    np.testing.assert_allclose(d.vt @ d.vt.T, np.eye(7), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(d.jacobian, d.vt[:6])
    ideal = ideal_worst_case(6, 7)
    assert ideal == pytest.approx(math.sqrt(1 / 7), abs=1e-15)
    assert float(fault_tolerance(d.jacobian).worst_case) == pytest.approx(ideal, abs=1e-10)
    # Every column of the ideal design carries m/n of the task.
    np.testing.assert_allclose(np.sum(d.jacobian**2, axis=0), 6 / 7, atol=1e-10)
    np.testing.assert_allclose(locked(d.jacobian), ideal, atol=1e-10)
    # The Givens design is ideal too, but farther away.
    g = c.givens
    np.testing.assert_allclose(np.sum(g.jacobian**2, axis=0), 6 / 7, atol=1e-10)
    np.testing.assert_allclose(np.sum(c.givens_jacobian**2, axis=0), 6 / 7, atol=1e-10)
    assert c.givens_distance == pytest.approx(
        float(np.linalg.norm(d.normalised - c.givens_jacobian)), abs=1e-14
    )
    assert c.distance < c.givens_distance


def test_panda_comparison_values(panda: Arm, panda_ready: Comparison) -> None:
    c = panda_ready
    q = panda.pose("ready")
    np.testing.assert_array_equal(c.q, q)
    J = panda.jacobian(q)
    s = np.linalg.svd(J, compute_uv=False)
    assert c.target_share == pytest.approx(6 / 7, abs=1e-15)
    R = range_share(J)
    np.testing.assert_allclose(c.measures.range_share, R, atol=1e-10)
    np.testing.assert_allclose(c.norm_ratio**2 * c.target_share, c.measures.range_share, atol=1e-12)
    np.testing.assert_allclose(c.norm_ratio, np.sqrt(R / (6 / 7)), atol=1e-9)
    assert c.column_angle.shape == (7,)
    assert np.all((c.column_angle >= 0) & (c.column_angle <= math.pi / 2 + 1e-12))
    np.testing.assert_allclose(c.locked_ratio, c.measures.locked_sigma_min / s[0], atol=1e-12)
    np.testing.assert_allclose(c.locked_ratio, locked(J) / s[0], atol=1e-10)
    assert float(c.measures.worst_case) == pytest.approx(float(np.min(locked(J))), abs=1e-10)
    # The numbers: nearest 0.746 (the Givens design is at 1.93).
    assert c.distance == pytest.approx(0.7462, abs=1e-4)
    assert c.givens_distance == pytest.approx(1.929, abs=1e-3)


def test_panda_angles_are_between_own_and_ideal_columns(
    panda: Arm, panda_ready: Comparison
) -> None:
    """The angle is that between the arm's normalised column and the design's column.

    The normalised Jacobian is the polar factor (J J^T)^(-1/2) J, in the task axes: it is
    rebuilt here from an eigendecomposition of J J^T, and its Gram matrix is J^+ J.
    """
    c = panda_ready
    J = panda.jacobian(panda.pose("ready"))
    w, V = np.linalg.eigh(J @ J.T)
    own = (V / np.sqrt(w)) @ V.T @ J
    np.testing.assert_allclose(own, c.design.normalised, atol=1e-10)
    np.testing.assert_allclose(own.T @ own, np.linalg.pinv(J) @ J, atol=1e-10)
    ideal = c.design.jacobian
    cos = np.sum(own * ideal, axis=0) / (
        np.linalg.norm(own, axis=0) * np.linalg.norm(ideal, axis=0)
    )
    np.testing.assert_allclose(np.cos(c.column_angle), cos, atol=1e-9)
    assert c.distance == pytest.approx(float(np.linalg.norm(own - ideal)), abs=1e-9)


def test_already_ideal_arm() -> None:
    arm = load_arm("planar_3r_isotropic")
    c = compare_with_ideal(arm, arm.pose("isotropic"))
    assert c.target_share == pytest.approx(2 / 3)
    np.testing.assert_allclose(c.norm_ratio, 1.0, atol=1e-9)
    # Already balanced (up to the 1e-14 rounding of the stored pose): the nearest design is
    # the arm's own normalised Jacobian, and the Givens sweeps barely rotate.
    assert c.distance < 1e-6
    np.testing.assert_allclose(c.design.jacobian, c.design.normalised, atol=1e-6)
    _, _, Vt = np.linalg.svd(arm.jacobian(arm.pose("isotropic")))
    np.testing.assert_allclose(c.givens.vt, Vt, atol=1e-6)
    np.testing.assert_array_less(c.column_angle, 1e-6)
    assert float(fault_tolerance(c.design.jacobian).worst_case) == pytest.approx(
        ideal_worst_case(2, 3), abs=1e-10
    )
    np.testing.assert_allclose(c.locked_ratio, ideal_worst_case(2, 3), atol=1e-9)
    np.testing.assert_allclose(float(c.measures.efficiency), 1.0, atol=1e-9)


def test_unbalanced_planar_pose_is_not_ideal() -> None:
    arm = load_arm("planar_3r_isotropic")
    c = compare_with_ideal(arm, arm.pose("ready"))
    assert float(np.max(np.abs(c.norm_ratio - 1.0))) > 1e-3
    assert c.givens.rotations > 0
    assert c.distance > 1e-3
    assert float(np.max(c.column_angle)) > 1e-3
    # R_i sums to m, so the ratios**2 average to 1 at any full-rank pose.
    assert float(np.mean(c.norm_ratio**2)) == pytest.approx(1.0, abs=1e-12)


def test_non_redundant_arm_is_refused() -> None:
    arm = load_arm("ur5", task="pose")
    assert (arm.m, arm.n) == (6, 6)
    with pytest.raises(InvalidInputError, match="not redundant"):
        compare_with_ideal(arm, arm.pose("ready"))


def test_pose_outside_limits(panda: Arm) -> None:
    q = panda.pose("ready").copy()
    q[3] = 0.5  # panda_joint4 upper limit is -0.0698
    with pytest.raises(InvalidInputError, match="limits"):
        compare_with_ideal(panda, q)
    c = compare_with_ideal(panda, q, within_limits=False)
    np.testing.assert_array_equal(c.q, q)


def test_to_dict_is_strict_json(panda_ready: Comparison) -> None:
    d = json.loads(json.dumps(panda_ready.to_dict(), allow_nan=False))
    assert d["robot"] == "panda"
    assert d["design"]["worst_case"] == pytest.approx(ideal_worst_case(6, 7), abs=1e-10)
    assert d["givens"]["worst_case"] == pytest.approx(ideal_worst_case(6, 7), abs=1e-10)
    assert len(d["column_angle"]) == 7
    assert d["distance"] == pytest.approx(panda_ready.distance)
    assert d["design"]["distance"] == d["distance"]
    assert d["design"]["start"] in {s["start"] for s in d["design"]["starts"]}
    assert d["givens"]["distance"] == pytest.approx(panda_ready.givens_distance)
    assert d["structurally_intolerant"] == [] and d["structural_explanation"] is None
    assert d["notes"] == []


def test_zero_column_has_a_null_angle_and_a_note() -> None:
    arm = load_arm("panda", task="position")
    c = compare_with_ideal(arm, arm.pose("ready"))
    d = json.loads(json.dumps(c.to_dict(), allow_nan=False))
    assert d["column_angle"][6] is None  # panda_joint7's axis passes through the TCP
    assert all(a is not None for a in d["column_angle"][:6])
    assert len(d["notes"]) == 1 and "panda_joint7" in d["notes"][0]
    assert d["distance"] == pytest.approx(0.8966, abs=1e-4)
    assert d["givens"]["distance"] == pytest.approx(1.553, abs=1e-3)


def test_structurally_intolerant_arm_is_reported() -> None:
    arm = load_arm("srs_7r")
    d = compare_with_ideal(arm, arm.pose("ready")).to_dict()
    assert d["structurally_intolerant"] == ["joint4"]
    assert "joint4" in d["structural_explanation"]


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def test_cli_compare_json(capsys) -> None:
    status, out, err = run(capsys, "compare", "panda", "--json")
    assert status == 0, err
    payload = json.loads(out)
    for key in (
        "locked_ratio",
        "target_share",
        "distance",
        "column_angle",
        "norm_ratio",
        "design",
        "givens",
        "structurally_intolerant",
        "structural_explanation",
    ):
        assert key in payload, key
    assert payload["target_share"] == pytest.approx(6 / 7)
    arm = load_arm("panda")
    ref = compare_with_ideal(arm, arm.pose("ready"))
    np.testing.assert_allclose(payload["norm_ratio"], ref.norm_ratio, atol=1e-12)
    np.testing.assert_allclose(payload["locked_ratio"], ref.locked_ratio, atol=1e-12)
    vt = np.array(payload["design"]["vt"])
    np.testing.assert_allclose(vt @ vt.T, np.eye(7), atol=1e-12)
    W = np.array(payload["design"]["jacobian"])
    np.testing.assert_array_equal(W, vt[:6])
    N = np.array(payload["normalised_jacobian"])
    assert payload["distance"] == pytest.approx(float(np.linalg.norm(N - W)), abs=1e-12)
    assert payload["distance"] == pytest.approx(ref.distance, abs=1e-12)
    gvt = np.array(payload["givens"]["vt"])
    np.testing.assert_allclose(gvt @ gvt.T, np.eye(7), atol=1e-12)
    assert payload["givens"]["distance"] > payload["distance"]


def test_cli_compare_png(capsys, tmp_path) -> None:
    folder = tmp_path / "figs"
    status, out, err = run(capsys, "compare", "panda", "--out", str(folder))
    assert status == 0, err
    png = folder / "panda_compare.png"
    assert png.is_file()
    data = png.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 1000
    assert "panda_compare.png" in out


def test_cli_compare_best_pose(capsys) -> None:
    status, out, err = run(
        capsys, "compare", "planar_3r", "--pose", "best", "--effort", "0.1", "--json"
    )
    assert status == 0, err
    payload = json.loads(out)
    arm = load_arm("planar_3r")
    q = np.array(payload["q"])
    arm.check_q(q)
    assert payload["target_share"] == pytest.approx(2 / 3)
    # The searched pose is better than the named ready pose.
    ready = float(fault_tolerance(arm.jacobian(arm.pose("ready"))).worst_case)
    assert float(np.min(locked(arm.jacobian(q)))) >= ready - 1e-12


def test_cli_compare_non_redundant(capsys) -> None:
    status, out, err = run(capsys, "compare", "ur5", "--task", "pose", "--json")
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ftarm: error:")
    assert out == ""
