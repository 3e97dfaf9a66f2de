"""Tests of ftarm.search.optimize (the best-pose search) and the ``optimize`` command.

Every value the search reports is recomputed here from the pose it returns: one SVD of J per
locked column (or pair), the largest singular value by its own SVD, relative manipulability by
determinants, tip positions by Pinocchio forward kinematics on a fresh ``Data``. Efforts are
small (0.05-0.3 s nominal) so the whole file runs in seconds.
"""

from __future__ import annotations

import json
import math
from itertools import combinations

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import assert_one_line_error, run

from ftarm.arm.arm import Arm, load_arm
from ftarm.defaults import OBJECTIVES
from ftarm.exceptions import InvalidInputError
from ftarm.measures.locked import ideal_worst_case
from ftarm.search.optimize import NO_SEARCH, Convergence, PoseResult, optimize_pose, work_plan

#: The objectives of the locked dexterity (velocity-capacity and slowed, in m/s from the arm's
#: velocity limits, and free-swinging, from its inertias, are tested in test_objectives.py).
PHYSICAL = ("velocity-capacity", "slowed", "free-swinging")
DEXTERITY = tuple(name for name in OBJECTIVES if name not in PHYSICAL)

# --------------------------------------------------------------------------------------------
# Independent references
# --------------------------------------------------------------------------------------------


def locked(J: np.ndarray, k: int = 1) -> np.ndarray:
    """m-th singular value of J without each k-subset of columns (0 when too few are left)."""
    m, n = J.shape
    out = []
    for sub in combinations(range(n), k):
        fJ = np.delete(J, list(sub), axis=1)
        out.append(np.linalg.svd(fJ, compute_uv=False)[m - 1] if fJ.shape[1] >= m else 0.0)
    return np.array(out)


def sigma_1(J: np.ndarray) -> float:
    return float(np.linalg.svd(J, compute_uv=False)[0])


def rel_manip(J: np.ndarray) -> np.ndarray:
    """sqrt(det(fJ fJ^T) / det(J J^T)), as a product of singular-value ratios.

    The relative-manipulability search can end at nearly singular poses, where the ratio of
    determinants loses digits; products of singular values keep them.
    """
    s = np.linalg.svd(J, compute_uv=False)
    out = []
    for f in range(J.shape[1]):
        sf = np.linalg.svd(np.delete(J, f, 1), compute_uv=False)
        out.append(float(np.prod(sf / s)))
    return np.array(out)


def objective_value(J: np.ndarray, objective: str, k: int = 1) -> float:
    if objective == "worst-case":
        return float(np.min(locked(J, k)))
    if objective == "index":
        return float(np.min(locked(J, k))) / sigma_1(J)
    assert objective == "relative-manipulability"
    return float(np.min(rel_manip(J)))


