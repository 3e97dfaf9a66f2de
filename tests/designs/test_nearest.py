"""Tests of ftarm.designs.nearest: the ideal design nearest to an arm's normalised Jacobian.

References are independent of the solver: closed forms where the ideal set is a finite set
of rotation orbits (n = m + 1 and m = 1), and scipy's SLSQP on the plain formulation
(minimise ||W - N||^2 subject to W W^T = I and equal column norms) from random starts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftarm import InvalidInputError, fault_tolerance, givens_design, ideal_worst_case, load_arm
from ftarm.designs.nearest import NearestDesign, angles_or_none, nearest_ideal_design


def normalised(J: np.ndarray) -> np.ndarray:
    """(J J^T)^(-1/2) J, by an eigendecomposition (not the solver's SVD)."""
    w, V = np.linalg.eigh(J @ J.T)
    return (V / np.sqrt(w)) @ V.T @ J


def closed_form(J: np.ndarray) -> float:
    """Nearest distance for n = m + 1 (or m = 1): sqrt(2 - 2 ||v||_1 / sqrt(n)).

    For n = m + 1 the ideal designs are the rotations of the complements of the sign vectors
    s / sqrt(n); the distance to the complement of s is sqrt(2 - 2 |v . s| / sqrt(n)) for the
    unit null vector v, smallest at s = sign(v). For m = 1, the same with v the unit row.
    """
    m, n = J.shape
    if m == 1:
        v = J[0] / np.linalg.norm(J[0])
    else:
        assert n == m + 1
        v = np.linalg.svd(J)[2][-1]
    return math.sqrt(max(0.0, 2.0 - 2.0 * float(np.sum(np.abs(v))) / math.sqrt(n)))


def slsqp_nearest(J: np.ndarray, starts: int, seed: int = 1) -> float:
    """Best distance scipy's SLSQP finds from random starts (plain formulation)."""
    from scipy.optimize import minimize

    m, n = J.shape
    N = normalised(J).ravel()
    iu = np.triu_indices(m)

    def cons(x: np.ndarray) -> np.ndarray:
        W = x.reshape(m, n)
        G = W @ W.T - np.eye(m)
        return np.concatenate([G[iu], (W**2).sum(0)[:-1] - m / n])

    def cons_jac(x: np.ndarray) -> np.ndarray:
        W = x.reshape(m, n)
        rows = []
        for a, b in zip(*iu, strict=True):
            D = np.zeros((m, n))
            D[a] += W[b]
            D[b] += W[a]
            rows.append(D.ravel())
        for i in range(n - 1):
            D = np.zeros((m, n))
            D[:, i] = 2 * W[:, i]
            rows.append(D.ravel())
        return np.array(rows)

    rng = np.random.default_rng(seed)
    best = math.inf
    for _ in range(starts):
        res = minimize(
            lambda x: float(np.sum((x - N) ** 2)),
            rng.standard_normal(m * n) / math.sqrt(n),
            jac=lambda x: 2 * (x - N),
            method="SLSQP",
            constraints=[{"type": "eq", "fun": cons, "jac": cons_jac}],
            options={"maxiter": 300, "ftol": 1e-14},
        )
        if np.max(np.abs(cons(res.x))) < 1e-9:
            best = min(best, float(np.linalg.norm(res.x - N)))
    return best


def assert_ideal(d: NearestDesign) -> None:
    m, n = d.m, d.n
    W = d.jacobian
    np.testing.assert_allclose(W @ W.T, np.eye(m), atol=1e-12)
    np.testing.assert_allclose(np.sum(W**2, axis=0), m / n, atol=1e-12)
    np.testing.assert_allclose(d.vt @ d.vt.T, np.eye(n), atol=1e-12)
    np.testing.assert_array_equal(d.vt[:m], W)
    assert d.feasibility <= 1e-12
    assert float(fault_tolerance(W).worst_case) == pytest.approx(ideal_worst_case(m, n), abs=1e-10)
    assert d.distance == pytest.approx(float(np.linalg.norm(d.normalised - W)), abs=1e-14)
    # At the nearest design every column is within 90 degrees of the arm's own.
    angles = d.column_angle[~np.isnan(d.column_angle)]
    assert np.all((angles >= 0) & (angles <= math.pi / 2 + 1e-9))
    assert d.stationarity <= 1e-8
    assert d.start in {s.label for s in d.starts}
    assert d.distance == pytest.approx(min(s.distance for s in d.starts), abs=1e-12)


# --------------------------------------------------------------------------------------------
# The numbers: the Panda at its ready pose
# --------------------------------------------------------------------------------------------


def test_panda_ready_pose_task_is_the_closed_form() -> None:
    arm = load_arm("panda")
    J = arm.jacobian(arm.pose("ready"))
    d = nearest_ideal_design(J)
    assert_ideal(d)
    assert d.distance == pytest.approx(closed_form(J), abs=1e-12)
    assert d.distance == pytest.approx(0.746, abs=5e-4)
    # The paper's Givens sweeps from the arm's own V^T give an ideal design much farther away.
    _, _, Vt = np.linalg.svd(J)
    U = np.linalg.svd(J)[0]
    givens = U @ givens_design(6, 7, start=Vt).jacobian
    assert float(np.linalg.norm(d.normalised - givens)) == pytest.approx(1.93, abs=5e-3)
    assert math.degrees(float(np.nanmax(d.column_angle))) < 28.0


def test_panda_ready_position_task_against_slsqp() -> None:
    arm = load_arm("panda", task="position")
    J = arm.jacobian(arm.pose("ready"))
    d = nearest_ideal_design(J)
    assert_ideal(d)
    # Two starts: the first already ends at 0.897 (each start is seconds here, the zero column
    # of panda_joint7 slows SLSQP), the second guards a SciPy whose first start ends elsewhere.
    reference = slsqp_nearest(J, starts=2)
    assert reference == pytest.approx(0.897, abs=5e-4)
    assert d.distance <= reference + 1e-9  # as near as the independent search, or nearer
    assert d.distance >= 0.99 * reference
    # panda_joint7's axis passes through the TCP: a zero column with no angle.
    assert d.zero_columns == (6,)
    assert math.isnan(d.column_angle[6])
    assert angles_or_none(d.column_angle)[6] is None
    assert d.norm_ratio[6] == pytest.approx(0.0, abs=1e-10)
    notes = d.notes(arm.joint_names)
    assert len(notes) == 1 and "panda_joint7" in notes[0] and "undefined" in notes[0]


def test_normalised_form_is_the_polar_factor() -> None:
    arm = load_arm("panda")
    J = arm.jacobian(arm.pose("middle"))
    d = nearest_ideal_design(J)
    np.testing.assert_allclose(d.normalised, normalised(J), atol=1e-10)
    np.testing.assert_allclose(
        d.norm_ratio, np.linalg.norm(normalised(J), axis=0) / math.sqrt(6 / 7)
    )


# --------------------------------------------------------------------------------------------
# Closed forms and the independent search
# --------------------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 6), log_scale=st.floats(-3, 3))
def test_closed_form_one_degree_of_redundancy(seed, m, log_scale):
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((m, m + 1)) * np.exp(rng.uniform(-1, 1, m + 1)) * 10.0**log_scale
    d = nearest_ideal_design(J, random_starts=0)
    assert_ideal(d)
    assert d.distance == pytest.approx(closed_form(J), abs=1e-10)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 9))
