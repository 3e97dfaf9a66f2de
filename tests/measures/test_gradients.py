"""Tests of ftarm.measures.gradients: analytic gradients of the fault-tolerance measures.

References are computed here from scratch: the locked dexterity by one SVD of J with the
subset's columns removed, the largest singular value by an SVD of J, the relative
manipulability by determinants, and every gradient by central finite differences of those.
Two kinds of J(q): registry arms (derivatives from :meth:`Arm.jacobian_derivatives`) and
smooth random matrix functions ``J(q) = A0 + sum_j q_j A_j``, whose derivatives are exactly
``A_j``. Gradients are only compared where the measure is differentiable: the singular value
is simple (gap above 1e-3) and above 1e-3.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import combinations

import numpy as np
import pytest

from ftarm.arm.arm import Arm, load_arm
from ftarm.measures.gradients import (
    locked_sigma_gradients,
    relative_manipulability_gradients,
    sigma_max_gradient,
)
from ftarm.measures.locked import fault_tolerance

H = 1e-6
REL_TOL = 1e-6
GAP = 1e-3

Jfun = Callable[[np.ndarray], np.ndarray]


# --------------------------------------------------------------------------------------------
# Independent references
# --------------------------------------------------------------------------------------------


def locked_values(J: np.ndarray, subsets: list[tuple[int, ...]]) -> np.ndarray:
    m, n = J.shape
    return np.array(
        [
            np.linalg.svd(np.delete(J, list(s), axis=1), compute_uv=False)[m - 1]
            if n - len(s) >= m
            else 0.0
            for s in subsets
        ]
    )


def locked_is_simple(J: np.ndarray, sub: tuple[int, ...]) -> bool:
    m, n = J.shape
    if n - len(sub) < m:
        return False
    s = np.linalg.svd(np.delete(J, list(sub), axis=1), compute_uv=False)
    if s[m - 1] <= GAP:
        return False
    return m == 1 or s[m - 2] - s[m - 1] > GAP


def relative_manipulability(J: np.ndarray) -> np.ndarray:
    full = np.linalg.det(J @ J.T)
    out = []
    for f in range(J.shape[1]):
        fJ = np.delete(J, f, axis=1)
        out.append(np.sqrt(max(np.linalg.det(fJ @ fJ.T), 0.0) / full))
    return np.array(out)


def fd_gradient(fun: Callable[[np.ndarray], np.ndarray], q: np.ndarray, h: float = H) -> np.ndarray:
    """Central differences: out[..., j] = d fun / d q_j."""
    cols = []
    for j in range(q.size):
        e = np.zeros(q.size)
        e[j] = h
        cols.append((np.asarray(fun(q + e)) - np.asarray(fun(q - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def affine_family(m: int, n: int, seed: int) -> tuple[Jfun, np.ndarray, np.ndarray]:
    """J(q) = A0 + sum_j q_j A_j, its exact derivatives (n, m, n) and a random q."""
    rng = np.random.default_rng(seed)
    A0 = rng.standard_normal((m, n))
    A = 0.5 * rng.standard_normal((n, m, n))
    q = rng.uniform(-1.0, 1.0, n)

    def J(x: np.ndarray) -> np.ndarray:
        return A0 + np.einsum("j,jab->ab", x, A)

    return J, A, q


ARMS = [("panda", "pose"), ("ur5", "position"), ("planar_4r", None), ("spatial_4r", None)]
SIZES = [(2, 3), (2, 4), (3, 5), (3, 6), (6, 7), (6, 8)]


def arm_cases() -> list[tuple[str, str | None, int]]:
    return [(name, task, seed) for name, task in ARMS for seed in (1, 2, 3)]


def _check_locked(J_of_q: Jfun, dJ: np.ndarray, q: np.ndarray, failures: int) -> int:
    """Compare locked_sigma_gradients with FD at q; return how many subsets were compared."""
    J = J_of_q(q)
    _m, n = J.shape
    ft = fault_tolerance(J, failures)
    subsets = list(combinations(range(n), failures))
    assert list(ft.subsets) == subsets
    ref_vals = locked_values(J, subsets)
    np.testing.assert_allclose(ft.locked_sigma_min, ref_vals, rtol=1e-9, atol=1e-12)
    G = locked_sigma_gradients(J, dJ, ft)
    assert G.shape == (len(subsets), n)
    G_fd = fd_gradient(lambda x: locked_values(J_of_q(x), subsets), q)
    G_fd_ft = fd_gradient(lambda x: fault_tolerance(J_of_q(x), failures).locked_sigma_min, q)
    compared = 0
    for s, sub in enumerate(subsets):
        if not locked_is_simple(J, sub):
            continue
        scale = max(1.0, float(np.max(np.abs(G_fd[s]))))
        err = float(np.max(np.abs(G[s] - G_fd[s])))
        assert err < REL_TOL * scale, f"subset {sub}: analytic {G[s]} vs FD {G_fd[s]}"
        np.testing.assert_allclose(G_fd_ft[s], G_fd[s], rtol=0, atol=1e-5 * scale)
        compared += 1
    return compared


def _check_sigma_max(J_of_q: Jfun, dJ: np.ndarray, q: np.ndarray) -> bool:
    J = J_of_q(q)
    s = np.linalg.svd(J, compute_uv=False)
    if s.size > 1 and s[0] - s[1] <= GAP:
        return False
    g = sigma_max_gradient(J, dJ)
    g_fd = fd_gradient(lambda x: np.linalg.svd(J_of_q(x), compute_uv=False)[0], q)
    scale = max(1.0, float(np.max(np.abs(g_fd))))
    assert float(np.max(np.abs(g - g_fd))) < REL_TOL * scale, f"{g} vs {g_fd}"
    return True


def _check_relative(J_of_q: Jfun, dJ: np.ndarray, q: np.ndarray) -> None:
    J = J_of_q(q)
    vals, grad = relative_manipulability_gradients(J, dJ)
    ref = relative_manipulability(J)
    np.testing.assert_allclose(vals, ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(
        vals, fault_tolerance(J).relative_manipulability, rtol=1e-10, atol=1e-12
    )
    g_fd = fd_gradient(lambda x: relative_manipulability(J_of_q(x)), q)
    for f in range(J.shape[1]):
        if ref[f] <= GAP:
            continue
        scale = max(1.0, float(np.max(np.abs(g_fd[f]))))
        err = float(np.max(np.abs(grad[f] - g_fd[f])))
        assert err < REL_TOL * scale, f"joint {f}: analytic {grad[f]} vs FD {g_fd[f]}"


# --------------------------------------------------------------------------------------------
# Random smooth matrix functions
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("m", "n"), SIZES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_locked_sigma_gradients_affine(m: int, n: int, seed: int) -> None:
    J, A, q = affine_family(m, n, 100 * m + 10 * n + seed)
    assert _check_locked(J, A, q, 1) >= 1


@pytest.mark.parametrize(("m", "n"), [(2, 4), (3, 5), (3, 6), (6, 8)])
@pytest.mark.parametrize("seed", [0, 1])
def test_locked_sigma_gradients_affine_two_failures(m: int, n: int, seed: int) -> None:
    J, A, q = affine_family(m, n, 7000 + 100 * m + 10 * n + seed)
    assert _check_locked(J, A, q, 2) >= 1


@pytest.mark.parametrize(("m", "n"), SIZES)
def test_sigma_max_gradient_affine(m: int, n: int) -> None:
    compared = 0
    for seed in range(3):
        J, A, q = affine_family(m, n, 500 + 10 * m + n + seed)
        compared += _check_sigma_max(J, A, q)
    assert compared >= 1


@pytest.mark.parametrize(("m", "n"), SIZES)
@pytest.mark.parametrize("seed", [0, 1])
def test_relative_manipulability_gradients_affine(m: int, n: int, seed: int) -> None:
    J, A, q = affine_family(m, n, 900 + 10 * m + n + seed)
    _check_relative(J, A, q)


def test_affine_derivatives_are_exact() -> None:
    """The family's stated derivatives are those of J(q) (guards the reference itself)."""
    J, A, q = affine_family(3, 5, 4)
    np.testing.assert_allclose(fd_gradient(J, q), np.moveaxis(A, 0, -1), atol=1e-8)


