r"""Compiled (numba) Jacobians of a batch of poses of a revolute/prismatic chain.

Forward kinematics from Pinocchio's joint placements and axes, columns
:math:`(\omega_i \times (p - o_i), \omega_i)` or :math:`(a_i, 0)` in
``LOCAL_WORLD_ALIGNED``; tests compare them with Pinocchio's own.
"""

from __future__ import annotations

import math
import warnings

import numba as nb
import numpy as np
from numba.core.errors import NumbaPerformanceWarning

# The block kernels ask for numba's parallel pipeline without a parallel loop on purpose (see
# _jacobians_kernel); numba's note that it made none would be a stray line on the first run.
warnings.filterwarnings(
    "ignore",
    message=r"(?s).*'parallel=True' was specified but no transformation",
    category=NumbaPerformanceWarning,
)


@nb.njit(cache=True, inline="always")
def _place_joint(R, p, T, place_R, place_p, axis, i, origins, axes):
    """Joint ``i``'s frame: ``p += R pp``, ``T = R Rp``; its origin and world axis."""
    for r in range(3):
        p[r] += R[r, 0] * place_p[i, 0] + R[r, 1] * place_p[i, 1] + R[r, 2] * place_p[i, 2]
    for r in range(3):
        for c in range(3):
            T[r, c] = (
                R[r, 0] * place_R[i, 0, c] + R[r, 1] * place_R[i, 1, c] + R[r, 2] * place_R[i, 2, c]
            )
    k0 = axis[i, 0]
    k1 = axis[i, 1]
    k2 = axis[i, 2]
    for r in range(3):
        origins[i, r] = p[r]
        axes[i, r] = T[r, 0] * k0 + T[r, 1] * k1 + T[r, 2] * k2


@nb.njit(cache=True, inline="always")
def _rotate(R, T, k0, k1, k2, th):
    """``R = T Rot(k, th)`` (Rodrigues' formula, unit axis ``k``)."""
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


@nb.njit(cache=True, inline="always")
def _move_joint(R, p, T, axes, axis, i, th, prismatic):
    """Apply joint ``i``'s motion ``th`` [rad or m] to the frame ``(T, p)``, into ``R``."""
    if prismatic:
        for r in range(3):
            p[r] += axes[i, r] * th
            for c in range(3):
                R[r, c] = T[r, c]
    else:
        _rotate(R, T, axis[i, 0], axis[i, 1], axis[i, 2], th)


@nb.njit(cache=True, inline="always")
def _columns(out, R, p, tip_p, origins, axes, prismatic):
    """The Jacobian's columns ``(a x (tip - o), a)`` or ``(a, 0)`` into ``out (6, n)``."""
    tip0 = p[0] + R[0, 0] * tip_p[0] + R[0, 1] * tip_p[1] + R[0, 2] * tip_p[2]
    tip1 = p[1] + R[1, 0] * tip_p[0] + R[1, 1] * tip_p[1] + R[1, 2] * tip_p[2]
    tip2 = p[2] + R[2, 0] * tip_p[0] + R[2, 1] * tip_p[1] + R[2, 2] * tip_p[2]
    for i in range(axes.shape[0]):
        a0 = axes[i, 0]
        a1 = axes[i, 1]
        a2 = axes[i, 2]
        if prismatic[i]:
            out[0, i] = a0
            out[1, i] = a1
            out[2, i] = a2
        else:
            r0 = tip0 - origins[i, 0]
            r1 = tip1 - origins[i, 1]
            r2 = tip2 - origins[i, 2]
            out[0, i] = a1 * r2 - a2 * r1
            out[1, i] = a2 * r0 - a0 * r2
            out[2, i] = a0 * r1 - a1 * r0
            out[3, i] = a0
            out[4, i] = a1
            out[5, i] = a2


@nb.njit(cache=True, inline="always")
def _forward(R, p, T, place_R, place_p, axis, q, prismatic, origins, axes):
    """The last joint's frame ``(R, p)`` at ``q``, from the identity, with every joint's
    origin and axis in the base frame (``origins``, ``axes``)."""
    for r in range(3):
        p[r] = 0.0
        for c in range(3):
            R[r, c] = 1.0 if r == c else 0.0
    for i in range(q.shape[0]):
        _place_joint(R, p, T, place_R, place_p, axis, i, origins, axes)
        _move_joint(R, p, T, axes, axis, i, q[i], prismatic[i])


#: Poses per block of the batch kernels (:func:`ftarm._threads.run_blocks` hands them out).
BLOCK = 1024


