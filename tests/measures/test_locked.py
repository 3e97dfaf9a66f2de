"""Tests of ftarm.measures.locked (and its compiled single-failure kernel ftarm._kernels.svd).

Every value is checked against an independent computation written here: one SVD per locked
joint (or subset), determinants, pseudo-inverses.
"""

from __future__ import annotations

import json
import math
from itertools import combinations

import numpy as np
import pytest
from cli_helpers import CONTRACT_KEYS
from hypothesis import given, settings
from hypothesis import strategies as st

from ftarm import (
    FaultTolerance,
    FtarmError,
    InvalidInputError,
    TooManySubsetsError,
    fault_tolerance,
    ideal_worst_case,
)

# --------------------------------------------------------------------------------------------
# Independent references
# --------------------------------------------------------------------------------------------


def brute_locked(J: np.ndarray, k: int = 1) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """m-th singular value of J with each k-subset of columns removed (0 if < m columns)."""
    m, n = J.shape
    subsets = list(combinations(range(n), k))
    out = []
    for sub in subsets:
        fJ = np.delete(J, list(sub), axis=1)
        if fJ.shape[1] < m:
            out.append(0.0)
        else:
            out.append(np.linalg.svd(fJ, compute_uv=False)[m - 1])
    return subsets, np.array(out)


def brute_det_ratio(J: np.ndarray) -> np.ndarray:
    """sqrt(det(fJ fJ^T) / det(J J^T)) for each joint f, via log-determinants."""
    n = J.shape[1]
    sign0, log0 = np.linalg.slogdet(J @ J.T)
    assert sign0 > 0
    out = []
    for f in range(n):
        fJ = np.delete(J, f, axis=1)
        sign, logd = np.linalg.slogdet(fJ @ fJ.T)
        out.append(0.0 if sign <= 0 else math.exp(0.5 * (logd - log0)))
    return np.array(out)


def random_orthogonal(rng: np.random.Generator, m: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((m, m)))
    return q * np.sign(np.diag(r))


def assert_all_finite(ft: FaultTolerance) -> None:
    for name in (
        "sigma",
        "locked_sigma_min",
        "worst_direction",
        "worst_case",
        "range_share",
        "null_share",
        "relative_manipulability",
        "index",
        "efficiency",
        "locked_share",
    ):
        value = np.asarray(getattr(ft, name))
        assert np.all(np.isfinite(value)), name
    assert math.isfinite(ft.ideal)


# --------------------------------------------------------------------------------------------
# Hypothesis strategies: a seed plus shape integers, scaled by a random factor
# --------------------------------------------------------------------------------------------


@st.composite
def jacobians(draw, max_m: int = 6, max_extra: int = 6, min_extra: int = 1):
    seed = draw(st.integers(0, 2**32 - 1))
    m = draw(st.integers(1, max_m))
    n = draw(st.integers(m + min_extra, m + max_extra))
    log_scale = draw(st.floats(-3.0, 3.0))
    column_spread = draw(st.floats(0.0, 1.0))
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((m, n))
    # Columns of different sizes (up to a decade apart) and an overall scale of 1e-3..1e3.
    J = J * 10.0 ** (column_spread * rng.uniform(-1.0, 1.0, size=n))
    return J * 10.0**log_scale


# --------------------------------------------------------------------------------------------
# locked_sigma_min against brute force
# --------------------------------------------------------------------------------------------


def assert_matches_brute(J: np.ndarray, k: int = 1) -> FaultTolerance:
    ft = fault_tolerance(J, k)
    subsets, ref = brute_locked(J, k)
    s1 = np.linalg.svd(J, compute_uv=False)[0]
    assert ft.subsets == tuple(subsets)
    assert ft.locked_sigma_min.shape == (len(subsets),)
    np.testing.assert_allclose(ft.locked_sigma_min, ref, rtol=0, atol=1e-10 * s1)
    return ft


@pytest.mark.parametrize("m,n", [(1, 2), (1, 5), (2, 3), (2, 4), (3, 4), (3, 7), (6, 7), (6, 9)])
def test_locked_sigma_min_random(rng, m, n):
    for _ in range(5):
        assert_matches_brute(rng.standard_normal((m, n)))


@pytest.mark.parametrize("n", [10, 20, 30])
def test_locked_sigma_min_many_joints(rng, n):
    for m in (1, 3, 6):
        assert_matches_brute(rng.standard_normal((m, n)))


@settings(max_examples=150, deadline=None)
@given(J=jacobians())
def test_locked_sigma_min_property(J):
    assert_matches_brute(J)


def test_zero_column(rng):
    m, n = 3, 6
    J = rng.standard_normal((m, n))
    J[:, 2] = 0.0
    ft = assert_matches_brute(J)
    # Locking a joint that does nothing loses nothing.
    assert ft.locked_sigma_min[2] == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1])
    assert ft.null_share[2] == pytest.approx(1.0, abs=1e-12)
    assert ft.range_share[2] == pytest.approx(0.0, abs=1e-12)


def test_zero_column_square_rest(rng):
    """J = [A, 0] with A square: locking any joint of A leaves a singular arm."""
    for m in (1, 2, 3, 6):
        A = rng.standard_normal((m, m))
        J = np.column_stack([A, np.zeros(m)])
        ft = assert_matches_brute(J)
        s1 = np.linalg.svd(J, compute_uv=False)[0]
        assert np.all(ft.locked_sigma_min[:m] <= 1e-12 * s1)
        assert ft.locked_sigma_min[m] == pytest.approx(
            np.linalg.svd(A, compute_uv=False)[-1], rel=1e-12
        )
        assert ft.worst_case <= 1e-12 * s1
        assert ft.critical_joint < m
        assert_all_finite(ft)


