"""Tests of ftarm.designs.givens: the Givens sweep designs and the rotation angle of eq. (13)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftarm import ConvergenceError, FtarmError, InvalidInputError, NotOrthogonalError
from ftarm.designs.givens import GivensDesign, givens_design, haar_orthogonal, rotation_angle
from ftarm.measures.locked import fault_tolerance, ideal_worst_case

#: Every shape up to n = 12, and large ones: n = 100 takes seconds (slow tier).
GRID = [(m, n) for n in range(2, 13) for m in range(1, n)] + [
    (6, 60),
    pytest.param(50, 100, marks=pytest.mark.slow),
    pytest.param(1, 100, marks=pytest.mark.slow),
    pytest.param(99, 100, marks=pytest.mark.slow),
]


def brute_worst_case(J: np.ndarray) -> float:
    m, n = J.shape
    return min(np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[m - 1] for f in range(n))


def assert_optimal(design: GivensDesign, m: int, n: int, tol: float = 1e-14) -> None:
    vt = design.vt
    assert design.m == m and design.n == n
    assert vt.shape == (n, n)
    orth = np.max(np.abs(vt @ vt.T - np.eye(n)))
    assert orth <= 1e-12
    assert np.max(np.abs(vt.T @ vt - np.eye(n))) <= 1e-12
    assert design.orthogonality_error == pytest.approx(orth, abs=1e-15)
    np.testing.assert_array_equal(design.jacobian, vt[:m])
    # Every column has squared range norm m / n: the optimal configuration.
    np.testing.assert_allclose(np.sum(design.jacobian**2, axis=0), m / n, rtol=0, atol=1e-12)
    # Unit singular values: the Jacobian is isotropic.
    np.testing.assert_allclose(design.jacobian @ design.jacobian.T, np.eye(m), atol=1e-12)
    ft = fault_tolerance(design.jacobian)
    ideal = math.sqrt((n - m) / n)
    assert float(ft.worst_case) == pytest.approx(ideal, abs=1e-12)
    assert float(ft.efficiency) == pytest.approx(1.0, abs=1e-11)
    np.testing.assert_allclose(ft.locked_sigma_min, ideal, atol=1e-12)
    # Sweep history.
    assert design.sweeps == len(design.spread) >= 1
    assert design.rotations >= 0
    spread = np.array(design.spread)
    assert np.all(np.diff(spread) <= 1e-13)
    assert spread[-1] <= tol
    assert spread[-1] <= spread[0] + 1e-15


@pytest.mark.parametrize("m,n", GRID)
def test_grid_reaches_the_bound(m, n):
    design = givens_design(m, n)
    assert_optimal(design, m, n)
    assert design.rotations >= 1  # a random start is never already optimal


@pytest.mark.parametrize("m,n", [(2, 3), (3, 7), (6, 9)])
def test_bound_against_brute_force(m, n):
    design = givens_design(m, n, seed=3)
    assert brute_worst_case(design.jacobian) == pytest.approx(math.sqrt((n - m) / n), abs=1e-12)
    assert ideal_worst_case(m, n) == pytest.approx(math.sqrt((n - m) / n), rel=1e-15)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    start_seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 7),
    extra=st.integers(1, 7),
    use_start=st.booleans(),
)
def test_random_seeds_and_starts(seed, start_seed, m, extra, use_start):
    n = m + extra
    start = haar_orthogonal(n, np.random.default_rng(start_seed)) if use_start else None
    design = givens_design(m, n, seed=seed, start=start)
    assert_optimal(design, m, n)
    if use_start:
        # Plane rotations multiply V^T on the right: the result is start @ Q with Q a proper
        # rotation, so the determinant (the orientation of the start) is kept.
        Q = start.T @ design.vt
        np.testing.assert_allclose(Q @ Q.T, np.eye(n), atol=1e-12)
        assert np.linalg.det(Q) == pytest.approx(1.0, abs=1e-10)
        assert np.linalg.det(design.vt) == pytest.approx(np.linalg.det(start), abs=1e-10)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 30), seed=st.integers(0, 2**32 - 1))
def test_haar_orthogonal(n, seed):
    q = haar_orthogonal(n, np.random.default_rng(seed))
    assert q.shape == (n, n)
    np.testing.assert_allclose(q @ q.T, np.eye(n), atol=1e-12)
    np.testing.assert_array_equal(q, haar_orthogonal(n, np.random.default_rng(seed)))


def test_haar_orthogonal_both_orientations():
    dets = {
        round(float(np.linalg.det(haar_orthogonal(4, np.random.default_rng(s))))) for s in range(40)
    }
    assert dets == {-1, 1}


def test_start_from_an_arms_svd(rng):
    J = rng.standard_normal((3, 7))
    _, _, Vt = np.linalg.svd(J)
    design = givens_design(3, 7, start=Vt)
    assert_optimal(design, 3, 7)
    assert design.rotations >= 1
    assert np.linalg.det(design.vt) == pytest.approx(np.linalg.det(Vt), abs=1e-10)
    assert not np.allclose(design.vt, Vt)
    # A start given as nested lists works the same.
    again = givens_design(3, 7, start=Vt.tolist())
    np.testing.assert_array_equal(again.vt, design.vt)
    # The caller's array is not modified.
    np.testing.assert_array_equal(Vt, np.linalg.svd(J)[2])


def test_start_with_negative_determinant(rng):
    start = haar_orthogonal(5, rng)
    start[0] *= -1 if np.linalg.det(start) > 0 else 1
    assert np.linalg.det(start) == pytest.approx(-1.0)
    design = givens_design(2, 5, start=start)
    assert_optimal(design, 2, 5)
    assert np.linalg.det(design.vt) == pytest.approx(-1.0, abs=1e-10)


def test_optimal_start_is_left_alone():
    """Eq. (16) and eq. (23) are already optimal: no rotation, the start comes back."""
    r = math.sqrt
    vt16 = np.array([[r(2 / 3), -r(1 / 6), -r(1 / 6)], [0.0, r(1 / 2), -r(1 / 2)], [r(1 / 3)] * 3])
    design = givens_design(2, 3, start=vt16)
    assert design.rotations == 0
    assert design.sweeps == 1
    np.testing.assert_allclose(design.vt, vt16, atol=1e-15)
    vt23 = np.array(
        [
            [-r(3 / 4), r(1 / 12), r(1 / 12), r(1 / 12)],
            [0.0, -r(2 / 3), r(1 / 6), r(1 / 6)],
            [0.0, 0.0, -r(1 / 2), r(1 / 2)],
            [0.5, 0.5, 0.5, 0.5],
        ]
    )
    design = givens_design(3, 4, start=vt23)
    assert design.rotations == 0
    np.testing.assert_allclose(design.vt, vt23, atol=1e-15)


@pytest.mark.parametrize(
    "start",
    [
        2.0 * np.eye(4),
        np.ones((4, 4)),
        np.eye(4) + 1e-6 * np.triu(np.ones((4, 4)), 1),
        np.diag([1.0, 1.0, 1.0, 0.0]),
    ],
)
def test_start_not_orthogonal(start):
    with pytest.raises(NotOrthogonalError, match="orthogonal"):
        givens_design(2, 4, start=start)
    assert issubclass(NotOrthogonalError, InvalidInputError)


def test_start_nearly_orthogonal_is_accepted():
    start = np.eye(4)
    start[0, 1] = 1e-10
    design = givens_design(2, 4, start=start)
    np.testing.assert_allclose(np.sum(design.jacobian**2, axis=0), 0.5, atol=1e-9)


@pytest.mark.parametrize(
    "start",
    [np.eye(3), np.eye(5), np.eye(4)[:3], np.ones(4), np.full((4, 4), np.nan), [["a"] * 4] * 4],
)
def test_start_bad_shape_or_content(start):
    with pytest.raises(InvalidInputError):
        givens_design(2, 4, start=start)


def test_start_with_inf():
    start = np.eye(4)
    start[1, 1] = np.inf
    with pytest.raises(InvalidInputError):
        givens_design(2, 4, start=start)


@pytest.mark.parametrize("m,n", [(3, 3), (4, 3), (0, 3), (-1, 3), (1, 1), (0, 0)])
def test_bad_sizes(m, n):
    with pytest.raises(InvalidInputError, match=r"1 <= m < n"):
        givens_design(m, n)


@pytest.mark.parametrize("m,n", [(2.0, 4), (2, 4.0), (True, 4), ("2", 4)])
def test_sizes_not_integers(m, n):
    with pytest.raises(InvalidInputError):
        givens_design(m, n)


@pytest.mark.parametrize("kwargs", [{"tol": 0.0}, {"tol": -1e-3}, {"max_sweeps": 0}])
def test_bad_options(kwargs):
    with pytest.raises(InvalidInputError):
        givens_design(2, 4, **kwargs)


def test_convergence_error():
    with pytest.raises(ConvergenceError, match="spread") as info:
        givens_design(6, 60, max_sweeps=1)
    assert info.value.exit_status == 1
    assert isinstance(info.value, FtarmError)
    assert not isinstance(info.value, InvalidInputError)
    assert "6" in str(info.value) and "60" in str(info.value)
    # A random start needs at least one rotating sweep and one quiet sweep.
    with pytest.raises(ConvergenceError):
        givens_design(2, 3, max_sweeps=1)


def test_looser_tol_converges_sooner():
    strict = givens_design(6, 60, tol=1e-14)
    loose = givens_design(6, 60, tol=1e-4)
    assert loose.sweeps <= strict.sweeps
    assert loose.spread[-1] <= 1e-4
    np.testing.assert_allclose(np.sum(loose.jacobian**2, axis=0), 0.1, atol=1e-4)


# --------------------------------------------------------------------------------------------
# Order of the pairs, determinism
# --------------------------------------------------------------------------------------------


def test_deterministic():
    a = givens_design(3, 7, seed=11)
    b = givens_design(3, 7, seed=11)
    np.testing.assert_array_equal(a.vt, b.vt)
    assert a.spread == b.spread
    assert a.rotations == b.rotations
    c = givens_design(3, 7, seed=12)
    assert not np.allclose(a.vt, c.vt)
    # seed=None is seed 0.
    np.testing.assert_array_equal(givens_design(3, 7).vt, givens_design(3, 7, seed=0).vt)


@pytest.mark.parametrize("m,n", [(2, 3), (3, 4), (1, 3), (2, 5)])
def test_cyclic_order_converges_on_small_sizes(m, n):
    design = givens_design(m, n, order="cyclic", max_sweeps=200)
    assert_optimal(design, m, n)
    again = givens_design(m, n, order="cyclic", max_sweeps=200)
    np.testing.assert_array_equal(design.vt, again.vt)


def test_cyclic_order_is_slower_than_shuffled():
    cyclic = givens_design(3, 7, order="cyclic", max_sweeps=500)
    shuffled = givens_design(3, 7, order="shuffled")
    assert cyclic.sweeps > shuffled.sweeps
    with pytest.raises(ConvergenceError, match="spread"):
        givens_design(3, 7, order="cyclic", max_sweeps=cyclic.sweeps - 1)


@pytest.mark.parametrize("order", ["random", "Cyclic", "", None])
def test_bad_order(order):
    with pytest.raises(InvalidInputError, match="order"):
        givens_design(2, 4, order=order)


def test_to_dict():
    design = givens_design(2, 5)
    d = json.loads(json.dumps(design.to_dict(), allow_nan=False))
    assert {"m", "n", "vt", "jacobian", "sweeps", "rotations", "spread"} <= set(d)
    np.testing.assert_array_equal(d["vt"], design.vt)
    np.testing.assert_array_equal(d["jacobian"], design.jacobian)
    assert d["sweeps"] == design.sweeps == len(d["spread"])


# --------------------------------------------------------------------------------------------
# rotation_angle
# --------------------------------------------------------------------------------------------


def rotate(ji: np.ndarray, jk: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (11)-(12): j_i' = j_i cos t + j_k sin t, j_k' = j_k cos t - j_i sin t."""
    c, s = math.cos(theta), math.sin(theta)
    return c * ji + s * jk, c * jk - s * ji


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.integers(1, 8),
    log_scale=st.floats(-3.0, 3.0),
    ratio=st.floats(-2.0, 2.0),
)
def test_rotation_equalises_norms(seed, dim, log_scale, ratio):
    rng = np.random.default_rng(seed)
    ji = rng.standard_normal(dim) * 10.0**log_scale
    jk = rng.standard_normal(dim) * 10.0 ** (log_scale + ratio)
    a, b, p = float(ji @ ji), float(jk @ jk), float(ji @ jk)
    theta = rotation_angle(a, b, p)
    assert -math.pi / 4 - 1e-15 <= theta <= math.pi / 4 + 1e-15
    ni, nk = rotate(ji, jk, theta)
    assert abs(ni @ ni - nk @ nk) <= 1e-12 * (a + b)
    # A plane rotation keeps the sum of the squared norms.
    assert ni @ ni + nk @ nk == pytest.approx(a + b, rel=1e-12)


