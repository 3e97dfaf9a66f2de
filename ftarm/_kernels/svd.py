r"""Compiled (numba) single-failure measures of a batch of Jacobians.

The m-th singular value of J without each column dominates every workspace audit, search and
atlas. NumPy pays its per-call LAPACK overhead on every small matrix, so it is compiled here
and run over a batch in parallel (the mathematics is in ``docs/theory.md``, section 3):

0. Each Jacobian is scaled by a power of two (exact) as it is copied into the work arrays, so
   the measures are those of J at any scale, from denormals to 1e308, at no extra pass (the
   scaling costs 3.2 to 3.9 % of the kernel's time, ``scripts/bench/bench.py``'s "scale pass"
   line, so it is not skipped in a "safe" range).
1. Householder QR of :math:`J^T = Q R` (n x m). The last n - m columns of Q span the null
   space, so :math:`N_f = \|Q_2^T e_f\|^2` is accurate even when it is tiny.
2. One-sided Jacobi on the columns of the m x m factor R: :math:`R G = P\Sigma` with G and
   P orthogonal. Then :math:`J = G \Sigma P^T Q_1^T`: U = G, :math:`V_1 = Q_1 P`. One-sided
   Jacobi keeps high relative accuracy for small singular values; nothing is squared.

   Steps 1 and 2 run on :data:`_LANES` (32) poses at once, the pose index last (structure of
   arrays), so that LLVM vectorises them across poses (AVX2, four poses an instruction). It
   does so only when a lane loop's trip count is a run-time value (here read from the
   arrays' shape): with a compile-time constant it unrolls the loop into scalar code. The
   sweeps' dot products stay in registers for 6 rows (:data:`_ROWS`; R is padded with zero
   rows below it), and the lane loops carry no branch (no zero test before a division:
   ``error_model="numpy"``, every division being guarded; the identity rotation where a
   lane's pair is orthogonal). ``scripts/bench/bench_vectorised.py`` checks the compiled
   code for packed instructions.
3. For each joint, the secular equation :math:`N_f/A(\lambda) = \lambda` by Newton's method
   from the right (monotone, no safeguard needed), and the direction
   :math:`U y,\ y_i \propto \sigma_i w_i / (\sigma_i^2 - \lambda)`. These too run on a
   group's lanes at once, every joint of every lane in lockstep, each stopping as it would
   alone, and in the singular values' unsorted order (sorted only for the report). A J that
   is rank deficient has every locked value 0 and its lost direction for every joint.
4. The reported measures (zero tolerance, clipped shares, worst case, index) and the scale
   put back, so the caller makes no pass of its own over the batch.

Why not the Gram matrix :math:`JJ^T` and its eigenvalues (what a NumPy user would write): it
squares the condition number: the small locked values common on the Panda's 6-D task
(median index 0.004) then carry errors up to about :math:`10^{-9}\sigma_1`
(``scripts/bench/bench.py`` prints the largest), and an essential joint's zero about
:math:`\sqrt{\epsilon}\,\sigma_1`; the measures promise :math:`10^{-12}\sigma_1`.

Steps 0, 1 and 2, step 3's roots (singular values, shares, secular solves), step 3's
directions and step 4 are six kernels (:data:`STEPS`: load, qr, sweeps, roots, directions,
finish) that Python calls one after the other on each block of poses (:func:`_run_steps`),
and that no compiled function calls: each is compiled and cached on its own, so a command's
helper processes compile them side by side (``ftarm._kernels.MEASURES``), a caller that
needs no directions skips their step (``directions=False``: the sampling stages of the
searches and maps, workspace audits; ``ftarm._kernels.VALUES``), and a kernel loaded from
the cache runs the very code it ran when compiled (numba links a compiled callee into its
caller and LLVM re-optimises it there, so a cached caller's fast-math code differed from the
in-process one by rounding: ``tests/kernels/test_warm_up.py``). Within a step the helpers are
compiled inline (``inline="always"``), and each can be called alone for the tests
(``tests/kernels/test_kernels.py``); only the scaling and the reporting, whose arithmetic is
exact or not fast-math, are compiled on their own.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_EPS = float(np.finfo(np.float64).eps)

#: A Jacobi sweep whose largest cosine between two columns is below this is the last one:
#: the next would start from cosines of about its square, below ``eps`` (tested against
#: sweeps run until no pair moves, ``tests/kernels/test_kernels.py``).
_LAST_SWEEP = 1e-10
_LAST2 = _LAST_SWEEP * _LAST_SWEEP
_EPS2 = _EPS * _EPS

#: Poses processed in lockstep by the Jacobi sweeps (lanes): a run-time trip count of the
#: vectorised lane loops (see :func:`_jacobi_lanes`).
_LANES = 32

#: Rows of R whose dot products a Jacobi pair sums in registers (the 6-D task's m).
_ROWS = 6

#: Blocks of poses handed to the threads one at a time, so that a thread slowed by other
#: processes takes fewer of them (dynamic scheduling; a static split waits for the slowest).
_BLOCK = 256

#: The floating-point liberties of the kernels' arithmetic (numba's ``fastmath`` flags): fused
#: multiply-adds, reassociated sums (so that LLVM vectorises the lane loops) and reciprocals;
#: no assumption that values are finite.
_FAST = {"contract", "reassoc", "arcp"}


@nb.njit(cache=True, inline="always")
def _sign(x: float) -> float:
    return -1.0 if x < 0.0 else 1.0


@nb.njit(cache=True, inline="always")
def _reflect_lanes(X, j, wv, f, s, k):
    """Rows ``k:`` of column ``j`` of every lane of ``X`` times that lane's reflector
    ``I - f v v^T`` (``v = wv[k:]``; ``f = 2 / v^T v``, or 0: no reflection); ``s`` is work."""
    n = X.shape[0]
    lanes = X.shape[2]
    for lane in range(lanes):
        s[lane] = 0.0
    for i in range(k, n):
        for lane in range(lanes):
            s[lane] += wv[i, lane] * X[i, j, lane]
    for lane in range(lanes):
        s[lane] *= f[lane]
    for i in range(k, n):
        for lane in range(lanes):
            X[i, j, lane] -= s[lane] * wv[i, lane]


@nb.njit(cache=True, inline="always")
def _reflector_lanes(W, k, wv, work):
    """Every lane's Householder vector of column ``k`` of ``W`` (rows ``k:``) into ``wv``,
    ``v = w - alpha e_k`` with ``alpha = -sign(w_k) |w|``, and its factor ``2 / v^T v`` into
    ``work[1]`` (0 for a zero column: no reflection); ``work[0]`` gets ``|w|^2``."""
    n = W.shape[0]
    lanes = W.shape[2]
    nrm, f = work[0], work[1]
    for lane in range(lanes):
        nrm[lane] = 0.0
    for i in range(k, n):
        for lane in range(lanes):
            nrm[lane] += W[i, k, lane] * W[i, k, lane]
            wv[i, lane] = W[i, k, lane]
    for lane in range(lanes):
        wv[k, lane] += _sign(W[k, k, lane]) * math.sqrt(nrm[lane])
        f[lane] = 0.0
    for i in range(k, n):
        for lane in range(lanes):
            f[lane] += wv[i, lane] * wv[i, lane]
    for lane in range(lanes):
        vv = f[lane]
        ok = vv > 0.0 and nrm[lane] > 0.0
        f[lane] = 2.0 / (vv if ok else 1.0) if ok else 0.0


@nb.njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _householder_lanes(W, Qt, wv, work):
    """Householder QR of every lane's ``W`` (n x m) in place: R on top, ``Qt`` the transpose
    of the accumulated reflectors (``Qt[i, f] = Q[f, i]``).

    ``W`` is ``(n, m, lanes)``, ``Qt`` ``(n, n, lanes)``, ``wv`` ``(n, lanes)`` and ``work``
    ``(3, lanes)``, the pose index last (structure of arrays, the lane count read from the
    shape: the lane loops vectorise, see :func:`_jacobi_lanes`). A lane whose column is zero
    gets no reflection (a factor 0, branch-free).
    """
    n, m, lanes = W.shape
    f, s = work[1], work[2]
    for i in range(n):
        for j in range(n):
            for lane in range(lanes):
                Qt[i, j, lane] = 1.0 if i == j else 0.0
    for k in range(m):
        _reflector_lanes(W, k, wv, work)
        for j in range(k, m):
            _reflect_lanes(W, j, wv, f, s, k)
        for row in range(n):
            _reflect_lanes(Qt, row, wv, f, s, k)


@nb.njit(cache=True, inline="always")
def _qr_pose(J, Q, W, wv):
    """Householder QR of J^T (n x m): W ends with R on top, Q accumulates the reflectors
    (:func:`_householder_lanes` on one lane, for the tests; ``wv`` is not used)."""
    m, n = J.shape
    W1 = np.empty((n, m, 1))
    Qt = np.empty((n, n, 1))
    for i in range(n):
        for j in range(m):
            W1[i, j, 0] = J[j, i]
    _householder_lanes(W1, Qt, np.empty((n, 1)), np.empty((3, 1)))
    for i in range(n):
        for j in range(m):
            W[i, j] = W1[i, j, 0]
        for j in range(n):
            Q[i, j] = Qt[j, i, 0]


@nb.njit(cache=True, inline="always")
def _rotation(a, b, c):
    """Cosine and sine of the Jacobi rotation that makes columns with Gram ``[[a, c], [c, b]]``
    orthogonal (``c != 0``)."""
    zeta = (b - a) / (2.0 * c)
    tt = _sign(zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
    cs = 1.0 / math.sqrt(1.0 + tt * tt)
    return cs, cs * tt


@nb.njit(cache=True, inline="always")
def _lane_rotation(a, b, c):
    """One lane's rotation of a pair with Gram ``[[a, c], [c, b]]``: ``(cos, sin, turn,
    loud)``, the identity where the cosine ``|c| / sqrt(a b)`` is at most eps (tested
    squared: no root; branch-free, so that the lanes vectorise), ``loud`` where it is at least
    :data:`_LAST_SWEEP`."""
    ab = a * b
    turn = c * c > _EPS2 * ab
    loud = turn and c * c >= _LAST2 * ab
    co, si = _rotation(a, b, c if turn else 1.0)
    return (co if turn else 1.0), (si if turn else 0.0), turn, loud


@nb.njit(cache=True, inline="always")
def _pair_rotations(B, p, q, work, fixed):
    """Every lane's rotation of columns ``p`` and ``q`` of ``B`` into ``work[3]`` (cosines)
    and ``work[4]`` (sines). Returns ``(lanes rotated, lanes whose cosine is at least
    _LAST_SWEEP)``.

    With ``fixed`` (:data:`_ROWS` rows) the three dot products of a lane stay in registers:
    the row loop has a constant trip count (unrolled) and the lane loop is innermost
    (vectorised). Any other row count sums row by row into ``work[0:3]``.
    """
    lanes = B.shape[2]
    a, b, c, cs, sn = work[0], work[1], work[2], work[3], work[4]
    turns = 0
    loud = 0
    if fixed:
        for lane in range(lanes):
            al = 0.0
            bl = 0.0
            cl = 0.0
            for i in range(_ROWS):
                bp = B[i, p, lane]
                bq = B[i, q, lane]
                al += bp * bp
                bl += bq * bq
                cl += bp * bq
            co, si, turn, big = _lane_rotation(al, bl, cl)
            cs[lane] = co
            sn[lane] = si
            turns += 1 if turn else 0
            loud += 1 if big else 0
        return turns, loud
    for lane in range(lanes):
        a[lane] = 0.0
        b[lane] = 0.0
        c[lane] = 0.0
    for i in range(B.shape[0]):
        for lane in range(lanes):
            bp = B[i, p, lane]
            bq = B[i, q, lane]
            a[lane] += bp * bp
            b[lane] += bq * bq
            c[lane] += bp * bq
    for lane in range(lanes):
        co, si, turn, big = _lane_rotation(a[lane], b[lane], c[lane])
        cs[lane] = co
        sn[lane] = si
        turns += 1 if turn else 0
        loud += 1 if big else 0
    return turns, loud


@nb.njit(cache=True, inline="always")
def _rotate_rows(X, i, p, q, cs, sn):
    """Row ``i`` of columns ``p`` and ``q`` of every lane of ``X`` times that lane's rotation
    (the lane loop vectorises)."""
    for lane in range(X.shape[2]):
        xp = X[i, p, lane]
        xq = X[i, q, lane]
        X[i, p, lane] = cs[lane] * xp - sn[lane] * xq
        X[i, q, lane] = sn[lane] * xp + cs[lane] * xq


@nb.njit(cache=True, inline="always")
def _rotate_pair(B, G, p, q, cs, sn, fixed):
    """Columns ``p`` and ``q`` of every lane of ``B`` and ``G`` times that lane's rotation,
    row by row; with ``fixed`` (:data:`_ROWS` rows each) the row loop is unrolled, B's and G's
    rows in one lane loop (half the loops, and their alias checks, per pair)."""
    if fixed:
        for i in range(_ROWS):
            for lane in range(B.shape[2]):
                bp = B[i, p, lane]
                bq = B[i, q, lane]
                B[i, p, lane] = cs[lane] * bp - sn[lane] * bq
                B[i, q, lane] = sn[lane] * bp + cs[lane] * bq
                gp = G[i, p, lane]
                gq = G[i, q, lane]
                G[i, p, lane] = cs[lane] * gp - sn[lane] * gq
                G[i, q, lane] = sn[lane] * gp + cs[lane] * gq
        return
    for i in range(B.shape[0]):
        _rotate_rows(B, i, p, q, cs, sn)
    for i in range(G.shape[0]):
        _rotate_rows(G, i, p, q, cs, sn)


@nb.njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _jacobi_lanes(B, G, work):
    """One-sided Jacobi on the columns of a group of m x m matrices at once (the lanes).

    ``B`` and ``G`` have shape ``(rows, m, lanes)``, the pose index last (structure of
    arrays); rows below m are zero and stay zero, and :data:`_ROWS` rows take the fast path
    (:func:`_pair_rotations`). The lane count is read from the shape: LLVM vectorises the lane
    loops (AVX2, four lanes an instruction) only when it does not know their trip count (a
    constant one it unrolls into scalar code), and :data:`_LANES` lanes fill its vector body.
    A lane whose pair is already orthogonal gets the identity rotation (branch-free), and a
    pair orthogonal in every lane is not rotated at all (most pairs of the last sweeps). On
    return ``B_in G = B_out`` with orthogonal columns. A pair is rotated when its cosine
    exceeds ``eps``; convergence is quadratic, so a sweep whose largest cosine was below
    :data:`_LAST_SWEEP` leaves every cosine below about its square (under ``eps``), and the
    sweep that would only confirm it is skipped. ``work`` is a ``(5, lanes)`` work array (no
    allocation here). ``error_model="numpy"``: no zero test before each division (none
    divides by zero), which would keep the loops scalar.
    """
    _jacobi_sweeps(B, G, work, B.shape[0] == _ROWS and G.shape[0] == _ROWS)


@nb.njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _jacobi_sweeps(B, G, work, fixed):
    """:func:`_jacobi_lanes`, with ``fixed`` saying whether B and G have :data:`_ROWS` rows: a
    constant ``True`` compiles the fast path alone (:func:`_sweeps_kernel`)."""
    m = B.shape[1]
    cs, sn = work[3], work[4]
    for _sweep in range(60):
        last = True
        for p in range(m - 1):
            for q in range(p + 1, m):
                turns, loud = _pair_rotations(B, p, q, work, fixed)
                last = last and loud == 0
                if turns == 0:
                    continue
                _rotate_pair(B, G, p, q, cs, sn, fixed)
        if last:
            break


@nb.njit(cache=True, inline="always")
def _sort_values(y, order, sig):
    """``sig`` gets ``y`` largest first, ``order`` the indices sorting it (insertion sort; m is
    small)."""
    m = y.shape[0]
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
def _lane_values(B, s, top, low):
    """Every lane's singular values ``s[j] = |B[:, j]|`` (``B``'s columns are orthogonal;
    unsorted), their largest ``top`` and smallest ``low``."""
    m, lanes = s.shape
    for lane in range(lanes):
        top[lane] = 0.0
        low[lane] = 1e300
    for j in range(m):
        for lane in range(lanes):
            s[j, lane] = 0.0
        for i in range(m):
            for lane in range(lanes):
                s[j, lane] += B[i, j, lane] * B[i, j, lane]
        for lane in range(lanes):
            v = math.sqrt(s[j, lane])
            s[j, lane] = v
            top[lane] = max(top[lane], v)
            low[lane] = min(low[lane], v)


@nb.njit(cache=True, inline="always")
def _lane_vectors(Qt, B, s, dsq, V1, rng, nul, ydir, iv, top, full):
    """Every lane's ``V1 = Q_1 P`` (``P[:, j] = B[:, j] / s_j``, in the unsorted order of
    ``s``), ``dsq = s**2``, range shares ``R_f`` and null shares ``N_f``
    (:func:`_lane_shares`); ``Qt[i, f] = Q[f, i]``, ``ydir`` and ``iv`` are work."""
    m, lanes = s.shape
    n = Qt.shape[0]
    for j in range(m):
        for lane in range(lanes):
            d = s[j, lane]
            dsq[j, lane] = d * d
            inv = 1.0 / (d if d > 0.0 else 1.0)
            iv[lane] = inv if d > 0.0 else 0.0
        for i in range(m):
            for lane in range(lanes):
                ydir[i, lane] = B[i, j, lane] * iv[lane]
        for f in range(n):
            for lane in range(lanes):
                V1[f, j, lane] = 0.0
            for i in range(m):
                for lane in range(lanes):
                    V1[f, j, lane] += Qt[i, f, lane] * ydir[i, lane]
    _lane_shares(Qt, s, V1, rng, nul, top, full)


@nb.njit(cache=True, inline="always")
def _lane_shares(Qt, s, V1, rng, nul, top, full):
    """Every lane's range shares ``R_f`` and null shares ``N_f``. In a lane of full rank
    (``full[lane] > 0``) ``N_f`` comes from Q's null-space columns (accurate when tiny); in
    one of lower rank ``R_f`` sums over the singular values above the rank tolerance
    ``max(m, n) eps top`` only and ``N_f = 1 - R_f`` (the numerical row space)."""
    n, m, lanes = V1.shape
    for f in range(n):
        for lane in range(lanes):
            rng[f, lane] = 0.0
            nul[f, lane] = 0.0
        for j in range(m):
            for lane in range(lanes):
                kept = s[j, lane] > max(m, n) * _EPS * top[lane]
                rng[f, lane] += V1[f, j, lane] * V1[f, j, lane] if kept else 0.0
        for i in range(m, n):
            for lane in range(lanes):
                nul[f, lane] += Qt[i, f, lane] * Qt[i, f, lane]
        for lane in range(lanes):
            nul[f, lane] = nul[f, lane] if full[lane] > 0.0 else 1.0 - rng[f, lane]


@nb.njit(cache=True, inline="always")
def _secular_start(nul, V1, dsq, W2, lam0):
    """Every joint's upper bound on its root in every lane, ``lam0_f = min_i dsq_i N_f /
    (N_f + w_fi^2)``, and ``W2[i, f] = w_fi^2``; arrays ``(..., lanes)``."""
    n, m, lanes = V1.shape
    for f in range(n):
        for lane in range(lanes):
            lam0[f, lane] = 1e300
    for j in range(m):
        for f in range(n):
            for lane in range(lanes):
                w2 = V1[f, j, lane] * V1[f, j, lane]
                W2[j, f, lane] = w2
                den = nul[f, lane] + w2
                cand = dsq[j, lane] * nul[f, lane] / (den if den > 0.0 else 1.0)
                lam0[f, lane] = min(lam0[f, lane], cand if den > 0.0 else 0.0)


@nb.njit(cache=True, inline="always")
def _secular_terms(lam, W2, dsq, A, A1):
    """``A_f(lam_f) = sum_i w_fi^2 / (dsq_i - lam_f)`` and its derivative for every joint of
    every lane, over the poles above ``lam_f`` (branch-free, so that the lanes vectorise)."""
    m, n, lanes = W2.shape
    for f in range(n):
        for lane in range(lanes):
            A[f, lane] = 0.0
            A1[f, lane] = 0.0
    for j in range(m):
        for f in range(n):
            for lane in range(lanes):
                w2 = W2[j, f, lane]
                den = dsq[j, lane] - lam[f, lane]
                use = w2 > 0.0 and den > 0.0
                inv = 1.0 / (den if use else 1.0)
                tt = w2 * inv if use else 0.0
                A[f, lane] += tt
                A1[f, lane] += tt * inv


@nb.njit(cache=True, inline="always")
def _newton_step(nul, A, A1, lam, lam0, live, top):
    """One Newton step of ``N_f / A_f(lam) = lam`` for every live joint of every lane, from
    the right and clipped to ``[0, lam0_f]``; a joint whose step moved ``lam`` by at most
    ``2 eps`` of itself is no longer live. Returns how many still are."""
    n, lanes = lam.shape
    going = 0.0
    for f in range(n):
        for lane in range(lanes):
            a = A[f, lane]
            ok = live[f, lane] > 0.0 and a > 0.0
            invA = 1.0 / (a if ok else 1.0)
            old = lam[f, lane]
            H = nul[f, lane] * invA - old
            dH = -nul[f, lane] * A1[f, lane] * invA * invA - 1.0
            step = max(H / dH, 0.0)
            new = min(max(old - step, 0.0), lam0[f, lane])
            d0 = top[lane] * top[lane]
            done = abs(new - old) <= 2.0 * _EPS * max(new, _EPS * d0)
            lam[f, lane] = new if ok else old
            live[f, lane] = 1.0 if ok and not done else 0.0
            going += live[f, lane]
    return going


@nb.njit(cache=True, inline="always")
def _secular_roots(nul, V1, dsq, W2, work, lam, full, top):
    """Every joint's smallest root of ``N_f / A_f(lam) = lam`` in every lane of full rank, by
    Newton's method from the right (monotone, no safeguard needed).

    One joint alone is a chain of dependent divisions (latency bound); every joint of every
    lane steps in lockstep instead (the lane loops vectorise), each stopping as it would
    alone.

    Args:
        nul: Null shares N_f (n, lanes).
        V1: Right singular vectors (n, m, lanes): row f holds the joint's components w_f.
        dsq: Squared singular values of J (m, lanes), in any order.
        W2: Work array (m, n, lanes).
        work: Work array (4, n, lanes).
        lam: Output (n, lanes): ``lam_f = (f sigma_m)^2``.
        full: 1.0 for a lane of full rank, 0.0 for one whose roots are not wanted (lanes).
        top: The largest singular value of each lane (lanes).
    """
    n, lanes = lam.shape
    lam0, A, A1, live = work[0], work[1], work[2], work[3]
    _secular_start(nul, V1, dsq, W2, lam0)
    for f in range(n):
        for lane in range(lanes):
            lam[f, lane] = lam0[f, lane]
            live[f, lane] = full[lane]
    for _it in range(60):
        _secular_terms(lam, W2, dsq, A, A1)
        if _newton_step(nul, A, A1, lam, lam0, live, top) == 0.0:
            break


@nb.njit(cache=True, inline="always")
def _nearest_poles(f, lam, dsq, best, bestden, near):
    """For joint ``f`` in every lane: the index of the pole closest above ``lam`` into
    ``best`` (as a float; ``bestden`` its distance), and 1.0 into ``near`` where a pole is
    within rounding of ``lam``."""
    m, lanes = dsq.shape
    for lane in range(lanes):
        best[lane] = 0.0
        bestden[lane] = 1e300
        near[lane] = 0.0
    for j in range(m):
        for lane in range(lanes):
            den = dsq[j, lane] - lam[f, lane]
            closer = den < bestden[lane]
            bestden[lane] = den if closer else bestden[lane]
            best[lane] = float(j) if closer else best[lane]
            near[lane] = 1.0 if den <= 4.0 * _EPS * dsq[j, lane] else near[lane]


@nb.njit(cache=True, inline="always")
def _direction_coefficients(f, lam, s, dsq, V1, ydir, work):
    """Joint ``f``'s ``y_i = sigma_i w_i / (sigma_i^2 - lam)`` in every lane; where a pole is
    within rounding of ``lam``, the poles' own directions (the nearest pole's if they give
    none, :func:`_nearest_poles`). ``ydir`` (m, lanes) gets ``y``, ``work[0]`` its norm;
    ``work[1:4]`` are work."""
    m, lanes = s.shape
    nf, best, near = work[0], work[1], work[3]
    _nearest_poles(f, lam, dsq, best, work[2], near)
    for lane in range(lanes):
        nf[lane] = 0.0
    for j in range(m):
        for lane in range(lanes):
            den = dsq[j, lane] - lam[f, lane]
            sw = s[j, lane] * V1[f, j, lane]
            at = sw if den <= 4.0 * _EPS * dsq[j, lane] else 0.0
            y = at if near[lane] > 0.0 else sw / den
            ydir[j, lane] = y
            nf[lane] += y * y
    for j in range(m):
        for lane in range(lanes):
            pole = 1.0 if best[lane] == float(j) else 0.0
            ydir[j, lane] = pole if nf[lane] == 0.0 else ydir[j, lane]
    for lane in range(lanes):
        nf[lane] = 1.0 if nf[lane] == 0.0 else math.sqrt(nf[lane])


@nb.njit(cache=True, inline="always")
def _oriented_direction(f, G, JL, ydir, u, work):
    """Joint ``f``'s direction in every lane, ``u = G y / |y|`` (``|y|`` in ``work[0]``; the
    columns of ``G`` in the order of ``y``), its sign along the locked column ``JL[:, f]``
    where that is defined, else with its largest entry positive (``work[1:4]`` are work)."""
    m, lanes = u.shape
    nf, dot, big, cn = work[0], work[1], work[2], work[3]
    for lane in range(lanes):
        dot[lane] = 0.0
        big[lane] = 0.0
        cn[lane] = 0.0
    for i in range(m):
        for lane in range(lanes):
            u[i, lane] = 0.0
        for j in range(m):
            for lane in range(lanes):
                u[i, lane] += G[i, j, lane] * ydir[j, lane]
        for lane in range(lanes):
            v = u[i, lane] / nf[lane]
            u[i, lane] = v
            col = JL[i, f, lane]
            dot[lane] += v * col
            cn[lane] += col * col
            big[lane] = v if abs(v) > abs(big[lane]) else big[lane]
    for lane in range(lanes):
        colnorm = max(math.sqrt(cn[lane]), 1.0)
        d = dot[lane]
        flip = d < 0.0 if abs(d) > 1e-9 * colnorm else big[lane] < 0.0
        dot[lane] = -1.0 if flip else 1.0
    for i in range(m):
        for lane in range(lanes):
            u[i, lane] *= dot[lane]


@nb.njit(cache=True)
def _times_power_of_two(x, e):
    """``x * 2**e``, exactly as ``np.ldexp`` rounds: one product, or two when ``2**e`` is not a
    normal float (the first then is exact and only the second rounds)."""
    if -1000 <= e <= 1000:
        return x * math.ldexp(1.0, e)
    half = e // 2
    return x * math.ldexp(1.0, half) * math.ldexp(1.0, e - half)


@nb.njit(cache=True)
def _load_scaled(J, Js, W):
    """``Js = J 2^-e`` and ``W = Js^T``, ``2^(e-1) <= max |J| < 2^e`` (exact); returns ``e``
    (0 for J = 0).

    The measures of the scaled Jacobian are those of J over ``2^e``, from denormals to 1e308,
    and no square in the kernel overflows or underflows.
    """
    m, n = J.shape
    peak = 0.0
    for j in range(m):
        for i in range(n):
            peak = max(peak, abs(J[j, i]))
    e = math.frexp(peak)[1] if peak > 0.0 else 0
    if -1000 <= e <= 1000:
        scale = math.ldexp(1.0, -e)
        for j in range(m):
            for i in range(n):
                v = J[j, i] * scale
                Js[j, i] = v
                W[i, j] = v
    else:
        for j in range(m):
            for i in range(n):
                v = _times_power_of_two(J[j, i], -e)
                Js[j, i] = v
                W[i, j] = v
    return e


@nb.njit(cache=True, inline="always")
def _finish_outputs(sig, locked, rng, nul, rel, zero_rtol):
    """The reported measures of one scaled pose, in place: values at most ``zero_rtol``
    sigma_1 are 0, shares clipped to [0, 1], relative manipulability ``sqrt(N_f)`` where J
    has full rank. Returns ``(full_rank, critical joint, worst case, index)``."""
    m = sig.shape[0]
    n = locked.shape[0]
    tol = zero_rtol * sig[0]
    full = sig[m - 1] > tol
    crit = 0
    for f in range(n):
        if not locked[f] > tol:
            locked[f] = 0.0
        if locked[f] < locked[crit]:
            crit = f
        rng[f] = min(max(rng[f], 0.0), 1.0)
        nul[f] = min(max(nul[f], 0.0), 1.0)
        r = math.sqrt(nul[f]) if full else 0.0
        rel[f] = r if r > zero_rtol else 0.0
    for j in range(m):
        if not sig[j] > tol:
            sig[j] = 0.0
    worst = locked[crit]
    index = worst / sig[0] if sig[0] > 0.0 else 0.0
    return full, crit, worst, index


def single_failure_batch(J, zero_rtol, directions=True):
    """Every single-failure measure of a batch of Jacobians ``(B, m, n)`` with ``n > m``
    (the worst directions only if ``directions``: their step is skipped otherwise).

    Each Jacobian is scaled by a power of two inside the kernel (:func:`_load_scaled`) and its
    results scaled back, so they are those of J at any scale. Values at most ``zero_rtol``
    times sigma_1 are reported as 0 (``ftarm.measures.locked.ZERO_RTOL``). Blocks of
    :data:`_BLOCK` poses run on ``numba.get_num_threads()`` threads (:func:`ftarm._threads.sized`
    sets it), handed out one at a time (:func:`ftarm._threads.run_blocks`).

    Returns:
        ``(sigma (B, m), locked (B, n), directions (B, n, m) or (0, n, m) without
        ``directions``, range_share (B, n),
        null_share (B, n), relative_manipulability (B, n), worst_case (B,),
        critical (B,), index (B,), exponent (B,), share_redo (B,))``: directions are
        oriented along the locked column; ``exponent`` is the power of two each Jacobian was
        scaled by; ``share_redo`` marks the Jacobians rank deficient only at ``zero_rtol``,
        whose shares the caller takes from an SVD of the numerical row space.
    """
    from ftarm._threads import run_blocks

    J = np.ascontiguousarray(J, dtype=np.float64)
    nb_, m, n = J.shape
    out = _outputs(nb_, m, n, directions)
    rtol = float(zero_rtol)
    steps = STEPS if directions else VALUE_STEPS

    def block(k: int) -> None:
        _run_steps(J, rtol, k * _BLOCK, min(nb_, (k + 1) * _BLOCK), out, steps)

    run_blocks(block, (nb_ + _BLOCK - 1) // _BLOCK, nb.get_num_threads())
    return out


@nb.njit(cache=True, inline="always")
def _report(b, e, zero_rtol, sig, locked, rng, nul, rel, worst, crit, index, expo, redo):
    """Pose ``b``'s reported measures (:func:`_finish_outputs`), scaled back by ``2**e``."""
    m = sig.shape[1]
    n = locked.shape[1]
    s0 = sig[b, 0]
    last = sig[b, m - 1]
    redo[b] = last <= zero_rtol * s0 and last > max(m, n) * _EPS * s0
    _, crit[b], worst[b], index[b] = _finish_outputs(
        sig[b], locked[b], rng[b], nul[b], rel[b], zero_rtol
    )
    expo[b] = e
    if -1000 <= e <= 1000:
        scale = math.ldexp(1.0, e)
        for j in range(m):
            sig[b, j] *= scale
        for f in range(n):
            locked[b, f] *= scale
        worst[b] *= scale
    else:
        for j in range(m):
            sig[b, j] = _times_power_of_two(sig[b, j], e)
        for f in range(n):
            locked[b, f] = _times_power_of_two(locked[b, f], e)
        worst[b] = _times_power_of_two(worst[b], e)