def test_two_equal_rows(rng):
    J = rng.standard_normal((4, 7))
    J[3] = J[1]
    ft = assert_matches_brute(J)
    assert np.all(ft.locked_sigma_min == 0.0)
    assert np.all(ft.relative_manipulability == 0.0)
    assert_all_finite(ft)


def test_column_multiple_of_another(rng):
    # n = m + 1: the two parallel columns are the only redundancy.
    m = 3
    A = rng.standard_normal((m, m))
    J = np.column_stack([A, 2.0 * A[:, 0]])
    ft = assert_matches_brute(J)
    s1 = np.linalg.svd(J, compute_uv=False)[0]
    assert np.all(ft.locked_sigma_min[1:m] <= 1e-12 * s1)
    assert ft.locked_sigma_min[0] > 1e-3 * s1
    assert ft.locked_sigma_min[m] > 1e-3 * s1
    # More joints: a parallel pair among generic columns.
    J = rng.standard_normal((3, 6))
    J[:, 4] = -3.0 * J[:, 1]
    assert_matches_brute(J)


@pytest.mark.parametrize("m,n", [(2, 3), (3, 5), (6, 8)])
def test_rank_m_minus_one(rng, m, n):
    J = rng.standard_normal((m, m - 1)) @ rng.standard_normal((m - 1, n))
    ft = assert_matches_brute(J)
    assert np.all(ft.locked_sigma_min == 0.0)
    assert ft.worst_case == 0.0
    assert np.all(ft.relative_manipulability == 0.0)
    assert_all_finite(ft)
    # The worst direction of a singular arm is its lost direction: J^T u = 0.
    s1 = ft.sigma[0]
    for f in range(n):
        u = ft.worst_direction[f]
        assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
        assert np.linalg.norm(J.T @ u) <= 1e-10 * s1


def test_zero_jacobian():
    J = np.zeros((3, 5))
    ft = fault_tolerance(J)
    assert np.all(ft.locked_sigma_min == 0.0)
    assert ft.index == 0.0
    assert ft.efficiency == 0.0
    assert_all_finite(ft)


def test_near_singular_row(rng):
    for m, n in [(2, 3), (3, 5), (6, 9)]:
        J = rng.standard_normal((m, n))
        J[m - 1] *= 1e-9
        ft = assert_matches_brute(J)
        assert_all_finite(ft)
        # sigma_m ~ 1e-9 is above the rank tolerance: the values are not masked to zero.
        assert np.all(ft.locked_sigma_min > 0.0)


def test_tiny_locked_value_relative_accuracy(rng):
    """J = [B, eps v]: locking a joint of B leaves a nearly singular square arm.

    The reference 1 / ||fJ^-1|| is accurate in a relative sense; a value computed through
    1 - R_f would have no correct digit here (N_f ~ 1e-20).
    """
    for m in (1, 2, 3, 6):
        B = rng.standard_normal((m, m))
        v = rng.standard_normal(m)
        J = np.column_stack([B, 2.0**-30 * v])
        ft = fault_tolerance(J)
        ref = np.array(
            [1.0 / np.linalg.norm(np.linalg.inv(np.delete(J, f, axis=1)), 2) for f in range(m + 1)]
        )
        assert np.all(ref[:m] < 1e-7)
        np.testing.assert_allclose(ft.locked_sigma_min, ref, rtol=1e-8)


def test_isotropic_and_repeated_singular_values():
    # J = [I, I]: repeated singular values and repeated columns.
    J = np.hstack([np.eye(3), np.eye(3)])
    ft = assert_matches_brute(J)
    np.testing.assert_allclose(ft.locked_sigma_min, 1.0, atol=1e-12)
    np.testing.assert_allclose(ft.null_share, 0.5, atol=1e-12)
    # [I, 0]: every joint of I is critical.
    J = np.hstack([np.eye(2), np.zeros((2, 2))])
    ft = assert_matches_brute(J)
    np.testing.assert_allclose(ft.locked_sigma_min, [0, 0, 1, 1], atol=1e-12)
    # Block structure: exact deflations in the secular equation.
    J = np.array([[2.0, 0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 1.0, 0.5]])
    assert_matches_brute(J)


def test_batched_matches_loop(rng):
    m, n = 3, 5
    J = rng.standard_normal((2, 3, m, n))
    J[1, 2] = 0.0  # a zero Jacobian inside the batch
    J[0, 1, :, 0] = 0.0  # a zero column
    ft = fault_tolerance(J)
    assert ft.batch_shape == (2, 3)
    assert ft.sigma.shape == (2, 3, m)
    assert ft.locked_sigma_min.shape == (2, 3, n)
    assert ft.worst_direction.shape == (2, 3, n, m)
    assert ft.critical_subset.shape == (2, 3, 1)
    assert ft.critical_joint.shape == (2, 3)
    assert ft.range_share.shape == (2, 3, n)
    assert ft.index.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            one = fault_tolerance(J[i, j])
            for name in (
                "sigma",
                "locked_sigma_min",
                "worst_direction",
                "worst_case",
                "range_share",
                "null_share",
                "relative_manipulability",
                "index",
                "efficiency",
            ):
                np.testing.assert_allclose(
                    getattr(ft, name)[i, j], getattr(one, name), rtol=0, atol=1e-12, err_msg=name
                )
            assert ft.critical_joint[i, j] == one.critical_joint