def fresh_tip(arm: Arm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip rotation and position from Pinocchio on a fresh Data."""
    model = arm.kin.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
    fid = model.getFrameId(arm.tip)
    return np.array(data.oMf[fid].rotation), np.array(data.oMf[fid].translation)


def assert_within_limits(arm: Arm, q: np.ndarray) -> None:
    assert q.shape == (arm.n,)
    assert np.all(np.isfinite(q))
    bounded = ~arm.kin.continuous
    assert np.all(q[bounded] >= arm.lower[bounded] - 1e-12), q
    assert np.all(q[bounded] <= arm.upper[bounded] + 1e-12), q
    arm.check_q(q)


@pytest.fixture(scope="module")
def panda() -> Arm:
    return load_arm("panda")


@pytest.fixture(scope="module")
def panda_result(panda: Arm) -> PoseResult:
    return optimize_pose(panda, effort=0.1, seed=0)


# --------------------------------------------------------------------------------------------
# Unconstrained search
# --------------------------------------------------------------------------------------------


def test_planar_3r_isotropic_index_reaches_the_ideal() -> None:
    """The arm has an isotropic pose (eq. 16): the index search must find efficiency 1."""
    arm = load_arm("planar_3r_isotropic")
    result = optimize_pose(arm, objective="index", effort=0.1)
    assert_within_limits(arm, result.q)
    J = arm.jacobian(result.q)
    index = float(np.min(locked(J))) / sigma_1(J)
    ideal = ideal_worst_case(2, 3)
    assert ideal == pytest.approx(math.sqrt(1 / 3), abs=1e-15)
    assert index / ideal >= 1 - 1e-6
    assert result.value == pytest.approx(index, abs=1e-9)
    assert float(result.measures.efficiency) >= 1 - 1e-6
    # At the ideal, J J^T is a multiple of the identity and every column has R_i = m/n.
    s = np.linalg.svd(J, compute_uv=False)
    assert s[1] / s[0] >= 1 - 1e-5


def test_panda_result_is_a_checked_pose(panda: Arm, panda_result: PoseResult) -> None:
    r = panda_result
    assert isinstance(r.convergence, Convergence)
    assert r.objective == "worst-case"
    assert_within_limits(panda, r.q)
    J = panda.jacobian(r.q)
    mine = locked(J)
    assert r.value == pytest.approx(float(np.min(mine)), abs=1e-9)
    np.testing.assert_allclose(r.measures.locked_sigma_min, mine, rtol=0, atol=1e-9)
    assert float(r.measures.worst_case) == pytest.approx(r.value, abs=1e-9)
    assert r.confirmed_value == pytest.approx(r.value, abs=1e-9)
    assert r.convergence.constraint_residual <= 1e-8
    assert r.value > 0
    assert r.value >= objective_value(panda.jacobian(panda.pose("ready")), "worst-case")
    assert r.start_values[0] == pytest.approx(r.value, abs=1e-12)
    assert list(r.start_values) == sorted(r.start_values, reverse=True)
    assert r.convergence.local_runs == len(r.start_values) >= 4
    assert r.target is None and r.tip_error is None
    # The active set holds the critical joint and only subsets at the minimum.
    assert (int(r.measures.critical_subset[0]),) in r.convergence.active
    for sub in r.convergence.active:
        assert mine[sub[0]] <= r.value + 1e-6 * max(1.0, r.value)


def test_panda_value_beats_every_global_sample(panda: Arm, panda_result: PoseResult) -> None:
    """The local stage starts from the best Sobol samples and never returns worse."""
    r = panda_result
    Q = panda.sample(r.convergence.samples, seed=r.seed)
    best = max(objective_value(J, "worst-case") for J in panda.jacobians(Q))
    assert r.value >= best - 1e-12


def test_panda_result_is_locally_maximal(panda: Arm, panda_result: PoseResult) -> None:
    """At a converged max-min no small step inside the limits gains to first order."""
    r = panda_result
    assert r.convergence.status == 0, r.convergence.message
    assert r.convergence.optimality_residual < 1e-6
    rng = np.random.default_rng(8)
    h = 1e-5
    for _ in range(30):
        d = rng.standard_normal(panda.n)
        q = np.clip(r.q + h * d / np.linalg.norm(d), panda.lower, panda.upper)
        assert objective_value(panda.jacobian(q), "worst-case") <= r.value + 1e-8


def test_search_is_deterministic(panda: Arm, panda_result: PoseResult) -> None:
    again = optimize_pose(panda, effort=0.1, seed=0)
    np.testing.assert_array_equal(again.q, panda_result.q)
    assert again.value == panda_result.value
    other = optimize_pose(panda, effort=0.1, seed=1)
    assert_within_limits(panda, other.q)
    assert other.value == pytest.approx(objective_value(panda.jacobian(other.q), "worst-case"))


@pytest.mark.parametrize("objective", DEXTERITY)
def test_each_objective_on_spatial_4r(objective: str) -> None:
    arm = load_arm("spatial_4r")
    assert (arm.m, arm.n) == (3, 4)
    r = optimize_pose(arm, objective=objective, effort=0.05, seed=3)
    assert r.objective == objective
    assert_within_limits(arm, r.q)
    J = arm.jacobian(r.q)
    mine = objective_value(J, objective)
    assert r.value == pytest.approx(mine, rel=1e-8, abs=1e-10)
    assert r.confirmed_value == pytest.approx(mine, rel=1e-8, abs=1e-10)
    assert r.value > 0
    # Index and relative manipulability are bounded by the ideal sqrt((n-m)/n) = 1/2.
    if objective != "worst-case":
        assert r.value <= ideal_worst_case(3, 4) + 1e-9
    # The reported measures are those of the pose itself.
    np.testing.assert_allclose(r.measures.locked_sigma_min, locked(J), atol=1e-9)
    Q = arm.sample(r.convergence.samples, seed=3)
    best = max(objective_value(Jq, objective) for Jq in arm.jacobians(Q))
    assert r.value >= best - 1e-9


def test_index_objective_definition_on_spatial_4r() -> None:
    """index = worst_case / sigma_1 at the returned pose, and efficiency = index / ideal."""
    arm = load_arm("spatial_4r")
    r = optimize_pose(arm, objective="index", effort=0.05, seed=5)
    J = arm.jacobian(r.q)
    worst = float(np.min(locked(J)))
    assert r.value == pytest.approx(worst / sigma_1(J), rel=1e-9)
    assert float(r.measures.worst_case) == pytest.approx(worst, rel=1e-9)
    assert float(r.measures.efficiency) == pytest.approx(r.value / 0.5, rel=1e-9)


def test_two_failures_on_planar_4r() -> None:
    arm = load_arm("planar_4r")
    r = optimize_pose(arm, failures=2, effort=0.1)
    assert_within_limits(arm, r.q)
    J = arm.jacobian(r.q)
    pairs = locked(J, 2)
    assert pairs.shape == (6,)
    assert r.value == pytest.approx(float(np.min(pairs)), abs=1e-9)
    assert r.confirmed_value == pytest.approx(r.value, abs=1e-9)
    assert r.measures.failures == 2
    assert r.value > 0
    assert r.value <= ideal_worst_case(2, 4, 2) * sigma_1(J) + 1e-9
    d = r.to_dict()
    assert d["subsets"] == [list(s) for s in combinations(range(4), 2)]


# --------------------------------------------------------------------------------------------
# With a tip target
# --------------------------------------------------------------------------------------------


def test_target_position(panda: Arm) -> None:
    ready = panda.pose("ready")
    _, p_ready = fresh_tip(panda, ready)
    _R_ready, p = panda.tip_pose(ready)
    np.testing.assert_allclose(p, p_ready, atol=1e-14)
    r = optimize_pose(panda, target=p, effort=0.1)
    assert_within_limits(panda, r.q)
    assert r.target == pytest.approx(tuple(p))
    assert r.tip_error is not None and len(r.tip_error) == 1
    assert r.tip_error[0] <= 1e-6
    _, p_q = fresh_tip(panda, r.q)
    assert float(np.linalg.norm(p_q - p)) <= 1e-6
    assert r.convergence.constraint_residual <= 1e-6
    assert r.value == pytest.approx(objective_value(panda.jacobian(r.q), "worst-case"), abs=1e-9)
    assert r.value >= objective_value(panda.jacobian(ready), "worst-case") - 1e-9


def test_target_position_and_orientation(panda: Arm) -> None:
    ready = panda.pose("ready")
    R_ready, p = fresh_tip(panda, ready)
    rpy = pin.rpy.matrixToRpy(R_ready)
    target = np.concatenate((p, rpy))
    r = optimize_pose(panda, target=target, effort=0.1)
    assert_within_limits(panda, r.q)
    assert r.tip_error is not None and len(r.tip_error) == 2
    assert r.tip_error[0] <= 1e-6 and r.tip_error[1] <= 1e-6
    R_q, p_q = fresh_tip(panda, r.q)
    assert float(np.linalg.norm(p_q - p)) <= 1e-6
    assert float(np.linalg.norm(pin.log3(R_ready.T @ R_q))) <= 1e-6
    assert r.value >= objective_value(panda.jacobian(ready), "worst-case") - 1e-9
    assert r.value == pytest.approx(objective_value(panda.jacobian(r.q), "worst-case"), abs=1e-9)


def test_target_out_of_reach(panda: Arm) -> None:
    with pytest.raises(InvalidInputError, match="reach"):
        optimize_pose(panda, target=(10.0, 0.0, 0.0), effort=0.05)


@pytest.mark.parametrize("target", [(0.3, 0.2), (0.1, 0.2, 0.3, 0.4), (0.3, float("nan"), 0.5)])
def test_target_bad_shape_or_value(panda: Arm, target: tuple[float, ...]) -> None:
    with pytest.raises(InvalidInputError):
        optimize_pose(panda, target=target, effort=0.05)


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


def test_unknown_objective(panda: Arm) -> None:
    with pytest.raises(InvalidInputError, match="objective"):
        optimize_pose(panda, objective="best-ever", effort=0.05)


@pytest.mark.parametrize("effort", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_effort(panda: Arm, effort: float) -> None:
    with pytest.raises(InvalidInputError, match="effort"):
        optimize_pose(panda, effort=effort)


def test_relative_manipulability_is_for_single_failures() -> None:
    arm = load_arm("planar_4r")
    with pytest.raises(InvalidInputError):
        optimize_pose(arm, objective="relative-manipulability", failures=2, effort=0.05)


# --------------------------------------------------------------------------------------------
# Structural zeros: no search
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("objective", DEXTERITY)
def test_structurally_intolerant_arm_gets_no_search(objective: str) -> None:
    """The S-R-S elbow leaves the pose task singular everywhere: value exactly 0, at once."""
    arm = load_arm("srs_7r", task="pose")
    r = optimize_pose(arm, objective=objective, effort=3.0)
    assert r.value == 0.0
    assert r.convergence.status == NO_SEARCH
    assert r.convergence.local_runs == 0 and r.convergence.iterations == 0
    assert r.convergence.message.startswith("no search: structurally intolerant: locking joint4")
    assert r.structure is not None and r.structure.structurally_intolerant == ("joint4",)
    np.testing.assert_array_equal(r.q, arm.pose("ready"))
    J = arm.jacobian(r.q)
    assert locked(J)[3] <= 1e-12 * sigma_1(J)  # the elbow's failure is fatal here too
    assert r.confirmed_value == 0.0
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert d["structurally_intolerant"] == ["joint4"]
    assert "joint4" in d["structural_explanation"]
    assert d["convergence"]["status"] == -1


def test_structurally_intolerant_arm_with_a_target() -> None:
    arm = load_arm("srs_7r", task="pose")
    R, p = arm.tip_pose(arm.pose("ready"))
    target = [*p, *pin.rpy.matrixToRpy(R)]
    r = optimize_pose(arm, target=target, effort=0.1)
    assert r.value == 0.0 and r.convergence.status == NO_SEARCH
    assert r.tip_error is not None and max(r.tip_error) < 1e-6
    assert r.convergence.constraint_residual < 1e-6


def test_srs_arm_in_the_position_task_is_searched() -> None:
    arm = load_arm("srs_7r", task="position")
    r = optimize_pose(arm, effort=0.1)
    assert r.convergence.status != NO_SEARCH
    assert r.structure is not None and r.structure.structurally_intolerant == ()
    assert r.value > 0.2
    assert float(np.min(locked(arm.jacobian(r.q)))) == pytest.approx(r.value, abs=1e-9)
    assert r.to_dict()["structural_explanation"] is None


@pytest.mark.parametrize("name,task,failures", [("ur5", "pose", 1), ("spatial_4r", "position", 2)])
def test_not_redundant_gets_no_search(name: str, task: str, failures: int) -> None:
    r = optimize_pose(load_arm(name, task=task), failures=failures, effort=1.0)
    assert r.value == 0.0 and r.convergence.status == NO_SEARCH
    assert "not redundant" in r.convergence.message
    assert r.structure is not None and r.structure.structurally_intolerant == ()


def test_work_plan_shrinks_local_runs_beyond_seven_joints() -> None:
    assert work_plan(3.0, 7) == (98304, 96)
    assert work_plan(3.0, 3) == (98304, 96)
    assert work_plan(3.0, 14) == (98304, 48)
    assert work_plan(3.0, 40) == (98304, 17)
    assert work_plan(0.01, 40) == (327, 4)
    assert work_plan(0.001, 7) == (256, 4)


# --------------------------------------------------------------------------------------------
# JSON form
# --------------------------------------------------------------------------------------------


def test_to_dict_is_strict_json(panda: Arm, panda_result: PoseResult) -> None:
    d = panda_result.to_dict()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    for key in (
        "robot",
        "tip",
        "task",
        "length",
        "joint_names",
        "q",
        "objective",
        "value",
        "seconds",
        "convergence",
        "confirmed_value",
        "worst_case",
        "efficiency",
    ):
        assert key in back, key
    for key in ("status", "iterations", "constraint_residual", "optimality_residual"):
        assert key in back["convergence"], key
    assert back["structurally_intolerant"] == [] and back["structural_explanation"] is None
    assert back["robot"] == "panda"
    assert back["tip"] == panda.tip
    assert back["joint_names"] == list(panda.joint_names)
    assert back["length"] == panda.length
    assert back["q"] == panda_result.q.tolist()
    assert back["objective"] == "worst-case"
    assert back["worst_case"] == pytest.approx(panda_result.value, abs=1e-9)
    assert back["confirmed_value"] == panda_result.confirmed_value
    assert back["seconds"] >= 0


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def test_cli_optimize_json(capsys) -> None:
    status, out, err = run(capsys, "optimize", "planar_3r", "--effort", "0.1", "--json")
    assert status == 0, err
    payload = json.loads(out)  # exactly one JSON object on stdout
    assert isinstance(payload, dict)
    assert payload["robot"] == "planar_3r"
    arm = load_arm("planar_3r")
    q = np.array(payload["q"])
    assert_within_limits(arm, q)
    assert payload["value"] == pytest.approx(
        objective_value(arm.jacobian(q), "worst-case"), abs=1e-9
    )


def test_cli_optimize_out(capsys, tmp_path) -> None:
    folder = tmp_path / "results"
    status, out, err = run(capsys, "optimize", "panda", "--effort", "0.1", "--out", str(folder))
    assert status == 0, err
    path = folder / "panda_best_pose.json"
    assert path.is_file()
    payload = json.loads(path.read_text(encoding="utf-8"))
    arm = load_arm("panda")
    q = np.array(payload["q"])
    assert_within_limits(arm, q)
    assert payload["value"] == pytest.approx(
        objective_value(arm.jacobian(q), "worst-case"), abs=1e-9
    )
    assert "panda_best_pose.json" in out


def test_cli_optimize_structurally_intolerant(capsys) -> None:
    status, out, err = run(capsys, "optimize", "srs_7r", "--json")
    assert status == 0, err
    payload = json.loads(out)
    assert payload["value"] == 0.0
    assert payload["structurally_intolerant"] == ["joint4"]
    assert payload["convergence"]["status"] == -1
    status, out, err = run(capsys, "optimize", "srs_7r")
    assert status == 0, err
    assert "no search was run" in out and "locking joint4" in out
    assert "no collision geometry" in out  # the cell's lines, as after a search


def test_cli_optimize_unknown_objective(capsys) -> None:
    status, _, err = run(capsys, "optimize", "panda", "--objective", "bogus")
    assert status == 2
    assert_one_line_error(err)


def test_cli_optimize_zero_effort(capsys) -> None:
    status, out, err = run(capsys, "optimize", "panda", "--effort", "0")
    assert status == 2
    assert_one_line_error(err)
    assert "--effort" in err
    assert out == ""


def test_cli_optimize_text_and_target(capsys) -> None:
    arm = load_arm("planar_3r")
    _, p = fresh_tip(arm, arm.pose("ready"))
    target = ",".join(f"{v:.12f}" for v in p)
    status, out, err = run(
        capsys, "optimize", "planar_3r", "--effort", "0.05", "--target", target, "--json"
    )
    assert status == 0, err
    payload = json.loads(out)
    assert payload["tip_error"][0] <= 1e-6
    _, p_q = fresh_tip(arm, np.array(payload["q"]))
    assert float(np.linalg.norm(p_q - p)) <= 1e-6