@nb.njit(cache=True, nogil=True)
def _report_poses(
    lo, hi, start, es, zero_rtol, sig, locked, rng, nul, rel, worst, crit, index, expo, redo
):  # fmt: skip
    """:func:`_report` of poses ``lo`` to ``hi - 1`` (``es`` holds the exponents from pose
    ``start`` on): compiled on its own, without fast-math (its scaling is exact, its
    comparisons and one division IEEE's), and called once per group of lanes."""
    for b in range(lo, hi):
        _report(
            b, es[b - start], zero_rtol, sig, locked, rng, nul, rel, worst, crit, index, expo, redo
        )


@nb.njit(cache=True, nogil=True)
def _load_kernel(J, start, stop, Js, es, WL):
    """Step 0 of poses ``start`` to ``stop - 1``: pose ``b``'s scaled copy into ``Js[b -
    start]`` and its exponent into ``es``, and its transpose into the lane layout ``WL``
    (groups, n, m, lanes), a group's missing lanes padded with its last pose."""
    m, n = J.shape[1], J.shape[2]
    lanes = WL.shape[3]
    W = np.empty((n, m))
    for g in range(WL.shape[0]):
        first = start + g * lanes
        count = min(lanes, stop - first)
        for lane in range(lanes):
            k = first + min(lane, count - 1) - start
            es[k] = _load_scaled(J[start + k], Js[k], W)
            for i in range(n):
                for j in range(m):
                    WL[g, i, j, lane] = W[i, j]


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _qr_kernel(WL, QL, wv, work):
    """Step 1 on every group of lanes: ``WL[g]`` gets R on top, ``QL[g]`` the transposed
    Q (:func:`_householder_lanes`)."""
    for g in range(WL.shape[0]):
        _householder_lanes(WL[g], QL[g], wv, work)


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _sweeps_kernel(WL, BL, GL, work):
    """Step 2 on every group of lanes: ``BL[g]`` starts as the m x m factor R of ``WL[g]``
    (zero rows below it), ``GL[g]`` as the identity, and ends as ``R G`` and ``G``
    (:func:`_jacobi_lanes`)."""
    for g in range(BL.shape[0]):
        _start_sweeps(WL[g], BL[g], GL[g])
        _jacobi_sweeps(BL[g], GL[g], work, True)


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _sweeps_rows_kernel(WL, BL, GL, work):
    """:func:`_sweeps_kernel` for m > :data:`_ROWS` rows (no task space has them: compiled
    only if a caller's Jacobians do, not by a command's warm-up)."""
    for g in range(BL.shape[0]):
        _start_sweeps(WL[g], BL[g], GL[g])
        _jacobi_lanes(BL[g], GL[g], work)