@pytest.mark.parametrize("method", ["compiled", "direct"])
def test_without_directions_every_other_measure_is_the_same_to_the_bit(rng, method):
    """``directions=False`` leaves the worst directions out (``None``, their step skipped)
    and changes no other measure by a bit, rank-deficient poses included."""
    from dataclasses import fields

    J = rng.standard_normal((300, 6, 7))
    J[::9, 2] = 0.0  # rank deficient
    J[::11, :, 3] = J[::11, :, 4]  # two equal columns
    full = fault_tolerance(J, method=method)
    values = fault_tolerance(J, method=method, directions=False)
    assert values.worst_direction is None
    assert full.worst_direction is not None and full.worst_direction.shape == (300, 7, 6)
    for field in fields(FaultTolerance):
        if field.name != "worst_direction":
            a, b = getattr(full, field.name), getattr(values, field.name)
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, field.name
    assert values.to_dict()["worst_direction"] is None
    with pytest.raises(InvalidInputError, match="directions=False"):
        _ = values.directions
    np.testing.assert_array_equal(full.directions, full.worst_direction)


def test_batched_multiple_failures_matches_loop(rng):
    J = rng.standard_normal((4, 2, 6))
    ft = fault_tolerance(J, 2)
    assert ft.locked_sigma_min.shape == (4, math.comb(6, 2))
    assert ft.critical_subset.shape == (4, 2)
    for i in range(4):
        one = fault_tolerance(J[i], 2)
        np.testing.assert_allclose(ft.locked_sigma_min[i], one.locked_sigma_min, atol=1e-12)
        assert tuple(ft.critical_subset[i]) == tuple(one.critical_subset)


def _hard_batch(rng, m: int, n: int, count: int) -> np.ndarray:
    """Random Jacobians with rank-deficient, zero, tiny, huge and repeated-column poses."""
    J = rng.standard_normal((count, m, n))
    J[::5, :, 2] = J[::5, :, 1]  # two equal columns: the pair (1, 2) loses both
    J[1::7] *= 1e-300
    J[2::7] *= 1e300
    J[3::11] = 0.0
    J[4::13, :, 0] = 0.0
    J[6::17, :, n - 3 :] = 0.0  # three zero columns: J rank deficient when n - 3 < m
    J[8::19, m - 1] = 0.0  # a zero row: J rank deficient
    return J


@pytest.mark.parametrize("m,n", [(1, 3), (2, 5), (3, 5), (3, 7), (6, 8), (6, 9)])
@pytest.mark.parametrize("directions", [True, False])
def test_two_failures_compiled_match_one_svd_per_pair(rng, m, n, directions):
    """Two joints locked on the compiled kernel (J without joint f, its joint g locked)
    against one SVD per pair, values to 1e-13 of sigma_1 on hard batches, and the same zeros;
    the directions where the pair's smallest singular value is separated from the next."""
    J = _hard_batch(rng, m, n, 400)
    fast = fault_tolerance(J, 2, method="compiled", directions=directions)
    direct = fault_tolerance(J, 2, method="direct")
    s1 = direct.sigma[:, :1]
    scale = np.where(s1 > 0, s1, 1.0)
    assert fast.subsets == direct.subsets
    for name in ("sigma", "locked_sigma_min", "range_share", "null_share",
                 "relative_manipulability"):  # fmt: skip
        a, b = getattr(fast, name), getattr(direct, name)
        assert np.max(np.abs(a - b) / (1.0 if "share" in name or "rel" in name else scale)) < 1e-13
    np.testing.assert_array_equal(fast.locked_sigma_min == 0, direct.locked_sigma_min == 0)
    assert np.all(np.abs(fast.worst_case - direct.worst_case) <= 1e-13 * scale[:, 0])
    assert np.all(np.abs(fast.index - direct.index) <= 1e-13)
    # the critical pair: the direct one's, or one of the same value to rounding
    picked = fast.locked_sigma_min[np.arange(len(J)), [fast.subsets.index(tuple(c))
                                                     for c in fast.critical_subset]]  # fmt: skip
    np.testing.assert_allclose(picked, direct.worst_case, rtol=0, atol=1e-13 * np.max(s1))
    if not directions:
        assert fast.worst_direction is None
        return
    for b in range(0, len(J), 7):
        for i, sub in enumerate(direct.subsets):
            kept = np.delete(J[b], list(sub), axis=1)
            if kept.shape[1] < m or s1[b, 0] == 0:
                continue
            sv = np.linalg.svd(kept, compute_uv=False)
            gap = (sv[-2] - sv[-1]) / s1[b, 0] if m > 1 else 1.0
            if gap > 1e-6 and sv[-1] > 1e-6 * s1[b, 0]:
                u = fast.worst_direction[b, i]
                np.testing.assert_allclose(u, direct.worst_direction[b, i], atol=1e-14 / gap)
                assert np.linalg.norm(kept.T @ u) == pytest.approx(sv[-1], rel=1e-10)


def test_two_failures_compiled_give_the_same_bits_in_any_chunks(rng, monkeypatch):
    import ftarm.measures.locked as locked

    J = _hard_batch(rng, 3, 7, 300)
    whole = fault_tolerance(J, 2, method="compiled")
    monkeypatch.setattr(locked, "_PAIR_ENTRIES", 7 * 6 * 3 * 6)  # 7 poses a chunk
    chunked = fault_tolerance(J, 2, method="compiled")
    for name in ("locked_sigma_min", "worst_direction", "worst_case", "critical_subset"):
        assert getattr(whole, name).tobytes() == getattr(chunked, name).tobytes(), name


def test_two_failures_compiled_only_where_a_joint_is_left_over(rng):
    """The compiled path needs n >= m + 2 (J without one joint still redundant); a 6 x 7 arm's
    pairs leave 6 x 5 (every value 0) and take the direct path, whatever the method."""
    J = rng.standard_normal((64, 6, 7))
    fast = fault_tolerance(J, 2, method="compiled")
    direct = fault_tolerance(J, 2, method="direct")
    for name in ("locked_sigma_min", "worst_direction", "sigma", "range_share"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(direct, name))
    assert np.all(fast.locked_sigma_min == 0)


