r"""Compiled (numba) tip poses of a batch of poses of a revolute/prismatic chain.

The forward kinematics of :mod:`ftarm._kernels.chain` (the same placements, axes and inline
helpers), keeping only the tip frame: its position and rotation in the base frame. The
workspace map bins millions of sampled poses by where their tip lands; tests compare the
result with Pinocchio's ``framesForwardKinematics``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ftarm._kernels.chain import BLOCK, _forward, _plain


@nb.njit(cache=True, nogil=True, parallel=True)  # no prange: see the docstring
def _tip_poses_kernel(Q, place_R, place_p, axis, prismatic, tip_R, tip_p, start, stop, pos, rot):
    """Poses ``start`` to ``stop - 1`` of :func:`chain_tip_poses` into ``pos`` and ``rot``,
    compiled (it releases the GIL, so threads run blocks side by side; ``parallel=True``
    without a ``prange`` as :func:`ftarm._kernels.chain._jacobians_kernel`)."""
    n = Q.shape[1]
    R = np.empty((3, 3))
    T = np.empty((3, 3))
    p = np.empty(3)
    origins = np.empty((n, 3))
    axes = np.empty((n, 3))
    # the tip's placement in locals: the stores into pos and rot then need no reloads
    t0, t1, t2 = tip_p[0], tip_p[1], tip_p[2]
    a00, a01, a02 = tip_R[0, 0], tip_R[0, 1], tip_R[0, 2]
    a10, a11, a12 = tip_R[1, 0], tip_R[1, 1], tip_R[1, 2]
    a20, a21, a22 = tip_R[2, 0], tip_R[2, 1], tip_R[2, 2]
    for b in range(start, stop):
        _forward(R, p, T, place_R, place_p, axis, Q[b], prismatic, origins, axes)
        for r in range(3):
            r0, r1, r2 = R[r, 0], R[r, 1], R[r, 2]
            pos[b, r] = p[r] + r0 * t0 + r1 * t1 + r2 * t2
            rot[b, r, 0] = r0 * a00 + r1 * a10 + r2 * a20
            rot[b, r, 1] = r0 * a01 + r1 * a11 + r2 * a21
            rot[b, r, 2] = r0 * a02 + r1 * a12 + r2 * a22


def chain_tip_poses(Q, place_R, place_p, axis, prismatic, tip_R, tip_p):
    """Tip positions ``(B, 3)`` [m] and rotations ``(B, 3, 3)`` of a serial chain.

    Blocks of :data:`ftarm._kernels.chain.BLOCK` poses run on ``numba.get_num_threads()``
    threads, as :func:`ftarm._kernels.chain.chain_jacobians`.

    Args:
        Q: Joint values ``(B, n)`` [rad or m].
        place_R, place_p: Each joint's placement in its parent joint's frame.
        axis: Each joint's unit axis in its own frame ``(n, 3)``.
        prismatic: Whether each joint is prismatic ``(n,)``.
        tip_R, tip_p: The tip frame's placement in the last joint's frame.
    """
    from ftarm._threads import run_blocks

    Q, place_R, place_p, axis, tip_R, tip_p = _plain(Q, place_R, place_p, axis, tip_R, tip_p)
    prismatic = np.ascontiguousarray(prismatic, dtype=np.bool_)
    nb_ = Q.shape[0]
    pos = np.zeros((nb_, 3))
    rot = np.zeros((nb_, 3, 3))

    def block(k):
        stop = min(nb_, (k + 1) * BLOCK)
        _tip_poses_kernel(
            Q, place_R, place_p, axis, prismatic, tip_R, tip_p, k * BLOCK, stop, pos, rot
        )

    run_blocks(block, (nb_ + BLOCK - 1) // BLOCK, nb.get_num_threads())
    return pos, rot