def test_rotation_on_random_column_pairs(rng):
    """Angles from column pairs of random matrices, as the sweeps see them."""
    for _ in range(50):
        m = int(rng.integers(1, 7))
        M = rng.standard_normal((m, 6))
        i, k = rng.choice(6, size=2, replace=False)
        ji, jk = M[:, i], M[:, k]
        theta = rotation_angle(ji @ ji, jk @ jk, ji @ jk)
        ni, nk = rotate(ji, jk, theta)
        assert abs(ni @ ni - nk @ nk) <= 1e-12 * (ji @ ji + jk @ jk)
        assert abs(theta) <= math.pi / 4 + 1e-15


def test_rotation_angle_orthogonal_columns():
    # p == 0 with a != b: a quarter-turn halfway, +-pi/4.
    for a, b in [(2.0, 1.0), (1.0, 2.0), (5.0, 0.0), (0.0, 3.0)]:
        theta = rotation_angle(a, b, 0.0)
        assert abs(theta) == pytest.approx(math.pi / 4, abs=1e-15)
        ji = np.array([math.sqrt(a), 0.0])
        jk = np.array([0.0, math.sqrt(b)])
        ni, nk = rotate(ji, jk, theta)
        assert ni @ ni == pytest.approx(nk @ nk, abs=1e-14)
    # -0.0 is a zero dot product too.
    assert abs(rotation_angle(2.0, 1.0, -0.0)) == pytest.approx(math.pi / 4, abs=1e-15)