# --------------------------------------------------------------------------------------------
# worst_direction
# --------------------------------------------------------------------------------------------


def assert_worst_direction(J: np.ndarray, k: int = 1) -> None:
    ft = fault_tolerance(J, k)
    s1 = np.linalg.svd(J, compute_uv=False)[0]
    for idx, sub in enumerate(ft.subsets):
        u = ft.worst_direction[idx]
        assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
        fJ = np.delete(J, list(sub), axis=1)
        assert np.linalg.norm(fJ.T @ u) == pytest.approx(ft.locked_sigma_min[idx], abs=1e-9 * s1)


@pytest.mark.parametrize("m,n", [(1, 3), (2, 3), (3, 5), (6, 8), (4, 20)])
def test_worst_direction_random(rng, m, n):
    for _ in range(3):
        assert_worst_direction(rng.standard_normal((m, n)))


def test_worst_direction_multiple_failures(rng):
    assert_worst_direction(rng.standard_normal((3, 6)), 2)
    assert_worst_direction(rng.standard_normal((3, 6)), 3)
    assert_worst_direction(rng.standard_normal((3, 6)), 4)  # fewer than m columns left


def test_worst_direction_structured(rng):
    J = np.column_stack([rng.standard_normal((3, 3)), np.zeros(3)])
    assert_worst_direction(J)
    assert_worst_direction(np.hstack([np.eye(3), np.eye(3)]))
    assert_worst_direction(np.array([[2.0, 0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 1.0, 0.5]]))


@settings(max_examples=100, deadline=None)
@given(J=jacobians())
def test_worst_direction_property(J):
    assert_worst_direction(J)


def test_worst_direction_eq19():
    """Eq. (16) arm: the worst direction after locking joint f is j_f / ||j_f|| (eq. 19)."""
    J = np.array(
        [
            [math.sqrt(2 / 3), -math.sqrt(1 / 6), -math.sqrt(1 / 6)],
            [0.0, math.sqrt(1 / 2), -math.sqrt(1 / 2)],
        ]
    )
    ft = fault_tolerance(J)
    expected = (J / np.linalg.norm(J, axis=0)).T
    np.testing.assert_allclose(ft.worst_direction, expected, atol=1e-10)
    np.testing.assert_allclose(ft.locked_sigma_min, math.sqrt(1 / 3), atol=1e-12)


# --------------------------------------------------------------------------------------------
# worst case, critical joint, index, efficiency
# --------------------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(J=jacobians())
def test_summary_measures(J):
    m, n = J.shape
    ft = fault_tolerance(J)
    _, ref = brute_locked(J)
    s1 = np.linalg.svd(J, compute_uv=False)[0]
    assert ft.worst_case == np.min(ft.locked_sigma_min)
    assert ft.critical_joint == np.argmin(ft.locked_sigma_min)
    assert ft.critical_subset.tolist() == [int(np.argmin(ft.locked_sigma_min))]
    assert ft.worst_case == pytest.approx(np.min(ref), abs=1e-10 * s1)
    assert ft.sigma[0] == pytest.approx(s1, rel=1e-12)
    assert ft.index == pytest.approx(ft.worst_case / s1, rel=1e-12, abs=1e-300)
    ideal = math.sqrt((n - m) / n)
    assert ft.ideal == pytest.approx(ideal, rel=1e-15)
    assert ft.efficiency == pytest.approx(ft.index / ideal, rel=1e-12, abs=1e-300)
    sm = np.linalg.svd(J, compute_uv=False)[m - 1]
    np.testing.assert_allclose(ft.locked_share, ft.locked_sigma_min / sm, rtol=1e-9, atol=1e-12)


def test_critical_joint_refused_for_multiple_failures(rng):
    ft = fault_tolerance(rng.standard_normal((2, 5)), 2)
    with pytest.raises(InvalidInputError):
        _ = ft.critical_joint


# --------------------------------------------------------------------------------------------
# range share, null share, relative manipulability
# --------------------------------------------------------------------------------------------


@settings(max_examples=120, deadline=None)
@given(J=jacobians())
def test_shares_property(J):
    m, n = J.shape
    ft = fault_tolerance(J)
    np.testing.assert_allclose(ft.range_share + ft.null_share, 1.0, atol=1e-12)
    np.testing.assert_allclose(ft.range_share, np.diag(np.linalg.pinv(J) @ J), atol=1e-10)
    assert np.sum(ft.range_share) == pytest.approx(m, abs=1e-10)
    assert np.sum(ft.null_share) == pytest.approx(n - m, abs=1e-10)
    assert np.all(ft.range_share >= -1e-15)
    assert np.all(ft.null_share >= 0.0)
    np.testing.assert_allclose(ft.relative_manipulability, brute_det_ratio(J), atol=1e-9)
    np.testing.assert_allclose(ft.relative_manipulability, np.sqrt(ft.null_share), atol=1e-15)


def test_null_share_accurate_when_tiny(rng):
    """N_f is computed from the null rows of V, so a tiny N_f keeps its relative accuracy."""
    m = 3
    B = rng.standard_normal((m, m))
    v = rng.standard_normal(m)
    J = np.column_stack([B, 2.0**-30 * v])
    ft = fault_tolerance(J)
    # The null vector of J is (-B^-1 eps v, 1), normalised.
    x = np.append(-np.linalg.solve(B, 2.0**-30 * v), 1.0)
    x /= np.linalg.norm(x)
    np.testing.assert_allclose(ft.null_share, x**2, rtol=1e-8)
    np.testing.assert_allclose(ft.relative_manipulability, np.abs(x), rtol=1e-8)