@nb.njit(cache=True, inline="always")
def _start_sweeps(W, B, G):
    """``B`` (rows, m, lanes) set to the m x m factor R on top of ``W`` (zero rows below it),
    ``G`` to the identity."""
    rows, m, lanes = B.shape
    for i in range(rows):
        for j in range(m):
            for lane in range(lanes):
                B[i, j, lane] = W[i, j, lane] if i <= j else 0.0
                G[i, j, lane] = 1.0 if i == j else 0.0


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _roots_kernel(QL, BL, S, V, R, T):
    """Step 3 on every group of lanes at once (the results of its full-rank lanes
    meaningful): the singular values into ``S[g]`` (m, lanes; unsorted), the right singular
    vectors into ``V[g]`` (n, m, lanes), the range and null shares and the squared locked
    values into ``R[g]`` (3, n, lanes), and the largest and smallest singular value and
    whether the lane has full rank (1.0 or 0.0) into ``T[g]`` (3, lanes)."""
    n, m, lanes = V.shape[1], V.shape[2], V.shape[3]
    dsq = np.empty((m, lanes))
    ydir = np.empty((m, lanes))
    W2 = np.empty((m, n, lanes))
    work = np.empty((4, n, lanes))
    iv = np.empty(lanes)
    for g in range(V.shape[0]):
        top, low, full = T[g, 0], T[g, 1], T[g, 2]
        _lane_values(BL[g], S[g], top, low)
        for lane in range(lanes):
            full[lane] = 1.0 if low[lane] > max(m, n) * _EPS * top[lane] else 0.0
        _lane_vectors(QL[g], BL[g], S[g], dsq, V[g], R[g, 0], R[g, 1], ydir, iv, top, full)
        _secular_roots(R[g, 1], V[g], dsq, W2, work, R[g, 2], full, top)


