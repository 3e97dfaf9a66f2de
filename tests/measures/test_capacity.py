"""The velocity zonotope: vertices as pycapacity finds them, the inradius in closed form and
by LP."""

from __future__ import annotations

import numpy as np
import pycapacity.robot as pycapacity_robot
import pytest
from scipy.optimize import linprog

from ftarm.exceptions import InvalidInputError
from ftarm.measures.capacity import velocity_zonotope, zonotope_inradius


def _rows(points: np.ndarray) -> list[tuple[float, ...]]:
    return sorted(map(tuple, np.unique(np.round(points, 8), axis=0)))


@pytest.mark.parametrize(
    ("m", "n", "seed"), [(2, 2, 0), (2, 3, 1), (3, 4, 2), (3, 7, 3), (6, 7, 4)]
)
def test_vertices_are_pycapacitys(m: int, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(m, n))
    v = rng.uniform(0.5, 2.0, size=n)
    ours = velocity_zonotope(J, v)
    theirs = pycapacity_robot.velocity_polytope(J, v, -v)
    assert _rows(ours.vertices) == _rows(theirs.vertices.T)
    # pycapacity's half-spaces give the same inradius (distance to the nearest facet).
    H, d = np.asarray(theirs.H), np.asarray(theirs.d).ravel()
    assert ours.inradius == pytest.approx(float((d / np.linalg.norm(H, axis=1)).min()), rel=1e-9)


def test_parallelogram_inradius_in_closed_form() -> None:
    # A planar 2R's zonotope is a parallelogram with sides 2 g1 and 2 g2: the distance from its
    # centre to a side is its area over the side's length, halved twice.
    J = np.array([[-0.7, -0.2], [1.1, 0.4]])
    v = np.array([1.5, 3.0])
    g1, g2 = J[:, 0] * v[0], J[:, 1] * v[1]
    area_over_4 = abs(g1[0] * g2[1] - g1[1] * g2[0])
    expected = area_over_4 / max(np.linalg.norm(g1), np.linalg.norm(g2))
    assert zonotope_inradius(J, v) == pytest.approx(expected, rel=1e-12)


def _radial(J: np.ndarray, v: np.ndarray, u: np.ndarray) -> float:
    """Largest t with t u = J qdot, |qdot_i| <= v_i (an LP)."""
    n = J.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.hstack([J, -u[:, None]])
    bounds = [(-x, x) for x in v] + [(0, None)]
    res = linprog(c, A_eq=A_eq, b_eq=np.zeros(J.shape[0]), bounds=bounds, method="highs")
    assert res.status == 0
    return float(res.x[-1])


def test_inradius_agrees_with_an_lp_on_the_panda() -> None:
    import ftarm

    arm = ftarm.load_arm("panda")
    rng = np.random.default_rng(5)
    v = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
    for q in arm.sample(3, seed=1):
        J = arm.spatial_jacobian(q)[:3]
        Z = velocity_zonotope(J, v)
        nearest = Z.normals[int(np.argmin(Z.offsets))]
        # Along the nearest facet's normal the boundary is exactly the inradius away ...
        assert _radial(J, v, nearest) == pytest.approx(Z.inradius, rel=1e-7)
        # ... and no direction comes closer.
        for u in rng.normal(size=(60, 3)):
            assert _radial(J, v, u / np.linalg.norm(u)) >= Z.inradius * (1 - 1e-7)
        assert Z.contains(0.999 * Z.inradius * nearest)
        assert not Z.contains(1.001 * Z.inradius * nearest)


def test_flat_zonotope_has_no_inradius() -> None:
    J = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    assert zonotope_inradius(J, [1, 1, 1]) == 0.0
    Z = velocity_zonotope(J, [1, 1, 1])
    assert Z.vertices.shape == (0, 2) and Z.inradius == 0.0 and not Z.contains([0, 0])
    # A zero limit drops its generator: as if the joint were locked.
    J2 = np.array([[1.0, 0.0, 0.3], [0.0, 1.0, 0.2]])
    assert zonotope_inradius(J2, [1, 1, 0]) == pytest.approx(zonotope_inradius(J2[:, :2], [1, 1]))


def test_one_row() -> None:
    assert zonotope_inradius([[1.0, -2.0, 0.5]], [1.0, 1.0, 2.0]) == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("J", "v"),
    [
        (np.ones((2, 2)), [1.0]),
        (np.ones(3), [1.0, 1.0, 1.0]),
        (np.ones((2, 2)), [1.0, -1.0]),
        (np.array([[np.nan, 1.0], [0, 1]]), [1.0, 1.0]),
    ],
)
def test_bad_input(J: np.ndarray, v: list[float]) -> None:
    with pytest.raises(InvalidInputError):
        zonotope_inradius(J, v)


def test_too_many_joints_for_vertices() -> None:
    with pytest.raises(InvalidInputError, match="at most 16"):
        velocity_zonotope(np.ones((2, 17)), np.ones(17))


@pytest.mark.parametrize("rows", [1, 2, 3])
@pytest.mark.parametrize("alpha", [0.0, 0.3, 1.0])
def test_slowed_inradii_gradients_are_central_differences(rows: int, alpha: float) -> None:
    from ftarm.measures.capacity import slowed_inradii, slowed_inradii_gradients

    rng = np.random.default_rng(rows * 10 + int(10 * alpha))
    n = 6
    J = rng.normal(size=(rows, n))
    v = rng.uniform(0.5, 2.0, size=n)
    dJ = rng.normal(size=(4, rows, n))
    values, grad = slowed_inradii_gradients(J, dJ, v, alpha)
    np.testing.assert_allclose(values, slowed_inradii(J, v, alpha), rtol=1e-14)
    assert grad.shape == (n, 4)
    h = 1e-6
    for k in range(4):
        up = slowed_inradii(J + h * dJ[k], v, alpha)
        down = slowed_inradii(J - h * dJ[k], v, alpha)
        np.testing.assert_allclose(grad[:, k], (up - down) / (2 * h), atol=1e-7, rtol=1e-6)
