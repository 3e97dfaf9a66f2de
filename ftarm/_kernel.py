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


@nb.njit(cache=True, inline="always")
def _sign(x: float) -> float:
    return -1.0 if x < 0.0 else 1.0


@nb.njit(cache=True, fastmath={"contract", "reassoc", "arcp"})
def _one_pose(J, sig, locked, dirs, rng, nul, Q, W, G, B, wv, y, order):
    """Measures of one m x n Jacobian (n > m); workspace arrays are passed in."""
    m, n = J.shape
    # -- 1. Householder QR of J^T (n x m): W holds J^T, Q accumulates the reflectors.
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
    # -- 2. One-sided Jacobi on the columns of R (upper m x m of W).
    for i in range(m):
        for j in range(m):
            B[i, j] = W[i, j] if i <= j else 0.0
            G[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(60):
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                a = 0.0
                b = 0.0
                c = 0.0
                for i in range(m):
                    a += B[i, p] * B[i, p]
                    b += B[i, q] * B[i, q]
                    c += B[i, p] * B[i, q]
                if c == 0.0 or abs(c) <= _EPS * math.sqrt(a * b):
                    continue
                rotated = True
                zeta = (b - a) / (2.0 * c)
                t = _sign(zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for i in range(m):
                    bp = B[i, p]
                    bq = B[i, q]
                    B[i, p] = cs * bp - sn * bq
                    B[i, q] = sn * bp + cs * bq
                    gp = G[i, p]
                    gq = G[i, q]
                    G[i, p] = cs * gp - sn * gq
                    G[i, q] = sn * gp + cs * gq
        if not rotated:
            break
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
    # V1[f, j] = sum_i Q[f, i] P[i, order j], P[:, j] = B[:, j] / sigma_j
    for f in range(n):
        r = 0.0
        for jj in range(rank):
            j = order[jj]
            v = 0.0
            for i in range(m):
                v += Q[f, i] * B[i, j]
            v /= sig[jj]
            r += v * v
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
    d0 = sig[0] * sig[0]
    for f in range(n):
        N = nul[f]
        # w_f in sorted order
        for jj in range(m):
            j = order[jj]
            v = 0.0
            for i in range(m):
                v += Q[f, i] * B[i, j]
            wv[jj] = v / sig[jj]
        lam0 = 1e300
        for jj in range(m):
            d = sig[jj] * sig[jj]
            den = N + wv[jj] * wv[jj]
            cand = d * N / den if den > 0.0 else 0.0
            if cand < lam0:
                lam0 = cand
        lam = lam0
        for _it in range(60):
            A = 0.0
            A1 = 0.0
            for jj in range(m):
                w2 = wv[jj] * wv[jj]
                den = sig[jj] * sig[jj] - lam
                if w2 > 0.0 and den > 0.0:
                    t = w2 / den
                    A += t
                    A1 += t / den
            if A <= 0.0:
                break
            H = N / A - lam
            dH = -N * A1 / (A * A) - 1.0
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
        nn = 0.0
        nf = 0.0
        best = 0
        best_den = 1e300
        for jj in range(m):
            d = sig[jj] * sig[jj]
            den = d - lam
            if den < best_den:
                best_den = den
                best = jj
            if den <= 4.0 * _EPS * d:
                any_near = True
                nn += (sig[jj] * wv[jj]) ** 2
        for jj in range(m):
            d = sig[jj] * sig[jj]
            den = d - lam
            near = den <= 4.0 * _EPS * d
            if any_near:
                y[jj] = sig[jj] * wv[jj] if near else 0.0
            else:
                y[jj] = sig[jj] * wv[jj] / den
            nf += y[jj] * y[jj]
        if nf == 0.0:
            for jj in range(m):
                y[jj] = 1.0 if jj == best else 0.0
            nf = 1.0
        nf = math.sqrt(nf)
        dot = 0.0
        big = 0.0
        colnorm = 0.0
        for i in range(m):
            u = 0.0
            for jj in range(m):
                u += G[i, order[jj]] * y[jj]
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
        Q = np.empty((n, n))
        W = np.empty((n, m))
        G = np.empty((m, m))
        Bm = np.empty((m, m))
        wv = np.empty(n)
        y = np.empty(m)
        order = np.empty(m, dtype=np.int64)
        for b in range(k * nb_ // blocks, (k + 1) * nb_ // blocks):
            _one_pose(J[b], sig[b], locked[b], dirs[b], rng[b], nul[b], Q, W, G, Bm, wv, y, order)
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
    for b in nb.prange(nb_):
        R = np.eye(3)
        p = np.zeros(3)
        origins = np.empty((n, 3))
        axes = np.empty((n, 3))
        for i in range(n):
            p = p + R @ place_p[i]
            R = R @ place_R[i]
            a = R @ axis[i]
            origins[i] = p
            axes[i] = a
            th = Q[b, i]
            if prismatic[i]:
                p = p + a * th
            else:
                k = axis[i]
                c = math.cos(th)
                s = math.sin(th)
                C = 1.0 - c
                Rj = np.empty((3, 3))
                Rj[0, 0] = c + k[0] * k[0] * C
                Rj[0, 1] = k[0] * k[1] * C - k[2] * s
                Rj[0, 2] = k[0] * k[2] * C + k[1] * s
                Rj[1, 0] = k[1] * k[0] * C + k[2] * s
                Rj[1, 1] = c + k[1] * k[1] * C
                Rj[1, 2] = k[1] * k[2] * C - k[0] * s
                Rj[2, 0] = k[2] * k[0] * C - k[1] * s
                Rj[2, 1] = k[2] * k[1] * C + k[0] * s
                Rj[2, 2] = c + k[2] * k[2] * C
                R = R @ Rj
        tip = p + R @ tip_p
        for i in range(n):
            a = axes[i]
            if prismatic[i]:
                out[b, 0, i] = a[0]
                out[b, 1, i] = a[1]
                out[b, 2, i] = a[2]
            else:
                r0 = tip[0] - origins[i, 0]
                r1 = tip[1] - origins[i, 1]
                r2 = tip[2] - origins[i, 2]
                out[b, 0, i] = a[1] * r2 - a[2] * r1
                out[b, 1, i] = a[2] * r0 - a[0] * r2
                out[b, 2, i] = a[0] * r1 - a[1] * r0
                out[b, 3, i] = a[0]
                out[b, 4, i] = a[1]
                out[b, 5, i] = a[2]
    return out
