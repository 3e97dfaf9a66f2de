"""The compiled kernels against independent computations (Pinocchio, one SVD per column).

The kernels' inline helpers are tested alone too: numba compiles each on its own when it is
called from Python.
"""

from __future__ import annotations

import numpy as np
import pytest

from ftarm._kernels import (
    BATCH,
    KERNELS,
    SMALL_BATCH,
    compile_estimate,
    kernels_cached,
    missing_kernels,
    warm_up,
)
from ftarm._kernels import chain as chain_k
from ftarm._kernels import svd as svd_k
from ftarm._kernels.svd import single_failure_measures
from ftarm.arm.arm import load_arm
from ftarm.arm.registry import robot_names
from ftarm.measures.locked import fault_tolerance, locked_svd

EPS = np.finfo(float).eps


@pytest.mark.parametrize("name", robot_names())
def test_compiled_chain_jacobians_match_pinocchio(name: str) -> None:
    arm = load_arm(name)
    assert arm._chain is not None, "every registry arm is a revolute/prismatic chain"
    Q = arm.sample(256, seed=5)
    np.testing.assert_allclose(
        arm.spatial_jacobians(Q), arm._pinocchio_jacobians(Q), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize(
    ("m", "n"), [(1, 2), (2, 3), (3, 7), (6, 7), (6, 8), (5, 30), (7, 9), (9, 12)]
)  # more than 6 rows: the sweeps' general path (_sweeps_rows_kernel)
def test_kernel_matches_one_svd_per_locked_column(m: int, n: int) -> None:
    rng = np.random.default_rng(m * 100 + n)
    J = rng.standard_normal((40, m, n)) * rng.uniform(1e-3, 1e3, size=(40, 1, 1))
    J[::4, :, 0] = 0.0  # a dead joint
    J[1::4, -1] *= 1e-9  # a nearly singular healthy arm
    J[2::4, :, 0] = J[2::4, :, n - 1]  # two identical joints
    sigma, locked, dirs, _, _ = single_failure_measures(np.ascontiguousarray(J))
    tol = max(m, n) * np.finfo(float).eps * sigma[:, 0]
    ref, _ = locked_svd(J, tuple((f,) for f in range(n)), tol)
    np.testing.assert_allclose(locked, ref, rtol=0, atol=1e-10 * sigma[:, :1].max())
    assert np.all(np.abs(np.linalg.norm(dirs, axis=-1) - 1) < 1e-12)
    for b in range(len(J)):
        for f in range(n):
            fJ = np.delete(J[b], f, axis=1)
            assert np.linalg.norm(fJ.T @ dirs[b, f]) == pytest.approx(
                locked[b, f], abs=1e-9 * sigma[b, 0]
            )


# --------------------------------------------------------------------------------------------
# The inline helpers of the SVD kernel, alone
# --------------------------------------------------------------------------------------------


def _orthogonal_columns(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    """B = U diag(s) with U orthogonal (the Jacobi sweep's output) and s unsorted."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    s = rng.permutation(np.linspace(0.1, 3.0, m))
    return U * s, s


@pytest.mark.parametrize("m", [1, 2, 3, 6])
def test_lane_values_are_the_column_norms_and_sort_largest_first(m: int) -> None:
    rng = np.random.default_rng(m)
    B, s = _orthogonal_columns(rng, m)
    lanes = np.stack([B, 2.0 * B], axis=-1)
    norms, top, low = np.empty((m, 2)), np.empty(2), np.empty(2)
    svd_k._lane_values(lanes, norms, top, low)
    np.testing.assert_allclose(norms[:, 0], s, rtol=1e-14)
    np.testing.assert_array_equal(norms[:, 1], 2.0 * norms[:, 0])  # a power of two: exact
    np.testing.assert_array_equal(top, norms.max(axis=0))
    np.testing.assert_array_equal(low, norms.min(axis=0))
    y = np.append(norms[:-1, 0], norms[0, 0]) if m > 1 else norms[:, 0]  # a tie
    order, sig = np.empty(m, dtype=np.int64), np.empty(m)
    svd_k._sort_values(y.copy(), order, sig)
    np.testing.assert_array_equal(sig, np.sort(y)[::-1])
    np.testing.assert_array_equal(y[order], sig)
    assert list(order) == sorted(range(m), key=lambda j: -y[j])  # stable: ties keep order


def _factors(J: np.ndarray) -> tuple[np.ndarray, ...]:
    """The kernel's QR and Jacobi factors of one Jacobian, by its own first two steps."""
    m, n = J.shape
    Q, W, wv = np.empty((n, n)), np.empty((n, m)), np.empty(n)
    svd_k._qr_pose(J, Q, W, wv)
    B = np.repeat(np.triu(W[:m, :m])[:, :, None], svd_k._LANES, axis=2)
    G = np.repeat(np.eye(m)[:, :, None], svd_k._LANES, axis=2)
    svd_k._jacobi_lanes(B, G, np.empty((5, svd_k._LANES)))
    return Q, B[:, :, 0].copy(), G[:, :, 0].copy()


def test_qr_and_jacobi_factor_the_jacobian() -> None:
    rng = np.random.default_rng(7)
    J = rng.standard_normal((4, 7))
    Q, B, G = _factors(J)
    np.testing.assert_allclose(Q.T @ Q, np.eye(7), atol=1e-14)
    np.testing.assert_allclose(G.T @ G, np.eye(4), atol=1e-14)
    # J^T = Q R and R G = B, so J^T G = Q_1 B; B's columns are orthogonal
    np.testing.assert_allclose(J.T @ G, Q[:, :4] @ B, atol=1e-13)
    gram = B.T @ B
    np.testing.assert_allclose(gram - np.diag(np.diag(gram)), 0, atol=1e-13)


def test_lane_values_vectors_and_shares_match_numpy_svd() -> None:
    """The finish step's lane versions, three Jacobians side by side (unsorted order)."""
    rng = np.random.default_rng(18)
    m, n = 3, 6
    Js = [rng.standard_normal((m, n)) for _ in range(3)]
    factors = [_factors(J) for J in Js]
    Qt = np.stack([Q.T for Q, _, _ in factors], axis=-1)
    B = np.stack([B for _, B, _ in factors], axis=-1)
    lanes = len(Js)
    s, top, low = np.empty((m, lanes)), np.empty(lanes), np.empty(lanes)
    svd_k._lane_values(B, s, top, low)
    dsq, V1 = np.empty((m, lanes)), np.empty((n, m, lanes))
    rng_share, nul = np.empty((n, lanes)), np.empty((n, lanes))
    full = np.ones(lanes)
    svd_k._lane_vectors(
        Qt, B, s, dsq, V1, rng_share, nul, np.empty((m, lanes)), np.empty(lanes), top, full
    )
    for lane, J in enumerate(Js):
        _, ref, Vt = np.linalg.svd(J)
        order = np.argsort(-s[:, lane])
        np.testing.assert_allclose(s[order, lane], ref, rtol=1e-13)
        assert top[lane] == s[order[0], lane] and low[lane] == s[order[-1], lane]
        np.testing.assert_allclose(dsq[:, lane], s[:, lane] ** 2, rtol=1e-15)
        np.testing.assert_allclose(np.abs(V1[:, order, lane]), np.abs(Vt[:m].T), atol=1e-12)
        np.testing.assert_allclose(rng_share[:, lane], np.sum(Vt[:m] ** 2, axis=0), atol=1e-13)
        np.testing.assert_allclose(nul[:, lane], np.sum(Vt[m:] ** 2, axis=0), atol=1e-13)


def test_lane_shares_of_a_rank_deficient_jacobian_are_those_of_its_row_space() -> None:
    """A lane whose J has rank m - 1: range shares over the singular values above the rank
    tolerance only, null shares their complement, beside a lane of full rank."""
    rng = np.random.default_rng(19)
    m, n = 3, 6
    low_rank = rng.standard_normal((m, m - 1)) @ rng.standard_normal((m - 1, n))
    Js = [low_rank, rng.standard_normal((m, n))]
    factors = [_factors(J) for J in Js]
    Qt = np.stack([Q.T for Q, _, _ in factors], axis=-1)
    B = np.stack([B for _, B, _ in factors], axis=-1)
    s, top, low = np.empty((m, 2)), np.empty(2), np.empty(2)
    svd_k._lane_values(B, s, top, low)
    full = (low > max(m, n) * np.finfo(float).eps * top).astype(float)
    assert list(full) == [0.0, 1.0]
    V1, rng_share, nul = np.empty((n, m, 2)), np.empty((n, 2)), np.empty((n, 2))
    svd_k._lane_vectors(
        Qt, B, s, np.empty((m, 2)), V1, rng_share, nul, np.empty((m, 2)), np.empty(2), top, full
    )
    for lane, rank in ((0, m - 1), (1, m)):
        Vt = np.linalg.svd(Js[lane])[2]
        row_space = np.sum(Vt[:rank] ** 2, axis=0)
        np.testing.assert_allclose(rng_share[:, lane], row_space, atol=1e-12)
        np.testing.assert_allclose(nul[:, lane], 1.0 - row_space, atol=1e-12)


def _secular(Js: list[np.ndarray], full: list[float] | None = None) -> tuple[np.ndarray, ...]:
    """Every joint's root of the secular equation in lanes (one per Jacobian of ``Js``), from
    NumPy's SVD of each J: ``(U, s, V1, N, lam, lam0, W2)``, lanes last."""
    m, n = Js[0].shape
    lanes = len(Js)
    svds = [np.linalg.svd(J) for J in Js]
    U = np.stack([u for u, _, _ in svds], axis=-1)
    s = np.stack([v for _, v, _ in svds], axis=-1)
    V1 = np.stack([Vt[:m].T for _, _, Vt in svds], axis=-1)
    N = np.stack([np.sum(Vt[m:] ** 2, axis=0) for _, _, Vt in svds], axis=-1)
    lam, work, W2 = np.empty((n, lanes)), np.empty((4, n, lanes)), np.empty((m, n, lanes))
    live = np.array(full if full is not None else [1.0] * lanes)
    svd_k._secular_roots(N, V1, s**2, W2, work, lam, live, s[0].copy())
    return U, s, V1, N, lam, work[0].copy(), W2


def test_secular_roots_are_the_locked_sigma_squared() -> None:
    """Every joint of every lane in lockstep: each root is the squared smallest singular value
    of its fJ, below its start, and the secular equation holds; a lane not of full rank is
    not stepped (its roots stay at their starts)."""
    rng = np.random.default_rng(9)
    m, n = 4, 7
    Js = [rng.standard_normal((m, n)) for _ in range(3)]
    Js[0][:, 1] *= 1e-6  # a joint that barely moves: a root right below a pole
    _, s, V1, N, lam, lam0, W2 = _secular(Js, [1.0, 1.0, 0.0])
    np.testing.assert_array_equal(W2, V1.transpose(1, 0, 2) ** 2)
    A, A1 = np.empty((n, 3)), np.empty((n, 3))
    svd_k._secular_terms(lam, W2, s**2, A, A1)
    for lane in (0, 1):
        J = Js[lane]
        for f in range(n):
            fs = np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[-1]
            assert np.sqrt(lam[f, lane]) == pytest.approx(fs, rel=1e-12)
            assert lam[f, lane] <= lam0[f, lane] * (1 + 1e-15)
            if (lane, f) != (0, 1):  # (next to a pole, N / A is too sensitive to check so)
                assert lam[f, lane] == pytest.approx(N[f, lane] / A[f, lane], rel=1e-10)
    np.testing.assert_array_equal(lam[:, 2], lam0[:, 2])


def test_direction_is_the_left_singular_vector_oriented_along_the_column() -> None:
    rng = np.random.default_rng(10)
    m, n = 3, 5
    Js = [rng.standard_normal((m, n)) for _ in range(2)]
    U, s, V1, _, lam, _, _ = _secular(Js)
    JL = np.stack(Js, axis=-1)
    for f in range(n):
        ydir, out, work = np.empty((m, 2)), np.empty((m, 2)), np.empty((4, 2))
        svd_k._direction_coefficients(f, lam, s, s**2, V1, ydir, work)
        svd_k._oriented_direction(f, U, JL, ydir, out, work)
        for lane, J in enumerate(Js):
            fU = np.linalg.svd(np.delete(J, f, axis=1))[0][:, -1]
            assert abs(abs(out[:, lane] @ fU) - 1) < 1e-10
            assert out[:, lane] @ J[:, f] >= 0 or abs(out[:, lane] @ J[:, f]) < 1e-9


def test_pole_gives_its_own_direction() -> None:
    """lam on a pole (sigma_2^2 = 1): that pole's direction; where the poles near lam give no
    direction (a zero component), the nearest pole's axis."""
    s = np.array([[2.0, 2.0], [1.0, 1.0]])
    V1 = np.array([[[0.0, 0.0], [0.5, 0.0]]])  # one joint, two lanes
    ydir, work = np.empty((2, 2)), np.empty((4, 2))
    svd_k._direction_coefficients(0, np.array([[1.0, 1.0]]), s, s**2, V1, ydir, work)
    np.testing.assert_allclose(ydir[:, 0] / work[0, 0], [0.0, 1.0])
    np.testing.assert_array_equal(ydir[:, 1], [0.0, 1.0])
    assert work[0, 1] == 1.0


# --------------------------------------------------------------------------------------------
# The chain kernel's helpers, the small-batch path and the warm-up
# --------------------------------------------------------------------------------------------


def test_rotate_is_rodrigues() -> None:
    rng = np.random.default_rng(11)
    k = rng.standard_normal(3)
    k /= np.linalg.norm(k)
    T, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    R = np.empty((3, 3))
    chain_k._rotate(R, T, k[0], k[1], k[2], 0.7)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    expected = T @ (np.eye(3) + np.sin(0.7) * K + (1 - np.cos(0.7)) * K @ K)
    np.testing.assert_allclose(R, expected, atol=1e-15)


def test_small_batches_and_single_poses_match_the_compiled_kernel() -> None:
    arm = load_arm("panda")
    Q = arm.sample(SMALL_BATCH, seed=2)
    J = arm.jacobians(Q)  # compiled: SMALL_BATCH poses
    np.testing.assert_allclose(arm.jacobians(Q[:3]), J[:3], atol=1e-12)  # Pinocchio
    compiled = fault_tolerance(J, method="compiled")
    direct = fault_tolerance(J, method="direct")
    auto_one = fault_tolerance(J[0])
    scale = compiled.sigma[:, :1]
    for name in ("sigma", "locked_sigma_min", "range_share", "null_share"):
        a, b = getattr(compiled, name), getattr(direct, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale.max(), err_msg=name)
        np.testing.assert_allclose(getattr(auto_one, name), b[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.worst_direction, direct.worst_direction, atol=1e-9)
    np.testing.assert_array_equal(compiled.critical_joint, direct.critical_joint)
    with pytest.raises(ValueError, match="unknown method"):
        fault_tolerance(J, method="fast")  # type: ignore[arg-type]


def test_warm_up_leaves_the_kernels_cached() -> None:
    assert warm_up() >= 0.0
    assert kernels_cached()
    assert missing_kernels(BATCH) == ()


def test_warm_up_with_a_helper_process_fills_an_empty_cache(tmp_path, monkeypatch) -> None:
    """Two kernels to compile: a helper process compiles one into the (empty) cache while
    this process compiles the other (the longer), then loads the helper's."""
    import ftarm._kernels as kernels

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    names = ("chain_tip_poses", "chain_jacobians")
    assert KERNELS[names[0]][2] < KERNELS[names[1]][2]
    assert missing_kernels(names) == names
    compiled: list[str] = []
    real = kernels._compile
    monkeypatch.setattr(kernels, "_compile", lambda name: (compiled.append(name), real(name)))
    warm_up(names)
    assert compiled[0] == "chain_jacobians"  # the longer here, the other in the helper
    # the helper (a fresh process, which reads NUMBA_CACHE_DIR) wrote its kernel there
    assert missing_kernels(("chain_tip_poses",)) == ()
    assert compile_estimate(names) == kernels.FIRST_COMPILE + max(KERNELS[n][2] for n in names)


# --------------------------------------------------------------------------------------------
# The batch kernel's own scaling, its early last sweep and its reported measures
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("exponent", [-1074, -1040, -1000, -300, 0, 300, 1000, 1015])
def test_compiled_batch_scales_by_powers_of_two_exactly(exponent: int) -> None:
    """The kernel scales each Jacobian itself: a power-of-two scale changes nothing but the
    factor, down to denormals (whose results carry only the bits a denormal has)."""
    rng = np.random.default_rng(12)
    J = np.round(rng.standard_normal((40, 3, 5)) * 2**20) / 2**20  # exact as denormals too
    if exponent == -1074:
        J = np.tile(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]), (40, 1, 1))
    a = fault_tolerance(J, method="compiled")
    b = fault_tolerance(np.ldexp(J, exponent), method="compiled")
    tiny = 2.0**-1074
    for name in ("sigma", "locked_sigma_min", "worst_case"):
        np.testing.assert_allclose(
            getattr(b, name), np.ldexp(getattr(a, name), exponent), rtol=1e-12, atol=tiny
        )
    np.testing.assert_array_equal(b.critical_joint, a.critical_joint)
    np.testing.assert_array_equal(b.null_share, a.null_share)
    np.testing.assert_array_equal(b.worst_direction, a.worst_direction)


def test_last_sweep_leaves_orthogonal_columns_for_clusters_and_zeros() -> None:
    """The sweep after one whose cosines were all below _LAST_SWEEP is skipped: the columns
    are still orthogonal to rounding, also with equal and zero singular values."""
    rng = np.random.default_rng(13)
    m, lanes = 6, 4
    B = np.empty((m, m, lanes))
    spectra = ([3, 2, 1, 0.5, 0.1, 1e-9], [1, 1, 1, 1, 1, 1], [2, 2, 1, 1, 0, 0], [1] * 5 + [1e-14])
    for lane, s in enumerate(spectra):
        U, _ = np.linalg.qr(rng.standard_normal((m, m)))
        V, _ = np.linalg.qr(rng.standard_normal((m, m)))
        B[:, :, lane] = np.triu(np.linalg.qr((U * s) @ V, mode="r"))
    B = np.concatenate([B, np.repeat(B[:, :, :1], svd_k._LANES - lanes, axis=2)], axis=2)
    B0 = B.copy()
    G = np.tile(np.eye(m)[:, :, None], (1, 1, svd_k._LANES))
    svd_k._jacobi_lanes(B, G, np.empty((5, svd_k._LANES)))
    for lane, s in enumerate(spectra):
        Bl, Gl = B[:, :, lane], G[:, :, lane]
        np.testing.assert_allclose(B0[:, :, lane] @ Gl, Bl, atol=1e-14)
        gram = Bl.T @ Bl
        off = gram - np.diag(np.diag(gram))
        assert np.max(np.abs(off)) <= 1e-15 * max(s) ** 2
        np.testing.assert_allclose(
            np.sort(np.linalg.norm(Bl, axis=0)), np.sort(s), rtol=0, atol=1e-14 * max(s)
        )


@pytest.mark.parametrize(("m", "n"), [(2, 3), (3, 7), (6, 7), (6, 9)])
def test_near_singular_and_exactly_singular_locked_jacobians(m: int, n: int) -> None:
    """fJ losing rank exactly (an essential joint, a joint duplicated, a rank-deficient J)
    or nearly: the kernel's values agree with one SVD per locked column to 1e-12 of sigma_1."""
    rng = np.random.default_rng(m * 10 + n)
    J = rng.standard_normal((64, m, n))
    J[0::8, :, 1] = 0.0  # a dead joint: fJ of every other joint keeps rank
    J[1::8, :, n - 1] = J[1::8, :, n - 2]  # duplicated joints
    base = rng.standard_normal((m, m - 1))
    J[2::8] = base @ rng.standard_normal((8, m - 1, n))  # J itself rank deficient
    J[3::8, :, 0] = rng.standard_normal((8, m)) * 1e3  # an essential, dominant joint
    J[3::8, :, 1:] = np.einsum("bi,bj->bij", rng.standard_normal((8, m)), np.ones((8, n - 1)))
    J[4::8, -1] *= 1e-10  # a nearly lost task direction
    J[5::8] *= np.logspace(-6, 0, n)  # columns of very different sizes
    ft = fault_tolerance(J, method="compiled")
    ref = fault_tolerance(J, method="direct")
    scale = ft.sigma[:, :1]
    unit = np.where(scale > 0, scale, 1.0)
    assert np.max(np.abs(ft.sigma - ref.sigma) / unit) <= 1e-12
    assert np.max(np.abs(ft.locked_sigma_min - ref.locked_sigma_min) / unit) <= 1e-12
    assert np.max(np.abs(ft.worst_case - ref.worst_case) / unit[:, 0]) <= 1e-12
    # The shares are those of an ill-conditioned null space in rows 4::8 and 5::8 (any two
    # backward-stable SVDs differ there by about eps * sigma_1 / sigma_m): compare the rest.
    rows = np.arange(len(J)) % 8 < 4
    np.testing.assert_allclose(ft.null_share[rows], ref.null_share[rows], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        ft.relative_manipulability[rows], ref.relative_manipulability[rows], atol=1e-12
    )


def test_a_pose_gets_the_same_bits_alone_and_in_any_lane_of_any_group() -> None:
    """The kernel works on groups of lanes (poses in lockstep, each stopping as it would
    alone; rank-deficient poses redone one by one): a pose's measures do not depend on the
    poses beside it, its lane, or how many there are, to the bit."""
    rng = np.random.default_rng(7)
    J = rng.standard_normal((70, 6, 7))
    J[5::9] = rng.standard_normal((8, 6, 5)) @ rng.standard_normal((8, 5, 7))  # rank 5
    J[7::11, :, 2] = 0.0  # a dead joint
    batch = svd_k.single_failure_batch(J, 1e-12)
    order = rng.permutation(len(J))
    shuffled = svd_k.single_failure_batch(J[order], 1e-12)
    for got, want in zip(shuffled, batch, strict=True):
        np.testing.assert_array_equal(got, want[order])
    for b in (0, 5, 7, 31, 32, 69):
        alone = svd_k.single_failure_batch(J[b : b + 1], 1e-12)
        for got, want in zip(alone, batch, strict=True):
            np.testing.assert_array_equal(got[0], want[b])


def _svd_per_column(J: np.ndarray) -> tuple[np.ndarray, ...]:
    """Independent reference: NumPy's SVD of J and of each fJ (J without column f)."""
    B, m, n = J.shape
    _, s, Vt = np.linalg.svd(J)
    locked = np.empty((B, n))
    dirs = np.empty((B, n, m))
    gaps = np.empty((B, n))
    for f in range(n):
        fU, fs, _ = np.linalg.svd(np.delete(J, f, axis=2))
        locked[:, f] = fs[:, m - 1]
        dirs[:, f] = fU[:, :, m - 1]
        gaps[:, f] = fs[:, m - 2] - fs[:, m - 1] if m > 1 else np.inf
    return s, locked, dirs, gaps, np.sum(Vt[:, m:] ** 2, axis=1)


@pytest.mark.parametrize("task", ["position", "pose"])
@pytest.mark.parametrize("scale", [1e-300, 1.0, 1e300])
def test_kernel_matches_numpy_svd_per_column_on_panda_at_any_scale(task: str, scale: float) -> None:
    """Every output of the kernel against NumPy's SVD of J and of each fJ, on the Panda's 3-D
    and 6-D Jacobians (near-singular poses included) scaled by 1e-300, 1 and 1e300: values
    to 1e-12 of sigma_1, the critical joint, shares and directions (where their gap leaves
    them defined)."""
    arm = load_arm("panda", task=task)
    Q = arm.sample(200, seed=14)
    Q[:8, 3] = 0.0  # elbow stretched out: near-singular
    Q[8:16, 5] = 0.0  # wrist singular
    J = np.ascontiguousarray(arm.jacobians(Q, method="compiled")) * scale
    ft = fault_tolerance(J, method="compiled")
    s, locked, dirs, gaps, null = _svd_per_column(J / scale)
    s1 = s[:, :1]
    assert np.max(np.abs(ft.sigma / scale - s) / s1) <= 1e-12
    assert np.max(np.abs(ft.locked_sigma_min / scale - locked) / s1) <= 1e-12
    assert np.max(np.abs(ft.worst_case / scale - locked.min(axis=1)) / s1[:, 0]) <= 1e-12
    srt = np.sort(locked, axis=1)
    clear = srt[:, 1] - srt[:, 0] > 1e-9 * s1[:, 0]
    np.testing.assert_array_equal(ft.critical_joint[clear], np.argmin(locked, axis=1)[clear])
    np.testing.assert_allclose(ft.null_share, null, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ft.range_share, 1.0 - null, rtol=0, atol=1e-12)
    defined = gaps > 1e-6 * s1
    dots = np.abs(np.einsum("bfi,bfi->bf", ft.worst_direction, dirs))
    assert np.all(np.abs(dots[defined] - 1.0) < 1e-9)
