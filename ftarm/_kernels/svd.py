r"""Compiled (numba) single-failure measures of a batch of Jacobians.

The m-th singular value of J without each column dominates every workspace audit, search and
atlas. NumPy pays its per-call LAPACK overhead on every small matrix, so it is compiled here
and run over a batch in parallel (the mathematics is in ``docs/theory.md``, section 3):

1. Householder QR of :math:`J^T = Q R` (n x m). The last n - m columns of Q span the null
   space, so :math:`N_f = \|Q_2^T e_f\|^2` is accurate even when it is tiny.
2. One-sided Jacobi on the columns of the m x m factor R: :math:`R G = P\Sigma` with G and
   P orthogonal. Then :math:`J = G \Sigma P^T Q_1^T`: U = G, :math:`V_1 = Q_1 P`. One-sided
   Jacobi keeps high relative accuracy for small singular values; nothing is squared.
3. For each joint, the secular equation :math:`N_f/A(\lambda) = \lambda` by Newton's method
   from the right (monotone, no safeguard needed), and the direction
   :math:`U y,\ y_i \propto \sigma_i w_i / (\sigma_i^2 - \lambda)`.

Each step is a small helper compiled inline (``inline="always"``: no call cost in the
kernel), so each can be tested alone (``tests/kernels/test_kernels.py``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_EPS = float(np.finfo(np.float64).eps)

#: Poses processed in lockstep by the Jacobi sweeps (one SIMD register of doubles and more).
_LANES = 8


@nb.njit(cache=True, inline="always")
def _sign(x: float) -> float:
    return -1.0 if x < 0.0 else 1.0


@nb.njit(cache=True, inline="always")
def _reflect_columns(W, wv, vv, k):
    """Columns ``k:`` of ``W`` times the reflector ``I - 2 v v^T / (v^T v)``, ``v = wv[k:]``."""
    n, m = W.shape
    for j in range(k, m):
        s = 0.0
        for i in range(k, n):
            s += wv[i] * W[i, j]
        s *= 2.0 / vv
        for i in range(k, n):
            W[i, j] -= s * wv[i]


@nb.njit(cache=True, inline="always")
def _reflect_rows(Q, wv, vv, k):
    """Every row of ``Q`` times the same reflector (accumulates the orthogonal factor)."""
    n = Q.shape[0]
    for row in range(n):
        s = 0.0
        for i in range(k, n):
            s += Q[row, i] * wv[i]
        s *= 2.0 / vv
        for i in range(k, n):
            Q[row, i] -= s * wv[i]


@nb.njit(cache=True, fastmath={"contract", "reassoc", "arcp"})
def _qr_pose(J, Q, W, wv):
    """Householder QR of J^T (n x m): W ends with R on top, Q accumulates the reflectors."""
    m, n = J.shape
    for i in range(n):
        for j in range(m):
            W[i, j] = J[j, i]
        for j in range(n):
            Q[i, j] = 1.0 if i == j else 0.0
    for k in range(m):
        norm = 0.0
        for i in range(k, n):
            norm += W[i, k] * W[i, k]
        norm = math.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -_sign(W[k, k]) * norm
        # v = x - alpha e_1, stored in wv[k:]
        vv = 0.0
        for i in range(k, n):
            wv[i] = W[i, k]
        wv[k] -= alpha
        for i in range(k, n):
            vv += wv[i] * wv[i]
        if vv == 0.0:
            continue
        _reflect_columns(W, wv, vv, k)
        _reflect_rows(Q, wv, vv, k)


@nb.njit(cache=True, fastmath={"contract", "reassoc", "arcp"})
def _jacobi_lanes(B, G, lanes):
    """One-sided Jacobi on the columns of ``lanes`` m x m matrices at once.

    ``B`` and ``G`` have shape ``(m, m, L)``, the pose index last, so that every update is a
    loop over poses the compiler can vectorise; a lane whose pair is already orthogonal gets
    the identity rotation. On return ``B_in G = B_out`` with orthogonal columns.
    """
    m = B.shape[0]
    a = np.empty(lanes)
    b = np.empty(lanes)
    c = np.empty(lanes)
    cs = np.empty(lanes)
    sn = np.empty(lanes)
    for _sweep in range(60):
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                for lane in range(lanes):
                    a[lane] = 0.0
                    b[lane] = 0.0
                    c[lane] = 0.0
                for i in range(m):
                    for lane in range(lanes):
                        bp = B[i, p, lane]
                        bq = B[i, q, lane]
                        a[lane] += bp * bp
                        b[lane] += bq * bq
                        c[lane] += bp * bq
                for lane in range(lanes):
                    cl = c[lane]
                    if cl == 0.0 or abs(cl) <= _EPS * math.sqrt(a[lane] * b[lane]):
                        cs[lane] = 1.0
                        sn[lane] = 0.0
                    else:
                        rotated = True
                        zeta = (b[lane] - a[lane]) / (2.0 * cl)
                        tt = _sign(zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                        cs[lane] = 1.0 / math.sqrt(1.0 + tt * tt)
                        sn[lane] = cs[lane] * tt
                for i in range(m):
                    for lane in range(lanes):
                        bp = B[i, p, lane]
                        bq = B[i, q, lane]
                        B[i, p, lane] = cs[lane] * bp - sn[lane] * bq
                        B[i, q, lane] = sn[lane] * bp + cs[lane] * bq
                        gp = G[i, p, lane]
                        gq = G[i, q, lane]
                        G[i, p, lane] = cs[lane] * gp - sn[lane] * gq
                        G[i, q, lane] = sn[lane] * gp + cs[lane] * gq
        if not rotated:
            break


@nb.njit(cache=True, inline="always")
def _sorted_singular_values(B, y, order, sig):
    """Singular values of ``B`` (orthogonal columns): column norms, largest first.

    ``y`` gets the unsorted norms, ``order`` the indices sorting them (insertion sort; m is
    small), ``sig`` the sorted values.
    """
    m = B.shape[0]
    for j in range(m):
        s = 0.0
        for i in range(m):
            s += B[i, j] * B[i, j]
        y[j] = math.sqrt(s)
    for j in range(m):
        order[j] = j
    for j in range(1, m):
        key = order[j]
        i = j - 1
        while i >= 0 and y[order[i]] < y[key]:
            order[i + 1] = order[i]
            i -= 1
        order[i + 1] = key
    for j in range(m):
        sig[j] = y[order[j]]


@nb.njit(cache=True, inline="always")
def _rank(sig, tol):
    """Number of singular values above ``tol``."""
    rank = 0
    for j in range(sig.shape[0]):
        if sig[j] > tol:
            rank += 1
    return rank


@nb.njit(cache=True, inline="always")
def _right_vectors(Q, B, sig, order, dsq, ydir, V1):
    """``V1 = Q_1 P`` with ``P[:, jj] = B[:, order[jj]] / sigma_jj``; ``dsq = sigma**2``."""
    m = B.shape[0]
    n = Q.shape[0]
    for jj in range(m):
        dsq[jj] = sig[jj] * sig[jj]
        inv = 1.0 / sig[jj] if sig[jj] > 0.0 else 0.0
        j = order[jj]
        for i in range(m):
            ydir[i] = B[i, j] * inv
        for f in range(n):
            v = 0.0
            for i in range(m):
                v += Q[f, i] * ydir[i]
            V1[f, jj] = v


@nb.njit(cache=True, inline="always")
def _shares(Q, V1, rank, rng, nul):
    """Range shares R_f from the first ``rank`` columns of V1; null shares N_f from the
    null-space columns of Q (accurate when tiny), or ``1 - R_f`` when J is rank deficient."""
    n, m = V1.shape
    for f in range(n):
        r = 0.0
        for jj in range(rank):
            r += V1[f, jj] * V1[f, jj]
        rng[f] = r
        if rank == m:
            s = 0.0
            for i in range(m, n):
                s += Q[f, i] * Q[f, i]
            nul[f] = s
        else:
            nul[f] = 1.0 - r


@nb.njit(cache=True, inline="always")
def _secular_start(N, w, dsq):
    """An upper bound on the root: min over i of ``dsq_i N / (N + w_i^2)``."""
    lam0 = 1e300
    for jj in range(dsq.shape[0]):
        w2 = w[jj] * w[jj]
        den = N + w2
        cand = dsq[jj] * N / den if den > 0.0 else 0.0
        if cand < lam0:
            lam0 = cand
    return lam0


@nb.njit(cache=True, inline="always")
def _secular_terms(lam, w, dsq):
    """``A(lam) = sum w_i^2 / (dsq_i - lam)`` and its derivative, over the poles above lam."""
    A = 0.0
    A1 = 0.0
    for jj in range(dsq.shape[0]):
        w2 = w[jj] * w[jj]
        den = dsq[jj] - lam
        if w2 > 0.0 and den > 0.0:
            inv = 1.0 / den
            tt = w2 * inv
            A += tt
            A1 += tt * inv
    return A, A1


@nb.njit(cache=True, inline="always")
def _secular_root(N, w, dsq):
    """Smallest root of ``N / A(lam) = lam`` by Newton's method from the right.

    Args:
        N: Null share of the locked joint.
        w: Row f of V1 (the joint's components along the right singular vectors).
        dsq: Squared singular values of J, largest first.

    Returns:
        ``lam = (f sigma_m)^2``.
    """
    lam0 = _secular_start(N, w, dsq)
    lam = lam0
    d0 = dsq[0]
    for _it in range(60):
        A, A1 = _secular_terms(lam, w, dsq)
        if A <= 0.0:
            break
        invA = 1.0 / A
        H = N * invA - lam
        dH = -N * A1 * invA * invA - 1.0
        step = max(H / dH, 0.0)
        new = min(max(lam - step, 0.0), lam0)
        done = abs(new - lam) <= 2.0 * _EPS * max(new, _EPS * d0)
        lam = new
        if done:
            break
    return lam


@nb.njit(cache=True, inline="always")
def _nearest_pole(lam, dsq):
    """Index of the pole closest above ``lam``, and whether any pole is within rounding."""
    near = False
    best = 0
    best_den = 1e300
    for jj in range(dsq.shape[0]):
        d = dsq[jj]
        den = d - lam
        if den < best_den:
            best_den = den
            best = jj
        if den <= 4.0 * _EPS * d:
            near = True
    return best, near


@nb.njit(cache=True, inline="always")
def _direction_coefficients(lam, sig, dsq, w, ydir):
    """``y_i = sigma_i w_i / (sigma_i^2 - lam)``; at a pole, the pole's own direction.

    Writes ``ydir`` and returns its norm (the caller divides by it).
    """
    m = dsq.shape[0]
    best, any_near = _nearest_pole(lam, dsq)
    nf = 0.0
    for jj in range(m):
        den = dsq[jj] - lam
        if any_near:
            ydir[jj] = sig[jj] * w[jj] if den <= 4.0 * _EPS * dsq[jj] else 0.0
        else:
            ydir[jj] = sig[jj] * w[jj] / den
        nf += ydir[jj] * ydir[jj]
    if nf == 0.0:
        for jj in range(m):
            ydir[jj] = 1.0 if jj == best else 0.0
        nf = 1.0
    return math.sqrt(nf)


@nb.njit(cache=True, inline="always")
def _oriented_direction(G, order, ydir, nf, col, out):
    """``out = U y / nf`` (``U = G`` in sorted order), its sign along the locked column
    ``col`` where that is defined, else with its largest entry positive."""
    m = out.shape[0]
    dot = 0.0
    big = 0.0
    colnorm = 0.0
    for i in range(m):
        u = 0.0
        for jj in range(m):
            u += G[i, order[jj]] * ydir[jj]
        u /= nf
        out[i] = u
        dot += u * col[i]
        colnorm += col[i] * col[i]
        if abs(u) > abs(big):
            big = u
    colnorm = max(math.sqrt(colnorm), 1.0)
    flip = dot < 0.0 if abs(dot) > 1e-9 * colnorm else big < 0.0
    if flip:
        for i in range(m):
            out[i] = -out[i]


@nb.njit(cache=True, fastmath={"contract", "reassoc", "arcp"})
def _finish_pose(J, sig, locked, dirs, rng, nul, Q, B, G, V1, dsq, ydir, y, order):
    """Singular values, shares, secular solves and directions of one pose.

    ``B`` (m x m) has orthogonal columns ``R G``, ``G`` is the accumulated rotation and ``Q``
    the QR factor of J^T (see the module docstring).
    """
    m, n = J.shape
    _sorted_singular_values(B, y, order, sig)
    tol = max(m, n) * _EPS * sig[0]
    rank = _rank(sig, tol)
    _right_vectors(Q, B, sig, order, dsq, ydir, V1)
    _shares(Q, V1, rank, rng, nul)
    if rank < m:
        last = order[m - 1]
        for f in range(n):
            locked[f] = 0.0
            for i in range(m):
                dirs[f, i] = G[i, last]
        return
    for f in range(n):
        lam = _secular_root(nul[f], V1[f], dsq)
        val = math.sqrt(lam)
        locked[f] = val if val > tol else 0.0
        nf = _direction_coefficients(lam, sig, dsq, V1[f], ydir)
        _oriented_direction(G, order, ydir, nf, J[:, f], dirs[f])


@nb.njit(cache=True, parallel=True)
def single_failure_measures(J):
    """Single-failure measures of a batch of Jacobians ``(B, m, n)`` with ``n > m``.

    Returns:
        ``(sigma (B, m), locked (B, n), directions (B, n, m), range_share (B, n),
        null_share (B, n))``; directions are oriented along the locked column.
    """
    nb_, m, n = J.shape
    sig = np.empty((nb_, m))
    locked = np.empty((nb_, n))
    dirs = np.empty((nb_, n, m))
    rng = np.empty((nb_, n))
    nul = np.empty((nb_, n))
    blocks = min(nb_, 64)
    for k in nb.prange(blocks):
        # one set of work arrays per block, not per pose
        Qs = np.empty((_LANES, n, n))
        W = np.empty((n, m))
        BL = np.empty((m, m, _LANES))
        GL = np.empty((m, m, _LANES))
        wv = np.empty(n)
        y = np.empty(m)
        dsq = np.empty(m)
        ydir = np.empty(m)
        order = np.empty(m, dtype=np.int64)
        start = k * nb_ // blocks
        stop = (k + 1) * nb_ // blocks
        for first in range(start, stop, _LANES):
            count = min(_LANES, stop - first)
            for lane in range(_LANES):
                b = first + min(lane, count - 1)  # pad a short group with its last pose
                _qr_pose(J[b], Qs[lane], W, wv)
                for i in range(m):
                    for j in range(m):
                        BL[i, j, lane] = W[i, j] if i <= j else 0.0
                        GL[i, j, lane] = 1.0 if i == j else 0.0
            _jacobi_lanes(BL, GL, _LANES)
            for lane in range(count):
                b = first + lane
                _finish_pose(
                    J[b],
                    sig[b],
                    locked[b],
                    dirs[b],
                    rng[b],
                    nul[b],
                    Qs[lane],
                    BL[:, :, lane],
                    GL[:, :, lane],
                    W,
                    dsq,
                    ydir,
                    y,
                    order,
                )
    return sig, locked, dirs, rng, nul