# --------------------------------------------------------------------------------------------
# Registry arms
# --------------------------------------------------------------------------------------------


def _arm(name: str, task: str | None) -> Arm:
    return load_arm(name, task=task) if task else load_arm(name)


@pytest.mark.parametrize(("name", "task", "seed"), arm_cases())
def test_locked_sigma_gradients_arm(name: str, task: str | None, seed: int) -> None:
    arm = _arm(name, task)
    q = np.random.default_rng(seed).uniform(arm.lower, arm.upper)
    _J, dJ = arm.jacobian_derivatives(q)
    assert _check_locked(arm.jacobian, dJ, q, 1) >= 1


@pytest.mark.parametrize(
    ("name", "task"), [("panda", "position"), ("ur5", "position"), ("planar_4r", None)]
)
def test_locked_sigma_gradients_arm_two_failures(name: str, task: str | None) -> None:
    arm = _arm(name, task)
    compared = 0
    for seed in (11, 12):
        q = np.random.default_rng(seed).uniform(arm.lower, arm.upper)
        _, dJ = arm.jacobian_derivatives(q)
        compared += _check_locked(arm.jacobian, dJ, q, 2)
    assert compared >= 1


@pytest.mark.parametrize(("name", "task", "seed"), arm_cases())
def test_sigma_max_gradient_arm(name: str, task: str | None, seed: int) -> None:
    arm = _arm(name, task)
    q = np.random.default_rng(50 + seed).uniform(arm.lower, arm.upper)
    _, dJ = arm.jacobian_derivatives(q)
    J = arm.jacobian(q)
    s = np.linalg.svd(J, compute_uv=False)
    if s[0] - s[1] > GAP:
        assert _check_sigma_max(arm.jacobian, dJ, q)
    else:  # repeated: any q nearby with a gap will do, keep the test meaningful
        q = np.random.default_rng(60 + seed).uniform(arm.lower, arm.upper)
        _, dJ = arm.jacobian_derivatives(q)
        assert _check_sigma_max(arm.jacobian, dJ, q)