@nb.njit(cache=True, inline="always")
def _lane_directions(G, JL, s, V1, lam, D, LS, work):
    """Every joint's direction in every lane of a group into ``D`` (joint, row, lane), from
    :func:`_roots_kernel`'s ``s``, ``V1`` and ``lam``; ``LS`` (3, m, lanes) and ``work`` (4,
    lanes) are work."""
    m, lanes = s.shape
    dsq, ydir, u = LS[0], LS[1], LS[2]
    for j in range(m):
        for lane in range(lanes):
            dsq[j, lane] = s[j, lane] * s[j, lane]
    for f in range(V1.shape[0]):
        _direction_coefficients(f, lam, s, dsq, V1, ydir, work)
        _oriented_direction(f, G, JL, ydir, u, work)
        for i in range(m):
            for lane in range(lanes):
                D[f, i, lane] = u[i, lane]


@nb.njit(cache=True, inline="always")
def _lane_pose(lane, b, s, R, T, D, G, y, order, sig, locked, dirs, rng, nul):
    """One lane's results of :func:`_roots_kernel` and :func:`_directions_kernel` into pose
    ``b``'s output rows: singular values sorted, locked values at most the rank tolerance 0;
    where J is rank deficient, every locked value 0 and every direction the lost one (the
    left singular vector of the smallest singular value, ``G``'s column). No direction is
    written where ``dirs`` holds none (its step was skipped)."""
    m = s.shape[0]
    n = R.shape[1]
    for j in range(m):
        y[j] = s[j, lane]
    _sort_values(y, order, sig[b])
    lost = order[m - 1]
    full = T[2, lane] > 0.0
    tol = max(m, n) * _EPS * T[0, lane]
    for f in range(n):
        val = math.sqrt(R[2, f, lane])
        locked[b, f] = val if full and val > tol else 0.0
        rng[b, f] = R[0, f, lane]
        nul[b, f] = R[1, f, lane]
    if dirs.shape[0] == 0:
        return
    for f in range(n):
        for i in range(m):
            dirs[b, f, i] = D[f, i, lane] if full else G[i, lost, lane]


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _directions_kernel(Js, GL, S, V, R, DL):
    """Step 3's directions on every group of lanes at once: every joint's worst direction
    in every lane into ``DL[g]`` (joint, row, lane; :func:`_lane_directions`), from the
    scaled Jacobians ``Js`` of the block and :func:`_roots_kernel`'s results (a group's
    missing lanes are its last pose again)."""
    m, n = Js.shape[1], Js.shape[2]
    lanes = GL.shape[3]
    JL = np.empty((m, n, lanes))
    LS = np.empty((3, m, lanes))
    work = np.empty((4, lanes))
    for g in range(GL.shape[0]):
        first = g * lanes
        count = min(lanes, Js.shape[0] - first)
        for lane in range(lanes):
            k = first + min(lane, count - 1)
            for i in range(m):
                for f in range(n):
                    JL[i, f, lane] = Js[k, i, f]
        _lane_directions(GL[g], JL, S[g], V[g], R[g, 2], DL[g], LS, work)


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _finish_kernel(
    es, GL, S, R, T, DL, zero_rtol, start, stop,
    sig, locked, dirs, rng, nul, rel, worst, crit, index, expo, redo,
):  # fmt: skip
    """Step 4 of poses ``start`` to ``stop - 1`` from the arrays of the steps before it,
    into the output arrays: each pose's results (:func:`_lane_pose`; the directions of
    :func:`_directions_kernel` only if ``dirs`` has rows), and each group's reported
    measures (:func:`_report_poses`)."""
    m = S.shape[1]
    lanes = S.shape[2]
    y = np.empty(m)
    order = np.empty(m, dtype=np.int64)
    for g in range(S.shape[0]):
        first = g * lanes
        count = min(lanes, stop - start - first)
        for lane in range(count):
            b = start + first + lane
            _lane_pose(
                lane, b, S[g], R[g], T[g], DL[g], GL[g], y, order, sig, locked, dirs, rng, nul
            )
        _report_poses(
            start + first, start + first + count, start, es, zero_rtol,
            sig, locked, rng, nul, rel, worst, crit, index, expo, redo,
        )  # fmt: skip


