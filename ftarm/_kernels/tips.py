r"""Compiled (numba) tip poses of a batch of poses of a revolute/prismatic chain.

The forward kinematics of :mod:`ftarm._kernels.chain` (the same placements, axes and inline
helpers), keeping only the tip frame: its position and rotation in the base frame. The
workspace map bins millions of sampled poses by where their tip lands; tests compare the
result with Pinocchio's ``framesForwardKinematics``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ftarm._kernels.chain import _forward


@nb.njit(cache=True, parallel=True)
def chain_tip_poses(Q, place_R, place_p, axis, prismatic, tip_R, tip_p):
    """Tip positions ``(B, 3)`` [m] and rotations ``(B, 3, 3)`` of a serial chain.

    Args:
        Q: Joint values ``(B, n)`` [rad or m].
        place_R, place_p: Each joint's placement in its parent joint's frame.
        axis: Each joint's unit axis in its own frame ``(n, 3)``.
        prismatic: Whether each joint is prismatic ``(n,)``.
        tip_R, tip_p: The tip frame's placement in the last joint's frame.
    """
    nb_, n = Q.shape
    pos = np.zeros((nb_, 3))
    rot = np.zeros((nb_, 3, 3))
    blocks = min(nb_, 64)
    for blk in nb.prange(blocks):
        R = np.empty((3, 3))
        T = np.empty((3, 3))
        p = np.empty(3)
        origins = np.empty((n, 3))
        axes = np.empty((n, 3))
        for b in range(blk * nb_ // blocks, (blk + 1) * nb_ // blocks):
            _forward(R, p, T, place_R, place_p, axis, Q[b], prismatic, origins, axes)
            for r in range(3):
                pos[b, r] = p[r] + R[r, 0] * tip_p[0] + R[r, 1] * tip_p[1] + R[r, 2] * tip_p[2]
                for c in range(3):
                    rot[b, r, c] = (
                        R[r, 0] * tip_R[0, c] + R[r, 1] * tip_R[1, c] + R[r, 2] * tip_R[2, c]
                    )
    return pos, rot
