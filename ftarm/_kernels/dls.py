r"""Compiled (numba) damped least-squares steps for batches of inverse-kinematics problems.

:func:`task_errors` turns tip placements into task errors, :func:`dls_steps` takes one step
per problem (:mod:`ftarm.arm.ik` describes the iteration). Both run on one thread: an iterative
solver calls them many times on shrinking batches (see :func:`ftarm._kernels.chain.
chain_kinematics`). Each problem's arithmetic is its own, so its answer does not depend on
the batch. ``tests/arm/test_ik.py`` checks both against NumPy.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _log3(R, out):
    """Rotation vector of a rotation matrix (``log3``) into ``out (3,)`` [rad]."""
    c = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    vx = 0.5 * (R[2, 1] - R[1, 2])  # sin(th) times the axis
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    sn = math.sqrt(vx * vx + vy * vy + vz * vz)
    th = math.atan2(sn, c)
    if th < 1e-6:
        out[0], out[1], out[2] = vx, vy, vz
        return
    if th < math.pi - 1e-4:
        k = th / sn
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return
    # Near a half turn: the axis from the symmetric part (M = (1 - c) a aᵀ), the sign from
    # the skew part (sin(th) a).
    m00, m11, m22 = R[0, 0] - c, R[1, 1] - c, R[2, 2] - c
    m01 = 0.5 * (R[0, 1] + R[1, 0])
    m02 = 0.5 * (R[0, 2] + R[2, 0])
    m12 = 0.5 * (R[1, 2] + R[2, 1])
    if m00 >= m11 and m00 >= m22:
        ax, ay, az = m00, m01, m02
        big = m00
    elif m11 >= m22:
        ax, ay, az = m01, m11, m12
        big = m11
    else:
        ax, ay, az = m02, m12, m22
        big = m22
    k = th / math.sqrt(max(big * (1.0 - c), 1e-300))
    if ax * vx + ay * vy + az * vz < 0.0:
        k = -k
    out[0], out[1], out[2] = k * ax, k * ay, k * az


@nb.njit(cache=True)
def task_errors(rot, pos, goal_p, goal_R, linear, length, angular):
    """Task errors of tip placements against goals.

    Args:
        rot, pos: Tip rotations ``(B, 3, 3)`` and positions ``(B, 3)`` [m].
        goal_p: Goal values of the linear rows ``(B, k)`` [m].
        goal_R: Goal rotations ``(B, 3, 3)`` (unused without angular rows).
        linear: The linear rows kept, indices into x, y, z ``(k,)``.
        length: The task's L [m].
        angular: Whether the task has the three angular rows.

    Returns:
        ``(e (B, m), position (B,) [m], orientation (B,) [rad])``: ``e`` is the position
        error over L, then the rotation vector of ``R R_goal^T`` (world axes).
    """
    B = pos.shape[0]
    k = linear.shape[0]
    m = k + (3 if angular else 0)
    e = np.zeros((B, m))
    ep = np.zeros(B)
    eo = np.zeros(B)
    E = np.empty((3, 3))
    w = np.empty(3)
    for b in range(B):
        s = 0.0
        for i in range(k):
            d = pos[b, linear[i]] - goal_p[b, i]
            s += d * d
            e[b, i] = d / length
        ep[b] = math.sqrt(s)
        if angular:
            for r in range(3):
                for c in range(3):
                    E[r, c] = (
                        rot[b, r, 0] * goal_R[b, c, 0]
                        + rot[b, r, 1] * goal_R[b, c, 1]
                        + rot[b, r, 2] * goal_R[b, c, 2]
                    )
            _log3(E, w)
            e[b, k], e[b, k + 1], e[b, k + 2] = w[0], w[1], w[2]
            eo[b] = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    return e, ep, eo


@nb.njit(cache=True, inline="always")
def _damped_gram(J, use, lam2, A):
    """``A = J Jᵀ + lam2 I`` over the columns ``use``, in the lower triangle of ``A``."""
    m, n = J.shape
    for r in range(m):
        for c in range(r + 1):
            s = 0.0
            for j in range(n):
                if use[j]:
                    s += J[r, j] * J[c, j]
            A[r, c] = s
        A[r, r] += lam2


@nb.njit(cache=True, inline="always")
def _cholesky_in_place(A):
    """``A = L Lᵀ``, with L written over the lower triangle of ``A``."""
    m = A.shape[0]
    for r in range(m):
        for c in range(r + 1):
            s = A[r, c]
            for k in range(c):
                s -= A[r, k] * A[c, k]
            A[r, c] = math.sqrt(max(s, 1e-300)) if r == c else s / A[c, c]


@nb.njit(cache=True, inline="always")
def _cholesky_solve(A, e, y):
    """``y = (L Lᵀ)⁻¹ e`` for the factor L in the lower triangle of ``A``."""
    m = A.shape[0]
    for r in range(m):
        s = e[r]
        for k in range(r):
            s -= A[r, k] * y[k]
        y[r] = s / A[r, r]
    for r in range(m - 1, -1, -1):
        s = y[r]
        for k in range(r + 1, m):
            s -= A[k, r] * y[k]
        y[r] = s / A[r, r]


@nb.njit(cache=True, inline="always")
def _solve_step(J, e, lam2, use, A, y, dq):
    """``dq = Jᵀ (J Jᵀ + lam2 I)⁻¹ e`` over the columns ``use`` (Cholesky of the m x m)."""
    m, n = J.shape
    _damped_gram(J, use, lam2, A)
    _cholesky_in_place(A)
    _cholesky_solve(A, e, y)
    for j in range(n):
        s = 0.0
        if use[j]:
            for r in range(m):
                s += J[r, j] * y[r]
        dq[j] = s


@nb.njit(cache=True, inline="always")
def _drop_blocked(q, dq, use, lower, upper, limited):
    """Drop from ``use`` the limited joints at a limit that the step ``-dq`` pushes outward;
    True when any was dropped (the step must be redone)."""
    again = False
    for j in range(q.shape[0]):
        low = q[j] <= lower[j] + 1e-12 and dq[j] > 0.0
        high = q[j] >= upper[j] - 1e-12 and dq[j] < 0.0
        if use[j] and limited[j] and (low or high):
            use[j] = False
            again = True
    return again


@nb.njit(cache=True, inline="always")
def _take_step(q, dq, locked, lower, upper, limited, unit, max_step):
    """``q -= dq`` scaled to a norm of at most ``max_step``, clipped to the limits (wrapped for
    unlimited joints); the locked joint keeps its value exactly."""
    n = q.shape[0]
    norm = 0.0
    for j in range(n):
        norm += dq[j] * dq[j]
    norm = math.sqrt(norm)
    scale = max_step / norm if norm > max_step else 1.0
    for j in range(n):
        if j == locked:
            continue  # exactly its lock value, never wrapped or clipped
        v = q[j] - scale * dq[j] * unit[j]
        if limited[j]:
            v = min(upper[j], max(lower[j], v))
        else:
            v = lower[j] + (v - lower[j]) % (2.0 * math.pi)
        q[j] = v


@nb.njit(cache=True)
def dls_steps(J, e, locked, Q, lower, upper, limited, unit, max_step):
    """One damped least-squares step per problem, within the joint limits, in place on ``Q``.

    Args:
        J: Task Jacobians ``(B, m, n)``, unitless.
        e: Task errors ``(B, m)``, unitless (:func:`task_errors`).
        locked: The locked joint of each problem ``(B,)``, -1 for none (its column is unused).
        Q: Configurations ``(B, n)`` [rad or m]; updated.
        lower, upper: Joint limits ``(n,)``.
        limited: Which joints have limits ``(n,)``; the others wrap into ``[lower, lower +
            2 pi)``.
        unit: Joint units per unitless step ``(n,)`` (1, or L for prismatic joints).
        max_step: Largest norm of the unitless step.
    """
    B, m, n = J.shape
    A = np.empty((m, m))
    y = np.empty(m)
    dq = np.empty(n)
    use = np.empty(n, dtype=np.bool_)
    for b in range(B):
        s = 0.0
        for r in range(m):
            s += e[b, r] * e[b, r]
        lam2 = 0.5 * s + 1e-9
        for j in range(n):
            use[j] = j != locked[b]
        _solve_step(J[b], e[b], lam2, use, A, y, dq)
        # A joint at a limit that the step pushes outward drops out; the step is redone.
        if _drop_blocked(Q[b], dq, use, lower, upper, limited):
            _solve_step(J[b], e[b], lam2, use, A, y, dq)
        _take_step(Q[b], dq, locked[b], lower, upper, limited, unit, max_step)
