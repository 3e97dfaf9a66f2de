"""The compiled kernels against independent computations (Pinocchio, one SVD per column)."""

from __future__ import annotations

import numpy as np
import pytest

from ftarm._kernel import single_failure_measures
from ftarm.arm import load_arm
from ftarm.measures import _locked_svd
from ftarm.registry import robot_names


@pytest.mark.parametrize("name", robot_names())
def test_compiled_chain_jacobians_match_pinocchio(name: str) -> None:
    arm = load_arm(name)
    assert arm._chain is not None, "every registry arm is a revolute/prismatic chain"
    Q = arm.sample(256, seed=5)
    np.testing.assert_allclose(
        arm.spatial_jacobians(Q), arm._pinocchio_jacobians(Q), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize(("m", "n"), [(1, 2), (2, 3), (3, 7), (6, 7), (6, 8), (5, 30)])
def test_kernel_matches_one_svd_per_locked_column(m: int, n: int) -> None:
    rng = np.random.default_rng(m * 100 + n)
    J = rng.standard_normal((40, m, n)) * rng.uniform(1e-3, 1e3, size=(40, 1, 1))
    J[::4, :, 0] = 0.0  # a dead joint
    J[1::4, -1] *= 1e-9  # a nearly singular healthy arm
    J[2::4, :, 0] = J[2::4, :, n - 1]  # two identical joints
    sigma, locked, dirs, _, _ = single_failure_measures(np.ascontiguousarray(J))
    tol = max(m, n) * np.finfo(float).eps * sigma[:, 0]
    ref, _ = _locked_svd(J, tuple((f,) for f in range(n)), tol)
    np.testing.assert_allclose(locked, ref, rtol=0, atol=1e-10 * sigma[:, :1].max())
    assert np.all(np.abs(np.linalg.norm(dirs, axis=-1) - 1) < 1e-12)
    for b in range(len(J)):
        for f in range(n):
            fJ = np.delete(J[b], f, axis=1)
            assert np.linalg.norm(fJ.T @ dirs[b, f]) == pytest.approx(
                locked[b, f], abs=1e-9 * sigma[b, 0]
            )