def test_closed_form_one_task_dimension(seed, n):
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((1, n))
    d = nearest_ideal_design(J, random_starts=0)
    assert_ideal(d)
    assert d.distance == pytest.approx(closed_form(J), abs=1e-10)


@pytest.mark.parametrize("m,n,seed", [(2, 4, 0), (3, 5, 1), (2, 6, 2)])
def test_random_jacobians_against_slsqp(m, n, seed):
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((m, n)) * np.exp(rng.uniform(-1.5, 1.5, n))
    d = nearest_ideal_design(J)
    assert_ideal(d)
    assert d.distance <= slsqp_nearest(J, starts=6) + 1e-9


# --------------------------------------------------------------------------------------------
# Invariances and special cases
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 4), extra=st.integers(1, 4))
def test_invariant_under_task_rotation_scale_and_column_signs(seed, m, extra):
    """The ideal set is closed under W -> Q W and W -> W D: the distance does not change
    when the task frame rotates, the units change or a joint turns the other way."""
    rng = np.random.default_rng(seed)
    n = m + extra
    J = rng.standard_normal((m, n))
    Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    D = np.diag(rng.choice([-1.0, 1.0], n))
    a = nearest_ideal_design(J)
    b = nearest_ideal_design(3.7 * Q @ J @ D)
    assert b.distance == pytest.approx(a.distance, abs=1e-9)
    np.testing.assert_allclose(b.column_angle, a.column_angle, atol=1e-6)
    np.testing.assert_allclose(b.norm_ratio, a.norm_ratio, atol=1e-12)


def test_duality_with_the_null_space():
    """The row space of J and its complement are equally far from their ideal sets."""
    rng = np.random.default_rng(7)
    for m, n in [(2, 6), (3, 7), (4, 6)]:
        J = rng.standard_normal((m, n))
        Z = np.linalg.svd(J)[2][m:]
        assert nearest_ideal_design(Z).distance == pytest.approx(
            nearest_ideal_design(J).distance, abs=1e-9
        )


def test_ideal_arm_is_at_distance_zero():
    for m, n in [(2, 3), (3, 7), (6, 9)]:
        W = givens_design(m, n, seed=4).jacobian
        d = nearest_ideal_design(2.5 * W)
        assert d.distance == pytest.approx(0.0, abs=1e-10)
        np.testing.assert_allclose(d.jacobian, W, atol=1e-9)
        np.testing.assert_allclose(d.column_angle, 0.0, atol=1e-6)
        np.testing.assert_allclose(d.norm_ratio, 1.0, atol=1e-12)
    arm = load_arm("planar_3r_isotropic")
    d = nearest_ideal_design(arm.jacobian(arm.pose("isotropic")))
    assert d.distance < 1e-6


def test_rank_deficient_jacobian_gets_a_note():
    rng = np.random.default_rng(2)
    J = rng.standard_normal((3, 2)) @ rng.standard_normal((2, 6))
    d = nearest_ideal_design(J)
    assert d.rank == 2
    assert_ideal(d)
    assert any("rank 2" in note for note in d.notes())


@pytest.mark.parametrize(
    "J, words",
    [
        (np.zeros((2, 3)), "zero"),
        (np.ones((3, 3)), "m < n"),
        (np.ones((3, 2)), "m < n"),
        (np.array([[1.0, np.nan, 0.0]]), "finite"),
        (np.ones((2, 3, 4)), "(m, n)"),
    ],
)
def test_bad_input(J, words):
    with pytest.raises(InvalidInputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        nearest_ideal_design(J)