@nb.njit(cache=True, nogil=True, parallel=True)  # no prange: see the docstring
def _jacobians_kernel(Q, place_R, place_p, axis, prismatic, tip_p, start, stop, out):
    """Poses ``start`` to ``stop - 1`` of :func:`chain_jacobians` into ``out``, compiled (it
    releases the GIL, so threads run blocks side by side). C-contiguous float64 arrays and a
    boolean ``prismatic`` only: one specialisation to compile and cache.

    ``parallel=True`` without a ``prange``: no parallel loop is made (nothing to compile for
    it), but numba's parallel pipeline gives this loop the speed of main's parfor kernel
    (1.4x to 1.5x a plain ``njit`` of the same loop, the same bits), and the whole compiles
    in 2.8 s of CPU against 5.9 s with the parfor."""
    n = Q.shape[1]
    R = np.empty((3, 3))
    T = np.empty((3, 3))
    p = np.empty(3)
    origins = np.empty((n, 3))
    axes = np.empty((n, 3))
    for b in range(start, stop):
        _forward(R, p, T, place_R, place_p, axis, Q[b], prismatic, origins, axes)
        _columns(out[b], R, p, tip_p, origins, axes, prismatic)


def chain_jacobians(Q, place_R, place_p, axis, prismatic, tip_R, tip_p):
    """Spatial Jacobians ``(B, 6, n)`` of a serial chain in ``LOCAL_WORLD_ALIGNED``.

    Blocks of :data:`BLOCK` poses run on ``numba.get_num_threads()`` threads
    (:func:`ftarm._threads.sized` sets it), handed out one at a time
    (:func:`ftarm._threads.run_blocks`); each pose's arithmetic is its own, so the result does
    not depend on the blocks or threads.

    Args:
        Q: Joint values ``(B, n)`` [rad or m].
        place_R, place_p: Each joint's placement in its parent joint's frame.
        axis: Each joint's unit axis in its own frame ``(n, 3)``.
        prismatic: Whether each joint is prismatic ``(n,)``.
        tip_R, tip_p: The tip frame's placement in the last joint's frame (the rotation
            does not move the tip point, so only ``tip_p`` enters the columns).
    """
    from ftarm._threads import run_blocks

    Q, place_R, place_p, axis, tip_p = _plain(Q, place_R, place_p, axis, tip_p)
    prismatic = np.ascontiguousarray(prismatic, dtype=np.bool_)
    nb_, n = Q.shape
    out = np.zeros((nb_, 6, n))

    def block(k):
        stop = min(nb_, (k + 1) * BLOCK)
        _jacobians_kernel(Q, place_R, place_p, axis, prismatic, tip_p, k * BLOCK, stop, out)

    run_blocks(block, (nb_ + BLOCK - 1) // BLOCK, nb.get_num_threads())
    return out


def _plain(*arrays):
    """Each array as C-contiguous float64 (a copy only where it is not already)."""
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)


@nb.njit(cache=True)
def chain_kinematics(Q, place_R, place_p, axis, prismatic, tip_R, tip_p):
    """Tip placements and spatial Jacobians of a batch of poses, in one pass, on one thread.

    The same forward kinematics as :func:`chain_jacobians` (arguments alike), for iterative
    solvers (:mod:`ftarm.arm.ik`) that call it on small batches many times: a parallel kernel's
    fork and join on every call then costs more than it saves, badly so on a loaded machine.
    Parallel work comes from running chunks side by side (:mod:`ftarm.executor`).

    Returns:
        ``(R, p, J)``: tip rotations ``(B, 3, 3)``, tip positions ``(B, 3)`` [m] and
        spatial Jacobians ``(B, 6, n)`` in ``LOCAL_WORLD_ALIGNED``.
    """
    nb_, n = Q.shape
    rot = np.empty((nb_, 3, 3))
    pos = np.empty((nb_, 3))
    jac = np.zeros((nb_, 6, n))
    R = np.empty((3, 3))
    T = np.empty((3, 3))
    p = np.empty(3)
    origins = np.empty((n, 3))
    axes = np.empty((n, 3))
    for b in range(nb_):
        for r in range(3):
            p[r] = 0.0
            for c in range(3):
                R[r, c] = 1.0 if r == c else 0.0
        for i in range(n):
            _place_joint(R, p, T, place_R, place_p, axis, i, origins, axes)
            _move_joint(R, p, T, axes, axis, i, Q[b, i], prismatic[i])
        _columns(jac[b], R, p, tip_p, origins, axes, prismatic)
        for r in range(3):
            pos[b, r] = p[r] + R[r, 0] * tip_p[0] + R[r, 1] * tip_p[1] + R[r, 2] * tip_p[2]
            for c in range(3):
                rot[b, r, c] = R[r, 0] * tip_R[0, c] + R[r, 1] * tip_R[1, c] + R[r, 2] * tip_R[2, c]
    return rot, pos, jac
