"""Tests of ftarm.designs.paper: Section IV of the seed paper reproduced, and its errata.

The values the paper states are written here literally; the module's matrices are measured
here with fault_tolerance and with one SVD per locked joint.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ftarm import fault_tolerance, ideal_worst_case, paper

R = math.sqrt

# The worst-case dexterity Section IV states for each example, and (m, n).
STATED = {
    "16": (2, 3, R(1 / 3)),
    "20": (2, 4, R(1 / 2)),
    "22": (2, 4, R(1 / 2)),
    "23": (3, 4, 0.5),
}


def brute_locked(J: np.ndarray) -> np.ndarray:
    m, n = J.shape
    return np.array(
        [np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[m - 1] for f in range(n)]
    )


def orthogonality_error(vt: np.ndarray) -> float:
    return float(np.max(np.abs(vt @ vt.T - np.eye(vt.shape[0]))))


# --------------------------------------------------------------------------------------------
# The examples reproduced here
# --------------------------------------------------------------------------------------------


def test_eq16_to_18():
    vt = paper.eq16_vt()
    assert vt.shape == (3, 3)
    J = vt[:2]
    ft = fault_tolerance(J)
    np.testing.assert_allclose(ft.locked_sigma_min, [R(1 / 3)] * 3, atol=1e-12)
    np.testing.assert_allclose(brute_locked(J), [R(1 / 3)] * 3, atol=1e-12)
    assert float(ft.worst_case) == pytest.approx(0.5773502691896257, abs=1e-12)
    # The printed entries of eq. (16).
    np.testing.assert_allclose(
        J, [[R(2 / 3), -R(1 / 6), -R(1 / 6)], [0.0, R(1 / 2), -R(1 / 2)]], atol=1e-15
    )
    # Eq. (19): the worst direction after locking joint f is j_f / ||j_f||.
    np.testing.assert_allclose(ft.worst_direction, (J / np.linalg.norm(J, axis=0)).T, atol=1e-10)


def test_eq17_null_vector():
    vt = paper.eq16_vt()
    null = np.array([R(1 / 3)] * 3)
    np.testing.assert_allclose(vt[2], null, atol=1e-15)
    np.testing.assert_allclose(vt[:2] @ null, 0.0, atol=1e-15)
    np.testing.assert_allclose(fault_tolerance(vt[:2]).null_share, 1 / 3, atol=1e-12)


def test_eq20_21():
    J = paper.eq20_vt()[:2]
    ft = fault_tolerance(J)
    np.testing.assert_allclose(ft.locked_sigma_min, [R(1 / 2)] * 4, atol=1e-12)
    np.testing.assert_allclose(brute_locked(J), [R(1 / 2)] * 4, atol=1e-12)
    np.testing.assert_allclose(ft.sigma, [1.0, 1.0], atol=1e-12)


@pytest.mark.parametrize(
    "alpha", [0.0, math.pi / 6, math.pi / 4, math.pi / 3, 1.0, 2.5, -0.7, math.pi, 5.0]
)
def test_eq22_family(alpha):
    vt = paper.eq22_vt(alpha)
    assert orthogonality_error(vt) <= 1e-12
    J = vt[:2]
    ft = fault_tolerance(J)
    np.testing.assert_allclose(ft.locked_sigma_min, [R(1 / 2)] * 4, atol=1e-12)
    np.testing.assert_allclose(brute_locked(J), [R(1 / 2)] * 4, atol=1e-12)
    np.testing.assert_allclose(np.sum(J**2, axis=0), 0.5, atol=1e-12)


def test_eq22_at_zero_matches_eq20_column_norms():
    a = np.linalg.norm(paper.eq22_vt(0.0)[:2], axis=0)
    b = np.linalg.norm(paper.eq20_vt()[:2], axis=0)
    np.testing.assert_allclose(a, b, atol=1e-15)
    np.testing.assert_allclose(a, R(1 / 2), atol=1e-15)


def test_eq23_24():
    vt = paper.eq23_vt()
    J = vt[:3]
    ft = fault_tolerance(J)
    np.testing.assert_allclose(ft.locked_sigma_min, [0.5] * 4, atol=1e-12)
    np.testing.assert_allclose(brute_locked(J), [0.5] * 4, atol=1e-12)
    assert orthogonality_error(vt) <= 1e-12
    np.testing.assert_allclose(J @ np.full(4, 0.5), 0.0, atol=1e-15)


def test_corrected_matrices_are_orthogonal():
    assert orthogonality_error(paper.eq16_vt()) <= 1e-12
    assert orthogonality_error(paper.eq20_vt()) <= 1e-12
    assert orthogonality_error(paper.eq23_vt()) <= 1e-12
    for alpha in np.linspace(-3, 3, 13):
        assert orthogonality_error(paper.eq22_vt(float(alpha))) <= 1e-12


def test_printed_matrices_are_not_orthogonal():
    bad20 = paper.eq20_vt(printed=True)
    assert orthogonality_error(bad20) > 0.1
    # Row 3 as printed is minus row 1.
    np.testing.assert_allclose(bad20[2], -bad20[0], atol=1e-15)
    assert np.linalg.matrix_rank(bad20) == 3
    bad22 = paper.eq22_vt(math.pi / 3, printed=True)
    assert orthogonality_error(bad22) > 0.1
    # The printed rows have squared norm 3/2 - cos^2(alpha) / 2.
    np.testing.assert_allclose(
        np.sum(bad22**2, axis=1), 1.5 - math.cos(math.pi / 3) ** 2 / 2, atol=1e-12
    )
    # At alpha = 0 the missing factor does not matter.
    np.testing.assert_allclose(paper.eq22_vt(0.0, printed=True), paper.eq22_vt(0.0), atol=1e-15)


# --------------------------------------------------------------------------------------------
# paper.examples()
# --------------------------------------------------------------------------------------------


def test_examples_all_ok():
    examples = paper.examples()
    assert len(examples) >= 4
    assert all(e.ok for e in examples)
    seen = set()
    for e in examples:
        key = e.equation.split("-")[0]
        seen.add(key)
        m, n, stated = STATED[key]
        assert (e.m, e.n) == (m, n)
        assert e.stated == pytest.approx(stated, abs=1e-15)
        assert len(e.computed) == n
        np.testing.assert_allclose(e.computed, stated, atol=1e-12)
        assert e.orthogonality_error <= 1e-12
        assert e.ideal == pytest.approx(stated, abs=1e-12)
        assert e.givens_worst_case == pytest.approx(stated, abs=1e-12)
        d = json.loads(json.dumps(e.to_dict(), allow_nan=False))
        assert {"equation", "m", "n", "stated", "computed", "ok"} <= set(d)
        assert d["ok"] is True
    assert seen == set(STATED)
    assert sum(e.equation == "22" for e in examples) >= 3


def test_example_ok_detects_a_mismatch():
    e = paper.examples()[0]
    wrong = paper.Example(
        equation=e.equation,
        label=e.label,
        m=e.m,
        n=e.n,
        stated=e.stated + 1e-6,
        computed=e.computed,
        orthogonality_error=e.orthogonality_error,
        ideal=e.ideal,
        givens_worst_case=e.givens_worst_case,
    )
    assert not wrong.ok
    failing_extra = paper.Example(
        equation=e.equation,
        label=e.label,
        m=e.m,
        n=e.n,
        stated=e.stated,
        computed=e.computed,
        orthogonality_error=e.orthogonality_error,
        ideal=e.ideal,
        givens_worst_case=e.givens_worst_case,
        extra={"something_ok": False},
    )
    assert not failing_extra.ok


# --------------------------------------------------------------------------------------------
# errata
# --------------------------------------------------------------------------------------------


def test_errata_hold():
    errata = paper.errata()
    assert all(entry["holds"] is True for entry in errata)
    numeric = [e for e in errata if isinstance(e["printed_value"], float)]
    assert len(numeric) >= 4
    for entry in errata:
        assert {"equation", "printed", "corrected", "check", "holds"} <= set(entry)
    equations = {e["equation"] for e in errata}
    assert {"13", "20", "22", "25"} <= equations
    json.dumps(errata, allow_nan=False)
    for e in numeric:
        # The printed form is visibly wrong, the corrected one right.
        assert e["printed_value"] > 1e-3
        assert e["corrected_value"] <= 1e-12


def test_eq25_printed_bound_contradicts_the_examples():
    optima = {(2, 3): R(1 / 3), (2, 4): R(1 / 2), (3, 4): 0.5}
    for (m, n), value in optima.items():
        printed = R((n - m) / m)
        corrected = R((n - m) / n)
        assert abs(printed - value) > 0.05
        assert corrected == pytest.approx(value, abs=1e-15)
        assert ideal_worst_case(m, n) == pytest.approx(value, abs=1e-15)


def test_bound_table():
    rows = paper.bound_table(6)
    assert len(rows) == sum(n - 1 for n in range(2, 7))
    assert {(r["m"], r["n"]) for r in rows} == {(m, n) for n in range(2, 7) for m in range(1, n)}
    for r in rows:
        expected = R((r["n"] - r["m"]) / r["n"])
        assert r["ideal"] == pytest.approx(expected, abs=1e-15)
        assert r["givens_worst_case"] == pytest.approx(expected, abs=1e-12)
        assert r["sweeps"] >= 2