@pytest.mark.parametrize(("name", "task", "seed"), arm_cases())
def test_relative_manipulability_gradients_arm(name: str, task: str | None, seed: int) -> None:
    arm = _arm(name, task)
    q = np.random.default_rng(80 + seed).uniform(arm.lower, arm.upper)
    _, dJ = arm.jacobian_derivatives(q)
    _check_relative(arm.jacobian, dJ, q)


def test_relative_manipulability_gradients_sum_to_zero() -> None:
    """sum_f N_f = n - m at every full-rank pose, so sum_f d N_f / dq_j = 0."""
    arm = load_arm("spatial_4r")
    q = np.random.default_rng(3).uniform(arm.lower, arm.upper)
    J, dJ = arm.jacobian_derivatives(q)
    vals, grad = relative_manipulability_gradients(J, dJ)
    assert np.sum(vals**2) == pytest.approx(arm.n - arm.m, abs=1e-12)
    dN = 2.0 * vals[:, None] * grad
    np.testing.assert_allclose(dN.sum(axis=0), 0.0, atol=1e-10)


def test_locked_sigma_gradients_zero_where_too_few_columns_are_left() -> None:
    """6 x 7 with two joints locked leaves 5 columns: every value is 0, so is its gradient."""
    arm = load_arm("panda")
    q = arm.pose("ready") + 0.1
    J, dJ = arm.jacobian_derivatives(q)
    ft = fault_tolerance(J, 2)
    np.testing.assert_array_equal(ft.locked_sigma_min, 0.0)
    G = locked_sigma_gradients(J, dJ, ft)
    assert G.shape == (21, 7)
    np.testing.assert_array_equal(G, 0.0)


def test_locked_sigma_gradients_refuse_measures_without_directions() -> None:
    """The gradients follow the worst directions: measures taken without them are refused
    in one line naming the way out, not a failure inside NumPy."""
    from ftarm.exceptions import InvalidInputError

    arm = load_arm("panda")
    J, dJ = arm.jacobian_derivatives(arm.pose("ready") + 0.1)
    with pytest.raises(InvalidInputError, match=r"directions=False.*fault_tolerance\(J\)"):
        locked_sigma_gradients(J, dJ, fault_tolerance(J, directions=False))
