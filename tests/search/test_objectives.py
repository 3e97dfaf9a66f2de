"""Tests of ftarm.search.objectives: each objective's values, gradients and confirmation agree, and
a
new objective plugs into the search without touching it."""

from __future__ import annotations

import numpy as np
import pytest

from ftarm import fault_tolerance, load_arm, optimize_pose
from ftarm.defaults import OBJECTIVES
from ftarm.exceptions import InvalidInputError
from ftarm.search.objectives import OBJECTIVE_TYPES, Objective, WorstCase, get_objective


@pytest.mark.parametrize("name", OBJECTIVES)
def test_values_gradients_and_confirmation_agree(name: str) -> None:
    arm = load_arm("panda")
    objective = get_objective(name)
    assert objective.name == name and isinstance(objective, OBJECTIVE_TYPES[name])
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.lower, arm.upper)
    J, dJ = arm.jacobian_derivatives(q)
    ft = fault_tolerance(J)
    vals, grad = objective.values_and_gradients(J, dJ, ft)
    np.testing.assert_allclose(vals, objective.values(ft), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(objective.confirm(J, ft), vals, rtol=1e-9, atol=1e-12)
    # batched values: the same as one pose at a time
    batch = fault_tolerance(arm.jacobians(np.stack([q, q])))
    np.testing.assert_allclose(objective.values(batch)[1], vals, rtol=1e-12, atol=1e-15)
    # central differences of the values along each joint
    h = 1e-6
    for j in range(arm.n):
        e = np.zeros(arm.n)
        e[j] = h
        plus = objective.values(fault_tolerance(arm.jacobian(q + e)))
        minus = objective.values(fault_tolerance(arm.jacobian(q - e)))
        np.testing.assert_allclose(grad[:, j], (plus - minus) / (2 * h), atol=1e-6)


def test_get_objective_names_and_errors() -> None:
    assert get_objective("Worst_Case").name == "worst-case"
    mine = WorstCase()
    assert get_objective(mine) is mine
    with pytest.raises(InvalidInputError, match="choose one of worst-case, index"):
        get_objective("dexterity")
    with pytest.raises(InvalidInputError, match="for single failures"):
        get_objective("relative-manipulability", failures=2)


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
