"""Tests of ftarm.search.objectives: each objective's values, gradients and confirmation agree, and
a
new objective plugs into the search without touching it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftarm import fault_tolerance, load_arm, optimize_pose
from ftarm.defaults import OBJECTIVES
from ftarm.exceptions import InvalidInputError
from ftarm.search.objectives import OBJECTIVE_TYPES, Objective, WorstCase, get_objective


@pytest.mark.parametrize("name", OBJECTIVES)
def test_values_gradients_and_confirmation_agree(name: str) -> None:
    arm = load_arm("panda")
    objective = get_objective(name, arm=arm)
    assert objective.name == name and isinstance(objective, OBJECTIVE_TYPES[name])
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.lower, arm.upper)
    J, dJ = arm.jacobian_derivatives(q)
    ft = fault_tolerance(J)
    vals, grad = objective.values_and_gradients_at(q, J, dJ, ft)
    np.testing.assert_allclose(vals, objective.values_at(q, J, ft), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(objective.confirm_at(q, J, ft), vals, rtol=1e-9, atol=1e-12)
    # batched values: the same as one pose at a time
    Q = np.stack([q, q])
    JJ = arm.jacobians(Q)
    batch = fault_tolerance(JJ)
    np.testing.assert_allclose(objective.values_at(Q, JJ, batch)[1], vals, rtol=1e-12, atol=1e-15)
    # central differences of the values along each joint (the pose moved, not J)
    h = 1e-6
    for j in range(arm.n):
        e = np.zeros(arm.n)
        e[j] = h
        Jp, Jm = arm.jacobian(q + e), arm.jacobian(q - e)
        plus = objective.values_at(q + e, Jp, fault_tolerance(Jp))
        minus = objective.values_at(q - e, Jm, fault_tolerance(Jm))
        np.testing.assert_allclose(grad[:, j], (plus - minus) / (2 * h), atol=1e-6)


def test_get_objective_names_and_errors() -> None:
    assert get_objective("Worst_Case").name == "worst-case"
    mine = WorstCase()
    assert get_objective(mine) is mine
    with pytest.raises(InvalidInputError, match="choose one of worst-case, index"):
        get_objective("dexterity")
    with pytest.raises(InvalidInputError, match="for single failures"):
        get_objective("relative-manipulability", failures=2)
    with pytest.raises(InvalidInputError, match="needs the arm's velocity limits"):
        get_objective("velocity-capacity")


def test_velocity_capacity_is_the_speed_left_in_m_per_s() -> None:
    from ftarm.failure.modes import audit_failure_mode

    for task in ("pose", "position", "orientation"):
        arm = load_arm("panda", task=task)
        objective = get_objective("velocity-capacity", arm=arm)
        q = arm.sample(1, seed=4)[0]
        J = arm.jacobian(q)
        audit = audit_failure_mode(arm, q, "locked")
        expected = [
            j.capacity.angular if task == "orientation" else j.capacity.linear for j in audit.joints
        ]
        assert objective.unit == ("rad/s" if task == "orientation" else "m/s")
        np.testing.assert_allclose(objective.values_of(J, fault_tolerance(J)), expected, rtol=1e-10)
    result = optimize_pose(
        load_arm("panda", task="position"),
        objective="velocity-capacity",
        effort=0.05,
    )
    assert result.unit == "m/s" and result.to_dict()["unit"] == "m/s"
    assert result.confirmed_value == pytest.approx(result.value, rel=1e-9)


class Doubled(Objective):
    """A new objective: twice the worst case (same optimum, twice the value)."""

    name = "doubled"

    def values(self, ft):  # type: ignore[no-untyped-def]
        return 2 * ft.locked_sigma_min

    def values_and_gradients(self, J, dJ, ft):  # type: ignore[no-untyped-def]
        vals, grad = WorstCase().values_and_gradients(J, dJ, ft)
        return 2 * vals, 2 * grad

    def confirm(self, J, ft):  # type: ignore[no-untyped-def]
        return 2 * WorstCase().confirm(J, ft)


def test_a_new_objective_plugs_into_the_search() -> None:
    arm = load_arm("planar_4r")
    plain = optimize_pose(arm, objective="worst-case", effort=0.1, seed=1)
    doubled = optimize_pose(arm, objective=Doubled(), effort=0.1, seed=1)
    assert doubled.objective == "doubled"
    assert doubled.value == pytest.approx(2 * plain.value, rel=1e-6)
    assert doubled.confirmed_value == pytest.approx(doubled.value, rel=1e-6)


def test_objective_names_come_from_one_table() -> None:
    """The search's objectives, the map's and the command line's choices are one table."""
    import click

    from ftarm.cli import cli
    from ftarm.defaults import MAP_OBJECTIVES, OBJECTIVE_ON_MAPS, OBJECTIVES
    from ftarm.search.objectives import OBJECTIVE_TYPES
    from ftarm.workmap.setup import OBJECTIVES as WORKMAP_OBJECTIVES

    assert tuple(OBJECTIVE_TYPES) == OBJECTIVES == tuple(OBJECTIVE_ON_MAPS)
    assert WORKMAP_OBJECTIVES == MAP_OBJECTIVES
    assert set(MAP_OBJECTIVES) <= set(OBJECTIVES)
    for command, expected in (("map", MAP_OBJECTIVES), ("optimize", OBJECTIVES)):
        option = next(p for p in cli.commands[command].params if p.name == "objective")
        assert isinstance(option.type, click.Choice)
        assert tuple(option.type.choices) == expected