#: The steps of the kernel in the order they run, each compiled and cached on its own (a
#: warm-up can compile them in different processes at once: :func:`compile_step`).
STEPS = ("load", "qr", "sweeps", "roots", "directions", "finish")

#: The steps of the measures without the worst directions (``directions=False``).
VALUE_STEPS = tuple(step for step in STEPS if step != "directions")


def _outputs(count, m, n, directions=True):
    """The output arrays of :func:`single_failure_batch` for ``count`` poses (no rows of
    directions without ``directions``)."""
    return (
        np.empty((count, m)),
        np.empty((count, n)),
        np.empty((count if directions else 0, n, m)),
        np.empty((count, n)),
        np.empty((count, n)),
        np.empty((count, n)),
        np.empty(count),
        np.empty(count, dtype=np.int64),
        np.empty(count),
        np.empty(count, dtype=np.int64),
        np.zeros(count, dtype=np.bool_),
    )


def _block_arrays(J, start, stop):
    """The arrays the steps pass on for poses ``start`` to ``stop - 1`` of ``J``: scaled
    copies, exponents, the lane layouts of W (then R), Q, B and G, those of
    :func:`_roots_kernel`'s results (S, V, R, T) and of the directions (D)."""
    _, m, n = J.shape
    size = stop - start
    groups = (size + _LANES - 1) // _LANES
    rows = max(m, _ROWS)  # rows of R below m are zero: the sweeps' fast path
    return (
        np.zeros((size, m, n)),
        np.zeros(size, dtype=np.int64),
        np.zeros((groups, n, m, _LANES)),
        np.zeros((groups, n, n, _LANES)),
        np.zeros((groups, rows, m, _LANES)),
        np.zeros((groups, rows, m, _LANES)),
        np.zeros((groups, m, _LANES)),
        np.zeros((groups, n, m, _LANES)),
        np.zeros((groups, 3, n, _LANES)),
        np.zeros((groups, 3, _LANES)),
        np.zeros((groups, n, m, _LANES)),
    )