def test_shares_rank_deficient(rng):
    J = rng.standard_normal((3, 2)) @ rng.standard_normal((2, 6))
    ft = fault_tolerance(J)
    # Projector onto the (2-dimensional) row space.
    np.testing.assert_allclose(ft.range_share, np.diag(np.linalg.pinv(J) @ J), atol=1e-10)
    assert np.sum(ft.range_share) == pytest.approx(2.0, abs=1e-10)
    np.testing.assert_allclose(ft.range_share + ft.null_share, 1.0, atol=1e-12)
    assert np.all(ft.relative_manipulability == 0.0)


# --------------------------------------------------------------------------------------------
# multiple failures
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "m,n,k", [(1, 4, 2), (2, 5, 2), (2, 5, 3), (3, 7, 2), (3, 7, 3), (3, 7, 5)]
)
def test_multiple_failures_brute(rng, m, n, k):
    for _ in range(3):
        J = rng.standard_normal((m, n))
        ft = assert_matches_brute(J, k)
        subsets, ref = brute_locked(J, k)
        assert ft.failures == k
        assert len(ft.subsets) == math.comb(n, k)
        assert ft.worst_case == pytest.approx(np.min(ref), abs=1e-10 * ft.sigma[0])
        if n - k >= m:  # otherwise every subset ties at 0
            assert tuple(ft.critical_subset.tolist()) == subsets[int(np.argmin(ref))]
        assert ft.locked_sigma_min[ft.subsets.index(tuple(ft.critical_subset))] == ft.worst_case
        assert ft.ideal == pytest.approx(ideal_worst_case(m, n, k))


@pytest.mark.parametrize("m,n", [(2, 6), (3, 7), (1, 5)])
def test_more_failures_never_raise_the_worst_case(rng, m, n):
    for _ in range(5):
        J = rng.standard_normal((m, n)) * rng.uniform(0.1, 10.0, size=n)
        worst = [float(fault_tolerance(J, k).worst_case) for k in (1, 2, 3)]
        assert worst[0] >= worst[1] - 1e-12
        assert worst[1] >= worst[2] - 1e-12


def test_too_many_subsets(rng):
    J = rng.standard_normal((3, 10))
    assert math.comb(10, 3) == 120
    with pytest.raises(TooManySubsetsError, match="max_subsets"):
        fault_tolerance(J, 3, max_subsets=119)
    ft = fault_tolerance(J, 3, max_subsets=120)
    assert len(ft.subsets) == 120
    # Also for single failures: n subsets.
    with pytest.raises(TooManySubsetsError):
        fault_tolerance(J, 1, max_subsets=9)
    assert fault_tolerance(J, 1, max_subsets=10).locked_sigma_min.shape == (10,)
    # TooManySubsetsError is an input error.
    assert issubclass(TooManySubsetsError, InvalidInputError)


@pytest.mark.parametrize("k", [0, -1, 5, 6])
def test_bad_failures(rng, k):
    with pytest.raises(InvalidInputError):
        fault_tolerance(rng.standard_normal((2, 5)), k)


@pytest.mark.parametrize("k", [1.0, True, "1"])
def test_failures_not_integer(rng, k):
    with pytest.raises(InvalidInputError):
        fault_tolerance(rng.standard_normal((2, 5)), k)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_jacobian(rng, bad):
    J = rng.standard_normal((3, 5))
    J[1, 2] = bad
    with pytest.raises(InvalidInputError):
        fault_tolerance(J)
    Jb = rng.standard_normal((2, 3, 5))
    Jb[1, 0, 0] = bad
    with pytest.raises(InvalidInputError):
        fault_tolerance(Jb)


@pytest.mark.parametrize(
    "bad",
    [np.ones(4), 3.0, np.ones((0, 3)), np.ones((2, 0)), [["a", "b"], ["c", "d"]], [[1, 2], [3]]],
)
def test_bad_shapes(bad):
    with pytest.raises(InvalidInputError):
        fault_tolerance(bad)


def test_errors_are_ftarm_errors(rng):
    with pytest.raises(FtarmError):
        fault_tolerance(np.ones(3))
    with pytest.raises(ValueError):
        fault_tolerance(rng.standard_normal((2, 3)), 3)


def test_fewer_joints_than_task_dimensions(rng):
    """n < m: a rank-deficient arm; everything is 0 but nothing breaks."""
    J = rng.standard_normal((4, 3))
    ft = fault_tolerance(J)
    assert ft.sigma.shape == (4,)
    assert ft.sigma[-1] == 0.0
    assert np.all(ft.locked_sigma_min == 0.0)
    assert ft.ideal == 0.0
    assert ft.efficiency == 0.0
    assert_all_finite(ft)


# --------------------------------------------------------------------------------------------
# The bound sqrt((n - m) / n)
# --------------------------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(J=jacobians())
def test_bound_single_failure(J):
    m, n = J.shape
    ft = fault_tolerance(J)
    bound = math.sqrt((n - m) / n)
    assert ideal_worst_case(m, n) == pytest.approx(bound, rel=1e-15)
    assert ft.index <= bound + 1e-12
    assert np.min(ft.relative_manipulability) <= bound + 1e-12
    assert ft.efficiency <= 1.0 + 1e-11
    # The worst case is bounded by sigma_1 sqrt(N_f) joint by joint.
    assert np.all(ft.locked_sigma_min <= ft.sigma[0] * np.sqrt(ft.null_share) + 1e-12 * ft.sigma[0])


