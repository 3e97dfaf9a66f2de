r"""Compiled (numba) kernels: batched chain Jacobians and the single-failure measures.

Two hot loops dominate every workspace audit, search and atlas: the Jacobian of each pose,
and the m-th singular value of J without each column. NumPy pays its per-call LAPACK overhead
on every small matrix, so both are compiled here and run over a batch in parallel.

**Measures, per pose** (the mathematics is in ``docs/theory.md``, section 3):

1. Householder QR of :math:`J^T = Q R` (n x m). The last n - m columns of Q span the null
   space, so :math:`N_f = \|Q_2^T e_f\|^2` is accurate even when it is tiny.
2. One-sided Jacobi on the columns of the m x m factor R: :math:`R G = P\Sigma` with G and
   P orthogonal. Then :math:`J = G \Sigma P^T Q_1^T`: U = G, :math:`V_1 = Q_1 P`. One-sided
   Jacobi keeps high relative accuracy for small singular values; nothing is squared.
3. For each joint, the secular equation :math:`N_f/A(\lambda) = \lambda` by Newton's method
   from the right (monotone, no safeguard needed), and the direction
   :math:`U y,\ y_i \propto \sigma_i w_i / (\sigma_i^2 - \lambda)`.

**Jacobians**: forward kinematics of a revolute/prismatic chain from Pinocchio's joint
placements and axes, columns :math:`(\omega_i \times (p - o_i), \omega_i)` or
:math:`(a_i, 0)` in ``LOCAL_WORLD_ALIGNED``; tests compare them with Pinocchio's own.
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
        for j in range(k, m):
            s = 0.0
            for i in range(k, n):
                s += wv[i] * W[i, j]
            s *= 2.0 / vv
            for i in range(k, n):
                W[i, j] -= s * wv[i]
        for row in range(n):
            s = 0.0
            for i in range(k, n):
                s += Q[row, i] * wv[i]
            s *= 2.0 / vv
            for i in range(k, n):
                Q[row, i] -= s * wv[i]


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


@nb.njit(cache=True, fastmath={"contract", "reassoc", "arcp"})
def _finish_pose(J, sig, locked, dirs, rng, nul, Q, B, G, V1, dsq, ydir, y, order):
    """Singular values, shares, secular solves and directions of one pose.

    ``B`` (m x m) has orthogonal columns ``R G``, ``G`` is the accumulated rotation and ``Q``
    the QR factor of J^T (see the module docstring).
    """
    m, n = J.shape
    # singular values and their order (largest first)
    for j in range(m):
        s = 0.0
        for i in range(m):
            s += B[i, j] * B[i, j]
        y[j] = math.sqrt(s)
    # order: indices of y sorted by decreasing value (insertion sort; m is small)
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
    s1 = sig[0]
    tol = max(m, n) * _EPS * s1
    rank = 0
    for j in range(m):
        if sig[j] > tol:
            rank += 1
    # V1 = Q_1 P with P[:, jj] = B[:, order[jj]] / sigma_jj (columns in sorted order)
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
    if rank < m:
        last = order[m - 1]
        for f in range(n):
            locked[f] = 0.0
            for i in range(m):
                dirs[f, i] = G[i, last]
        return
    # -- 3. Secular equation per joint.
    d0 = dsq[0]
    for f in range(n):
        N = nul[f]
        lam0 = 1e300
        for jj in range(m):
            w2 = V1[f, jj] * V1[f, jj]
            den = N + w2
            cand = dsq[jj] * N / den if den > 0.0 else 0.0
            if cand < lam0:
                lam0 = cand
        lam = lam0
        for _it in range(60):
            A = 0.0
            A1 = 0.0
            for jj in range(m):
                w2 = V1[f, jj] * V1[f, jj]
                den = dsq[jj] - lam
                if w2 > 0.0 and den > 0.0:
                    inv = 1.0 / den
                    tt = w2 * inv
                    A += tt
                    A1 += tt * inv
            if A <= 0.0:
                break
            invA = 1.0 / A
            H = N * invA - lam
            dH = -N * A1 * invA * invA - 1.0
            step = H / dH
            if step < 0.0:
                step = 0.0
            new = lam - step
            if new < 0.0:
                new = 0.0
            if new > lam0:
                new = lam0
            done = abs(new - lam) <= 2.0 * _EPS * max(new, _EPS * d0)
            lam = new
            if done:
                break
        val = math.sqrt(lam)
        locked[f] = val if val > tol else 0.0
        # direction: y_i = sigma_i w_i / (sigma_i^2 - lam), at a pole, the pole's own direction
        any_near = False
        nf = 0.0
        best = 0
        best_den = 1e300
        for jj in range(m):
            d = dsq[jj]
            den = d - lam
            if den < best_den:
                best_den = den
                best = jj
            if den <= 4.0 * _EPS * d:
                any_near = True
        for jj in range(m):
            d = dsq[jj]
            den = d - lam
            near = den <= 4.0 * _EPS * d
            if any_near:
                ydir[jj] = sig[jj] * V1[f, jj] if near else 0.0
            else:
                ydir[jj] = sig[jj] * V1[f, jj] / den
            nf += ydir[jj] * ydir[jj]
        if nf == 0.0:
            for jj in range(m):
                ydir[jj] = 1.0 if jj == best else 0.0
            nf = 1.0
        nf = math.sqrt(nf)
        dot = 0.0
        big = 0.0
        colnorm = 0.0
        for i in range(m):
            u = 0.0
            for jj in range(m):
                u += G[i, order[jj]] * ydir[jj]
            u /= nf
            dirs[f, i] = u
            dot += u * J[i, f]
            colnorm += J[i, f] * J[i, f]
            if abs(u) > abs(big):
                big = u
        colnorm = max(math.sqrt(colnorm), 1.0)
        flip = dot < 0.0 if abs(dot) > 1e-9 * colnorm else big < 0.0
        if flip:
            for i in range(m):
                dirs[f, i] = -dirs[f, i]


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


@nb.njit(cache=True, parallel=True)
def chain_jacobians(Q, place_R, place_p, axis, prismatic, tip_R, tip_p):
    """Spatial Jacobians ``(B, 6, n)`` of a serial chain in ``LOCAL_WORLD_ALIGNED``.

    Args:
        Q: Joint values ``(B, n)`` [rad or m].
        place_R, place_p: Each joint's placement in its parent joint's frame.
        axis: Each joint's unit axis in its own frame ``(n, 3)``.
        prismatic: Whether each joint is prismatic ``(n,)``.
        tip_R, tip_p: The tip frame's placement in the last joint's frame.
    """
    nb_, n = Q.shape
    out = np.zeros((nb_, 6, n))
    blocks = min(nb_, 64)
    for blk in nb.prange(blocks):
        R = np.empty((3, 3))
        T = np.empty((3, 3))
        p = np.empty(3)
        origins = np.empty((n, 3))
        axes = np.empty((n, 3))
        for b in range(blk * nb_ // blocks, (blk + 1) * nb_ // blocks):
            for r in range(3):
                p[r] = 0.0
                for c in range(3):
                    R[r, c] = 1.0 if r == c else 0.0
            for i in range(n):
                # placement: p += R pp; R = R Rp
                for r in range(3):
                    p[r] += (
                        R[r, 0] * place_p[i, 0] + R[r, 1] * place_p[i, 1] + R[r, 2] * place_p[i, 2]
                    )
                for r in range(3):
                    for c in range(3):
                        T[r, c] = (
                            R[r, 0] * place_R[i, 0, c]
                            + R[r, 1] * place_R[i, 1, c]
                            + R[r, 2] * place_R[i, 2, c]
                        )
                k0 = axis[i, 0]
                k1 = axis[i, 1]
                k2 = axis[i, 2]
                for r in range(3):
                    origins[i, r] = p[r]
                    axes[i, r] = T[r, 0] * k0 + T[r, 1] * k1 + T[r, 2] * k2
                th = Q[b, i]
                if prismatic[i]:
                    for r in range(3):
                        p[r] += axes[i, r] * th
                        for c in range(3):
                            R[r, c] = T[r, c]
                else:
                    cs = math.cos(th)
                    sn = math.sin(th)
                    C = 1.0 - cs
                    j00 = cs + k0 * k0 * C
                    j01 = k0 * k1 * C - k2 * sn
                    j02 = k0 * k2 * C + k1 * sn
                    j10 = k1 * k0 * C + k2 * sn
                    j11 = cs + k1 * k1 * C
                    j12 = k1 * k2 * C - k0 * sn
                    j20 = k2 * k0 * C - k1 * sn
                    j21 = k2 * k1 * C + k0 * sn
                    j22 = cs + k2 * k2 * C
                    for r in range(3):
                        t0 = T[r, 0]
                        t1 = T[r, 1]
                        t2 = T[r, 2]
                        R[r, 0] = t0 * j00 + t1 * j10 + t2 * j20
                        R[r, 1] = t0 * j01 + t1 * j11 + t2 * j21
                        R[r, 2] = t0 * j02 + t1 * j12 + t2 * j22
            tip0 = p[0] + R[0, 0] * tip_p[0] + R[0, 1] * tip_p[1] + R[0, 2] * tip_p[2]
            tip1 = p[1] + R[1, 0] * tip_p[0] + R[1, 1] * tip_p[1] + R[1, 2] * tip_p[2]
            tip2 = p[2] + R[2, 0] * tip_p[0] + R[2, 1] * tip_p[1] + R[2, 2] * tip_p[2]
            for i in range(n):
                a0 = axes[i, 0]
                a1 = axes[i, 1]
                a2 = axes[i, 2]
                if prismatic[i]:
                    out[b, 0, i] = a0
                    out[b, 1, i] = a1
                    out[b, 2, i] = a2
                else:
                    r0 = tip0 - origins[i, 0]
                    r1 = tip1 - origins[i, 1]
                    r2 = tip2 - origins[i, 2]
                    out[b, 0, i] = a1 * r2 - a2 * r1
                    out[b, 1, i] = a2 * r0 - a0 * r2
                    out[b, 2, i] = a0 * r1 - a1 * r0
                    out[b, 3, i] = a0
                    out[b, 4, i] = a1
                    out[b, 5, i] = a2
    return out
