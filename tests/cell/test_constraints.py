"""Constraints of the pose search: the cap, the clearance constraint, limit margins, results."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftarm
from ftarm.cell.collision import arm_collision_model
from ftarm.cell.constraints import (
    BAND,
    UNCONSTRAINED,
    ClearanceConstraint,
    Constraints,
    LimitMarginError,
    limit_margins,
    resolve,
    soft_cap,
)
from ftarm.cell.obstacles import cell_from_mapping
from ftarm.exceptions import InvalidInputError, NoFeasiblePoseError
from ftarm.search.optimize import optimize_pose


def test_soft_cap_is_the_identity_near_zero_and_c1() -> None:
    b = 0.02
    x = np.linspace(-0.05, 0.1, 3001)
    value, slope = soft_cap(x, b)
    assert np.array_equal(value[x <= b], x[x <= b])
    assert np.all(value[x >= 2 * b] == 1.5 * b) and np.all(slope[x >= 2 * b] == 0)
    h = 1e-7
    numeric = (soft_cap(x + h, b)[0] - soft_cap(x - h, b)[0]) / (2 * h)
    assert np.allclose(numeric, slope, atol=1e-5)
    assert np.all(np.abs(np.diff(slope)) < 0.01)  # continuous derivative: no jumps
    assert np.all(np.diff(value) >= 0)


@pytest.fixture(scope="module")
def panda():
    arm = ftarm.load_arm("panda")
    return arm, arm_collision_model(arm)


def test_clearance_constraint_gradient(panda) -> None:
    arm, cm = panda
    constraint = ClearanceConstraint(cm, 0.01)
    for q in arm.sample(4, seed=2):
        c, grad = constraint.evaluate(q)
        assert c.shape == (cm.n_pairs,) and grad.shape == (cm.n_pairs, arm.n)
        assert np.all(c <= 1.5 * BAND)
        eps = 1e-4
        numeric = np.array(
            [
                (constraint.evaluate(q + e)[0] - constraint.evaluate(q - e)[0]) / (2 * eps)
                for e in eps * np.eye(arm.n)
            ]
        ).T
        # away from the cap's knees the two agree; at them only to O(eps / BAND)
        assert np.allclose(grad, numeric, atol=1e-2 * eps / BAND + 2e-5)
    assert constraint.passes(arm.pose("ready"))


def test_default_limit_margins() -> None:
    panda = ftarm.load_arm("panda")
    span = panda.kin.upper - panda.kin.lower
    assert np.allclose(limit_margins(panda, None), np.minimum(0.05 * span, 0.1))
    kinova = ftarm.load_arm("kinova")
    margins = limit_margins(kinova, 0.05)
    assert np.all(margins[kinova.kin.continuous] == 0) and np.all(
        margins[~kinova.kin.continuous] == 0.05
    )
    with pytest.raises(LimitMarginError) as info:
        limit_margins(panda, 1.8)
    assert info.value.joint == "panda_joint2" and info.value.half_range == pytest.approx(1.7628)


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf")])
def test_bad_clearance_is_refused(bad: float) -> None:
    with pytest.raises(InvalidInputError, match="clearance"):
        Constraints(clearance=bad)


def test_unconstrained_resolves_to_the_old_search() -> None:
    arm = ftarm.load_arm("panda")
    active = resolve(arm, UNCONSTRAINED)
    assert active.clearance is None and np.all(active.margins == 0)
    assert np.array_equal(active.lower, arm.kin.lower)
    assert resolve(arm, Constraints(collisions=False)).margins.max() == 0.0


@pytest.mark.parametrize("task", ["pose", "position"])
def test_constrained_optimum_never_beats_the_unconstrained_one(task: str) -> None:
    arm = ftarm.load_arm("panda", task=task)
    free = optimize_pose(arm, effort=0.1, constraints=UNCONSTRAINED)
    options = Constraints(clearance=0.02, limit_margin=0.1)
    held = optimize_pose(arm, effort=0.1, constraints=options)
    assert held.value <= free.value + 1e-12
    cell = held.cell
    assert cell["min_distance"] >= 0.02 and cell["clearance_check"]["clear"]
    assert cell["limit_margin"] >= 0.1 - 1e-12
    assert cell["tip_position"][2] > 0  # above the table
    assert cell["closest_pair"] is not None and len(cell["closest_pair"]) == 2
    assert held.confirmed_value == pytest.approx(held.value, abs=1e-9)
    assert held.convergence.constraint_residual <= 1e-8


def test_constrained_search_with_a_target() -> None:
    arm = ftarm.load_arm("panda", task="position")
    target = [0.45, 0.1, 0.35]
    held = optimize_pose(arm, effort=0.1, target=target)
    assert held.tip_error is not None and held.tip_error[0] < 1e-6
    assert held.cell["min_distance"] >= 0.01 and held.cell["clearance_check"]["clear"]
    assert np.allclose(held.cell["tip_position"], target, atol=1e-6)


def test_a_cell_with_no_clear_pose_is_an_error() -> None:
    arm = ftarm.load_arm("panda")
    ball = {"type": "sphere", "radius": 3.0, "name": "ball"}
    cell = cell_from_mapping({"obstacle": [ball]}, source="test", base_dir=Path("."))
    with pytest.raises(NoFeasiblePoseError, match="no sampled pose of panda") as info:
        optimize_pose(arm, effort=0.02, constraints=Constraints(cell=cell))
    assert info.value.clearance == 0.01 and info.value.tried > 0