@settings(max_examples=100, deadline=None)
@given(J=jacobians(max_m=4, max_extra=5, min_extra=2), data=st.data())
def test_bound_multiple_failures(J, data):
    m, n = J.shape
    k = data.draw(st.integers(2, n - 1))
    ft = fault_tolerance(J, k)
    n_left = n - k + 1
    bound = math.sqrt((n_left - m) / n_left) if n_left > m else 0.0
    assert ideal_worst_case(m, n, k) == pytest.approx(bound, rel=1e-15, abs=0)
    assert ft.index <= bound + 1e-12


# --------------------------------------------------------------------------------------------
# Invariants
# --------------------------------------------------------------------------------------------


@settings(max_examples=120, deadline=None)
@given(J=jacobians(), seed=st.integers(0, 2**32 - 1))
def test_task_frame_rotation_invariance(J, seed):
    m, _ = J.shape
    Q = random_orthogonal(np.random.default_rng(seed), m)
    a, b = fault_tolerance(J), fault_tolerance(Q @ J)
    s1 = a.sigma[0]
    np.testing.assert_allclose(b.sigma, a.sigma, rtol=0, atol=1e-12 * s1)
    np.testing.assert_allclose(b.locked_sigma_min, a.locked_sigma_min, rtol=0, atol=1e-10 * s1)
    np.testing.assert_allclose(b.range_share, a.range_share, atol=1e-10)
    np.testing.assert_allclose(b.null_share, a.null_share, atol=1e-10)
    np.testing.assert_allclose(b.relative_manipulability, a.relative_manipulability, atol=1e-8)
    # The rotated worst directions are worst directions of the rotated arm.
    rotated = a.worst_direction @ Q.T
    for f in range(J.shape[1]):
        fJ = np.delete(Q @ J, f, axis=1)
        assert np.linalg.norm(fJ.T @ rotated[f]) == pytest.approx(
            b.locked_sigma_min[f], abs=1e-9 * s1
        )


@settings(max_examples=120, deadline=None)
@given(J=jacobians(), seed=st.integers(0, 2**32 - 1))
def test_column_permutation(J, seed):
    _, n = J.shape
    perm = np.random.default_rng(seed).permutation(n)
    a, b = fault_tolerance(J), fault_tolerance(J[:, perm])
    s1 = a.sigma[0]
    np.testing.assert_allclose(b.locked_sigma_min, a.locked_sigma_min[perm], atol=1e-10 * s1)
    np.testing.assert_allclose(b.range_share, a.range_share[perm], atol=1e-10)
    np.testing.assert_allclose(b.null_share, a.null_share[perm], atol=1e-10)
    assert b.worst_case == pytest.approx(a.worst_case, abs=1e-10 * s1)


@settings(max_examples=150, deadline=None)
@given(J=jacobians())
def test_interlacing(J):
    m, _ = J.shape
    ft = fault_tolerance(J)
    s = np.linalg.svd(J, compute_uv=False)
    assert np.all(ft.locked_sigma_min <= s[m - 1] + 1e-12 * s[0])
    assert np.all(ft.locked_sigma_min >= 0.0)
    assert np.all(ft.locked_share <= 1.0 + 1e-9)
    assert np.all(ft.locked_share >= 0.0)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(2, 6),
    extra=st.integers(1, 6),
    kind=st.sampled_from(["zero_col", "equal_rows", "parallel_cols", "low_rank", "tiny_row"]),
    log_scale=st.floats(-3.0, 3.0),
)
def test_rank_deficient_no_nan(seed, m, extra, kind, log_scale):
    rng = np.random.default_rng(seed)
    n = m + extra
    J = rng.standard_normal((m, n))
    if kind == "zero_col":
        J[:, rng.integers(n)] = 0.0
    elif kind == "equal_rows":
        J[m - 1] = J[0]
    elif kind == "parallel_cols":
        J[:, 1] = 2.5 * J[:, 0]
    elif kind == "low_rank":
        J = rng.standard_normal((m, m - 1)) @ rng.standard_normal((m - 1, n))
    else:
        J[m - 1] *= 1e-12
    J = J * 10.0**log_scale
    ft = fault_tolerance(J)
    assert_all_finite(ft)
    _, ref = brute_locked(J)
    np.testing.assert_allclose(ft.locked_sigma_min, ref, atol=1e-10 * ft.sigma[0])
    assert ft.index <= ideal_worst_case(m, n) + 1e-12
    json.dumps(ft.to_dict(), allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 6),
    extra=st.integers(0, 5),
    kind=st.sampled_from(["zero_col", "equal_rows", "low_rank", "tiny_row", "repeated"]),
    failures=st.integers(1, 2),
)
def test_shares_in_unit_interval_without_warnings(seed, m, extra, kind, failures):
    """Shares stay in [0, 1] and no RuntimeWarning is raised, singular or not."""
    import warnings

    rng = np.random.default_rng(seed)
    n = m + extra + failures
    J = rng.standard_normal((m, n))
    if kind == "zero_col":
        J[:, rng.integers(n)] = 0.0
    elif kind == "equal_rows" and m > 1:
        J[m - 1] = J[0]
    elif kind == "low_rank" and m > 1:
        J = rng.standard_normal((m, m - 1)) @ rng.standard_normal((m - 1, n))
    elif kind == "tiny_row":
        J[m - 1] *= 1e-14
    elif kind == "repeated":
        J = np.tile(J[:, :1], (1, n)) + 1e-15 * rng.standard_normal((m, n))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ft = fault_tolerance(J, failures)
        d = ft.to_dict()
    for key in ("range_share", "null_share", "locked_share", "relative_manipulability"):
        values = np.asarray(d[key])
        assert np.all((values >= 0.0) & (values <= 1.0)), key


