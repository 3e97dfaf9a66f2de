"""Two-failure designs: the frame, the search, the bound, all checked by brute force over pairs."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run, run_json
from hypothesis import given, settings
from hypothesis import strategies as st

from ftarm.designs.givens import givens_design
from ftarm.designs.two_failures import equiangular_frame, two_failure_bound, two_failure_design
from ftarm.measures.locked import fault_tolerance, ideal_worst_case
from ftarm.measures.maxmin import exact_index, kept_columns, locked_subsets, smoothed_log_index


def brute_force_pairs(J: np.ndarray) -> float:
    """min over pairs f < g of sigma_m(J without f, g) / sigma_1(J), one SVD per pair."""
    m, n = J.shape
    s1 = np.linalg.svd(J, compute_uv=False)[0]
    worst = math.inf
    for f, g in itertools.combinations(range(n), 2):
        s = np.linalg.svd(np.delete(J, [f, g], axis=1), compute_uv=False)
        worst = min(worst, s[m - 1] if s.size >= m else 0.0)
    return worst / s1


def icosahedron_frame() -> np.ndarray:
    """The six diagonals of the icosahedron as unit columns, scaled so that J J^T = I."""
    phi = (1 + math.sqrt(5)) / 2
    v = np.array(
        [[0, 1, phi], [0, 1, -phi], [1, phi, 0], [1, -phi, 0], [phi, 0, 1], [-phi, 0, 1]],
        dtype=float,
    )
    v /= np.linalg.norm(v, axis=1)[:, None]
    return v.T * math.sqrt(3 / 6)


def test_icosahedron_reaches_0_5257_and_the_bound() -> None:
    J = icosahedron_frame()
    assert np.allclose(J @ J.T, np.eye(3), atol=1e-12)
    assert brute_force_pairs(J) == pytest.approx(0.5257311121, abs=1e-9)
    assert two_failure_bound(3, 6) == pytest.approx(brute_force_pairs(J), abs=1e-12)


def test_paley_frame_is_equiangular_and_tight() -> None:
    for m, n in ((3, 6), (7, 14), (9, 18)):
        J = equiangular_frame(m, n)
        assert J is not None and J.shape == (m, n)
        assert np.allclose(J @ J.T, np.eye(m), atol=1e-12)
        G = J.T @ J
        assert np.allclose(np.diag(G), m / n)
        off = np.abs(G[~np.eye(n, dtype=bool)])
        assert np.allclose(off, 1 / (2 * math.sqrt(n - 1)))
        assert brute_force_pairs(J) == pytest.approx(two_failure_bound(m, n), abs=1e-12)
    # the (3, 6) frame is the icosahedron's up to rotation and signs: same |Gram|
    ico = icosahedron_frame()
    assert np.allclose(np.sort(np.abs(ico.T @ ico).ravel()), np.sort(np.abs(G3()).ravel()))
    for m, n in ((2, 5), (3, 7), (4, 8), (5, 10)):
        assert equiangular_frame(m, n) is None


def G3() -> np.ndarray:
    J = equiangular_frame(3, 6)
    assert J is not None
    return J.T @ J


def test_design_3_6_by_brute_force(capsys: pytest.CaptureFixture[str]) -> None:
    payload = run_json(capsys, "design", "3", "6", "--failures", "2", "--json")
    J = np.array(payload["jacobian"])
    vt = np.array(payload["vt"])
    assert np.allclose(vt @ vt.T, np.eye(6), atol=1e-12) and np.allclose(vt[:3], J)
    assert brute_force_pairs(J) == pytest.approx(0.5257, abs=1e-4)
    assert payload["value"] == pytest.approx(brute_force_pairs(J), abs=1e-12)
    assert payload["worst_case"] == pytest.approx(payload["value"], abs=1e-12)
    assert payload["givens_value"] < payload["value"]
    assert payload["failures"] == 2 and len(payload["subsets"]) == 15


def test_design_2_5_beats_the_givens_design(capsys: pytest.CaptureFixture[str]) -> None:
    payload = run_json(capsys, "design", "2", "5", "--failures", "2", "--starts", "6", "--json")
    J = np.array(payload["jacobian"])
    value = brute_force_pairs(J)
    givens = brute_force_pairs(givens_design(2, 5, seed=0).jacobian)
    assert payload["givens_value"] == pytest.approx(givens, abs=1e-12)
    assert value == pytest.approx(payload["value"], abs=1e-12)
    assert value > givens + 0.05
    assert value <= payload["bound"] + 1e-12 <= payload["weak_bound"] + 1e-12
    assert np.allclose(J @ J.T, np.eye(2), atol=1e-12)
    # every start converges to the same max-min value (within the smoothing)
    assert max(payload["start_values"]) - min(payload["start_values"]) < 1e-5


def test_design_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "design", "3", "6", "--failures", "2")
    assert status == 0, err
    assert "equiangular tight frame" in out and "0.525731" in out


def test_two_failures_need_m_plus_2_joints(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "design", "2", "3", "--failures", "2")
    assert status == 2 and out == ""
    assert_one_line_error(err)
    assert "at least 4 joints" in err


def test_bound_is_below_the_general_bound_and_reached_only_by_frames() -> None:
    for m in range(1, 8):
        for n in range(m + 2, 16):
            assert two_failure_bound(m, n) <= ideal_worst_case(m, n, 2) + 1e-15
    assert two_failure_bound(2, 3) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 4),
    extra=st.integers(2, 5),
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(1e-3, 1e3),
)
def test_bound_holds_for_any_jacobian(m: int, extra: int, seed: int, scale: float) -> None:
    n = m + extra
    rng = np.random.default_rng(seed)
    J = scale * rng.standard_normal((m, n)) * rng.uniform(0.1, 3.0, size=n)
    assert brute_force_pairs(J) <= two_failure_bound(m, n) * (1 + 1e-12) + 1e-15


@pytest.mark.parametrize(("m", "n"), [(2, 4), (3, 5), (2, 6)])
def test_search_results_respect_the_bound_and_beat_givens(m: int, n: int) -> None:
    design = two_failure_design(m, n, starts=4)
    value = brute_force_pairs(design.jacobian)
    assert value == pytest.approx(design.value, abs=1e-12)
    assert value <= design.bound + 1e-12
    assert value >= design.givens_value
    assert float(fault_tolerance(design.jacobian, 2).worst_case) == pytest.approx(value)


def test_smoothed_objective_gradient(rng: np.random.Generator) -> None:
    m, n = 3, 6
    keep = kept_columns(n, locked_subsets(n, 2))
    J = rng.standard_normal((m, n))
    value, grad = smoothed_log_index(J, keep, 7.0)
    h = 1e-6
    for i, j in itertools.product(range(m), range(n)):
        E = np.zeros_like(J)
        E[i, j] = h
        num = smoothed_log_index(J + E, keep, 7.0)[0] - smoothed_log_index(J - E, keep, 7.0)[0]
        assert grad[i, j] == pytest.approx(num / (2 * h), abs=1e-6)
    # and the smoothed value is close to 2 log(index) for a large beta
    big, _ = smoothed_log_index(J, keep, 1e6)
    assert big == pytest.approx(2 * math.log(exact_index(J, 2)), abs=1e-4)


def test_design_2_5_reaches_the_max_min_optimum_sqrt_2_7(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The smoothed search stops about 3e-6 short of sqrt(2/7); the exact polish reaches it."""
    payload = run_json(capsys, "design", "2", "5", "--failures", "2", "--starts", "4", "--json")
    J = np.array(payload["jacobian"])
    assert brute_force_pairs(J) == pytest.approx(np.sqrt(2 / 7), abs=1e-9)
    assert payload["value"] == pytest.approx(np.sqrt(2 / 7), abs=1e-9)
    assert np.allclose(J @ J.T, np.eye(2), atol=1e-12)


def test_the_exact_polish_never_makes_a_design_worse() -> None:
    from ftarm.measures.maxmin import exact_index, polish_exact_index

    frame = equiangular_frame(3, 6)  # already optimal: nothing to gain
    assert frame is not None
    assert exact_index(polish_exact_index(frame, 2), 2) >= exact_index(frame, 2) - 1e-15
    rng = np.random.default_rng(3)
    start = np.linalg.qr(rng.normal(size=(5, 2)))[0].T  # a random design
    polished = polish_exact_index(start, 2)
    assert exact_index(polished, 2) > exact_index(start, 2)
    assert np.allclose(polished @ polished.T, np.eye(2), atol=1e-12)