def _run_steps(J, zero_rtol, start, stop, out, steps=STEPS, arrays=None):
    """Poses ``start`` to ``stop - 1`` of :func:`single_failure_batch` into its output arrays
    ``out``: the compiled ``steps`` one after the other, each over the whole block (they
    release the GIL, so threads run blocks side by side), on ``arrays`` (default: new
    :func:`_block_arrays`).

    Each step is a kernel that no other compiled function calls: numba links a compiled
    callee's code into its caller and LLVM optimises it there once more, and the machine code
    of a caller loaded from the cache then differs from that of the same caller compiled in
    the process (rounding differences of 1e-15 sigma_1 between a first run and the next, or
    between a process and a Dask worker). The fast-math helpers are inlined into their step
    instead, so every process runs the same code.
    """
    n = J.shape[2]
    arrays = _block_arrays(J, start, stop) if arrays is None else arrays
    Js, es, WL, QL, BL, GL, S, V, R, T, DL = arrays
    if "load" in steps:
        _load_kernel(J, start, stop, Js, es, WL)
    if "qr" in steps:
        _qr_kernel(WL, QL, np.zeros((n, _LANES)), np.zeros((3, _LANES)))
    if "sweeps" in steps:
        sweeps = _sweeps_kernel if BL.shape[1] == _ROWS else _sweeps_rows_kernel
        sweeps(WL, BL, GL, np.zeros((5, _LANES)))
    if "roots" in steps:
        _roots_kernel(QL, BL, S, V, R, T)
    if "directions" in steps:
        _directions_kernel(Js, GL, S, V, R, DL)
    if "finish" in steps:
        _finish_kernel(es, GL, S, R, T, DL, zero_rtol, start, stop, *out)


def compile_step(step):
    """Compile (or load from the cache) step ``step`` of :data:`STEPS` for the very types
    :func:`single_failure_batch` passes it, on one pose of zeros."""
    if step not in STEPS:
        raise ValueError(f"unknown step {step!r}; valid: {', '.join(STEPS)}")
    J = np.zeros((1, 1, 2))
    _run_steps(J, 1e-12, 0, 1, _outputs(1, 1, 2), (step,))


def single_failure_measures(J):
    """``(sigma, locked, directions, range_share, null_share)`` of :func:`single_failure_batch`
    at the default zero tolerance (1e-12 of sigma_1): the measures the tests and benchmarks
    compare with one SVD per locked column."""
    return single_failure_batch(J, 1e-12)[:5]