def test_values_below_zero_rtol_are_exactly_zero():
    """A locked value of 1e-13 sigma_1 is reported as 0, at any scale."""
    from ftarm.measures.locked import ZERO_RTOL

    J = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1e-13]])
    _, ref = brute_locked(J)
    assert 0 < ref[1] < ZERO_RTOL  # SVD: locking joint 2 leaves sigma_2 = 1e-13
    for scale in (1e-100, 1.0, 1e100):
        ft = fault_tolerance(scale * J)
        assert ft.locked_sigma_min.tolist() == [0.0, 0.0, scale * 1.0]
        assert ft.worst_case == 0.0
        assert ft.locked_share.tolist() == [0.0, 0.0, 1.0]
        # N_f of joint 2 is ~1e-26: sqrt(N_f) ~ 1e-13 is below the tolerance too.
        assert ft.relative_manipulability[1] == 0.0
        assert ft.relative_manipulability[2] == pytest.approx(1.0)
    # Just above the tolerance, the value is kept.
    J[1, 2] = 1e-11
    assert fault_tolerance(J).locked_sigma_min[1] == pytest.approx(1e-11, rel=1e-6)


@pytest.mark.parametrize("failures", [1, 2])
def test_nearly_rank_deficient_jacobian_reports_zero_ratios(failures):
    """sigma_m of 4.5e-14 sigma_1 is rounding noise: sigma_m, the locked values, the shares of
    what is left and the relative manipulability are 0, and the shares are those of the
    numerical row space (they sum to the rank)."""
    rng = np.random.default_rng(3)
    U = random_orthogonal(rng, 3)
    V = random_orthogonal(rng, 5)
    J = U @ np.diag([2.0, 1.0, 4.5e-14]) @ V[:3]
    ft = fault_tolerance(J, failures)
    assert ft.sigma[-1] == 0.0
    assert ft.sigma[0] == pytest.approx(2.0)
    assert np.all(ft.locked_sigma_min == 0.0)
    assert np.all(ft.locked_share == 0.0)
    assert np.all(ft.relative_manipulability == 0.0)
    assert float(np.sum(ft.range_share)) == pytest.approx(2.0, abs=1e-9)
    np.testing.assert_allclose(ft.range_share, np.sum(V[:2] ** 2, axis=0), atol=1e-9)


def test_many_joints_no_nan(rng):
    for m, n in [(6, 100), (1, 100), (3, 60)]:
        J = rng.standard_normal((m, n))
        ft = fault_tolerance(J)
        assert_all_finite(ft)
        assert ft.locked_sigma_min.shape == (n,)
        _, ref = brute_locked(J)
        np.testing.assert_allclose(ft.locked_sigma_min, ref, atol=1e-10 * ft.sigma[0])
        assert ft.index <= ideal_worst_case(m, n) + 1e-12
    J = rng.standard_normal((6, 100))
    J[:, 10:20] = 0.0
    J[5] = J[4]
    assert_all_finite(fault_tolerance(J))


# --------------------------------------------------------------------------------------------
# ideal_worst_case
# --------------------------------------------------------------------------------------------


def test_ideal_worst_case_values():
    assert ideal_worst_case(2, 3) == pytest.approx(math.sqrt(1 / 3), rel=1e-15)
    assert ideal_worst_case(2, 4) == pytest.approx(math.sqrt(1 / 2), rel=1e-15)
    assert ideal_worst_case(3, 4) == pytest.approx(0.5, rel=1e-15)
    assert ideal_worst_case(6, 7) == pytest.approx(math.sqrt(1 / 7), rel=1e-15)
    assert ideal_worst_case(6, 6) == 0.0
    assert ideal_worst_case(6, 3) == 0.0
    # k failures: the single-failure bound of the arm with n - k + 1 joints.
    assert ideal_worst_case(2, 5, 2) == pytest.approx(math.sqrt(1 / 2), rel=1e-15)
    assert ideal_worst_case(3, 6, 3) == pytest.approx(0.5, rel=1e-15)
    assert ideal_worst_case(3, 7, 3) == pytest.approx(math.sqrt(2 / 5), rel=1e-15)
    assert ideal_worst_case(2, 4, 3) == 0.0
    assert ideal_worst_case(np.int64(2), np.int64(3)) == pytest.approx(math.sqrt(1 / 3))


@pytest.mark.parametrize(
    "args", [(0, 3), (2, 0), (-1, 3), (2, 3, 0), (2.0, 3), (True, 3), (2, 3, 1.5), ("2", 3)]
)
def test_ideal_worst_case_errors(args):
    with pytest.raises(InvalidInputError):
        ideal_worst_case(*args)


# --------------------------------------------------------------------------------------------
# to_dict
# --------------------------------------------------------------------------------------------


def test_to_dict_single(rng):
    J = rng.standard_normal((3, 5))
    ft = fault_tolerance(J)
    d = ft.to_dict()
    assert set(d) >= CONTRACT_KEYS
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert back["m"] == 3 and back["n"] == 5
    assert isinstance(back["critical_index"], int)
    assert back["critical_index"] == int(ft.critical_joint)
    assert back["critical_joint"] == str(int(ft.critical_joint) + 1)  # 1-based, no arm
    named = ft.to_dict(["a", "b", "c", "d", "e"])
    assert named["critical_joint"] == "abcde"[int(ft.critical_joint)]
    assert back["worst_case"] == float(ft.worst_case)
    np.testing.assert_array_equal(back["locked_sigma_min"], ft.locked_sigma_min)
    np.testing.assert_array_equal(back["sigma"], ft.sigma)
    assert len(back["range_share"]) == 5
    assert "subsets" not in back