def test_rotation_angle_equal_norms():
    assert rotation_angle(1.0, 1.0, 0.0) == 0.0
    assert rotation_angle(0.0, 0.0, 0.0) == 0.0
    # Equal norms need no rotation whatever the dot product.
    assert rotation_angle(2.0, 2.0, 0.7) == pytest.approx(0.0, abs=1e-15)
    assert rotation_angle(2.0, 2.0, -0.7) == pytest.approx(0.0, abs=1e-15)


def test_rotation_angle_solves_the_corrected_eq13(rng):
    for _ in range(50):
        ji, jk = rng.standard_normal(3), rng.standard_normal(3)
        a, b, p = ji @ ji, jk @ jk, ji @ jk
        if abs(p) < 1e-2 or abs(a - b) < 1e-2:
            continue
        t = math.tan(rotation_angle(a, b, p))
        c = 4 * p / (a - b)
        corrected = t**2 - c * t - 1
        printed = t**2 + c * t - 1
        scale = 1 + abs(c * t) + t**2
        assert abs(corrected) <= 1e-12 * scale
        assert abs(printed) > 1e-3
        # The root of the printed equation does not equalise the norms.
        for tp in np.roots([1.0, c, -1.0]).real:
            ni, nk = rotate(ji, jk, math.atan(tp))
            assert abs(ni @ ni - nk @ nk) > 1e-6


def test_rotation_angle_same_on_null_block():
    """The angle that equalises range norms also equalises the null-space norms."""
    rng = np.random.default_rng(5)
    vt = haar_orthogonal(6, rng)
    m = 2
    R, Nb = vt[:m], vt[m:]
    i, k = 1, 4
    theta_r = rotation_angle(R[:, i] @ R[:, i], R[:, k] @ R[:, k], R[:, i] @ R[:, k])
    theta_n = rotation_angle(Nb[:, i] @ Nb[:, i], Nb[:, k] @ Nb[:, k], Nb[:, i] @ Nb[:, k])
    assert theta_r == pytest.approx(theta_n, abs=1e-12)
