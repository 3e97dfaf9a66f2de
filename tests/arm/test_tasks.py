"""Tests of ftarm.arm.tasks: resolving task names and row lists, and making Jacobians unitless.

The expected rows are written out here by hand from the documented task table
(robots/README.md, ftarm/arm/tasks.py), not read back from ``TASKS``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftarm.arm.tasks import ROW_NAMES, TASKS, TaskSpace, resolve_task
from ftarm.exceptions import FtarmError, InvalidInputError

# Task name -> expected row indices into (x, y, z, wx, wy, wz), written out independently.
EXPECTED_ROWS = {
    "position": (0, 1, 2),
    "orientation": (3, 4, 5),
    "pose": (0, 1, 2, 3, 4, 5),
    "planar": (0, 1),
    "planar-pose": (0, 1, 5),
}


def test_row_names_are_pinocchio_order() -> None:
    assert ROW_NAMES == ("x", "y", "z", "wx", "wy", "wz")


def test_task_table_has_exactly_the_documented_tasks() -> None:
    assert set(TASKS) == set(EXPECTED_ROWS)


@pytest.mark.parametrize("name", sorted(EXPECTED_ROWS))
def test_named_task_rows_and_m(name: str) -> None:
    t = resolve_task(name, 0.7)
    assert isinstance(t, TaskSpace)
    assert t.rows == EXPECTED_ROWS[name]
    assert t.m == len(EXPECTED_ROWS[name])
    assert t.name == name
    assert t.length == 0.7
    assert t.row_names == tuple(("x", "y", "z", "wx", "wy", "wz")[i] for i in EXPECTED_ROWS[name])
    assert t.has_linear == any(i < 3 for i in EXPECTED_ROWS[name])
    expected_scale = [1 / 0.7 if i < 3 else 1.0 for i in EXPECTED_ROWS[name]]
    np.testing.assert_allclose(t.row_scale, expected_scale, rtol=0, atol=1e-15)


def test_task_name_is_case_and_space_insensitive() -> None:
    assert resolve_task("  Pose ", 1.0).rows == (0, 1, 2, 3, 4, 5)


def test_row_list_x_y_wz() -> None:
    t = resolve_task("x,y,wz", 0.5)
    assert t.rows == (0, 1, 5)
    assert t.m == 3
    assert t.row_names == ("x", "y", "wz")
    np.testing.assert_allclose(t.row_scale, [2.0, 2.0, 1.0])


def test_row_list_is_sorted_into_spatial_order() -> None:
    t = resolve_task("wz, x ,Y", 1.0)
    assert t.rows == (0, 1, 5)


def test_single_row_task() -> None:
    t = resolve_task("wy", 1.0)
    assert t.rows == (4,)
    assert t.m == 1
    assert not t.has_linear


def test_length_given_as_string_number() -> None:
    assert resolve_task("pose", "0.25").length == 0.25


def test_unknown_task_suggests_close_name() -> None:
    with pytest.raises(InvalidInputError) as exc:
        resolve_task("poze", 1.0)
    msg = str(exc.value)
    assert "poze" in msg
    assert "'pose'" in msg


def test_errors_are_ftarm_errors_and_value_errors() -> None:
    with pytest.raises(FtarmError):
        resolve_task("bogus", 1.0)
    with pytest.raises(ValueError):
        resolve_task("bogus", 1.0)


@pytest.mark.parametrize("task, bad", [("x,y,q", "q"), ("x,wq", "wq"), ("vx,y", "vx")])
def test_unknown_row(task: str, bad: str) -> None:
    with pytest.raises(InvalidInputError) as exc:
        resolve_task(task, 1.0)
    msg = str(exc.value)
    assert repr(bad) in msg
    assert "wz" in msg  # lists the valid rows


@pytest.mark.parametrize("task", ["x,x", "x,y,x", "wz,y,wz"])
def test_repeated_row(task: str) -> None:
    with pytest.raises(InvalidInputError, match="at most once"):
        resolve_task(task, 1.0)


@pytest.mark.parametrize("task", ["", "   ", ",", " , ,"])
def test_empty_task(task: str) -> None:
    with pytest.raises(InvalidInputError):
        resolve_task(task, 1.0)


@pytest.mark.parametrize("length", [0, 0.0, -0.5, -math.inf])
def test_length_not_positive(length: float) -> None:
    with pytest.raises(InvalidInputError, match="length"):
        resolve_task("pose", length)


@pytest.mark.parametrize("length", [math.nan, math.inf, np.nan, "nan"])
def test_length_not_finite(length: object) -> None:
    with pytest.raises(InvalidInputError, match="length"):
        resolve_task("pose", length)  # type: ignore[arg-type]


@pytest.mark.parametrize("length", ["abc", None, [1.0]])
def test_length_not_a_number(length: object) -> None:
    with pytest.raises(InvalidInputError, match="length"):
        resolve_task("pose", length)  # type: ignore[arg-type]


def _reference_apply(
    S: np.ndarray, rows: tuple[int, ...], L: float, prismatic: np.ndarray
) -> np.ndarray:
    """Entry by entry: keep rows, divide linear rows by L, multiply prismatic columns by L."""
    m, n = len(rows), S.shape[-1]
    out = np.zeros((m, n))
    for a, r in enumerate(rows):
        for j in range(n):
            v = S[r, j]
            if r < 3:
                v = v / L
            if prismatic[j]:
                v = v * L
            out[a, j] = v
    return out


@pytest.mark.parametrize("task", [*sorted(EXPECTED_ROWS), "x,y,wz", "z,wx"])
def test_apply_on_hand_made_array(task: str) -> None:
    rng = np.random.default_rng(20240601)
    n = 5
    S = rng.standard_normal((6, n))
    prismatic = np.array([True, False, False, True, False])
    L = 0.4
    t = resolve_task(task, L)
    got = t.apply(S, prismatic)
    assert got.shape == (t.m, n)
    np.testing.assert_allclose(got, _reference_apply(S, t.rows, L, prismatic), rtol=1e-14, atol=0)
    # the input is not modified
    S_copy = S.copy()
    t.apply(S, prismatic)
    np.testing.assert_array_equal(S, S_copy)


def test_apply_exact_values_pose() -> None:
    # columns: revolute, prismatic; L = 2
    S = np.array(
        [
            [2.0, 1.0],
            [4.0, 0.0],
            [6.0, 0.0],
            [1.0, 0.0],
            [0.0, 0.0],
            [3.0, 0.0],
        ]
    )
    got = resolve_task("pose", 2.0).apply(S, np.array([False, True]))
    expected = np.array(
        [
            [1.0, 1.0],  # linear / L; prismatic linear: /L * L
            [2.0, 0.0],
            [3.0, 0.0],
            [1.0, 0.0],  # angular unchanged
            [0.0, 0.0],
            [3.0, 0.0],
        ]
    )
    np.testing.assert_array_equal(got, expected)


def test_apply_orientation_prismatic_column_scaled() -> None:
    S = np.arange(12.0).reshape(6, 2)
    got = resolve_task("orientation", 3.0).apply(S, np.array([True, False]))
    np.testing.assert_array_equal(got, np.array([[18.0, 7.0], [24.0, 9.0], [30.0, 11.0]]))


def test_apply_batch() -> None:
    rng = np.random.default_rng(7)
    S = rng.standard_normal((4, 3, 6, 3))
    prismatic = np.array([False, True, False])
    t = resolve_task("planar-pose", 0.3)
    got = t.apply(S, prismatic)
    assert got.shape == (4, 3, 3, 3)
    for idx in np.ndindex(4, 3):
        np.testing.assert_allclose(
            got[idx], _reference_apply(S[idx], (0, 1, 5), 0.3, prismatic), rtol=1e-14
        )


def test_apply_no_prismatic_is_row_selection_and_scaling() -> None:
    rng = np.random.default_rng(3)
    S = rng.standard_normal((6, 4))
    got = resolve_task("position", 0.5).apply(S, np.zeros(4, dtype=bool))
    np.testing.assert_allclose(got, 2.0 * S[:3], rtol=1e-15)