def test_to_dict_batched_and_multiple(rng):
    ft = fault_tolerance(rng.standard_normal((2, 3, 6)), 2)
    d = json.loads(json.dumps(ft.to_dict(), allow_nan=False))
    assert set(d) >= CONTRACT_KEYS
    assert d["subsets"] == [list(s) for s in combinations(range(6), 2)]
    assert np.shape(d["critical_index"]) == (2, 2)
    assert np.shape(d["critical_joint"]) == (2,)
    assert all(isinstance(c, str) and c.count("+") == 1 for c in d["critical_joint"])
    assert np.shape(d["locked_sigma_min"]) == (2, 15)
    ft = fault_tolerance(rng.standard_normal((4, 2, 3)))
    d = json.loads(json.dumps(ft.to_dict(), allow_nan=False))
    assert np.shape(d["critical_joint"]) == (4,)
    assert np.shape(d["worst_case"]) == (4,)


def test_to_dict_degenerate_is_strict_json():
    for J in (np.zeros((3, 5)), np.hstack([np.eye(2), np.zeros((2, 1))]), np.ones((4, 2))):
        json.dumps(fault_tolerance(J).to_dict(), allow_nan=False)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("row_scale", [1e-6, 1e-7, 3e-8])
def test_worst_direction_near_singular(seed, row_scale):
    """A nearly singular healthy arm (sigma_m ~ 1e-7 sigma_1) still has well-defined worst
    directions: the smallest eigenvalue of fJ fJ^T is far from the next one, and one SVD of
    fJ finds u with ||fJ^T u|| = fsigma_m to ~1e-16 sigma_1."""
    J = np.random.default_rng(seed).standard_normal((3, 5))
    J[2] *= row_scale
    assert_worst_direction(J)


# --------------------------------------------------------------------------------------------
# Scale invariance: fault_tolerance(s * J) is s times fault_tolerance(J)
# --------------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    exponent=st.integers(-150, 150),
    shape=st.sampled_from([(2, 3), (3, 5), (6, 7)]),
    batch=st.sampled_from([1, 40]),  # single pose (direct SVDs) and a compiled batch
)
def test_measures_are_scale_invariant(seed: int, exponent: int, shape: tuple, batch: int) -> None:
    J = np.random.default_rng(seed).normal(size=(batch, *shape))
    s = 10.0**exponent
    a = fault_tolerance(J)
    b = fault_tolerance(s * J)
    np.testing.assert_allclose(b.worst_case / s, a.worst_case, rtol=1e-9)
    np.testing.assert_allclose(b.sigma / s, a.sigma, rtol=1e-9)
    np.testing.assert_allclose(b.locked_sigma_min / s, a.locked_sigma_min, rtol=1e-9)
    np.testing.assert_allclose(b.index, a.index, rtol=1e-9)
    np.testing.assert_array_equal(b.critical_subset, a.critical_subset)


@pytest.mark.parametrize("exponent", [-1074, -1050, -1030, 1000, 1020])
def test_powers_of_two_scale_exactly_down_to_denormals(exponent: int) -> None:
    """A power-of-two scale is exact, so the measures scale exactly, denormals included."""
    J = np.array([[np.sqrt(2 / 3), -np.sqrt(1 / 6), -np.sqrt(1 / 6)], [0.0, 0.5, -0.5]])
    J = np.round(J * 2**20) / 2**20  # 21 significant bits: exact even as denormals near 2^-1050
    if exponent == -1074:
        J = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])  # the smallest denormal itself
    a = fault_tolerance(J)
    b = fault_tolerance(np.ldexp(J, exponent))
    assert np.all(np.isfinite(b.sigma)) and float(b.worst_case) > 0
    # results that are denormals themselves carry only the bits a denormal has: half a unit
    # of the smallest denormal, 2^-1074, is the most they can be off
    tiny = 2.0**-1074
    np.testing.assert_allclose(b.sigma, np.ldexp(a.sigma, exponent), rtol=1e-12, atol=tiny)
    np.testing.assert_allclose(
        b.worst_case, np.ldexp(a.worst_case, exponent), rtol=1e-12, atol=tiny
    )
    assert float(b.index) == pytest.approx(float(a.index), rel=1e-12)


def test_complex_and_text_jacobians_are_refused() -> None:
    J = np.eye(2, 3)
    with pytest.raises(InvalidInputError, match="complex"):
        fault_tolerance(J + 1e-3j)
    with pytest.raises(InvalidInputError, match="complex"):
        fault_tolerance([[1 + 0j, 0, 0], [0, 1, 0]])
    with pytest.raises(InvalidInputError, match="numeric"):
        fault_tolerance(np.array([["1", "0", "0"], ["0", "1", "0"]]))


def test_overflowing_singular_values_are_refused() -> None:
    with pytest.raises(InvalidInputError, match="overflow"):
        fault_tolerance(np.full((2, 3), 1.5e308))


def test_locked_subsets_are_the_measures_own() -> None:
    """The check a map runs before any work is the one fault_tolerance runs: same subsets,
    same refusals."""
    from ftarm.exceptions import TooManySubsetsError
    from ftarm.measures.locked import locked_subsets

    J = np.random.default_rng(1).standard_normal((3, 6))
    for k in (1, 2, 3):
        assert locked_subsets(3, 6, k) == fault_tolerance(J, k).subsets
    for bad in (0, 6, 1.5, True):
        with pytest.raises(InvalidInputError, match="failures must be"):
            locked_subsets(3, 6, bad)  # type: ignore[arg-type]
    with pytest.raises(TooManySubsetsError, match="20 subsets"):
        locked_subsets(3, 6, 3, max_subsets=10)