def test_velocity_capacity_searches_past_a_structural_zero_of_the_pose() -> None:
    # The S-R-S elbow leaves the 6-D pose singular everywhere, but the tip's linear speed
    # left is not zero: the search runs.
    arm = load_arm("srs_7r", task="pose")
    result = optimize_pose(arm, objective="velocity-capacity", effort=0.05)
    assert result.convergence.local_runs > 0
    assert result.value > 0 and result.unit == "m/s"
    assert result.confirmed_value == pytest.approx(result.value, rel=1e-9)


def test_slowed_to_zero_is_the_locked_velocity_capacity() -> None:
    arm = load_arm("panda", task="position")
    Q = arm.sample(64, seed=5)
    J = arm.jacobians(Q)
    ft = fault_tolerance(J)
    locked = get_objective("velocity-capacity", arm=arm).values_at(Q, J, ft)
    slowed = get_objective("slowed:0", arm=arm)
    assert slowed.name == "slowed:0" and slowed.unit == "m/s"
    np.testing.assert_array_equal(slowed.values_at(Q, J, ft), locked)
    # and at full speed, every joint's value is the healthy arm's speed
    from ftarm.measures.capacity import zonotope_inradius

    full = get_objective("slowed:1", arm=arm).values_at(Q[:3], J[:3], ft)
    v = get_objective("velocity-capacity", arm=arm)
    for k in range(3):
        healthy = zonotope_inradius(v.physical(J[k]), v.limits)
        np.testing.assert_allclose(full[k], healthy, rtol=1e-10)


def test_slowed_and_free_swinging_are_the_audits_values() -> None:
    from ftarm.failure.modes import audit_failure_mode

    arm = load_arm("panda")
    Q = arm.sample(4, seed=6)
    J = arm.jacobians(Q)
    ft = fault_tolerance(J)
    free = get_objective("free-swinging", arm=arm).values_at(Q, J, ft)
    slowed = get_objective("slowed:0.25", arm=arm).values_at(Q, J, ft)
    assert get_objective("slowed", arm=arm).name == "slowed"
    assert get_objective("slowed", arm=arm).alpha == 0.5
    for k, q in enumerate(Q):
        audit = audit_failure_mode(arm, q, "free")
        np.testing.assert_allclose(free[k], [j.sigma_min for j in audit.joints], atol=1e-14)
        audit = audit_failure_mode(arm, q, "slow:0.25")
        expected = [j.capacity.linear for j in audit.joints]
        np.testing.assert_allclose(slowed[k], expected, rtol=1e-10)


def test_objective_values_and_their_errors() -> None:
    arm = load_arm("panda")
    with pytest.raises(InvalidInputError, match=r"speed share must be in \[0, 1\]"):
        get_objective("slowed:1.5", arm=arm)
    with pytest.raises(InvalidInputError, match="must be a number"):
        get_objective("slowed:fast", arm=arm)
    with pytest.raises(InvalidInputError, match="takes no value"):
        get_objective("index:1", arm=arm)
    with pytest.raises(InvalidInputError, match="needs the arm's inertias"):
        get_objective("free-swinging")
    with pytest.raises(InvalidInputError, match="for single failures"):
        get_objective("free-swinging", failures=2, arm=arm)


def test_free_swinging_needs_inertias(tmp_path: Path) -> None:
    from ftarm.exceptions import ModelError

    limit = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>{limit}</joint>'
        for i in range(3)
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(4))
    path = tmp_path / "massless.urdf"
    path.write_text(f'<robot name="massless">{links}{joints}</robot>')
    arm = load_arm(str(path), task="x,y")
    with pytest.raises(ModelError, match="moves no inertia"):
        get_objective("free-swinging", arm=arm)


def test_free_swinging_search_on_the_position_task() -> None:
    arm = load_arm("panda", task="position")
    result = optimize_pose(arm, objective="free-swinging", effort=0.05, seed=2)
    assert result.objective == "free-swinging" and result.unit == "unitless"
    assert result.value > 0
    assert result.confirmed_value == pytest.approx(result.value, rel=1e-9)
    slowed = optimize_pose(arm, objective="slowed:0.5", effort=0.05, seed=2)
    assert slowed.objective == "slowed:0.5" and slowed.unit == "m/s"
    assert slowed.confirmed_value == pytest.approx(slowed.value, rel=1e-9)


def test_the_result_names_the_objectives_own_critical_joint() -> None:
    """optimize's 'critical:' was the locked measure's joint whatever the objective; on the
    planar 3R's free-swinging optimum the two differ."""
    from ftarm.failure.modes import audit_failure_mode

    arm = load_arm("planar_3r")
    result = optimize_pose(arm, objective="free-swinging", effort=0.2, seed=0)
    audit = audit_failure_mode(arm, result.q, "free")
    values = [j.sigma_min for j in audit.joints]
    assert result.critical == (int(np.argmin(values)),)
    assert result.to_dict()["objective_critical"] == [arm.joint_names[int(np.argmin(values))]]
    assert result.critical != tuple(int(j) for j in result.measures.critical_subset)
    plain = optimize_pose(arm, effort=0.05, seed=0)
    assert plain.critical == tuple(int(j) for j in plain.measures.critical_subset)
